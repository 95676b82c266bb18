"""Physics against theory: an isolated cell's steady length and speed; switching and division
rates against k_plus, k_minus and k_div."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from helpers import config, isolated_cells, make_sim


def steady_length(f_contr, R_contr, f_exp, pull):
    """Root of F(l) = -pull, F the intracellular force (l < R_contr)."""
    return brentq(lambda l: -f_contr * l / (R_contr - l) + f_exp / l + pull, 1e-3, R_contr - 1e-9)


def test_isolated_motile_cell_steady_length_and_speed():
    box = {"width": 60.0, "height": 60.0, "strip_height": 59.0}
    f, r = np.array([[30.3, 30.2]]), np.array([[29.8, 29.9]])  # moves away from every wall
    cfg = config(box=box, cell={"k_plus": 0.0, "k_minus0": 0.0, "k_div": 0.0})
    sim = make_sim(cfg, f, r, motile=[1])
    sim.advance(int(200 / cfg.run.dt))
    s = sim.state
    c = cfg.cell
    l_theory = steady_length(c.f_contr, c.R_contr, c.f_exp, 0.5 * (c.m_front_motile + c.m_rear))
    assert l_theory == pytest.approx(1.53, abs=0.01)  # the invariant of docs/CLAIMS.md
    assert s.clen[0] == pytest.approx(l_theory, rel=1e-6)
    speed_theory = (c.m_front_motile - c.m_rear) / (2 * c.xi)
    v = 0.5 * (s.v[0] + s.v[1])
    assert np.hypot(*v) == pytest.approx(speed_theory, rel=1e-6)
    # it moves along its polarity (front minus rear)
    pol = s.x[s.front[0]] - s.x[1 - s.front[0]]
    assert np.dot(v, pol) / (np.hypot(*v) * np.hypot(*pol)) == pytest.approx(1.0, abs=1e-9)
    # and its velocity memory relaxes to that velocity with time constant t_relax
    np.testing.assert_allclose(s.vm[0], v * (1 - math.exp(-200 / c.t_relax)), rtol=5e-3)


def test_isolated_nonmotile_cell_is_at_rest_at_its_steady_length():
    box, f, r = isolated_cells(1, 0.6)
    cfg = config(box=box, cell={"k_plus": 0.0, "k_div": 0.0})
    sim = make_sim(cfg, f, r)
    sim.advance(int(100 / cfg.run.dt))
    c = cfg.cell
    l_theory = steady_length(c.f_contr, c.R_contr, c.f_exp, c.m_rear)
    assert sim.state.clen[0] == pytest.approx(l_theory, rel=1e-6)
    assert np.abs(sim.state.v[:2].sum(0)).max() < 1e-12


def _fraction_after(cfg, n, t, motile0, length):
    box, f, r = isolated_cells(n, length)
    cfg = cfg.replace(box=box)
    sim = make_sim(cfg, f, r, motile=np.full(n, motile0, np.uint8), seed=5)
    sim.advance(int(round(t / cfg.run.dt)))
    return sim.state.motile[:n].mean(), sim


def _within(measured, expected, n, sigmas=4.5):
    sd = math.sqrt(expected * (1 - expected) / n)
    assert abs(measured - expected) < sigmas * sd + 1e-12, (measured, expected, sd)


def test_switching_rate_to_motile_is_k_plus():
    n, t = 3000, 5.0
    cfg = config(cell={"k_plus": 0.1, "k_minus0": 0.0, "k_div": 0.0})
    frac, sim = _fraction_after(cfg, n, t, 0, 0.6)
    _within(frac, 1 - math.exp(-0.1 * t), n)
    # the front is chosen with equal chance
    fronts = sim.state.front[:n][sim.state.motile[:n] == 1]
    _within(fronts.mean(), 0.5, len(fronts))


def test_switching_rate_to_nonmotile_is_k_minus0_without_alignment():
    n, t = 3000, 5.0
    cfg = config(cell={"k_plus": 0.0, "k_minus0": 0.1, "c_trans": 0.0, "k_div": 0.0})
    frac, _ = _fraction_after(cfg, n, t, 1, 0.6)
    _within(frac, math.exp(-0.1 * t), n)


def test_switching_rate_to_nonmotile_follows_alignment_with_velocity_memory():
    """k_- = k_-^0 exp(-c_trans vhat_m . rhat): memory aligned with polarity lowers the rate."""
    n, t, c = 3000, 5.0, 1.0
    box, f, r = isolated_cells(n, 1.53)
    cfg = config(box=box, cell={"k_plus": 0.0, "k_minus0": 0.2, "c_trans": c, "k_div": 0.0,
                                "t_relax": 1e9})
    for sign in (+1, -1):
        sim = make_sim(cfg, f, r, motile=np.ones(n, np.uint8), seed=9)
        pol = f - r
        sim.state.vm[:n] = sign * pol / np.hypot(pol[:, :1], pol[:, 1:])  # front is slot 0
        sim.advance(int(round(t / cfg.run.dt)))
        # an isolated motile cell moves along its polarity, so the alignment stays +-1
        _within(sim.state.motile[:n].mean(), math.exp(-0.2 * math.exp(-sign * c) * t), n)


def test_division_rate_is_k_div_above_threshold_and_zero_below():
    n, t, k = 3000, 1.0, 0.2
    c = config().cell
    l_rest = steady_length(c.f_contr, c.R_contr, c.f_exp, c.m_rear)  # about 1.5 > R_div
    box, f, r = isolated_cells(n, l_rest)
    cfg = config(box=box, cell={"k_plus": 0.0, "k_div": k})
    sim = make_sim(cfg, f, r, seed=11)
    sim.advance(int(round(t / cfg.run.dt)))
    divided = sim.n_cells - n
    # daughters need ~2 t0 to grow past R_div again, so each cell divides at most once here
    _within(divided / n, 1 - math.exp(-k * t), n)
    d = sim.pending_divisions()
    assert len(d) == divided
    # division conserves elements: two per cell, and every daughter pair is close together
    s = sim.state
    assert s.n_elements == 2 * sim.n_cells
    assert len(np.unique(s.tag[: sim.n_cells])) == sim.n_cells

    cfg_hi = cfg.replace(cell={"R_div": l_rest + 0.1})
    sim = make_sim(cfg_hi, f, r, seed=11)
    sim.advance(int(round(t / cfg.run.dt)))
    assert sim.n_cells == n


def test_division_geometry_and_inheritance():
    """c = (a, a') and d = (b, b'), new elements within division_radius of the old ones."""
    f, r = np.array([[10.0, 10.0]]), np.array([[11.2, 10.0]])
    cfg = config(box={"width": 20.0, "height": 20.0, "strip_height": 19.0},
                 cell={"k_div": 1e6, "k_plus": 0.0})
    sim = make_sim(cfg, f, r, seed=2)
    sim.state.vm[0] = [0.01, 0.02]
    sim.state.motile[0] = 1
    sim.advance(1)
    s = sim.state
    assert sim.n_cells == 2
    a, a2, b, b2 = s.x[0], s.x[1], s.x[2], s.x[3]
    assert np.hypot(*(a - [10.0, 10.0])) < 0.05 and np.hypot(*(b - [11.2, 10.0])) < 0.05
    # new partners in the annulus 0.45 <= r <= 0.5 (the defaults: outside the hard core)
    lo, hi = cfg.cell.division_min_radius, cfg.cell.division_radius
    assert (lo, hi) == (0.45, 0.5) and cfg.cell.l_core <= lo
    assert lo <= np.hypot(*(a2 - a)) <= hi and lo <= np.hypot(*(b2 - b)) <= hi
    # the new elements had no force pass yet: zero v, m, T, so the total traction is kept
    for e in (1, 3):
        assert not s.v[e].any() and not s.m[e].any() and not s.T[e].any()
    np.testing.assert_allclose(s.T[:4].sum(0), 0.0, atol=1e-12)
    assert list(s.motile[:2]) == [0, 0]
    np.testing.assert_array_equal(s.vm[1], s.vm[0])
    assert list(s.tag[:2]) == [0, 1]
    np.testing.assert_allclose(sim.pending_divisions(), [[10.6, 10.0]], atol=0.05)


def test_a_division_records_the_mother_in_the_state_the_log_and_the_frame():
    """The daughter's parent is the mother's tag; the log row and the GSD frame say so too."""
    from epifinger.io.trajectory import make_frame
    from epifinger.state import DL_WIDTH, State

    f, r = np.array([[10.0, 10.0], [5.0, 5.0]]), np.array([[11.2, 10.0], [5.5, 5.0]])
    cfg = config(box={"width": 20.0, "height": 20.0, "strip_height": 19.0},
                 cell={"k_div": 1e6, "k_plus": 0.0})
    sim = make_sim(cfg, f, r, seed=2)
    sim.state.tag[:2] = [7, 3]  # the first cell (tag 7) is long enough to divide
    sim.state.ints[2] = 8  # I_NEXT_TAG
    sim.advance(1)
    s = sim.state
    assert sim.n_cells == 3
    parent = dict(zip(s.tag[:3].tolist(), s.parent[:3].tolist()))  # rows are sorted in space
    assert parent == {7: -1, 3: -1, 8: 7}
    log = s.divlog[: s.ints[5]].copy()  # I_NDIVLOG
    fr = make_frame(s, (20.0, 20.0), 0.0, log, False)
    cell, par = fr.log["particles/cell"], fr.log["particles/parent"]
    assert dict(zip(cell.tolist(), par.tolist())) == parent and len(par) == 6
    assert fr.log["divisions/mother"].tolist() == [7]
    assert fr.log["divisions/daughter"].tolist() == [8]
    assert fr.log["divisions/mother"].dtype == fr.log["particles/cell"].dtype == np.int32
    np.testing.assert_allclose(fr.log["divisions"], [[10.6, 10.0]], atol=0.05)
    rec = sim.pop_divisions()
    assert rec.shape == (1, DL_WIDTH) and rec[0, 2:].tolist() == [7.0, 8.0]
    assert sim.pending_divisions().shape == (0, 2)
    # a frame of a centres-only log: tags unknown (-1)
    fr = make_frame(s, (20.0, 20.0), 0.0, rec[:, :2], False)
    assert fr.log["divisions/mother"].tolist() == [-1]
    # the parent goes through a checkpoint and a spatial sort; an older checkpoint (no parent,
    # a (D, 2) division log) loads with parents and tags unknown
    a = s.to_arrays()
    a["divlog"] = rec
    back = State.from_arrays(a)
    assert dict(zip(back.tag[:3].tolist(), back.parent[:3].tolist())) == parent
    assert back.divlog[0, 2:].tolist() == [7.0, 8.0]
    back.permute_cells(np.array([2, 0, 1]))
    assert dict(zip(back.tag[:3].tolist(), back.parent[:3].tolist())) == parent
    del a["parent"]
    a["divlog"] = rec[:, :2]
    old = State.from_arrays(a)
    assert (old.parent == -1).all() and old.divlog[0].tolist() == [*rec[0, :2], -1.0, -1.0]
    old.grow(old.capacity + 10)
    assert (old.parent == -1).all()
