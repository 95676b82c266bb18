"""Sheet, front, fingers, protrusions and detachments on synthetic fronts with known geometry."""

import numpy as np
import pytest

from epifinger.analysis.front import analyze_front, find_fingers, front_profile, front_roughness
from epifinger.analysis.synthetic import gaussian_front, lattice_sheet
from epifinger.analysis.voronoi import VoronoiImage

FWHM = 2.0 * np.sqrt(2.0 * np.log(2.0))


def _mask_image(h, Lx=80.0, Ly=50.0, res=0.1):
    """A body mask that is exactly {y < h(x)} sampled at pixel centres."""
    nx, ny = int(round(Lx / res)), int(round(Ly / res))
    x = (np.arange(nx) + 0.5) * res
    y = (np.arange(ny) + 0.5) * res
    mask = y[:, None] < h(x)[None, :]
    lab = np.where(mask, 0, -1).astype(np.int32)
    return mask, VoronoiImage(lab, lab.copy(), np.zeros(mask.shape, np.float32), res, res)


def _fingers(h, min_outside_frac=0.5, **kw):
    mask, vimg = _mask_image(h, **kw)
    front = front_profile(mask, vimg)
    fingers, yb = find_fingers(mask, vimg, front, require_leader=False,
                               min_outside_frac=min_outside_frac)
    return fingers, yb, front


def test_flat_front_has_no_finger_and_zero_roughness():
    fingers, yb, front = _fingers(gaussian_front(20.0, []))
    assert fingers == []
    assert yb == pytest.approx(20.0, abs=0.05)
    assert front_roughness(front) == pytest.approx(0.0, abs=1e-9)
    # bins within 5 l0 of the side walls are left out
    assert not front.valid[:5].any() and not front.valid[-5:].any() and front.valid[5:-5].all()


def test_one_gaussian_bump_gives_its_length_and_width():
    A, sig = 12.0, 3.0
    fingers, yb, front = _fingers(gaussian_front(20.0, [(40.0, A, sig)]))
    assert len(fingers) == 1
    f = fingers[0]
    assert yb == pytest.approx(20.0, abs=0.05)
    assert f.length == pytest.approx(A, abs=0.15)
    assert f.width == pytest.approx(FWHM * sig, abs=0.25)
    assert f.tip[0] == pytest.approx(40.0, abs=0.1)
    np.testing.assert_allclose(f.axis, [0.0, 1.0], atol=0.01)
    np.testing.assert_allclose(f.normal, [1.0, 0.0], atol=0.01)
    # roughness outside the finger stays zero: the bump is excluded
    assert front_roughness(front, fingers) == pytest.approx(0.0, abs=0.02)


def test_two_bumps_give_two_fingers():
    bumps = [(25.0, 10.0, 2.5), (55.0, 7.0, 3.5)]
    fingers, yb, _ = _fingers(gaussian_front(18.0, bumps))
    assert len(fingers) == 2
    for f, (x0, A, sig) in zip(fingers, bumps):
        assert f.tip[0] == pytest.approx(x0, abs=0.1)
        assert f.length == pytest.approx(A, abs=0.15)
        assert f.width == pytest.approx(FWHM * sig, abs=0.25)
    # a bump below the 3 l0 threshold is not a finger
    fingers, _, _ = _fingers(gaussian_front(18.0, [(40.0, 2.5, 3.0)]))
    assert fingers == []


def test_close_bumps_are_split_at_the_saddle():
    fingers, yb, _ = _fingers(gaussian_front(18.0, [(35.0, 10.0, 2.0), (45.0, 10.0, 2.0)]))
    assert len(fingers) == 2
    assert 39.7 <= fingers[0].x_window[1] <= fingers[1].x_window[0] <= 40.3
    assert not (fingers[0].mask & fingers[1].mask).any()


