"""The paper's panels reproduced from every seed of a claims report, pooled.

Each ``pooled_*`` function takes a list of run folders (or ``(label, folder)`` pairs, the label
naming the run in legends: ``"seed 7"``) and the time(s) of the panel, measures every run from
its trajectory through the analysis layer, and returns a matplotlib Figure of the pooled panel:
the median per bin over all the fingers of all the runs and their interquartile range (a band
for profiles, whiskers for histograms), with the number of runs and fingers in the title and
what the band is in the legend.  Each frame is measured by
:class:`epifinger.analysis.measure.FrameMeasures` (velocities as cell displacements over 10 t0,
tractions averaged over the same frames, the fingers with the run's leader history): as
:mod:`.evaluate` measures the claims.  Every finger of a run counts (the claims use the longest).

==============================  =====================  ==================================
function                        paper                  claims
==============================  =====================  ==================================
:func:`pooled_speed_profile`    Fig 2D                 C5 (S1 at t_main)
:func:`pooled_orientation`      Fig 2F                 C6 (S1 at t_main)
:func:`pooled_traction_longitudinal` Fig 2T-B (3B)     C7 (S1 at t_main)
:func:`pooled_traction_transverse`   Fig 2T-C (3C)     C8 (S1 at t_main)
:func:`pooled_traction_s1_s3`   Fig 3A/B               C4 (S1 against S3 at t_c4)
:func:`pooled_orientation_ablation`  Fig 4A-D          C9, C10 (S4, S5 at t_r + 50, + 100)
:func:`pooled_divisions`        Movie S7               C11 (S7 up to t_main)
==============================  =====================  ==================================

A panel that cannot be drawn (no run, no finger in any run) raises :class:`MissingPanel`
whose message says why; :func:`claim_panels` (used by the report) turns that into a
``{"missing": ..., "why": ...}`` entry and writes the others as
``REPORT/figures/pooled_<name>.png`` (:func:`write_panel`).  Nothing is cached on disk: the
measurements of one run at one time are kept in memory for the panels of one call
(``cache``), so the four S1 panels read each S1 run once.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from ..analysis.claims import ablation_orientations, removal_time  # noqa: E402
from ..analysis.frames import open_trajectory  # noqa: E402
from ..analysis.measure import FrameMeasures  # noqa: E402
from ..analysis.profiles import Orientation, Profile  # noqa: E402
from ..analysis.window import DEFAULT_WINDOW  # noqa: E402
from ..render.figures import (  # noqa: E402
    D_LABEL,
    S_LABEL,
    division_histogram,
    plot_division_map,
    plot_profiles,
    pool_profiles,
    value_text,
)
from ..render.movie import time_label  # noqa: E402

__all__ = ["MissingPanel", "RunFingers", "measure_fingers", "pooled_speed_profile",
           "pooled_orientation", "pooled_traction_longitudinal", "pooled_traction_transverse",
           "pooled_traction_s1_s3", "pooled_orientation_ablation", "pooled_divisions",
           "write_panel", "claim_panels", "PANELS"]

_W = f"{DEFAULT_WINDOW:g} t0"
SPEED_LABEL = f"speed |v| [l0/t0] (cell displacement over {_W})"
TL_LABEL = f"$T_l$ [F0] (+: toward the base; mean over {_W})"
TIN_LABEL = f"$T_{{in}}$ [F0] (+: inward; mean over {_W})"
TRACTION_LABEL = f"traction [F0] (mean over {_W})"
ANGLE_LABEL = f"angle of v from $e_f$ [deg] (+: ccw; v over {_W})"
FRACTION_LABEL = "fraction of the finger's elements per bin [-]"


class MissingPanel(Exception):
    """A pooled panel that cannot be drawn (no run, no finger); the message says why."""


@dataclass
class RunFingers:
    """What one run contributes to the finger panels at one time.

    One entry per finger of the frame (all its fingers) in each list; ``why`` says why there is
    none (empty when there are fingers).  ``time`` is the frame's time (None when the run could
    not be read at that time).
    """

    label: str
    run: Path
    time: float | None
    speed: list[Profile] = field(default_factory=list)
    T_l: list[Profile] = field(default_factory=list)
    T_t: list[Profile] = field(default_factory=list)
    T_in: list[Profile] = field(default_factory=list)
    orientation: list[Orientation] = field(default_factory=list)
    why: str = ""

    @property
    def n_fingers(self) -> int:
        return len(self.speed)


def _runs(runs) -> list[tuple[str, Path, float | None]]:
    """``(label, folder, interval)`` from folders, ``(label, folder)`` pairs or triples; a bare
    folder is ``run i``.  ``interval`` [t0]: measure the run on its frames at multiples of it
    (a run written more often than the cadence it is measured at; None: every frame)."""
    out = []
    for i, r in enumerate(runs or []):
        if isinstance(r, (tuple, list)):
            out.append((str(r[0]), Path(r[1]), r[2] if len(r) > 2 else None))
        else:
            out.append((f"run {i + 1}", Path(r), None))
    return out


def measure_fingers(run: str | os.PathLike, time: float, label: str = "",
                    n_bins: int = 10, interval: float | None = None) -> RunFingers:
    """Speed, orientation and traction profiles of every finger of ``run`` at ``time``.

    Measured as the claims are (:class:`~epifinger.analysis.measure.FrameMeasures`: the
    windowed frame, the fingers with the leader history up to that frame).  A run that cannot
    be read, or holds no frame at ``time``, or has no finger there, comes back with no fingers
    and ``why``.
    ``interval``: measured on the run's frames at multiples of it only (None: every frame).
    """
    run = Path(run)
    try:
        traj = open_trajectory(run, interval=interval)
    except Exception as e:  # a run the analysis cannot read: reported, not raised
        return RunFingers(label, run, None, why=f"cannot read the run ({type(e).__name__}: {e})")
    with traj:
        try:
            k = traj.index_at(time)
        except ValueError as e:
            return RunFingers(label, run, None, why=f"no frame at that time ({e})")
        m = FrameMeasures(traj, k, n_bins=n_bins)
        rf = RunFingers(label, run, float(m.frame.time), speed=list(m.speed_profiles),
                        T_l=list(m.T_l_profiles),
                        T_t=[tt for tt, _ in m.transverse_profiles],
                        T_in=[tin for _, tin in m.transverse_profiles],
                        orientation=list(m.orientations), why=m.no_finger or "")
    return rf


def _collect(runs, time: float, cache: dict | None) -> list[RunFingers]:
    out = []
    for label, run, interval in _runs(runs):
        key = (str(run.resolve()), float(time), interval)
        rf = cache.get(key) if cache is not None else None
        if rf is None:
            rf = measure_fingers(run, time, label, interval=interval)
            if cache is not None:
                cache[key] = rf
        if rf.label != label:  # the same run under another name
            rf = RunFingers(**{**rf.__dict__, "label": label})
        out.append(rf)
    return out


# --------------------------------------------------------------------------------------------
# words


def _plural(n: int, word: str) -> str:
    return f"{n} {word}" if n == 1 else f"{n} {word}s"


def _times(ts) -> str:
    """``t = 610 t0``, or ``t = 609.5-610 t0`` when the runs' frames differ."""
    ts = sorted({round(float(t), 6) for t in ts if t is not None})
    if not ts:
        return ""
    if len(ts) == 1:
        return time_label(ts[0])
    lo, hi = time_label(ts[0]), time_label(ts[-1])
    return f"{lo[:-3]}-{hi[len('t = '):]}"


