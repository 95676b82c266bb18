"""The hard core (rules/core.py): its law against its energy, the step against an independent
reference, an isolated cell's steady length against theory, on by default and bit for bit the
SI's law when off, and the Config's guard on daughters born inside it."""

import copy

import numpy as np
import pytest
from scipy.optimize import brentq

from epifinger.engine import Simulation
from epifinger.params import ConfigError
from epifinger.step import laws, terms

from helpers import config, isolated_cells, make_sim, reference_forces, tissue

CORE = {"core": "linear", "core_scale": "fixed", "l_core": 0.3, "k_core": 300.0,
        "division_min_radius": 0.3, "division_radius": 0.4, "l_core_leader": 0.0}
#: the SI's literal intracellular law, with its daughters 0.02-0.1 l0 apart
SI = {"core": "none", "division_min_radius": 0.02, "division_radius": 0.1}


@pytest.mark.parametrize("l", [0.01, 0.1, 0.2, 0.29, 0.31, 0.8])
def test_core_force_is_minus_the_derivative_of_its_energy(l):
    h = 1e-6
    fd = -(laws.core_energy(l + h, 0.3, 300.0) - laws.core_energy(l - h, 0.3, 300.0)) / (2 * h)
    assert laws.core_force(l, 0.3, 300.0) == pytest.approx(fd, rel=1e-6, abs=1e-9)
    assert (laws.core_force(l, 0.3, 300.0) > 0) == (l < 0.3)


def _squeezed(cfg):
    """A tissue whose every third cell is squeezed to 0.05-0.25 l0 (inside the core)."""
    sim = tissue(cfg, 0.0, 0.0, 12.0, 8.0, seed=4)
    s = sim.state
    rng = np.random.default_rng(2)
    for c in range(0, s.n_cells, 3):
        mid = 0.5 * (s.x[2 * c] + s.x[2 * c + 1])
        u = s.x[2 * c + 1] - s.x[2 * c]
        u /= np.hypot(*u)
        half = 0.5 * rng.uniform(0.05, 0.25)
        s.x[2 * c], s.x[2 * c + 1] = mid - half * u, mid + half * u
    sim.refresh()
    sim.update_phenotypes(boundary=False, cable=False)  # the neighbour list
    return sim


def _forces(sim):
    n = sim.state.n_elements
    sim._serial.force_pass(sim.P, sim.tables, sim.R, sim.state.arrays(), sim.scratch(), n)
    s = sim.state
    return s.T[:n].copy(), s.m[:n].copy(), s.v[:n].copy()


