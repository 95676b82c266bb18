"""C12 at the paper's scale: C1 with each of five parameters at -30 % and +30 % of its S1 value.

    python studies/c12_paper.py STRIP_FOLDER OUT_FOLDER [--seeds 3] [--jobs 2] [--json F]

Runs ``epifinger run s1 --from STRIP_FOLDER --set KEY=VALUE --set run.seed=K`` for the ten
variants of ``report.plan.C12_VARIANTS`` (the claims report's, rounded the same way) and the
seeds 1..N, one thread each, ``--jobs`` at a time, into ``OUT_FOLDER/KEY=VALUE_seedK``.  A run
folder whose summary says "completed" is kept (rerun the script to go on where it stopped; an
interrupted run is started again).  Then every completed run is measured as the claims report
measures an S1 run (``report.evaluate.run_quantities`` at the paper scale) and C12 is evaluated
with ``report.evaluate.evaluate``: per variant, the fraction of seeds on which C1 holds.
Each run's wall time is printed from its summary.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from epifinger.io.config import load
from epifinger.report.evaluate import evaluate, run_quantities
from epifinger.report.plan import C12_VARIANTS, SCALES


def variants() -> list[tuple[str, float]]:
    base = load("s1")
    out = []
    for key in C12_VARIANTS:
        sec, k = key.split(".")
        v0 = getattr(getattr(base, sec), k)
        out += [(key, round(v0 * 0.7, 12)), (key, round(v0 * 1.3, 12))]
    return out


def _done(folder: Path) -> bool:
    s = folder / "summary.json"
    return s.is_file() and json.loads(s.read_text()).get("exit_reason") == "completed"


def _run(strip: Path, folder: Path, key: str, val: float, seed: int) -> int:
    if _done(folder):
        return 0
    exe = str(Path(sys.executable).with_name("epifinger"))
    cmd = [exe, "run", "s1", "--from", str(strip), "--threads", "1", "--quiet", "--force",
           "--set", f"{key}={val!r}", "--set", f"run.seed={seed}",
           "-o", str(folder)]
    return subprocess.run(cmd).returncode


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("strip", type=Path)
    ap.add_argument("out", type=Path)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--no-run", action="store_true", help="only measure the runs there")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    seeds = list(range(1, args.seeds + 1))
    jobs = [(k, v, s, args.out / f"{k}={v:g}_seed{s}") for k, v in variants() for s in seeds]
    if not args.no_run:
        with ThreadPoolExecutor(args.jobs) as ex:
            codes = list(ex.map(lambda j: _run(args.strip, j[3], j[0], j[1], j[2]), jobs))
        for j, c in zip(jobs, codes):
            if c:
                print(f"{j[3]}: exit {c}", file=sys.stderr)
    scale = SCALES["paper"]
    q: dict = {e: {} for e in ("s1", "s2", "s3", "s4", "s5", "s6", "s7")}
    q["c12"] = {}
    walls = {}
    for key, val, seed, folder in jobs:
        if not (folder / "summary.json").is_file():
            continue
        summ = json.loads((folder / "summary.json").read_text())
        walls[folder.name] = summ.get("wall_time_s")
        q["c12"].setdefault(f"{key} = {val:g}", {})[seed] = run_quantities(
            folder, "s1", scale, cache=False)
    rec = next(r for r in evaluate(q, seeds, scale) if r["id"] == "C12")
    for name, by_seed in q["c12"].items():
        cells = []
        for s in seeds:
            r = by_seed.get(s)
            if r is None:
                cells.append(f"seed {s}: not run")
                continue
            c1 = rec["values"][str(s)].get(name)
            fing = (r.get("main") or {}).get("fingers") or []
            best = max(fing, key=lambda f: f.get("L", 0.0), default=None)
            shape = (f"L {best['L']:.1f} W {best['W']:.1f} tip/front "
                     f"{best.get('tip_speed_ratio', float('nan')):.1f}" if best else "no finger")
            shape += (f", {r.get('demotions', 0)} demotions, {r.get('detachments', 0)} "
                      "detachments" if r.get("exit_reason") == "completed"
                      else f", {r.get('exit_reason')}")
            wall = walls.get(f"{name.replace(' = ', '=')}_seed{s}") or float("nan")
            cells.append(f"seed {s}: C1 {'pass' if c1 else 'fail'} ({shape}, {wall:.0f} s)")
        print(f"{name}: {rec['variants'][name]:.0%} | " + "; ".join(cells))
    print(f"C12: {rec['verdict']} (worst variant {rec['pass_fraction']:.0%})")
    if args.json:
        args.json.write_text(json.dumps({"record": rec, "wall_time_s": walls}, indent=1,
                                        default=str) + "\n")


if __name__ == "__main__":
    main()
