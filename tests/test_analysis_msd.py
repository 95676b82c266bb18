"""Mean squared displacement of the cell centres (analysis/msd.py) against hand computations.

Every trajectory here is a few cells with prescribed centres; the numbers in the assertions are
worked out by hand in the comments.
"""

import numpy as np
import pandas as pd
import pytest

from epifinger.analysis.frames import frame_from_arrays, open_trajectory, write_trajectory
from epifinger.analysis.msd import local_exponent, mean_squared_displacement

L = 20.0
HALF = np.array([0.25, 0.0])  # each cell: two elements 0.5 l0 apart along x


def _frame(t, centres, tags, *, periodic=False, Lx=L):
    c = np.asarray(centres, float).reshape(-1, 2)
    return frame_from_arrays(c + HALF, c - HALF, Lx, L, time=t, cell_id=tags,
                             periodic_x=periodic)


def test_constant_velocity_is_ballistic_through_the_trajectory(tmp_path):
    """One cell at v = (0.5, 0.25) l0/t0, frames every 2 t0 written to a GSD file:
    MSD = |v|^2 lag^2 = 0.3125 lag^2 with all origins, alpha = 2."""
    v = np.array([0.5, 0.25])
    times = np.arange(0.0, 12.1, 2.0)
    frames = [_frame(t, [[2.0, 3.0] + v * t], [7]) for t in times]
    path = write_trajectory(tmp_path / "trajectory.gsd", frames)
    with open_trajectory(path) as traj:
        df = traj.msd()
    assert isinstance(df, pd.DataFrame)
    assert list(df.columns) == ["lag", "msd", "alpha", "n_pairs", "n_origins"]
    np.testing.assert_allclose(df.lag, [2, 4, 6, 8, 10, 12])
    np.testing.assert_allclose(df.msd, 0.3125 * df.lag ** 2, rtol=1e-6)  # float32 positions
    np.testing.assert_allclose(df.alpha, 2.0, atol=1e-6)
    # 7 frames: lag k dt has 7 - k origins, one cell each
    assert df.n_pairs.tolist() == [6, 5, 4, 3, 2, 1] == df.n_origins.tolist()
    with open_trajectory(path) as traj:  # max_lag and every
        short = traj.msd(max_lag=5.0)
        np.testing.assert_allclose(short.lag, [2, 4])
        every = traj.msd(every=2)  # frames t = 0, 4, 8, 12
        np.testing.assert_allclose(every.lag, [4, 8, 12])
        assert every.n_pairs.tolist() == [3, 2, 1]


def test_prescribed_displacements_by_hand():
    """Two cells, three frames at t = 0, 1, 2.
    A: (0,0) -> (1,0) -> (1,1);  B: (5,5) -> (5,5) -> (8,9).
    lag 1: A |(1,0)|^2 = 1, |(0,1)|^2 = 1; B 0, |(3,4)|^2 = 25 -> (1 + 1 + 0 + 25) / 4 = 6.75
    lag 2: A |(1,1)|^2 = 2; B 25 -> 27 / 2 = 13.5
    alpha: gradient of log MSD on log lag, two points: log(13.5 / 6.75) / log 2 = 1."""
    A = [[0, 0], [1, 0], [1, 1]]
    B = [[5, 5], [5, 5], [8, 9]]
    frames = [_frame(t, [A[t], B[t]], [0, 1]) for t in range(3)]
    df = mean_squared_displacement(frames)
    np.testing.assert_allclose(df.msd, [6.75, 13.5])
    assert df.n_pairs.tolist() == [4, 2]
    np.testing.assert_allclose(df.alpha, [1.0, 1.0])
    # the rows of a frame may come in any order: cells are followed by their tags
    shuffled = [_frame(t, [B[t], A[t]], [1, 0]) if t == 1 else frames[t] for t in range(3)]
    pd.testing.assert_frame_equal(mean_squared_displacement(shuffled), df)
    # a selection by tags: A alone, (1 + 1) / 2 = 1 and 2 / 1 = 2
    a = mean_squared_displacement(frames, cells=[0])
    np.testing.assert_allclose(a.msd, [1.0, 2.0])
    assert a.n_pairs.tolist() == [2, 1]
    # a region, evaluated at each origin: the cells with x < 3 there (A only)
    reg = mean_squared_displacement(frames, cells=lambda fr: fr.cell_centre[:, 0] < 3)
    pd.testing.assert_frame_equal(reg, a)


