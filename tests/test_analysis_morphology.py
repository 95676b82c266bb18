"""The row-wise disk morphology is ndimage's with the disk structure, pixel for pixel."""

import numpy as np
import pytest
from scipy import ndimage

from epifinger.analysis.front import _disk
from epifinger.analysis.morphology import disk_closing, disk_dilation, disk_erosion, disk_opening

OPS = [(disk_erosion, ndimage.binary_erosion), (disk_dilation, ndimage.binary_dilation),
       (disk_opening, ndimage.binary_opening), (disk_closing, ndimage.binary_closing)]


def _masks():
    rng = np.random.default_rng(3)
    for trial in range(40):
        shape = tuple(int(v) for v in rng.integers(4, 70, 2))
        m = ndimage.binary_dilation(rng.random(shape) < rng.uniform(0.02, 0.3),
                                    iterations=int(rng.integers(1, 4)))
        if trial % 3 == 0:
            m[:, :4] = True  # touching the image's edge
        if trial % 7 == 0:
            m[:] = True
        if trial % 11 == 0:
            m[:] = False
        yield m


@pytest.mark.parametrize("radius", [0.5, 1.0, 2.9999, 0.3 / 0.1, 3.0, 4.5, 7.49, 7.5, 10.2])
def test_disk_morphology_equals_ndimage(radius):
    S = _disk(radius)
    for m in _masks():
        for ours, theirs in OPS:
            np.testing.assert_array_equal(ours(m, radius), theirs(m, structure=S),
                                          err_msg=f"{ours.__name__} r = {radius} {m.shape}")


def test_body_mask_is_unchanged_on_a_cell_sheet():
    from epifinger.analysis.front import body_mask, tissue_parts
    from epifinger.analysis.synthetic import gaussian_front, lattice_sheet
    from epifinger.analysis.voronoi import voronoi

    fr = lattice_sheet(60.0, 40.0, gaussian_front(15.3, [(20.0, 8.0, 2.0)]), jitter=0.15,
                       extra_cells=np.array([[40.5, 16.5], [40.5, 17.3]]))
    vimg = voronoi(fr)
    sheet = tissue_parts(fr, vimg).sheet
    pad = int(np.ceil(0.75 / vimg.dx)) + 2
    m = np.pad(sheet, pad, mode="constant")
    m = ndimage.binary_closing(m, structure=_disk(0.3 / vimg.dx))
    m = ndimage.binary_fill_holes(m)
    m = ndimage.binary_opening(m, structure=_disk(0.75 / vimg.dx))
    np.testing.assert_array_equal(body_mask(sheet, vimg.dx), m[pad:-pad, pad:-pad])
