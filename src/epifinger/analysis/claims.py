"""Every quantity of ``docs/CLAIMS.md`` as a named function, with the definitions there.

Each function computes one number (or a small dict) for one run or one frame; the thresholds of
the claims live in :mod:`.criteria` (each once) and are applied here only by the ``passes_*``
helpers for the single-run criteria. Statistics over seeds (median, IQR) belong to the sweep
layer.
"""

from __future__ import annotations

import numpy as np

from .criteria import (
    C5_SPEARMAN,
    C5_TIP_BASE_RATIO,
    C6_F30,
    C7_D_MIN,
    C7_MID,
    C7_REST_FROM,
    C7_TIP_OVER_REST,
    C8_CENTRE_S,
    C8_EDGE_OVER_CENTRE,
    C8_EDGE_S,
    C11_DEPTH,
)
from .frame import _typeid_cells
from .frames import Frame, Trajectory
from .front import FrontAnalysis, Finger, analyze_front, front_roughness, sheet_front
from .profiles import (
    Profile,
    division_depths,
    orientation,
    speed_profile,
    traction_longitudinal,
    traction_transverse,
)
from .runinfo import run_event_times
from .voronoi import VoronoiImage
from .window import DEFAULT_WINDOW, windowed_frame

__all__ = [
    "finger_length",
    "leader_divisions",
    "finger_width",
    "finger_aspect",
    "front_std",
    "f30",
    "sideways_fraction",
    "speed_spearman",
    "tip_base_speed_ratio",
    "T_l_profile",
    "T_l_tip_metrics",
    "profile_correlation",
    "T_in_edge",
    "T_in_centre",
    "protrusions_per_100",
    "leader_events",
    "leader_demotions",
    "leader_history",
    "division_depth_fraction",
    "tip_speed_ratio",
    "finger_metrics",
    "passes_c5",
    "passes_c6",
    "passes_c7",
    "passes_c8",
]


def finger_length(finger: Finger) -> float:
    """L_f = y_tip - y_b [l0] (C1: >= ``criteria.C1_LENGTH`` at t_main)."""
    return float(finger.length)


def finger_width(finger: Finger) -> float:
    """W_f, width at mid-height [l0]."""
    return float(finger.width)


def finger_aspect(finger: Finger) -> float:
    """L_f / W_f (C1: >= ``criteria.C1_ASPECT``)."""
    return float(finger.aspect)


def front_std(fa: FrontAnalysis) -> float:
    """std(h) [l0] over 1 l0 bins of the sheet front outside fingers and wall margins (C2, C4d)."""
    return front_roughness(fa.front, fa.fingers)


def f30(frame: Frame, finger: Finger, elements=None) -> float:
    """Fraction of the finger's elements with |theta| <= 30 deg (C6, C9, C10; isotropic: 1/6)."""
    return orientation(frame, finger, elements=elements).f30


def sideways_fraction(frame: Frame, finger: Finger, elements=None) -> float:
    """Fraction with 60 <= |theta| <= 120 deg (C10: >= 0.4 at t_r + 100)."""
    return orientation(frame, finger, elements=elements).sideways


def _nonempty(p: Profile):
    ok = p.count > 0
    return p.centres[ok], p.mean[ok]


def speed_spearman(profile: Profile) -> float:
    """Spearman rho between the binned speed and d (C5: <= ``criteria.C5_SPEARMAN``). Uses
    non-empty bins."""
    d, v = _nonempty(profile)
    if d.size < 3 or np.ptp(v) == 0:  # a constant profile has no rank correlation
        return float("nan")
    from scipy import stats  # (imported here: scipy.stats takes about a second to import)

    return float(stats.spearmanr(d, v).statistic)


def tip_base_speed_ratio(profile: Profile) -> float:
    """Speed in the tip bin over speed in the base bin (C5: >= ``criteria.C5_TIP_BASE_RATIO``)."""
    return float(profile.mean[0] / profile.mean[-1]) if profile.mean[-1] > 0 else float("nan")


