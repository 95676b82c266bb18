"""epifinger's whole step against LAMMPS running the same force law, side by side.

LAMMPS (the ``lammps[mpi]`` wheel, ``pip install -e .[bench]``) runs the reference system of
docs/PERFORMANCE.md: two elements per cell at 2 elements per l0^2, the intercellular force
-A(B - r) + C(B - r)^3 as ``pair_style table`` (fixed B = R_cc_max = 1.1, f_adh = 0.7), one
harmonic bond per cell, overdamped (``fix brownian`` at a negligible temperature, gamma = xi),
one MPI rank, neighbour list with skin 0.3 rebuilt when needed.  epifinger runs its full step
(all forces and rules of the regular-cell model) on the same packing.

    python benchmarks/lammps_compare.py [--n 50000] [--steps 2000] [--rounds 3] [--pair-list half]
    python benchmarks/lammps_compare.py --scaling [--rules] [--n 200000] [--rounds 5]

Runs the two codes alternately ``--rounds`` times (the shared VM's speed drifts by tens of per
cent within minutes) and prints the median throughput of each (particle-steps per second),
the ratio of the medians and the ratio of every round.

``--scaling`` measures, in every round, epifinger on 1 and 2 threads and LAMMPS on 1 and 2 MPI
ranks (``mpiexec`` of the mpich wheel), and prints each code's 2-way speed-up per round and the
ratio of the two speed-ups (the median of the rounds is the figure of merit).  ``--rules``
runs epifinger with every phenotype rule active (three leaders, graded followers, boundary
cells, the cable; ``benchmarks/bench_phenotypes.py``) instead of regular cells only.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def _load_lammps():
    # the mpich wheel puts libmpi into <prefix>/lib, which the loader does not search
    lib = Path(sys.prefix) / "lib" / "libmpi.so.12"
    if lib.exists():
        ctypes.CDLL(str(lib), mode=ctypes.RTLD_GLOBAL)
    import lammps
    return lammps


def write_table(path: Path, rcc=1.1, rrep_f=0.75, f_adh=0.7, n=2000):
    w = (1 - rrep_f) * rcc
    a = f_adh * 3 ** 1.5 / (2 * w)
    c = a / w ** 2
    r = np.linspace(0.01, rcc, n)
    d = rcc - r
    f = -a * d + c * d ** 3
    e = -a * d ** 2 / 2 + c * d ** 4 / 4
    with open(path, "w") as fh:
        fh.write("ADH\nN %d R %.8f %.8f\n\n" % (n, r[0], r[-1]))
        for k in range(n):
            fh.write("%d %.10f %.10e %.10e\n" % (k + 1, r[k], e[k], f[k]))


def write_data(path: Path, front, rear, side):
    n = len(front)
    with open(path, "w") as fh:
        fh.write("epifinger packing\n\n%d atoms\n%d bonds\n1 atom types\n1 bond types\n\n"
                 % (2 * n, n))
        fh.write("0 %.6f xlo xhi\n0 %.6f ylo yhi\n-0.5 0.5 zlo zhi\n\nMasses\n\n1 1.0\n\nAtoms\n\n"
                 % (side, side))
        for c in range(n):
            for k, p in enumerate((front[c], rear[c])):
                fh.write("%d %d 1 %.6f %.6f 0.0\n" % (2 * c + k + 1, c + 1, p[0], p[1]))
        fh.write("\nBonds\n\n")
        for c in range(n):
            fh.write("%d 1 %d %d\n" % (c + 1, 2 * c + 1, 2 * c + 2))


def lammps_rate(n_particles: int, steps: int, coord: bool = False) -> float:
    lammps = _load_lammps()
    from epifinger.protocols import fill_region
    side = float(np.sqrt(n_particles / 2.0))
    front, rear = fill_region(0, 0, side, side, 1.0, 0.63, np.random.default_rng(1))
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        write_table(d / "t.table")
        write_data(d / "c.data", front, rear, side)
        lmp = lammps.lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
        for cmd in [
            "units lj", "dimension 2", "atom_style bond", "boundary p p p",
            f"read_data {d / 'c.data'}", "special_bonds lj 0.0 1.0 1.0",
            "pair_style table linear 2000", f"pair_coeff 1 1 {d / 't.table'} ADH 1.1",
            "bond_style harmonic", "bond_coeff 1 2.0 0.63",
            "neighbor 0.3 bin", "neigh_modify every 1 delay 0 check yes",
            "fix bd all brownian 1e-12 12345 gamma_t 3.0", "fix 2d all enforce2d",
            "timestep 0.005", "thermo 0",
        ]:
            lmp.command(cmd)
        if coord:
            lmp.command("compute cn all coord/atom cutoff 1.1")
            lmp.command("fix cnave all ave/atom 1 1 1 c_cn")
        lmp.command("run 100")
        t0 = time.perf_counter()
        lmp.command(f"run {steps}")
        el = time.perf_counter() - t0
        natoms = lmp.get_natoms()
        lmp.close()
    return natoms * steps / el


def lammps_rate_ranks(n_particles: int, steps: int, ranks: int) -> float:
    """LAMMPS on ``ranks`` MPI ranks, in a fresh process started by the wheel's mpiexec."""
    import subprocess
    mpiexec = Path(sys.prefix) / "bin" / "mpiexec"
    cmd = [str(mpiexec), "-n", str(ranks), sys.executable, __file__, "--lammps-worker",
           str(n_particles), str(steps)]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    out = subprocess.run(cmd, capture_output=True, text=True, env=env, check=True)
    return float(out.stdout.split()[-1])


