"""The claims report's verdicts from the paper-scale validation runs (no sweep, no new run).

    python studies/claims_from_runs.py VALIDATION_DIR [--experiments s1 s3] [--json OUT.json]

VALIDATION_DIR holds ``sN_seedK`` run folders (``tests/test_validate_phenotype.py``,
``$EPIFINGER_VALIDATION_DIR``); every completed one is measured as the claims report measures
its runs (``report.evaluate.run_quantities`` at the paper scale, not cached) and the claims
are evaluated with ``report.evaluate.evaluate``; S1, S4 and S5 runs written more often than
the S1 preset's ``output.interval`` (a claims report's, every t0) are measured at that interval,
as the report measures them.  An experiment without runs makes its claims
fail with "failed_run" for every seed: read only the claims whose runs exist.
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

from epifinger.report.evaluate import evaluate, run_quantities
from epifinger.io.config import load
from epifinger.report.plan import SCALES
from epifinger.runner import load_config

EXPERIMENTS = ("s1", "s2", "s3", "s4", "s5", "s6", "s7")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", type=Path)
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--experiments", nargs="+", default=list(EXPERIMENTS), metavar="SN",
                    help="measure only these experiments' runs (default: all found)")
    args = ap.parse_args(argv)
    scale = SCALES["paper"]
    own = load("s1").output.interval  # S1's own cadence (the report's measure_intervals)
    q: dict = {e: {} for e in EXPERIMENTS}
    q["c12"] = {}
    seeds = set()
    for p in sorted(args.folder.iterdir()):
        m = re.fullmatch(r"(s[1-7])_seed(\d+)", p.name)
        if not m or not (p / "summary.json").is_file():
            continue
        exp, seed = m.group(1), int(m.group(2))
        if exp not in args.experiments:
            continue
        # a report's S1, S4 and S5 runs are written every t0 (S7's cadence) and measured at
        # S1's own: measure them so here too, or their windowed numbers are not the report's
        iv = None
        if exp in ("s1", "s4", "s5") and abs(load_config(p).output.interval - own) > 1e-12:
            iv = own
        q[exp][seed] = run_quantities(p, exp, scale, cache=False, interval=iv)
        seeds.add(seed)
    records = evaluate(q, sorted(seeds), scale)
    present = {e for e in EXPERIMENTS if q[e]}
    for r in records:
        print(f"{r['id']}: {r['verdict']} ({r['pass_fraction']:.0%} of seeds) "
              f"[runs of: {', '.join(sorted(present))}]")
        for s, v in r["values"].items():
            print(f"   seed {s}: {json.dumps(v, default=str)[:300]}")
    if args.json:
        args.json.write_text(json.dumps(records, indent=1, default=str) + "\n")


if __name__ == "__main__":
    main()
