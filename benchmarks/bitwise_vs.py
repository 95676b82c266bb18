"""Two checkouts of epifinger, the same runs, byte for byte: a restructure's proof that it
changes no trajectory.

    python benchmarks/bitwise_vs.py --a OLD_CHECKOUT --b NEW_CHECKOUT --out DIR
                                    [--threads 1 2] [--case demo] [--case s5-demo ...]
                                    [--until T]

Each case is run once per checkout and per thread count, one run at a time, each in a fresh
process that imports the checkout's ``src/`` (``PYTHONPATH``), with its own numba cache
(``DIR/cache-a``, ``DIR/cache-b``: ``EPIFINGER_CACHE_DIR``, one folder per source hash), into
``DIR/CASE/{a,b}-tT``.  Then every pair of runs of a case (each checkout and thread count
against checkout a on the first thread count) is compared:

* ``cmp`` of ``trajectory.gsd`` (the frames: positions, velocities, types, the cable bonds)
  and of the prepared strip's ``strip/trajectory.gsd`` where there is one;
* every array of the final checkpoint (``checkpoint/state.npz``, and the strip's): the whole
  state, ``x``, ``v``, ``m``, ``T``, ``g``, the random generator and the counters, equal
  bit for bit (``numpy.array_equal`` on the raw bytes); its ``meta`` less the wall-clock
  keys;

and the sha256 of each run's ``trajectory.gsd`` is printed.  Exit status 0 when everything is
identical, 1 otherwise.

Cases (``--case``, repeatable; default ``demo``):

* ``demo``: ``epifinger run demo`` (the demo preset: a 80 x 20 strip filled and relaxed, then
  S1 with leaders, graded followers, boundary cells and the cable to the preset's
  ``run.until``, t = 520 since the hard core became the default; 420 before);
* ``s3-demo``: the demo's strip and config without the cable (S3 at demo scale), from the
  strip that ``demo`` prepared (``--from``);
* ``s5-demo``: the demo with S5's events moved to t = 100 (leaders removed and forbidden,
  selection stopped, the cable removed), from the same strip.

``--compare-only`` compares the runs already under ``DIR`` without running anything.
``--until T`` ends every case at T (t0 after the release; default: the case's own end).
The runs are kept under ``DIR``.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

S5_EVENTS = """preset = "demo"

[run]
until = 160.0

[[events]]
at = 100.0
action = "remove_leaders"
forbid_radius = 20.0

[[events]]
at = 100.0
action = "stop_leaders"

