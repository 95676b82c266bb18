"""The longest finger of each run over time, as a Markdown table (CHANGELOG.md, the history of
the validation, "Why C3 fails"): a finger is a bump of the front that holds or held a leader
(``analyze_front`` with the leader history), measured every ``--every`` t0 and at
``--until``; the last column gives its length x width then.

    python studies/finger_growth.py RUN [RUN ...] [--every 50] [--until 610]

RUN is a run folder (with ``trajectory.gsd``), for instance the validation runs
``$EPIFINGER_VALIDATION_DIR/s6_seed1`` or ``epifinger run s6 --set cable.enabled=false -o RUN``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from epifinger.analysis.claims import leader_history
from epifinger.analysis.frames import open_trajectory
from epifinger.analysis.front import analyze_front


def longest(traj, t):
    """The longest finger at the frame nearest t (None if there is none)."""
    k = int(np.argmin(np.abs(traj.times - t)))
    fa = analyze_front(traj[k], leader_ids=leader_history(traj, k))
    return max(fa.fingers, key=lambda f: f.length, default=None)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--every", type=float, default=50.0, help="time between columns [t0]")
    ap.add_argument("--until", type=float, default=610.0, help="last time [t0]")
    args = ap.parse_args(argv)
    times = np.arange(args.every, args.until - 1e-9, args.every)
    times = np.append(times, args.until)  # the last column at --until itself
    print("| run | " + " | ".join(f"{t:g}" for t in times) + f" | L x W at {times[-1]:g} |")
    print("|---|" + "---|" * (len(times) + 1))
    for run in args.runs:
        traj = open_trajectory(run)
        found = [longest(traj, t) for t in times]
        cells = [f"{f.length:.1f}" if f else "0.0" for f in found]
        last = found[-1]
        end = f"{last.length:.1f} x {last.width:.1f}" if last else "-"
        print(f"| {run.name} | " + " | ".join(cells) + f" | {end} |", flush=True)


if __name__ == "__main__":
    main()