def test_a_daughter_counts_only_at_the_times_it_exists():
    """Tag 0 moves +1 in x per frame over t = 0..3; its daughter, tag 5, appears at t = 2 at
    (10, 0) and moves +2 in y per frame.
    lag 1: tag 0 at 3 origins (1 each), tag 5 at one (t = 2 -> 3: 4) -> (3 + 4) / 4 = 1.75
    lag 2: tag 0 at 2 origins (4 each), tag 5 none -> 4;  lag 3: tag 0 once (9) -> 9."""
    frames = []
    for t in range(4):
        cs, tags = [[float(t), 0.0]], [0]
        if t >= 2:
            cs.append([10.0, 2.0 * (t - 2)])
            tags.append(5)
        frames.append(_frame(t, cs, tags))
    df = mean_squared_displacement(frames)
    np.testing.assert_allclose(df.msd, [1.75, 4.0, 9.0])
    assert df.n_pairs.tolist() == [4, 2, 1]
    assert df.n_origins.tolist() == [3, 2, 1]


def test_drift_subtraction_removes_a_uniform_motion_exactly():
    """Three cells with fixed offsets r_i and a common motion U(t) = (0.7 t, -0.3 t^2): every
    displacement is U(t + tau) - U(t), the same for all, so with the drift subtracted
    MSD = 0; with the drift and a random walk w_i on top, the MSD of the walks about their own
    mean, by hand below."""
    rng = np.random.default_rng(3)
    base = np.array([[2.0, 2.0], [6.0, 3.0], [4.0, 8.0]])
    times = np.arange(6.0)
    walk = np.cumsum(rng.normal(0, 0.2, (6, 3, 2)), axis=0)

    def U(t):
        return np.array([0.7 * t, -0.3 * t ** 2])

    pure = [_frame(t, base + U(t), [0, 1, 2]) for t in times]
    raw = mean_squared_displacement(pure)
    want = [np.mean([np.sum((U(t + k) - U(t)) ** 2) for t in times[:-k]]) for k in range(1, 6)]
    np.testing.assert_allclose(raw.msd, want)
    np.testing.assert_allclose(mean_squared_displacement(pure, subtract_mean=True).msd, 0.0,
                               atol=1e-20)
    noisy = [_frame(t, base + U(t) + walk[i], [0, 1, 2]) for i, t in enumerate(times)]
    got = mean_squared_displacement(noisy, subtract_mean=True).msd.to_numpy()
    for k in range(1, 6):
        d = walk[k:] - walk[:-k]  # (origins, cells, 2): the drift U cancels by itself
        d = d - d.mean(axis=1, keepdims=True)
        assert got[k - 1] == pytest.approx(np.mean(np.sum(d ** 2, axis=-1)), rel=1e-9)
    # "selected": the drift of the selection only; one cell alone then has no motion left
    one = mean_squared_displacement(noisy, cells=[1], subtract_mean="selected")
    np.testing.assert_allclose(one.msd, 0.0, atol=1e-20)
    with pytest.raises(ValueError, match="subtract_mean"):
        mean_squared_displacement(noisy, subtract_mean="sheet")


def test_periodic_tracks_are_unwrapped_across_the_seam():
    """A cell moving +0.6 l0 per frame in a periodic box 2 l0 wide crosses the seam twice over
    six frames: MSD = (0.6 lag)^2, which the minimum image of the whole displacement would not
    give (lag 2: 1.2 l0 would read -0.8)."""
    frames = [_frame(t, [[(0.5 + 0.6 * t) % 2.0, 1.0]], [3], periodic=True, Lx=2.0)
              for t in range(6)]
    df = mean_squared_displacement(frames)
    np.testing.assert_allclose(df.msd, (0.6 * df.lag) ** 2, rtol=1e-12)
    np.testing.assert_allclose(df.alpha, 2.0)


def test_local_exponent_of_power_laws():
    lag = np.array([0.5, 1.0, 2.0, 5.0, 10.0])
    np.testing.assert_allclose(local_exponent(lag, 3 * lag), 1.0)  # diffusive
    np.testing.assert_allclose(local_exponent(lag, 0.1 * lag ** 2), 2.0)  # ballistic
    a = local_exponent(lag, np.array([0.0, 1.0, 4.0, 25.0, 100.0]))  # MSD 0: no exponent there
    assert np.isnan(a[0]) and np.allclose(a[1:], 2.0)
