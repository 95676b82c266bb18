"""The figure panels explain themselves (issue 20): time, legends, units, scale keys, error bars.

Synthetic frames only (a Gaussian finger on a lattice sheet), each panel drawn once; fast.
"""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.colors import BoundaryNorm  # noqa: E402
from matplotlib.quiver import QuiverKey  # noqa: E402

from epifinger.analysis.frames import TYPE_BOUNDARY  # noqa: E402
from epifinger.analysis.front import analyze_front  # noqa: E402
from epifinger.analysis.profiles import (  # noqa: E402
    Profile,
    binned_profile,
    orientation,
    speed_profile,
    traction_pattern,
    velocity_field,
)
from epifinger.analysis.synthetic import gaussian_front, lattice_sheet  # noqa: E402
from epifinger.analysis.voronoi import voronoi  # noqa: E402
from epifinger.render.figures import (  # noqa: E402
    SEM_NOTE,
    _picture,
    plot_division_map,
    plot_front,
    plot_orientation,
    plot_profile,
    plot_profiles,
    plot_snapshot,
    plot_traction_pattern,
    plot_velocity_field,
    plot_voronoi,
    plot_voronoi_finger,
    pool_profiles,
)

X0, TIP = 30.0, 15.3 + 8.0


@pytest.fixture(scope="module")
def fa():
    fr = lattice_sheet(
        60.0, 40.0, gaussian_front(15.3, [(X0, 8.0, 3.0)]), time=612.5, step=10,
        leaders_at=[(X0, TIP - 0.5)],
        velocity=lambda p: np.c_[np.zeros(len(p)), 0.01 * p[:, 1]],
        traction=lambda p: np.c_[-0.1 * np.sign(p[:, 0] - X0), 0.05 * np.ones(len(p))],
    )
    # a row of boundary cells along the flat front, so every type is in the picture
    top = np.flatnonzero((fr.cell_centre[:, 1] > 14.0) & (np.abs(fr.cell_centre[:, 0] - X0) > 8))
    fr.typeid[np.repeat(2 * top, 2) + np.tile([0, 1], top.size)] = TYPE_BOUNDARY
    return analyze_front(fr)


def _labels(ax):
    leg = ax.get_legend()
    assert leg is not None, "no legend"
    return [t.get_text() for t in leg.get_texts()]


def _close(ax):
    plt.close(ax.figure)


def test_front_and_finger_pictures_have_time_legend_construction_and_units(fa):
    assert len(fa.fingers) == 1
    for ax in (plot_front(fa), plot_voronoi_finger(fa)):
        labels = " | ".join(_labels(ax))
        for word in ("regular", "boundary", "leader", "front h(x)", "baseline",
                     "finger mask", "finger axis", "$L_f$", "$W_f$"):
            assert word in labels, (word, labels)
        # the wall margins are named where the panel shows them (not in the finger's zoom)
        zoom = ax.get_xlim()[0] > 5.0 and ax.get_xlim()[1] < 55.0
        assert ("wall margin" in labels) != zoom, labels
        assert "t = 612.5 t0" in ax.get_title()
        assert ax.get_xlabel() == "x [l0]" and ax.get_ylabel() == "y [l0]"
        # the measured L_f and W_f are written next to their bars
        texts = [t.get_text() for t in ax.texts]
        f = fa.fingers[0]
        assert f"$L_f$ = {f.length:.1f} l0" in texts and f"$W_f$ = {f.width:.1f} l0" in texts
        _close(ax)
    ax = plot_voronoi(fa.frame, fa.vimg)
    assert {"regular (colour per cell)", "boundary", "leader"} <= set(_labels(ax))
    _close(ax)
    ax = plot_voronoi(fa.frame, fa.vimg, color="speed")  # a scalar: a colour bar, its unit
    assert ax.get_legend() is None and ax.figure.axes[-1].get_ylabel().endswith("[l0/t0]")
    _close(ax)


def test_the_zoomed_picture_is_finer_than_the_analysis_grid(fa):
    ax = plot_voronoi_finger(fa)
    (im,) = ax.get_images()
    x0, x1, y0, y1 = im.get_extent()
    ny, nx = im.get_array().shape[:2]
    assert (x1 - x0) / nx < 0.05 and (y1 - y0) / ny < 0.05  # the analysis' grid is 0.1 l0
    assert fa.vimg.dx == pytest.approx(0.1)  # ... and stays so
    _close(ax)