def test_tilted_finger_axis_and_perpendicular_width():
    # a straight strip of perpendicular width 6 tilted by 30 degrees from vertical
    ang = np.radians(30.0)
    Lx, Ly, res = 80.0, 50.0, 0.1
    nx, ny = int(Lx / res), int(Ly / res)
    x = (np.arange(nx) + 0.5) * res
    y = (np.arange(ny) + 0.5) * res
    X, Y = np.meshgrid(x, y)
    u = (X - 40.0) * np.cos(ang) - (Y - 20.0) * np.sin(ang)  # across the strip
    along = (X - 40.0) * np.sin(ang) + (Y - 20.0) * np.cos(ang)
    top = 14.0 / np.cos(ang)
    cap = (u**2 + (along - top) ** 2) < 9.0  # a round tip
    mask = (Y < 20.0) | (((np.abs(u) < 3.0) & (along < top) | cap) & (Y >= 20.0))
    lab = np.where(mask, 0, -1).astype(np.int32)
    vimg = VoronoiImage(lab, lab, np.zeros(mask.shape, np.float32), res, res)
    fingers, yb = find_fingers(mask, vimg, front_profile(mask, vimg), require_leader=False)
    assert len(fingers) == 1
    f = fingers[0]
    assert np.degrees(np.arctan2(f.axis[0], f.axis[1])) == pytest.approx(30.0, abs=3.0)
    assert f.width == pytest.approx(6.0, abs=0.4)
    # the tip is the far end of the axis; L_f stays the vertical height of the top
    tip = [40.0 + (top + 3) * np.sin(ang), 20.0 + (top + 3) * np.cos(ang)]
    np.testing.assert_allclose(f.tip, tip, atol=0.3)
    assert yb == pytest.approx(20.0, abs=0.05)
    assert f.length == pytest.approx(14.0 + 3.0, abs=0.15)


def test_cell_sheet_fingers_need_a_leader_and_match_the_bump():
    h = gaussian_front(15.3, [(20.0, 10.0, 2.5), (45.0, 8.0, 3.0)])
    fr = lattice_sheet(60.0, 40.0, h, leaders_at=[(20.0, 24.5)])
    fa = analyze_front(fr)
    assert len(fa.fingers) == 1  # the second bump holds no leader
    f = fa.fingers[0]
    assert f.length == pytest.approx(10.0, abs=1.0)
    assert f.width == pytest.approx(FWHM * 2.5, abs=1.2)
    assert f.leaders.size == 1
    # "having contained a leader": a past leader's cell id keeps the region a finger
    fr2 = lattice_sheet(60.0, 40.0, h)
    assert analyze_front(fr2).fingers == []
    c = fa.frame.cell_id[0::2][f.leaders[0]]
    assert len(analyze_front(fr2, leader_ids={int(c)}).fingers) == 1
    assert len(analyze_front(fr2, require_leader=False).fingers) == 2


def test_detached_cluster_loose_cells_and_protrusion():
    h = gaussian_front(15.3, [])
    blob = np.array([[x, y] for x in np.arange(40.5, 44.5) for y in np.arange(28.5, 32.5)])
    loose = np.array([[10.5, 30.5], [52.5, 25.5]])
    chain = np.array([[30.5, 15.5 + k] for k in range(5)])  # a one-cell chain on the front
    extra = np.vstack([blob, loose, chain])
    fr = lattice_sheet(60.0, 40.0, h, extra_cells=extra, leaders_at=[(42.5, 30.5)])
    fa = analyze_front(fr)
    assert fa.fingers == []  # the leader's cluster has pinched off: a detachment, not a finger
    kinds = sorted(c.kind for c in fa.parts.components)
    assert kinds == ["cluster", "small", "small"]
    cl = [c for c in fa.parts.components if c.kind == "cluster"][0]
    assert cl.n_cells == 16 and cl.has_leader
    assert fa.parts.n_detached_cells == 18
    # the chain is part of the sheet but not of the body: one protrusion about 5 l0 long
    assert len(fa.protrusions) == 1
    assert 3.0 <= fa.protrusions[0]["length"] <= 6.0
    assert fa.protrusions[0]["width"] <= 1.5
    # ... and it does not roughen h(x)
    assert fa.front_std < 0.1
    assert fa.protrusions_per_100() == pytest.approx(100.0 / 50.0)


