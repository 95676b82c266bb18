"""Cell shape (analysis/shape.py): lengths and orientations by hand, the shape fields on the
grid, and the panel that draws the cells as segments (render/shapes.py)."""

import math

import numpy as np
import pytest

from epifinger.analysis.fields import coarse_fields
from epifinger.analysis.frames import frame_from_arrays
from epifinger.analysis.shape import (cell_length, cell_orientation, nematic_angle, shape_grid,
                                      wrap_angle)

PI = math.pi


def _cells():
    """Five cells in a 10 x 6 box, periodic in x; front (p1) and rear (p2) by hand:
    0: front (2, 1), rear (1, 1): l = 1, theta = 0
    1: front (4, 3), rear (4, 1): l = 2, theta = pi/2, axis pi/2
    2: front (6, 1), rear (7, 2): l = sqrt 2, theta = -3pi/4, axis pi/4
    3: front (0.2, 4), rear (9.8, 4): across the seam, l = 0.4 (not 9.6), theta = 0
    4: front (5, 5), rear (5.6, 5): l = 0.6, theta = pi (not -pi), axis 0
    """
    p1 = [[2, 1], [4, 3], [6, 1], [0.2, 4], [5, 5]]
    p2 = [[1, 1], [4, 1], [7, 2], [9.8, 4], [5.6, 5]]
    return frame_from_arrays(p1, p2, 10.0, 6.0, periodic_x=True, cell_id=[10, 11, 12, 13, 14])


def test_lengths_and_orientations_by_hand():
    fr = _cells()
    np.testing.assert_allclose(cell_length(fr), [1, 2, math.sqrt(2), 0.4, 0.6])
    th = cell_orientation(fr)
    np.testing.assert_allclose(th, [0, PI / 2, -3 * PI / 4, 0, PI], atol=1e-12)
    np.testing.assert_allclose(nematic_angle(th), [0, PI / 2, PI / 4, 0, 0], atol=1e-12)
    df = fr.to_dataframe("cell")
    np.testing.assert_allclose(df.length, cell_length(fr))
    np.testing.assert_allclose(df.orientation, th)
    np.testing.assert_allclose(df.nematic_angle, nematic_angle(th))
    # the flagged front element decides the polarity: flag the second element of cell 1
    fr.front_element[2:4] = [False, True]
    assert cell_orientation(fr)[1] == pytest.approx(-PI / 2)
    assert nematic_angle(cell_orientation(fr))[1] == pytest.approx(PI / 2)  # same axis


def test_angle_ranges_and_a_collapsed_cell():
    t = np.array([-PI, -PI / 2, 0.0, PI / 2, PI, 3 * PI / 2, -3 * PI / 2])
    np.testing.assert_allclose(wrap_angle(t), [PI, -PI / 2, 0, PI / 2, PI, -PI / 2, PI / 2])
    np.testing.assert_allclose(nematic_angle(t), [0, PI / 2, 0, PI / 2, 0, PI / 2, PI / 2],
                               atol=1e-12)
    fr = frame_from_arrays([[3, 3]], [[3, 3]], 6.0, 6.0)  # both elements at one place
    assert cell_length(fr)[0] == 0.0 and np.isnan(cell_orientation(fr)[0])


def test_shape_fields_in_a_box_by_hand():
    """Boxes of 4 l0 from (0, 0) over the 10 x 6 box of _cells (3 x 2 boxes), by centres:
    box (0, 0) [x 0-4, y 0-4]: cell 0 (centre (1.5, 1)); box (1, 0): cells 1 (4, 2) and
    2 (6.5, 1.5); box (0, 1): cell 3 (centre 0 at the seam, y 4); box (1, 1): cell 4 (5.3, 5).
    Box (1, 0): mean length (2 + sqrt 2) / 2; axes pi/2 and pi/4: <exp 2i theta> =
    (-1 + i) / 2, S = sqrt 2 / 2, director = arg / 2 = 3pi/8."""
    fr = _cells()
    g = shape_grid(fr, 0.0, 0.0, 4.0, 3, 2)
    assert g["cells"].tolist() == [[1, 2, 0], [1, 1, 0]]
    assert g["length"][0, 1] == pytest.approx((2 + math.sqrt(2)) / 2)
    assert g["S"][0, 1] == pytest.approx(math.sqrt(2) / 2)
    assert g["director"][0, 1] == pytest.approx(3 * PI / 8)
    assert g["length"][0, 0] == pytest.approx(1.0) and g["S"][0, 0] == pytest.approx(1.0)
    assert g["length"][1, 0] == pytest.approx(0.4)
    assert np.isnan(g["length"][0, 2]) and np.isnan(g["S"][0, 2])
    # the same through coarse_fields (boxes of side 2 over 10 x 6: the cells of x 4-6, y 0-2:
    # cell 1's centre (4, 2) lies in the box x 4-6, y 2-4, cell 2's (6.5, 1.5) in x 6-8, y 0-2)
    f = coarse_fields(fr, grid=2.0)
    assert f.cells.sum() == 5 and f.cells[1, 2] == 1 and f.cells[0, 3] == 1
    assert f.length[1, 2] == pytest.approx(2.0) and f.director[1, 2] == pytest.approx(PI / 2)
    assert f.length[0, 3] == pytest.approx(math.sqrt(2))
    assert {"length", "S", "director", "cells"} <= set(f.variables())