def _counts(rfs: list[RunFingers]) -> tuple[int, int, int]:
    """(runs, runs with a finger, fingers)."""
    return len(rfs), sum(1 for r in rfs if r.n_fingers), sum(r.n_fingers for r in rfs)


def _n_text(rfs: list[RunFingers]) -> str:
    """``5 runs (4 with a finger), 6 fingers``."""
    n, m, f = _counts(rfs)
    with_f = "" if m == n else f" ({m} with a finger)"
    return f"{_plural(n, 'run')}{with_f}, {_plural(f, 'finger')}"


def _band(rfs: list[RunFingers]) -> str:
    """``median and interquartile range over 6 fingers of 4 seeds``."""
    _, m, f = _counts(rfs)
    return f"median and interquartile range over {_plural(f, 'finger')} of {_plural(m, 'seed')}"


def _no_finger(rfs: list[RunFingers], condition: str, time: float) -> str:
    if not rfs:
        return f"no completed run of {condition}"
    whys = "; ".join(f"{r.label}: {r.why}" for r in rfs)
    return (f"no finger in any of the {_plural(len(rfs), 'run')} of {condition} at "
            f"{time_label(time)} ({whys})")


def _fig(ncols=1, nrows=1, size=(6.0, 4.6), **kw):
    fig, axes = plt.subplots(nrows, ncols, figsize=size, layout="constrained", squeeze=False,
                             **kw)
    return fig, axes


