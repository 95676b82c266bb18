"""``epifinger analyze``, ``epifinger figures`` and ``epifinger movie``.

:func:`add_parsers` adds the three subcommands to the top-level parser; :func:`main` builds a
standalone parser with the same subcommands (for tests and ``python -m``). Every command returns
an exit code: 0 on success, 2 on bad input (one line on stderr, no traceback).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

__all__ = ["add_parsers", "main", "analyze_run", "write_demo_outputs"]


class _BadInput(Exception):
    pass


def _fail(msg: str) -> int:
    print(f"epifinger: error: {msg}", file=sys.stderr)
    return 2


def _open(out: str):
    from .frames import open_trajectory

    try:
        traj = open_trajectory(out)
    except FileNotFoundError as e:
        raise _BadInput(str(e)) from None
    except Exception as e:  # unreadable or not a GSD file
        raise _BadInput(f"cannot read the trajectory of {out}: {e}") from None
    if len(traj) == 0:
        traj.close()
        raise _BadInput(f"{traj.path} holds no frames")
    return traj


def _clean(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    return v


def analyze_run(out: str, time: float | None = None) -> dict:
    """The metrics of every finger at ``time`` (default: the last frame) as a plain dict.

    Keys: ``time``, ``step``, ``fingers`` (list of :func:`claims.finger_metrics` dicts: ``length``,
    ``width``, ``f30``, ...), ``front_std``, ``baseline``, ``n_cells``, ``sheet_cells``,
    ``detached`` (``small``, ``clusters``, ``cells``, ``clusters_with_leader``),
    ``protrusions``, ``protrusions_per_100``, ``leaders``. Non-finite numbers become ``None``.
    Raises ``_BadInput`` for a missing run or a time outside the run.
    """
    from . import claims
    from .front import analyze_front

    traj = _open(out)
    with traj:
        try:
            k = traj.index_at(time)
        except ValueError as e:
            raise _BadInput(str(e)) from None
        hist = claims.leader_history(traj, k)
        fr = traj[k]
    fa = analyze_front(fr, leader_ids=hist)
    fingers = [claims.finger_metrics(fr, f, fa.vimg) for f in fa.fingers]
    res = {
        "time": fr.time,
        "step": fr.step,
        "fingers": fingers,
        "front_std": fa.front_std,
        "baseline": fa.baseline,
        "n_cells": fr.n_cells,
        "sheet_cells": int(fa.parts.sheet_cells.size),
        "detached": {
            "small": fa.parts.count("small"),
            "clusters": fa.parts.count("cluster"),
            "cells": fa.parts.n_detached_cells,
            "clusters_with_leader": sum(
                1 for c in fa.parts.components if c.kind == "cluster" and c.has_leader),
        },
        "protrusions": len(fa.protrusions),
        "protrusions_per_100": fa.protrusions_per_100(),
        "leaders": int(fr.leader_cells.size),
    }
    return _clean(res)


def _cmd_analyze(args) -> int:
    try:
        res = analyze_run(args.out, args.time)
    except _BadInput as e:
        return _fail(str(e))
    if args.json:
        print(json.dumps(res))
        return 0
    def f(v, spec=".2f"):
        return "-" if v is None else format(v, spec)

    print(f"t = {res['time']:g} (step {res['step']}), cells {res['n_cells']} "
          f"(sheet {res['sheet_cells']}), leaders {res['leaders']}")
    print(f"baseline y_b = {f(res['baseline'])}, std(h) = {f(res['front_std'])}, "
          f"one-cell protrusions {res['protrusions']} ({f(res['protrusions_per_100'])} per 100 l0)")
    d = res["detached"]
    print(f"detached: {d['small']} loose cells/chains, {d['clusters']} clusters "
          f"({d['clusters_with_leader']} with a leader), {d['cells']} cells")
    if not res["fingers"]:
        print("no finger")
        return 0
    cols = [("length", "L_f"), ("width", "W_f"), ("aspect", "L/W"), ("f30", "f30"),
            ("tip_x", "tip_x"), ("tip_y", "tip_y"), ("n_cells", "cells"), ("leaders", "lead"),
            ("speed_spearman", "rho_v"), ("T_l_tip", "T_l_tip"), ("T_in_edge", "T_in_edge")]
    print("finger " + " ".join(f"{h:>9}" for _, h in cols))
    for i, fg in enumerate(res["fingers"]):
        cells = []
        for k, _ in cols:
            v = fg[k]
            cells.append(f"{v:>9d}" if isinstance(v, int) else f"{f(v, '9.3f'):>9}")
        print(f"{i:>6} " + " ".join(cells))
    return 0


def _cmd_figures(args) -> int:
    from ..render.figures import make_figures

    try:
        traj = _open(args.out)
        with traj:
            traj.index_at(args.time)
    except (_BadInput, ValueError) as e:
        return _fail(str(e))
    paths = make_figures(args.out, args.time, t_removal=getattr(args, "t_removal", None))
    folder = paths[0].parent if paths else Path(args.out) / "figures"
    print(f"wrote {len(paths)} files to {folder}")
    return 0


def _cmd_movie(args) -> int:
    from ..render.movie import render_movie

    if args.fps < 1:
        return _fail("--fps must be at least 1")
    try:
        _open(args.out).close()
    except _BadInput as e:
        return _fail(str(e))
    try:
        path = render_movie(args.out, args.output, color=args.color, fps=args.fps,
                            cable=args.cable, resolution=args.resolution, every=args.every,
                            progress=None if not args.quiet else False)
    except ValueError as e:
        return _fail(str(e))
    print(path)
    return 0


def _positive_float(s):
    v = float(s)
    if not v > 0:
        raise argparse.ArgumentTypeError("must be positive")
    return v


def add_parsers(subparsers) -> None:
    """Add ``analyze``, ``figures`` and ``movie`` to the subparsers of the top-level CLI."""
    p = subparsers.add_parser("analyze", help="metrics of every finger at a time",
                              description="Metrics of every finger at time T (default: the last "
                              "frame), as a table or JSON.")
    p.add_argument("out", metavar="OUT", help="run folder (holding trajectory.gsd) or a .gsd file")
    p.add_argument("--time", type=float, default=None, metavar="T",
                   help="time since release [t0]; the nearest frame is used (default: last)")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=_cmd_analyze)

    p = subparsers.add_parser("figures", help="the paper's figure panels as PNG, PDF and CSV",
                              description="Write the figure panels of a run (PNG, PDF and the "
                              "CSV of what each plots) into OUT/figures/.")
    p.add_argument("out", metavar="OUT", help="run folder (holding trajectory.gsd)")
    p.add_argument("--time", type=float, default=None, metavar="T",
                   help="time since release [t0] (default: the last frame)")
    p.add_argument("--t-removal", type=float, default=None, metavar="TR",
                   help="leader-removal time of an ablation run (default: detected)")
    p.set_defaults(func=_cmd_figures)

    p = subparsers.add_parser("movie", help="an MP4 of the Voronoi picture through the run",
                              description="Render the Voronoi picture of every frame to an MP4 "
                              "(imageio-ffmpeg), with a time stamp on each frame.")
    p.add_argument("out", metavar="OUT", help="run folder (holding trajectory.gsd)")
    p.add_argument("--color", choices=["type", "speed", "traction", "g"], default="type",
                   help="colour cells by type, speed, traction magnitude or graded value g")
    p.add_argument("--fps", type=int, default=15, metavar="N", help="frames per second (15)")
    p.add_argument("--cable", action="store_true", help="draw cable links (GSD bonds) if present")
    p.add_argument("-o", "--output", default=None, metavar="FILE",
                   help="output file (default: OUT/movie_<color>.mp4)")
    p.add_argument("--resolution", type=_positive_float, default=None, metavar="DX",
                   help="pixel size [l0] (default 0.1, coarser for large boxes)")
    p.add_argument("--every", type=int, default=1, metavar="K", help="use every K-th frame")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_movie)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="epifinger", description="epifinger analysis commands")
    sub = parser.add_subparsers(dest="command", required=True)
    add_parsers(sub)
    return parser


def main(argv=None) -> int:
    """Standalone entry point with the analysis subcommands only."""
    args = build_parser().parse_args(argv)
    return int(args.func(args))


def write_demo_outputs(out_dir) -> list[Path]:
    """Movie and figures of a run folder (see :func:`epifinger.render.write_demo_outputs`)."""
    from ..render import write_demo_outputs as _w

    return _w(out_dir)


if __name__ == "__main__":
    sys.exit(main())
