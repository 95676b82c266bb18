"""The claims report at the demo scale, five seeds (about an hour on 2 cores): every claim is
evaluated on real runs, and the two that hold at this scale hold (C2: no leader, flat front;
C6: the finger's velocities point along it), by the report's own verdict (>= 80 % of seeds).
Five seeds, not two: with two, one seed's young, lopsided finger fails C6 and the claim with
it (the twelve seeds of studies/demo_seeds.toml all pass C6; docs/VALIDATION.md).
``$EPIFINGER_VALIDATION_DIR/claims_demo`` keeps the report (else a temporary folder); a rerun
goes on where it stopped."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from epifinger.cli import main

pytestmark = pytest.mark.validate

SEEDS = 5


def test_claims_report_at_demo_scale(tmp_path):
    base = os.environ.get("EPIFINGER_VALIDATION_DIR")
    out = (Path(base) if base else tmp_path) / "claims_demo"
    args = ["claims", "--scale", "demo", "--seeds", str(SEEDS), "-o", str(out), "--quiet"]
    assert main(args) == 0
    records = {r["id"]: r for r in json.loads((out / "claims.json").read_text())}
    assert list(records) == [f"C{i}" for i in range(1, 13)] + ["I1"]
    for r in records.values():
        assert len(r["values"]) == SEEDS
        print(f"{r['id']:<4} {r['verdict']:<5} {r['pass_fraction']:.0%}")
    assert records["C2"]["verdict"] == "pass" and records["C6"]["verdict"] == "pass"
    # every S1 seed grew a finger of at least 8 l0 that stayed attached
    for v in records["C1"]["values"].values():
        assert v["fingers"] and max(f["L"] for f in v["fingers"]) >= 8.0
        assert v["detachments"] == 0