def test_window_picture_matches_the_analysis_labels_also_across_a_periodic_seam():
    fr = lattice_sheet(20.0, 12.0, gaussian_front(6.0, []), jitter=0.1)
    fr.periodic_x = True
    fr.pos[:, 0] = (fr.pos[:, 0] + 0.3) % fr.Lx  # cells straddle the seam at x = 0
    ref = voronoi(fr, resolution=0.1)
    pic = _picture(fr, (0.0, fr.Lx, 0.0, fr.Ly), 0.1, 0.75)
    assert np.array_equal(pic.labels, ref.labels)
    # a window reaching the seam, at a finer grid: each pixel is owned by the cell that owns
    # the analysis pixel holding its centre, away from the cell borders
    fine = _picture(fr, (15.0, 20.0, 0.0, 6.0), 0.025, 0.75)
    xs, ys = 15.0 + fine.x_centres(), fine.y_centres()
    r, c = ref.pixel_of(np.c_[np.repeat(xs[None], ys.size, 0).ravel(),
                              np.repeat(ys[:, None], xs.size, 1).ravel()])
    agree = ref.labels[r, c].reshape(fine.shape) == fine.labels
    assert agree.mean() > 0.9


def test_vector_panels_have_an_arrow_scale_key_and_units(fa):
    fr, f = fa.frame, fa.fingers[0]
    for ax, unit in ((plot_velocity_field(velocity_field(fr, 1.0, f.elements), time=fr.time),
                      "l0/t0"),
                     (plot_traction_pattern(traction_pattern(fr, f, fa.vimg), time=fr.time),
                      "F0")):
        keys = [a for a in ax.get_children() if isinstance(a, QuiverKey)]
        assert len(keys) == 1 and keys[0].text.get_text().endswith(unit)
        assert "t = 612.5 t0" in ax.get_title(loc="left")
        assert ax.get_xlabel() == "x [l0]" and ax.get_ylabel() == "y [l0]"
        cbar = ax.figure.axes[-1]
        assert f"[{unit.split('/')[0]}" in cbar.get_ylabel()
        _close(ax)


def test_profiles_say_what_their_error_bars_are_with_units(fa):
    fr, f = fa.frame, fa.fingers[0]
    ax = plot_profile(speed_profile(fr, f, fa.vimg), label="finger 0", time=fr.time)
    leg = ax.get_legend()
    assert leg.get_title().get_text() == SEM_NOTE and "SEM" in SEM_NOTE
    assert "finger 0" in _labels(ax)
    assert "[-]" in ax.get_xlabel() and "[l0/t0]" in ax.get_ylabel()
    assert "t = 612.5 t0" in ax.get_title()
    _close(ax)
    ax = plot_orientation(orientation(fr, f), time=fr.time)
    labels = " | ".join(_labels(ax))
    assert "f30" in labels and "deg bin" in labels
    assert "[deg]" in ax.get_xlabel() and "[-]" in ax.get_ylabel()
    assert "t = 612.5 t0" in ax.get_title()
    _close(ax)


def _profile(means, counts=None):
    means = np.asarray(means, float)
    counts = np.ones_like(means) * 5 if counts is None else np.asarray(counts, float)
    edges = np.linspace(0.0, 1.0, means.size + 1)
    return Profile(0.5 * (edges[1:] + edges[:-1]), np.where(counts > 0, means, np.nan), counts,
                   np.full(means.size, 0.1), edges, "speed", "d")


