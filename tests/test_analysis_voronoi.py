"""Generalized Voronoi picture and the GSD frame reader."""

import numpy as np
import pytest

from epifinger.analysis.frames import frame_from_arrays, open_trajectory, write_trajectory
from epifinger.analysis.voronoi import voronoi, voronoi_arrays, voronoi_bruteforce


def _random_cells(rng, n, Lx, Ly, lmax=1.5):
    p1 = rng.uniform([0, 0], [Lx, Ly], (n, 2))
    ang = rng.uniform(0, 2 * np.pi, n)
    length = rng.uniform(0, lmax, n)
    return p1, p1 + np.c_[np.cos(ang), np.sin(ang)] * length[:, None]


@pytest.mark.parametrize("seed", range(12))
@pytest.mark.parametrize("periodic", [False, True])
def test_labels_equal_brute_force(seed, periodic):
    rng = np.random.default_rng(seed)
    Lx, Ly = rng.uniform(4, 9), rng.uniform(3, 7)
    p1, p2 = _random_cells(rng, int(rng.integers(1, 40)), Lx, Ly)
    res = float(rng.choice([0.05, 0.1, 0.17]))
    dmax = float(rng.uniform(0.3, 1.2))
    v = voronoi_arrays(p1, p2, Lx, Ly, resolution=res, d_max=dmax, periodic_x=periodic)
    ref = voronoi_bruteforce(p1, p2, Lx, Ly, resolution=res, d_max=dmax, periodic_x=periodic)
    assert v.labels.shape == ref.shape
    np.testing.assert_array_equal(v.labels, ref)


def test_ties_go_to_lowest_index_and_segment_is_inside():
    # two identical cells: the lower index owns every pixel, as argmin does
    p1 = np.array([[2.0, 2.0], [2.0, 2.0]])
    p2 = np.array([[3.0, 2.0], [3.0, 2.0]])
    v = voronoi_arrays(p1, p2, 5.0, 4.0)
    assert set(np.unique(v.labels)) == {-1, 0}
    # D = 0 on the segment between the elements: pixels there belong to the cell with dmin ~ 0
    r, c = v.pixel_of(np.array([[2.55, 2.05]]))
    assert v.labels[r[0], c[0]] == 0 and v.dmin[r[0], c[0]] < 0.02
    # the tissue is the ellipse D < D_max: a point 0.3 beyond the end (D = 0.6) is in,
    # 0.5 beyond (D = 1.0) is out
    r, c = v.pixel_of(np.array([[3.35, 2.05], [3.55, 2.05]]))
    assert v.labels[r[0], c[0]] == 0 and v.labels[r[1], c[1]] == -1


def test_element_image_names_the_nearer_element():
    p1 = np.array([[1.0, 1.0]])
    p2 = np.array([[2.0, 1.0]])
    v = voronoi_arrays(p1, p2, 3.0, 2.0)
    x = v.x_centres()
    row = v.element[10]
    inside = v.labels[10] == 0
    assert np.all(row[inside & (x < 1.45)] == 0) and np.all(row[inside & (x > 1.55)] == 1)


def test_crop_band_matches_full_image():
    rng = np.random.default_rng(3)
    p1, p2 = _random_cells(rng, 30, 8.0, 8.0)
    full = voronoi_arrays(p1, p2, 8.0, 8.0)
    band = voronoi_arrays(p1, p2, 8.0, 8.0, y_range=(2.0, 5.0))
    np.testing.assert_array_equal(band.labels, full.labels[20:50])


def test_gsd_frame_round_trip_in_simulation_coordinates(tmp_path):
    p1 = np.array([[1.0, 0.5], [9.8, 3.0]])
    p2 = np.array([[1.6, 0.5], [10.3, 3.0]])  # second cell crosses x = Lx (periodic)
    vel = np.arange(8, dtype=float).reshape(4, 2)
    fr = frame_from_arrays(p1, p2, 10.0, 6.0, time=-2.5, step=7, vel=vel, traction=-vel,
                           cell_type=[2, 1], periodic_x=True, divisions=[[1.0, 2.0]],
                           bonds=[[0, 2]])
    path = write_trajectory(tmp_path / "trajectory.gsd", [fr])
    import gsd.hoomd

    with gsd.hoomd.open(str(path)) as f:
        raw = f[0]
        # HOOMD convention: the box is centred at the origin
        assert np.allclose(raw.particles.position[0, :2], [1.0 - 5.0, 0.5 - 3.0])
        assert list(raw.particles.types) == ["regular", "boundary", "leader"]
    with open_trajectory(tmp_path) as traj:
        g = traj[0]
    assert g.time == -2.5 and g.step == 7 and g.periodic_x
    np.testing.assert_allclose(g.p1, p1, atol=1e-5)
    np.testing.assert_allclose(g.p2[1], [10.3, 3.0], atol=1e-5)  # unwrapped next to p1
    np.testing.assert_allclose(g.vel, vel)
    np.testing.assert_allclose(g.traction, -vel)
    assert list(g.cell_type) == [2, 1]
    np.testing.assert_allclose(g.divisions, [[1.0, 2.0]])
    np.testing.assert_array_equal(g.bonds, [[0, 2]])
    # the periodic cell's pixels wrap around the seam
    v = voronoi(g)
    assert (v.labels[:, 0] == 1).any() and (v.labels[:, -1] == 1).any()


def test_time_lookup_and_errors(tmp_path):
    frames = [frame_from_arrays([[1.0, 1.0]], [[1.5, 1.0]], 4.0, 4.0, time=t) for t in (0, 10, 20)]
    write_trajectory(tmp_path / "trajectory.gsd", frames)
    with open_trajectory(tmp_path) as traj:
        np.testing.assert_allclose(traj.times, [0, 10, 20])
        assert traj.index_at(None) == 2 and traj.index_at(11) == 1
        with pytest.raises(ValueError, match="outside the run"):
            traj.index_at(100)
    (tmp_path / "empty").mkdir()
    with pytest.raises(FileNotFoundError, match="no trajectory"):
        open_trajectory(tmp_path / "empty")
    with pytest.raises(FileNotFoundError, match="no such folder"):
        open_trajectory(tmp_path / "missing")
