"""Velocity correlations C(r) and the correlation length xi_v (analysis/velcorr.py).

Hand-built frames with known velocity fields on a square lattice of spacing 1 l0; the bins are
0.3 l0 wide, so that the lattice's distances 1, sqrt 2, 2 fall inside the bins
(0.9, 1.2], (1.2, 1.5], (1.8, 2.1] (centres 1.05, 1.35, 1.95), never on an edge.
"""

import math

import numpy as np
import pytest

from epifinger.analysis.frames import frame_from_arrays, open_trajectory, write_trajectory
from epifinger.analysis.velcorr import (correlation_length, velocity_correlation,
                                        velocity_correlation_at)

N = 10  # 10 x 10 cells


def _lattice(v_cell, *, periodic=False, n=N, time=0.0):
    xs, ys = np.meshgrid(np.arange(n) + 0.5, np.arange(n) + 0.5)
    c = np.c_[xs.ravel(), ys.ravel()]
    vel = np.repeat(np.asarray(v_cell, float).reshape(-1, 2), 2, axis=0)
    return frame_from_arrays(c + [0.2, 0.0], c - [0.2, 0.0], float(n), float(n), vel=vel,
                             periodic_x=periodic, time=time)


def _checker(n=N):
    i, j = np.divmod(np.arange(n * n), n)
    return np.where((i + j) % 2 == 0, 1.0, -1.0)


def _row(res, r):
    return int(np.argmin(np.abs(res.r - r)))


def test_a_uniform_velocity_is_correlated_everywhere():
    """Without the mean subtracted, every pair's v_i . v_j / <|v|^2> is 1."""
    fr = _lattice(np.tile([0.3, -0.1], (N * N, 1)))
    res = velocity_correlation(fr, dr=0.3, r_max=6.0, subtract_mean=False)
    filled = res.n_pairs > 0
    np.testing.assert_allclose(res.C[filled], 1.0)
    assert res.C[0] == 1.0 and res.r[0] == 0.0 and res.n_pairs[0] == N * N
    assert math.isnan(res.xi)  # C never falls below 1/e
    # with the mean subtracted there is no fluctuation left: no correlation to normalise
    assert np.isnan(velocity_correlation(fr, dr=0.3, r_max=6.0).C).all()


def test_alternating_signs_anticorrelate_at_the_lattice_spacing():
    """v = (+-1, 0) on a checkerboard, plus a uniform (0.5, 0.2) that the mean removes:
    neighbours at 1 l0 have opposite signs (C = -1), diagonal ones at sqrt 2 and next ones at
    2 l0 the same sign (C = +1). xi by hand: from (0, 1) to (1.05, -1), C = 1/e at
    r = 1.05 (1 - 1/e) / 2."""
    s = _checker()
    fr = _lattice(np.c_[s + 0.5, 0.2 + 0 * s])
    res = velocity_correlation(fr, dr=0.3, r_max=3.0)
    np.testing.assert_allclose(res.mean_velocity, [0.5, 0.2])
    assert res.C[_row(res, 1.05)] == pytest.approx(-1.0)
    assert res.C[_row(res, 1.35)] == pytest.approx(1.0)
    assert res.C[_row(res, 1.95)] == pytest.approx(1.0)
    # pairs by hand: 2 n (n - 1) neighbours at 1 l0, 2 (n - 1)^2 diagonals
    assert res.n_pairs[_row(res, 1.05)] == 2 * N * (N - 1)
    assert res.n_pairs[_row(res, 1.35)] == 2 * (N - 1) ** 2
    assert np.isnan(res.C[_row(res, 0.45)])  # no pair below 1 l0
    assert res.xi == pytest.approx(1.05 * (1 - math.exp(-1)) / 2)
    df = res.to_dataframe()
    assert list(df.columns) == ["r", "C", "n_pairs"] and len(df) == res.r.size


def test_periodic_distances_use_the_minimum_image():
    """Periodic in x: the cells of the first and last column are neighbours (1 l0 apart across
    the seam), 2 n more pairs at 1 l0 (n of them across the seam, the ring closing), and with
    an even n the checkerboard is still alternating across it: C(1) = -1."""
    s = _checker()
    res = velocity_correlation(_lattice(np.c_[s, 0 * s], periodic=True), dr=0.3, r_max=3.0)
    assert res.n_pairs[_row(res, 1.05)] == 2 * N * (N - 1) + N
    assert res.C[_row(res, 1.05)] == pytest.approx(-1.0)


