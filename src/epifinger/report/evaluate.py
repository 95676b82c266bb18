"""The claims C1-C12 (docs/CLAIMS.md) evaluated on the runs of a claims report.

:func:`run_quantities` measures what one run contributes (cached next to the run as
``claims.json``, so a rerun of the report does not measure again); :func:`evaluate` turns the
quantities of every run into one record per claim: ``id``, ``criterion``, ``values`` (per seed),
``pass_fraction`` and ``verdict``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ..analysis import ANALYSIS_VERSION
from ..analysis import claims as C
from ..analysis.criteria import (
    C1_ASPECT,
    C1_DEMOTIONS_PER_FINGER,
    C1_LENGTH,
    C1_TIP_SPEED_RATIO,
    C2_FRONT_STD,
    C3_DEMOTION_RATIO,
    C3_LENGTH_FRACTION,
    C4_FRONT_STD_RATIO,
    C4_LENGTH_FRACTION,
    C4_PROTRUSION_RATIO,
    C4_T_IN_KEPT,
    C4_T_L_CORRELATION,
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
    C9_F30_KEPT,
    C9_LENGTH_KEPT,
    C10_F30,
    C10_LENGTH_KEPT,
    C10_SIDEWAYS,
    C11_DEPTH,
    C11_FRACTION,
    C12_VARIATION,
    PASS_FRACTION,
    meets_c1_size,
)
from ..analysis.criteria import CELL_SIZE_LIMITS as _I1
from ..analysis.frames import open_trajectory
from ..analysis.measure import FrameMeasures
from ..analysis.shape import BULK_G, COLLAPSED_LENGTH, GRADED_G, cell_size_parts
from .plan import C12_VARIANTS, Scale

__all__ = ["CLAIMS", "run_quantities", "evaluate"]


def _pct(x: float) -> str:
    """A fraction as a percentage in a criterion's text: 0.8 -> ``80 %``."""
    return f"{100 * x:g} %"