def T_l_profile(frame: Frame, finger: Finger, vimg: VoronoiImage, n_bins: int = 10) -> Profile:
    """The 10-bin T_l(d) profile [F0], T_l = -T . e_f (C4b, C7)."""
    return traction_longitudinal(frame, finger, vimg, n_bins)


def T_l_tip_metrics(profile: Profile) -> dict:
    """C7 numbers from a T_l(d) profile.

    ``tip`` (the d in [0, 0.1] bin), ``tip_is_max``, ``tip_over_rest`` (tip / max |T_l| over
    d >= 0.2, ``criteria.C7_REST_FROM``), ``mid_mean`` (mean over bin centres in [0.3, 0.8],
    ``criteria.C7_MID``), ``d_min`` (centre of the minimum bin).
    """
    c, m = profile.centres, profile.mean
    tip = float(m[0])
    finite = np.isfinite(m)
    rest = finite & (c >= C7_REST_FROM)
    rest_max = float(np.max(np.abs(m[rest]))) if rest.any() else float("nan")
    mid = finite & (c >= C7_MID[0]) & (c <= C7_MID[1])
    mm = np.where(finite, m, np.inf)
    return {
        "tip": tip,
        "tip_is_max": bool(finite[0] and tip >= np.nanmax(m)),
        "tip_over_rest": tip / rest_max if rest_max > 0 else float("inf"),
        "mid_mean": float(np.mean(m[mid])) if mid.any() else float("nan"),
        "d_min": float(c[np.argmin(mm)]) if finite.any() else float("nan"),
    }


def profile_correlation(a: Profile, b: Profile) -> float:
    """Pearson correlation between two profiles on the same bins, over bins filled in both (C4b)."""
    ok = np.isfinite(a.mean) & np.isfinite(b.mean)
    if ok.sum() < 3:
        return float("nan")
    return float(np.corrcoef(a.mean[ok], b.mean[ok])[0, 1])


def _tin(frame, finger, vimg, n_bins=10):
    return traction_transverse(frame, finger, vimg, n_bins)[1]


def T_in_edge(frame: Frame, finger: Finger, vimg: VoronoiImage, s_min: float = C8_EDGE_S
              ) -> float:
    """Mean T_in [F0] over elements with |s| >= ``s_min`` (0.4; C4c, C8: > 0)."""
    from .profiles import finger_coordinates

    fc = finger_coordinates(frame, finger, vimg)
    tin = -np.sign(fc["s"]) * (frame.traction[fc["elements"]] @ finger.normal)
    sel = np.abs(fc["s"]) >= s_min
    return float(tin[sel].mean()) if sel.any() else float("nan")


def T_in_centre(frame: Frame, finger: Finger, vimg: VoronoiImage, s_max: float = C8_CENTRE_S
                ) -> float:
    """Mean T_in [F0] over elements with |s| <= ``s_max`` (0.1; C8: edge mean >= 2x this)."""
    from .profiles import finger_coordinates

    fc = finger_coordinates(frame, finger, vimg)
    tin = -np.sign(fc["s"]) * (frame.traction[fc["elements"]] @ finger.normal)
    sel = np.abs(fc["s"]) <= s_max
    return float(tin[sel].mean()) if sel.any() else float("nan")


def protrusions_per_100(fa: FrontAnalysis) -> float:
    """One-cell-wide protrusions (width <= 1.5 l0, length >= 3 l0) per 100 l0 of front (C4d)."""
    return fa.protrusions_per_100()


def leader_history(traj: Trajectory, upto: int | None = None) -> set:
    """Cell ids that were leaders in any frame up to index ``upto`` (inclusive; default all)."""
    ids: set = set()
    for k, (_, cid, lead) in enumerate(_typeid_cells(traj)):
        if upto is not None and k > upto:
            break
        ids.update(cid[lead].tolist())
    return ids


