"""Continuum front stability: closed forms against independent numerics (docs/CONTINUUM.md)."""

import math

import numpy as np
import pytest

from epifinger.continuum import (AlertParams, FrontParams, ParameterError, a1_critical,
                                 most_unstable, omega, threshold)
from epifinger.continuum import alert as al
from epifinger.continuum import compressible as cp
from epifinger.continuum import dispersion as ds
from epifinger.continuum import numerics as nm

P = FrontParams()
RTOL = 1e-8


def rel(a, b):
    return abs(a - b) / abs(b)


# ---------------------------------------------------------------- parameters
def test_defaults_are_the_papers_values():
    got = (P.mu, P.gamma, P.a0, P.b, P.D_f, P.alpha, P.L)
    assert got == (1e4, 1e3, 60.0, 100.0, 1e4, 10.0, 100.0)
    assert math.isclose(P.v0, math.sqrt(0.6))


@pytest.mark.parametrize("name,value", [("mu", -1.0), ("mu", 0.0), ("b", -2.0), ("L", 0.0),
                                        ("gamma", -1.0), ("D_f", float("nan")), ("alpha", -1.0)])
def test_bad_parameters_raise(name, value):
    with pytest.raises(ParameterError, match=name):
        FrontParams().with_overrides({name: value})


def test_params_frozen_and_unknown_name():
    with pytest.raises(AttributeError):
        P.mu = 3.0  # type: ignore[misc]
    with pytest.raises(ParameterError, match="unknown"):
        P.with_overrides(viscosity=1.0)
    with pytest.raises(ParameterError, match="eta"):
        AlertParams(eta=-1.0)


@pytest.mark.parametrize("q", [0.0, -0.1, float("inf")])
def test_bad_wavenumber_raises(q):
    with pytest.raises(ParameterError, match="q"):
        omega(q, 1.0)


# ---------------------------------------------------------------- a1 = 0 is stable
QGRID = np.logspace(-5, 2, 36)


@pytest.mark.parametrize(
    "kw", [dict(), dict(gamma=10.0), dict(mu=1e3, a0=5.0), dict(D_f=10.0, alpha=0.0)]
)
def test_a1_zero_stable_semi_infinite(kw):
    p = P.with_overrides(kw)
    w = ds.omega_semi_infinite(QGRID, 0.0, p)
    assert np.all(w < 0)
    assert all(nm.omega_det(q, 0.0, p).real < 0 for q in QGRID[::5])


@pytest.mark.parametrize("wall_f", ["zero", "flux"])
def test_a1_zero_stable_strip_and_full(wall_f):
    for q in QGRID[::3]:
        assert ds.omega_strip(q, 0.0, P, wall_f=wall_f).real < 0
        assert ds.omega_strip(q, 0.0, P, wall_f=wall_f, full=True).real < 0
    assert all(ds.omega_semi_infinite_full(q, 0.0, P).real < 0 for q in QGRID[::3])


def test_capillary_limit_large_q():
    # viscous half-space relaxation: omega -> -gamma q / (2 mu)
    q = 1e3
    assert rel(ds.omega_semi_infinite(q, 0.0, P), -P.gamma * q / (2 * P.mu)) < 1e-5


# ---------------------------------------------------------------- closed forms vs numerics
def qa_points(n, qlo, qhi, alo=-200.0, ahi=3000.0, seed=1):
    rng = np.random.default_rng(seed)
    qs = 10 ** rng.uniform(np.log10(qlo), np.log10(qhi), n)
    a1s = rng.uniform(alo, ahi, n)
    return list(zip(qs, a1s))


def test_semi_infinite_closed_form_matches_bc_determinant():
    pts = qa_points(60, 1e-4, 30.0)
    errs = [rel(ds.omega_semi_infinite(q, a, P), nm.omega_det(q, a, P)) for q, a in pts]
    assert max(errs) < RTOL


def test_literal_corrected_eq_S4_equals_real_form():
    q, a = np.logspace(-4, 1, 50), 321.0
    ratio = ds.omega_semi_infinite_literal(q, a, P).real / ds.omega_semi_infinite(q, a, P)
    assert np.max(np.abs(ratio - 1)) < 1e-10


def test_printed_eq_S4_is_wrong_for_nonzero_a1():
    """Erratum: the sign of the (q^2 + r3^2) F_A term in eq. (S4)."""
    q = np.array([0.01, 0.05, 0.1])
    wp = ds.omega_semi_infinite_printed(q, 200.0, P).real
    wn = np.array([nm.omega_det(x, 200.0, P).real for x in q])
    assert np.all(np.abs(wp / wn - 1) > 0.05)
    # ...and it is exact at a1 = 0 (the term is proportional to F_A)
    assert np.allclose(ds.omega_semi_infinite_printed(q, 0.0, P).real,
                       ds.omega_semi_infinite(q, 0.0, P), rtol=1e-12)