def test_bump_at_the_side_wall_is_not_a_finger():
    fingers, _, _ = _fingers(gaussian_front(18.0, [(2.0, 10.0, 1.5)]))
    assert fingers == []


def test_column_climbing_into_the_wall_margin_is_not_a_finger():
    """A bump whose centre lies outside the 5 l0 margin but which reaches into it (the cells
    climbing a side wall); the same bump 4 l0 further in is a finger."""
    fingers, _, _ = _fingers(gaussian_front(18.0, [(6.0, 10.0, 1.0)]))
    assert fingers == []
    fingers, _, _ = _fingers(gaussian_front(18.0, [(10.0, 10.0, 1.0)]))
    assert len(fingers) == 1


def test_detachment_series_and_empty_frames(tmp_path):
    from epifinger.analysis.frames import frame_from_arrays, open_trajectory, write_trajectory
    from epifinger.analysis.front import detachment_series

    h = gaussian_front(10.3, [])
    blob = np.array([[x, y] for x in np.arange(20.5, 24.5) for y in np.arange(20.5, 23.5)])
    frames = [
        lattice_sheet(40.0, 30.0, h, time=0.0),
        lattice_sheet(40.0, 30.0, h, time=1.0, extra_cells=blob, leaders_at=[(22.5, 21.5)]),
        lattice_sheet(40.0, 30.0, h, time=2.0, extra_cells=np.r_[blob, [[5.5, 25.5]]]),
    ]
    write_trajectory(tmp_path / "trajectory.gsd", frames)
    with open_trajectory(tmp_path) as traj:
        s = detachment_series(traj)
    np.testing.assert_array_equal(s["time"], [0, 1, 2])
    np.testing.assert_array_equal(s["n_clusters"], [0, 1, 1])
    np.testing.assert_array_equal(s["n_small"], [0, 0, 1])
    np.testing.assert_array_equal(s["cells_detached"], [0, 12, 13])
    np.testing.assert_array_equal(s["clusters_with_leader"], [0, 1, 0])
    # a frame without cells analyses to nothing, without errors
    empty = frame_from_arrays(np.zeros((0, 2)), np.zeros((0, 2)), 20.0, 10.0)
    fa = analyze_front(empty)
    assert fa.fingers == [] and fa.parts.components == [] and np.isnan(fa.front_std)


def test_leaderless_bumps_do_not_bias_the_baseline():
    """y_b is the median of h outside fingers; a bump without a leader is not a finger.

    Regression: every bump above y_b + 3 used to be left out of the median, so a rough front
    without leaders drove y_b down to its troughs (a walled paper strip at t = 610: y_b 41.75
    where the median front height was about 47).
    """
    def h(x):
        return 20.0 + 4.0 * np.sin(2.0 * np.pi * x / 10.0)

    mask, vimg = _mask_image(h)
    front = front_profile(mask, vimg)
    median = float(np.median(front.h[front.valid]))
    fingers, yb = find_fingers(mask, vimg, front, require_leader=True)
    assert fingers == []
    assert yb == pytest.approx(median, abs=1e-9)
    # without the leader requirement the bumps' windows take half the front: they are the
    # sheet's roughness, not fingers to leave out, and the baseline stays the median
    fingers, yb_all = find_fingers(mask, vimg, front, require_leader=False)
    assert yb_all == pytest.approx(median, abs=1e-9)
    assert len(fingers) >= 5 and max(f.length for f in fingers) < 4.5


