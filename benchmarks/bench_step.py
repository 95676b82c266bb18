"""Throughput of the whole step at the paper's density: sizes x threads, scaling and memory.

    python benchmarks/bench_step.py [--n 10000 50000 200000 1000000] [--json]

Reports particle-steps per second for 1 and 2 threads, the 2-thread speed-up, the rate per
particle at each size relative to the smallest, and the peak memory (RSS) of a 1M-particle run
measured in a fresh process.  Results go in docs/PERFORMANCE.md.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys


def peak_rss_mb(n: int) -> float:
    """Peak resident memory of a fresh process that builds and steps an n-particle tissue."""
    code = (
        "import resource; from epifinger.bench import bench; "
        f"bench({n}, threads=1, seconds=1.0, warmup=20, repeats=1); "
        "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return int(out.stdout.split()[-1]) / 1024.0


def baseline_rss_mb() -> float:
    code = ("import resource, epifinger.engine, epifinger.step.order as K; "
            "K.kernels(1); K.kernels(2); "
            "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return int(out.stdout.split()[-1]) / 1024.0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=[10000, 50000, 200000])
    ap.add_argument("--memory-n", type=int, default=1000000)
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    from epifinger.bench import bench
    rows = []
    for n in args.n:
        r1 = bench(n, threads=1, seconds=args.seconds)
        r2 = bench(n, threads=2, seconds=args.seconds)
        rows.append({"n": r1["n"], "rate_1": r1["particle_steps_per_s"],
                     "rate_2": r2["particle_steps_per_s"],
                     "speedup_2": r2["particle_steps_per_s"] / r1["particle_steps_per_s"],
                     "state_bytes_per_particle": r1["state_bytes_per_particle"]})
    base = rows[0]["rate_1"]
    for r in rows:
        r["rate_1_vs_smallest"] = r["rate_1"] / base
    mem = {"n": args.memory_n, "peak_rss_mb": peak_rss_mb(args.memory_n),
           "baseline_rss_mb": baseline_rss_mb()}
    if args.json:
        print(json.dumps({"sizes": rows, "memory": mem}, indent=2))
        return
    print(f"{'N':>9} {'1 thread':>10} {'2 threads':>10} {'speed-up':>9} {'vs smallest':>12} "
          f"{'B/particle':>11}")
    for r in rows:
        print(f"{r['n']:>9} {r['rate_1']:>10.3g} {r['rate_2']:>10.3g} {r['speedup_2']:>9.2f} "
              f"{r['rate_1_vs_smallest']:>12.2f} {r['state_bytes_per_particle']:>11.0f}")
    print(f"peak RSS with {mem['n']} particles: {mem['peak_rss_mb']:.0f} MB "
          f"(process baseline with compiled kernels: {mem['baseline_rss_mb']:.0f} MB)")


if __name__ == "__main__":
    main()
