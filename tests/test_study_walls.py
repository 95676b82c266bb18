"""studies/walls.py on a sheet built by hand: the climb at a wall, a detached cell, a hole, a
boundary cell deep in the sheet and one by the hole (issue 34)."""

import sys
from pathlib import Path

import numpy as np

from epifinger.analysis.frame import frame_from_arrays

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "studies"))
import walls  # noqa: E402


def sheet(periodic=False):
    """A 50 x 30 box, cells on a 1 l0 lattice below y = 10, a column of them up the right wall
    to y = 16, no cells within 2 l0 of (25, 5) (a hole), one loose cell at (25, 22)."""
    xs, ys = np.meshgrid(np.arange(50) + 0.5, np.arange(10) + 0.5)
    c = np.column_stack([xs.ravel(), ys.ravel()])
    c = c[np.hypot(c[:, 0] - 25.0, c[:, 1] - 5.0) > 2.0]
    column = np.column_stack([np.full(6, 49.5), np.arange(10, 16) + 0.5])
    c = np.vstack([c, column, [[25.0, 22.0]]])
    ctype = np.zeros(len(c), int)
    deep = int(np.argmin(np.hypot(c[:, 0] - 10.5, c[:, 1] - 3.5)))  # 6.5 l0 under the front
    by_hole = int(np.argmin(np.hypot(c[:, 0] - 22.5, c[:, 1] - 5.5)))
    ctype[[deep, by_hole]] = 1
    d = np.array([0.15, 0.0])
    return frame_from_arrays(c + d, c - d, 50.0, 30.0, time=610.0, cell_type=ctype,
                             periodic_x=periodic)


def test_the_walls_measures_of_a_sheet_by_hand():
    r = walls.measure(sheet())
    assert r["cells"] == 50 * 10 - 12 + 6 + 1  # 12 lattice sites within 2 l0 of the hole centre
    assert 9.5 <= r["front"] <= 10.5
    # the column: elements up to y = 15.5 at the right wall, the left wall at the front
    assert abs(r["R_top"] - 15.5) < 1e-6 and abs(r["L_top"] - 9.5) < 1e-6
    assert abs(r["R_climb"] - (15.5 - r["front"])) < 1e-9
    assert r["detached"] == 1 and r["det_wall"] == 0 and r["clusters"] == 1
    assert r["holes"] == 1 and r["holes_wall"] == 0 and r["holes_lead"] == 0
    # (the kept sites nearest the centre are 2.1-2.5 l0 from it: the hole is inside that disk)
    assert 2.0 < r["hole_area"] < np.pi * 2.5**2
    assert r["bnd"] == 2 and r["b_wall"] == 0
    assert r["b_deep"] == 2 and r["b_hole"] == 1


def test_a_periodic_sheet_has_no_walls():
    r = walls.measure(sheet(periodic=True))
    assert np.isnan(r["L_top"]) and np.isnan(r["R_climb"])
    assert r["det_wall"] == 0 and r["b_wall"] == 0
    assert r["holes"] == 1 and r["detached"] == 1


def test_clusters_join_a_cells_own_elements():
    # two cells whose elements are 3 l0 apart (beyond contact), far from each other: one
    # cluster each, the larger labelled 0 (ties: the first)
    pos = np.array([[0.0, 0.0], [3.0, 0.0], [10.0, 0.0], [13.0, 0.0], [13.5, 0.0], [14.0, 0.0]])
    lab = walls.clusters(pos, 30.0, False, 1.2)
    assert list(lab) == [1, 0, 0]
