"""The front pipeline's shortcuts give what the plain scipy operations give, pixel for pixel.

Each shortcut (filling holes by labelling, the leaders' reach looked up in a window, labels of
the rows above a level only, the detached components' centroids, the cell-to-component
counts, the sheet without the census, the front alone) replaced a slower operation whose
result it must reproduce exactly: the claims' numbers must not move.
"""

import numpy as np
import pytest
from scipy import ndimage

from epifinger.analysis import front as F
from epifinger.analysis.synthetic import gaussian_front, lattice_sheet
from epifinger.analysis.voronoi import voronoi


def _masks(n=30, seed=5):
    rng = np.random.default_rng(seed)
    for trial in range(n):
        shape = tuple(int(v) for v in rng.integers(3, 60, 2))
        m = rng.random(shape) < rng.uniform(0.2, 0.8)
        if trial % 4 == 0:
            m = ndimage.binary_dilation(m, iterations=2)  # large sets with holes inside
        if trial % 5 == 0:
            m[:, 0] = False  # holes that reach the edge are not holes
        if trial % 7 == 0:
            m[:] = True
        if trial % 9 == 0:
            m[:] = False
        yield m


def test_fill_holes_is_ndimages():
    for m in _masks():
        np.testing.assert_array_equal(F._fill_holes(m), ndimage.binary_fill_holes(m))


@pytest.mark.parametrize("reach", [0, 1, 3, 8, 25])
def test_near_set_is_the_dilation_at_those_pixels(reach):
    rng = np.random.default_rng(reach)
    for m in _masks(seed=reach):
        m = m & (rng.random(m.shape) < 0.05)  # sparse: distances matter
        r = rng.integers(0, m.shape[0], 40)
        c = rng.integers(0, m.shape[1], 40)
        # (ndimage reads iterations=0 as "until nothing changes": reach 0 is the mask itself)
        grown = (ndimage.binary_dilation(m, structure=F._FOUR, iterations=reach) if reach
                 else m)
        np.testing.assert_array_equal(F._near_set(m, r, c, reach), grown[r, c])


def test_label_from_row_is_the_label_of_those_rows():
    for m in _masks():
        for j0 in (0, m.shape[0] // 3, m.shape[0] - 1, m.shape[0]):
            cleared = m.copy()
            cleared[:j0] = False
            want, n_want = ndimage.label(cleared, structure=F._FOUR)
            got, n_got = F._label_from_row(m, j0)
            assert n_got == n_want
            np.testing.assert_array_equal(got, want)
            # the boxes of the rows from j0 on (none when j0 is past the last row)
            boxes = ndimage.find_objects(got[j0:], max_label=n_got) if n_got else []
            assert [(b[0].start + j0, b[1].start) for b in boxes] == [
                (b[0].start, b[1].start) for b in ndimage.find_objects(want)]


def test_centres_of_components_are_center_of_mass():
    for m in _masks():
        lab, n = ndimage.label(m, structure=F._FOUR)
        if n < 2:
            continue
        skip = int(np.argmax(np.bincount(lab.ravel())[1:])) + 1
        want = ndimage.center_of_mass(np.ones_like(lab), lab, index=np.arange(1, n + 1))
        got = F._centres_of_components(lab, n, skip)
        for k in range(n):
            if k + 1 == skip:
                assert np.isnan(got[k]).all()
            else:
                assert tuple(got[k]) == tuple(want[k])  # bitwise: the same sums


def _sheet_with_detached_parts():
    fr = lattice_sheet(40.0, 30.0, gaussian_front(12.3, [(20.0, 6.0, 2.0)]), jitter=0.12,
                       leaders_at=[(20.0, 17.5)],
                       extra_cells=np.array([[6.5, 25.5], [7.3, 25.5], [30.5, 24.0],
                                             [31.3, 24.0], [32.1, 24.0], [15.0, 27.0]]))
    return fr, voronoi(fr)


@pytest.mark.parametrize("table", [True, False])
def test_largest_share_is_the_mode_per_cell(table):
    rng = np.random.default_rng(11)
    for trial in range(20):
        ncell, n = int(rng.integers(1, 40)), int(rng.integers(0, 6))
        size = int(rng.integers(0, 400))
        cells = rng.integers(0, ncell, size)
        comps = rng.integers(0, n + 1, size)
        owning, label = F._largest_share(cells, comps, ncell, n, table=table)
        np.testing.assert_array_equal(owning, np.unique(cells))
        for c in range(ncell):
            counts = np.bincount(comps[cells == c], minlength=n + 1)
            want = int(np.argmax(counts)) if counts.any() else 0  # the lowest on a tie
            assert label[c] == want


def test_tissue_parts_on_a_sheet_with_detached_cells():
    fr, vimg = _sheet_with_detached_parts()
    parts = F.tissue_parts(fr, vimg)
    lab, n = F._label_components(vimg.mask, vimg.periodic_x)
    sheet_label = int(np.argmax(np.bincount(lab.ravel())[1:])) + 1
    np.testing.assert_array_equal(parts.sheet, lab == sheet_label)
    np.testing.assert_array_equal(F.sheet_mask(vimg), parts.sheet)
    assert sorted(c.n_cells for c in parts.components) == [1, 2, 3]
    for comp in parts.components:
        rows, cols = vimg.pixel_of(fr.cell_centre[comp.cells])
        assert (lab[rows, cols] != sheet_label).all()


def test_front_alone_and_fingers_without_census_are_the_pipelines():
    fr, _ = _sheet_with_detached_parts()
    full = F.analyze_front(fr)
    lean = F.analyze_front(fr, with_components=False, with_protrusions=False)
    assert lean.parts is None and full.parts is not None
    assert lean.baseline == full.baseline and len(full.fingers) == 1
    for a, b in zip(full.fingers, lean.fingers, strict=True):
        assert (a.length, a.width) == (b.length, b.width)
        np.testing.assert_array_equal(a.tip, b.tip)
        np.testing.assert_array_equal(a.mask, b.mask)
        np.testing.assert_array_equal(a.cells, b.cells)
        np.testing.assert_array_equal(a.elements, b.elements)
        np.testing.assert_array_equal(a.leaders, b.leaders)
    _, body, front = F.sheet_front(fr)
    np.testing.assert_array_equal(body, full.body)
    np.testing.assert_array_equal(front.col_top, full.front.col_top)
    np.testing.assert_array_equal(front.h, full.front.h)


def test_a_negative_leader_reach_is_refused_by_name():
    fr, _ = _sheet_with_detached_parts()
    fa = F.analyze_front(fr)
    with pytest.raises(ValueError, match="leader_reach = -1.0: must be >= 0"):
        F.find_fingers(fa.body, fa.vimg, fa.front, fr, leader_reach=-1.0)
    fingers, _ = F.find_fingers(fa.body, fa.vimg, fa.front, fr, leader_reach=0.0)
    assert len(fingers) == 1  # the leader sits inside the body: no reach needed
