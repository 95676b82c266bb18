"""The pictures show the tissue (issue 34): cropped to it, legends off the cells, thin marks.

Synthetic frames only (a lattice sheet with a Gaussian finger near the left wall, in a box
twice as tall as the tissue), each picture drawn once; fast.
"""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from epifinger.analysis.fields import coarse_fields  # noqa: E402
from epifinger.analysis.synthetic import gaussian_front, lattice_sheet  # noqa: E402
from epifinger.render.fields import plot_fields  # noqa: E402
from epifinger.render.figures import (  # noqa: E402
    SNAP_FRONT_SIZE,
    TISSUE_MARGIN,
    plot_snapshot,
    plot_voronoi,
    tissue_extent,
)

LX, LY = 40.0, 60.0  # the box: the tissue fills its lower third
X0, BASE, A = 6.0, 14.0, 8.0  # a finger by the left wall, where a legend at upper left sat
TIP = BASE + A


@pytest.fixture(scope="module")
def frame():
    fr = lattice_sheet(
        LX, LY, gaussian_front(BASE, [(X0, A, 2.5)]), time=300.0, step=10,
        leaders_at=[(X0, TIP - 0.5)],
        velocity=lambda p: np.c_[np.zeros(len(p)), 0.01 * p[:, 1]],
        traction=lambda p: np.c_[-0.1 * np.sign(p[:, 0] - X0), 0.05 * np.ones(len(p))],
    )
    # every cell motile, its first element its front: half the elements are fronts
    fr.motile[:] = True
    fr.front_element[:] = np.tile([True, False], fr.n_cells)
    return fr


def _top(fr):
    return float(fr.pos[:, 1].max())


def _close(ax):
    plt.close(ax.figure)


def test_tissue_extent_is_the_elements_plus_a_margin_within_the_box(frame):
    x0, x1, y0, y1 = tissue_extent(frame)
    assert (x0, y0) == (0.0, 0.0) and x1 == LX  # the sheet reaches the walls and the floor
    assert y1 == pytest.approx(_top(frame) + TISSUE_MARGIN)
    assert y1 < 0.5 * LY


@pytest.mark.parametrize("draw", ["snapshot", "voronoi"])
def test_pictures_are_cropped_to_the_tissue_unless_asked_for_the_box(frame, draw):
    def plot(**kw):
        if draw == "snapshot":
            return plot_snapshot(frame, **kw)
        return plot_voronoi(frame, **kw)

    ax = plot()
    y0, y1 = ax.get_ylim()
    # the whole tissue, and no more than the margin above it: not the empty box
    assert y0 == pytest.approx(0.0) and _top(frame) < y1 <= _top(frame) + TISSUE_MARGIN + 1e-6
    assert ax.get_xlim() == pytest.approx((0.0, LX))
    # the figure is shaped for the window, not for the box
    w, h = ax.figure.get_size_inches()
    assert h < w * (LY / LX) * 0.6
    _close(ax)
    ax = plot(extent="box")
    assert ax.get_ylim() == pytest.approx((0.0, LY))
    _close(ax)
    ax = plot(extent=(5.0, 20.0, 2.0, 12.0))
    assert ax.get_xlim() == pytest.approx((5.0, 20.0)) and ax.get_ylim() == pytest.approx(
        (2.0, 12.0))
    _close(ax)
    with pytest.raises(ValueError, match="extent"):
        plot(extent="tissue")


def test_the_fields_picture_is_cropped_and_its_legend_covers_no_cell(frame):
    f = coarse_fields(frame, 2.0)
    fig = plot_fields(frame, f)
    fig.canvas.draw()
    axes = [a for a in fig.axes if a.get_label() != "<colorbar>"][:2]
    for ax in axes:
        y0, y1 = ax.get_ylim()
        assert y0 == pytest.approx(0.0) and _top(frame) < y1 <= _top(frame) + TISSUE_MARGIN + 1e-6
    ax = axes[0]
    leg = ax.get_legend()
    assert leg is not None
    labels = [t.get_text() for t in leg.get_texts()]
    assert {"boundary", "leader"} <= set(labels)
    box = leg.get_window_extent()
    # outside the picture: its box meets neither panel's data area nor the finger's tip
    for a in axes:
        assert not box.overlaps(a.get_window_extent()), (box, a.get_window_extent())
    tip = ax.transData.transform((X0, TIP))
    assert not box.contains(*tip)
    plt.close(fig)
    fig = plot_fields(frame, f, extent="box")
    assert fig.axes[0].get_ylim() == pytest.approx((0.0, LY))
    plt.close(fig)


def test_the_snapshot_rings_the_fronts_thinly_so_the_cells_stay_seen(frame):
    ax = plot_snapshot(frame)
    by = {c.get_gid(): c for c in ax.collections if c.get_gid()}
    fronts = by["front"]
    assert len(fronts.get_offsets()) == frame.n_cells
    # small open rings: no fill, a thin edge, no larger than a few element dots
    assert np.all(fronts.get_sizes() <= SNAP_FRONT_SIZE) and SNAP_FRONT_SIZE <= 10.0
    assert np.all(fronts.get_facecolor()[:, 3] == 0.0)
    assert np.all(fronts.get_linewidths() <= 0.5)
    # the legend is under the picture, not over the cells
    ax.figure.canvas.draw()
    assert not ax.get_legend().get_window_extent().overlaps(ax.get_window_extent())
    # the sheet keeps its colour: the pixels of the tissue are not mostly the fronts' black
    img = np.asarray(ax.figure.canvas.buffer_rgba())[..., :3].astype(int)
    bb = ax.get_window_extent()
    H = img.shape[0]
    (px0, py0), (px1, py1) = ax.transData.transform([(10.0, 2.0), (38.0, 12.0)])  # the bulk
    sheet = img[int(H - py1):int(H - py0), int(px0):int(px1)]
    assert bb.contains(px0, py0) and bb.contains(px1, py1)
    dark = (sheet.max(axis=2) < 80).mean()
    tan = ((np.abs(sheet - [0xa8, 0x89, 0x5c]) < 40).all(axis=2)).mean()
    assert dark < 0.01 and tan > 2 * dark, (dark, tan)
    _close(ax)