# --------------------------------------------------------------------------------------------
# profiles


def _profile_axes(ax, rfs: list[RunFingers], attr: str, color, label_prefix="",
                  faint=True):
    """One pooled profile (median line, IQR band) and, faint, each finger's profile."""
    profs = [p for r in rfs for p in getattr(r, attr)]
    _, m, f = _counts(rfs)
    what = f"{_plural(f, 'finger')} of {_plural(m, 'seed')}"
    if faint:
        for i, p in enumerate(profs):
            ok = p.count > 0
            ax.plot(p.centres[ok], p.mean[ok], "-", color=color, lw=0.6, alpha=0.35,
                    label="one finger (mean per bin)" if i == 0 else None)
    plot_profiles(profs, ax, label=f"{label_prefix}median of {what}", color=color,
                  band_label=f"{label_prefix}interquartile range over the {what}")
    return profs


def _one_profile_panel(runs, time, attr, what, fig_tag, condition, ylabel, cache):
    rfs = _collect(runs, time, cache)
    if not sum(r.n_fingers for r in rfs):
        raise MissingPanel(_no_finger(rfs, condition, time))
    fig, axes = _fig()
    ax = axes[0][0]
    _profile_axes(ax, rfs, attr, "tab:blue")
    if attr != "speed":
        ax.axhline(0, color="0.5", lw=0.5)
    ax.set_xlabel(D_LABEL)
    ax.set_ylabel(ylabel)
    ax.legend(fontsize=7, title=_band(rfs), title_fontsize=7)
    ax.set_title(f"{fig_tag}: {what}, {condition}, all seeds pooled\n"
                 f"{_times(r.time for r in rfs)}; {_n_text(rfs)}", fontsize=9)
    return fig


def pooled_speed_profile(runs, time: float, *, condition: str = "S1",
                         cache: dict | None = None):
    """Fig 2D (C5): speed(d) of every finger of every run at ``time``, pooled.

    Parameters
    ----------
    runs : list of path or (label, path)
        Run folders (each with its ``trajectory.gsd``).
    time : float
        t0 since the release (the frame nearest to it in each run).
    condition : str
        The experiment, for the title.
    cache : dict, optional
        Measurements shared between the panels of one report (in memory).

    Returns
    -------
    matplotlib.figure.Figure
        Raises :class:`MissingPanel` when no run has a finger at ``time``.
    """
    return _one_profile_panel(runs, time, "speed", "speed along the finger", "Fig 2D",
                              condition, SPEED_LABEL, cache)


def pooled_traction_longitudinal(runs, time: float, *, condition: str = "S1",
                                 cache: dict | None = None):
    """Fig 2T-B / 3B (C7): T_l(d) of every finger of every run at ``time``, pooled.

    Parameters and result as :func:`pooled_speed_profile`.
    """
    return _one_profile_panel(runs, time, "T_l", "longitudinal traction along the finger",
                              "Fig 2T-B", condition, TL_LABEL, cache)


def pooled_traction_transverse(runs, time: float, *, condition: str = "S1",
                               cache: dict | None = None):
    """Fig 2T-C / 3C (C8): T_t(s) and T_in(s) of every finger of every run at ``time``, pooled.

    Parameters and result as :func:`pooled_speed_profile`.
    """
    rfs = _collect(runs, time, cache)
    if not sum(r.n_fingers for r in rfs):
        raise MissingPanel(_no_finger(rfs, condition, time))
    fig, axes = _fig()
    ax = axes[0][0]
    _profile_axes(ax, rfs, "T_t", "tab:blue", "$T_t$ (+: along $e_t$): ", faint=False)
    _profile_axes(ax, rfs, "T_in", "tab:orange", "$T_{in}$ (+: inward): ", faint=False)
    ax.axhline(0, color="0.5", lw=0.5)
    for x in (-0.4, 0.4):  # C8's edges
        ax.axvline(x, color="0.6", lw=0.5, ls=":",
                   label="|s| = 0.4: C8's edges" if x > 0 else None)
    ax.set_xlabel(S_LABEL)
    ax.set_ylabel(TRACTION_LABEL)
    ax.legend(fontsize=7, title=_band(rfs), title_fontsize=7)
    ax.set_title(f"Fig 2T-C: transverse traction across the finger, {condition}, all seeds "
                 f"pooled\n{_times(r.time for r in rfs)}; {_n_text(rfs)}", fontsize=9)
    return fig


