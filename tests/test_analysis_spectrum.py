"""The front's height spectrum (analysis/spectrum.py) against hand computations: single modes,
Parseval, both series, holes, refusals, and the trajectory's spectrum over time."""

import numpy as np
import pytest

from epifinger.analysis.spectrum import height_spectrum


def test_a_cosine_mode_of_a_walled_front_lands_in_its_mode_only():
    N, bw, A, n0 = 60, 1.0, 1.5, 5
    x = (np.arange(N) + 0.5) * bw  # bin centres over a span of L = 60 l0
    sp = height_spectrum(10.0 + A * np.cos(np.pi * n0 * x / (N * bw)), bw)
    assert sp.length == 60.0 and not sp.periodic
    assert sp.q[n0 - 1] == pytest.approx(np.pi * n0 / 60.0)
    assert sp.power[n0 - 1] == pytest.approx(A**2 / 2)
    assert np.delete(sp.power, n0 - 1).max() < 1e-20
    assert sp.variance == pytest.approx(A**2 / 2)


def test_a_fourier_mode_of_a_periodic_front_and_its_nyquist_mode():
    N, bw = 40, 0.5
    x = np.arange(N) * bw
    L = N * bw
    sp = height_spectrum(2.0 * np.sin(2 * np.pi * 3 * x / L), bw, periodic=True)
    assert sp.n.tolist() == list(range(1, 21)) and sp.q[2] == pytest.approx(2 * np.pi * 3 / L)
    assert sp.power[2] == pytest.approx(2.0) and np.delete(sp.power, 2).max() < 1e-20
    nyq = height_spectrum(np.tile([1.0, -1.0], N // 2), bw, periodic=True)
    assert nyq.power[-1] == pytest.approx(1.0) and nyq.power.sum() == pytest.approx(1.0)


@pytest.mark.parametrize("periodic", [False, True])
def test_the_powers_sum_to_the_variance(periodic):
    h = np.random.default_rng(3).normal(5.0, 2.0, 37)
    sp = height_spectrum(h, 1.0, periodic=periodic)
    assert sp.power.sum() == pytest.approx(np.var(h), rel=1e-12)
    assert sp.variance == pytest.approx(np.var(h), rel=1e-12)


def test_a_hole_is_filled_from_its_neighbours_and_too_few_bins_are_refused():
    h = np.array([1.0, 2.0, np.nan, 4.0, 5.0, 6.0])
    a = height_spectrum(h)
    b = height_spectrum(np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0]))
    assert np.allclose(a.power, b.power)
    with pytest.raises(ValueError, match="at least 4 bins"):
        height_spectrum([1.0, np.nan, 2.0, 3.0])
    with pytest.raises(ValueError, match="bin_width"):
        height_spectrum(np.ones(8), 0.0)


def test_the_trajectory_spectrum_over_time_and_the_analyze_key(tmp_path):
    from epifinger.analysis.cli import analyze_run
    from epifinger.analysis.frame import write_trajectory
    from epifinger.analysis.frames import Trajectory
    from epifinger.analysis.spectrum import front_spectrum
    from epifinger.analysis.synthetic import lattice_sheet

    # a walled front with wall margins of 5 l0: the span is x in [5, 55], and a cosine of mode
    # 4 over it (amplitude 3 l0; the lattice makes h a staircase, so the power is near 4.5)
    def front(amp):
        return lambda x: 20.0 + amp * np.cos(np.pi * 4 * (x - 5.0) / 50.0)

    frames = [lattice_sheet(60.0, 40.0, front(a), time=t) for a, t in ((0.0, 0.0), (3.0, 5.0))]
    path = write_trajectory(tmp_path / "trajectory.gsd", frames)
    with Trajectory(path) as traj:
        df = traj.height_spectrum()
        want = front_spectrum(traj[1])
    assert list(df.columns) == ["time", "n", "q", "power"]
    assert sorted(set(df.time)) == [0.0, 5.0]
    assert want.length == pytest.approx(50.0)
    assert int(want.n[np.argmax(want.power)]) == 4
    assert 0.7 * 4.5 < want.power.max() < 1.3 * 4.5
    flat = df[df.time == 0.0]
    assert flat.power.max() < 1e-3  # a flat lattice front has no roughness
    last = df[df.time == 5.0]
    assert np.allclose(last.power, want.power) and np.allclose(last.q, want.q)
    res = analyze_run(str(tmp_path), window=0.0)
    assert np.allclose(res["height_spectrum"]["power"], want.power, rtol=1e-3, atol=1e-6)
    assert res["cell_sizes"]["cells"] == frames[1].n_cells
