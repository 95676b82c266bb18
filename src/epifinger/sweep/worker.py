"""What a sweep worker does with one task: run (or resume) its folder, measure, store the rows.

A task's folder ``SWEEP/runs/KEY/`` holds ``task.json`` (what it is), ``run/`` (an ordinary run
folder: ``epifinger analyze`` and ``movie`` work on it) and, when done, ``rows.json`` (its rows
of the results table, with the metrics and times they hold, and the analysis version that
measured them).  ``rows.json`` is written last and
atomically: it marks a finished task.  A task interrupted anywhere (a killed worker, a killed
client, a SLURM job out of time) is taken up from the run's last checkpoint, and restart is
bitwise, so its rows are the same as those of an uninterrupted run.  A lock on ``.lock`` keeps
two workers (an orphan of a killed client and a new one) from running the same folder at once.

Only outcomes that a rerun would repeat are stored: a blow-up, a bad parameter, an analysis
error.  Anything else (out of memory, a full disk, a killed job) is raised, so the task stays
unfinished and the next run of the sweep tries it again.
"""

from __future__ import annotations

import errno
import fcntl
import json
import math
import os
import time
import traceback
from pathlib import Path

from ..holdpoint import hold
from .spec import Task, resolved_config

__all__ = ["run_task", "ROWS_FILE", "read_rows", "rows_cover"]

ROWS_FILE = "rows.json"


def _write_json(path: Path, data) -> None:
    tmp = path.with_name(path.name + f".tmp{os.getpid()}")
    tmp.write_text(json.dumps(data, indent=1, allow_nan=True) + "\n")
    os.replace(tmp, path)


def read_rows(folder: str | os.PathLike) -> dict | None:
    """``{"metrics", "times", "rows"}`` of a finished task folder, or None."""
    p = Path(folder) / ROWS_FILE
    if not p.is_file():
        return None
    try:
        d = json.loads(p.read_text())
    except ValueError:
        return None
    return d if isinstance(d, dict) and "rows" in d else None


def _measured(stored: dict) -> bool:
    """Whether any stored row came out of the analysis (not a blow-up or a refused config)."""
    return any(not r.get("error") or str(r["error"]).startswith("analysis:")
               for r in stored.get("rows", ()))


def rows_cover(stored: dict | None, task: Task) -> bool:
    """Whether stored rows hold every metric and time the task asks for, measured by today's
    analysis (``epifinger.analysis.ANALYSIS_VERSION``; rows of another version are measured
    again from the trajectory, the run is not run again)."""
    from ..analysis import ANALYSIS_VERSION

    if stored is None:
        return False
    if _measured(stored) and stored.get("analysis_version") != ANALYSIS_VERSION:
        return False
    return (set(task.metrics) <= set(stored.get("metrics", ()))
            and all(any(abs(t - s) < 1e-9 for s in stored.get("times", ()))
                    for t in task.times))


def select_rows(stored: dict, task: Task) -> list[dict]:
    """The stored rows at the task's times, with the task's metrics (and ``frame_time``)."""
    out = []
    for t in task.times:
        r = next(r for r in stored["rows"] if abs(r["time"] - t) < 1e-9)
        out.append({"time": float(t), "frame_time": r.get("frame_time", math.nan),
                    **{m: r.get(m, math.nan) for m in task.metrics}, "error": r.get("error", "")})
    return out


def _summary(run: Path) -> dict:
    try:
        return json.loads((run / "summary.json").read_text())
    except (OSError, ValueError):
        return {}


