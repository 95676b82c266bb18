"""The phenotype rules: leader eligibility and selection, graded followers, boundary cells, the
cable, events; and that they leave the regular-cell engine untouched when switched off."""

import math
import sys
from pathlib import Path

import gsd.hoomd
import numba
import numpy as np
import pytest

from epifinger.engine import build_parameters
from epifinger.io.checkpoint import checkpoint_path, load_state
from epifinger.io.config import load
from epifinger.step.laws import intracellular_energy, pair_force
from epifinger.protocols import fill_region
from epifinger.rules.boundary import ENTER
from epifinger.step.laws import cable_force
from epifinger.rules.leaders import graded_value
from epifinger.step.layout import FORM_CONTRACTION, FORM_PRINTED
from epifinger.runner import run
from epifinger.state import (BOUNDARY, I_DEM_BEHIND, I_DEM_FRONT, I_DEMOTED, I_NLINKS, I_REMOVED,
                             I_SELECTED, LEADER, REGULAR)

from helpers import REGULAR_ONLY, config, make_sim, rules_off

sys.path.insert(0, str(Path(__file__).parent / "data"))

QUIET = {"selection_rate": 0.0}  # no selection: only the rule under test acts


def _sim(cfg, cells, types=None, g=None, seed=0, threads=1):
    """A released simulation of the given cells ((front, rear) pairs); types per cell."""
    f = np.array([c[0] for c in cells], float)
    r = np.array([c[1] for c in cells], float)
    sim = make_sim(cfg, f, r, seed=seed, threads=threads, wall_top=False)
    if types is not None:
        sim.state.ctype[: len(cells)] = types
    if g is not None:
        sim.state.g[: 2 * len(cells)] = g
    return sim


# --------------------------------------------------------------------------- eligibility
LEADER_CELL = ((9.8, 10.0), (10.2, 10.0))  # centre (10, 10)
BEHIND = [((9.0, 9.0), (9.0, 8.6)), ((11.0, 9.0), (11.0, 8.6)), ((10.0, 8.5), (10.0, 7.4)),
          ((10.6, 9.4), (10.6, 7.5)), ((9.4, 9.4), (9.4, 7.5))]  # 2 + 2 + 1 + 1 + 1 elements
FRONT = [((9.0, 11.0), (9.0, 11.4)), ((11.0, 11.0), (11.0, 11.4)), ((10.0, 11.5), (10.0, 11.1)),
         ((10.6, 10.6), (10.6, 12.5))]  # 2 + 2 + 2 + 1 elements


def _eligibility(cells):
    cfg = config(box={"width": 20.0, "height": 20.0, "strip_height": 19.0},
                 leader={"enabled": True, **QUIET})
    sim = _sim(cfg, [LEADER_CELL] + cells, types=[LEADER] + [REGULAR] * len(cells))
    sim.advance(1)
    s = sim.state
    first = int(np.flatnonzero(s.tag[: s.n_cells] == 0)[0])  # the step sorts the cells
    return s, first


@pytest.mark.parametrize("n_behind, kept", [(5, False), (7, True)])
def test_leader_with_too_few_elements_behind_is_demoted(n_behind, kept):
    cells = BEHIND[:3] if n_behind == 5 else BEHIND[:5]
    s, c = _eligibility(cells)
    assert (s.ctype[c] == LEADER) == kept
    assert s.ints[I_DEMOTED] == s.ints[I_DEM_BEHIND] == (0 if kept else 1)
    assert s.motile[c] == 1 or not kept


def test_leader_with_seven_elements_in_front_is_demoted():
    s, c = _eligibility(BEHIND + FRONT)
    assert s.ctype[c] == REGULAR
    assert s.ints[I_DEMOTED] == s.ints[I_DEM_FRONT] == 1 and s.ints[I_DEM_BEHIND] == 0
    s, c = _eligibility(BEHIND + FRONT[:3])  # six in front: still leading
    assert s.ctype[c] == LEADER and s.ints[I_DEMOTED] == 0


def test_a_demoted_leader_starts_from_the_leaders_values_and_relaxes():
    """With graded followers, a demoted leader gets g = 1 (exactly its friction, contraction
    and division threshold) and g relaxes with graded.relax_time, so its friction does not
    drop tenfold in one step."""
    cfg = config(box={"width": 20.0, "height": 20.0, "strip_height": 19.0},
                 leader={"enabled": True, **QUIET}, graded={"enabled": True, "relax_time": 1.0})
    sim = _sim(cfg, [LEADER_CELL] + BEHIND[:3], types=[LEADER] + [REGULAR] * 3)
    sim.advance(1)
    s = sim.state
    c = int(np.flatnonzero(s.tag[: s.n_cells] == 0)[0])
    assert s.ctype[c] == REGULAR and s.ints[I_DEMOTED] == 1
    a = math.exp(-cfg.run.dt / 1.0)
    np.testing.assert_allclose(s.g[2 * c: 2 * c + 2], a, rtol=1e-12)
    sim.advance(199)  # no leader left: every g decays
    np.testing.assert_allclose(s.g[2 * c: 2 * c + 2], a ** 200, rtol=1e-9)
    assert np.all(s.mext[: 2 * s.n_cells] == 0.0)


# --------------------------------------------------------------------------- selection
def _released_strip(extra=(), until=2.0, seed=3):
    """A small strip released and run with the s1 rules (fast leader selection)."""
    sets = ["box.width=40.0", "box.height=40.0", "box.strip_height=14.0",
            "prepare.relax_time=5.0", f"run.until={until}", f"run.seed={seed}",
            "output.interval=0.5", "output.checkpoint_interval=1.0",
            "leader.side_margin=5.0", "leader.selection_rate=20.0", "leader.exclusion_radius=15.0"]
    return load("demo", ["leader.enabled=true", "graded.enabled=true", "boundary.enabled=true",
                         "cable.enabled=true"] + sets + list(extra))


