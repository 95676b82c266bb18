"""C5-C10 of paper-scale runs measured both ways: instantaneous element velocities and tractions
(window 0, the analysis before ``ANALYSIS_VERSION`` 3) against displacements and averages over
10 t0 (docs/CLAIMS.md, "Velocity"), on the same frames and fingers.

    python studies/window_measure.py VALIDATION_DIR [--t 610] [--json OUT.json]

VALIDATION_DIR holds ``s1_seedN`` (and ``s4_``, ``s5_``, ``s5nb_`` for S5 with the boundary
phenotype removed, ``s1i_``, ``s5i_`` for graded.rule = interpolate) run folders, as
``tests/test_validate_phenotype.py`` makes them (``$EPIFINGER_VALIDATION_DIR``).  Prints one
Markdown table per claim group, the numbers docs/VALIDATION.md quotes.
"""

from __future__ import annotations

import argparse
import json
import math
import re
from pathlib import Path

from epifinger.analysis import claims as C
from epifinger.analysis.frames import open_trajectory
from epifinger.analysis.front import analyze_front
from epifinger.analysis.profiles import speed_profile
from epifinger.analysis.window import windowed_frame

WINDOWS = (0.0, 10.0)


def _f(v):
    v = float(v)
    return v if math.isfinite(v) else None


def main_quantities(run: Path, t: float) -> dict:
    """Per window: the longest finger's C5-C8 numbers at time t."""
    out = {}
    with open_trajectory(run) as traj:
        k = traj.index_at(t)
        hist = C.leader_history(traj, k)
        for w in WINDOWS:
            fr = windowed_frame(traj, k, w)
            fa = analyze_front(fr, leader_ids=hist)
            if not fa.fingers:
                out[w] = None
                continue
            f = max(fa.fingers, key=lambda g: g.length)
            m = C.finger_metrics(fr, f, fa.vimg)
            sp = speed_profile(fr, f, fa.vimg, 10)
            tl = C.T_l_profile(fr, f, fa.vimg)
            c7 = C.T_l_tip_metrics(tl)
            out[w] = {"L": _f(f.length), "speed": [_f(v) for v in sp.mean],
                      "rho": _f(m["speed_spearman"]), "tip_base": _f(m["tip_base_speed_ratio"]),
                      "c5": C.passes_c5(sp), "f30": _f(m["f30"]),
                      "T_l": [_f(v) for v in tl.mean], "T_l_tip_over_rest": _f(c7["tip_over_rest"]),
                      "T_l_mid_mean": _f(c7["mid_mean"]), "T_l_d_min": _f(c7["d_min"]),
                      "c7": C.passes_c7(tl), "T_in_edge": _f(m["T_in_edge"]),
                      "T_in_centre": _f(m["T_in_centre"]), "c8": C.passes_c8(fr, f, fa.vimg)}
    return out


def ablation_quantities(run: Path) -> dict:
    out = {}
    with open_trajectory(run) as traj:
        t_r = C.removal_time(traj)
        if t_r is None:
            return {}
        for w in WINDOWS:
            rows = C.ablation_orientations(traj, t_r, delays=(0.0, 50.0, 100.0, 200.0), window=w)
            out[w] = [{"finger": r["finger"], "delay": r["delay"], "f30": _f(r["f30"]),
                       "sideways": _f(r["sideways"]), "length": _f(r["length"]),
                       "length_at_removal": _f(r["length_at_removal"])} for r in rows]
    return out


def _fmt(v, nd=2):
    return "-" if v is None else f"{v:.{nd}f}"


def _completed(run: Path) -> bool:
    try:
        return json.loads((run / "summary.json").read_text())["exit_reason"] == "completed"
    except (OSError, ValueError, KeyError):
        return False


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", type=Path)
    ap.add_argument("--t", type=float, default=610.0)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    runs = sorted(p for p in args.folder.iterdir()
                  if re.fullmatch(r"s[145](nb|i)?_seed\d+", p.name) and _completed(p))
    res = {}
    for run in runs:
        res[run.name] = (main_quantities(run, args.t) if run.name.startswith("s1")
                         else ablation_quantities(run))
    if args.json:
        args.json.write_text(json.dumps(res, indent=1, default=str) + "\n")
    print(f"S1 at t = {args.t:g}, longest finger; window 0 / 10 t0\n")
    print("| run | L_f | rho(speed, d) | tip/base speed | C5 | f30 | T_l tip/rest | T_l mid mean "
          "| d_min | C7 | T_in edge | T_in centre | C8 |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name, q in res.items():
        if not name.startswith("s1"):
            continue
        a, b = q.get(0.0), q.get(10.0)
        if a is None or b is None:
            print(f"| {name} | no finger | | | | | | | | | | | |")
            continue

        def two(k, nd=2):
            return f"{_fmt(a[k], nd)} / {_fmt(b[k], nd)}"
        print(f"| {name} | {_fmt(b['L'], 1)} | {two('rho')} | {two('tip_base')} | "
              f"{a['c5']} / {b['c5']} | {two('f30')} | {two('T_l_tip_over_rest')} | "
              f"{two('T_l_mid_mean', 3)} | {two('T_l_d_min')} | {a['c7']} / {b['c7']} | "
              f"{two('T_in_edge', 3)} | {two('T_in_centre', 3)} | {a['c8']} / {b['c8']} |")
    print("\nS4 / S5 after t_r, every finger; f30 and sideways, window 0 / 10 t0\n")
    print("| run | finger | L(t_r) | L(+200) | f30(t_r) | f30(+50) | f30(+100) | "
          "sideways(+100) |")
    print("|---|---|---|---|---|---|---|---|")
    for name, q in res.items():
        if name.startswith("s1") or not q:
            continue
        by = {}
        for w, rows in q.items():
            for r in rows:
                by.setdefault(r["finger"], {}).setdefault(r["delay"], {})[w] = r
        for fing, d in by.items():
            def g(delay, key, w):
                return d.get(delay, {}).get(w, {}).get(key)
            print(f"| {name} | {fing} | {_fmt(g(0.0, 'length', 10.0), 1)} | "
                  f"{_fmt(g(200.0, 'length', 10.0), 1)} | "
                  f"{_fmt(g(0.0, 'f30', 0.0))} / {_fmt(g(0.0, 'f30', 10.0))} | "
                  f"{_fmt(g(50.0, 'f30', 0.0))} / {_fmt(g(50.0, 'f30', 10.0))} | "
                  f"{_fmt(g(100.0, 'f30', 0.0))} / {_fmt(g(100.0, 'f30', 10.0))} | "
                  f"{_fmt(g(100.0, 'sideways', 0.0))} / {_fmt(g(100.0, 'sideways', 10.0))} |")


if __name__ == "__main__":
    main()