def _advance(task: Task, run: Path) -> dict:
    """Bring the run folder to its end; returns its summary."""
    from ..io.checkpoint import checkpoint_path
    from ..runner import branch, resume
    from ..runner import run as start

    hold("run")
    s = _summary(run)
    if s.get("exit_reason") == "blowup" or (
            s.get("exit_reason") == "completed" and (run / "trajectory.gsd").is_file()):
        return s
    cfg = resolved_config(task)
    if task.branch is not None:
        # goes on from another task's finished run; once branched, an ordinary run folder
        if checkpoint_path(run).is_file():
            res = resume(run, quiet=True, threads=1)
        else:
            res = branch(task.branch, cfg, run, force=True, quiet=True, threads=1)
        if res.exit_reason == "interrupted":
            raise InterruptedError(f"{run}: interrupted at a checkpoint; rerun the sweep to go on")
        return _summary(run)
    if task.from_dir is not None:
        # from a given strip: only a run checkpoint counts (before it, the copied strip has no
        # checkpoint of its own, and resume would prepare a new one)
        started = checkpoint_path(run).is_file()
    else:  # the run prepares its strip: resume takes the preparation up too, once there is
        # a checkpoint to go on from (before it, resume refuses the folder: start it again)
        started = (checkpoint_path(run).is_file() or checkpoint_path(run / "strip").is_file()
                   or (run / "strip" / "strip.npz").is_file())
    if started:
        res = resume(run, quiet=True, threads=1)
    else:
        res = start(cfg, run, from_dir=task.from_dir, force=True, quiet=True, threads=1)
    if res.exit_reason == "interrupted":
        raise InterruptedError(f"{run}: interrupted at a checkpoint; rerun the sweep to go on")
    return _summary(run)


def _error_rows(task: Task, message: str) -> list[dict]:
    return [dict({"time": float(t), "frame_time": math.nan}, **{m: math.nan for m in task.metrics},
                 error=message) for t in task.times]


class _Lock:
    """An exclusive ``flock`` on ``.lock``; where the file system has none (some parallel file
    systems), no lock: the folder is then protected only by the scheduler's one-task-per-key."""

    def __init__(self, folder: Path):
        self.fh = open(folder / ".lock", "w")

    def __enter__(self):
        try:
            fcntl.flock(self.fh, fcntl.LOCK_EX)  # released when the process ends, killed or not
        except OSError as e:
            if e.errno not in (errno.ENOSYS, errno.ENOLCK, errno.EOPNOTSUPP, errno.EINVAL):
                raise
        return self

    def __exit__(self, *exc):
        self.fh.close()


def run_task(task: Task, *after) -> list[dict]:
    """Run one task to the end (or take it up where it stopped) and return its rows.

    ``after``: the results of the tasks it must wait for (the scheduler passes them; unused).

    A blow-up, a bad parameter or an analysis error gives rows holding the error instead of
    metrics; the rows of a finished folder are read back, not recomputed (a completed run asked
    for other metrics or times is measured again, not run again).
    """
    from ..engine import SimulationError
    from ..params import ConfigError

    folder = Path(task.folder)
    folder.mkdir(parents=True, exist_ok=True)
    with _Lock(folder):
        stored = read_rows(folder)
        if rows_cover(stored, task):
            return select_rows(stored, task)
        info = {"key": task.key, "point": task.point, "replicate": task.replicate,
                "seed": task.seed, "overrides": task.overrides, "from": task.from_dir,
                "metrics": list(task.metrics), "times": list(task.times), "pid": os.getpid()}
        _write_json(folder / "task.json", info)
        run = folder / "run"
        t0 = time.perf_counter()
        try:
            s = _advance(task, run)
        except SimulationError as e:
            rows = _error_rows(task, f"blow-up: {e}")
        except ConfigError as e:
            rows = _error_rows(task, f"bad input: {e}")
        else:
            if s.get("exit_reason") == "blowup":
                rows = _error_rows(task, f"blow-up: {s.get('message', '')}")
            else:
                from .metrics import measure
                hold("measure")
                try:
                    rows = [dict(r, error="") for r in measure(run, task.metrics, task.times)]
                except (ValueError, KeyError, IndexError, ArithmeticError) as e:
                    # the analysis cannot measure this run: the same on every rerun
                    tb = traceback.format_exc(limit=3).strip().splitlines()[-1]
                    rows = _error_rows(task, f"analysis: {type(e).__name__}: {e} ({tb})")
        _write_json(folder / "timing.json", {"wall_s": time.perf_counter() - t0,
                                             "pid": os.getpid()})
        from ..analysis import ANALYSIS_VERSION

        _write_json(folder / ROWS_FILE, {"metrics": list(task.metrics),
                                         "times": list(task.times),
                                         "analysis_version": ANALYSIS_VERSION, "rows": rows})
        return rows
