"""engine.pair_list = "half" against "full" on the bench workload, side by side in one process.

    python benchmarks/half_vs_full.py THREADS N ROUNDS STEPS     (e.g. 1 50000 16 150)

Two ``Simulation``s of ``epifinger.bench.bench_config(N, pair_list=...)`` from the same
packing, 300 warm-up steps each, then ROUNDS rounds of STEPS steps of each, the order swapped
every round (the machine's speed drifts); prints the element-steps per second of each (median
and range) and the ratio half / full per round (median and range).  docs/PERFORMANCE.md, "The
half pair list".
"""

from __future__ import annotations

import sys
import time

import numpy as np

from epifinger.bench import bench_config, bench_state
from epifinger.engine import Simulation


def main(threads: int, n: int, rounds: int, steps: int) -> None:
    sims = {}
    for pl in ("full", "half"):
        cfg = bench_config(n, pair_list=pl)
        rng = np.random.default_rng(1)
        sim = Simulation(cfg, bench_state(cfg, rng), rng, threads=threads)
        sim.refresh()
        sim.refill_rng()
        sim.advance(300)
        sims[pl] = sim
    rates = {"full": [], "half": []}
    for r in range(rounds):
        for pl in (("full", "half") if r % 2 == 0 else ("half", "full")):
            sim = sims[pl]
            n0 = sim.state.n_elements
            t0 = time.perf_counter()
            sim.advance(steps)
            rates[pl].append(n0 * steps / (time.perf_counter() - t0))
    f, h = np.array(rates["full"]), np.array(rates["half"])
    q = h / f
    print(f"threads={threads} n={n}: full median {np.median(f):.3g} ({f.min():.3g}-{f.max():.3g}),"
          f" half median {np.median(h):.3g} ({h.min():.3g}-{h.max():.3g}); half/full per round "
          f"median {np.median(q):.3f} range {q.min():.3f}-{q.max():.3f}")


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:5]))
