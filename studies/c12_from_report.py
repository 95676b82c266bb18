"""C12 from the finished C12 runs of a claims report folder (one not finished too).

    python studies/c12_from_report.py REPORT_FOLDER

Every completed run under ``REPORT_FOLDER/sweeps/c12/runs`` is measured as the claims report
measures an S1 run (``report.evaluate.run_quantities`` at the paper scale) and C1 is evaluated
on it as the report's C12 does; per variant (its one ``--set`` override) the seeds on which C1
holds are printed, with the two longest fingers (L, L/W) of each seed.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from epifinger.report.evaluate import _c1_seed, run_quantities
from epifinger.report.plan import SCALES


def main(folder: str) -> None:
    root = Path(folder) / "sweeps" / "c12" / "runs"
    out: dict = {}
    for t in sorted(root.glob("*/task.json")):
        task = json.loads(t.read_text())
        run = t.parent / "run"
        s = run / "summary.json"
        if not s.is_file() or json.loads(s.read_text())["exit_reason"] != "completed":
            continue
        (k, v), = task["overrides"].items()
        r = _c1_seed(run_quantities(run, "s1", SCALES["paper"], cache=False))
        out.setdefault(f"{k} = {v:g}", {})[task["replicate"] + 1] = r
    for name, by in out.items():
        n = sum(1 for r in by.values() if r["pass"])
        print(name, f"{n} of {len(by)}",
              [(s, r["pass"], [(round(f["L"], 1), round(f["aspect"], 2))
                               for f in r.get("fingers", [])][:2]) for s, r in sorted(by.items())])


if __name__ == "__main__":
    main(sys.argv[1])
