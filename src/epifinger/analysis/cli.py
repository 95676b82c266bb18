"""``epifinger analyze`` and ``compare``, and the helpers every command that reads a run shares.

:func:`add_parsers` adds the two subcommands to the top-level parser (:func:`add_analyze_parser`
and :func:`add_compare_parser` one each: ``epifinger --help`` lists the commands that draw,
:mod:`epifinger.render.cli`, between them); :func:`main` builds a standalone parser with the
same subcommands (for tests and ``python -m``). Every command returns an exit code: 0 on
success, 2 on bad input (one line on stderr, no traceback; ``compare``: 1 when the two
trajectories differ). An input that could not take effect (a time outside the run's frames, a
window reaching before its first frame) is refused, naming the option and the range it may
take; a time between two frames uses the nearest frame, and a line on stderr says which.
The commands that draw (``fields``, ``figures``, ``movie``) stand above this module and import
its helpers (``_BadInput``, ``_fail``, ``_open``, :func:`frame_index`, ``_check_window``,
``_window_option``); nothing in the analysis imports :mod:`epifinger.render`.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from ..cliparse import OneLineParser, note_line, run_command
from .compare import compare, compare_json, frame_count
from .frames import open_trajectory
from .measure import FrameMeasures
# (it lives in .runinfo, below render, which uses it too; it stays importable here)
from .runinfo import run_d_max
from .window import DEFAULT_WINDOW, check_window

__all__ = ["add_parsers", "add_analyze_parser", "add_compare_parser", "main", "analyze_run",
           "run_d_max", "frame_index"]


class _BadInput(Exception):
    pass


def _fail(msg: str, command: str) -> int:
    """One line on stderr, ``epifinger COMMAND: MSG``, the form of every refusal (argparse's
    included: ``epifinger.cliparse.OneLineParser``); exit code 2."""
    print(f"epifinger {command}: {msg}", file=sys.stderr)
    return 2


def _note(msg: str) -> None:
    note_line(msg)  # `epifinger CMD: note: MSG`


def _eps(t) -> float:
    """Float slack for comparing times [t0] (times are sums of steps)."""
    return 1e-9 * max(1.0, float(np.max(np.abs(t)))) if len(t) else 1e-9


def run_span(traj) -> str:
    """The run's frames in words: ``frames at t = 0-520 t0, every 2 t0``."""
    t = traj.times
    if len(t) == 1:
        return f"one frame, at t = {t[0]:g} t0"
    every = float(np.median(np.diff(t)))
    return f"frames at t = {t.min():g}-{t.max():g} t0, every {every:g} t0"


def frame_index(traj, time: float | None, option: str = "--time", notes: bool = True) -> int:
    """The frame of ``time`` [t0] for a command's ``option`` (the last frame when None).

    A time outside the run's frames (before the first or after the last, beyond float slack)
    raises ``_BadInput`` naming the option and the run's range; a time between two frames uses
    the nearest one (the earlier at a tie) and, with ``notes``, says so on stderr.
    """
    t = traj.times
    if len(t) == 0:
        raise _BadInput(f"{traj.path} holds no frames")
    if time is None:
        return len(t) - 1
    eps = _eps(t)
    if not math.isfinite(time) or time < t.min() - eps or time > t.max() + eps:
        raise _BadInput(f"{option} {time:g}: outside the run ({run_span(traj)}); give a time "
                        f"from {t.min():g} to {t.max():g}")
    k = int(np.argmin(np.abs(t - time)))
    if notes and abs(t[k] - time) > eps:
        _note(f"{option} {time:g}: no frame at that time; the nearest frame, t = {t[k]:g} t0, "
              f"is used ({run_span(traj)})")
    return k


def _check_window(traj, k: int, window: float | None) -> float:
    """The window [t0] of frame ``k``: the default (None) as it is; a window the user gave that
    reaches before the run's first frame is refused, naming the longest one possible."""
    if window is None:
        return DEFAULT_WINDOW
    try:
        check_window(window)
    except ValueError as e:
        raise _BadInput(f"--window: {e}") from None
    t = traj.times
    span = float(t[k] - t.min())
    if window > span + _eps(t):
        raise _BadInput(f"--window {window:g}: longer than the run before the frame at "
                        f"t = {t[k]:g} t0 ({run_span(traj)}): it would reach before the first "
                        f"frame; give a window from 0 to {span:g} t0")
    return float(window)


def _open(out: str):
    p = Path(out)
    if p.is_dir() and not (p / "trajectory.gsd").is_file() and (p / "prepare.gsd").is_file():
        raise _BadInput(f"{p} is a prepare folder: it has no trajectory.gsd; its frames (the "
                        f"preparation, t < 0) are in {p / 'prepare.gsd'}: give that file")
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


# lengths and positions [l0] to 0.001 l0 (the picture's pixel is 0.1 l0); time as written;
# every other float (speeds, tractions, fractions, correlations) to 4 significant digits
_L0_KEYS = {"length", "width", "tip_x", "tip_y", "base_x", "baseline", "front_std"}