#: id -> (what the paper finds, in this project's words; the criterion checked), the numbers
#: of each criterion those of epifinger.analysis.criteria
CLAIMS = {
    "C1": ("With a leader, graded followers and the cable, a stable finger grows and stays "
           "attached to the sheet.",
           f"at t_main, in >= {_pct(PASS_FRACTION)} of seeds: a finger with L_f >= "
           f"{C1_LENGTH:g} l0, L_f/W_f >= {C1_ASPECT:g}, its tip at >= {C1_TIP_SPEED_RATIO:g}x "
           f"the baseline front speed over the tip window, <= {C1_DEMOTIONS_PER_FINGER} leader "
           "demotions per finger, no detachment"),
    "C2": ("Without leaders the front stays flat.",
           "at t_main: no bump of the front meets C1's size criterion (leaders or not) and "
           f"std(h) <= {C2_FRONT_STD:g} l0"),
    "C3": ("Without the graded behaviour of followers no finger forms.",
           f"L_f <= {C3_LENGTH_FRACTION:g} x the median L_f of S1; leader demotions >= "
           f"{C3_DEMOTION_RATIO:g}x those of S1"),
    "C4": ("Without the cable a finger still forms with a similar longitudinal traction, but "
           "the inward transverse traction is lost and the boundary is rougher.",
           f"at t_c4, against S1: (a) L_f >= {C4_LENGTH_FRACTION:g} L_f(S1); (b) Pearson >= "
           f"{C4_T_L_CORRELATION:g} between the 10-bin T_l(d) profiles; (c) mean T_in over "
           f"|s| >= {C8_EDGE_S:g} drops by >= {_pct(1 - C4_T_IN_KEPT)}; (d) std(h) >= "
           f"{C4_FRONT_STD_RATIO:g}x and one-cell protrusions >= {C4_PROTRUSION_RATIO:g}x per "
           "100 l0"),
    "C5": ("Cells move fastest at the tip; speed falls toward the base.",
           f"Spearman rho(speed, d) <= {C5_SPEARMAN:g} and tip-bin speed >= "
           f"{C5_TIP_BASE_RATIO:g}x base-bin speed"),
    "C6": ("Velocities inside the finger point along it.",
           f"f30 >= {C6_F30:g} in the finger at t_main (isotropic: 1/6)"),
    "C7": ("Longitudinal traction is large and positive at the tip, slightly negative further "
           "back with a minimum mid-finger.",
           f"the d in [0, 0.1] bin is the maximum, > 0 and >= {C7_TIP_OVER_REST:g}x max |T_l| "
           f"over d >= {C7_REST_FROM:g}; mean T_l < 0 over d in [{C7_MID[0]:g}, {C7_MID[1]:g}]; "
           f"{C7_D_MIN[0]:g} <= d_min <= {C7_D_MIN[1]:g}"),
    "C8": ("Transverse traction is largest at the sides and points inward.",
           f"T_in > 0 for |s| >= {C8_EDGE_S:g} and its edge mean >= {C8_EDGE_OVER_CENTRE:g}x "
           f"the mean over |s| <= {C8_CENTRE_S:g}"),
    "C9": ("Removing the leader but keeping the cable keeps the shape in part and loses the "
           "polarity.",
           f"L_f(t_r + 100) >= {C9_LENGTH_KEPT:g} L_f(t_r) and f30(t_r + 100) <= "
           f"{C9_F30_KEPT:g} f30(t_r)"),
    "C10": ("Removing the leader and the cable dissolves the finger, its cells move sideways.",
            f"L_f(t_r + 200) <= {C10_LENGTH_KEPT:g} L_f(t_r); at t_r + 100 f30 <= {C10_F30:g} "
            f"and the 60-120 deg fraction >= {C10_SIDEWAYS:g}; f30 at t_r + 50 and t_r + 100 "
            "below S4's"),
    "C11": ("Cells divide mostly away from the front.",
            f">= {_pct(C11_FRACTION)} of divisions lie more than {C11_DEPTH:g} l0 below h(x) "
            "(soft)"),
    "C12": ("The results do not hinge on the exact parameters.",
            f"C1 still passes (>= {_pct(PASS_FRACTION)} of seeds) with m_max, R_LC, D, the cable "
            f"contraction and the leader adhesion each varied by -{_pct(C12_VARIATION)} and "
            f"+{_pct(C12_VARIATION)}"),
    # an invariant of the model, not a claim of the paper: the SI's cells have a hard core
    # and the leader is the larger cell (docs/CLAIMS.md, "Invariants")
    "I1": ("Cells keep their size: no cell collapses onto one point, the leader is the larger "
           "cell and the graded followers are not smaller than the bulk.",
           f"S1 at t_main: <= {_pct(_I1['collapsed_fraction'])} of cells shorter than "
           f"{COLLAPSED_LENGTH:g} l0, no leader shorter than {_I1['leader_min']:g} l0, the "
           f"leaders' median length >= {_I1['leader_median']:g} l0, the graded followers' "
           f"(g > {GRADED_G:g}) median length >= {_I1['graded_over_bulk']:g}x the bulk's "
           f"(g < {BULK_G:g}); leader divisions counted"),
}


def _f(v) -> float:
    v = float(v)
    return v if math.isfinite(v) else math.nan


def _profile(p) -> list:
    return [_f(x) for x in p.mean]


