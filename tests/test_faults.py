"""Blow-ups stop the run with a message naming the cell, the step and the cause; the last good
checkpoint stays."""

import json
import subprocess
import sys

import numpy as np
import pytest

from epifinger.engine import SimulationError
from epifinger.io.checkpoint import checkpoint_path, load_state
from epifinger.state import I_NCAP, LEADER, REGULAR

from helpers import REGULAR_ONLY, config, make_sim


def test_too_large_time_step_is_refused_with_the_cell_and_step():
    # two cells pressed deep into each other: the stiff repulsive branch at a large dt
    f = np.array([[5.0, 5.0], [5.15, 5.0]])
    r = np.array([[4.4, 5.0], [5.75, 5.0]])
    cfg = config(run={"dt": 0.05}, box={"width": 10.0, "height": 10.0, "strip_height": 9.0},
                 adhesion={"f_adh_rr": 4.2}, engine={"step_limit": 0.0})  # the fault itself
    sim = make_sim(cfg, f, r)
    with pytest.raises(SimulationError, match=r"step 1 .*cell [01] .*max_displacement.*run.dt"):
        sim.advance(10)


def test_cell_reaching_the_intracellular_divergence_stops_the_run():
    f, r = np.array([[5.0, 5.0]]), np.array([[5.4, 5.0]])
    cfg = config(box={"width": 10.0, "height": 10.0, "strip_height": 9.0},
                 cell={"f_contr": 0.01, "R_contr": 1.0, "k_plus": 0.0})
    sim = make_sim(cfg, f, r)
    with pytest.raises(SimulationError, match=r"cell 0 .*R_contr"):
        sim.advance(20000)
    assert sim.state.ints[I_NCAP] > 0  # the force was capped before the stop


def test_element_leaving_the_box_is_reported():
    f, r = np.array([[5.0, 9.7]]), np.array([[5.0, 9.2]])
    cfg = config(box={"width": 10.0, "height": 10.0, "strip_height": 5.0},
                 cell={"k_plus": 0.0, "k_minus0": 0.0, "m_front_motile": 20.0,
                       "R_contr": 8.0}, engine={"max_displacement": 0.5})
    sim = make_sim(cfg, f, r, motile=[1], wall_top=False)
    with pytest.raises(SimulationError, match=r"left the box through the top"):
        sim.advance(2000)


def test_blowup_in_a_run_keeps_the_last_good_checkpoint(tmp_path):
    out, strip = tmp_path / "o", tmp_path / "strip"
    base = ["demo", "--quiet", "--set", "box.width=10.0", "--set", "box.height=30.0", "--set",
            "box.strip_height=5.0", "--set", "prepare.relax_time=1.0",
            *[a for o in REGULAR_ONLY for a in ("--set", o)]]
    r = subprocess.run([sys.executable, "-m", "epifinger.cli", "prepare", *base, "-o",
                        str(strip)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    args = [sys.executable, "-m", "epifinger.cli", "run", *base, "-o", str(out), "--from",
            str(strip), "--set", "output.checkpoint_interval=1.0", "--set", "run.until=50.0",
            # loose propulsion far above the adhesion: cells race to the top of the box
            "--set", "cell.m_front_motile=12.0", "--set", "cell.k_plus=5.0",
            "--set", "cell.k_minus0=0.0", "--set", "cell.R_contr=20.0",
            "--set", "engine.max_displacement=0.5"]
    r = subprocess.run(args, capture_output=True, text=True)
    assert r.returncode == 3, r.stderr
    assert "blow-up at step" in r.stderr and "cell" in r.stderr
    assert r.stderr.count("blow-up") == 1 and len(r.stderr.strip().splitlines()) == 1
    s = json.loads((out / "summary.json").read_text())
    assert s["exit_reason"] == "blowup" and "step" in s["message"]
    state, meta = load_state(checkpoint_path(out))
    assert np.isfinite(state.x).all() and state.x[:, 1].max() <= 30.0
    assert state.step < meta["end_step"]
    # the last good checkpoint is on the checkpoint schedule, before the blow-up step
    blow_step = int(s["message"].split("blow-up at step ")[1].split()[0])
    assert state.step < blow_step and (state.step - meta["origin_step"]) % 200 == 0


# ------------------------------------------------------------------ the likely cause (issue 20)
def _pressed_pair(**sections):
    """Two cells pressed deep into each other (the stiff repulsive branch), with the step
    limit off (with it the pair opens over a few steps: tests/test_step_limit.py)."""
    sections.setdefault("engine", {}).setdefault("step_limit", 0.0)
    f = np.array([[5.0, 5.0], [5.15, 5.0]])
    r = np.array([[4.4, 5.0], [5.75, 5.0]])
    cfg = config(box={"width": 10.0, "height": 10.0, "strip_height": 9.0}, **sections)
    return make_sim(cfg, f, r)


def _blow_up(sim) -> str:
    with pytest.raises(SimulationError) as e:
        sim.advance(2000)
    msg = str(e.value)
    assert msg.count("blow-up") == 1 and "\n" not in msg
    return msg


def test_a_near_zero_friction_is_named_as_the_cause():
    msg = _blow_up(_pressed_pair(cell={"xi": 1e-4}))
    assert "max_displacement" in msg
    cause = msg.split("likely cause: ")[1]
    assert cause.startswith("the friction cell.xi = 0.0001") and "raise cell.xi" in cause
    assert "run.dt" not in cause  # not the time step's fault
    # the leader's friction when a leader is the one far off its default
    sim = _pressed_pair(leader={"xi": 1e-4})
    sim.state.ctype[0] = LEADER
    assert "likely cause: the friction leader.xi = 0.0001" in _blow_up(sim)


def test_a_huge_time_step_is_named_as_the_cause():
    msg = _blow_up(_pressed_pair(run={"dt": 0.1}))
    cause = msg.split("likely cause: ")[1]
    assert cause.startswith("the time step run.dt = 0.1 t0 is 20 times its default")
    assert "friction" not in cause


def test_a_huge_adhesion_is_named_as_the_cause():
    msg = _blow_up(_pressed_pair(adhesion={"f_adh_rr": 70.0}))
    assert "likely cause: the force adhesion.f_adh_rr = 70 F0 is 100 times its default" in msg


def test_blowup_cause_without_a_suspect_says_reduce_the_step():
    from epifinger.engine import blowup_cause

    text = blowup_cause(config(), 50.0, 3.0, [REGULAR])
    assert text.startswith("it moved 0.25 l0 (max 0.1) at v = F/xi = 50 l0/t0, F = 150 F0")
    assert text.endswith("likely cause: no friction, time step or force is far from its "
                         "default; the step is unstable for these parameters: reduce run.dt")
    assert "not finite" in blowup_cause(config(), float("nan"), 3.0)