def _round(v: float, key: str | None) -> float:
    if key == "time":
        return round(v, 6)
    if key in _L0_KEYS:
        return round(v, 3)
    return float(f"{v:.4g}")


def _clean(v, key: str | None = None):
    """JSON-ready: non-finite floats become None, floats rounded to meaningful digits."""
    if isinstance(v, float):
        return _round(v, key) if math.isfinite(v) else None
    if isinstance(v, dict):
        return {k: _clean(x, k) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(x, key) for x in v]
    return v


def _spectrum(sp) -> dict | None:
    """The front's height spectrum as ``analyze --json`` gives it (None: fewer than 4 bins of
    front)."""
    if sp is None:
        return None
    return {"q": sp.q.tolist(), "power": sp.power.tolist(), "length": sp.length,
            "variance": sp.variance}


def analyze_run(out: str, time: float | None = None, *, require_leader: bool = True,
                d_max: float | None = None, explain: bool = False,
                window: float | None = None, notes: bool = False) -> dict:
    """The metrics of every finger at ``time`` (default: the last frame) as a plain dict.

    Keys: ``time``, ``step``, ``fingers`` (list of :func:`claims.finger_metrics` dicts: ``length``,
    ``width``, ``f30``, ...), ``front_std``, ``baseline``, ``n_cells``, ``sheet_cells``,
    ``detached`` (``small``, ``clusters``, ``cells``, ``clusters_with_leader``),
    ``protrusions``, ``protrusions_per_100``, ``leaders``, ``velocity_correlation_length``
    (xi_v [l0]: where the correlation of the cells' velocity fluctuations falls below 1/e,
    :func:`.velcorr.velocity_correlation`; None when it stays above up to 20 l0),
    ``cell_sizes`` (:func:`.shape.cell_sizes`: the collapsed fractions, bulk, graded and leader
    lengths [l0]) and ``height_spectrum`` (the front's modes: ``q`` [1/l0], ``power`` [l0^2],
    the span's ``length`` [l0] and h's ``variance`` [l0^2], :mod:`.spectrum`). Non-finite
    numbers become ``None``;
    lengths and positions are rounded to 0.001 l0, other floats to 4 significant digits.
    ``require_leader=False`` counts bumps without a leader as fingers (``--any-bump``);
    ``d_max`` defaults to the run's ``analysis.D_max``. With ``explain``, a frame without a
    finger adds ``no_finger`` (why, in words). Speeds and orientations are those of the cells'
    displacements over ``window`` t0 before the time, tractions the mean over the same frames
    (:mod:`.window`; 0: the frame's instantaneous values; None: the default 10 t0, shorter
    near the start of the run, where the window begins at the first frame). Raises
    ``_BadInput`` for a missing run, a time outside the run's frames, or a window that is
    negative or reaches before the first frame. ``notes``: say on stderr which frame a time
    between two frames uses.
    """
    traj = _open(out)
    if d_max is None:
        d_max = run_d_max(traj.path)
    with traj:
        k = frame_index(traj, time, notes=notes)
        window = _check_window(traj, k, window)
        m = FrameMeasures(traj, k, window=window, d_max=d_max, require_leader=require_leader)
        fr, fa = m.frame, m.front
        why = m.no_finger if explain else None
        res = {
            "time": fr.time,
            "step": fr.step,
            "fingers": m.finger_metrics,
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
            "velocity_correlation_length": m.velocity_correlation.xi,
            "cell_sizes": m.cell_sizes,
            "height_spectrum": _spectrum(m.height_spectrum),
        }
    if why is not None:
        res["no_finger"] = why
    return _clean(res)


def _cmd_analyze(args) -> int:
    try:
        res = analyze_run(args.out, args.time, require_leader=not args.any_bump,
                          explain=not args.json, window=args.window, notes=True)
    except _BadInput as e:
        return _fail(str(e), "analyze")
    if args.json:
        print(json.dumps(res))
        return 0

    def f(v, spec=".2f"):
        return "-" if v is None else format(v, spec)

    print(f"t = {res['time']:g} t0 (step {res['step']}), cells {res['n_cells']} "
          f"(sheet {res['sheet_cells']}), leaders {res['leaders']}")
    print(f"baseline y_b = {f(res['baseline'])} l0, std(h) = {f(res['front_std'])} l0, "
          f"one-cell protrusions {res['protrusions']} ({f(res['protrusions_per_100'])} per 100 l0)")
    d = res["detached"]
    print(f"detached: {d['small']} loose cells/chains, {d['clusters']} clusters "
          f"({d['clusters_with_leader']} with a leader), {d['cells']} cells")
    if not res["fingers"]:
        print(res.get("no_finger", "no finger"))
        return 0
    cols = [("length", "L_f"), ("width", "W_f"), ("aspect", "L/W"), ("f30", "f30"),
            ("tip_x", "tip_x"), ("tip_y", "tip_y"), ("n_cells", "cells"), ("leaders", "lead"),
            ("speed_spearman", "rho_v"), ("T_l_tip", "T_l_tip"), ("T_in_edge", "T_in_edge")]
    print("lengths and positions in l0, tractions in F0")
    print("finger " + " ".join(f"{h:>9}" for _, h in cols))
    for i, fg in enumerate(res["fingers"]):
        cells = []
        for k, _ in cols:
            v = fg[k]
            cells.append(f"{v:>9d}" if isinstance(v, int) else f"{f(v, '9.3f'):>9}")
        print(f"{i:>6} " + " ".join(cells))
    return 0