def _main_quantities(run: Path, traj, scale: Scale) -> dict:
    q: dict = {}
    at: dict[int, FrameMeasures] = {}  # one measurement per frame (t_main and t_c4 may share)
    for label, t in (("main", scale.t_main), ("c4", scale.t_c4)):
        k = traj.index_at(t)
        # velocities as displacements over 10 t0, tractions averaged over the same frames
        m = at.setdefault(k, FrameMeasures(traj, k))
        fa = m.front
        rec = {"time": _f(m.frame.time), "front_std": _f(fa.front_std),
               "protrusions_per_100": _f(fa.protrusions_per_100()),
               "fingers": [{"L": _f(f.length), "W": _f(f.width), "aspect": _f(f.aspect)}
                           for f in fa.fingers],
               "big_bumps": m.big_bumps,
               "longest_bump": _f(m.longest_bump)}
        if fa.fingers:
            f, i, fm = m.longest, m.longest_index, m.longest_metrics
            tl, sp = m.T_l_profiles[i], m.speed_profiles[i]
            rec["longest"] = {
                "L": _f(f.length), "f30": _f(fm["f30"]),
                "speed_spearman": _f(fm["speed_spearman"]),
                "tip_base_speed_ratio": _f(fm["tip_base_speed_ratio"]),
                "T_l": _profile(tl), "T_in_edge": _f(fm["T_in_edge"]),
                "T_in_centre": _f(fm["T_in_centre"]),
                "c5": C.passes_c5(sp), "c7": C.passes_c7(tl),
                "c8": C.passes_c8(m.frame, f, fa.vimg)}
        q[label] = rec
    tips = C.tip_speed_ratio(traj, *scale.tip_window)
    for i, f in enumerate(q["main"]["fingers"]):
        tip = tips[i] if i < len(tips) else {}
        # the speeds themselves too: with a baseline that stands or recedes the ratio is
        # infinite, which JSON cannot hold (a nan here once failed C1 for a growing finger)
        f["tip_speed_ratio"] = _f(tip.get("ratio", math.nan))
        f["tip_speed"] = _f(tip.get("tip_speed", math.nan))
        f["front_speed"] = _f(tip.get("front_speed", math.nan))
    q["demotions"] = C.leader_demotions(traj, (0.0, scale.t_main))
    # the positions of the frame itself (the window changes velocities and tractions only)
    q["cell_size"] = dict(at[traj.index_at(scale.t_main)].cell_sizes)
    return q


def _ablation_quantities(traj, scale: Scale) -> dict:
    t_r = C.removal_time(traj)
    q: dict = {"t_r": t_r, "fingers": {}}
    if t_r is None:
        return q
    for r in C.ablation_orientations(traj, t_r, delays=(0.0, *scale.delays)):
        q["fingers"].setdefault(str(r["finger"]), {})[f"{r['delay']:g}"] = {
            "f30": _f(r["f30"]), "sideways": _f(r["sideways"]), "length": _f(r["length"]),
            "length_at_removal": _f(r["length_at_removal"])}
    return q


def run_quantities(run: str | Path, experiment: str, scale: Scale, *,
                   cache: bool = True, interval: float | None = None,
                   divisions: bool | None = None) -> dict:
    """What one run contributes to the claims (cached in ``RUN/../claims.json``, the run's
    task folder; ``cache=False`` neither reads nor writes it, for run folders that share a
    parent, as the validation's do).

    ``interval`` [t0]: measure on the run's frames at multiples of ``interval`` only
    (:class:`~epifinger.analysis.frames.Trajectory`), so that a run written more often gives
    the numbers of the same run at that cadence; None: every frame.  ``divisions``: also C11's
    division depths, over every frame (None: for S7 only).
    """
    run = Path(run)
    if divisions is None:
        divisions = experiment == "s7"
    interval = None if interval is None else float(interval)
    cache_file = run.parent / "claims.json"
    if cache and cache_file.is_file():
        d = json.loads(cache_file.read_text())
        if (d.get("scale") == scale.name and d.get("experiment") == experiment
                and d.get("analysis_version") == ANALYSIS_VERSION
                and d.get("interval") == interval
                and d.get("divisions", experiment == "s7") == divisions):
            return d["quantities"]
    summary = json.loads((run / "summary.json").read_text())
    q: dict = {"exit_reason": summary.get("exit_reason"),
               "detachments": int(summary.get("detachments", 0)),
               "leaders_selected": int(summary.get("leaders_selected", 0))}
    if q["exit_reason"] == "completed":
        with open_trajectory(run, interval=interval) as traj:
            if experiment in ("s4", "s5"):
                q.update(_ablation_quantities(traj, scale))
            else:
                q.update(_main_quantities(run, traj, scale))
        if divisions:  # the divisions of every frame, each against the front of its frame
            with open_trajectory(run) as traj:
                dd = C.division_depth_fraction(traj)
            q["divisions"] = {"fraction": _f(dd["fraction"]), "n": dd["n"]}
        if "cell_size" in q:  # over every frame: a division between two measured frames too
            with open_trajectory(run) as traj:
                q["cell_size"]["leader_divisions"] = C.leader_divisions(
                    traj, traj.index_at(scale.t_main))
    if cache:
        cache_file.write_text(json.dumps({"scale": scale.name, "experiment": experiment,
                                          "analysis_version": ANALYSIS_VERSION,
                                          "interval": interval, "divisions": divisions,
                                          "quantities": q}, indent=1) + "\n")
    return q


