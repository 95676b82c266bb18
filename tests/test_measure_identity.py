"""One run's finger numbers are the same whoever measures them.

``epifinger analyze --json``, the figures' CSV, the claims report's per-run quantities
(``claims.json``) and a sweep's results table all read one frame's numbers from
:class:`epifinger.analysis.measure.FrameMeasures`.  The run is synthetic (a lattice sheet with a
finger, moving between frames with its cells' ids kept, as in test_report_panels.py) and chosen
so that a consumer measuring differently shows: its stored velocities are noise (the windowed
ones a ramp along the finger), so another window changes f30; its leader is gone in the frame
measured, so a consumer without the run's leader history finds no finger.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from epifinger.analysis.cli import analyze_run
from epifinger.analysis.frames import open_trajectory, write_trajectory
from epifinger.analysis.front import analyze_front
from epifinger.analysis.measure import QUANTITIES, FrameMeasures
from epifinger.analysis.synthetic import gaussian_front, lattice_sheet
from epifinger.cli import main
from epifinger.report.evaluate import run_quantities
from epifinger.report.plan import Scale
from epifinger.sweep import parse_spec
from epifinger.sweep.driver import write_results
from epifinger.sweep.worker import run_task

X0, Y0, A, T = 20.0, 15.3, 10.0, 610.0
SCALE = Scale("test", "a synthetic run", (), t_main=T, t_c4=T, t_r=T + 5.0, delays=(5.0,),
              tip_window=(600.0, T), forbid_radius=4.0)
METRICS = ["n_fingers", "finger_length", "finger_width", "finger_aspect", "f30",
           "speed_spearman", "tip_base_speed_ratio", "T_in_edge", "baseline", "front_std",
           "bumps", "longest_bump", "leader_demotions"]


def _run(folder):
    """Frames at t = 600, 605, 610: cells moving at v = (0, 0.02 (y - Y0)) above the sheet's
    level, stored velocities noise; the finger's leader is a regular cell at t = 610."""
    h = gaussian_front(Y0, [(X0, A, 3.0)])
    base = lattice_sheet(40.0, 34.0, h, leaders_at=[(X0, Y0 + A - 0.5)],
                         traction=lambda p: np.c_[-0.1 * np.sign(p[:, 0] - X0),
                                                  np.full(len(p), -0.05)])
    v = np.c_[np.zeros(len(base.pos)), 0.02 * np.maximum(base.pos[:, 1] - Y0, 0.0)]
    rng = np.random.default_rng(5)
    frames = [dataclasses.replace(
        base, time=t, step=100 * k, pos=base.pos + v * (t - T),
        typeid=base.typeid if t < T else np.zeros_like(base.typeid),
        vel=rng.normal(0.0, 1.0, base.vel.shape)) for k, t in enumerate((600.0, 605.0, T))]
    folder.mkdir(parents=True)
    write_trajectory(folder / "trajectory.gsd", frames)
    # a D_max of its own: every consumer must read it (the Voronoi picture, so the front)
    (folder / "config.toml").write_text("[analysis]\nD_max = 0.6\n")
    (folder / "summary.json").write_text(json.dumps(
        {"exit_reason": "completed", "detachments": 0, "leaders_selected": 1}))
    return folder


def _csv(path) -> list[dict]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _g(x, digits):  # a number as a table prints it to `digits` significant digits
    return float(f"{x:.{digits}g}")


