"""Do the cells keep their size? Cell lengths (the distance of each cell's two elements) of run
folders, frame by frame (issue 31's readings).

    python studies/cell_size.py RUN [RUN ...] [--times 100 300 610] [--tip] [--json]

For each run and time (default: the last frame): the fraction of cells shorter than 0.1 l0 and
0.3 l0; the median length of the bulk (cells with mean g < 0.05), of the graded followers (mean
g > 0.5, leaders excluded) and their ratio; the leaders' lengths (min, median); and the number
of divisions of a leader from the release to that time (a division whose mother was a leader in
the frame before): ``analysis.shape.cell_sizes`` and ``analysis.claims.leader_divisions``, the
claims report's invariant I1 (positions are float32 in trajectory.gsd).  ``--tip``
adds the longest finger's length and width and C7's numbers (the T_l profile of docs/CLAIMS.md
over the 10 t0 window: tip bin, tip over the rest, mid-finger mean, d_min, pass), measured as
the claims report measures them.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from epifinger.analysis import claims as C
from epifinger.analysis.frames import Trajectory
from epifinger.analysis.front import analyze_front
from epifinger.analysis.shape import cell_sizes
from epifinger.analysis.window import DEFAULT_WINDOW, windowed_frame


def readings(run: str | Path, times=None) -> list[dict]:
    """One dict of readings per requested time (nearest frame) of ``run``: those of
    ``analysis.shape.cell_sizes`` (the claims report's invariant I1) and the leader divisions
    from the first frame to that time."""
    path = Path(run)
    rows = []
    with Trajectory(path / "trajectory.gsd" if path.is_dir() else path) as traj:
        want = [len(traj) - 1] if not times else [traj.index_at(t) for t in times]
        for k in want:
            fr = traj[k]
            rows.append({"run": str(run), "time": float(fr.time), **cell_sizes(fr),
                         "leader_divisions": C.leader_divisions(traj, k)})
    return rows


def tip_readings(run: str | Path, time: float) -> dict:
    """The longest finger and C7's T_l numbers at ``time`` (as the claims report has them)."""
    path = Path(run)
    with Trajectory(path / "trajectory.gsd" if path.is_dir() else path) as traj:
        k = traj.index_at(time)
        fr = windowed_frame(traj, k, DEFAULT_WINDOW)
        leaders = C.leader_history(traj, k)
    fa = analyze_front(fr, leader_ids=leaders)
    if not fa.fingers:
        return {"finger_L": float("nan"), "finger_W": float("nan"), "c7": False}
    f = max(fa.fingers, key=lambda g: g.length)
    m = C.T_l_tip_metrics(C.T_l_profile(fr, f, fa.vimg))
    return {"finger_L": float(f.length), "finger_W": float(f.width), "T_l_tip": m["tip"],
            "tip_over_rest": m["tip_over_rest"], "mid_mean": m["mid_mean"],
            "d_min": m["d_min"], "c7": C.passes_c7(C.T_l_profile(fr, f, fa.vimg))}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--times", type=float, nargs="*", default=None)
    ap.add_argument("--tip", action="store_true", help="add the finger and C7's numbers")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    rows = [r for run in a.runs for r in readings(run, a.times)]
    if a.tip:
        for r in rows:
            r.update(tip_readings(r["run"], r["time"]))
    if a.json:
        print(json.dumps(rows, indent=1))
        return 0
    cols = ["time", "cells", "frac_below_0.1", "frac_below_0.3", "bulk_median",
            "graded_median", "graded_over_bulk", "leaders", "leader_min", "leader_median",
            "leader_divisions"]
    if a.tip:
        cols += ["finger_L", "finger_W", "T_l_tip", "tip_over_rest", "mid_mean", "d_min", "c7"]
    print("run\t" + "\t".join(cols))
    for r in rows:
        print(r["run"] + "\t" + "\t".join(
            f"{r.get(c, float('nan')):.3g}" if isinstance(r.get(c, float("nan")), float)
        else str(r[c]) for c in cols))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