def pooled_traction_s1_s3(runs_s1, runs_s3, time: float, *, cache: dict | None = None,
                          conditions=("S1 (full model)", "S3 (no cable)")):
    """Fig 3A/B (C4): T_l(d) and T_in(s) of S1 against S3 at ``time`` (t_c4), two pooled curves
    on each axes.

    Drawn when either condition has a finger (the other is named as missing in the legend);
    :class:`MissingPanel` when neither has one.
    """
    sets = [(conditions[0], _collect(runs_s1, time, cache), "tab:blue"),
            (conditions[1], _collect(runs_s3, time, cache), "tab:red")]
    if not any(r.n_fingers for _, rfs, _ in sets for r in rfs):
        raise MissingPanel("; ".join(_no_finger(rfs, c, time) for c, rfs, _ in sets))
    fig, axes = _fig(2, 1, (11.0, 4.8))
    for ax, attr, xl, yl, what in ((axes[0][0], "T_l", D_LABEL, TL_LABEL,
                                    "A: longitudinal traction along the finger"),
                                   (axes[0][1], "T_in", S_LABEL, TIN_LABEL,
                                    "B: inward traction across the finger")):
        absent = []
        for cond, rfs, color in sets:
            if sum(r.n_fingers for r in rfs):
                _profile_axes(ax, rfs, attr, color, f"{cond.split()[0]}: ", faint=False)
            else:
                absent.append(Patch(color="none", label=f"{cond.split()[0]}: no finger in "
                                                        f"{_plural(len(rfs), 'run')}"))
        ax.axhline(0, color="0.5", lw=0.5)
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        h, lab = ax.get_legend_handles_labels()
        ax.legend(h + absent, lab + [a.get_label() for a in absent], fontsize=7,
                  title="median and interquartile range over each condition's fingers",
                  title_fontsize=7)
        ax.set_title(what, fontsize=9)
    counts = "; ".join(f"{c}: {_n_text(rfs)}" for c, rfs, _ in sets)
    ts = _times(r.time for _, rfs, _ in sets for r in rfs)
    fig.suptitle(f"Fig 3A/B: {conditions[0]} against {conditions[1]}, all seeds pooled, "
                 f"{ts}\n{counts}", fontsize=9)
    return fig


# --------------------------------------------------------------------------------------------
# orientation histograms


def _orientation_profile(o: Orientation) -> Profile:
    """An orientation histogram as a profile of fractions (every bin counts), to pool."""
    nb = o.counts.size
    return Profile(0.5 * (o.edges[1:] + o.edges[:-1]), o.fraction.astype(float),
                   np.full(nb, float(o.n)), np.full(nb, np.nan), o.edges, "fraction", "theta")