def leader_events(traj: Trajectory, t_range: tuple[float, float] | None = None) -> dict:
    """Leader promotions and demotions seen between consecutive frames.

    A demotion: a cell id that is a leader in one frame and exists, not a leader, in the next. A
    promotion: the reverse. Changes faster than the output interval are not seen. Returns
    ``demotions`` and ``promotions``, lists of (time, cell id).
    """
    dem, pro = [], []
    prev = None
    for t, cid, lead in _typeid_cells(traj):
        if prev is not None and (t_range is None or t_range[0] <= t <= t_range[1]):
            pcid, plead = prev
            was = set(pcid[plead].tolist())
            now = set(cid[lead].tolist())
            alive = set(cid.tolist())
            dem += [(float(t), c) for c in sorted(was - now) if c in alive]
            pro += [(float(t), c) for c in sorted(now - was) if c in set(pcid.tolist())]
        prev = (cid, lead)
    return {"demotions": dem, "promotions": pro}


def leader_divisions(traj: Trajectory, upto: int | None = None) -> int:
    """Divisions of a leader up to frame ``upto`` (inclusive; default all): a division whose
    mother was a leader in the frame before (``Frame.division_mother``; the cell-size
    invariant counts them, since R_div^l is the leader's size in the SI).  On a view with an
    ``interval`` each frame lists the divisions since the view's previous frame, and a mother
    counts as a leader when she was one in that frame: open it on every frame to judge each
    division by the frame just before it."""
    n = 0
    prev: set = set()
    last = len(traj) - 1 if upto is None else min(int(upto), len(traj) - 1)
    for k in range(last + 1):
        fr = traj[k]
        n += sum(int(m) in prev for m in fr.division_mother)
        prev = set(fr.cell_tag[fr.leader_cells].tolist())
    return n


def leader_demotions(traj: Trajectory, t_range=None) -> int:
    """Number of leader demotions (C1: at most ``criteria.C1_DEMOTIONS_PER_FINGER`` per finger;
    C3: a rate >= ``criteria.C3_DEMOTION_RATIO`` x the full model's)."""
    return len(leader_events(traj, t_range)["demotions"])


def division_depth_fraction(
    traj: Trajectory, depth: float = C11_DEPTH, every: int = 1, t_range=None, **front_kw
) -> dict:
    """Fraction of divisions lying more than ``depth`` (5 l0) below h(x) (C11: >=
    ``criteria.C11_FRACTION``).

    Divisions logged with frame k are measured against the front of frame k (per pixel column of
    the sheet body). Returns ``fraction``, ``n`` (divisions with a front above them) and
    ``depths`` (array).
    """
    depths = []
    for k in range(0, len(traj), every):
        fr = traj[k]
        if t_range is not None and not (t_range[0] <= fr.time <= t_range[1]):
            continue
        if fr.divisions.shape[0] == 0:
            continue
        _, _, front = sheet_front(fr, **front_kw)
        depths.append(division_depths(fr.divisions, front.col_x, front.col_top))
    dd = np.concatenate(depths) if depths else np.zeros(0)
    dd = dd[np.isfinite(dd)]
    frac = float(np.mean(dd > depth)) if dd.size else float("nan")
    return {"fraction": frac, "n": int(dd.size), "depths": dd}