def test_independent_random_velocities_are_uncorrelated():
    rng = np.random.default_rng(12)
    n = 30
    fr = _lattice(rng.normal(0, 1, (n * n, 2)), n=n)
    res = velocity_correlation(fr, dr=0.3, r_max=6.0)
    filled = (res.n_pairs > 0) & (res.r > 0)
    # each bin holds >= 1350 pairs: C = 0 within a few 1 / sqrt(pairs) (0.03)
    assert res.n_pairs[filled].min() > 1300
    assert np.abs(res.C[filled]).max() < 0.1
    assert res.xi < 1.05  # gone by the first neighbours


def test_brute_force_pairs_and_the_cells_left_out():
    """C(r) equals the sum over all pairs, with cells without a velocity (nan) left out."""
    rng = np.random.default_rng(5)
    p = rng.uniform(0, 8, (60, 2))
    v = rng.normal(0, 1, (60, 2)) + 0.5 * p  # correlated: v grows with position
    v[[3, 17]] = np.nan
    vel = np.repeat(v, 2, axis=0)
    fr = frame_from_arrays(p + [0.1, 0], p - [0.1, 0], 8.0, 8.0, vel=vel)
    res = velocity_correlation(fr, dr=0.5, r_max=4.0)
    ok = np.isfinite(v[:, 0])
    q, w = p[ok], v[ok] - v[ok].mean(axis=0)
    d = np.hypot(*(q[:, None] - q[None]).transpose(2, 0, 1))
    dot = w @ w.T
    var = np.mean(np.sum(w ** 2, axis=1))
    iu = np.triu_indices(len(q), 1)
    for k in range(1, res.r.size):
        lo, hi = (k - 1) * 0.5, k * 0.5
        m = (d[iu] > lo) & (d[iu] <= hi)
        assert res.n_pairs[k] == m.sum()
        if m.any():
            assert res.C[k] == pytest.approx(dot[iu][m].mean() / var, rel=1e-9)
    assert res.n_cells == 58
    # a selection of rows: the first 30 cells only
    sub = velocity_correlation(fr, dr=0.5, r_max=4.0, cells=np.arange(30))
    assert sub.n_cells == 30 - 2


def test_correlation_length_interpolates_and_skips_empty_bins():
    e = math.exp(-1)
    assert correlation_length([0, 1, 2, 3], [1.0, 0.8, 0.2, 0.1]) == pytest.approx(
        1 + (0.8 - e) / 0.6)
    assert correlation_length([0, 1, 2, 3], [1.0, np.nan, 0.0, 0.1]) == pytest.approx(
        0 + (1 - e) / 1.0 * 2)
    assert math.isnan(correlation_length([0, 1, 2], [1.0, 0.9, 0.5]))


def test_a_run_gives_it_from_the_windowed_velocities(tmp_path):
    """Frames 2 t0 apart whose cells are displaced by a checkerboard of +-0.2 l0 per frame in x
    (and whose stored velocities are 0): over the 2 t0 window the velocities are +-0.1 l0/t0,
    alternating, so C(1) = -1; at the first frame there is no window, hence no velocity."""
    s = _checker()
    frames = []
    for k, t in enumerate((0.0, 2.0)):
        fr = _lattice(np.zeros((N * N, 2)), time=t)
        fr.pos[:, 0] += np.repeat(0.2 * s * k, 2)
        frames.append(fr)
    path = write_trajectory(tmp_path / "trajectory.gsd", frames)
    with open_trajectory(path) as traj:
        res = velocity_correlation_at(traj, window=2.0, dr=0.3, r_max=3.0)
        assert res.window == 2.0 and res.time == 2.0
        assert res.C[_row(res, 1.05)] == pytest.approx(-1.0, abs=1e-5)
        first = velocity_correlation_at(traj, 0.0, window=2.0, dr=0.3, r_max=3.0)
        assert first.n_cells == 0 and np.isnan(first.C).all() and math.isnan(first.xi)
    with pytest.raises(ValueError, match="dr"):
        velocity_correlation(frames[0], dr=0.0)