def _draw_orientations(ax, items: list[tuple[str, list[Orientation]]], color="tab:blue",
                       title_band: str = "") -> float:
    """Median fraction per bin (bars) with IQR whiskers over the fingers of ``items``
    ``[(seed label, its fingers' orientations)]``; f30 of each seed in the legend.

    Returns the median f30 over the fingers.
    """
    os_ = [o for _, ors in items for o in ors if o.n > 0]
    if not os_:
        raise MissingPanel("no element of the fingers moved over the window")
    pp = pool_profiles([_orientation_profile(o) for o in os_])
    w = np.diff(pp.edges)
    f30s = [o.f30 for o in os_]
    med30 = float(np.median(f30s))
    ax.axvspan(-30, 30, color="tab:green", alpha=0.15, lw=0,
               label=f"|angle| <= 30 deg: median f30 = {value_text(med30)}")
    ax.bar(pp.edges[:-1], pp.median, width=w, align="edge", color=color, alpha=0.75,
           edgecolor="k", lw=0.3, label=f"median fraction per {float(w[0]):g} deg bin")
    some = pp.q75 > 0  # (no zero-length whiskers along the axis)
    ax.errorbar(pp.centres[some], pp.median[some],
                yerr=[(pp.median - pp.q25)[some], (pp.q75 - pp.median)[some]],
                fmt="none", ecolor="k", elinewidth=0.8, capsize=1.5,
                label="whiskers: interquartile range")
    handles, labels = ax.get_legend_handles_labels()
    for lab, ors in items:
        vals = ", ".join(value_text(o.f30) for o in ors if o.n > 0)
        handles.append(Line2D([], [], ls="none"))
        labels.append(f"{lab}: f30 = {vals}" if vals else f"{lab}: no finger")
    ax.legend(handles, labels, fontsize=6, loc="upper right", title=title_band,
              title_fontsize=6, handlelength=1.2)
    ax.set_xlim(-180, 180)
    # head room for the legend above the bars (shared y: the largest wins)
    top = float(np.nanmax(np.r_[pp.q75, pp.median]))
    want = min(1.6 * top, 1.0) if top < 0.95 else 1.05
    shared = len(ax.get_shared_y_axes().get_siblings(ax)) > 1
    ax.set_ylim(0.0, max(want, ax.get_ylim()[1]) if shared else want)
    ax.set_xticks([-180, -90, -30, 0, 30, 90, 180])
    ax.set_xlabel(ANGLE_LABEL)
    ax.set_ylabel(FRACTION_LABEL)
    return med30


def pooled_orientation(runs, time: float, *, condition: str = "S1",
                       cache: dict | None = None):
    """Fig 2F (C6): the orientation histogram of every finger of every run at ``time``, pooled
    (median fraction per 15 deg bin, IQR whiskers; each seed's f30 in the legend).

    Parameters and result as :func:`pooled_speed_profile`.
    """
    rfs = _collect(runs, time, cache)
    if not sum(r.n_fingers for r in rfs):
        raise MissingPanel(_no_finger(rfs, condition, time))
    fig, axes = _fig(size=(6.5, 4.8))
    ax = axes[0][0]
    med = _draw_orientations(ax, [(r.label, r.orientation) for r in rfs], "tab:blue",
                             _band(rfs))
    ax.set_title(f"Fig 2F: velocity orientation in the finger, {condition}, all seeds pooled\n"
                 f"{_times(r.time for r in rfs)}; {_n_text(rfs)}; median f30 = {value_text(med)}",
                 fontsize=9)
    return fig


def _ablation_run(label: str, run: Path, delays, interval: float | None = None) -> dict:
    """``{"t_r", "by_delay": {delay: [(time, Orientation)]}, "why"}`` of one ablation run
    (measured on its frames at multiples of ``interval`` only; None: every frame)."""
    try:
        traj = open_trajectory(run, interval=interval)
    except Exception as e:
        return {"t_r": None, "by_delay": {}, "why": f"cannot read the run ({type(e).__name__})"}
    with traj:
        t_r = removal_time(traj)
        if t_r is None:
            return {"t_r": None, "by_delay": {}, "why": "its leaders are never removed"}
        res = ablation_orientations(traj, t_r, delays=tuple(delays))
    by: dict = {}
    for r in res:
        by.setdefault(float(r["delay"]), []).append((r["time"], r["orientation"]))
    why = "" if res else f"no finger in the last frame before t_r = {t_r:g} t0"
    return {"t_r": t_r, "by_delay": by, "why": why}