def test_semi_infinite_full_matches_determinant_root():
    pts = qa_points(20, 1e-3, 3.0, seed=2)
    errs = [rel(ds.omega_semi_infinite_full(q, a, P), nm.omega_det(q, a, P, full=True))
            for q, a in pts]
    assert max(errs) < RTOL


def test_strip_normal_modes_match_bc_determinant():
    pts = qa_points(50, 1e-3, 5.0, seed=3)
    for i, (q, a) in enumerate(pts):
        wf = "zero" if i % 2 else "flux"
        numeric = nm.omega_det(q, a, P, geometry="strip", wall_f=wf)
        assert rel(ds.omega_strip(q, a, P, wall_f=wf), numeric) < RTOL


def test_strip_normal_modes_match_chebyshev_eigenproblem():
    pts = qa_points(52, 2e-3, 0.5, seed=4)
    for i, (q, a) in enumerate(pts):
        wf = "zero" if i % 2 else "flux"
        numeric = nm.omega_chebyshev(q, a, P, wall_f=wf)
        assert rel(ds.omega_strip(q, a, P, wall_f=wf), numeric) < RTOL
    for i, (q, a) in enumerate(pts[:12]):
        wf = "zero" if i % 2 else "flux"
        assert rel(ds.omega_strip(q, a, P, wall_f=wf, full=True),
                   nm.omega_chebyshev(q, a, P, wall_f=wf, full=True)) < RTOL


def test_full_problem_differs_from_reduction_only_slightly():
    w_red = ds.omega_strip(0.01, 300.0, P)
    w_full = ds.omega_strip(0.01, 300.0, P, full=True)
    assert w_full != w_red and rel(w_full, w_red) < 1e-3


def test_strip_tends_to_semi_infinite():
    p = P.with_overrides(L=3000.0)
    for q in (0.05, 0.2, 1.0):
        assert rel(ds.omega_strip(q, 250.0, p), ds.omega_semi_infinite(q, 250.0, p)) < 1e-9


# ---------------------------------------------------------------- compressible
@pytest.mark.parametrize("kw", [dict(), dict(gamma=1.0), dict(mu=10.0, a0=500.0), dict(b=1.0)])
def test_compressible_paper_model_stable_for_all_q(kw):
    p = P.with_overrides(kw)
    q = np.logspace(-6, 3, 200)
    w = cp.omega_compressible(q, 0.0, p)
    assert np.all(w.real < 0) and np.all(np.abs(w.imag) <= 1e-12 * np.abs(w.real))
    for x in q[::25]:
        assert nm.omega_det(x, 0.0, p, compressible=True).real < 0


def test_compressible_closed_form_matches_bc_determinant():
    c4 = P.a0 / P.mu / 4  # avoid the double root at q^2 = a0 / (4 mu)
    pts = [(q, a) for q, a in qa_points(56, 1e-4, 20.0, seed=5) if abs(q * q / c4 - 1) > 1e-2]
    assert len(pts) >= 50
    errs = [rel(cp.omega_compressible(q, a, P), nm.omega_det(q, a, P, compressible=True))
            for q, a in pts]
    assert max(errs) < RTOL


def test_printed_compressible_roots_are_wrong():
    """Erratum: the printed roots use a0 where a0 / mu belongs."""
    q = np.array([0.01, 0.1, 1.0])
    exact = [nm.omega_det(x, 0.0, P, compressible=True).real for x in q]
    assert np.all(np.abs(cp.omega_compressible_printed(q, P).real / exact - 1) > 0.1)
    assert np.allclose(cp.omega_compressible(q, 0.0, P).real, exact, rtol=1e-10)


def test_compressible_variant_stable_for_every_q_and_a1():
    """The SI's compressible model (no f field): stable at every q and a1 tested, both
    geometries, and no threshold exists."""
    for q in np.logspace(-5, 1, 25):
        for a1 in (0.0, 40.0, 200.0, 1000.0, 1e4):
            assert omega(q, a1, P, compressible=True).real < 0
    for q in (1e-3, 0.05, 1.0):
        for a1 in (0.0, 500.0):
            assert omega(q, a1, P, geometry="strip", compressible=True).real < 0
    assert math.isinf(threshold(P, compressible=True).a1_critical)
    assert most_unstable(1e4, P, compressible=True).q_star is None