def test_baseline_is_not_walked_down_to_the_troughs():
    """Leaving bumps out of the median may lower the baseline only while most of the front
    stays outside the fingers' windows (min_outside_frac).

    Regression (C2 validation, periodic seed 1): on a rough leaderless front each lower
    baseline raised more bumps until only troughs were left, and 5 l0 bumps of the sheet were
    measured as 10 l0 fingers from them.  Here the first baseline (the median, 22.5) leaves
    the three tall bumps out; the next (20) would also take their plateaus and two low bumps,
    leaving 30 of 70 bins: the first is kept, with the cores it found.
    """
    def h(x):
        out = np.full_like(x, 20.0)
        for a, b in ((8, 10), (66, 68)):
            out[(x >= a) & (x < b)] = 23.5  # low bumps, cores only under a baseline of 20
        for a in (14, 30, 46):
            out[(x >= a) & (x < a + 12)] = 22.5  # a plateau ...
            out[(x >= a + 4) & (x < a + 8)] = 30.0  # ... under a tall bump
        return out

    fingers, yb, front = _fingers(h)
    assert yb == pytest.approx(22.5, abs=0.05)
    assert len(fingers) == 3
    assert [round(f.tip[0]) for f in fingers] == [20, 36, 52]
    assert all(f.length == pytest.approx(7.5, abs=0.15) for f in fingers)
    # with the old rule (go on while anything is outside) the baseline fell to 20
    _, yb_old, _ = _fingers(h, min_outside_frac=0.0)
    assert yb_old == pytest.approx(20.0, abs=0.05)


def test_leader_at_the_end_of_a_short_chain_still_makes_a_finger():
    """The opening strips one-cell chains from the body; a leader two cells ahead of the tip,
    still attached to the sheet, must keep its finger (regression)."""
    h = gaussian_front(20.0, [(30.0, 12.0, 3.0)])
    extra = [(30.0, 32.5), (30.0, 33.5)]  # two cells stacked on the bump's top cell
    fr = lattice_sheet(60, 60, h, extra_cells=np.array(extra), leaders_at=[extra[-1]])
    fa = analyze_front(fr)
    assert len(fa.fingers) == 1
    f = fa.fingers[0]
    assert f.had_leader
    assert f.length == pytest.approx(12.5, abs=0.6)


def test_a_raised_part_of_a_leaderless_front_is_not_a_finger():
    """Regression (the C2 validation, periodic preset, seed 1, t = 610): without the leader
    requirement each bump left out of the median lowered the baseline, which raised more of
    the front above it, until the "finger" windows covered the whole front (std(h) NaN there;
    here: one window over 80 of 110 l0, the baseline at the trough and std(h) 1.1 for 3.5)."""
    def h(x):  # one broad wave across the box
        return 45.0 + 5.0 * np.sin(2.0 * np.pi * x / 120.0)

    fingers, yb, front = _fingers(h, Lx=120.0, Ly=60.0)
    cols = np.isfinite(front.col_top).sum()
    assert all((f.x_window[1] - f.x_window[0]) / 0.1 <= 0.5 * cols + 1 for f in fingers)
    hv = front.h[front.valid]
    assert yb == pytest.approx(np.median(hv), abs=0.5)
    assert front_roughness(front, fingers) == pytest.approx(np.std(hv), rel=0.05)
    # the crest is a finger under the median and not under the median outside it: the
    # iteration cycles, and the answer must not depend on where max_iter cuts the cycle
    mask, vimg = _mask_image(h, Lx=120.0, Ly=60.0)
    for max_iter in (3, 10, 11):
        f2, yb2 = find_fingers(mask, vimg, front, require_leader=False, max_iter=max_iter)
        assert f2 == [] and yb2 == pytest.approx(yb, abs=1e-9), max_iter


def test_windows_split_at_the_last_column_stay_inside_the_image():
    """Regression (C2 validation): two cores meeting at the image's last column made a window
    start one column past the end, and indexing with it failed."""
    from epifinger.analysis.front import _windows_for_cores
    col_top = np.full(10, 5.0)
    for a, b in _windows_for_cores(col_top, 1.0, [(9, 9), (9, 9)]):
        assert 0 <= a <= 9 and 0 <= b <= 9


