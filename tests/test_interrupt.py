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


def _interrupt(argv, stage, tmp_path, signals=("SIGINT",), command="sweep", **env_extra):
    """Run ``epifinger ARGV``, hold it at ``stage``, send ``signals`` (0.5 s apart); returns
    (status, seconds from the first signal to the exit, stderr lines).  ``env_extra``: more
    of the environment (``EPIFINGER_HOLD_S``, ``EPIFINGER_HOLD_IN``)."""
    marker = tmp_path / f"reached-{stage}"
    env = dict(os.environ, EPIFINGER_HOLD_AT=f"{stage}:{marker}", PYTHONUNBUFFERED="1",
               **env_extra)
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


# ------------------------------------------------------------------ issue 33, second round
@pytest.mark.parametrize("command", ["sweep", "claims"])
def test_ctrl_c_while_the_workers_start(command, strip, tmp_path):
    """A Ctrl-C in the first seconds (the LocalCluster's workers starting) printed dozens of
    KeyboardInterrupt tracebacks from the workers (multiprocessing's resource tracker opened
    SIGINT again in the thread that starts them), and the cluster, not yet the command's, was
    left to the watchdog (7 s, a leaked-semaphore warning).  Now the workers never see it, and
    the signal is held back until the cluster is up (here: the hold at the start's end lasts
    1.5 s more), then stops it as anywhere else."""
    if command == "sweep":
        spec = _sweep_spec(strip, tmp_path)
        out = tmp_path / "sw"
        argv = ["sweep", str(spec), "-o", str(out), "--quiet"]
        words = [f"epifinger sweep {spec} -o {out}", "to go on"]
    else:
        out = tmp_path / "rep"
        argv = ["claims", "--scale", "tiny", "--seeds", "1", "-o", str(out), "--quiet",
                "--workers", "2"]
        words = [f"epifinger claims -o {out} --scale tiny", "go on"]
    rc, elapsed, lines = _interrupt(argv, "cluster", tmp_path, ("SIGINT",), command,
                                    EPIFINGER_HOLD_S="2")
    _check(rc, elapsed, lines, command, words)
    assert elapsed > 1.0  # held back to the start's end, not raised inside Dask's start-up


def test_claims_stops_in_the_figures_when_a_finalizer_swallows_the_signal(finished_report,
                                                                          tmp_path):
    """A Ctrl-C during the per-experiment panels once let `claims` finish, exit 0 and write
    the whole report: its KeyboardInterrupt was raised inside a finalizer (matplotlib's),
    where the interpreter swallows it.  The hold here waits inside a finalizer, so the
    signal's KeyboardInterrupt is swallowed the same way; the command must still stop."""
    argv = ["claims", "--scale", "tiny", "--seeds", "1", "-o", str(finished_report),
            "--quiet"]
    before = (finished_report / "claims.json").read_bytes()
    rc, elapsed, lines = _interrupt(argv, "figures", tmp_path, ("SIGINT",), "claims",
                                    EPIFINGER_HOLD_S="2", EPIFINGER_HOLD_IN="finalizer")
    _check(rc, elapsed, lines, "claims", ["go on"])
    # stopped by the command once the hold ended (1.5 s after the signal), not by the
    # watchdog (interrupt.DEADLINE, 7 s), and before it wrote the report
    assert elapsed < 5, elapsed
    assert (finished_report / "claims.json").read_bytes() == before


@pytest.mark.parametrize("command", ["sweep", "claims"])
def test_an_unreachable_scheduler_is_one_line_and_writes_nothing(command, strip, tmp_path,
                                                                capsys):
    """`--scheduler tcp://127.0.0.1:1` ended after 30 s with an OSError traceback and a
    half-written folder; `--workers` with it was ignored."""
    out = tmp_path / "out"
    if command == "sweep":
        argv = ["sweep", str(_sweep_spec(strip, tmp_path)), "-o", str(out), "--quiet"]
    else:
        argv = ["claims", "--scale", "tiny", "--seeds", "1", "-o", str(out), "--quiet"]
    t0 = time.monotonic()
    rc = main([*argv, "--scheduler", "tcp://127.0.0.1:1"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1, err
    assert err[0].startswith(f"epifinger {command}: --scheduler tcp://127.0.0.1:1: the "
                             "scheduler could not be reached"), err
    assert time.monotonic() - t0 < 10 and not out.exists()
    for extra in (["--workers", "2"], ["--in-process"]):
        rc = main([*argv, "--scheduler", "tcp://127.0.0.1:1", *extra])
        err = capsys.readouterr().err.strip().splitlines()
        assert rc == 2 and len(err) == 1 and extra[0] in err[0] and "--scheduler" in err[0]
        assert not out.exists()


def test_a_swallowed_signal_interrupts_at_the_next_check():
    """The guard keeps the signal it caught: check() raises it again when the KeyboardInterrupt
    was lost in a finalizer (a subprocess: the guard's watchdog ends its process)."""
    code = """if 1:
        import os, signal, sys, time
        from epifinger.sweep.interrupt import Guard, check

        class Finalized:
            def __del__(self):
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(0.3)  # the handler runs here; its KeyboardInterrupt is swallowed

        with Guard("epifinger test: interrupted") as g:
            try:
                Finalized()
                print("went on", g.caught, flush=True)
                check()
                print("not stopped", flush=True)
            except KeyboardInterrupt:
                g.say()
                sys.exit(130)
    """
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 130, (r.stdout, r.stderr)
    assert r.stdout.splitlines() == ["went on SIGINT"]
    assert r.stderr.strip().splitlines() == ["epifinger test: interrupted"]
