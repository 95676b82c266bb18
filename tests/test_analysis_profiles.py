"""Profiles on synthetic fields with known answers."""

import numpy as np
import pytest

from epifinger.analysis import claims
from epifinger.analysis.front import analyze_front
from epifinger.analysis.profiles import (
    binned_profile,
    division_depths,
    finger_coordinates,
    orientation,
    orientation_of,
    speed_profile,
    traction_longitudinal,
    traction_pattern,
    traction_transverse,
    velocity_field,
)
from epifinger.analysis.synthetic import gaussian_front, lattice_sheet

X0, YB, A, SIG = 30.0, 15.3, 12.0, 3.0


def _finger(velocity=None, traction=None):
    h = gaussian_front(YB, [(X0, A, SIG)])
    fr = lattice_sheet(60.0, 40.0, h, velocity=velocity, traction=traction,
                       leaders_at=[(X0, 26.5)])
    fa = analyze_front(fr)
    assert len(fa.fingers) == 1
    return fr, fa.fingers[0], fa.vimg


def test_binned_profile_means_counts_and_edges():
    p = binned_profile([0.0, 0.05, 0.15, 1.0, 2.0], [1.0, 3.0, 5.0, 7.0, 9.0], 2, 0.0, 1.0)
    np.testing.assert_allclose(p.centres, [0.25, 0.75])
    np.testing.assert_allclose(p.mean, [3.0, 7.0])  # 1.0 is in the last bin, 2.0 outside
    np.testing.assert_allclose(p.count, [3, 1])


def test_coordinates_d_and_s_span_the_finger():
    fr, f, vimg = _finger()
    fc = finger_coordinates(fr, f, vimg)
    assert fc["d"].min() < 0.1 and fc["d"].max() > 0.9
    assert fc["s"].min() < -0.35 and fc["s"].max() > 0.35
    # d is 1 - height above the base / length for a vertical finger
    y = fr.pos[fc["elements"], 1]
    length = np.hypot(*(f.tip - f.base))
    np.testing.assert_allclose(fc["d"], np.clip(1 - (y - f.base[1]) / length, 0, 1))
    # s is antisymmetric about the finger's middle
    x = fr.pos[fc["elements"], 0]
    assert np.all(np.sign(fc["s"][np.abs(x - X0) > 0.5]) == np.sign(x - X0)[np.abs(x - X0) > 0.5])


def test_linear_speed_ramp_gives_a_linear_decreasing_profile():
    # speed rises linearly with height: v = (0, a + b (y - y_b))
    a, b = 0.01, 0.004
    fr, f, vimg = _finger(velocity=lambda p: np.c_[np.zeros(len(p)), a + b * (p[:, 1] - YB)])
    prof = speed_profile(fr, f, vimg)
    fc = finger_coordinates(fr, f, vimg)
    span = np.hypot(*(f.tip - f.base))
    # each bin's mean speed is the ramp at the bin's mean height
    ok = prof.count > 0
    dbar = binned_profile(fc["d"], fc["d"], 10, 0, 1).mean
    expect = a + b * (f.base[1] + (1 - dbar) * span - YB)
    np.testing.assert_allclose(prof.mean[ok], expect[ok], rtol=1e-9)
    assert claims.speed_spearman(prof) == pytest.approx(-1.0)
    assert claims.tip_base_speed_ratio(prof) == pytest.approx(prof.mean[0] / prof.mean[-1])
    assert claims.passes_c5(prof)
    # a flat speed field fails C5
    fr2, f2, v2 = _finger(velocity=lambda p: np.c_[np.zeros(len(p)), np.full(len(p), a)])
    assert not claims.passes_c5(speed_profile(fr2, f2, v2))


