"""Throughput of a sweep against the same runs started by hand, and the machinery's cost.

Side by side, in one invocation (this machine's two vCPUs do not always run at the same speed,
so only numbers of one invocation are compared):

1. *by hand*: the points of the sweep as ``epifinger run ... --threads 1`` processes, two at a
   time (one per core), from the same strip;
2. *sweep*: ``epifinger sweep`` of those points on a LocalCluster of two single-thread workers
   (cluster start, measuring the metrics and writing the tables included).

Then the machinery's cost per point: a sweep of points that run almost nothing (until = one
output interval), per point, minus the time its tasks spent in the run and the metrics.

    python benchmarks/bench_sweep.py [--points 6] [--until 40] [-o bench_out/sweep]

Prints the points per hour of both and their ratio, and the cost per point (docs/PERFORMANCE.md).
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

SMALL = ["box.width=30.0", "box.height=40.0", "box.strip_height=12.0", "prepare.relax_time=5.0",
         "output.interval=2.0", "output.checkpoint_interval=10.0"]


def spec_text(strip: Path, n: int, until: float, metrics=("front_std", "finger_length")) -> str:
    sets = ", ".join(f'"{s}"' for s in SMALL)
    vals = ", ".join(f"{2.5 + 0.25 * i!r}" for i in range(n))
    return (f'base = "demo"\nfrom = "{strip}"\nuntil = {until!r}\nreplicates = 1\n'
            f'root_seed = 7\nmetrics = {list(metrics)!r}\nset = [{sets}]\n'
            f'[grid]\n"leader.m_max" = [{vals}]\n').replace("'", '"')


def by_hand(out: Path, strip: Path, tasks, workers: int) -> float:
    """Run the tasks' configs as `epifinger run` processes, `workers` at a time."""
    exe = [sys.executable, "-m", "epifinger.cli"]
    t0 = time.perf_counter()
    queue = list(tasks)
    running: list = []
    while queue or running:
        while queue and len(running) < workers:
            t = queue.pop(0)
            cfg = out / f"{t.key}.toml"
            cfg.write_text(t.config_toml)
            running.append(subprocess.Popen(
                exe + ["run", str(cfg), "--from", str(strip), "-o", str(out / t.key),
                       "--threads", "1", "--quiet", "--force"]))
        for p in list(running):
            if p.poll() is not None:
                if p.returncode != 0:
                    raise SystemExit(f"epifinger run failed ({p.returncode})")
                running.remove(p)
        time.sleep(0.02)
    return time.perf_counter() - t0


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=6)
    ap.add_argument("--until", type=float, default=40.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("-o", "--output", type=Path, default=Path("bench_out/sweep"))
    args = ap.parse_args(argv)

    import tomllib

    from epifinger.io.config import load
    from epifinger.runner import prepare
    from epifinger.sweep import parse_spec, run_sweep

    out = args.output
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir(parents=True)
    strip = (out / "strip").resolve()
    prepare(load("demo", SMALL), strip, quiet=True)

    spec = parse_spec(tomllib.loads(spec_text(strip, args.points, args.until)))
    spec.workers = args.workers
    tasks = spec.tasks(out / "sweep")
    (out / "hand").mkdir()
    hand = by_hand(out / "hand", strip, tasks, args.workers)
    t0 = time.perf_counter()
    run_sweep(spec, out / "sweep", quiet=True)
    sweep = time.perf_counter() - t0
    n = len(tasks)
    print(f"{n} points of {args.until:g} t0 on {args.workers} single-thread workers")
    print(f"  by hand: {hand:8.1f} s  {3600 * n / hand:8.1f} points/h")
    print(f"  sweep:   {sweep:8.1f} s  {3600 * n / sweep:8.1f} points/h")
    print(f"  sweep / by hand (points per hour): {hand / sweep:.3f}")

    short = parse_spec(tomllib.loads(spec_text(strip, args.points, 2.0)))
    short.workers = args.workers
    t0 = time.perf_counter()
    run_sweep(short, out / "short", quiet=True)
    wall = time.perf_counter() - t0
    busy = sum(json.loads((Path(t.folder) / "timing.json").read_text())["wall_s"]
               for t in short.tasks(out / "short"))
    cost = (wall * args.workers - busy) / n
    print(f"machinery: {n} near-empty points in {wall:.1f} s, tasks busy {busy:.1f} s: "
          f"{cost:.2f} s of a worker per point (cluster start included)")
    print(json.dumps({"points": n, "until": args.until, "hand_s": hand, "sweep_s": sweep,
                      "ratio": hand / sweep, "machinery_s_per_point": cost}))


if __name__ == "__main__":
    main()