def test_pooled_profiles_median_and_interquartile_range():
    profs = [_profile([1.0, 10.0, 0.0]), _profile([2.0, 20.0, 0.0], [5, 5, 0]),
             _profile([3.0, 30.0, 7.0]), _profile([4.0, 40.0, 0.0], [5, 5, 0])]
    pp = pool_profiles(profs)
    assert pp.n_profiles == 4 and list(pp.n) == [4, 4, 2]
    assert pp.median[0] == pytest.approx(2.5) and pp.median[1] == pytest.approx(25.0)
    assert pp.q25[0] == pytest.approx(1.75) and pp.q75[0] == pytest.approx(3.25)
    assert pp.median[2] == pytest.approx(3.5)  # only the two profiles with elements there
    with pytest.raises(ValueError, match="no profiles"):
        pool_profiles([])
    other = binned_profile([0.1, 0.5], [1.0, 2.0], 4, 0.0, 1.0, "speed", "d")
    with pytest.raises(ValueError, match="bins"):
        pool_profiles([profs[0], other])
    ax = plot_profiles(profs, what="seeds")
    labels = _labels(ax)
    assert "median of 4 seeds" in labels
    assert "interquartile range over the 4 seeds" in labels
    assert ax.get_legend().get_title().get_text() == ""  # no error bars drawn
    (band,) = ax.collections
    ys = band.get_paths()[0].vertices[:, 1]
    assert ys.min() == pytest.approx(1.75) and ys.max() == pytest.approx(32.5)
    _close(ax)


def test_several_fingers_get_their_median_and_iqr_over_the_per_finger_profiles():
    from epifinger.render.figures import _finger_profiles

    fr = lattice_sheet(
        80.0, 40.0, gaussian_front(15.3, [(25.0, 8.0, 3.0), (55.0, 7.0, 3.0)]), time=50.0,
        leaders_at=[(25.0, 22.8), (55.0, 21.8)],
        velocity=lambda p: np.c_[np.zeros(len(p)), 0.01 * p[:, 1]])
    fa2 = analyze_front(fr)
    assert len(fa2.fingers) == 2
    ax = _finger_profiles([speed_profile(fr, f, fa2.vimg) for f in fa2.fingers], fr.time,
                          "speed")
    labels = _labels(ax)
    assert {"finger 0", "finger 1", "median of 2 fingers",
            "interquartile range over the 2 fingers"} <= set(labels)
    assert ax.get_legend().get_title().get_text() == SEM_NOTE
    assert ax.get_title() == "t = 50 t0: speed"
    _close(ax)


def test_division_map_has_a_discrete_colour_bar_its_window_and_the_wall_margins(fa):
    H = np.zeros((10, 30))
    H[2, 3], H[4, 5] = 1, 3
    hist = {"counts": H, "extent": (0, 60, 0, 20), "x": np.zeros(4), "y": np.zeros(4),
            "t": np.zeros(4), "t_range": (300.0, 612.5), "bin_size": 2.0, "Lx": 60.0,
            "periodic_x": False, "front_x": fa.front.x, "front_h": fa.front.h,
            "front_valid": fa.front.valid, "front_time": 612.5, "wall_margin": 5.0}
    ax = plot_division_map(hist)
    (im,) = ax.get_images()
    assert isinstance(im.norm, BoundaryNorm)  # one colour per count 0, 1, 2, 3
    assert list(im.norm.boundaries) == [-0.5, 0.5, 1.5, 2.5, 3.5] and im.cmap.N == 4
    cbar = im.colorbar
    assert list(cbar.get_ticks()) == [0, 1, 2, 3]
    assert "[count]" in cbar.ax.get_ylabel() and "2 l0" in cbar.ax.get_ylabel()
    assert ax.get_title() == "divisions from t = 300 to 612.5 t0 (4 in all)"
    labels = " | ".join(_labels(ax))
    assert "front h(x) at t = 612.5 t0" in labels and "wall margin (5 l0)" in labels
    # the margins are drawn as on the front panel: the same hatched strips
    front_ax = plot_front(fa)
    hatch = [p.get_hatch() for p in ax.patches]
    assert hatch == [p.get_hatch() for p in front_ax.patches] and hatch.count("///") == 2
    _close(ax)
    _close(front_ax)


def test_snapshot_draws_the_leader_above_the_front_markers(fa):
    fr = fa.frame
    lead = fr.leader_cells[0]
    assert fr.front_element[2 * lead]  # the leader's first element is a motile front
    ax = plot_snapshot(fr)
    by = {c.get_gid(): c for c in ax.collections if c.get_gid()}
    assert by["leader"].get_zorder() > by["front"].get_zorder()
    assert len(by["leader"].get_offsets()) == 2
    labels = " | ".join(_labels(ax))
    for word in ("regular", "boundary", "leader", "front element"):
        assert word in labels
    assert ax.get_title().startswith("t = 612.5 t0")
    assert ax.get_xlabel() == "x [l0]" and ax.get_ylabel() == "y [l0]"
    _close(ax)