def pooled_orientation_ablation(runs_s4, runs_s5, delays=(50.0, 100.0), *,
                                conditions=("S4 (leader removed, cable kept)",
                                            "S5 (leader and cable removed)")):
    """Fig 4A-D (C9, C10): orientation histograms of the finger's cells of S4 against S5 at
    t_r + each delay, pooled over the fingers of all runs.

    Each run's t_r is read from its trajectory and the cells of its fingers at t_r followed
    (:func:`~epifinger.analysis.claims.ablation_orientations`, its default window of 10 t0).
    One row per condition, one column per delay.  :class:`MissingPanel` when no run of either
    condition has a finger to follow.
    """
    delays = [float(d) for d in delays]
    rows = []
    for cond, runs in zip(conditions, (runs_s4, runs_s5)):
        rows.append((cond, [(lab, _ablation_run(lab, run, delays, iv))
                             for lab, run, iv in _runs(runs)]))
    if not any(a["by_delay"] for _, rr in rows for _, a in rr):
        raise MissingPanel("; ".join(
            (f"{c}: " + ("; ".join(f"{lab}: {a['why']}" for lab, a in rr) if rr
                         else "no completed run")) for c, rr in rows))
    fig, axes = _fig(len(delays), 2, (5.2 * len(delays), 8.6), sharey=True)
    t_rs = [a["t_r"] for _, rr in rows for _, a in rr if a["t_r"] is not None]
    for i, (cond, rr) in enumerate(rows):
        for j, d in enumerate(delays):
            ax = axes[i][j]
            items = [(lab, [o for _, o in a["by_delay"].get(d, []) if o.n > 0])
                     for lab, a in rr]
            n_f = sum(len(ors) for _, ors in items)
            m = sum(1 for _, ors in items if ors)
            ts = _times(t for _, a in rr for t, _ in a["by_delay"].get(d, []))
            head = f"{cond.split()[0]}, t_r + {d:g} t0" + (f" ({ts})" if ts else "")
            if not n_f:
                ax.text(0.5, 0.5, "no finger to follow\n" + "\n".join(
                    f"{lab}: {a['why'] or 'the run ends before this time'}" for lab, a in rr),
                    ha="center", va="center", fontsize=7, transform=ax.transAxes, wrap=True)
                ax.set_xlim(-180, 180)
                ax.set_xlabel(ANGLE_LABEL)
                ax.set_ylabel(FRACTION_LABEL)
                ax.set_title(f"{head}: {_plural(len(rr), 'run')}, no finger", fontsize=9)
                continue
            band = (f"median and interquartile range over {_plural(n_f, 'finger')} of "
                    f"{_plural(m, 'seed')}")
            med = _draw_orientations(ax, items, "tab:blue" if i == 0 else "tab:red", band)
            ax.set_title(f"{head}\n{_plural(len(rr), 'run')}, {_plural(n_f, 'finger')}; "
                         f"median f30 = {value_text(med)}", fontsize=9)
    fig.suptitle(f"Fig 4: velocity orientation of the cells of the finger at the leader "
                 f"removal ({_times(t_rs).replace('t =', 't_r =')}), all seeds pooled\n"
                 f"{conditions[0]} against {conditions[1]}", fontsize=9)
    return fig


# --------------------------------------------------------------------------------------------
# divisions


def pooled_divisions(runs, time: float, *, condition: str = "S7", bin_size: float = 2.0):
    """Movie S7's division map (C11): the divisions of every run up to ``time`` in one 2-D
    histogram, with the front h(x) of the first run (the first seed) at ``time`` drawn on top.

    :class:`MissingPanel` when no run can be read up to ``time``.
    """
    pts, ts, whys = [], [], []
    front = None
    n_runs = 0
    box = None
    ytop = 1.0
    t_range = None
    for lab, run, _ in _runs(runs):  # every frame: each frame logs its own divisions
        try:
            traj = open_trajectory(run)
        except Exception as e:
            whys.append(f"{lab}: cannot read the run ({type(e).__name__})")
            continue
        with traj:
            try:
                k = traj.index_at(time)
            except ValueError as e:
                whys.append(f"{lab}: {e}")
                continue
            dh = division_histogram(traj, bin_size, upto=k)
            n_runs += 1
            pts.append(np.c_[dh["x"], dh["y"]])
            ts.append(dh["t"])
            box = box or (dh["Lx"], dh["periodic_x"])
            ytop = max(ytop, dh["extent"][3])
            t_range = dh["t_range"] if t_range is None else (
                min(t_range[0], dh["t_range"][0]), max(t_range[1], dh["t_range"][1]))
            if front is None:  # the front of the positions (the window changes no position)
                m = FrameMeasures(traj, k)
                front = (lab, m.front, m.frame.time)
    if not n_runs:
        raise MissingPanel(f"no run of {condition} reaches {time_label(time)}"
                           + (f" ({'; '.join(whys)})" if whys else ""))
    P = np.vstack(pts)
    Lx, periodic = box
    nx = max(1, int(np.ceil(Lx / bin_size)))
    ny = max(1, int(round(ytop / bin_size)))
    H, _, _ = np.histogram2d(P[:, 1], P[:, 0], bins=(ny, nx),
                             range=((0, ny * bin_size), (0, nx * bin_size)))
    lab, fa, ft = front
    hist = {"counts": H, "extent": (0, nx * bin_size, 0, ny * bin_size), "x": P[:, 0],
            "y": P[:, 1], "t": np.concatenate(ts), "t_range": t_range, "bin_size": bin_size,
            "Lx": Lx, "periodic_x": periodic, "front_x": fa.front.x, "front_h": fa.front.h,
            "front_valid": fa.front.valid, "front_time": ft, "front_label": lab,
            "wall_margin": fa.params["wall_margin"]}
    fig, axes = _fig(size=(8.0, 5.0))
    ax = plot_division_map(hist, axes[0][0])
    lo, hi = (time_label(t)[len("t = "):-len(" t0")] for t in t_range)
    ax.set_title(f"Movie S7: divisions of {condition} from t = {lo} to {hi} t0, all seeds "
                 f"pooled: {P.shape[0]} divisions in {_plural(n_runs, 'run')}\n"
                 f"(the front drawn is that of {lab})", fontsize=9)
    return fig