def tip_speed_ratio(
    traj: Trajectory, t0: float = 300.0, t1: float = 610.0, link: float = 10.0, **front_kw
) -> list[dict]:
    """Tip speed over the baseline front speed in [t0, t1] for each finger at t1 (C1: >=
    ``criteria.C1_TIP_SPEED_RATIO``).

    Each finger at the frame nearest t1 is followed backward, frame by frame, to the finger whose
    tip x is nearest (within ``link`` l0). Speeds are least-squares slopes of y_tip(t) and y_b(t).
    Returns a list of dicts ``tip_speed``, ``front_speed``, ``ratio``, ``n_frames``.
    """
    times = traj.times
    idx = np.flatnonzero((times >= t0 - 1e-9) & (times <= t1 + 1e-9))
    if idx.size < 2:
        return []
    hist = leader_history(traj, int(idx[-1]))
    series = []
    for k in idx:
        fa = analyze_front(traj[int(k)], leader_ids=hist, with_protrusions=False,
                           with_components=False, **front_kw)
        series.append((times[k], fa.baseline, [(f.tip[0], f.tip[1]) for f in fa.fingers]))
    out = []
    t_end, _, tips_end = series[-1]
    tb = np.array([s[0] for s in series])
    yb = np.array([s[1] for s in series])
    ok = np.isfinite(yb)
    vb = float(np.polyfit(tb[ok], yb[ok], 1)[0]) if ok.sum() >= 2 else float("nan")
    for x_end, y_end in tips_end:
        ts, ys = [t_end], [y_end]
        x = x_end
        for t, _, tips in reversed(series[:-1]):
            if not tips:
                break
            j = int(np.argmin([abs(tx - x) for tx, _ in tips]))
            if abs(tips[j][0] - x) > link:
                break
            x = tips[j][0]
            ts.append(t)
            ys.append(tips[j][1])
        vt = float(np.polyfit(ts, ys, 1)[0]) if len(ts) >= 2 else float("nan")
        out.append({"tip_speed": vt, "front_speed": vb,
                    "ratio": vt / vb if vb > 0 else float("inf"), "n_frames": len(ts)})
    return out


def _finite_mean(v: np.ndarray) -> float:
    """Mean of the finite values (nan if none: e.g. every cell born inside the window)."""
    v = v[np.isfinite(v)]
    return float(v.mean()) if v.size else float("nan")


def finger_metrics(frame: Frame, finger: Finger, vimg: VoronoiImage, n_bins: int = 10) -> dict:
    """All single-frame numbers of one finger (the rows of ``epifinger analyze``)."""
    sp = speed_profile(frame, finger, vimg, n_bins)
    tl = T_l_profile(frame, finger, vimg, n_bins)
    o = orientation(frame, finger)
    c7 = T_l_tip_metrics(tl)
    return {
        "length": finger_length(finger),
        "width": finger_width(finger),
        "aspect": finger_aspect(finger),
        "f30": o.f30,
        "sideways": o.sideways,
        "tip_x": float(finger.tip[0]),
        "tip_y": float(finger.tip[1]),
        "base_x": float(finger.base[0]),
        "axis": [float(finger.axis[0]), float(finger.axis[1])],
        "n_cells": int(finger.cells.size),
        "n_elements": int(finger.elements.size),
        "leaders": int(finger.leaders.size),
        "mean_speed": _finite_mean(np.hypot(*frame.vel[finger.elements].T)),
        "speed_spearman": speed_spearman(sp),
        "tip_base_speed_ratio": tip_base_speed_ratio(sp),
        "T_l_tip": c7["tip"],
        "T_l_mid_mean": c7["mid_mean"],
        "T_l_d_min": c7["d_min"],
        "T_in_edge": T_in_edge(frame, finger, vimg),
        "T_in_centre": T_in_centre(frame, finger, vimg),
    }


def passes_c5(profile: Profile) -> bool:
    """C5: Spearman rho(speed, d) <= -0.7 and tip-bin speed >= 2x base-bin speed."""
    return bool(speed_spearman(profile) <= C5_SPEARMAN
                and tip_base_speed_ratio(profile) >= C5_TIP_BASE_RATIO)


def passes_c6(frame: Frame, finger: Finger) -> bool:
    """C6: f30 >= 0.5 in the finger mask."""
    return bool(f30(frame, finger) >= C6_F30)