def test_a_leaders_finger_on_a_plateau_just_above_the_baseline_is_a_finger():
    """Regression (demo-scale S1, 4 of 12 seeds at t = 300): a 10 l0 finger with its leader was
    dropped because the front beside it sat one row above the baseline over more than half of
    the box.  Its window (then every column above y_b) spanned more than half the front, so it
    counted as a raised part of the sheet; without it the baseline rose onto the plateau, the
    finger came back, and the cycle ended on "no finger".  With leaders a base window is now
    the columns more than half the threshold above y_b: the plateau is the sheet's front for
    the median."""
    bump = gaussian_front(0.0, [(55.0, 10.0, 3.0)])

    def h(x):
        return np.where(x < 38.0, 20.0, 21.0) + bump(x)

    fr = lattice_sheet(80, 50, h, leaders_at=[(55.0, 30.5)])
    fa = analyze_front(fr)
    assert len(fa.fingers) == 1
    f = fa.fingers[0]
    assert f.had_leader and f.tip[0] == pytest.approx(55.0, abs=1.0)
    assert fa.baseline == pytest.approx(20.0, abs=0.6)
    assert f.length == pytest.approx(11.0, abs=1.0)
    # the finger's base is its own, not the plateau's; its footprint on the front (left out
    # of the roughness) reaches over the plateau, every column above y_b
    assert abs(f.base[0] - 55.0) < 1.5
    np.testing.assert_allclose(f.axis, [0.0, 1.0], atol=0.02)
    assert f.x_window[0] == pytest.approx(38.0, abs=0.6) and f.x_window[1] == 80.0
    assert front_roughness(fa.front, fa.fingers) == pytest.approx(0.0, abs=0.05)
    # the leaderless reading keeps the wide window (there it tells a broad wave of the front
    # from a finger): the bump with its plateau spans more than half the front, no finger,
    # and the baseline is the median of the whole front, on the plateau
    lone = analyze_front(fr, require_leader=False)
    assert lone.fingers == [] and lone.baseline == pytest.approx(21.0, abs=0.6)


def test_a_leaders_finger_whose_skirt_reaches_the_wall_margin_is_a_finger():
    """The demo's finger at t = 450: a leader at x = 12, its core's flank reaching into the 5 l0
    margin of the side wall.  Without a leader the same bump is the cells climbing the wall;
    with one it is a finger, measured outside the margin."""
    h = gaussian_front(18.0, [(11.0, 12.0, 4.0)])  # its core (3 l0 up) spans x = 4.3-17.7
    with_leader = lattice_sheet(60.0, 40.0, h, leaders_at=[(11.0, 29.5)])
    fa = analyze_front(with_leader)
    assert len(fa.fingers) == 1
    assert fa.fingers[0].length == pytest.approx(12.0, abs=1.0)
    assert analyze_front(with_leader, require_leader=False).fingers == []
    # a leader inside the margin does not make wall-climbing a finger
    h2 = gaussian_front(18.0, [(3.0, 12.0, 3.0)])
    assert analyze_front(lattice_sheet(60.0, 40.0, h2, leaders_at=[(3.0, 29.5)])).fingers == []


def _skirted_finger(skirt: bool, res=0.1):
    """A vertical strip 6 l0 wide and 16 l0 tall on y_b = 20 (x = 37..43), with, if asked, a
    skirt on its left only: a ramp from y_b at x = 29 up to 4 l0 above it at the strip."""
    Lx, Ly = 80.0, 50.0
    nx, ny = int(Lx / res), int(Ly / res)
    x = (np.arange(nx) + 0.5) * res
    y = (np.arange(ny) + 0.5) * res
    X, Y = np.meshgrid(x, y)
    mask = (Y < 20.0) | ((np.abs(X - 40.0) < 3.0) & (Y < 36.0))
    if skirt:
        mask |= (X > 29.0) & (X < 37.0) & (Y < 20.0 + 4.0 * (X - 29.0) / 8.0)
    lab = np.where(mask, 0, -1).astype(np.int32)
    return mask, VoronoiImage(lab, lab, np.zeros(mask.shape, np.float32), res, res)


@pytest.mark.parametrize("method, lo, hi", [("base_tip", -16.0, -12.0),
                                             ("principal", -13.0, -9.0), ("midline", -0.5, 0.5)])
