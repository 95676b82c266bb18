"""benchmarks/bench_workload.py: its segment is the real run's, and it runs end to end.

A small busy S1 strip (the demo preset on a 20 x 30 box, every rule on), prepared and run to
t = 2; the benchmark's segment from the run folder must end in the state ``epifinger resume``
reaches, and from the strip in the one ``epifinger run --from`` reaches (bitwise), and a tiny
invocation must leave the given folder as it was.  A few seconds.
"""

import hashlib
import importlib.util
import json
import shutil
import types
from pathlib import Path

import numpy as np
import pytest

from epifinger.io.checkpoint import checkpoint_path, load_state
from epifinger.io.config import load
from epifinger.runner import _steps, prepare, resume, run

ROOT = Path(__file__).resolve().parents[1]
BOX = ["box.width=20.0", "box.height=30.0", "box.strip_height=8.0"]
SMALL = BOX + ["prepare.relax_time=2.0", "leader.selection_rate=2.0", "leader.side_margin=3.0",
               "output.interval=0.5", "run.until=2.0"]


def _module():
    spec = importlib.util.spec_from_file_location("bench_workload",
                                                  ROOT / "benchmarks" / "bench_workload.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    base = tmp_path_factory.mktemp("bench_workload")
    cfg = load("demo", SMALL)
    prepare(cfg, base / "strip", quiet=True, threads=1)
    run(cfg, base / "run", from_dir=base / "strip", quiet=True, threads=1)
    return base, cfg


def _digest(folder: Path) -> dict:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.mark.parametrize("kind", ["run", "strip"])
def test_segment_is_the_real_run(folders, tmp_path, kind):
    bw = _module()
    base, cfg = folders
    until = 2.5 if kind == "run" else 0.5
    ref = tmp_path / "ref"
    if kind == "run":
        shutil.copytree(base / "run", ref)
        resume(ref, until=until, quiet=True, threads=1)
    else:
        run(cfg.replace(run={"until": until}), ref, from_dir=base / "strip", quiet=True,
            threads=1)
    args = types.SimpleNamespace(run=str(base / "run") if kind == "run" else None,
                                 strip=str(base / "strip") if kind == "strip" else None,
                                 preset="demo", set=SMALL, threads=1)
    src = bw.Source(args)
    end = src.origin + _steps(until, src.cfg.run.dt)
    sim, meta = src.simulation()
    bw.instrument(sim)
    bw.drive(sim, meta, end)
    want, _ = load_state(checkpoint_path(ref))
    n = want.n_cells
    assert sim.step == want.step and sim.n_cells == n
    for name in ("x", "v", "g", "links"):
        assert np.array_equal(getattr(sim.state, name)[: 2 * n], getattr(want, name)[: 2 * n])
    assert np.array_equal(sim.state.ctype[:n], want.ctype[:n])
    assert np.array_equal(sim.state.ints, want.ints)


def test_runs_end_to_end_and_writes_nothing_into_the_folder(folders, capsys):
    bw = _module()
    base, _ = folders
    before = _digest(base / "run")
    bw.main(["--run", str(base / "run"), "--steps", "60", "--rounds", "1", "--regular-n", "2000",
             "--regular-seconds", "0.05", "--reps", "2", "--output-reps", "1", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert _digest(base / "run") == before
    assert out["workload"]["steps"] == 60 and len(out["rounds"]) == 1
    names = {p["pass"] for p in out["breakdown"]["passes"]}
    assert {"build", "force", "leader", "boundary", "cell", "refill", "dispatch"} <= names
    d = out["breakdown"]
    assert d["measured_step_ms"] > 0 and d["sum_ms"] > 0
    assert {o["pass"] for o in d["output"]} == {"frame", "checkpoint"}
    bw.main(["--strip", str(base / "strip"), "--preset", "demo", *sum((["--set", s] for s in
             SMALL), []), "--steps", "40", "--rounds", "1", "--regular-n", "2000",
             "--regular-seconds", "0.05", "--reps", "2", "--output-reps", "1"])
    text = capsys.readouterr().out
    assert "real/regular" in text and "other (measured - sum)" in text