def test_shape_variables_in_the_fields_files(tmp_path):
    import xarray as xr

    f = coarse_fields(_cells(), grid=2.0)
    nc, csv = f.write(tmp_path / "fields_t0")
    with xr.open_dataset(nc) as ds:
        assert ds["length"].attrs["units"] == "l0" and ds["director"].attrs["units"] == "rad"
        assert ds["S"].attrs["units"] == "1" and ds["cells"].dtype.kind == "i"
        np.testing.assert_allclose(ds["length"].values, f.length, equal_nan=True)
        for k in ("vx", "vy", "speed", "Tx", "Ty", "traction", "count"):  # still there
            assert k in ds
    head = csv.read_text().splitlines()[0].split(",")
    assert head[-4:] == ["length [l0]", "S [1]", "director [rad]", "cells [1]"]


def test_the_panel_draws_one_segment_per_cell_and_saves(tmp_path):
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    from epifinger.render.shapes import draw_cell_shapes, shape_cells

    fr = _cells()
    ax = draw_cell_shapes(None, fr)
    lc = [c for c in ax.collections if isinstance(c, LineCollection)]
    assert len(lc) == 1 and lc[0].get_gid() == "cell_shapes"
    segs = lc[0].get_segments()
    assert len(segs) == fr.n_cells == 5
    # each segment is its cell: the two elements about the centre (the seam's cell whole)
    for s, l in zip(segs, cell_length(fr)):
        assert np.hypot(*(s[0] - s[1])) == pytest.approx(l)
    np.testing.assert_allclose(lc[0].get_array(), cell_length(fr))
    np.testing.assert_allclose(segs[3], [[0.2, 4.0], [-0.2, 4.0]])  # centre wrapped to 0
    png = tmp_path / "shapes.png"
    ax.figure.savefig(png, dpi=60)
    assert png.stat().st_size > 1000
    plt.close(ax.figure)
    # a rectangle: the cells whose centre lies in it; a collapsed cell ringed in red
    fr2 = frame_from_arrays([[1, 1], [3, 1], [8, 8]], [[1.05, 1], [2, 1], [7, 8]], 10.0, 10.0)
    ax = draw_cell_shapes(None, fr2, extent=(0, 5, 0, 5))
    assert shape_cells(fr2, extent=(0, 5, 0, 5)).tolist() == [0, 1]
    lc = [c for c in ax.collections if isinstance(c, LineCollection)][0]
    assert len(lc.get_segments()) == 2
    rings = [c for c in ax.collections if c.get_gid() == "collapsed"][0]
    np.testing.assert_allclose(rings.get_offsets(), [[1.025, 1.0]])
    assert ax.get_xlim() == (0.0, 5.0)
    plt.close(ax.figure)


def test_cell_size_readings_by_hand():
    from epifinger.analysis.frame import TYPE_LEADER
    from epifinger.analysis.shape import cell_size_parts, cell_sizes

    # lengths 0.05 (collapsed, bulk), 0.7 and 0.8 (bulk), 0.2 and 0.4 (graded), 1.2 (a leader)
    lengths = np.array([0.05, 0.7, 0.8, 0.2, 0.4, 1.2])
    p1 = np.column_stack([np.arange(6) * 3.0 + 1.0, np.full(6, 5.0)])
    p2 = p1 + np.column_stack([lengths, np.zeros(6)])
    gc = np.array([0.0, 0.01, 0.04, 0.8, 0.6, 1.0])
    types = np.array([0, 0, 1, 0, 0, TYPE_LEADER])
    fr = frame_from_arrays(p1, p2, 20.0, 10.0, cell_type=types, g=np.repeat(gc, 2))
    r = cell_sizes(fr)
    assert r["cells"] == 6 and r["leaders"] == 1
    assert r["frac_below_0.1"] == pytest.approx(1 / 6)
    assert r["frac_below_0.3"] == pytest.approx(2 / 6)
    assert r["bulk_median"] == pytest.approx(0.7) and r["graded_median"] == pytest.approx(0.3)
    assert r["graded_over_bulk"] == pytest.approx(0.3 / 0.7)
    assert r["leader_min"] == pytest.approx(1.2) and r["leader_median"] == pytest.approx(1.2)
    assert cell_size_parts(r) == {"collapsed": False, "leader_min": True, "leader_median": True,
                                  "graded": False}


def test_leader_divisions_count_a_leader_mothers_divisions_only(tmp_path):
    from epifinger.analysis.claims import leader_divisions
    from epifinger.analysis.frame import TYPE_LEADER, write_trajectory
    from epifinger.analysis.frames import Trajectory

    def frame(t, tags, types, mothers=()):
        n = len(tags)
        p1 = np.column_stack([np.arange(n) * 2.0 + 1.0, np.full(n, 3.0)])
        fr = frame_from_arrays(p1, p1 + [0.7, 0.0], 20.0, 10.0, time=t, cell_id=tags,
                               cell_type=types, divisions=np.ones((len(mothers), 2)))
        fr.division_mother = np.asarray(mothers, np.int64)
        fr.division_daughter = np.arange(100, 100 + len(mothers))
        return fr

    L = TYPE_LEADER
    frames = [frame(0.0, [1, 2], [L, 0]),
              frame(1.0, [1, 2, 100], [L, 0, 0], mothers=[1]),        # the leader divides
              frame(2.0, [1, 2, 100, 101], [0, 0, 0, 0], mothers=[2]),  # a follower divides
              frame(3.0, [1, 2, 100, 101, 102], [0, 0, 0, 0, 0], mothers=[1])]  # 1 no longer leads
    path = write_trajectory(tmp_path / "t.gsd", frames)
    with Trajectory(path) as traj:
        assert leader_divisions(traj) == 1
        assert leader_divisions(traj, upto=0) == 0