def test_a_skirt_on_one_side_tilts_the_base_to_tip_axis_but_not_the_midline(method, lo, hi):
    """Hypothesis 7 of issue 18: the base point is the centroid of the mask's lowest 1 l0, so
    a skirt on one side drags it sideways and tilts the base-to-tip axis of a vertical finger
    (here by 14 degrees, toward the side away from the skirt); the mask's principal axis tilts
    by 11; the midline (row centroids from L/3 to 3L/4) stays vertical."""
    angles = {}
    for skirt in (False, True):
        mask, vimg = _skirted_finger(skirt)
        fingers, yb = find_fingers(mask, vimg, front_profile(mask, vimg), require_leader=False,
                                   axis=method)
        assert len(fingers) == 1 and yb == pytest.approx(20.0, abs=0.05)
        f = fingers[0]
        angles[skirt] = np.degrees(np.arctan2(-f.axis[0], f.axis[1]))  # - : leaning right
        assert f.length == pytest.approx(16.0, abs=0.15)  # L_f does not depend on the axis
        assert f.base[1] == pytest.approx(20.0, abs=1e-9)
        np.testing.assert_allclose(f.normal, [f.axis[1], -f.axis[0]])
    assert angles[False] == pytest.approx(0.0, abs=0.5)
    assert lo <= angles[True] <= hi


@pytest.mark.parametrize("method", ["principal", "midline"])
def test_the_other_axes_follow_a_tilted_finger_and_unknown_methods_are_refused(method):
    ang = np.radians(30.0)
    res = 0.1
    x = (np.arange(800) + 0.5) * res
    y = (np.arange(500) + 0.5) * res
    X, Y = np.meshgrid(x, y)
    u = (X - 40.0) * np.cos(ang) - (Y - 20.0) * np.sin(ang)
    along = (X - 40.0) * np.sin(ang) + (Y - 20.0) * np.cos(ang)
    mask = (Y < 20.0) | ((np.abs(u) < 3.0) & (along < 16.0) & (Y >= 20.0))
    lab = np.where(mask, 0, -1).astype(np.int32)
    vimg = VoronoiImage(lab, lab, np.zeros(mask.shape, np.float32), res, res)
    front = front_profile(mask, vimg)
    (f,), _ = find_fingers(mask, vimg, front, require_leader=False, axis=method)
    assert np.degrees(np.arctan2(f.axis[0], f.axis[1])) == pytest.approx(30.0, abs=2.5)
    assert f.width == pytest.approx(6.0, abs=0.4)
    with pytest.raises(ValueError,
                       match="axis = 'leader': must be one of base_tip, principal, midline"):
        find_fingers(mask, vimg, front, require_leader=False, axis="leader")


def test_the_cropped_picture_gives_exactly_what_the_whole_box_gives():
    """analyze_front rasterises only the rows a cell can reach plus a margin (issue 19's
    analysis target); in a tall box (the sheet and its clusters in the lowest third) every
    result equals that of the whole box's picture, and the picture is that many rows shorter."""
    from epifinger.analysis.voronoi import voronoi

    h = gaussian_front(15.3, [(20.0, 10.0, 2.5), (45.0, 8.0, 3.0)])
    blob = np.array([[x, y] for x in np.arange(40.5, 44.5) for y in np.arange(31.5, 35.5)])
    chain = np.array([[30.5, 15.5 + k] for k in range(5)])
    fr = lattice_sheet(60.0, 120.0, h, extra_cells=np.vstack([blob, chain]),
                       leaders_at=[(20.0, 24.5)])
    whole = voronoi(fr)
    full = analyze_front(fr, vimg=whole)
    crop = analyze_front(fr)
    assert crop.vimg.shape[0] < 0.4 * whole.shape[0]
    k = crop.vimg.shape[0]
    np.testing.assert_array_equal(crop.vimg.labels, whole.labels[:k])
    assert (whole.labels[k:] == -1).all()
    assert crop.baseline == full.baseline
    np.testing.assert_array_equal(crop.front.h, full.front.h)
    assert [c.kind for c in crop.parts.components] == [c.kind for c in full.parts.components]
    assert len(crop.fingers) == len(full.fingers) == 1
    a, b = crop.fingers[0], full.fingers[0]
    assert (a.length, a.width) == (b.length, b.width)
    np.testing.assert_array_equal(a.tip, b.tip)
    np.testing.assert_array_equal(a.elements, b.elements)
    assert crop.protrusions == full.protrusions