def test_orientation_histogram_and_f30():
    ax = np.array([0.0, 1.0])
    along = orientation_of(np.tile([[0.1, 1.0]], (50, 1)), ax)
    assert along.f30 == 1.0 and along.sideways == 0.0 and along.n == 50
    sideways_vel = np.r_[np.tile([[1.0, 0.0]], (10, 1)), np.tile([[-1.0, 0.1]], (10, 1))]
    side = orientation_of(sideways_vel, ax)
    assert side.f30 == 0.0 and side.sideways == 1.0
    np.testing.assert_allclose(side.theta[:10], -90.0)  # +x is clockwise from +y
    rng = np.random.default_rng(0)
    ang = rng.uniform(-np.pi, np.pi, 60000)
    iso = orientation_of(np.c_[np.cos(ang), np.sin(ang)], ax)
    assert iso.f30 == pytest.approx(1 / 6, abs=0.01)
    assert iso.counts.sum() == iso.n and iso.edges[0] == -180 and iso.edges[-1] == 180
    # zero velocities are left out
    assert orientation_of(np.zeros((5, 2)), ax).n == 0
    # on a finger: velocities along +y are aligned with the axis
    fr, f, vimg = _finger(velocity=lambda p: np.c_[np.zeros(len(p)), np.ones(len(p))])
    assert orientation(fr, f).f30 == 1.0 and claims.passes_c6(fr, f)


def test_uniform_inward_traction():
    c = 0.3
    # traction points toward the finger's middle line x = X0 (on the substrate), zero on the line
    trac = lambda p: np.c_[-c * np.sign(p[:, 0] - X0), np.zeros(len(p))]  # noqa: E731
    fr, f, vimg = _finger(traction=trac)
    tt, tin = traction_transverse(fr, f, vimg)
    ok = tin.count > 0
    np.testing.assert_allclose(tin.mean[ok], c)
    np.testing.assert_allclose(tt.mean[tt.centres < -0.1], c)
    np.testing.assert_allclose(tt.mean[tt.centres > 0.1], -c)
    assert claims.T_in_edge(fr, f, vimg) == pytest.approx(c)
    assert claims.T_in_centre(fr, f, vimg) == pytest.approx(c)
    assert not claims.passes_c8(fr, f, vimg)  # the edge is not twice the centre
    # an outward traction gives negative T_in
    fr2, f2, v2 = _finger(traction=lambda p: -trac(p))
    assert claims.T_in_edge(fr2, f2, v2) == pytest.approx(-c)
    # inward traction only at the edges passes C8
    fr3, f3, v3 = _finger(traction=lambda p: trac(p) * (np.abs(p[:, 0] - X0) > 2.0)[:, None])
    assert claims.passes_c8(fr3, f3, v3)


def test_longitudinal_traction_sign_and_c7_metrics():
    c = 0.2
    fr, f, vimg = _finger(traction=lambda p: np.c_[np.zeros(len(p)), np.full(len(p), -c)])
    tl = traction_longitudinal(fr, f, vimg)
    np.testing.assert_allclose(tl.mean[tl.count > 0], c)  # pointing to the base: positive
    pat = traction_pattern(fr, f, vimg)
    np.testing.assert_allclose(pat["T_l"], c)
    # C7's shape: large at the tip, slightly negative with a minimum mid-finger
    d = np.linspace(0.05, 0.95, 10)
    prof = binned_profile(d, np.where(d < 0.1, 3.0, -0.5 * np.sin(np.pi * d)), 10, 0, 1)
    m = claims.T_l_tip_metrics(prof)
    assert m["tip"] == 3.0 and m["tip_is_max"] and m["d_min"] == pytest.approx(0.55)
    assert m["mid_mean"] < 0 and claims.passes_c7(prof)
    assert not claims.passes_c7(binned_profile(d, np.full(10, 1.0), 10, 0, 1))
    assert claims.profile_correlation(prof, prof) == pytest.approx(1.0)


def test_velocity_field_and_division_depths():
    fr, f, vimg = _finger(velocity=lambda p: np.c_[p[:, 0] * 0 + 1.0, 0.1 * p[:, 1]])
    field = velocity_field(fr, 2.0)
    ok = field["count"] > 0
    np.testing.assert_allclose(field["vx"][ok], 1.0)
    Y = np.broadcast_to(field["y"][:, None], field["vy"].shape)
    assert np.all(np.abs(field["vy"][ok] - 0.1 * Y[ok]) < 0.1 + 1e-9)
    fa = analyze_front(fr)
    dd = division_depths(np.array([[10.0, 5.0], [X0, 20.0]]), fa.front.col_x, fa.front.col_top)
    top_flat = fa.front.col_top[int(10.0 / fa.vimg.dx)]
    assert dd[0] == pytest.approx(top_flat - 5.0) and dd[0] > 9.0
    assert dd[1] > 6.0  # under the finger the front is higher
