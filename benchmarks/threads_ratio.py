"""One real run's segment on 2 threads against 1, side by side in one process (issue 32's
target: a paper-scale run on 2 threads at least 1.6x its one-thread speed).

    python benchmarks/threads_ratio.py RUN [--steps 4000] [--rounds 5] [--set KEY=VALUE ...]

RUN is a run folder (e.g. an S1 run of the paper's scale); every round builds two fresh
Simulations from its checkpoint, as ``epifinger resume`` does (``bench_workload.Source``), one
on 1 thread and one on 2, and times ``--steps`` steps of each, the order swapped every round
(the machine's speed drifts). Both give the same trajectory, bitwise (checked at the end of
every round). Prints each one's element-steps per second per round, their medians, and the
ratio 2 threads / 1 thread per round and its median.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_workload import Source  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run", help="a run folder with a checkpoint")
    ap.add_argument("--steps", type=int, default=4000)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    a = ap.parse_args(argv)
    src = {}
    for k in (1, 2):
        args = argparse.Namespace(run=a.run, strip=None, set=a.set, threads=k, preset="s1")
        src[k] = Source(args)
        sim, _ = src[k].simulation()
        sim.advance(10)  # compile
    rates = {1: [], 2: []}
    for r in range(a.rounds):
        ends = {}
        for k in ((1, 2) if r % 2 == 0 else (2, 1)):
            sim, _ = src[k].simulation()
            n0 = sim.state.n_elements
            t0 = time.perf_counter()
            sim.advance(a.steps)
            rates[k].append(n0 * a.steps / (time.perf_counter() - t0))
            ends[k] = sim.state.x[: sim.state.n_elements].copy()
        same = np.array_equal(ends[1], ends[2])
        print(f"round {r + 1}: 1 thread {rates[1][-1]:.3g}, 2 threads {rates[2][-1]:.3g} "
              f"element-steps/s, ratio {rates[2][-1] / rates[1][-1]:.2f}"
              + ("" if same else "  (NOT bitwise the same!)"), flush=True)
        if not same:
            return 1
    ratio = [b / c for b, c in zip(rates[2], rates[1])]
    print(f"median: 1 thread {np.median(rates[1]):.3g}, 2 threads {np.median(rates[2]):.3g}; "
          f"ratio {np.median(ratio):.2f} (rounds {min(ratio):.2f}-{max(ratio):.2f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