def passes_c7(profile: Profile) -> bool:
    """C7: tip bin is the maximum, > 0, >= 3x max |T_l| over d >= 0.2; mean T_l < 0 over
    d in [0.3, 0.8]; 0.3 <= d_min <= 0.7."""
    m = T_l_tip_metrics(profile)
    return bool(
        m["tip_is_max"] and m["tip"] > 0 and m["tip_over_rest"] >= C7_TIP_OVER_REST
        and m["mid_mean"] < 0 and C7_D_MIN[0] <= m["d_min"] <= C7_D_MIN[1]
    )


def passes_c8(frame: Frame, finger: Finger, vimg: VoronoiImage) -> bool:
    """C8: T_in > 0 for |s| >= 0.4 and the edge mean >= 2x the mean over |s| <= 0.1."""
    e, c = T_in_edge(frame, finger, vimg), T_in_centre(frame, finger, vimg)
    return bool(e > 0 and e >= C8_EDGE_OVER_CENTRE * c)


def removal_time(traj: Trajectory) -> float | None:
    """t_r of a leader-ablation run.

    The time of the run's first ``remove_leaders`` event when ``config.toml`` lies next to the
    trajectory (a run folder); otherwise read from the frames alone: the time of the first frame
    after the last frame holding a leader, when the run had leaders and its last frame has none
    (a frame at an event's time shows the state just before the event, so this is t_r plus one
    output interval for runs of this version).  ``None``: not an ablation run.
    """
    at = run_event_times(traj.path, "remove_leaders")
    if at is not None:
        return at[0] if at else None
    had = [bool(lead.any()) for _, _, lead in _typeid_cells(traj)]
    if not any(had) or had[-1]:
        return None
    last = max(i for i, h in enumerate(had) if h)
    return float(traj.times[last + 1])


def ablation_orientations(
    traj: Trajectory, t_r: float, delays=(50.0, 100.0), window: float = DEFAULT_WINDOW,
    **front_kw
) -> list[dict]:
    """Orientation of the finger's cells at t_r + delay (Fig 4; C9, C10).

    The fingers are those of the last frame at or before t_r that holds a leader (the frame at
    t_r itself in runs of this version, where a frame shows the state before the events of its
    step; the frame before it in older runs). Their cells are
    followed by cell id (the finger may dissolve, so it is not re-detected), and their velocities
    are measured against that frame's axis, as displacements over ``window`` t0 ending at each
    time (:mod:`.window`; 0: the stored instantaneous velocities). Returns one dict per
    (finger, delay) with ``finger``, ``delay``, ``time``, ``orientation``
    (:class:`Orientation`), ``f30``, ``sideways``, and ``length`` (L_f of the finger
    re-detected at that time, nan if none within 10 l0).
    """
    from .profiles import orientation_of

    times = traj.times
    before = np.flatnonzero(times <= t_r + 1e-9)
    if before.size == 0:
        return []
    k0 = int(before[-1])
    leads = [bool(lead.any()) for _, _, lead in _typeid_cells(traj)]
    if k0 > 0 and not leads[k0] and leads[k0 - 1]:
        k0 -= 1  # an older run's frame at t_r, taken after the removal
    hist = leader_history(traj, k0)
    fr0 = traj[k0]
    fa0 = analyze_front(fr0, leader_ids=hist, **front_kw)
    out = []
    for n, f in enumerate(fa0.fingers):
        ids = fr0.cell_id[0::2][f.cells]
        for delay in delays:
            t = t_r + delay
            if t > times.max() + 1e-9:
                continue
            k = int(np.argmin(np.abs(times - t)))
            fr = windowed_frame(traj, k, window)
            el = np.flatnonzero(np.isin(fr.cell_id, ids))
            o = orientation_of(fr.vel[el], f.axis)
            fa = analyze_front(fr, leader_ids=hist, **front_kw)
            near = [g for g in fa.fingers if abs(g.base[0] - f.base[0]) < 10.0]
            out.append({"finger": n, "delay": float(delay), "time": float(fr.time),
                        "orientation": o, "f30": o.f30, "sideways": o.sideways,
                        "length": near[0].length if near else float("nan"),
                        "length_at_removal": f.length})
    return out
