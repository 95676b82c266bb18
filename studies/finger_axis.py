"""Issue 18, hypothesis 7: how the finger's axis is drawn, and what it does to C5-C9.

    python studies/finger_axis.py RUN [RUN ...] [--time 610] [--json OUT.json]

For each run folder, at ``--time`` (velocities over the claims' window), the fingers are found
once per axis method of ``analysis.front.AXES`` (``base_tip``, today's; ``principal``;
``midline``), and for each finger it prints: the axis's angle from vertical, the direction of
the finger's leader over the last 50 t0 (its cell centre's displacement; the finger's growth
direction), and the measures that use the axis: f30 and the sideways fraction (C6, C9), the
tip-over-rest ratio of T_l and C7's verdict, C8's verdict, the speed's Spearman rho (C5).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from epifinger.analysis import claims as C
from epifinger.analysis import front as F
from epifinger.analysis.frames import open_trajectory
from epifinger.analysis.window import DEFAULT_WINDOW, windowed_frame


def _angle(v) -> float:
    """Degrees from +y, positive toward +x."""
    return float(np.degrees(np.arctan2(v[0], v[1])))


def leader_direction(traj, k: int, finger, back: float = 50.0) -> float:
    """Angle of the displacement of the finger's leader (a leader now in its mask, else the
    cell of the mask that was one) over the last ``back`` t0; nan if none is found."""
    fr = traj[k]
    k0 = traj.index_at(max(0.0, fr.time - back))
    old = traj[k0]
    cand = list(getattr(finger, "leaders", [])) or []
    if not cand:
        return math.nan
    tag = fr.cell_id[2 * int(cand[0])]
    now = fr.pos[fr.cell_id == tag].mean(0)
    sel = old.cell_id == tag
    if not sel.any():
        return math.nan
    return _angle(now - old.pos[sel].mean(0))


def measure(run: Path, t: float) -> list[dict]:
    out = []
    with open_trajectory(run) as traj:
        k = traj.index_at(t)
        fr = windowed_frame(traj, k, DEFAULT_WINDOW)
        ids = C.leader_history(traj, k)
        for method in F.AXES:
            fa = F.analyze_front(fr, leader_ids=ids, axis=method, with_protrusions=False)
            for i, f in enumerate(fa.fingers):
                m = C.finger_metrics(fr, f, fa.vimg)
                tl = C.T_l_tip_metrics(C.T_l_profile(fr, f, fa.vimg))
                out.append({
                    "run": run.name, "time": float(fr.time), "method": method, "finger": i,
                    "tip_x": float(f.tip[0]), "L": float(f.length), "W": float(f.width),
                    "axis_deg": _angle(f.axis),
                    "leader_track_deg": leader_direction(traj, k, f),
                    "f30": float(m["f30"]), "sideways": float(m.get("sideways", math.nan)),
                    "speed_spearman": float(m["speed_spearman"]),
                    "T_l_tip_over_rest": float(tl["tip_over_rest"]),
                    "c7": C.passes_c7(C.T_l_profile(fr, f, fa.vimg)),
                    "c8": C.passes_c8(fr, f, fa.vimg)})
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--time", type=float, default=610.0)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    rows = []
    for run in args.runs:
        rows += measure(run, args.time)
    keys = ["run", "method", "finger", "L", "axis_deg", "leader_track_deg", "f30", "sideways",
            "speed_spearman", "T_l_tip_over_rest", "c7", "c8"]
    print(" | ".join(keys))
    for r in rows:
        print(" | ".join(f"{r[k]:.2f}" if isinstance(r[k], float) else str(r[k]) for k in keys))
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1) + "\n")


if __name__ == "__main__":
    main()
