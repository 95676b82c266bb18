"""Time-step convergence study (docs/TIMESTEP.md): observables at dt, dt/2, dt/4, ...

One strip is prepared once (fill protocol, walled); it is released and run to T with each dt
and several seeds.  Observables at T: mean element speed, the front's mean height above the
strip (sheet only, from the Voronoi mask) and its roughness std(h).  Writes a CSV and prints a
table of mean +- standard error per dt.

    python studies/dt_convergence.py [-o studies/out/dt] [--T 100] [--seeds 3]
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np

from epifinger.analysis.frames import open_trajectory
from epifinger.analysis.front import analyze_front
from epifinger.io.config import load
from epifinger.runner import prepare, run

BASE = ["box.width=60.0", "box.height=60.0", "box.strip_height=20.0", "output.interval=10.0",
        "output.checkpoint_interval=1000.0"]


def observables(run_dir: Path) -> dict:
    traj = open_trajectory(run_dir)
    fr = traj.at(traj.times[-1])
    speed = np.hypot(fr.vel[:, 0], fr.vel[:, 1]).mean()
    front = analyze_front(fr)
    return {"speed": speed, "front_height": front.baseline - 20.0, "front_std": front.front_std}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output", type=Path, default=Path("studies/out/dt"))
    ap.add_argument("--T", type=float, default=100.0)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--dts", type=float, nargs="+", default=[0.02, 0.01, 0.005, 0.0025])
    args = ap.parse_args(argv)
    out = args.output
    out.mkdir(parents=True, exist_ok=True)
    strip = out / "strip"
    if not (strip / "strip.npz").exists():
        prepare(load("demo", BASE + ["run.dt=0.005"]), strip, force=True, quiet=True)
    rows = []
    for dt in args.dts:
        for seed in range(1, args.seeds + 1):
            cfg = load("demo", BASE + [f"run.dt={dt}", f"run.seed={seed}", f"run.until={args.T}"])
            d = out / f"dt{dt}_s{seed}"
            run(cfg, d, from_dir=strip, force=True, quiet=True)
            rows.append({"dt": dt, "seed": seed, **observables(d)})
            print(rows[-1], flush=True)
    with open(out / "dt_convergence.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print(f"\n{'dt':>8} {'speed':>18} {'front height':>18} {'front std':>18}")
    for dt in args.dts:
        sel = [r for r in rows if r["dt"] == dt]
        cols = []
        for k in ("speed", "front_height", "front_std"):
            v = np.array([r[k] for r in sel])
            err = v.std(ddof=1) / np.sqrt(len(v)) if len(v) > 1 else 0.0
            cols.append(f"{v.mean():.4g} +- {err:.2g}")
        print(f"{dt:>8} " + " ".join(f"{c:>18}" for c in cols))


if __name__ == "__main__":
    main()
