"""Slow validation of the phenotype layer against the paper's claims (CLAIMS in docs/CLAIMS.md
of the analysis: C1, C2, C3 asserted; C9, C10 measured and reported).

Every experiment starts from one strip prepared by the paper's protocol (``paper`` preset), as a
user would: ``epifinger prepare paper``, then ``epifinger run sN --from strip --set
run.seed=K``.  Runs go to ``$EPIFINGER_VALIDATION_DIR`` (default: a temporary folder); a run
already completed there is reused, an interrupted one resumed, so the suite can be stopped and
started again.  ``$EPIFINGER_VALIDATE_SEEDS`` seeds per experiment (default 5;
``$EPIFINGER_VALIDATE_SEEDS_S4`` and so on for one experiment).  The measured
values are printed and written to ``phenotype_claims.json`` in that folder.

Run with ``make validate``; on 2 cores this file takes about an hour.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from epifinger.analysis.claims import (ablation_orientations, leader_demotions, leader_history,
                                       removal_time, tip_speed_ratio)
from epifinger.analysis.criteria import (C1_ASPECT, C1_DEMOTIONS_PER_FINGER, C1_LENGTH,
                                         C1_TIP_SPEED_RATIO, C2_FRONT_STD, meets_c1_size)
from epifinger.analysis.frames import open_trajectory
from epifinger.analysis.front import analyze_front
from epifinger.engine import SimulationError
from epifinger.io.config import load
from epifinger.runner import branch, prepare, resume, run

pytestmark = pytest.mark.validate

SEEDS = list(range(1, int(os.environ.get("EPIFINGER_VALIDATE_SEEDS", "5")) + 1))


def seeds(name):
    """Seeds of one experiment: ``$EPIFINGER_VALIDATE_SEEDS_S2`` etc., else SEEDS."""
    k = os.environ.get(f"EPIFINGER_VALIDATE_SEEDS_{name.upper()}")
    return list(range(1, int(k) + 1)) if k else SEEDS
RESULTS: dict = {}


@pytest.fixture(scope="module")
def vdir(tmp_path_factory):
    d = os.environ.get("EPIFINGER_VALIDATION_DIR")
    d = Path(d) if d else tmp_path_factory.mktemp("validation")
    d.mkdir(parents=True, exist_ok=True)
    yield d
    out = d / "phenotype_claims.json"  # merged: parts of this file may run in other processes
    old = json.loads(out.read_text()) if out.is_file() else {}
    old.update(json.loads(json.dumps(RESULTS, default=float)))
    out.write_text(json.dumps(old, indent=2) + "\n")


def _done(folder: Path) -> bool:
    try:
        return json.loads((folder / "summary.json").read_text())["exit_reason"] == "completed"
    except (OSError, ValueError, KeyError):
        return False


@pytest.fixture(scope="module")
def strip(vdir):
    s = vdir / "strip"
    if not (s / "strip.npz").is_file():
        if (s / "config.toml").is_file():
            resume(s, quiet=True)
        else:
            prepare(load("paper"), s, quiet=True, force=True)
    return s


def _blew_up(folder: Path) -> str | None:
    try:
        s = json.loads((folder / "summary.json").read_text())
    except (OSError, ValueError):
        return None
    return s.get("message") if s.get("exit_reason") == "blowup" else None


def _stale(folder: Path, cfg) -> bool:
    """A run folder made with another configuration (a default changed since): not reused."""
    return (folder / "config.toml").is_file() and load(folder / "config.toml") != cfg


def experiment(vdir, strip, name, seed):
    """The run folder of preset ``name`` with ``run.seed = seed`` (run, resumed or reused, if
    its configuration is today's preset); None if the run blew up (a failed seed, reported with
    its message)."""
    out = vdir / f"{name}_seed{seed}"
    cfg = load(name, [f"run.seed={seed}"])
    stale = _stale(out, cfg)
    if stale:
        print(f"\n{name} seed {seed}: {out} was made with another configuration; run again")
    elif _blew_up(out):
        return None
    if stale or not _done(out):
        try:
            if not stale and (out / "checkpoint" / "state.npz").is_file():
                resume(out, quiet=True)
            elif name in ("s4", "s5"):  # the removal at S1's end: go on from S1's run
                s1 = experiment(vdir, strip, "s1", seed)
                if s1 is None:
                    return None
                branch(s1, cfg, out, force=True, quiet=True)
            else:
                run(cfg, out, from_dir=strip, force=True, quiet=True)
        except SimulationError as e:
            print(f"\n{name} seed {seed}: blow-up: {e}")
            RESULTS.setdefault("blowups", {})[f"{name}_seed{seed}"] = str(e)
            return None
    assert _done(out), out
    return out


def fingers_at(traj, t):
    k = int(np.argmin(np.abs(traj.times - t)))
    fa = analyze_front(traj[k], leader_ids=leader_history(traj, k))
    return fa


def summary(out):
    return json.loads((out / "summary.json").read_text())


def test_C1_leader_graded_and_cable_give_a_stable_attached_finger(vdir, strip):
    rows = {}
    for seed in seeds("s1"):
        out = experiment(vdir, strip, "s1", seed)
        if out is None:
            rows[seed] = {"blowup": True, "pass": False}
            continue
        traj = open_trajectory(out)
        fa = fingers_at(traj, 610.0)
        tips = tip_speed_ratio(traj, 300.0, 610.0)
        sm = summary(out)
        fingers = [{"L": f.length, "W": f.width, "aspect": f.length / max(f.width, 1e-9),
                    "tip_speed_ratio": tips[i]["ratio"] if i < len(tips) else float("nan"),
                    "tip_speed": tips[i]["tip_speed"] if i < len(tips) else float("nan"),
                    "front_speed": tips[i]["front_speed"] if i < len(tips) else float("nan")}
                   for i, f in enumerate(fa.fingers)]
        good = [f for f in fingers if meets_c1_size(f["L"], f["aspect"])
                and f["tip_speed_ratio"] >= C1_TIP_SPEED_RATIO]
        dem = leader_demotions(traj)
        ok = (bool(good) and dem <= C1_DEMOTIONS_PER_FINGER * max(1, len(fa.fingers))
              and sm["detachments"] == 0)
        rows[seed] = {"fingers": fingers, "demotions": dem, "detachments": sm["detachments"],
                      "leaders_selected": sm["leaders_selected"], "front_std": fa.front_std,
                      "pass": ok}
        print(f"\nC1 seed {seed}: {rows[seed]}")
    frac = np.mean([r["pass"] for r in rows.values()])
    RESULTS["C1"] = {"values": rows, "pass_fraction": frac}
    assert frac >= 0.8, rows


def test_C2_no_leader_gives_a_flat_front(vdir, strip):
    rows = {}
    for seed in seeds("s2"):
        out = experiment(vdir, strip, "s2", seed)
        if out is None:
            rows[seed] = {"blowup": True, "fingers": -1, "front_std": float("nan"),
                          "pass": False}
            continue
        traj = open_trajectory(out)
        k = int(np.argmin(np.abs(traj.times - 610.0)))
        fa = analyze_front(traj[k], require_leader=False)
        big = [f for f in fa.fingers if f.length >= C1_LENGTH and f.length >= C1_ASPECT * f.width]
        rows[seed] = {"front_std": fa.front_std, "longest_bump":
                      max((f.length for f in fa.fingers), default=0.0), "fingers": len(big),
                      "pass": not big and fa.front_std <= C2_FRONT_STD}
        print(f"\nC2 seed {seed}: {rows[seed]}")
    RESULTS["C2"] = {"values": rows,
                     "pass_fraction": np.mean([r["pass"] for r in rows.values()])}
    assert all(r["fingers"] == 0 for r in rows.values()), rows
    assert np.nanmedian([r["front_std"] for r in rows.values()]) <= 3.0, rows


def test_C3_no_graded_behaviour_gives_no_finger(vdir, strip):
    full = []
    dem_full = []
    for seed in seeds("s1"):
        if not (_done(vdir / f"s1_seed{seed}") or seed <= len(seeds("s6"))):
            continue  # the S1 reference: the runs C1 made, at least as many as S6's
        out = experiment(vdir, strip, "s1", seed)
        if out is None:
            continue
        traj = open_trajectory(out)
        full.append(max((f.length for f in fingers_at(traj, 610.0).fingers), default=0.0))
        dem_full.append(leader_demotions(traj))
    L_full = float(np.median(full))
    rows = {}
    for seed in seeds("s6"):
        out = experiment(vdir, strip, "s6", seed)
        if out is None:
            rows[seed] = {"blowup": True, "L_f": float("nan"), "demotions": 0, "pass": False}
            continue
        traj = open_trajectory(out)
        fa = fingers_at(traj, 610.0)
        L = max((f.length for f in fa.fingers), default=0.0)
        dem = leader_demotions(traj)
        rows[seed] = {"L_f": L, "demotions": dem, "pass": L <= 0.3 * L_full}
        print(f"\nC3 seed {seed}: {rows[seed]} (L_f of S1: median {L_full:.1f})")
    rate_full = float(np.mean(dem_full))
    rate = float(np.mean([r["demotions"] for r in rows.values()]))
    RESULTS["C3"] = {"values": rows, "L_f_full_median": L_full, "demotions_s1_mean": rate_full,
                     "demotions_s6_mean": rate,
                     "pass_fraction": np.mean([r["pass"] for r in rows.values()])}
    print(f"\nC3 demotions per run: S6 {rate:.1f}, S1 {rate_full:.1f}")
    assert np.mean([r["pass"] for r in rows.values()]) >= 0.8, rows


@pytest.mark.parametrize("name", ["s4", "s5"])
def test_C9_C10_leader_removal_measured(vdir, strip, name):
    """Measured and reported (not asserted): length and orientation after removing the leader
    (S4, cable kept) or the leader and the cable (S5) at t_r = 610."""
    rows = {}
    for seed in seeds(name):
        out = experiment(vdir, strip, name, seed)
        if out is None:
            rows[seed] = {"blowup": True}
            continue
        traj = open_trajectory(out)
        t_r = removal_time(traj)
        assert t_r == pytest.approx(610.0, abs=1e-6), t_r
        res = ablation_orientations(traj, t_r, delays=(0.0, 50.0, 100.0, 200.0))
        per = {}
        for r in res:
            per.setdefault(r["finger"], {})[r["delay"]] = {
                "f30": r["f30"], "sideways": r["sideways"], "length": r["length"],
                "length_at_removal": r["length_at_removal"]}
        rows[seed] = per
        print(f"\n{name} seed {seed}: {per}")
    RESULTS["C9" if name == "s4" else "C10"] = {"values": rows}
    assert rows