def test_leaders_are_selected_at_the_front_apart_and_away_from_the_walls(tmp_path):
    cfg = _released_strip(["graded.relax_time=0.0"], until=1.0)  # g = its target at once
    run(cfg, tmp_path / "r", quiet=True)
    s, _ = load_state(checkpoint_path(tmp_path / "r"))
    n = s.n_cells
    lead = np.flatnonzero(s.ctype[:n] == LEADER)
    assert 1 <= len(lead) <= cfg.leader.max_leaders
    c = 0.5 * (s.x[2 * lead] + s.x[2 * lead + 1])
    top = np.max(s.x[: 2 * n, 1])
    assert np.all(c[:, 1] > top - 2.5)  # at the front
    assert np.all((c[:, 0] >= 5.0) & (c[:, 0] <= 35.0))  # side margin
    d = np.hypot(*(c[:, None, :] - c[None, :, :]).T)
    assert np.all(d[np.triu_indices(len(c), 1)] >= 15.0)  # exclusion radius
    assert s.ints[I_SELECTED] >= len(lead)
    # the followers: g from the nearest leader, no g on a leader
    assert np.all(s.g[2 * lead] == 0) and np.all(s.g[2 * lead + 1] == 0)
    e = np.arange(2 * n)
    d_e = np.min(np.hypot(*(s.x[:2 * n, None, :] - c[None, :, :]).T), axis=0)
    g_ref = np.array([graded_value(d, 4.0, 20.0) for d in d_e])
    follower = ~np.isin(e // 2, lead)
    np.testing.assert_allclose(s.g[e[follower]], g_ref[follower], atol=0.02)  # moved one step


# --------------------------------------------------------------------------- graded values
def test_graded_profile_is_one_at_the_leader_and_zero_at_R_LC():
    assert graded_value(0.0, 4.0, 20.0) == 1.0
    assert graded_value(20.0, 4.0, 20.0) == 0.0
    assert graded_value(25.0, 4.0, 20.0) == 0.0
    vals = [graded_value(d, 4.0, 20.0) for d in np.linspace(0, 20, 41)]
    assert np.all(np.diff(vals) < 0)


def test_graded_field_is_the_same_when_its_scratch_cannot_keep_every_disk():
    """Each leader's disk is queried once and kept in the scratch; a scratch too short for all
    of them falls back to querying each disk again, with exactly the same g and pull."""
    from epifinger.step import neighbours as K
    from epifinger.rules.grid import disk
    from epifinger.rules.leaders import graded_field

    rng = np.random.default_rng(3)
    f, r = fill_region(0.0, 0.0, 40.0, 20.0, 1.0, 0.63, rng)
    cfg = config(box={"width": 40.0, "height": 30.0, "strip_height": 29.0},
                 leader={"enabled": True, **QUIET})
    sim = make_sim(cfg, f, r, wall_top=False)
    sim.update_phenotypes(boundary=False, cable=False)  # the bins
    s, n = sim.state, sim.n_cells
    c = 0.5 * (s.x[0:2 * n:2] + s.x[1:2 * n:2])
    lead = np.zeros((2, 3))
    for k, x0 in enumerate((15.0, 25.0)):  # two leaders whose disks of R_LC = 20 overlap
        cell = int(np.argmin(np.hypot(c[:, 0] - x0, c[:, 1] - 19.0)))
        s.ctype[cell] = LEADER
        lead[k] = (*c[cell], cell)
    nbx, nby = K.grid_shape(sim.P)
    big = np.zeros(4 * n, np.int64), np.zeros(4 * n), np.zeros(4 * n)
    m = [disk(lead[k, 0], lead[k, 1], 20.0, -1, s.x, sim.P, sim.bin_start, sim.bin_elems, nbx,
              nby, *big) for k in range(2)]
    out = []
    for width in (4 * n, m[0] + m[1] // 2):  # every disk kept; the second one does not fit
        g = np.full(2 * n, 0.3)
        mext = np.zeros((2 * n, 2))
        gt, gl = np.zeros(2 * n), np.zeros(2 * n, np.int64)
        sj, sx, sy = np.zeros(width, np.int64), np.zeros(width), np.zeros(width)
        graded_field(sim.P, sim.rule_params["leaders"], n, s.x, s.ctype, g, mext,
                     sim.bin_start, sim.bin_elems, nbx, nby, lead, 2, gt, gl, sj, sx, sy,
                     np.zeros(8, np.int64))
        assert not gt.any()  # the targets' scratch is left zero
        out.append((g, mext))
    assert m[0] + m[1] > 2 * n > m[0]  # the disks overlap
    np.testing.assert_array_equal(out[0][0], out[1][0])
    np.testing.assert_array_equal(out[0][1], out[1][1])


def test_graded_rule_interpolate_keeps_every_follower_at_or_below_a_regular_follower_at_g_one():
    """graded.rule = interpolate: g takes each follower from its own base value to what a
    regular follower reaches at g = 1; added (the default) puts the SI's increments on top of a
    boundary cell's larger base (boundary pair 4.8 + 4.2 = 9.0, contraction 2.2 + 2.2 = 4.4)."""
    from epifinger.state import BOUNDARY

    cfg = config(box={"width": 20.0, "height": 20.0, "strip_height": 19.0})
    G, A, C = cfg.graded, cfg.adhesion, cfg.cell
    _, added = build_parameters(cfg)
    _, interp = build_parameters(cfg.replace(graded={"rule": "interpolate"}))
    follower = (REGULAR, BOUNDARY)
    top_adh = A.f_adh_rr + G.f_adh_ext
    top_contr = C.f_contr + G.f_contr_ext
    # added: the boundary pair and the boundary cell overshoot the regular follower's values
    assert added.f_adh[BOUNDARY, BOUNDARY] + 2 * added.f_adh_g[BOUNDARY, BOUNDARY] == \
        pytest.approx(9.0)
    assert added.f_contr[BOUNDARY] + added.f_contr_ext[BOUNDARY] == pytest.approx(4.4)
    for i in follower:
        assert interp.f_contr[i] + interp.f_contr_ext[i] <= top_contr + 1e-12
        for j in follower:
            assert interp.f_adh[i, j] + 2 * interp.f_adh_g[i, j] <= top_adh + 1e-12
    # a regular cell's increments are the SI's, exactly, under both rules
    assert interp.f_contr_ext[REGULAR] == added.f_contr_ext[REGULAR] == G.f_contr_ext
    assert interp.f_adh_g[REGULAR, REGULAR] == added.f_adh_g[REGULAR, REGULAR]
    assert interp.f_adh_g[LEADER].max() == interp.f_adh_g[:, LEADER].max() == 0.0


def test_follower_at_g_one_has_the_leaders_friction_contraction_and_division_threshold():
    cfg = config(box={"width": 20.0, "height": 20.0, "strip_height": 19.0})
    P, t = build_parameters(cfg)
    g = cfg.graded
    # friction, contraction, division threshold: regular value + ext * g at g = 1 is Table S1's
    assert t.xi[REGULAR] + g.xi_ext == t.xi[LEADER] == 30.0
    assert t.f_contr[REGULAR] + g.f_contr_ext == pytest.approx(t.f_contr[LEADER])
    assert t.R_div[REGULAR] + g.R_div_ext == t.R_div[LEADER] == 1.8
    assert t.m_max[LEADER] == 3.5 and t.m_max[REGULAR] == 0.0
    # in the step: one isolated cell as a follower with g = 1 and as a leader with g = 0 feels
    # the same intracellular force and friction
    cell = [((10.0, 10.0), (11.2, 10.0))]
    fol = _sim(cfg, cell, types=[REGULAR], g=[1.0, 1.0])
    lead = _sim(cfg, cell, types=[LEADER], g=[0.0, 0.0])
    reg = _sim(cfg, cell, types=[REGULAR], g=[0.0, 0.0])
    for s in (fol, lead, reg):
        s.advance(1)
    T_f, T_l, T_r = (s.state.T[:2] for s in (fol, lead, reg))
    np.testing.assert_allclose(T_f, T_l, rtol=1e-12)
    assert not np.allclose(T_f, T_r)
    for s, xi in ((fol, 30.0), (lead, 30.0), (reg, 3.0)):
        st = s.state
        np.testing.assert_allclose(st.v[:2] * xi - st.m[:2], st.T[:2], atol=1e-12)


@pytest.mark.parametrize("length, ctype, g, divides", [
    (1.75, REGULAR, 1.0, False), (1.85, REGULAR, 1.0, True),
    (1.75, LEADER, 0.0, False), (1.85, LEADER, 0.0, True), (1.0, REGULAR, 0.0, True)])
def test_division_threshold_follows_g_and_the_leader_table(length, ctype, g, divides):
    cfg = config(box={"width": 20.0, "height": 20.0, "strip_height": 19.0},
                 cell={"k_div": 1e5})
    sim = _sim(cfg, [((9.0, 10.0), (9.0 + length, 10.0))], types=[ctype], g=[g, g])
    sim.advance(1)
    assert (sim.n_cells == 2) == divides


@pytest.mark.parametrize("rule, graded, want", [
    ("copy", True, 0.0), ("one", True, 1.0), ("one", False, 0.0)])
def test_a_leaders_daughter_starts_from_the_g_of_graded_leader_daughter_g(rule, graded, want):
    """graded.leader_daughter_g: a dividing leader's second daughter (regular) copies the
    leader's table g = 0, or starts from g = 1 as a demoted leader does (only with the graded
    field, which relaxes it back); the leader itself keeps g = 0."""
    cfg = config(box={"width": 20.0, "height": 20.0, "strip_height": 19.0},
                 cell={"k_div": 1e5}, graded={"enabled": graded, "leader_daughter_g": rule})
    sim = _sim(cfg, [((9.0, 10.0), (10.85, 10.0))], types=[LEADER], g=[0.0, 0.0])
    rules_off(sim)  # no phenotype pass in the step: only the division sets g
    sim.advance(1)
    s = sim.state
    assert sim.n_cells == 2
    assert list(s.ctype[:2]) == [LEADER, REGULAR]
    np.testing.assert_array_equal(s.g[:2], 0.0)
    np.testing.assert_array_equal(s.g[2:4], want)


@pytest.mark.parametrize("types, g, f_adh", [
    ((LEADER, REGULAR), (0.0, 1.0), 5.6),    # a leader with any cell: 5.6, whatever g
    ((REGULAR, REGULAR), (1.0, 1.0), 4.9),   # followers: 0.7 + 4.2 mean(g)
    ((REGULAR, REGULAR), (1.0, 0.0), 2.8),
    ((BOUNDARY, REGULAR), (0.5, 0.5), 6.3),  # 4.2 + 4.2 * 0.5
    ((REGULAR, REGULAR), (0.0, 0.0), 0.7)])
def test_pair_adhesion_rule(types, g, f_adh):
    cfg = config(box={"width": 20.0, "height": 20.0, "strip_height": 19.0})
    a = ((8.9, 10.0), (9.5, 10.0))   # elements 0, 1
    b = ((10.2, 10.0), (10.8, 10.0))  # elements 2, 3: only 1-2 interact (r = 0.7)
    sim = _sim(cfg, [a, b], types=list(types), g=[g[0], g[0], g[1], g[1]])
    sim.advance(1)
    T = sim.state.T
    rcc = max(0.7, min(1.1, 1.3 * 0.6))
    want = -pair_force(0.7, rcc, 0.75, f_adh)  # on cell a along +x
    assert T[0, 0] + T[1, 0] == pytest.approx(want, rel=1e-9)
    assert T[2, 0] + T[3, 0] == pytest.approx(-want, rel=1e-9)


# --------------------------------------------------------------------------- boundary cells
def _boundary_types(inside, size=30.0, seed=1, **boundary):
    rng = np.random.default_rng(seed)
    f, r = fill_region(0.0, 0.0, size, size, 1.0, 0.63, rng)
    c = 0.5 * (f + r)
    keep = inside(c)
    cfg = config(box={"width": size + 10, "height": size + 10, "strip_height": size + 9},
                 boundary={"enabled": True, **boundary})
    sim = make_sim(cfg, f[keep] + 5.0, r[keep] + 5.0, wall_top=False)
    sim.update_phenotypes(cable=False)
    return sim, c[keep]


# the open side (boundary.max_deficient_open, on by default) completes the rim that the SI's
# absolute thresholds leave patchy (63-78 % of these rims' cells without it, 95-100 % with)
OPEN_SIDE = pytest.mark.parametrize("open_side, rim_share", [(-1, 0.6), (3, 0.9)])


@pytest.mark.parametrize("seed", [1, 2])
@OPEN_SIDE
def test_boundary_cells_on_a_disk_are_its_rim_only(open_side, rim_share, seed):
    R = 12.0
    sim, c = _boundary_types(lambda c: np.hypot(c[:, 0] - 15, c[:, 1] - 15) < R, seed=seed,
                             max_deficient_open=open_side)
    rho = np.hypot(c[:, 0] - 15, c[:, 1] - 15)
    b = sim.state.ctype[: sim.n_cells] == BOUNDARY
    assert b.sum() > 20
    assert np.all(rho[b] > R - 2.0)  # never in the bulk
    rim = rho > R - 0.7
    assert b[rim].mean() > rim_share  # most of the rim


@OPEN_SIDE
def test_boundary_cells_on_a_strip_are_its_edges_only(open_side, rim_share):
    sim, c = _boundary_types(lambda c: (c[:, 1] > 8) & (c[:, 1] < 20),
                             max_deficient_open=open_side)
    b = sim.state.ctype[: sim.n_cells] == BOUNDARY
    edge = np.minimum.reduce([c[:, 1] - 8, 20 - c[:, 1], c[:, 0], 30 - c[:, 0]])
    assert np.all(edge[b] < 2.0)
    assert b[edge < 0.6].mean() > rim_share


@pytest.mark.parametrize("periodic", [False, True])
def test_the_early_exit_scan_agrees_with_the_full_quadrant_count(periodic):
    """quadrants_exceed (nearest bins first, stops early) is exactly min(q) > md of the full
    count, for every element of a sheet with holes and edges, walled or periodic."""
    from epifinger.step import neighbours as K
    from epifinger.rules.boundary import quadrant_counts, quadrants_exceed

    rng = np.random.default_rng(5)
    f, r = fill_region(0.0, 0.0, 30.0, 20.0, 1.0, 0.63, rng)
    c = 0.5 * (f + r)
    keep = (np.hypot(c[:, 0] - 12, c[:, 1] - 10) > 3.0) & (rng.random(len(c)) > 0.05)
    cfg = config(box={"width": 30.0, "height": 30.0, "strip_height": 29.0,
                      "periodic_x": periodic}, boundary={"enabled": True})
    sim = make_sim(cfg, f[keep] + [0.0, 2.0], r[keep] + [0.0, 2.0], wall_top=False)
    sim.advance(3)
    nbx, nby = K.grid_shape(sim.P)
    x = sim.state.x
    m = 400
    sj, sx, sy = np.zeros(m, np.int64), np.zeros(m), np.zeros(m)
    seen = {True: 0, False: 0}
    for i in range(2 * sim.n_cells):
        q = quadrant_counts(i, x, sim.P, 2.0, sim.bin_start, sim.bin_elems, nbx, nby, sj, sx, sy)
        pairs = min(q[k] + q[(k + 1) % 4] for k in range(4))
        for md, mdo in ((0, -1), (1, -1), (3, -1), (1, 3), (1, 6)):
            want = min(q) > md and pairs > mdo  # mdo: the open side's pair bound
            got = quadrants_exceed(i, x, sim.P, 2.0, md, sim.bin_start, sim.bin_elems, nbx, nby,
                                   mdo)
            assert got == want, (i, q, md, mdo)
            seen[want] += 1
    assert seen[True] > 100 and seen[False] > 100


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 numba threads")
@pytest.mark.parametrize("periodic", [False, True])
@pytest.mark.parametrize("exit_rule", ["entry_lost", "balanced"])
def test_the_binned_detection_gives_the_flags_of_the_full_count(periodic, exit_rule):
    """The boundary pass (blocks of 3 x 3 bins, then the undecided alone) gives every element
    the ENTER bit of the full quadrant count, and the BALANCED bit where the exit rule reads
    it, on a sheet with holes and edges, walled or periodic, on 1 and 2 threads."""
    from epifinger.step import neighbours as K
    from epifinger.rules.boundary import BALANCED, classify_open, quadrant_counts, ring_counts

    rng = np.random.default_rng(5)
    f, r = fill_region(0.0, 0.0, 30.0, 20.0, 1.0, 0.63, rng)
    c = 0.5 * (f + r)
    keep = ((np.hypot(c[:, 0] - 12, c[:, 1] - 10) > 3.0)
            & (np.hypot(c[:, 0] - 24, c[:, 1] - 14) > 1.5) & (rng.random(len(c)) > 0.05))
    cfg = config(box={"width": 30.0, "height": 30.0, "strip_height": 29.0,
                      "periodic_x": periodic},
                 boundary={"enabled": True, "exit_rule": exit_rule})
    for threads in (1, 2):
        sim = make_sim(cfg, f[keep] + [0.0, 2.0], r[keep] + [0.0, 2.0], wall_top=False,
                       threads=threads)
        sim.advance(3)
        s, n = sim.state, sim.n_cells
        sim.state.ctype[: n] = REGULAR
        sim.update_phenotypes(cable=False)
        got = sim.bflags[: 2 * n].copy()
        nbx, nby = K.grid_shape(sim.P)
        m = 400
        sj, sx, sy = np.zeros(m, np.int64), np.zeros(m), np.zeros(m)
        bc = cfg.boundary
        entering = 0
        assert bc.max_deficient_open >= 0  # the default: the open side is part of the rule
        for i in range(2 * n):
            q = (quadrant_counts(i, s.x, sim.P, bc.R_nei, sim.bin_start, sim.bin_elems, nbx,
                                 nby, sj, sx, sy)
                 + ring_counts(i, s.x, sim.P, bc.R_nei, sim.bin_start, sim.bin_elems, nbx, nby))
            xi, yi = s.x[i]

            def near(d):
                return yi < d or (not periodic and (xi < d or xi > 30.0 - d))
            # walls are not open space (walls_open = false): no entry within R_nei of a wall,
            # no open side within 2 R_nei
            want = classify_open(*q, bc.entry_one, bc.entry_two, bc.exit_balance,
                                 bc.max_deficient, -1 if near(2 * bc.R_nei)
                                 else bc.max_deficient_open, bc.open_ratio,
                                 bc.open_entry_factor)
            if near(bc.R_nei):
                want &= ~ENTER
            assert (got[i] & ENTER) == (want & ENTER), (threads, i, q)
            if exit_rule == "balanced":
                assert (got[i] & BALANCED) == (want & BALANCED), (threads, i, q)
            entering += bool(want & ENTER)
        assert entering > 30


def _ring_reference(x, cell, R, periodic, lx):
    """Quadrant counts within R and in the ring R..2R of every element (numpy, all pairs)."""
    d = x[None, :, :] - x[:, None, :]
    if periodic:
        d[..., 0] -= lx * np.rint(d[..., 0] / lx)
    r2 = (d ** 2).sum(-1)
    other = cell[None, :] != cell[:, None]
    quad = np.where(d[..., 0] >= 0, np.where(d[..., 1] >= 0, 0, 1),
                    np.where(d[..., 1] < 0, 2, 3))
    q = np.stack([((r2 < R * R) & other & (quad == k)).sum(1) for k in range(4)], 1)
    f = np.stack([((r2 >= R * R) & (r2 < 4 * R * R) & other & (quad == k)).sum(1)
                  for k in range(4)], 1)
    return q, f


def _enters_reference(q, f, e1, e2, md, mdo, ratio, factor):
    """The entry rule, written out plainly: the SI's deficits with the guard, or, on an open
    side (the ring beyond two adjacent deficient quadrants at most ``ratio`` of the other two's),
    the pair deficit times ``factor`` with at most ``mdo`` elements in the two quadrants."""
    tot = q.sum()
    for ks in [[k] for k in range(4)] + [[k, (k + 1) % 4] for k in range(4)]:
        deficit = (tot - q[ks].sum()) / (4 - len(ks)) * len(ks) - q[ks].sum()
        e = e1 if len(ks) == 1 else e2
        if deficit >= e and (md < 0 or np.all(q[ks] <= md)):
            return True
        ring_open = f[ks].sum() <= ratio * (f.sum() - f[ks].sum())
        if (len(ks) == 2 and mdo >= 0 and deficit >= factor * e and q[ks].sum() <= mdo
                and ring_open):
            return True
    return False


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 numba threads")
@pytest.mark.parametrize("guard", [1, -1])
@pytest.mark.parametrize("periodic", [False, True])
def test_loose_cells_over_open_space_do_not_keep_an_edge_out_of_the_boundary(periodic, guard):
    """boundary.max_deficient_open: an edge element with loose cells in its deficient quadrants
    enters when the ring beyond them is open.  The pass gives every element the entry of a
    plain all-pairs reference, on 1 and 2 threads, and the laxer guard admits edge elements
    that the strict one keeps out, never an element of the bulk.  Without the guard
    (``max_deficient = -1``, the SI's literal test) the open side still applies."""
    rng = np.random.default_rng(11)
    f, r = fill_region(0.0, 0.0, 30.0, 16.0, 1.0, 0.63, rng)
    c = 0.5 * (f + r)
    keep = (np.hypot(c[:, 0] - 12, c[:, 1] - 8) > 2.5) & (rng.random(len(c)) > 0.05)
    f, r = f[keep], r[keep]
    # loose cells scattered just above the upper edge (y = 16)
    lc = np.column_stack([rng.uniform(1.0, 29.0, 14), rng.uniform(17.0, 18.5, 14)])
    ang = rng.uniform(0, 2 * np.pi, 14)
    u = 0.3 * np.column_stack([np.cos(ang), np.sin(ang)])
    f = np.vstack([f, lc + u]) + [0.0, 2.0]
    r = np.vstack([r, lc - u]) + [0.0, 2.0]
    R, mdo, ratio, factor = 2.0, 3, 0.5, 0.5
    entered = {}
    for open_guard in (-1, mdo):
        cfg = config(box={"width": 30.0, "height": 30.0, "strip_height": 29.0,
                          "periodic_x": periodic},
                     boundary={"enabled": True, "max_deficient_open": open_guard,
                               "max_deficient": guard, "open_ratio": ratio,
                               "open_entry_factor": factor})
        for threads in (1, 2):
            sim = make_sim(cfg, f, r, wall_top=False, threads=threads)
            sim.state.ctype[: sim.n_cells] = REGULAR
            sim.update_phenotypes(cable=False)
            n = sim.n_cells
            x = sim.state.x[: 2 * n]
            got = (sim.bflags[: 2 * n] & ENTER) > 0
            q, fr = _ring_reference(x, np.arange(2 * n) >> 1, R, periodic, 30.0)
            bc = cfg.boundary
            want = np.array([_enters_reference(q[i], fr[i], bc.entry_one, bc.entry_two,
                                               bc.max_deficient, open_guard, ratio, factor)
                             for i in range(2 * n)])
            def near(d):
                return (x[:, 1] < d) | (((x[:, 0] < d) | (x[:, 0] > 30.0 - d)) & (not periodic))
            # walls are not open space: no entry within R of a wall, no open ring within 2 R
            strict = np.array([_enters_reference(q[i], fr[i], bc.entry_one, bc.entry_two,
                                                 bc.max_deficient, -1, ratio, factor)
                               for i in range(2 * n)])
            want = np.where(near(2 * R), strict, want) & ~near(R)
            assert np.array_equal(got, want), (open_guard, threads, np.flatnonzero(got != want))
            entered[open_guard] = got
    extra = entered[mdo] & ~entered[-1]
    assert not np.any(entered[-1] & ~entered[mdo])
    x = sim.state.x[: 2 * sim.n_cells]
    edge = x[:, 1] > 2.0 + 16.0 - 2.0
    rim = np.hypot(x[:, 0] - 12.0, x[:, 1] - 10.0) < 2.5 + 2.0
    assert extra[edge].sum() >= (4 if guard >= 0 else 1), extra[edge].sum()
    assert np.all((edge | rim)[extra])  # the upper edge (or the hole's rim), never the bulk


@pytest.mark.parametrize("walls_open", [False, True])
def test_cells_along_a_wall_are_boundary_cells_only_if_walls_count_as_open(walls_open):
    rng = np.random.default_rng(2)
    f, r = fill_region(0.0, 0.0, 30.0, 10.0, 1.0, 0.63, rng)  # on the bottom and side walls
    cfg = config(box={"width": 30.0, "height": 40.0, "strip_height": 39.0},
                 boundary={"enabled": True, "walls_open": walls_open})
    sim = make_sim(cfg, f, r, wall_top=False)
    sim.update_phenotypes(cable=False)
    n = sim.n_cells
    c = 0.5 * (sim.state.x[0:2 * n:2] + sim.state.x[1:2 * n:2])
    b = sim.state.ctype[:n] == BOUNDARY
    at_wall = (c[:, 1] < 0.6) | (c[:, 0] < 0.6) | (c[:, 0] > 29.4)
    top = (c[:, 1] > 9.4) & (c[:, 0] > 2.5) & (c[:, 0] < 27.5)
    assert b[top].mean() > 0.6  # the open edge, either way
    if walls_open:
        assert b[at_wall].mean() > 0.5
    else:
        assert not np.any(b[at_wall])


def test_boundary_status_does_not_creep_into_the_bulk(tmp_path):
    """A released strip with boundary cells (and the cable): after 20 t0 the bulk, more than 4 l0
    from the front, the walls and the bottom, holds (almost) no boundary cell."""
    cfg = _released_strip(["leader.enabled=false"], until=20.0)
    run(cfg, tmp_path / "r", quiet=True)
    with gsd.hoomd.open(str(tmp_path / "r" / "trajectory.gsd")) as t:
        fr = t[-1]
    lx, ly = fr.configuration.box[:2]
    x = fr.particles.position[0::2, :2] + [lx / 2, ly / 2]
    typ = fr.particles.typeid[0::2]
    cols = np.clip((x[:, 0] / 2).astype(int), 0, int(lx / 2) - 1)
    top = np.full(int(lx / 2), -1.0)
    np.maximum.at(top, cols, x[:, 1])
    bulk = (x[:, 1] < top[cols] - 4) & (x[:, 1] > 4) & (x[:, 0] > 4) & (x[:, 0] < lx - 4)
    assert bulk.sum() > 100
    frac = np.mean(typ[bulk] == BOUNDARY)
    print(f'boundary cells in the bulk: {frac:.3f}')
    assert frac < 0.02
    assert np.sum(typ == BOUNDARY) > 8  # on the front


# --------------------------------------------------------------------------- cable links
def _links(points, types=None):
    """Cells of two elements at consecutive points (boundary cells unless ``types``), linked."""
    pts = np.asarray(points, float)
    cells = [(pts[2 * k], pts[2 * k + 1]) for k in range(len(pts) // 2)]
    cfg = config(box={"width": 40.0, "height": 40.0, "strip_height": 39.0},
                 cable={"enabled": True})
    sim = _sim(cfg, cells, types=types or [BOUNDARY] * len(cells))
    return sim, sim.update_phenotypes(boundary=False, cable=True)


def _pairs(sim):
    ne = sim.state.n_elements
    lk = sim.state.links[:ne]
    return {(i, int(k)) for i in range(ne) for k in lk[i] if k >= 0}


def _hidden(x, i, kept):
    """True if some two of i's links make an angle of 90 degrees or less."""
    v = [x[k] - x[i] for k in kept]
    return any(np.dot(v[a], v[b]) >= 0 for a in range(len(v)) for b in range(a + 1, len(v)))


def test_cable_links_on_a_line_join_neighbouring_cells():
    pts = [(5.0 + 0.8 * k, 20.0) for k in range(20)]
    sim, nl = _links(pts)
    pairs = _pairs(sim)
    assert all((k, i) in pairs for i, k in pairs)  # symmetric
    # the rear of cell c and the front of cell c + 1: 9 links along 10 cells, no partner link
    assert {(i, k) for i, k in pairs if i < k} == {(2 * c + 1, 2 * c + 2) for c in range(9)}
    assert nl == 9


def test_cable_links_on_a_circle_close_a_ring_and_none_is_hidden():
    m = 24
    ang = 2 * np.pi * np.arange(m) / m
    pts = np.column_stack([20 + 3.0 * np.cos(ang), 20 + 3.0 * np.sin(ang)])  # spacing 0.78
    sim, nl = _links(pts)
    x = sim.state.x[:m]
    lk = sim.state.links[:m]
    assert nl == m // 2  # ring: each cell to its two neighbours
    for i in range(m):
        kept = [k for k in lk[i] if k >= 0]
        assert len(kept) <= 3 and not _hidden(x, i, kept)
        assert all((k // 2) != (i // 2) for k in kept)


def test_cable_never_links_the_leader_or_the_tip():
    pts = [(5.0 + 0.8 * k, 20.0) for k in range(40)]
    types = [BOUNDARY] * 20
    types[10] = LEADER  # centre at x = 5 + 0.8 * 20.5 = 21.4: tip within 3 l0
    sim, nl = _links(pts, types)
    x = sim.state.x[:40]
    for i, k in _pairs(sim):
        for e in (i, k):
            assert e // 2 != 10 and abs(x[e, 0] - 21.4) >= 3.0
    assert nl > 0


def _link_positions(sim):
    x = sim.state.x
    return sorted(tuple(np.r_[sorted([tuple(x[i]), tuple(x[k])])].ravel())
                  for i, k in _pairs(sim) if i < k)


def test_cable_links_follow_their_elements_through_sort_and_division():
    pts = [(5.0 + 0.8 * k, 20.0) for k in range(20)]
    sim, nl = _links(pts)
    before = _link_positions(sim)
    sim.state.permute_cells(np.random.default_rng(5).permutation(sim.n_cells))
    assert _link_positions(sim) == before
    # a division: the old rear element (linked) moves to the new cell's slot with its links
    cfg = config(box={"width": 40.0, "height": 40.0, "strip_height": 39.0},
                 cell={"k_div": 1e5, "R_div": 0.7}, cable={"enabled": True})
    sim2 = _sim(cfg, [(pts[2 * k], pts[2 * k + 1]) for k in range(10)], types=[BOUNDARY] * 10)
    sim2.update_phenotypes(boundary=False, cable=True)
    before = np.array(_link_positions(sim2))
    rules_off(sim2)  # no phenotype pass in the step: only the division moves links
    sim2.advance(1)
    assert sim2.n_cells == 20
    after = np.array(_link_positions(sim2))
    assert after.shape == before.shape
    np.testing.assert_allclose(after, before, atol=0.01)  # the same pairs, moved by one step


# --------------------------------------------------------------------------- cable force
@pytest.mark.parametrize("form", [FORM_CONTRACTION, FORM_PRINTED])
def test_cable_force_is_minus_the_derivative_of_its_energy(form):
    f0, fe, R = 5.0, 0.12, 3.5
    if form == FORM_CONTRACTION:
        U = lambda r: intracellular_energy(r, f0, R, fe)  # noqa: E731  (the same law)
    else:
        U = lambda r: -f0 * math.log(R - r) - fe * math.log(r)  # noqa: E731
    for r in (0.3, 0.8, 1.5, 2.5, 3.2):
        h = 1e-6
        fd = -(U(r + h) - U(r - h)) / (2 * h)
        assert cable_force(r, f0, fe, R, form, 0.98) == pytest.approx(fd, rel=1e-6)


def test_cable_force_is_equal_and_opposite_and_enters_the_traction():
    cells = [((10.0, 20.0), (10.8, 20.0)), ((12.3, 20.0), (13.1, 20.0))]
    cfg = config(box={"width": 40.0, "height": 40.0, "strip_height": 39.0},
                 cable={"enabled": True})
    sim = _sim(cfg, cells, types=[BOUNDARY, BOUNDARY])
    rules_off(sim)
    sim.advance(1)  # v, T without any phenotype rule
    s = sim.state
    s.links[1, 0], s.links[2, 0] = 2, 1  # link 1-2, r = 1.5 - one step's motion
    v0, T0 = s.v[:4].copy(), s.T[:4].copy()
    from epifinger.engine import rule_parameters
    sim.rule_params = rule_parameters(cfg, sim.rules)
    sim.kernels.late_pass(sim.P, sim.tables, sim.R, s.arrays(), 4)
    r = np.hypot(*(s.x[2] - s.x[1]))
    f = cable_force(r, 5.0, 0.12, 3.5, FORM_CONTRACTION, 0.98)
    u = (s.x[2] - s.x[1]) / r
    dT = s.T[:4] - T0
    np.testing.assert_allclose(dT[1], -f * u, rtol=1e-9)  # contractile: 1 pulled toward 2
    np.testing.assert_allclose(dT[2], f * u, rtol=1e-9)
    np.testing.assert_allclose(dT[[0, 3]], 0.0, atol=0.0)
    np.testing.assert_allclose(dT.sum(0), 0.0, atol=1e-12)
    np.testing.assert_allclose(s.v[:4] - v0, dT / 3.0, rtol=1e-9, atol=1e-15)
    assert f < 0


# --------------------------------------------------------------------------- all off
def test_every_mechanism_off_is_bitwise_the_regular_cell_engine():
    """Against fingerprints of the same run made before the phenotype rules existed."""
    import json
    from make_regular_golden import final_arrays, fingerprints
    ref = json.loads((Path(__file__).parent / "data" / "regular_golden.json").read_text())
    assert fingerprints(final_arrays()) == ref


# --------------------------------------------------------------------------- events
def _frames(path):
    with gsd.hoomd.open(str(path)) as t:
        return [(float(f.log["time"][0]), np.asarray(f.particles.typeid[0::2]),
                 int(f.bonds.N or 0), f.log["particles/cell"][0::2].copy()) for f in t]


def test_events_remove_exactly_what_they_name_at_their_step(tmp_path):
    import json
    ev = [{"at": 1.25, "action": "remove_leaders", "forbid_radius": 6.0},
          {"at": 1.25, "action": "stop_leaders"},
          {"at": 2.0, "action": "remove_cable"}]
    cfg = _released_strip(["output.interval=0.25"], until=3.0).replace(events=ev)
    run(cfg, tmp_path / "r", quiet=True)
    frames = _frames(tmp_path / "r" / "trajectory.gsd")
    by_t = {round(t, 6): (typ, nb, tags) for t, typ, nb, tags in frames}
    # a frame at an event's step shows the state the steps made, before the event acts
    lead_before = by_t[1.25][0] == LEADER
    assert lead_before.sum() >= 1  # leaders were there just before
    for t in (1.5, 2.0, 3.0):
        assert not np.any(by_t[t][0] == LEADER)  # removed at 1.25 (seen in the next frame)
    assert by_t[2.0][1] > 0 and by_t[2.25][1] == 0 and by_t[3.0][1] == 0  # cable gone at 2.0
    assert np.any(by_t[3.0][0] == BOUNDARY)  # boundary cells stay
    s, _ = load_state(checkpoint_path(tmp_path / "r"))
    assert s.ints[I_REMOVED] == lead_before.sum() >= 1
    assert s.ints[25 - 2] == lead_before.sum()  # I_NZONES: one forbidden disk per leader
    summ = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert summ["phenotype"]["leaders_removed"] == lead_before.sum()
    assert [e["time"] for e in summ["phenotype"]["events_applied"]] == [1.25, 1.25, 2.0]
    assert summ["leaders_selected"] == s.ints[I_SELECTED]


def test_a_forbidden_disk_keeps_leaders_out(tmp_path):
    ev = [{"at": 0.0, "action": "forbid_leaders", "x": 20.0, "y": 14.0, "radius": 12.0}]
    cfg = _released_strip(["leader.max_leaders=0", "leader.exclusion_radius=3.0"],
                          until=1.0).replace(events=ev)
    run(cfg, tmp_path / "r", quiet=True)
    s, _ = load_state(checkpoint_path(tmp_path / "r"))
    n = s.n_cells
    lead = np.flatnonzero(s.ctype[:n] == LEADER)
    c = 0.5 * (s.x[2 * lead] + s.x[2 * lead + 1])
    assert len(lead) >= 1 and s.ints[I_SELECTED] >= 1
    # the disk leaves only x in [5, 8] and [32, 35] of the strip to leaders
    assert np.all(np.hypot(c[:, 0] - 20.0, c[:, 1] - 14.0) >= 12.0 - 0.1)


def test_gsd_bonds_are_the_cable_links(tmp_path):
    cfg = _released_strip(until=0.5)
    run(cfg, tmp_path / "r", quiet=True)
    s, _ = load_state(checkpoint_path(tmp_path / "r"))
    with gsd.hoomd.open(str(tmp_path / "r" / "trajectory.gsd")) as t:
        f = t[-1]
    assert f.bonds.types == ["cable"] and f.bonds.N == s.ints[I_NLINKS] > 0
    got = {tuple(p) for p in np.asarray(f.bonds.group)}
    ne = s.n_elements
    want = {(i, int(k)) for i in range(ne) for k in s.links[i] if k > i}
    assert got == want
    typ = np.asarray(f.particles.typeid)
    assert np.all(typ[np.asarray(f.bonds.group)] == BOUNDARY)


def test_a_phenotype_preset_prepares_the_same_strip_as_its_regular_base(tmp_path):
    """The rules act only after the release: `prepare s1` and `prepare paper` give one strip
    (here the small demo strip, with and without its phenotype rules)."""
    from epifinger.runner import prepare
    sets = ["prepare.relax_time=3.0"]
    prepare(load("demo", sets), tmp_path / "a", quiet=True)
    prepare(load("demo", sets + REGULAR_ONLY), tmp_path / "b", quiet=True)
    a, _ = load_state(tmp_path / "a" / "strip.npz")
    b, _ = load_state(tmp_path / "b" / "strip.npz")
    for k, v in a.to_arrays().items():
        np.testing.assert_array_equal(v, b.to_arrays()[k], err_msg=k)


def test_remove_boundary_event_makes_every_boundary_cell_regular_for_good(tmp_path):
    ev = [{"at": 1.0, "action": "remove_boundary"}]
    cfg = _released_strip(["leader.enabled=false"], until=2.0).replace(events=ev)
    run(cfg, tmp_path / "r", quiet=True)
    frames = _frames(tmp_path / "r" / "trajectory.gsd")
    by_t = {round(t, 6): (typ, nb) for t, typ, nb, _ in frames}
    assert np.any(by_t[1.0][0] == BOUNDARY) and by_t[1.0][1] > 0  # the frame before the event
    for t in (1.5, 2.0):
        assert not np.any(by_t[t][0] == BOUNDARY) and by_t[t][1] == 0
