"""Ctrl-C and SIGTERM at every stage of `epifinger sweep` and `epifinger claims` (issue 33).

Each case starts the command in a process group of its own, waits until it reaches a stage
(``EPIFINGER_HOLD_AT``, epifinger.holdpoint: the stage holds there as long as a long compiled
chunk or analysis would), then sends the signal the way a terminal does (Ctrl-C: SIGINT to the
whole group, the Dask workers included) or a batch system does (SIGTERM to the command).  The
command must end within 10 s with status 130, one line on stderr saying how to go on and no
traceback, leave no process of its group behind, and a second signal must change none of it.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from epifinger.cli import main
from epifinger.io.config import load
from epifinger.runner import prepare

SMALL = ["box.width=20.0", "box.height=30.0", "box.strip_height=8.0", "prepare.relax_time=2.0",
         "output.interval=1.0", "output.checkpoint_interval=2.0", "run.dt=0.01",
         "prepare.dt=0.0", "boundary.enabled=false", "cable.enabled=false"]
DEADLINE = 10.0  # seconds from the signal to the exit (the issue's)
REACH = 300.0    # seconds a stage may take to be reached (compiling on a cold cache)


@pytest.fixture(scope="module")
def strip(tmp_path_factory):
    out = tmp_path_factory.mktemp("interrupt") / "strip"
    prepare(load("demo", SMALL), out, quiet=True)
    return out


@pytest.fixture(scope="module")
def finished_report(tmp_path_factory):
    """A whole claims report at the plumbing scale: a rerun goes straight to the analysis."""
    out = tmp_path_factory.mktemp("interrupt") / "report"
    assert main(["claims", "--scale", "tiny", "--seeds", "1", "-o", str(out), "--quiet"]) == 0
    return out


def _sweep_spec(strip: Path, folder: Path) -> Path:
    spec = folder / "spec.toml"
    sets = ", ".join(json.dumps(s) for s in SMALL)
    spec.write_text(f'base = "demo"\nfrom = {json.dumps(str(strip))}\nuntil = 4.0\n'
                    f'replicates = 2\nroot_seed = 7\nworkers = 2\nmetrics = ["cells"]\n'
                    f'times = [4.0]\nset = [{sets}]\n')
    return spec


def _gone(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return True
    return False


def _interrupt(argv, stage, tmp_path, signals=("SIGINT",), command="sweep"):
    """Run ``epifinger ARGV``, hold it at ``stage``, send ``signals`` (0.5 s apart); returns
    (status, seconds from the first signal to the exit, stderr lines)."""
    marker = tmp_path / f"reached-{stage}"
    env = dict(os.environ, EPIFINGER_HOLD_AT=f"{stage}:{marker}", PYTHONUNBUFFERED="1")
    p = subprocess.Popen([sys.executable, "-m", "epifinger.cli", *argv], env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         start_new_session=True)
    pgid = p.pid
    try:
        t_end = time.monotonic() + REACH
        while not marker.exists():
            assert p.poll() is None, (p.returncode, p.communicate())
            assert time.monotonic() < t_end, f"stage {stage} not reached in {REACH:g} s"
            time.sleep(0.1)
        time.sleep(0.5)  # well inside the stage
        t0 = time.monotonic()
        for k, name in enumerate(signals):
            if k:
                time.sleep(0.5)
            sig = getattr(signal, name)
            if name == "SIGINT":  # Ctrl-C: the terminal signals the whole foreground group
                os.killpg(pgid, sig)
            else:                 # a batch system's SIGTERM: the command
                os.kill(p.pid, sig)
        try:
            out, err = p.communicate(timeout=DEADLINE + 20)
        except subprocess.TimeoutExpired:
            pytest.fail(f"epifinger {command} still running {DEADLINE + 20:g} s after {signals}")
        elapsed = time.monotonic() - t0
        t_gone = time.monotonic() + 5
        while not _gone(pgid) and time.monotonic() < t_gone:
            time.sleep(0.1)
        assert _gone(pgid), "processes of the command (workers) outlived it"
    finally:
        if not _gone(pgid):
            os.killpg(pgid, signal.SIGKILL)
    lines = [line for line in err.splitlines() if line.strip()]
    return p.returncode, elapsed, lines


def _check(rc, elapsed, lines, command, words):
    assert rc == 130, (rc, lines)
    assert elapsed < DEADLINE, elapsed
    assert len(lines) == 1 and not any("Traceback" in line for line in lines), lines
    assert lines[0].startswith(f"epifinger {command}: interrupted"), lines
    for w in words:
        assert w in lines[0], (w, lines[0])


@pytest.mark.parametrize("stage, signals, in_process", [
    ("run", ("SIGINT",), False),
    ("measure", ("SIGINT", "SIGINT"), False),
    ("tables", ("SIGTERM",), False),
    ("run", ("SIGINT", "SIGINT"), True),
    ("measure", ("SIGTERM", "SIGINT"), True),
])
def test_sweep_stops_at_every_stage(stage, signals, in_process, strip, tmp_path):
    spec = _sweep_spec(strip, tmp_path)
    out = tmp_path / "sw"
    argv = ["sweep", str(spec), "-o", str(out), "--quiet"] + (["--in-process"] * in_process)
    rc, elapsed, lines = _interrupt(argv, stage, tmp_path, signals)
    _check(rc, elapsed, lines, "sweep", [f"epifinger sweep {spec} -o {out}", "to go on"])
    if stage == "run" and not in_process:
        # what it said: the same command goes on, and finishes
        assert main(argv) == 0
        assert (out / "results.csv").is_file()


@pytest.mark.parametrize("stage, signals", [
    ("strip", ("SIGINT",)),
    ("run", ("SIGTERM", "SIGTERM")),
])
def test_claims_stops_before_and_during_the_runs(stage, signals, tmp_path):
    out = tmp_path / "rep"
    argv = ["claims", "--scale", "tiny", "--seeds", "1", "-o", str(out), "--quiet"]
    rc, elapsed, lines = _interrupt(argv, stage, tmp_path, signals, "claims")
    _check(rc, elapsed, lines, "claims", [f"epifinger claims -o {out} --scale tiny", "go on"])
    assert (out / "report.json").is_file()  # the folder is a report's: a rerun takes it up
    if stage == "run":
        assert (out / "strip" / "strip.npz").is_file()  # the strip is kept


@pytest.mark.parametrize("stage, signals, in_process", [
    ("measure", ("SIGINT", "SIGINT"), True),
    ("report", ("SIGINT",), False),
])
def test_claims_stops_during_the_analysis_and_the_report(stage, signals, in_process,
                                                         finished_report, tmp_path):
    argv = ["claims", "--scale", "tiny", "--seeds", "1", "-o", str(finished_report),
            "--quiet"] + (["--in-process"] * in_process)
    before = (finished_report / "claims.json").read_bytes()
    rc, elapsed, lines = _interrupt(argv, stage, tmp_path, signals, "claims")
    _check(rc, elapsed, lines, "claims", ["go on"])
    assert (finished_report / "claims.json").read_bytes() == before  # nothing half-written
