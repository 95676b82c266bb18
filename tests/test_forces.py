"""Force contract: forces against energies, the adhesion minimum, Newton's third law, and the
compiled force pass against an independent brute-force implementation."""

import math

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from epifinger.step import laws as K

from helpers import config, make_sim, reference_forces, tissue

PAIR_CASES = [(0.7, 0.7), (1.1, 0.7), (0.9, 4.2), (1.1, 5.6), (0.8, 4.8)]


@pytest.mark.parametrize("rcc,fadh", PAIR_CASES)
def test_pair_force_is_minus_gradient_of_energy(rcc, fadh):
    h = 1e-6
    for r in np.linspace(0.05, rcc - 1e-3, 60):
        u = K.pair_energy
        fd = -(u(r + h, rcc, 0.75, fadh) - u(r - h, rcc, 0.75, fadh)) / (2 * h)
        assert K.pair_force(r, rcc, 0.75, fadh) == pytest.approx(fd, rel=1e-6, abs=1e-7)
    assert K.pair_force(rcc, rcc, 0.75, fadh) == 0.0
    assert K.pair_force(rcc + 0.1, rcc, 0.75, fadh) == 0.0


@pytest.mark.parametrize("rcc,fadh", PAIR_CASES)
def test_adhesion_minimum_is_minus_fadh_at_predicted_distance(rcc, fadh):
    rrep = 0.75 * rcc
    res = minimize_scalar(lambda r: K.pair_force(r, rcc, 0.75, fadh), bounds=(rrep, rcc),
                          method="bounded", options={"xatol": 1e-12})
    assert res.x == pytest.approx(rcc - (rcc - rrep) / math.sqrt(3), abs=1e-6)
    assert res.fun == pytest.approx(-fadh, rel=1e-9)
    # repulsive below R_rep, attractive between R_rep and R_cc, zero at R_rep
    assert K.pair_force(0.5 * rrep, rcc, 0.75, fadh) > 0
    assert K.pair_force(0.5 * (rrep + rcc), rcc, 0.75, fadh) < 0
    assert abs(K.pair_force(rrep, rcc, 0.75, fadh)) < 1e-12


def test_intracellular_force_is_minus_gradient_and_capped():
    h = 1e-6
    for l in np.linspace(0.05, 2.4, 50):
        fd = -(K.intracellular_energy(l + h, 0.9, 2.5, 0.02)
               - K.intracellular_energy(l - h, 0.9, 2.5, 0.02)) / (2 * h)
        assert K.intracellular_force(l, 0.9, 2.5, 0.02, 2.45) == pytest.approx(fd, rel=1e-6)
    capped = K.intracellular_force(2.49, 0.9, 2.5, 0.02, 2.45)
    assert capped == K.intracellular_force(2.45, 0.9, 2.5, 0.02, 2.45)
    assert math.isfinite(capped)


@pytest.mark.parametrize("periodic", [False, True])
def test_force_pass_matches_brute_force(periodic):
    """The compiled pass (neighbour list, hoisted divisions) equals all-pairs numpy."""
    # the step limit off: on this unrelaxed tissue it would shorten the fastest moves (v)
    cfg = config(box={"width": 12.0, "height": 12.0, "strip_height": 8.0, "periodic_x": periodic},
                 engine={"step_limit": 0.0})
    sim = tissue(cfg, 0.0, 0.0, 12.0, 8.0, seed=3)
    sim.sort_cells()  # the sort due at step 0, done before the reference sees the order
    sim.state.motile[: sim.n_cells : 3] = 1  # a mix of motile and non-motile cells
    sim.state.front[: sim.n_cells : 2] = 1
    F, m, v = reference_forces(cfg, sim)
    sim.advance(1)
    n = sim.state.n_elements
    np.testing.assert_allclose(sim.state.T[:n], F, rtol=1e-9, atol=1e-10)
    np.testing.assert_allclose(sim.state.m[:n], m, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(sim.state.v[:n], v, rtol=1e-9, atol=1e-10)


def test_newton_third_law_total_traction_of_free_tissue_is_zero():
    """Away from walls, the sum of T = xi v - m is the sum of pair forces: zero to round-off."""
    cfg = config(box={"width": 30.0, "height": 30.0, "strip_height": 29.0})
    sim = tissue(cfg, 8.0, 8.0, 14.0, 14.0, seed=1)
    sim.state.motile[: sim.n_cells : 2] = 1
    for _ in range(5):
        sim.advance(20)
        s = sim.state
        n = s.n_elements
        assert s.x[:n].min() > 1.0 and s.x[:n].max() < 29.0  # touches no wall
        total = s.T[:n].sum(0)
        scale = np.abs(s.T[:n]).sum()
        assert np.all(np.abs(total) <= 1e-12 * scale), (total, scale)
        # and T = xi v - m element by element
        np.testing.assert_allclose(s.T[:n], cfg.cell.xi * s.v[:n] - s.m[:n], atol=1e-12)


def test_pair_forces_are_antisymmetric_for_two_cells():
    cfg = config(box={"width": 10.0, "height": 10.0, "strip_height": 9.0})
    f = np.array([[5.0, 5.0], [5.6, 5.3]])
    r = np.array([[4.6, 4.9], [6.0, 5.6]])
    sim = make_sim(cfg, f, r)
    sim.advance(1)
    T = sim.state.T[:4]
    np.testing.assert_allclose(T.sum(0), 0.0, atol=1e-14)
    assert np.abs(T).max() > 0.1  # the cells do interact