def epifinger_rate(n: int, threads: int, rules: bool, seconds: float = 3.0,
                   pair_list: str = "full") -> float:
    """epifinger's whole step: regular cells (``epifinger.bench``) or every phenotype rule."""
    if not rules:
        from epifinger.bench import bench
        return bench(n, threads=threads, seconds=seconds,
                     pair_list=pair_list)["particle_steps_per_s"]
    sys.path.insert(0, str(Path(__file__).parent))
    from bench_phenotypes import sheet, timed
    sim = sheet(n, threads, True)
    per_step = timed(sim, 20)
    steps = max(20, int(seconds / per_step))
    return 2 * sim.n_cells / timed(sim, steps)


def scaling(args) -> None:
    rows = []
    for n in args.n:
        per = []
        for _ in range(args.rounds):
            r = {"ours_1": epifinger_rate(n, 1, args.rules, pair_list=args.pair_list),
                 "ours_2": epifinger_rate(n, 2, args.rules, pair_list=args.pair_list),
                 "lammps_1": lammps_rate_ranks(n, args.steps, 1),
                 "lammps_2": lammps_rate_ranks(n, args.steps, 2)}
            r["speedup_ours"] = r["ours_2"] / r["ours_1"]
            r["speedup_lammps"] = r["lammps_2"] / r["lammps_1"]
            r["ratio"] = r["speedup_ours"] / r["speedup_lammps"]
            per.append(r)
            print(json.dumps({"n": n, **r}) if args.json else
                  f"N = {n}: epifinger {r['ours_1']:.3g} / {r['ours_2']:.3g} "
                  f"(x{r['speedup_ours']:.2f}), "
                  f"LAMMPS {r['lammps_1']:.3g} / {r['lammps_2']:.3g} (x{r['speedup_lammps']:.2f}); "
                  f"ratio of speed-ups {r['ratio']:.2f}", flush=True)
        med = float(np.median([r["ratio"] for r in per]))
        rows.append(med)
        print(f"N = {n}: median ratio of the 2-way speed-ups over {args.rounds} rounds: {med:.2f}"
              f" (rules {'on' if args.rules else 'off'})")


def main(argv=None):
    if argv is None and len(sys.argv) > 1 and sys.argv[1] == "--lammps-worker":
        rate = lammps_rate(int(sys.argv[2]), int(sys.argv[3]))
        lammps = _load_lammps()  # noqa: F841 (loaded: the rank is known from MPI below)
        if os.environ.get("PMI_RANK", "0") == "0":
            print(rate)
        return
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=[50000])
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--rounds", type=int, default=3,
                    help="alternate the two codes this many times (the VM's speed drifts)")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--scaling", action="store_true",
                    help="1 vs 2 threads against 1 vs 2 MPI ranks, in the same rounds")
    ap.add_argument("--rules", action="store_true",
                    help="with --scaling: epifinger with every phenotype rule active")
    ap.add_argument("--pair-list", choices=("full", "half"), default="full",
                    help="epifinger's engine.pair_list (regular cells; default full)")
    args = ap.parse_args(argv)
    if args.scaling:
        return scaling(args)
    from epifinger.bench import bench
    rows = []
    for n in args.n:
        ours, ref = [], []
        for _ in range(args.rounds):
            ours.append(bench(n, threads=1, seconds=3.0,
                              pair_list=args.pair_list)["particle_steps_per_s"])
            try:
                ref.append(lammps_rate(n, args.steps))
            except (ImportError, OSError) as e:
                print(f"LAMMPS not available ({e}); install with `pip install -e .[bench]`",
                      file=sys.stderr)
                ref.append(float("nan"))
        ratios = [a / b for a, b in zip(ours, ref)]
        rows.append({"n": n, "epifinger_1_thread": float(np.median(ours)),
                     "lammps_1_rank": float(np.median(ref)),
                     "ratio": float(np.median(ours) / np.median(ref)),
                     "ratio_per_round": ratios})
    for r in rows:
        if args.json:
            print(json.dumps(r))
        else:
            each = ", ".join(f"{q:.2f}" for q in r["ratio_per_round"])
            print(f"N = {r['n']:>8}: epifinger {r['epifinger_1_thread']:.3g}, LAMMPS "
                  f"{r['lammps_1_rank']:.3g} particle-steps/s (medians of {args.rounds} "
                  f"alternating rounds); ratio {r['ratio']:.2f} (rounds: {each})")


if __name__ == "__main__":
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    main()
