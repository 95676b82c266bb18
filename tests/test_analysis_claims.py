"""Run-level claims quantities and the analyze/figures/movie command line on a synthetic run."""

import json

import numpy as np
import pytest

from epifinger.analysis import claims
from epifinger.analysis.cli import analyze_run
from epifinger.render.cli import add_all_parsers as add_parsers
from epifinger.render.cli import main
from epifinger.analysis.frames import open_trajectory, write_trajectory
from epifinger.analysis.synthetic import gaussian_front, lattice_sheet

X0 = 30.0


def synthetic_run(folder, n=6, demote_at=4, dt=50.0, t0=300.0):
    """A finger growing 2 l0 per frame (tip speed 2/dt) on a fixed front; leader until demote_at."""
    frames = []
    for k in range(n):
        A = 6.0 + 2.0 * k
        h = gaussian_front(15.3, [(X0, A, 3.0)])
        fr = lattice_sheet(
            60.0, 40.0, h, time=t0 + dt * k, step=1000 * k,
            leaders_at=[(X0, 15.3 + A - 0.5)] if k < demote_at else [],
            velocity=lambda p: np.c_[np.zeros(len(p)), 0.01 * p[:, 1]],
            traction=lambda p: np.c_[-0.1 * np.sign(p[:, 0] - X0), np.zeros(len(p))],
        )
        # keep the leader's cell id stable: the cells below the front do not change
        fr.divisions = np.array([[10.0, 2.0], [20.0, 14.9]]) if k else np.zeros((0, 2))
        frames.append(fr)
    folder.mkdir(parents=True, exist_ok=True)
    write_trajectory(folder / "trajectory.gsd", frames)
    return folder


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return synthetic_run(tmp_path_factory.mktemp("run"))


def test_leader_events_history_and_removal_time(run):
    with open_trajectory(run) as traj:
        ev = claims.leader_events(traj)
        # the finger's cells change ids as it grows, so promotions happen at each frame; the
        # last leader is demoted at frame 4 (t = 500) and none follows
        assert [t for t, _ in ev["demotions"]][-1] == 500.0
        assert claims.leader_demotions(traj, (490, 1000)) == 1
        assert claims.removal_time(traj) == 500.0


def test_leader_events_on_hand_made_frames(tmp_path):
    from epifinger.analysis.frames import frame_from_arrays

    p1 = np.array([[1.0, 1.0], [3.0, 1.0], [5.0, 1.0]])
    p2 = p1 + [0.5, 0.0]
    ids = [7, 8, 9]
    types = [[2, 0, 0], [0, 2, 0], [0, 2, 2], [0, 0, 0]]
    frames = [frame_from_arrays(p1, p2, 8.0, 4.0, time=t, cell_type=ty, cell_id=ids)
              for t, ty in zip((0.0, 1.0, 2.0, 3.0), types)]
    # at t = 3 cell 8 is gone (not a demotion), cell 9 is demoted
    frames[3] = frame_from_arrays(p1[[0, 2]], p2[[0, 2]], 8.0, 4.0, time=3.0,
                                  cell_type=[0, 0], cell_id=[7, 9])
    write_trajectory(tmp_path / "trajectory.gsd", frames)
    with open_trajectory(tmp_path) as traj:
        ev = claims.leader_events(traj)
        assert ev["demotions"] == [(1.0, 7), (3.0, 9)]
        assert ev["promotions"] == [(1.0, 8), (2.0, 9)]
        assert claims.leader_history(traj, 0) == {7}
        assert claims.leader_history(traj) == {7, 8, 9}
        assert claims.removal_time(traj) == 3.0


def test_division_depth_fraction(run):
    with open_trajectory(run) as traj:
        res = claims.division_depth_fraction(traj)
    # per frame: one division 13 l0 deep, one 0.2 l0 below the front
    assert res["n"] == 10
    assert res["fraction"] == pytest.approx(0.5)
    assert np.all((res["depths"] > 12) | (res["depths"] < 1))


def test_tip_speed_ratio_sees_a_growing_finger(run):
    with open_trajectory(run) as traj:
        res = claims.tip_speed_ratio(traj, 300.0, 450.0)
    assert len(res) == 1
    assert res[0]["tip_speed"] == pytest.approx(2.0 / 50.0, rel=0.15)
    assert abs(res[0]["front_speed"]) < 1e-3
    assert res[0]["ratio"] > 10


def test_ablation_orientations_follow_the_finger_cells(run):
    with open_trajectory(run) as traj:
        # the synthetic cells do not move (their ids change as the finger grows): the stored
        # velocities (window 0), not displacements
        res = claims.ablation_orientations(traj, 500.0, delays=(0.0, 50.0), window=0.0)
        moved = claims.ablation_orientations(traj, 500.0, delays=(50.0,))
    assert [r["delay"] for r in res] == [0.0, 50.0]
    assert moved[0]["f30"] != 1.0  # the default measures displacements, not the stored v
    for r in res:
        assert r["f30"] == 1.0  # velocities point up the axis
        assert np.isfinite(r["length"])  # re-detected from the leader history


def test_analyze_json_keys_and_values(run, capsys):
    # the synthetic cells keep their places (their ids move as the finger grows): the stored
    # velocities (--window 0); the default measures displacements over 10 t0 (none here)
    assert main(["analyze", str(run), "--json", "--time", "400", "--window", "0"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["time"] == 400.0
    assert {"time", "fingers", "front_std"} <= set(res)
    assert len(res["fingers"]) == 1
    f = res["fingers"][0]
    assert {"length", "width", "f30"} <= set(f)
    assert f["length"] == pytest.approx(10.0, abs=1.0)
    assert f["f30"] == 1.0
    assert f["T_in_edge"] == pytest.approx(0.1)
    # after demotion the region stays a finger ("having contained a leader")
    assert len(analyze_run(str(run))["fingers"]) == 1
    assert main(["analyze", str(run)]) == 0
    out = capsys.readouterr().out
    assert "L_f" in out and "std(h)" in out


def test_bad_input_exits_2_with_one_line(tmp_path, run, capsys):
    cases = [
        ["analyze", str(tmp_path / "missing")],
        ["analyze", str(tmp_path)],  # no trajectory
        ["analyze", str(run), "--time", "5000"],
        ["figures", str(run), "--time", "-100"],
        ["movie", str(tmp_path / "missing")],
        ["movie", str(run), "--fps", "0"],
    ]
    for argv in cases:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith(f"epifinger {argv[0]}: "), (argv, err)
    (tmp_path / "trajectory.gsd").write_text("not a gsd file")
    assert main(["analyze", str(tmp_path)]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_add_parsers_wires_the_three_commands():
    import argparse

    p = argparse.ArgumentParser()
    sub = p.add_subparsers(dest="cmd")
    add_parsers(sub)
    a = p.parse_args(["movie", "OUT", "--color", "traction", "--fps", "24", "--cable"])
    assert (a.color, a.fps, a.cable) == ("traction", 24, True) and callable(a.func)
    a = p.parse_args(["analyze", "OUT", "--time", "550", "--json"])
    assert a.time == 550.0 and a.json
    a = p.parse_args(["figures", "OUT", "--time", "610"])
    assert a.time == 610.0
    with pytest.raises(SystemExit):
        p.parse_args(["movie", "OUT", "--color", "pink"])