[[events]]
at = 100.0
action = "remove_cable"
"""

# wall-clock or machine facts a checkpoint's meta may carry: not part of the trajectory
VOLATILE = {"wall_time", "wall_time_s", "elapsed", "seconds", "started", "finished", "host",
            "threads", "wall_seconds", "time_wall", "date", "version"}


def sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def run_case(case: str, tree: Path, tag: str, threads: int, out: Path, until, cache: Path):
    """One run of ``case`` with the checkout ``tree`` on ``threads`` threads; its folder."""
    folder = out / case / f"{tag}-t{threads}"
    env = dict(os.environ, PYTHONPATH=str(tree / "src"), EPIFINGER_CACHE_DIR=str(cache),
               NUMBA_NUM_THREADS=str(max(threads, 1)))
    env.pop("NUMBA_CACHE_DIR", None)
    cmd = [sys.executable, "-c", "import sys; from epifinger.cli import main; sys.exit(main())",
           "run"]
    if case == "demo":
        cmd += ["demo"]
    elif case == "s3-demo":
        cmd += ["demo", "--set", "cable.enabled=false", "--from",
                str(out / "demo" / f"{tag}-t{threads}")]
    elif case == "s5-demo":
        cfg = out / "s5-demo.toml"
        cfg.write_text(S5_EVENTS)
        cmd += [str(cfg), "--from", str(out / "demo" / f"{tag}-t{threads}")]
    else:
        raise SystemExit(f"unknown case {case!r}")
    if until is not None:
        cmd += ["--until", str(until)]
    cmd += ["--threads", str(threads), "--quiet", "--force", "-o", str(folder)]
    t0 = time.perf_counter()
    subprocess.run(cmd, env=env, check=True)
    took = time.perf_counter() - t0
    print(f"  ran {case} {tag} t={threads}: {took:.1f} s  ({' '.join(cmd[3:])})",
          flush=True)
    return folder


def _meta(z):
    meta = json.loads(z["meta_json"].tobytes().decode())
    return {k: v for k, v in meta.items() if k not in VOLATILE}


def compare_checkpoints(p: Path, q: Path) -> list[str]:
    """The differences between two checkpoints (empty: identical arrays and meta)."""
    bad = []
    with np.load(p) as a, np.load(q) as b:
        if sorted(a.files) != sorted(b.files):
            return [f"arrays {sorted(set(a.files) ^ set(b.files))} in one only"]
        for k in a.files:
            if k == "meta_json":
                continue
            x, y = a[k], b[k]
            if x.dtype != y.dtype or x.shape != y.shape or x.tobytes() != y.tobytes():
                bad.append(k)
        ma, mb = _meta(a), _meta(b)
        for k in sorted(set(ma) | set(mb)):
            if ma.get(k) != mb.get(k):
                bad.append(f"meta.{k}")
    return bad


def compare(ref: Path, other: Path) -> bool:
    ok = True
    for rel in ("trajectory.gsd", "strip/trajectory.gsd"):
        a, b = ref / rel, other / rel
        if not a.exists() and not b.exists():
            continue
        r = subprocess.run(["cmp", str(a), str(b)], capture_output=True, text=True)
        same = r.returncode == 0
        ok &= same
        print(f"    cmp {rel}: {'identical' if same else r.stdout.strip() or r.stderr.strip()}")
    for rel in ("checkpoint/state.npz", "strip/checkpoint/state.npz"):
        a, b = ref / rel, other / rel
        if not a.exists() and not b.exists():
            continue
        bad = compare_checkpoints(a, b)
        ok &= not bad
        print(f"    {rel}: {'every array identical' if not bad else 'DIFFER: ' + ', '.join(bad)}")
    return ok


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--a", required=True, type=Path, help="the reference checkout")
    ap.add_argument("--b", required=True, type=Path, help="the checkout to compare with it")
    ap.add_argument("--out", required=True, type=Path, help="folder for the runs and caches")
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--case", action="append", choices=("demo", "s3-demo", "s5-demo"))
    ap.add_argument("--until", type=float, default=None)
    ap.add_argument("--compare-only", action="store_true",
                    help="compare the runs already under --out (run nothing)")
    args = ap.parse_args(argv)
    cases = args.case or ["demo"]
    have_strips = all((args.out / "demo" / f"{t}-t{n}" / "strip").is_dir()
                      for t in "ab" for n in args.threads)
    if "demo" not in cases and not have_strips:  # the other cases start from the demo's strip
        cases = ["demo", *cases]
    args.out.mkdir(parents=True, exist_ok=True)
    trees = {"a": args.a.resolve(), "b": args.b.resolve()}
    all_ok = True
    for case in cases:
        print(f"{case}:", flush=True)
        runs = {}
        for n in args.threads:
            for tag, tree in trees.items():
                if args.compare_only:
                    runs[tag, n] = args.out / case / f"{tag}-t{n}"
                else:
                    runs[tag, n] = run_case(case, tree, tag, n, args.out, args.until,
                                            args.out / f"cache-{tag}")
        ref = runs["a", args.threads[0]]
        for key, folder in runs.items():
            print(f"  sha256 {key[0]}-t{key[1]} trajectory.gsd {sha256(folder / 'trajectory.gsd')}")
        for key, folder in runs.items():
            if folder == ref:
                continue
            print(f"  {ref.name} vs {folder.name}:")
            all_ok &= compare(ref, folder)
    print("ALL IDENTICAL" if all_ok else "DIFFERENCES FOUND")
    return 0 if all_ok else 1


if __name__ == "__main__":
    sys.exit(main())