@pytest.fixture(scope="module")
def measured(tmp_path_factory):
    root = tmp_path_factory.mktemp("identity")
    run = _run(root / "task" / "run")  # a claims task's folder: claims.json goes next to run/
    out = {"analyze": analyze_run(str(run), T)}

    assert main(["figures", str(run), "--time", f"{T:g}"]) == 0
    fig = run / "figures"
    out["figures"] = {name: _csv(fig / f"{name}_t{T:g}.csv")
                      for name in ("front", "orientation", "traction_longitudinal")}

    run_quantities(run, "s1", SCALE)  # measures and writes RUN/../claims.json
    out["claims"] = json.loads((run.parent / "claims.json").read_text())["quantities"]

    # a sweep of one task whose run is finished: the worker measures it, the driver tabulates
    spec = parse_spec({"base": "demo", "until": T, "replicates": 1, "root_seed": 1,
                       "metrics": METRICS, "times": [T], "points": [{"leader.m_max": 3.5}]})
    sweep = root / "sweep"
    (task,) = spec.tasks(sweep)
    shutil.copytree(run, Path(task.folder) / "run", ignore=shutil.ignore_patterns("figures"))
    run_task(task)
    write_results(spec, [task], sweep)
    out["sweep"] = pd.read_csv(sweep / "results.csv").iloc[0]
    out["run"] = run
    return out


def test_the_run_has_a_finger_only_with_the_leader_history_and_the_window_matters(measured):
    with open_trajectory(measured["run"]) as traj:
        k = traj.index_at(T)
        m = FrameMeasures(traj, k)
        assert m.d_max == 0.6  # the run's own D_max
        assert len(m.front.fingers) == 1 and m.frame.leader_cells.size == 0
        # and it matters: the front with Table S1's D_max is another
        other = FrameMeasures(traj, k, d_max=0.75)
        assert other.longest_metrics["width"] != m.longest_metrics["width"]
        # without the history there is no finger; with the stored velocities another f30
        assert analyze_front(m.frame).fingers == []
        stored = FrameMeasures(traj, k, window=0.0)
        assert abs(stored.longest_metrics["f30"] - m.longest_metrics["f30"]) > 0.1
        assert m.longest_metrics["f30"] > 0.9  # the ramp points along the finger
    assert {"front", "bumps", "finger_metrics", "longest_metrics"} <= set(QUANTITIES)


def test_analyze_figures_claims_and_sweep_give_the_same_finger(measured):
    an, figs, cl, sw = (measured[k] for k in ("analyze", "figures", "claims", "sweep"))
    main_q = cl["main"]
    (fa,) = an["fingers"]
    (fc,) = main_q["fingers"]
    lg = main_q["longest"]
    orient = figs["orientation"]

    # how many fingers
    assert len(an["fingers"]) == len(main_q["fingers"]) == sw["n_fingers"] == \
        len({r["finger"] for r in orient}) == 1

    # the numbers the claims store are the sweep's, bit for bit
    assert fc["L"] == lg["L"] == sw["finger_length"]
    assert fc["W"] == sw["finger_width"] and fc["aspect"] == sw["finger_aspect"]
    for key in ("f30", "speed_spearman", "tip_base_speed_ratio", "T_in_edge"):
        assert lg[key] == sw[key], key
    assert main_q["big_bumps"] == sw["bumps"] and main_q["longest_bump"] == sw["longest_bump"]
    assert main_q["front_std"] == sw["front_std"]
    assert cl["demotions"] == sw["leader_demotions"] == 1

    # analyze --json prints them rounded: lengths to 0.001 l0, the rest to 4 digits
    assert fa["length"] == round(lg["L"], 3) and fa["width"] == round(fc["W"], 3)
    for key in ("aspect", "f30", "speed_spearman", "tip_base_speed_ratio", "T_in_edge"):
        want = fc["aspect"] if key == "aspect" else lg[key]
        assert fa[key] == _g(want, 4), key
    assert an["baseline"] == round(sw["baseline"], 3)
    assert an["front_std"] == round(main_q["front_std"], 3)

    # the figures' CSV writes 6 significant digits: f30 per finger, the baseline, T_l(d)
    assert {float(r["f30"]) for r in orient} == {_g(lg["f30"], 6)}
    assert {float(r["baseline"]) for r in figs["front"]} == {_g(sw["baseline"], 6)}
    tl = [float(r["T_l"]) if r["T_l"] else math.nan for r in figs["traction_longitudinal"]]
    np.testing.assert_array_equal(tl, [_g(x, 6) if math.isfinite(x) else math.nan
                                       for x in lg["T_l"]])
