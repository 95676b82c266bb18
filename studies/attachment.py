"""Which readings keep the finger attached: S1 variants over seeds, from one prepared strip.

    python studies/attachment.py --from STRIP [--preset s1] [--seeds 1 2 3]
        [--variants default literal_pull] [-o studies/out/attachment] [--jobs 2] [--docs]

Each variant is the preset (``s1`` unless ``--preset``) plus a few overrides (VARIANTS below).
Every run goes to its own folder under the output (reused when complete), so the study can be
stopped and restarted.
Writes ``attachment_PRESET.csv`` (one row per variant and seed: how the run ended, the fingers
at the last frame, detachments and demotions from summary.json) and ``attachment_PRESET.png``
(the last frame of every run, cells coloured by type) into the output folder and, with
``--docs``, copies both to ``docs/figures/``.
"""

from __future__ import annotations

import argparse
import csv
import json
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

VARIANTS = {
    "default": [],
    "literal_pull": ['graded.pull="element"'],
    "sticky_boundary": ['boundary.exit_rule="balanced"'],
    "no_guard": ["boundary.max_deficient=-1"],
    "guard_3": ["boundary.max_deficient=3"],
    "walls_open": ["boundary.walls_open=true"],
    "velocity_direction": ['leader.direction="velocity"'],
    "one_leader": ["leader.max_leaders=1"],
    "instant_g": ["graded.relax_time=0.0"],
}


def run_one(preset: str, strip: Path, out: Path, sets: list[str], seed: int) -> None:
    summ = out / "summary.json"
    if summ.is_file() and json.loads(summ.read_text()).get("exit_reason") in ("completed",
                                                                            "blowup"):
        return
    args = [sys.executable, "-m", "epifinger.cli", "run", preset, "--from", str(strip), "-o",
            str(out), "--force", "--quiet", "--threads", "1", "--set", f"run.seed={seed}"]
    for s in sets:
        args += ["--set", s]
    subprocess.run(args, capture_output=True, text=True)


def measure(out: Path) -> dict:
    from epifinger.analysis.claims import leader_history
    from epifinger.analysis.frames import open_trajectory
    from epifinger.analysis.front import analyze_front

    s = json.loads((out / "summary.json").read_text())
    row = {"exit": s["exit_reason"], "time": s.get("time"), "detachments": s.get("detachments"),
           "demotions": s.get("leader_demotions"), "selected": s.get("leaders_selected")}
    traj = open_trajectory(out)
    k = len(traj) - 1
    fa = analyze_front(traj[k], leader_ids=leader_history(traj, k))
    fingers = [(f.length, f.width) for f in fa.fingers]
    row.update(fingers=len(fingers),
               longest=max((L for L, _ in fingers), default=0.0),
               aspect=max((L / max(W, 1e-9) for L, W in fingers), default=0.0),
               c1_size=any(L >= 10 and L >= 1.5 * W for L, W in fingers))
    return row


def picture(rows, folders, path: Path) -> None:
    import gsd.hoomd
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    variants = sorted({v for v, _ in folders}, key=list(VARIANTS).index)
    seeds = sorted({s for _, s in folders})
    fig, axes = plt.subplots(len(variants), len(seeds), figsize=(3.2 * len(seeds),
                                                                 2.0 * len(variants)),
                             squeeze=False)
    colours = np.array(["#4a7fb5", "#2ca02c", "#d62728"])
    for i, v in enumerate(variants):
        for j, sd in enumerate(seeds):
            ax = axes[i, j]
            ax.set_xticks([])
            ax.set_yticks([])
            with gsd.hoomd.open(str(folders[(v, sd)] / "trajectory.gsd")) as t:
                f = t[-1]
            lx, ly = f.configuration.box[:2]
            x = f.particles.position[:, :2] + [lx / 2, ly / 2]
            ax.scatter(x[:, 0], x[:, 1], s=0.3, c=colours[f.particles.typeid], linewidths=0)
            r = rows[(v, sd)]
            ax.set_xlim(0, lx)
            ax.set_ylim(0, 70)
            ax.set_aspect("equal")
            ax.set_title(f"{v}, seed {sd}: t = {float(f.log['time'][0]):.0f}"
                         + (" (blow-up)" if r["exit"] == "blowup" else "")
                         + f"\nL = {r['longest']:.0f}, {r['detachments']} detached", fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--from", dest="strip", type=Path, required=True)
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--preset", default="s1", help="the experiment the variants change")
    ap.add_argument("--variants", nargs="+", default=["default", "literal_pull",
                                                      "sticky_boundary"], choices=VARIANTS)
    ap.add_argument("-o", "--output", type=Path, default=Path("studies/out/attachment"))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--docs", action="store_true", help="copy the table and figure to docs/")
    args = ap.parse_args(argv)
    args.output.mkdir(parents=True, exist_ok=True)
    folders = {(v, s): args.output / f"{args.preset}_{v}_seed{s}" for v in args.variants
               for s in args.seeds}
    with ThreadPoolExecutor(args.jobs) as ex:
        list(ex.map(lambda k: run_one(args.preset, args.strip, folders[k], VARIANTS[k[0]], k[1]),
                    folders))
    rows = {k: measure(f) for k, f in folders.items()}
    table = args.output / f"attachment_{args.preset}.csv"
    with open(table, "w", newline="") as fh:
        w = csv.writer(fh)
        keys = list(next(iter(rows.values())))
        w.writerow(["variant", "overrides", "seed", *keys])
        for (v, s), r in rows.items():
            w.writerow([v, " ".join(VARIANTS[v]), s, *[r[k] for k in keys]])
            print(v, s, r)
    fig = args.output / f"attachment_{args.preset}.png"
    picture(rows, folders, fig)
    if args.docs:
        for p in (table, fig):
            shutil.copy2(p, Path("docs/figures") / p.name)


if __name__ == "__main__":
    main()
