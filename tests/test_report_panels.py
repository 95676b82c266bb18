"""The claims report's pooled panels (report/panels.py) on synthetic run folders.

The synthetic runs move a lattice sheet with a finger between frames, keeping each cell's id, so
the velocities measured over the window (cell displacements over 10 t0) are known: a ramp
v = (0, c (y - 15.3)) above the sheet's level, zero below.  The stored, instantaneous
velocities are noise, so a panel that used them would be seen.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from epifinger.analysis.frames import open_trajectory, write_trajectory
from epifinger.analysis.front import analyze_front
from epifinger.analysis.profiles import binned_profile, finger_coordinates, speed_profile
from epifinger.analysis.synthetic import gaussian_front, lattice_sheet
from epifinger.analysis.window import windowed_frame
from epifinger.report import panels as P
from epifinger.report.plan import Scale

X0, Y0, A = 20.0, 15.3, 10.0
T_REF = 610.0
SCALE = Scale("test", "synthetic runs", (), t_main=610.0, t_c4=610.0, t_r=615.0,
              delays=(5.0, 10.0, 15.0), tip_window=(600.0, 610.0), forbid_radius=4.0)


def ramp(c, sideways=False):
    def v(p):
        s = c * np.maximum(p[:, 1] - Y0, 0.0)
        z = np.zeros(len(p))
        return np.c_[s, z] if sideways else np.c_[z, s]
    return v


def moving_run(folder, c=0.01, *, finger=True, times=(600.0, 605.0, 610.0), leader_until=None,
               sideways=False, divisions=False):
    """A run whose cells move at ``ramp(c)`` (positions exact at T_REF; ids kept)."""
    h = gaussian_front(Y0, [(X0, A, 3.0)] if finger else [])
    base = lattice_sheet(40.0, 34.0, h, leaders_at=[(X0, Y0 + A - 0.5)] if finger else [],
                         traction=lambda p: np.c_[-0.1 * np.sign(p[:, 0] - X0),
                                                  np.full(len(p), -0.05)])
    v = ramp(c, sideways)(base.pos)
    rng = np.random.default_rng(3)
    frames = []
    for k, t in enumerate(times):
        typeid = base.typeid
        if leader_until is not None and t > leader_until:
            typeid = np.zeros_like(base.typeid)  # the leader removed
        frames.append(dataclasses.replace(
            base, time=float(t), step=100 * k, pos=base.pos + v * (t - T_REF), typeid=typeid,
            vel=rng.normal(0.0, 1.0, base.vel.shape),  # the stored velocities: noise only
            divisions=(np.array([[10.0, 2.0], [30.0, 14.0]]) if divisions and k
                       else np.zeros((0, 2)))))
    folder.mkdir(parents=True, exist_ok=True)
    write_trajectory(folder / "trajectory.gsd", frames)
    return folder


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("runs")
    abl = dict(times=tuple(np.arange(600.0, 630.1, 5.0)), leader_until=610.0)
    return {
        "s1": [("seed 1", moving_run(d / "a", 0.01)), ("seed 2", moving_run(d / "b", 0.03))],
        "s3": [("seed 1", moving_run(d / "c", 0.02))],
        "s4": [("seed 1", moving_run(d / "s4", 0.01, **abl))],
        "s5": [("seed 1", moving_run(d / "s5", 0.01, sideways=True, **abl))],
        "s7": [("seed 1", moving_run(d / "d1", divisions=True)),
               ("seed 2", moving_run(d / "d2", divisions=True))],
        "flat": [("seed 9", moving_run(d / "flat", finger=False))],
    }


def _median_line(ax):
    (line,) = [ln for ln in ax.get_lines() if ln.get_label().startswith("median of")]
    return line.get_xdata(), line.get_ydata()


def _own_profile(run, c):
    """The run's speed profile from the analysis layer, and the imposed ramp on its bins."""
    with open_trajectory(run) as traj:
        k = traj.index_at(T_REF)
        fr = windowed_frame(traj, k)
        fa = analyze_front(fr)  # (the leader is there at T_REF)
        (f,) = fa.fingers
        prof = speed_profile(fr, f, fa.vimg)
        fc = finger_coordinates(fr, f, fa.vimg)
        y = fr.pos[fc["elements"], 1]
        imposed = binned_profile(fc["d"], c * np.maximum(y - Y0, 0.0), 10, 0.0, 1.0)
    return prof, imposed


