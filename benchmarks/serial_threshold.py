"""Where two threads start to pay: the serial kernels against the parallel ones, by size.

Below ``engine.SERIAL_BELOW`` elements the step runs its serial kernels whatever the thread
count (the parallel regions' start-up costs more than the second thread gains on a small
tissue); the kernels give bitwise the same results either way. This benchmark times the
regular-cell step (``epifinger.bench.bench``) at each size with the serial kernels and with
the parallel ones on ``--threads`` threads, in alternating rounds, and prints the rate of
each and their ratio per round (parallel / serial: above 1, the threads pay at that size).

    python benchmarks/serial_threshold.py --sizes 1000 2000 3000 4000 5000 6000 --rounds 3

Run it with the machine otherwise idle: the parallel kernels need the second core.
"""

from __future__ import annotations

import argparse
import json
import statistics

from epifinger import bench, engine


def rate(n: int, threads: int, serial: bool, seconds: float) -> float:
    """Element-steps per second of the regular step at ``n`` elements."""
    saved = engine.SERIAL_BELOW
    engine.SERIAL_BELOW = 1 << 62 if serial else 0
    try:
        return bench.bench(n, threads=threads, seconds=seconds)["particle_steps_per_s"]
    finally:
        engine.SERIAL_BELOW = saved


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 2000, 3000, 4000, 5000, 6000])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--seconds", type=float, default=2.0, help="timed seconds per measurement")
    ap.add_argument("--json", action="store_true", help="one JSON object instead of the table")
    a = ap.parse_args(argv)
    out = {"threads": a.threads, "current_threshold": engine.SERIAL_BELOW, "sizes": {}}
    for n in a.sizes:
        rows = []
        for _ in range(a.rounds):
            s = rate(n, a.threads, True, a.seconds)
            p = rate(n, a.threads, False, a.seconds)
            rows.append({"serial": s, "parallel": p, "ratio": p / s})
        out["sizes"][n] = {"rounds": rows,
                           "median_ratio": statistics.median(r["ratio"] for r in rows)}
        if not a.json:
            print(f"{n:7d} elements: serial " + ", ".join(f"{r['serial']:.3g}" for r in rows)
                  + "; parallel " + ", ".join(f"{r['parallel']:.3g}" for r in rows)
                  + f"; parallel / serial median {out['sizes'][n]['median_ratio']:.2f}"
                  + " (" + ", ".join(f"{r['ratio']:.2f}" for r in rows) + ")", flush=True)
    if a.json:
        print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