def _cmd_compare(args) -> int:
    try:
        diff = compare(args.a, args.b)
        n = frame_count(args.a)
    except FileNotFoundError as e:
        return _fail(str(e), "compare")
    except Exception as e:  # unreadable or not a GSD file
        return _fail(f"cannot read {args.a} or {args.b}: {e}", "compare")
    if args.json:
        print(compare_json(args.a, args.b, diff, n))
    elif diff is None:
        print(f"equal: {n} frames, every chunk the same bytes")
    else:
        print(f"differ: {diff.line()}")
    return 0 if diff is None else 1


def _nonnegative_float(s):
    try:
        v = float(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {s!r}") from None
    if not (v >= 0 and math.isfinite(v)):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {s}")
    return v


def _time_option(p) -> None:
    p.add_argument("--time", type=float, default=None, metavar="T",
                   help="time since release [t0], within the run's frames; between two frames the "
                   "nearest is used and a note says which (default: the last frame)")


def _window_option(p) -> None:
    p.add_argument("--window", type=_nonnegative_float, default=None, metavar="W",
                   help="velocities as cell displacements over the W t0 before the time, "
                   "tractions averaged over those frames (docs/ANALYSIS.md); 0: the frame's "
                   f"instantaneous values; at most the time since the first frame (default "
                   f"{DEFAULT_WINDOW:g}, from the first frame when the run is shorter)")


def add_analyze_parser(subparsers) -> None:
    """Add ``analyze`` to the subparsers of the top-level CLI."""
    p = subparsers.add_parser(
        "analyze", help="metrics of every finger at a time",
        description="Metrics of every finger at time T (default: the last frame), as a table "
        "or JSON: length, width, tip, cells, leaders, speed and traction profiles; the front's "
        "baseline and roughness; detached cells. Lengths in l0, speeds in l0/t0, tractions in "
        "F0. A finger is a bump of the front rising 3 l0 above the baseline that holds, or "
        "held, a leader (docs/ANALYSIS.md); the table says why when there is none.")
    p.add_argument("out", metavar="OUT", help="run folder (holding trajectory.gsd) or a .gsd file")
    _time_option(p)
    p.add_argument("--json", action="store_true",
                   help="print JSON instead of a table (floats rounded: lengths to 0.001 l0, "
                   "the rest to 4 significant digits; null where undefined)")
    p.add_argument("--any-bump", action="store_true",
                   help="count every bump rising 3 l0 above the baseline as a finger, with or "
                   "without a leader (the leaderless search used for the S2 runs, C2)")
    _window_option(p)
    p.set_defaults(func=_cmd_analyze)


def add_compare_parser(subparsers) -> None:
    """Add ``compare`` to the subparsers of the top-level CLI."""
    p = subparsers.add_parser(
        "compare", help="are two runs' trajectories the same, frame by frame, bit for bit?",
        description="Compare two trajectories (run folders or .gsd files) frame by frame: "
        "every frame's step and time, box, positions, velocities, types and type names, cable "
        "links (bonds) and every other chunk the writer stores (cell tags, parents, traction, "
        "g, divisions, ...), as bytes. A chunk a frame leaves out has frame 0's value (the "
        "HOOMD rule). Exit 0 when equal, 1 when they differ (printing the first difference: "
        "frame, time, field, how many rows differ, the largest difference), 2 on bad input.")
    p.add_argument("a", metavar="A", help="run folder (holding trajectory.gsd) or a .gsd file")
    p.add_argument("b", metavar="B", help="run folder (holding trajectory.gsd) or a .gsd file")
    p.add_argument("--json", action="store_true",
                   help='print one JSON line: {"a", "b", "equal", "frames", "difference"}')
    p.set_defaults(func=_cmd_compare)


def add_parsers(subparsers) -> None:
    """Add ``analyze`` and ``compare`` to the subparsers of the top-level CLI (the commands
    that draw, ``fields``, ``figures`` and ``movie``, are :mod:`epifinger.render.cli`'s)."""
    add_analyze_parser(subparsers)
    add_compare_parser(subparsers)


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="epifinger", description="epifinger analysis commands")
    sub = parser.add_subparsers(dest="command", required=True)
    add_parsers(sub)
    return parser


def main(argv=None) -> int:
    """Standalone entry point with the analysis subcommands only."""
    return run_command(build_parser(), argv)


if __name__ == "__main__":
    sys.exit(main())
