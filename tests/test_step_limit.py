"""engine.step_limit: a move longer than the limit is shortened to it along the velocity, so a
deep overlap opens over a few steps instead of stopping the run (issue 31)."""

import json
import subprocess
import sys

import numba
import numpy as np
import pytest

from epifinger.engine import SimulationError
from epifinger.params import ConfigError
from epifinger.state import I_NLIMIT

from helpers import config, make_sim, tissue

BOX = {"width": 10.0, "height": 10.0, "strip_height": 9.0}


def pressed(dt, **engine):
    """Two cells pressed deep into each other (the stiff repulsive branch of the pair law);
    the limit off unless ``engine`` sets it."""
    engine = {"step_limit": 0.0, **engine}
    f = np.array([[5.0, 5.0], [5.15, 5.0]])
    r = np.array([[4.4, 5.0], [5.75, 5.0]])
    cfg = config(run={"dt": dt}, box=BOX, adhesion={"f_adh_rr": 4.2}, engine=engine)
    return make_sim(cfg, f, r)


def test_a_long_move_is_shortened_along_the_velocity():
    dt = 0.0025
    sim = pressed(dt, step_limit=0.01)
    x0 = sim.state.x[:4].copy()
    sim.advance(1)
    s = sim.state
    d = s.x[:4] - x0
    step = np.hypot(d[:, 0], d[:, 1])
    # the front elements (0 and 2), 0.15 l0 apart, repel with 331 F0: 0.27 l0 in one step
    # unlimited, so theirs are exactly the limit, along their velocity, and v dt is the move
    np.testing.assert_allclose(step[[0, 2]], 0.01, rtol=1e-12)
    np.testing.assert_allclose(s.v[:4] * dt, d, atol=1e-15)
    assert d[0, 0] < 0 < d[2, 0] and abs(d[0, 1]) < 1e-12
    # the rear elements' moves (5e-4 l0) are the plain Euler ones, (T + m) / xi dt
    xi = sim.cfg.cell.xi
    np.testing.assert_allclose(d[[1, 3]], (s.T + s.m)[[1, 3]] / xi * dt, rtol=1e-12)
    # T stays the force the pass computed (xi v would be the shortened one)
    np.testing.assert_allclose(np.abs(s.T[[0, 2], 0]), 331.33, rtol=1e-4)
    assert s.ints[I_NLIMIT] == 1
    # the overlap opens over a few steps (16), then nothing is shortened any more
    sim.advance(50)
    n = int(s.ints[I_NLIMIT])
    assert 5 < n < 40 and abs(s.x[0, 0] - s.x[2, 0]) > 0.5
    sim.advance(250)
    assert s.ints[I_NLIMIT] == n


def test_without_the_limit_the_same_pair_stops_the_run():
    sim = pressed(0.0025)
    with pytest.raises(SimulationError, match="max_displacement"):
        sim.advance(10)
    assert sim.state.ints[I_NLIMIT] == 0


def test_off_moves_are_untouched():
    """Moves below the limit are the plain Euler ones, bitwise."""
    a, b = pressed(0.0005), pressed(0.0005, step_limit=0.09)
    a.advance(50)
    b.advance(50)
    assert np.array_equal(a.state.x, b.state.x) and np.array_equal(a.state.v, b.state.v)
    assert b.state.ints[I_NLIMIT] == 0


def test_the_limit_must_be_below_max_displacement():
    with pytest.raises(ConfigError, match=r"engine.step_limit = 0.1 must be 0 \(off\) or "
                                          r"below engine.max_displacement = 0.1"):
        config(engine={"step_limit": 0.1})
    with pytest.raises(ConfigError, match="engine.step_limit"):
        config(engine={"step_limit": -0.01})


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 numba threads")
def test_the_limit_is_the_same_on_one_and_two_threads():
    cfg = config(run={"dt": 0.005}, box={"width": 24.0, "height": 20.0, "strip_height": 12.0},
                 engine={"step_limit": 0.0005})
    sims = [tissue(cfg, 0.0, 0.0, 24.0, 12.0, seed=4, threads=k) for k in (1, 2)]
    for s in sims:
        s.advance(60)
    a, b = (s.state for s in sims)
    assert a.ints[I_NLIMIT] > 0
    assert a.ints[I_NLIMIT] == b.ints[I_NLIMIT]
    assert np.array_equal(a.x, b.x) and np.array_equal(a.v, b.v)


def test_a_run_counts_and_notes_its_limited_steps(tmp_path):
    def prepare(out, *sets):
        return subprocess.run([sys.executable, "-m", "epifinger.cli", "prepare", "demo", "-o",
                               str(out), "--set", "prepare.relax_time=0.5", "--quiet",
                               *[a for s in sets for a in ("--set", s)]],
                              capture_output=True, text=True)

    r = prepare(tmp_path / "on", "engine.step_limit=0.0005")
    assert r.returncode == 0, r.stderr
    n = json.loads((tmp_path / "on" / "summary.json").read_text())["diagnostics"][
        "limited_steps"]
    assert n > 0  # (the preparation removes overlaps first: more steps than its 100 of relaxing)
    assert f"note: {n} steps had an element's move shortened to engine.step_limit" in r.stderr
    r = prepare(tmp_path / "off")
    assert r.returncode == 0 and "step_limit" not in r.stderr