# --------------------------------------------------------------------------------------------
# the report


def write_panel(fig, folder: str | os.PathLike, name: str, dpi: int = 120) -> Path:
    """Save ``fig`` as ``FOLDER/pooled_<name>.png``, close it and return the path."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"pooled_{name}.png"
    try:
        fig.savefig(path, dpi=dpi)
    finally:
        plt.close(fig)
    return path


#: claim -> pooled panels of its section (names of ``REPORT/figures/pooled_<name>.png``)
PANELS = {
    "C4": ["traction_s1_s3"],
    "C5": ["speed_profile"],
    "C6": ["orientation"],
    "C7": ["traction_longitudinal"],
    "C8": ["traction_transverse"],
    "C9": ["orientation_ablation"],
    "C10": ["orientation_ablation"],
    "C11": ["divisions"],
}


def claim_panels(report: str | os.PathLike, scale, runs: dict) -> dict:
    """Draw and write every pooled panel of a claims report.

    Parameters
    ----------
    report : path
        The report folder; the panels go to ``REPORT/figures/pooled_<name>.png``.
    scale : Scale
        Its times (``t_main``, ``t_c4``, ``delays``: the first two after t_r).
    runs : dict
        experiment -> list of run folders or ``(label, folder)`` pairs (every completed seed).

    Returns
    -------
    dict
        claim -> list of entries, each a path relative to ``report`` (str) or
        ``{"missing": "pooled_<name>", "why": ...}`` for a panel that could not be made.
    """
    report = Path(report)
    folder = report / "figures"
    cache: dict = {}
    delays = sorted(scale.delays)[:2]
    s1, t = runs.get("s1", []), scale.t_main
    makers = {
        "traction_s1_s3": lambda: pooled_traction_s1_s3(s1, runs.get("s3", []), scale.t_c4,
                                                        cache=cache),
        "speed_profile": lambda: pooled_speed_profile(s1, t, cache=cache),
        "orientation": lambda: pooled_orientation(s1, t, cache=cache),
        "traction_longitudinal": lambda: pooled_traction_longitudinal(s1, t, cache=cache),
        "traction_transverse": lambda: pooled_traction_transverse(s1, t, cache=cache),
        "orientation_ablation": lambda: pooled_orientation_ablation(
            runs.get("s4", []), runs.get("s5", []), delays),
        "divisions": lambda: pooled_divisions(runs.get("s7", []), t),
    }
    done: dict = {}
    out: dict = {}
    for cid, names in PANELS.items():
        for name in names:
            if name not in done:
                before = set(plt.get_fignums())
                try:
                    done[name] = str(write_panel(makers[name](), folder, name)
                                     .relative_to(report))
                except MissingPanel as e:
                    done[name] = {"missing": f"pooled_{name}", "why": str(e)}
                except Exception as e:  # a panel lost is shown as missing, not a lost report
                    done[name] = {"missing": f"pooled_{name}",
                                  "why": f"{type(e).__name__}: {e}"}
                for n in set(plt.get_fignums()) - before:  # a figure left by a failure
                    plt.close(n)
            out.setdefault(cid, []).append(done[name])
    return out
