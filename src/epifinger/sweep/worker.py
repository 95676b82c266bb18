"""What a sweep worker does with one task: run (or resume) its folder, measure, store the rows.

A task's folder ``SWEEP/runs/KEY/`` holds ``task.json`` (what it is), ``run/`` (an ordinary run
folder: ``epifinger analyze`` and ``movie`` work on it) and, when done, ``rows.json`` (its rows
of the results table).  ``rows.json`` is written last and atomically: it is the mark of a
finished task.  A task interrupted anywhere (a killed worker, a killed client, a SLURM job out of
time) is taken up from the run's last checkpoint, and restart is bitwise, so its rows are the
same as those of an uninterrupted run.  A lock on ``.lock`` keeps two workers (an orphan of a
killed client and a new one) from running the same folder at once.
"""

from __future__ import annotations

import fcntl
import json
import math
import os
import time
import traceback
from pathlib import Path

from .spec import Task, resolved_config

__all__ = ["run_task", "ROWS_FILE", "read_rows"]

ROWS_FILE = "rows.json"


def _write_json(path: Path, data) -> None:
    tmp = path.with_name(path.name + f".tmp{os.getpid()}")
    tmp.write_text(json.dumps(data, indent=1, allow_nan=True) + "\n")
    os.replace(tmp, path)


def read_rows(folder: str | os.PathLike) -> list[dict] | None:
    """The rows of a finished task folder, or None if it is not finished."""
    p = Path(folder) / ROWS_FILE
    if not p.is_file():
        return None
    try:
        return json.loads(p.read_text())
    except ValueError:
        return None


def _summary(run: Path) -> dict:
    try:
        return json.loads((run / "summary.json").read_text())
    except (OSError, ValueError):
        return {}


def _advance(task: Task, run: Path) -> dict:
    """Bring the run folder to its end; returns its summary."""
    from ..runner import resume
    from ..runner import run as start

    s = _summary(run)
    if s.get("exit_reason") == "blowup" or (
            s.get("exit_reason") == "completed" and (run / "trajectory.gsd").is_file()):
        return s
    cfg = resolved_config(task)
    started = (run / "config.toml").is_file() and (
        task.from_dir is None or (run / "strip" / "strip.npz").is_file())
    if started:
        res = resume(run, quiet=True, threads=1)
    else:
        res = start(cfg, run, from_dir=task.from_dir, force=True, quiet=True, threads=1)
    if res.exit_reason == "interrupted":
        raise InterruptedError(f"{run}: interrupted at a checkpoint; rerun the sweep to go on")
    return _summary(run)


def _error_rows(task: Task, message: str) -> list[dict]:
    return [dict({"time": float(t)}, **{m: math.nan for m in task.metrics}, error=message)
            for t in task.times]


def run_task(task: Task) -> list[dict]:
    """Run one task to the end (or take it up where it stopped) and return its rows.

    A blow-up or a bad parameter gives rows holding the error instead of metrics; the rows of a
    finished folder are read back, not recomputed.
    """
    from ..engine import SimulationError
    from ..params import ConfigError

    folder = Path(task.folder)
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when this process ends, killed or not
        rows = read_rows(folder)
        if rows is not None:
            return rows
        info = {"key": task.key, "point": task.point, "replicate": task.replicate,
                "seed": task.seed, "overrides": task.overrides, "from": task.from_dir,
                "metrics": list(task.metrics), "times": list(task.times),
                "pid": os.getpid()}
        _write_json(folder / "task.json", info)
        run = folder / "run"
        t0 = time.perf_counter()
        try:
            s = _advance(task, run)
            if s.get("exit_reason") == "blowup":
                rows = _error_rows(task, f"blow-up: {s.get('message', '')}")
            else:
                from .metrics import measure
                rows = [dict(r, error="") for r in measure(run, task.metrics, task.times)]
        except SimulationError as e:
            rows = _error_rows(task, f"blow-up: {e}")
        except ConfigError as e:
            rows = _error_rows(task, f"bad input: {e}")
        except InterruptedError:
            raise
        except Exception as e:  # a failed point is a row with its error, not a crashed sweep
            tb = traceback.format_exc(limit=3).strip().splitlines()[-1]
            rows = _error_rows(task, f"{type(e).__name__}: {e} ({tb})")
        _write_json(folder / "timing.json", {"wall_s": time.perf_counter() - t0,
                                             "pid": os.getpid()})
        _write_json(folder / ROWS_FILE, rows)
        return rows