def test_the_step_with_the_core_matches_the_reference_forces():
    cfg = config(box={"width": 12.0, "height": 12.0, "strip_height": 8.0}, cell=CORE)
    sim = _squeezed(cfg)
    short = sim.state.clen[: sim.state.n_cells] < 0.3
    assert short.sum() >= 10
    F, m, v = _forces(sim)
    Fr, mr, vr = reference_forces(cfg, sim)
    np.testing.assert_allclose(F, Fr, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(v, vr, rtol=1e-9, atol=1e-9)
    # the core acts: without it the same tissue has other forces on the squeezed cells
    off = config(box={"width": 12.0, "height": 12.0, "strip_height": 8.0}, cell=SI)
    sim_off = _squeezed(off)
    F0, _, _ = _forces(sim_off)
    el = np.repeat(short, 2)
    assert np.hypot(*(F - F0)[el].T).min() > 10.0  # k_core (l_core - l) >= 15 F0 on each
    np.testing.assert_array_equal(F[~el], F0[~el])
    # Newton's third law within each squeezed cell: the core's two forces cancel
    dF = (F - F0).reshape(-1, 2, 2)[short]
    np.testing.assert_allclose(dF[:, 0], -dF[:, 1], rtol=1e-12, atol=1e-12)


def test_the_core_is_on_by_default_and_off_changes_no_bit():
    d = config()
    assert (d.cell.core, d.cell.core_scale, d.cell.l_core, d.cell.k_core) == \
        ("linear", "division", 0.45, 100.0)
    assert (d.cell.division_min_radius, d.cell.division_radius, d.engine.step_limit) == \
        (0.45, 0.5, 0.02)
    assert d.cell.l_core_leader == 1.1
    cfg = config(box={"width": 12.0, "height": 12.0, "strip_height": 8.0}, cell=SI)
    a = _squeezed(cfg)
    assert "core" in [r.name for r in a.rules]
    without = tuple(r for r in terms.registered() if r.name != "core")
    b = Simulation(cfg, copy.deepcopy(a.state), copy.deepcopy(a.rng), threads=1, rules=without)
    b.update_phenotypes(boundary=False, cable=False)
    Ta, _, va = _forces(a)
    Tb, _, vb = _forces(b)
    np.testing.assert_array_equal(Ta, Tb)
    np.testing.assert_array_equal(va, vb)
    a.advance(200)
    b.advance(200)
    n = a.state.n_elements
    np.testing.assert_array_equal(a.state.x[:n], b.state.x[:n])


def test_an_isolated_contracted_cell_rests_at_the_core_length_theory_gives():
    """A non-motile cell with a strong contraction: without the core it settles at 0.07 l0,
    with it where F(l) + k_core (l_core - l) + m_rear = 0."""
    box, f, r = isolated_cells(1, 0.6)
    cell = {"k_plus": 0.0, "k_div": 0.0, "f_contr": 60.0}
    c = config(box=box, cell={**cell, **SI}).cell

    def F(l):
        return -c.f_contr * l / (c.R_contr - l) + c.f_exp / l

    free = brentq(lambda l: F(l) + c.m_rear, 1e-4, c.R_contr - 1e-9)
    assert free < 0.1
    cfg = config(box=box, cell={**cell, **CORE})
    cored = brentq(lambda l: F(l) + laws.core_force(l, 0.3, 300.0) + c.m_rear, 1e-4, 0.3)
    sim = make_sim(cfg, f, r)
    sim.advance(int(50 / cfg.run.dt))
    assert sim.state.clen[0] == pytest.approx(cored, rel=1e-6)
    assert 0.2 < cored < 0.3
    sim_free = make_sim(config(box=box, cell={**cell, **SI}), f, r)
    sim_free.advance(int(50 / cfg.run.dt))
    assert sim_free.state.clen[0] == pytest.approx(free, rel=1e-6)


def test_a_core_with_daughters_born_inside_it_is_refused():
    with pytest.raises(ConfigError, match="division_min_radius.*l_core"):
        config(cell={"core": "linear", "division_min_radius": 0.3})
    with pytest.raises(ConfigError, match="division_min_radius.*l_core"):
        config(cell={"l_core": 0.48})  # the default daughters (0.45-0.5 l0) inside it
    # no annulus fits outside a core of 0.5 l0 or more (division_radius <= 0.5): said so,
    # rather than suggesting daughters that are refused in turn
    with pytest.raises(ConfigError, match=r"cell.l_core = 0.5 must be < 0.5"):
        config(cell={"l_core": 0.5, "division_min_radius": 0.5, "division_radius": 0.5})
    assert config(cell={"l_core": 0.45, "division_min_radius": 0.45}).cell.l_core == 0.45
    with pytest.raises(ConfigError, match="cell.core"):
        config(cell={"core": "hard"})
    assert config(cell=CORE).cell.core == "linear"


def _typed(cfg):
    """The squeezed tissue with a few leaders and graded g set by hand (the same in every
    config: the same seeds)."""
    sim = _squeezed(cfg)
    s = sim.state
    n = s.n_cells
    s.ctype[1:n:7] = 2  # leaders
    s.g[: 2 * n] = np.repeat(np.random.default_rng(5).uniform(0.0, 1.0, n), 2)
    sim.refresh()
    sim.update_phenotypes(boundary=False, cable=False)
    return sim


def _assert_extra_push(cfg_a, cfg_b, extra_of):
    """The step's forces and the stress's force model under cfg_b differ from those under
    cfg_a by the push apart ``extra_of(state, n)`` (per cell, along its axis), on the typed
    squeezed tissue."""
    from epifinger.analysis.frame import frame_from_arrays
    from epifinger.analysis.stress import ForceModel, interaction_forces

    a, b = _typed(cfg_a), _typed(cfg_b)
    s = b.state
    n = s.n_cells
    Fa, _, _ = _forces(a)
    Fb, _, _ = _forces(b)
    extra = extra_of(s, n)
    x = s.x[: 2 * n]
    u = (x[1::2] - x[0::2]) / s.clen[:n, None]  # from element 2c to 2c + 1
    dF = np.zeros((2 * n, 2))
    dF[0::2] = -extra[:, None] * u
    dF[1::2] = extra[:, None] * u
    np.testing.assert_allclose(Fb - Fa, dF, rtol=1e-9, atol=1e-9)
    fr = frame_from_arrays(x[0::2], x[1::2], 12.0, 12.0, cell_type=s.ctype[:n].copy(),
                           g=s.g[: 2 * n].copy(), time=-1.0)
    Ga = interaction_forces(fr, ForceModel.from_config(cfg_a))
    Gb = interaction_forces(fr, ForceModel.from_config(cfg_b))
    np.testing.assert_allclose(Gb - Ga, dF, rtol=1e-9, atol=1e-9)


BOX = {"width": 12.0, "height": 12.0, "strip_height": 8.0}
K = CORE["k_core"]


def test_the_core_scaled_by_the_division_threshold():
    """cell.core_scale = "division": a cell's core length is l_core R_div / R_div^0 (leader
    1.8, graded 0.9 + 0.9 g), in the step and in the stress's force model alike."""
    fixed = config(box=BOX, cell=CORE)
    scaled = config(box=BOX, cell={**CORE, "core_scale": "division"})

    def extra_of(s, n):  # by hand: k (l_c - l) - k (0.3 - l) on every cell shorter than l_c
        r_div = np.where(s.ctype[:n] == 2, 1.8, 0.9) + 0.9 * s.g[: 2 * n : 2]
        l_c = 0.3 * r_div / 0.9
        l = s.clen[:n]
        extra = K * np.clip(l_c - l, 0, None) - K * np.clip(0.3 - l, 0, None)
        assert (extra > 1.0).sum() >= 10 and (s.ctype[:n] == 2).sum() >= 3
        return extra

    _assert_extra_push(fixed, scaled, extra_of)
    assert scaled.cell.core_scale == "division" and config().cell.core_scale == "division"


@pytest.mark.parametrize("scale", ["fixed", "division"])
def test_a_leader_core_of_its_own(scale):
    """cell.l_core_leader > 0: every leader's core length is that value, whatever the scale
    gives the other cells (which keep theirs), in the step and in the stress's force model."""
    base = config(box=BOX, cell={**CORE, "core_scale": scale})
    own = config(box=BOX, cell={**CORE, "core_scale": scale, "l_core_leader": 1.1})

    def extra_of(s, n):
        lead = s.ctype[:n] == 2
        r_div = np.where(lead, 1.8, 0.9) + 0.9 * s.g[: 2 * n : 2]
        l_base = 0.3 * r_div / 0.9 if scale == "division" else np.full(n, 0.3)
        l = s.clen[:n]
        extra = np.where(lead, K * np.clip(1.1 - l, 0, None) - K * np.clip(l_base - l, 0, None),
                         0.0)
        assert (extra[lead] > 1.0).sum() >= 3
        return extra

    _assert_extra_push(base, own, extra_of)
    with pytest.raises(ConfigError, match=r"cell.l_core_leader"):
        config(cell={**CORE, "l_core_leader": -0.1})