def test_compressible_with_coupling_has_a_longwave_threshold():
    """The extension that keeps a1 f in the compressible model is not always stable."""
    a1c0 = cp.a1_critical_longwave_compressible(P)
    assert rel(a1_critical(1e-7, P, compressible=True, couple_f=True), a1c0) < 1e-8
    assert omega(1e-3, 2 * a1c0, P, compressible=True, couple_f=True).real > 0
    assert omega(1e-3, 2 * a1c0, P, compressible=True).real < 0


# ---------------------------------------------------------------- Alert check
AP = AlertParams()


def test_alert_front_velocity_bounded_above():
    q = np.logspace(-8, 4, 2000) / AP.lam
    V = al.alert_front_velocity(q, AP)
    assert np.all(np.isfinite(V))
    assert V.max() <= al.alert_upper_bound(AP)
    assert V.max() > 0  # positive at small q, as the paper says
    assert abs(V[0]) < 1e-6 * V.max()
    qq = 1e6 / AP.lam
    assert rel(al.alert_front_velocity(qq, AP) / qq, -AP.gamma / AP.eta) < 1e-6


def test_alert_closed_form_matches_numerical_modes():
    q = np.logspace(-2, 1, 50) / AP.lam
    for x in q:
        v = al.alert_front_velocity(x, AP)
        assert rel(v, nm.alert_front_velocity_modes(x, AP)) < RTOL
        assert rel(v, al.alert_front_velocity_printed(x, AP)) < RTOL


# ---------------------------------------------------------------- thresholds
def bisect_a1(f, lo, hi, tol=1e-12):
    flo = f(lo)
    assert flo < 0 < f(hi)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if f(mid) < 0:
            lo = mid
        else:
            hi = mid
        if hi - lo < tol * hi:
            break
    return 0.5 * (lo + hi)


@pytest.mark.parametrize("q", [1e-4, 3e-3, 0.05, 0.3])
def test_threshold_bisection_on_numerics_equals_analytic(q):
    a_det = bisect_a1(lambda a: nm.omega_det(q, a, P).real, 0.0, 1e5)
    assert rel(a_det, a1_critical(q, P)) < RTOL
    a_full = bisect_a1(lambda a: nm.omega_det(q, a, P, full=True).real, 0.0, 1e5)
    assert rel(a_full, a1_critical(q, P)) < RTOL
    a_ch = bisect_a1(lambda a: nm.omega_chebyshev(q, a, P, wall_f="flux").real, 0.0, 1e5, tol=1e-10)
    assert rel(a_ch, a1_critical(q, P, geometry="strip", wall_f="flux")) < RTOL


def test_longwave_threshold():
    a0c = ds.a1_critical_longwave(P)
    r30 = (-P.v0 + math.sqrt(P.v0**2 + 4 * P.D_f * P.alpha)) / (2 * P.D_f)
    assert math.isclose(a0c, P.gamma * r30 / P.v0, rel_tol=1e-14)
    th = threshold(P)
    assert th.q_limit == 0.0 and th.a1_critical == a0c
    # a1c(q) decreases to the limit like sqrt(q): check the approach on the numerics
    qs = [1e-10, 1e-8, 1e-6]
    gaps = [bisect_a1(lambda a: nm.omega_det(q, a, P).real, 0.0, 1e4) / a0c - 1 for q in qs]
    assert all(g > 0 for g in gaps) and gaps[0] < 1e-3
    assert 5 < gaps[1] / gaps[0] < 20 and 5 < gaps[2] / gaps[1] < 20  # ~ sqrt(100) = 10


def test_strip_threshold_is_longwave_and_above_semi_infinite():
    for wf in ("zero", "flux"):
        th = threshold(P, geometry="strip", wall_f=wf)
        assert th.q_limit == 0.0
        a1c_short = a1_critical(0.01, P, geometry="strip", wall_f=wf)
        assert ds.a1_critical_longwave(P) < th.a1_critical < a1c_short


def test_most_unstable_mode_and_band():
    mu = most_unstable(200.0, P)
    assert mu.band[0] == 0.0 and mu.omega_star > 0
    q = np.linspace(0.5 * mu.q_star, 1.5 * mu.q_star, 201)
    w = np.array([nm.omega_det(x, 200.0, P).real for x in q])
    assert w.max() <= mu.omega_star * (1 + 1e-9)
    assert abs(q[np.argmax(w)] - mu.q_star) < 2 * (q[1] - q[0])
    assert abs(nm.omega_det(mu.band[1], 200.0, P).real) < 1e-12
    assert most_unstable(0.9 * ds.a1_critical_longwave(P), P).band is None
