"""Cost of the phenotype rules in the step at N elements (leaders, graded followers, boundary
cells and the cable all active), against the same sheet with every phenotype rule off.

    python benchmarks/bench_phenotypes.py [--n 50000] [--threads 1 2] [--steps 400] [--rounds 3]
                                          [--dt 0.0025] [--set boundary.KEY=VALUE ...]

A walled strip of N elements at 2 elements per l0^2 (width 2.5 x its height), released, with
three leaders promoted at its front and its boundary cells and cable built; both variants step
from that same state, alternately, ``--rounds`` times (the VM's speed drifts).  Prints the
median step time of each, the overhead of the rules in per cent, the median over rounds of
the per-round overhead, and the time of one boundary detection (the pass alone, on the rules'
state).  ``--set`` changes a setting of the rules' variant (``--set boundary.max_deficient_open=-1``
times the detection without the open side).  Results go in docs/PERFORMANCE.md.
"""

from __future__ import annotations

import argparse
import copy
import math
import time

import numpy as np


def sheet(n: int, threads: int, rules: bool, dt: float = 0.0025, overrides=()):
    from epifinger.engine import Simulation
    from epifinger.params import Config
    from epifinger.protocols import fill_region
    from epifinger.rules.leaders import promote
    from epifinger.state import State

    h = math.sqrt(n / 2.0 / 2.5)
    w = 2.5 * h
    on = {"enabled": rules}
    cfg = Config().replace(run={"dt": dt},
                           box={"width": w, "height": h + 40.0, "strip_height": h},
                           leader={**on, "selection_rate": 0.0, "side_margin": 5.0},
                           graded=on, boundary=on, cable=on)
    if rules:
        from epifinger.io.config import parse_override
        for text in overrides:
            section, key, value = parse_override(text)
            cfg = cfg.replace(**{section: {key: value}})
    rng = np.random.default_rng(1)
    f, r = fill_region(0.0, 0.0, w, h, 1.0, 0.63, rng)
    sim = Simulation(cfg, State.from_cells(f, r), rng, threads=threads)
    sim.refresh()
    sim.refill_rng()
    sim.advance(200)  # relax the packing (walled)
    sim.release()
    s = sim.state
    if rules:
        top = np.argsort(-s.x[0: 2 * s.n_cells: 2, 1])
        cx = s.x[2 * top, 0]
        for x0 in (0.25 * w, 0.5 * w, 0.75 * w):  # the highest cell near each of three columns
            c = int(top[np.flatnonzero(np.abs(cx - x0) < 2.0)[0]])
            promote(c, s.ctype, s.motile, s.g, s.mext, s.ints)
    sim.advance(100)
    return sim


def timed(sim, steps: int) -> float:
    t0 = time.perf_counter()
    sim.advance(steps)
    return (time.perf_counter() - t0) / steps


def main(argv=None):
    from epifinger.step import neighbours as K
    from epifinger.state import BOUNDARY, I_NBUILDS, I_NLINKS, I_REBUILD, LEADER

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=50000)
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--dt", type=float, default=0.0025,
                    help="time step (default: the sN presets' 0.0025; boundary detection runs "
                         "every boundary.interval = 0.1 t0, so its share grows with dt)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a setting of the rules' variant, e.g. boundary.max_deficient_open=-1")
    args = ap.parse_args(argv)
    for threads in args.threads:
        base = {k: sheet(args.n, threads, k, args.dt, args.set if k else ())
                for k in (False, True)}
        s = base[True].state
        n = s.n_cells
        print(f"N = {2 * n} elements, {threads} thread(s): {np.sum(s.ctype[:n] == LEADER)} "
              f"leaders, {np.sum(s.ctype[:n] == BOUNDARY)} boundary cells, "
              f"{s.ints[I_NLINKS]} cable links, {np.sum(s.g[:2 * n] > 0)} graded elements")
        start = {k: (copy.deepcopy(sim.state), copy.deepcopy(sim.rng)) for k, sim in base.items()}
        t = {False: [], True: []}
        builds = {False: 0, True: 0}
        for _ in range(args.rounds):
            for k in (False, True):
                sim = base[k]
                sim.state, sim.rng = copy.deepcopy(start[k][0]), copy.deepcopy(start[k][1])
                sim.state.ints[I_REBUILD] = 1  # the bins of the simulation are stale
                b0 = int(sim.state.ints[I_NBUILDS])
                t[k].append(timed(sim, args.steps))
                builds[k] = int(sim.state.ints[I_NBUILDS]) - b0  # the same every round
        off, on = np.median(t[False]), np.median(t[True])
        per_round = np.median([b / a - 1 for a, b in zip(t[False], t[True])])
        print(f"  step: off {off * 1e3:.3f} ms, on {on * 1e3:.3f} ms; rules cost "
              f"{100 * (on / off - 1):.1f} % (median of per-round ratios {100 * per_round:.1f} %)"
              f"; {2 * n / on:.3g} particle-steps/s with the rules; neighbour-list builds per "
              f"{args.steps} steps: off {builds[False]}, on {builds[True]}")
        sim = base[True]
        sim.state, sim.rng = copy.deepcopy(start[True][0]), copy.deepcopy(start[True][1])
        sim.update_phenotypes(cable=False)  # fresh bins, compiled, the types settled
        st = sim.state
        nbx, nby = K.grid_shape(sim.P)
        det = []
        for _ in range(20):
            t0 = time.perf_counter()
            sim.kernels.boundary_pass(sim.P, sim.rule_params["boundary"], n, st.x, st.ctype,
                                      sim.bin_start, sim.bin_elems, nbx, nby, sim.bflags, sim.cj,
                                      sim.cx, sim.cy)
            det.append(time.perf_counter() - t0)
        print(f"  one boundary detection: {np.median(det) * 1e3:.2f} ms (median of 20)")


if __name__ == "__main__":
    main()
