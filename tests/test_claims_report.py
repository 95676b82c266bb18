"""The claims report: the verdict logic on hand-made quantities, and the whole report at the
``tiny`` scale (its verdicts mean nothing there; the plumbing is what is checked)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from epifinger.analysis import ANALYSIS_VERSION
from epifinger.cli import main
from epifinger.io.checkpoint import checkpoint_path, load_state
from epifinger.io.config import load
from epifinger.report import CLAIMS
from epifinger.report.evaluate import evaluate
from epifinger.report.plan import C12_VARIANTS, SCALES, experiment_config

IDS = [f"C{i}" for i in range(1, 13)] + ["I1"]  # the claims, then the cell-size invariant
SEEDS = [11, 22]


def sizes(below=0.001, leader_min=0.9, leader_median=1.2, bulk=0.75, graded=0.72, leaders=1):
    """Cell-size readings (analysis.shape.cell_sizes) of a sheet whose cells keep their size."""
    return {"cells": 1000, "frac_below_0.1": below, "frac_below_0.3": 0.02, "bulk_median": bulk,
            "graded_median": graded, "graded_cells": 40, "graded_over_bulk": graded / bulk,
            "leaders": leaders, "leader_min": leader_min, "leader_median": leader_median,
            "leader_divisions": 0}


def main_q(L=20.0, W=8.0, tip=2.0, demotions=1, detach=0, f30=0.7, c5=True, c7=True, c8=True,
           front_std=1.0, prot=1.0, tin=0.5, T_l=None, speeds=None, cell_size=None):
    T_l = T_l or [3.0, 0.2, -0.1, -0.3, -0.4, -0.3, -0.2, -0.1, 0.0, 0.1]
    finger = {"L": L, "W": W, "aspect": L / W, "tip_speed_ratio": tip}
    if speeds is not None:  # (tip speed, baseline front speed) [l0/t0]
        finger.update(tip_speed=speeds[0], front_speed=speeds[1])
    fr = {"time": 610.0, "front_std": front_std, "protrusions_per_100": prot,
          "fingers": [finger] if L else [],
          "big_bumps": 0, "longest_bump": L}
    if L:
        fr["longest"] = {"L": L, "f30": f30, "speed_spearman": -0.9, "tip_base_speed_ratio": 3,
                         "T_l": T_l, "T_in_edge": tin, "T_in_centre": 0.1, "c5": c5, "c7": c7,
                         "c8": c8}
    return {"exit_reason": "completed", "detachments": detach, "leaders_selected": 1,
            "main": fr, "c4": json.loads(json.dumps(fr)), "demotions": demotions,
            "cell_size": cell_size or sizes()}


def abl_q(L0=20.0, L100=18.0, L200=17.0, f0=0.7, f50=0.5, f100=0.3, side=0.2):
    return {"exit_reason": "completed", "detachments": 0, "leaders_selected": 1, "t_r": 610.0,
            "fingers": {"0": {"0": {"f30": f0, "sideways": 0.1, "length": L0,
                                    "length_at_removal": L0},
                              "50": {"f30": f50, "sideways": side, "length": L100,
                                     "length_at_removal": L0},
                              "100": {"f30": f100, "sideways": side, "length": L100,
                                      "length_at_removal": L0},
                              "200": {"f30": f100, "sideways": side, "length": L200,
                                      "length_at_removal": L0}}}}


def quantities(**over):
    q = {"s1": {s: main_q() for s in SEEDS},
         "s2": {s: main_q(L=0.0) for s in SEEDS},
         "s3": {s: main_q(L=15.0, front_std=2.0, prot=3.0, tin=0.1) for s in SEEDS},
         "s4": {s: abl_q() for s in SEEDS},
         "s5": {s: abl_q(L200=5.0, f50=0.2, f100=0.1, side=0.5) for s in SEEDS},
         "s6": {s: main_q(L=4.0, demotions=5) for s in SEEDS},
         "s7": {s: dict(main_q(), divisions={"fraction": 0.8, "n": 40}) for s in SEEDS},
         "c12": {f"{k} = x": {s: main_q() for s in SEEDS} for k in C12_VARIANTS}}
    q.update(over)
    return q


def verdicts(q):
    return {r["id"]: r["verdict"] for r in evaluate(q, SEEDS, SCALES["paper"])}


def test_a_model_that_does_what_the_paper_says_passes_every_claim():
    assert verdicts(quantities()) == {c: "pass" for c in IDS}


@pytest.mark.parametrize("change, failing", [
    ({"s1": {s: main_q(detach=1) for s in SEEDS}}, "C1"),       # detached finger
    ({"s1": {s: main_q(W=15.0) for s in SEEDS}}, "C1"),         # too wide
    ({"s1": {s: main_q(tip=1.2) for s in SEEDS}}, "C1"),        # tip not faster than the front
    ({"s1": {s: main_q(tip=math.nan, speeds=(0.01, 0.008)) for s in SEEDS}}, "C1"),
    ({"s1": {s: main_q(tip=math.nan, speeds=(-0.01, -0.02)) for s in SEEDS}}, "C1"),
    ({"s2": {s: main_q(L=0.0, front_std=4.0) for s in SEEDS}}, "C2"),
    ({"s6": {s: main_q(L=12.0, demotions=5) for s in SEEDS}}, "C3"),
    ({"s6": {s: main_q(L=4.0, demotions=1) for s in SEEDS}}, "C3"),  # demotion ratio < 3
    ({"s3": {s: main_q(L=15.0, front_std=2.0, prot=3.0, tin=0.4) for s in SEEDS}}, "C4"),
    ({"s1": {s: main_q(f30=0.4) for s in SEEDS}}, "C6"),
    ({"s4": {s: abl_q(L100=10.0) for s in SEEDS}}, "C9"),
    ({"s5": {s: abl_q(L200=15.0, f50=0.2, f100=0.1, side=0.5) for s in SEEDS}}, "C10"),
    ({"s7": {s: dict(main_q(), divisions={"fraction": 0.5, "n": 40}) for s in SEEDS}}, "C11"),
    # the cell-size invariant: today's collapse (a fifth of the cells, leaders of 0.02 l0)
    ({"s1": {s: main_q(cell_size=sizes(below=0.2)) for s in SEEDS}}, "I1"),
    ({"s1": {s: main_q(cell_size=sizes(leader_min=0.02)) for s in SEEDS}}, "I1"),
    ({"s1": {s: main_q(cell_size=sizes(leader_median=0.85)) for s in SEEDS}}, "I1"),
    ({"s1": {s: main_q(cell_size=sizes(graded=0.29)) for s in SEEDS}}, "I1"),
])
def test_each_criterion_fails_when_its_measure_breaks_it(change, failing):
    v = verdicts(quantities(**change))
    assert v[failing] == "fail"
    assert v["C5"] == "pass"  # the others are left alone
    if failing != "C1":
        assert v["C1"] == "pass"


def test_the_cell_size_invariant_reads_its_limits_and_leaves_absent_groups_alone():
    rec = next(r for r in evaluate(quantities(), SEEDS, SCALES["paper"]) if r["id"] == "I1")
    v = rec["values"][str(SEEDS[0])]
    assert v["parts"] == {"collapsed": True, "leader_min": True, "leader_median": True,
                          "graded": True} and v["leader_divisions"] == 0
    # at the limits (2 %, 0.3 l0, 1 l0, 0.9x) it holds; a sheet without leaders is judged on its
    # collapsed cells alone
    edge = sizes(below=0.02, leader_min=0.3, leader_median=1.0, bulk=1.0, graded=0.9)
    none = sizes(leaders=0, leader_min=math.nan, leader_median=math.nan, graded=math.nan)
    for cs in (edge, none):
        assert verdicts(quantities(s1={s: main_q(cell_size=cs) for s in SEEDS}))["I1"] == "pass"


@pytest.mark.parametrize("speeds", [(0.035, -0.002), (0.035, 0.0), (0.035, 0.02)])
def test_a_growing_tip_over_a_baseline_that_stands_or_recedes_passes_c1(speeds):
    """The ratio is then infinite, stored as nan (JSON has no inf): C1 reads the speeds."""
    q = quantities(s1={s: main_q(tip=math.nan, speeds=speeds) for s in SEEDS})
    assert verdicts(q)["C1"] == "pass"


def test_c12_fails_when_one_variant_loses_the_finger():
    q = quantities()
    q["c12"]["graded.D = x"] = {s: main_q(L=5.0) for s in SEEDS}
    rec = next(r for r in evaluate(q, SEEDS, SCALES["paper"]) if r["id"] == "C12")
    assert rec["verdict"] == "fail" and rec["variants"]["graded.D = x"] == 0.0


def test_ablation_configs_move_the_events_to_the_scale():
    text = experiment_config("s5", SCALES["demo"])
    assert 'preset = "s5"' in text and text.count("[[events]]") == 3
    # the demo scale runs to the demo preset's end (520), where its finger has grown
    assert SCALES["demo"].t_main == SCALES["demo"].t_r == load("demo").run.until == 520.0
    assert "at = 520.0" in text and "until = 620.0" in text
    s1 = experiment_config("s1", SCALES["demo"])
    assert "until = 520.0" in s1
    assert "forbid_radius = 10.0" in text
    paper = experiment_config("s4", SCALES["paper"])
    assert "at = 610.0" in paper and "until = 810.0" in paper
    # written as often as S7, so that they go on from S1's runs, which are S7's
    assert "[output]\ninterval = 1.0" in paper


def test_s1_s4_s5_are_measured_at_s1s_cadence_and_the_rest_on_every_frame(tmp_path):
    from epifinger.report.plan import measure_intervals, sweep_specs, write_configs

    configs = write_configs(tmp_path / "configs", SCALES["paper"])
    iv = measure_intervals(configs)
    assert iv == {"s1": 5.0, "s2": None, "s3": None, "s4": 5.0, "s5": 5.0, "s6": None,
                  "s7": None}
    specs = sweep_specs(tmp_path, SCALES["paper"], 2, configs)
    assert "s7" not in specs and specs["s1"][0].base == str(configs["s7"])
    assert specs["s4"][0].branch is specs["s1"] and specs["s5"][0].branch is specs["s1"]
    # the tiny scale writes every experiment every t0: nothing to thin
    tiny = write_configs(tmp_path / "tiny", SCALES["tiny"])
    assert set(measure_intervals(tiny).values()) == {None}


def test_tiny_report_lists_all_twelve_claims_and_resumes(tmp_path, capsys):
    out = tmp_path / "rep"
    assert main(["claims", "--scale", "tiny", "--seeds", "2", "-o", str(out), "--quiet"]) == 0
    records = json.loads((out / "claims.json").read_text())
    assert [r["id"] for r in records] == IDS
    for r in records:
        assert r["criterion"] == CLAIMS[r["id"]][1]
        assert len(r["values"]) == 2 and 0.0 <= r["pass_fraction"] <= 1.0
        assert r["verdict"] in ("pass", "fail")
    page = (out / "index.html").read_text()
    for c in IDS:
        assert f'<section id="{c}">' in page
    assert "figures/c12_variants.png" in page
    seeds = set(records[0]["values"])
    assert all(set(r["values"]) == seeds for r in records)
    runs = list(out.glob("sweeps/*/runs/*/rows.json"))
    # S7 is S1's runs (written every t0): no sweep of its own
    assert len(runs) == 2 * (6 + 2 * len(C12_VARIANTS)) and not (out / "sweeps" / "s7").exists()
    spec = json.loads((out / "sweeps" / "s1" / "spec.json").read_text())
    assert Path(spec["base"]).resolve() == (out / "configs" / "s7.toml").resolve()
    # C11 is measured on S1's runs: their cached quantities hold its divisions
    c11 = next(r for r in records if r["id"] == "C11")
    caches = list(out.glob("sweeps/s1/runs/*/claims.json"))
    assert len(caches) == 2
    for p in caches:
        seed = json.loads((p.parent / "task.json").read_text())["seed"]
        dv = json.loads(p.read_text())["quantities"]["divisions"]
        assert c11["values"][str(seed)].get("n", 0) == dv["n"]
    # S4 and S5 went on from S1's run of the same seed at t_r, its end
    for abl in ("s4", "s5"):
        for ck in out.glob(f"sweeps/{abl}/runs/*/run/checkpoint"):
            _, meta = load_state(checkpoint_path(ck.parent))
            src = Path(meta["branched_from"]["run"])
            s1_runs = (out / "sweeps" / "s1" / "runs").resolve()
            assert src.name == "run" and src.parent.parent == s1_runs
            assert meta["branched_from"]["time"] == SCALES["tiny"].t_r == SCALES["tiny"].t_main
            seed = json.loads((ck.parent.parent / "task.json").read_text())["seed"]
            assert json.loads((src.parent / "task.json").read_text())["seed"] == seed
    stamps = {p: p.stat().st_mtime_ns for p in runs}
    capsys.readouterr()
    assert main(["claims", "--scale", "tiny", "--seeds", "2", "-o", str(out), "--quiet"]) == 0
    assert {p: p.stat().st_mtime_ns for p in runs} == stamps
    printed = capsys.readouterr().out
    assert "C12" in printed
    # the terminal says, next to the verdicts, that a tiny report cannot pass them
    assert printed.index("note: --scale tiny is a plumbing check") < printed.index("C1 ")
    assert not math.isnan(records[0]["pass_fraction"])
    # a run's cached measurements are reused only if the analysis that made them is today's
    cache = next(out.glob("sweeps/s1/runs/*/claims.json"))
    d = json.loads(cache.read_text())
    assert d["analysis_version"] == ANALYSIS_VERSION
    stale = dict(d, analysis_version=ANALYSIS_VERSION - 1,
                 quantities=dict(d["quantities"], detachments=99))
    cache.write_text(json.dumps(stale))
    assert main(["claims", "--scale", "tiny", "--seeds", "2", "-o", str(out), "--quiet"]) == 0
    assert json.loads(cache.read_text()) == d
    same_version = dict(stale, analysis_version=ANALYSIS_VERSION)
    cache.write_text(json.dumps(same_version))
    assert main(["claims", "--scale", "tiny", "--seeds", "2", "-o", str(out), "--quiet"]) == 0
    assert json.loads(cache.read_text())["quantities"]["detachments"] == 99  # reused as is


def test_claims_refuses_bad_input(tmp_path, capsys):
    assert main(["claims", "--seeds", "0", "-o", str(tmp_path / "r")]) == 2
    assert "--seeds 0" in capsys.readouterr().err


def _fake_records(verdict="fail"):
    return [{"id": c, "verdict": verdict, "pass_fraction": 0.0, "claim": CLAIMS[c][0]}
            for c in IDS]


def test_tiny_verdicts_come_with_a_warning_and_paper_ones_without():
    from epifinger.report.cli import verdict_lines

    tiny = verdict_lines(_fake_records(), "tiny")
    assert len(tiny) == len(IDS) + 1
    assert tiny[0].startswith("note: --scale tiny is a plumbing check")
    assert "say nothing" in tiny[0] and "--scale demo or paper" in tiny[0]
    # a plumbing check's verdicts are shown as meaningless, never as a bare pass or fail
    assert [line.split()[:3] for line in tiny[1:]] == [[c, "meaningless", "(fail)"] for c in IDS]
    passing = verdict_lines(_fake_records("pass"), "tiny")
    assert all(" meaningless (pass) " in line for line in passing[1:])
    for scale in ("demo", "paper"):
        lines = verdict_lines(_fake_records("pass"), scale)
        assert len(lines) == len(IDS) and not any("note:" in line for line in lines)


def test_claims_prints_the_warning_next_to_the_verdicts(tmp_path, capsys, monkeypatch):
    import epifinger.report.report as rep

    seen = {}

    def fake_report(out, seeds, scale, **kw):
        seen["scale"] = scale
        return _fake_records()

    monkeypatch.setattr(rep, "claims_report", fake_report)
    assert main(["claims", "--scale", "tiny", "--seeds", "1", "-o", str(tmp_path / "r")]) == 0
    out = capsys.readouterr().out.splitlines()
    assert seen["scale"] == "tiny"
    assert out[0].startswith("note: --scale tiny")
    assert out[1].startswith("C1   meaningless (fail)")


def test_claims_refuses_zero_workers_before_any_folder(tmp_path, capsys):
    assert main(["claims", "--workers", "0", "-o", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--workers 0" in err[0] and ">= 1" in err[0]
    assert not (tmp_path / "r").exists()


def test_tiny_verdicts_are_grey_in_the_html_and_real_ones_green_or_red():
    from epifinger.report.report import _html

    records = [dict(r, criterion="c", values={"seed1": {"pass": True, "x": 1.0}})
               for r in _fake_records("pass")]
    meta = {"scale": "tiny", "scale_description": "d", "warning": SCALES["tiny"].warning,
            "seeds": 1, "root_seed": 1, "version": "0", "runs": 1, "written": "now"}
    grey = _html(records, {}, meta, meaningful=False)
    assert "class='ok'" not in grey and 'class="ok"' not in grey
    assert grey.count("meaningless (pass)") >= 2 * len(IDS) and "class='warning'" in grey
    green = _html(records, {}, dict(meta, scale="demo", warning=""), meaningful=True)
    assert "class='ok'" in green and "meaningless" not in green and "class='void'" not in green


# the SI's literal intracellular law (no hard core), the reading before the core's default
CORE_SETS = ["cell.core=none", "cell.division_min_radius=0.02", "cell.division_radius=0.1",
             "run.dt=0.005"]


def test_claims_set_reaches_every_experiment_after_the_scales_keys(tmp_path):
    from epifinger.report.plan import EXPERIMENTS, write_configs

    configs = write_configs(tmp_path / "configs", SCALES["tiny"], tuple(CORE_SETS))
    for name in EXPERIMENTS:
        cfg = load(configs[name])
        assert cfg.cell.core == "none" and cfg.cell.division_min_radius == 0.02
        assert cfg.run.dt == 0.005  # the tiny scale's own run.dt = 0.01 is overridden
    assert load(write_configs(tmp_path / "plain", SCALES["tiny"])["s1"]).run.dt == 0.01
    # a key that is no parameter is refused by name, before any file is written
    from epifinger.params import ConfigError

    with pytest.raises(ConfigError, match="cell.l_kore"):
        write_configs(tmp_path / "bad", SCALES["tiny"], ("cell.l_kore=0.3",))
    assert not (tmp_path / "bad").exists()
    # a key that acts in no experiment (the paper's strip grows by proliferation) is refused
    with pytest.raises(ConfigError, match="prepare.density=0.8: it has no effect.*every"):
        write_configs(tmp_path / "idle", SCALES["paper"], ("prepare.density=0.8",))
    assert not (tmp_path / "idle").exists()


def test_claims_set_is_kept_with_the_report_and_another_set_refused(tmp_path, capsys,
                                                                     monkeypatch):
    from epifinger.report import report as R
    from epifinger.report.cli import rerun_command

    class Stop(Exception):
        pass

    def stop(*a, **k):
        raise Stop

    monkeypatch.setattr(R, "_prepare_strip", stop)  # only the folder's set-up is checked here
    out = tmp_path / "rep"
    with pytest.raises(Stop):
        R.claims_report(out, seeds=1, scale="tiny", quiet=True, sets=CORE_SETS)
    assert json.loads((out / "report.json").read_text())["sets"] == CORE_SETS
    assert "core = \"none\"" in (out / "configs" / "s5.toml").read_text()
    # the same keys go on; others (or none) are refused with one line naming what it holds
    with pytest.raises(Stop):
        R.claims_report(out, seeds=1, scale="tiny", quiet=True, sets=CORE_SETS)
    capsys.readouterr()
    assert main(["claims", "--scale", "tiny", "--seeds", "1", "-o", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "--set cell.core=none" in err and len(err.strip().splitlines()) == 1
    # a bad key on the command line: one line, and no folder
    assert main(["claims", "--scale", "tiny", "-o", str(tmp_path / "r2"),
                 "--set", "cell.l_kore=0.3"]) == 2
    assert "cell.l_kore" in capsys.readouterr().err and not (tmp_path / "r2").exists()
    # the command that goes on keeps the keys, and the page names them
    import argparse

    args = argparse.Namespace(output=out, scale="tiny", seeds=1, workers=None, scheduler=None,
                              in_process=False, quiet=True, set=CORE_SETS[:1])
    assert rerun_command(args).endswith("--quiet --set cell.core=none")
    assert "<code>cell.core=none</code>" in R._sets_html({"sets": CORE_SETS})
    assert R._sets_html({"sets": []}) == ""
