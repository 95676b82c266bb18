"""The pooled panels of the paper-scale validation (docs/VALIDATION.md, docs/figures/pooled_*.png).

    python studies/pooled_panels.py VALIDATION_DIR [-o docs/figures] [--t 610]

VALIDATION_DIR holds the run folders of ``tests/test_validate_phenotype.py``
(``s1_seedN``, ``s3_seedN``, ``s4_seedN``, ``s5_seedN``); the panels are those of the claims
report (``epifinger.report.panels``), drawn from every seed found: Fig 2D, 2F, 2T-B, 2T-C of S1
at t, Fig 3A/B (S1 against S3 at t = 550), Fig 4 (S4 against S5 at t_r + 50 and + 100) and the
division map of the S1 runs (S7's map needs S7's one-frame-per-t0 runs; S1 logs the same
divisions with every frame).
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

from epifinger.report import panels as PN
from epifinger.report.plan import SCALES


def _runs(folder: Path, name: str) -> list[tuple[str, Path]]:
    out = []
    found = [p for p in folder.glob(f"{name}_seed*")
             if p.is_dir() and re.fullmatch(rf"{name}_seed\d+", p.name)]
    for p in sorted(found, key=lambda q: int(q.name.split("seed")[1])):
        if not re.fullmatch(rf"{name}_seed\d+", p.name):
            continue
        try:
            done = json.loads((p / "summary.json").read_text())["exit_reason"] == "completed"
        except (OSError, ValueError, KeyError):
            done = False
        if done:
            out.append((f"seed {p.name.split('seed')[1]}", p))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", type=Path)
    ap.add_argument("-o", "--output", type=Path, default=Path("docs/figures"))
    ap.add_argument("--t", type=float, default=610.0)
    args = ap.parse_args(argv)
    s1, s3, s4, s5 = (_runs(args.folder, n) for n in ("s1", "s3", "s4", "s5"))
    cache: dict = {}
    made = []
    jobs = [
        ("speed_profile", lambda: PN.pooled_speed_profile(s1, args.t, cache=cache)),
        ("orientation", lambda: PN.pooled_orientation(s1, args.t, cache=cache)),
        ("traction_longitudinal", lambda: PN.pooled_traction_longitudinal(s1, args.t,
                                                                          cache=cache)),
        ("traction_transverse", lambda: PN.pooled_traction_transverse(s1, args.t, cache=cache)),
        ("traction_s1_s3", lambda: PN.pooled_traction_s1_s3(s1, s3, SCALES["paper"].t_c4)),
        ("orientation_ablation", lambda: PN.pooled_orientation_ablation(s4, s5)),
        ("divisions", lambda: PN.pooled_divisions(s1, args.t, condition="S1")),
    ]
    for name, make in jobs:
        try:
            made.append(PN.write_panel(make(), args.output, name, dpi=100))
        except PN.MissingPanel as e:
            print(f"{name}: missing ({e})")
    for p in made:
        print(f"{p} ({p.stat().st_size // 1024} kB)")


if __name__ == "__main__":
    main()