# ---------------------------------------------------------------------------- the claims
def _ok(q) -> bool:
    return q is not None and q.get("exit_reason") == "completed" and "main" in q


def _longest(q, when="main"):
    fs = q[when]["fingers"]
    return max((f["L"] for f in fs), default=0.0)


def _tip_outruns_front(f: dict) -> bool:
    """C1's speed test: the tip at >= 1.5x the baseline front's speed.  On the speeds when
    they are there (a growing tip over a baseline that stands or recedes passes: its ratio is
    infinite), else on the stored ratio."""
    vt, vb = f.get("tip_speed", math.nan), f.get("front_speed", math.nan)
    if math.isfinite(vt) and math.isfinite(vb):
        return vt > 0.0 and vt >= C1_TIP_SPEED_RATIO * vb
    return f.get("tip_speed_ratio", math.nan) >= C1_TIP_SPEED_RATIO


def _c1_seed(q) -> dict:
    if not _ok(q):
        return {"pass": False, "failed_run": True}
    fs = q["main"]["fingers"]
    good = [f for f in fs if meets_c1_size(f["L"], f["aspect"]) and _tip_outruns_front(f)]
    ok = (bool(good) and q["demotions"] <= C1_DEMOTIONS_PER_FINGER * max(1, len(fs))
          and q["detachments"] == 0)
    return {"pass": ok, "fingers": fs, "demotions": q["demotions"],
            "detachments": q["detachments"]}


def _median(xs) -> float:
    xs = [x for x in xs if x is not None and math.isfinite(x)]
    return float(np.median(xs)) if xs else math.nan


def _frac(values: dict) -> float:
    return float(np.mean([bool(v.get("pass")) for v in values.values()])) if values else 0.0


def _mean_profile(qs, when):
    ps = [q[when]["longest"]["T_l"] for q in qs if _ok(q) and "longest" in q[when]]
    return np.nanmean(np.array(ps, float), axis=0) if ps else None