def test_pooled_speed_profile_is_the_median_of_the_runs(runs):
    import matplotlib.pyplot as plt

    (_, a), (_, b) = runs["s1"]
    pa, ia = _own_profile(a, 0.01)
    pb, ib = _own_profile(b, 0.03)
    # the windowed velocities are the imposed ramps (not the stored noise): speed grows to the tip
    np.testing.assert_allclose(pa.mean, ia.mean, atol=1e-5)
    np.testing.assert_allclose(pb.mean, ib.mean, atol=1e-5)
    assert np.all(np.diff(pa.mean) < 0)
    fig = P.pooled_speed_profile(runs["s1"], T_REF)
    ax = fig.axes[0]
    x, y = _median_line(ax)
    np.testing.assert_allclose(x, pa.centres)
    # the median of two profiles is their mean: here the ramp of c = 0.02
    np.testing.assert_allclose(y, 0.5 * (pa.mean + pb.mean), atol=1e-6)
    np.testing.assert_allclose(y, 2.0 * pa.mean, atol=1e-5)
    title = ax.get_title()
    assert "t = 610 t0" in title and "2 runs, 2 fingers" in title and "Fig 2D" in title
    leg = ax.get_legend()
    assert leg.get_title().get_text() == ("median and interquartile range over 2 fingers of "
                                          "2 seeds")
    assert "interquartile range over the 2 fingers of 2 seeds" in [
        t.get_text() for t in leg.get_texts()]
    assert "[l0/t0]" in ax.get_ylabel() and "10 t0" in ax.get_ylabel()
    assert "[-]" in ax.get_xlabel()
    plt.close(fig)


def test_pooled_orientation_of_the_ablation_runs_follows_the_cells(runs):
    import matplotlib.pyplot as plt

    fig = P.pooled_orientation_ablation(runs["s4"], runs["s5"], (5.0, 10.0))
    titles = [ax.get_title() for ax in fig.axes[:4]]
    # S4 moves up its old axis (f30 = 1), S5 sideways (f30 = 0); t_r = 615 from the file
    assert "t_r + 5 t0 (t = 620 t0)" in titles[0] and titles[0].endswith("median f30 = 1")
    assert "t_r + 10 t0 (t = 625 t0)" in titles[1]
    assert titles[2].startswith("S5") and titles[2].endswith("median f30 = 0")
    assert "t_r = 615 t0" in fig.get_suptitle()
    plt.close(fig)


def test_claim_panels_write_the_files_and_the_page_shows_them(runs, tmp_path):
    from epifinger.report.report import _html

    report = tmp_path / "report"
    got = P.claim_panels(report, SCALE, {k: v for k, v in runs.items() if k != "flat"})
    assert set(got) == set(P.PANELS)
    for cid, entries in got.items():
        for e in entries:
            assert isinstance(e, str), (cid, e)
            assert (report / e).is_file() and e.startswith("figures/pooled_")
    assert got["C9"] == got["C10"] == ["figures/pooled_orientation_ablation.png"]
    assert got["C5"] == ["figures/pooled_speed_profile.png"]
    records = [{"id": c, "claim": "a claim", "criterion": "a criterion", "values": {},
                "pass_fraction": 1.0, "verdict": "pass"} for c in P.PANELS]
    meta = {"scale": "test", "scale_description": "synthetic", "seeds": 2, "root_seed": 1,
            "version": "0", "runs": 8, "written": "now"}
    page = _html(records, got, meta)
    assert "<img src='figures/pooled_speed_profile.png'" in page
    assert "all seeds pooled: pooled_divisions.png" in page


def test_a_run_without_a_finger_is_reported_missing(runs, tmp_path):
    from epifinger.report.report import _html

    with pytest.raises(P.MissingPanel, match="no finger"):
        P.pooled_speed_profile(runs["flat"], T_REF)
    got = P.claim_panels(tmp_path, SCALE, {"s1": runs["flat"]})
    for cid in ("C4", "C5", "C6", "C7", "C8"):
        (e,) = got[cid]
        assert isinstance(e, dict) and "no finger" in e["why"] and "seed 9" in e["why"]
    assert "no completed run" in got["C9"][0]["why"]
    assert got["C11"][0]["missing"] == "pooled_divisions"
    assert not (tmp_path / "figures" / "pooled_speed_profile.png").exists()
    records = [{"id": "C5", "claim": "c", "criterion": "k", "values": {}, "pass_fraction": 0.0,
                "verdict": "fail"}]
    meta = {"scale": "test", "scale_description": "synthetic", "seeds": 1, "root_seed": 1,
            "version": "0", "runs": 1, "written": "now"}
    page = _html(records, got, meta)
    assert "pooled_speed_profile.png</b> missing: no finger" in page


def test_the_report_shows_the_pooled_panel_before_the_first_seed(runs, tmp_path):
    from epifinger.report.report import _figures

    first = {"s1": runs["s1"][0][1]}
    out = _figures(tmp_path, SCALE, first, {"m_max = 1": 1.0}, {"s1": runs["s1"]})
    assert out["C5"][0] == "figures/pooled_speed_profile.png"
    assert any(f.endswith("speed_profile_t610.png") for f in out["C5"][1:])
    assert out["C6"][0] == "figures/pooled_orientation.png"
    assert isinstance(out["C11"][0], dict)  # no S7 run: missing, not an exception