def evaluate(q: dict, seeds: list[int], scale: Scale) -> list[dict]:
    """One record per claim from ``q[experiment][seed]`` (and ``q['c12'][variant][seed]``)."""
    out = []

    def claim(cid, values, pass_fraction=None, **extra):
        pf = _frac(values) if pass_fraction is None else pass_fraction
        rec = {"id": cid, "claim": CLAIMS[cid][0], "criterion": CLAIMS[cid][1],
               "values": {str(s): v for s, v in values.items()}, "pass_fraction": pf,
               "verdict": "pass" if pf >= PASS_FRACTION else "fail"}
        rec.update(extra)
        out.append(rec)

    s1 = q["s1"]
    claim("C1", {s: _c1_seed(s1.get(s)) for s in seeds})

    v = {}
    for s in seeds:
        r = q["s2"].get(s)
        v[s] = ({"pass": r["main"]["big_bumps"] == 0 and r["main"]["front_std"] <= C2_FRONT_STD,
                 "front_std": r["main"]["front_std"], "longest_bump": r["main"]["longest_bump"]}
                if _ok(r) else {"pass": False, "failed_run": True})
    claim("C2", v)

    L_full = _median([_longest(s1[s]) for s in seeds if _ok(s1.get(s))])
    dem_full = float(np.mean([s1[s]["demotions"] for s in seeds if _ok(s1.get(s))] or [np.nan]))
    v = {}
    for s in seeds:
        r = q["s6"].get(s)
        # without an S1 finger to compare with, "no finger" says nothing: the seed fails
        v[s] = ({"pass": L_full > 0 and _longest(r) <= C3_LENGTH_FRACTION * L_full,
                 "L_f": _longest(r),
                 "demotions": r["demotions"]} if _ok(r) else {"pass": False, "failed_run": True})
    dem6 = float(np.mean([x["demotions"] for x in v.values() if "demotions" in x] or [np.nan]))
    ratio = dem6 / dem_full if dem_full > 0 else (math.inf if dem6 > 0 else math.nan)
    # the second half of C3 is one ratio of demotion rates over all seeds: when it fails, the
    # claim fails for every seed
    ratio_ok = bool(ratio >= C3_DEMOTION_RATIO)
    claim("C3", v, pass_fraction=_frac(v) if ratio_ok else 0.0, L_f_s1_median=L_full,
          demotions_s1_mean=dem_full, demotions_s6_mean=dem6, demotion_ratio=ratio,
          demotion_ratio_ok=ratio_ok)

    full_c4 = [s1[s]["c4"] for s in seeds if _ok(s1.get(s))]
    L4 = _median([max((f["L"] for f in c["fingers"]), default=0.0) for c in full_c4])
    tin4 = _median([c["longest"]["T_in_edge"] for c in full_c4 if "longest" in c])
    std4 = _median([c["front_std"] for c in full_c4])
    pro4 = _median([c["protrusions_per_100"] for c in full_c4])
    prof = _mean_profile([s1[s] for s in seeds if s in s1], "c4")
    v = {}
    for s in seeds:
        r = q["s3"].get(s)
        if not _ok(r):
            v[s] = {"pass": False, "failed_run": True}
            continue
        c = r["c4"]
        L = max((f["L"] for f in c["fingers"]), default=0.0)
        lg = c.get("longest")
        corr = math.nan
        if lg is not None and prof is not None:
            a, b = np.array(lg["T_l"], float), prof
            ok = np.isfinite(a) & np.isfinite(b)
            if ok.sum() >= 3:
                corr = float(np.corrcoef(a[ok], b[ok])[0, 1])
        tin = lg["T_in_edge"] if lg else math.nan
        parts = {"a": L >= C4_LENGTH_FRACTION * L4, "b": corr >= C4_T_L_CORRELATION,
                 "c": tin <= C4_T_IN_KEPT * tin4 if math.isfinite(tin4) else False,
                 "d": c["front_std"] >= C4_FRONT_STD_RATIO * std4
                 and c["protrusions_per_100"] >= C4_PROTRUSION_RATIO * pro4}
        v[s] = {"pass": all(parts.values()), "parts": parts, "L_f": L, "T_l_correlation": corr,
                "T_in_edge": tin, "front_std": c["front_std"],
                "protrusions_per_100": c["protrusions_per_100"]}
    claim("C4", v, s1_reference={"L_f": L4, "T_in_edge": tin4, "front_std": std4,
                                 "protrusions_per_100": pro4})

    for cid, key, extra in (("C5", "c5", ("speed_spearman", "tip_base_speed_ratio")),
                            ("C6", None, ("f30",)), ("C7", "c7", ("T_l",)),
                            ("C8", "c8", ("T_in_edge", "T_in_centre"))):
        v = {}
        for s in seeds:
            r = s1.get(s)
            lg = r["main"].get("longest") if _ok(r) else None
            if lg is None:
                v[s] = {"pass": False, "no_finger": True}
                continue
            ok = lg["f30"] >= C6_F30 if key is None else bool(lg[key])
            v[s] = {"pass": ok, **{k: lg[k] for k in extra}}
        claim(cid, v)

    def abl(exp, s):
        r = q[exp].get(s)
        if r is None or r.get("exit_reason") != "completed" or not r.get("fingers"):
            return None
        def at_removal(f):  # the longest finger at t_r; NaN lengths never win
            L = f.get("0", {}).get("length_at_removal", math.nan)
            return L if math.isfinite(L) else -math.inf
        return max(r["fingers"].values(), key=at_removal)

    d50, d100, d200 = (f"{d:g}" for d in sorted(scale.delays))
    v = {}
    for s in seeds:
        f = abl("s4", s)
        if f is None or "0" not in f or d100 not in f:
            v[s] = {"pass": False, "no_finger_at_removal": True}
            continue
        L0, f0 = f["0"]["length_at_removal"], f["0"]["f30"]
        L1, f1 = f[d100]["length"], f[d100]["f30"]
        v[s] = {"pass": bool(L1 >= C9_LENGTH_KEPT * L0 and f1 <= C9_F30_KEPT * f0),
                "L_at_removal": L0,
                "L_after": L1, "f30_at_removal": f0, "f30_after": f1}
    claim("C9", v)

    v = {}
    for s in seeds:
        f, g = abl("s5", s), abl("s4", s)
        if f is None or "0" not in f or d200 not in f or d100 not in f:
            v[s] = {"pass": False, "no_finger_at_removal": True}
            continue
        L0, L2 = f["0"]["length_at_removal"], f[d200]["length"]
        L2 = 0.0 if not math.isfinite(L2) else L2  # no finger left near the old one: dissolved
        below = (g is not None and all(d in g and f[d]["f30"] < g[d]["f30"]
                                       for d in (d50, d100)))
        parts = {"dissolved": L2 <= C10_LENGTH_KEPT * L0, "f30": f[d100]["f30"] <= C10_F30,
                 "sideways": f[d100]["sideways"] >= C10_SIDEWAYS, "below_C9": below}
        v[s] = {"pass": all(parts.values()), "parts": parts, "L_at_removal": L0,
                "L_after": L2, "f30_after": f[d100]["f30"], "sideways_after": f[d100]["sideways"]}
    claim("C10", v)

    v = {}
    for s in seeds:
        r = q["s7"].get(s)
        dv = r.get("divisions") if r else None
        v[s] = ({"pass": dv["fraction"] >= C11_FRACTION, "fraction": dv["fraction"],
                 "n": dv["n"]}
                if dv and dv["n"] > 0 else {"pass": False, "no_divisions": True})
    claim("C11", v)

    per_var = {}
    v = {s: {} for s in seeds}
    for name, by_seed in q["c12"].items():
        res = {s: _c1_seed(by_seed.get(s)) for s in seeds}
        per_var[name] = _frac(res)
        for s in seeds:
            v[s][name] = res[s]["pass"]
    for s in seeds:
        v[s]["pass"] = all(x for k, x in v[s].items() if k != "pass")
    pf = min(per_var.values()) if per_var else 0.0
    claim("C12", v, pass_fraction=pf, variants=per_var,
          varied=list(C12_VARIANTS))

    v = {}
    for s in seeds:
        r = s1.get(s)
        cs = r.get("cell_size") if _ok(r) else None
        if cs is None:
            v[s] = {"pass": False, "failed_run": True}
            continue
        parts = cell_size_parts(cs)
        v[s] = {"pass": all(parts.values()), "parts": parts,
                **{k: cs[k] for k in ("frac_below_0.1", "frac_below_0.3", "leader_min",
                                      "leader_median", "bulk_median", "graded_median",
                                      "graded_over_bulk", "leader_divisions") if k in cs}}
    claim("I1", v)
    return out
