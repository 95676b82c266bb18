"""The public Python API (``epifinger.prepare/run/resume/open/analyze``), the pandas tables of
frames and trajectories, and the release metadata (version, CHANGELOG, CITATION, LICENSE).

The tables are checked on synthetic trajectories with known values (``write_trajectory``);
the API on a short real engine run (a 20 x 30 box, about two seconds).
"""

import re
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

import epifinger
from epifinger.analysis import cli as analysis_cli
from epifinger.analysis.front import analyze_front
from epifinger.analysis.frames import Trajectory, frame_from_arrays, write_trajectory
from epifinger.analysis.series import SERIES_COLUMNS
from epifinger.analysis.synthetic import gaussian_front, lattice_sheet
from epifinger.io.checkpoint import checkpoint_path, load_state
from epifinger.io.config import load
from epifinger.params import ConfigError
from epifinger.runner import run as runner_run

from helpers import REGULAR_ONLY

ROOT = Path(__file__).resolve().parents[1]
SMALL = ["box.width=20.0", "box.height=30.0", "box.strip_height=8.0", "prepare.relax_time=2.0",
         "output.interval=1.0", "output.checkpoint_interval=1.0", *REGULAR_ONLY]


# ---------------------------------------------------------------------------- import
def test_import_is_light_and_exports_the_api():
    code = ("import sys, epifinger; "
            "print(sorted(m for m in ('epifinger.runner', 'epifinger.engine', "
            "'epifinger.step.order', 'epifinger.step.forces', 'epifinger.analysis', 'pandas', "
            "'gsd') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"
    for name in ("prepare", "run", "resume", "open", "analyze"):
        f = getattr(epifinger, name)
        assert callable(f) and name in epifinger.__all__
        doc = f.__doc__ or ""
        assert "Parameters\n    ----------" in doc and "Returns\n    -------" in doc, name


# ---------------------------------------------------------------------------- the engine
@pytest.fixture(scope="module")
def api_runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("api")
    prep = epifinger.prepare("demo", base / "strip", overrides=SMALL, quiet=True, threads=1)
    assert prep.exit_reason == "completed"
    half = epifinger.run("demo", base / "run", from_dir=base / "strip", until=3.0,
                         overrides=SMALL, quiet=True, threads=1)
    assert half.exit_reason == "completed"
    full = epifinger.resume(base / "run", until=6.0, quiet=True, threads=1)
    assert full.exit_reason == "completed" and full.steps == 6.0 / 0.0025
    # the same run in one go through the runner, as the CLI does it
    ref = runner_run(load("demo", SMALL + ["run.until=6.0"]), base / "ref",
                     from_dir=base / "strip", quiet=True, threads=1)
    assert ref.exit_reason == "completed"
    return base


def test_prepare_run_resume_equal_the_runner(api_runs):
    a, _ = load_state(checkpoint_path(api_runs / "run"))
    b, _ = load_state(checkpoint_path(api_runs / "ref"))
    for k, v in a.to_arrays().items():
        np.testing.assert_array_equal(v, b.to_arrays()[k], err_msg=k)
    cfg = load(api_runs / "run" / "config.toml")
    assert cfg.run.until == 6.0 and cfg.box.width == 20.0 and not cfg.leader.enabled


def test_open_and_analyze(api_runs):
    with epifinger.open(api_runs / "run") as traj:
        assert isinstance(traj, Trajectory)
        assert list(traj.times) == [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
        last = traj[-1]
    res = epifinger.analyze(api_runs / "run")
    assert res == analysis_cli.analyze_run(str(api_runs / "run"))
    assert res["time"] == 6.0 and res["n_cells"] == last.n_cells
    assert epifinger.analyze(api_runs / "run", time=2.0)["time"] == 2.0
    with pytest.raises(ValueError, match="outside the run"):
        epifinger.analyze(api_runs / "run", time=50.0)
    with pytest.raises(FileNotFoundError):
        epifinger.analyze(api_runs / "nothing")
    with pytest.raises(FileNotFoundError):
        epifinger.open(api_runs / "nothing")


def test_series_of_a_real_run_matches_analyze(api_runs):
    with epifinger.open(api_runs / "run") as traj:
        s = traj.series(frames=[0, -1])
    assert list(s.index) == [0, 6]
    for k, t in zip(s.index, s.time):
        a = epifinger.analyze(api_runs / "run", time=t)
        assert s.loc[k, "front_std"] == pytest.approx(a["front_std"], abs=0.005)
        assert s.loc[k, "baseline"] == pytest.approx(a["baseline"], abs=0.005)
        assert s.loc[k, "detached_cells"] == a["detached"]["cells"]
        assert s.loc[k, "n_fingers"] == len(a["fingers"]) == 0


def test_bad_input_is_a_config_error(tmp_path, api_runs):
    with pytest.raises(ConfigError, match="run.nokey"):
        epifinger.run("demo", tmp_path / "x", overrides=["run.nokey=1"])
    with pytest.raises(ConfigError, match="exists"):
        epifinger.prepare("demo", api_runs / "strip", overrides=SMALL)
    with pytest.raises(ConfigError, match="complete"):
        epifinger.resume(api_runs / "run")
    assert not (tmp_path / "x").exists()


def test_load_config_accepts_presets_files_and_configs(tmp_path):
    cfg = epifinger.load_config("demo", "run.seed=3", until=12.0, protocol="proliferate")
    assert (cfg.run.seed, cfg.run.until, cfg.prepare.protocol) == (3, 12.0, "proliferate")
    again = epifinger.load_config(cfg, ["run.seed=4"])
    assert (again.run.seed, again.run.until) == (4, 12.0)
    p = tmp_path / "c.toml"
    p.write_text('preset = "demo"\n[run]\nseed = 9\n')
    assert epifinger.load_config(p).run.seed == 9
    with pytest.raises(ConfigError, match="allowed keys"):
        epifinger.load_config(cfg, ["run.nokey=1"])
    with pytest.raises(ConfigError, match="nosuch"):
        epifinger.load_config(cfg, ["nosuch.key=1"])


# ---------------------------------------------------------------------------- tables
def _frame(time, step, order=None):
    """Three cells with distinct values; ``order`` permutes their rows (tags stay)."""
    p1 = np.array([[1.0, 1.0], [5.0, 2.0], [9.0, 3.0]]) + 0.1 * time
    p2 = p1 + np.array([[0.6, 0.0], [0.0, 0.8], [0.3, 0.4]])
    n = 6
    vel = np.arange(2 * n, dtype=float).reshape(n, 2) / 10 + time
    tra = -np.arange(2 * n, dtype=float).reshape(n, 2) / 5
    g = np.array([0.0, 0.0, 0.2, 0.4, 1.0, 0.5])
    ctype = np.array([0, 1, 2])
    tags = np.array([10, 11, 12])
    if order is not None:
        o = np.asarray(order)
        el = np.ravel(np.c_[2 * o, 2 * o + 1])
        p1, p2, ctype, tags = p1[o], p2[o], ctype[o], tags[o]
        vel, tra, g = vel[el], tra[el], g[el]
    fr = frame_from_arrays(p1, p2, 12.0, 8.0, time=time, step=step, vel=vel, traction=tra,
                           cell_type=ctype, g=g, cell_id=tags)
    fr.motile[:] = np.repeat(ctype == 2, 2)
    fr.front_element[:] = fr.motile & np.tile([True, False], 3)
    return fr


def test_frame_to_dataframe_per_element():
    fr = _frame(2.0, 40)
    df = fr.to_dataframe("element")
    assert list(df.columns) == ["time", "step", "element", "cell", "tag", "parent", "type",
                                "typeid", "x", "y", "vx", "vy", "Tx", "Ty", "g",
                                "front_element", "motile"]
    assert len(df) == 6
    np.testing.assert_array_equal(df[["x", "y"]].to_numpy(), fr.pos)
    np.testing.assert_array_equal(df[["vx", "vy"]].to_numpy(), fr.vel)
    np.testing.assert_array_equal(df[["Tx", "Ty"]].to_numpy(), fr.traction)
    np.testing.assert_array_equal(df.g.to_numpy(), fr.g)
    assert df.tag.tolist() == [10, 10, 11, 11, 12, 12]
    assert df.cell.tolist() == [0, 0, 1, 1, 2, 2]
    assert df.type.tolist() == ["regular"] * 2 + ["boundary"] * 2 + ["leader"] * 2
    assert df.motile.tolist() == [False] * 4 + [True] * 2
    assert df.front_element.tolist() == [False] * 4 + [True, False]
    assert fr.front is fr.front_element  # the old name of the flag still reads it
    assert (df.parent == -1).all()  # frame_from_arrays without parents: none
    assert (df.time == 2.0).all() and (df.step == 40).all()


def test_frame_to_dataframe_per_cell():
    fr = _frame(0.0, 0)
    df = fr.to_dataframe("cell")
    assert list(df.columns) == ["time", "step", "cell", "tag", "parent", "type", "typeid", "x",
                                "y", "vx", "vy", "Tx", "Ty", "g", "motile", "length",
                                "orientation", "nematic_angle"]
    assert df.tag.tolist() == [10, 11, 12]
    assert df.type.tolist() == ["regular", "boundary", "leader"]
    np.testing.assert_allclose(df[["x", "y"]].to_numpy(), 0.5 * (fr.pos[0::2] + fr.pos[1::2]))
    np.testing.assert_allclose(df[["vx", "vy"]].to_numpy(), 0.5 * (fr.vel[0::2] + fr.vel[1::2]))
    np.testing.assert_allclose(df[["Tx", "Ty"]].to_numpy(), fr.traction[0::2] + fr.traction[1::2])
    np.testing.assert_allclose(df.g.to_numpy(), [0.0, 0.3, 0.75])
    np.testing.assert_allclose(df.length.to_numpy(), [0.6, 0.8, 0.5])
    with pytest.raises(ValueError, match="per="):
        fr.to_dataframe("particle")


def test_trajectory_table_and_follow_by_tag(tmp_path):
    frames = [_frame(0.0, 0), _frame(1.0, 10, order=[2, 0, 1]), _frame(2.0, 20, order=[1, 2, 0])]
    frames[2].typeid[:] = 0  # the leader (tag 12) is regular again in the last frame
    path = write_trajectory(tmp_path / "t.gsd", frames)
    with epifinger.open(path) as traj:
        df = traj.to_dataframe()
        assert df.shape[0] == 9 and df.columns[0] == "frame"
        assert df.frame.tolist() == [0] * 3 + [1] * 3 + [2] * 3
        assert df[df.frame == 1].tag.tolist() == [12, 10, 11]
        assert len(traj.to_dataframe("element", every=2)) == 12
        tr = traj.follow(12)
        assert tr.frame.tolist() == [0, 1, 2] and tr.cell.tolist() == [2, 0, 1]
        # the cell's own values in every frame, whatever its row
        ref = [frames[0].to_dataframe("cell").iloc[2], frames[1].to_dataframe("cell").iloc[0],
               frames[2].to_dataframe("cell").iloc[1]]
        for (_, row), r in zip(tr.iterrows(), ref):
            assert (row.x, row.y, row.vx, row.Ty, row.g) == pytest.approx(
                (r.x, r.y, r.vx, r.Ty, r.g), abs=1e-5)
        assert tr.type.tolist() == ["leader", "leader", "regular"]
        assert tr.x.diff().iloc[1:].to_numpy() == pytest.approx([0.1, 0.1], abs=1e-5)
        el = traj.follow(11, "element", frames=[1, 2])
        assert el.element.tolist() == [4, 5, 0, 1] and (el.tag == 11).all()
        with pytest.raises(KeyError, match="99"):
            traj.follow(99)


def _family_frames():
    """Cells 10 and 11; 10 divides (daughter 12), then 12 (13) and 11 (15), then 10 again (14)."""
    tags = [[10, 11], [10, 11, 12], [10, 11, 12, 13, 15], [10, 11, 12, 13, 15, 14]]
    parents = {10: -1, 11: -1, 12: 10, 13: 12, 15: 11, 14: 10}
    births = [[], [(10, 12)], [(12, 13), (11, 15)], [(10, 14)]]
    frames = []
    for k, (tg, bs) in enumerate(zip(tags, births)):
        c = len(tg)
        p1 = np.c_[2.0 + 2.0 * np.arange(c), np.full(c, 3.0 + k)]
        fr = frame_from_arrays(p1, p1 + [0.5, 0.0], 20.0, 10.0, time=float(k), step=10 * k,
                               cell_id=tg[::-1], parent=[parents[t] for t in tg[::-1]],
                               divisions=np.full((len(bs), 2), 5.0))
        fr.division_mother[:] = [m for m, _ in bs]
        fr.division_daughter[:] = [d for _, d in bs]
        frames.append(fr)
    return frames


def test_a_views_frame_lists_every_division_since_the_views_previous_frame(tmp_path):
    path = write_trajectory(tmp_path / "fam.gsd", _family_frames())  # times 0, 1, 2, 3
    with Trajectory(path, interval=2.0) as view, Trajectory(path) as whole:
        assert view.times.tolist() == [0.0, 2.0]
        # the view's frame at t = 2: the divisions of file frames 1 and 2, in time order
        assert view[1].division_mother.tolist() == [10, 12, 11]
        assert view[1].division_daughter.tolist() == [12, 13, 15]
        assert view[1].divisions.shape == (3, 2)
        assert view[0].division_mother.tolist() == []
        # the whole file's frames are untouched: each lists its own
        assert whole[2].division_mother.tolist() == [12, 11]


def test_lineage_parent_column_and_follow_through_divisions(tmp_path):
    path = write_trajectory(tmp_path / "fam.gsd", _family_frames())
    with epifinger.open(path) as traj:
        assert traj[2].division_mother.tolist() == [12, 11]
        assert traj[2].division_daughter.tolist() == [13, 15]
        df = traj.to_dataframe()
        assert dict(zip(df.tag, df.parent)) == {10: -1, 11: -1, 12: 10, 13: 12, 15: 11, 14: 10}
        assert (traj.to_dataframe("element").groupby("tag").parent.nunique() == 1).all()
        tree = traj.lineage().set_index("tag")
        assert tree.loc[[10, 12, 13, 14], "first_frame"].tolist() == [0, 1, 2, 3]
        assert tree.loc[[10, 11, 12, 13], "n_daughters"].tolist() == [2, 1, 1, 0]
        assert tree.loc[[10, 11, 12, 13], "daughters"].tolist() == [(12, 14), (15,), (13,), ()]
        assert tree.born.tolist() == [False, False, True, True, True, True]
        assert tree.first_time.loc[14] == 3.0

        # the cell alone: its tag goes on through its divisions, and each row says so
        tr = traj.follow(10)
        assert tr.frame.tolist() == [0, 1, 2, 3] and (tr.tag == 10).all()
        assert tr.divided.tolist() == [False, True, False, True] and not tr.born.any()
        assert tr.daughters.tolist() == [(), (12,), (), (14,)]
        assert "generation" not in tr
        assert traj.follow(10, every=2).daughters.tolist() == [(), (12,)]  # born in (0, 2]
        assert traj.follow(10, every=2).divided.tolist() == [False, True]
        assert traj.follow(10, frames=[3]).daughters.tolist() == [(14,)]
        assert traj.follow(10, frames=[0, 3]).daughters.tolist() == [(), (12, 14)]
        assert traj.follow(12).born.tolist() == [True, False, False]

        # the line through the cell: itself and every descendant, not its sister's branch
        tr = traj.follow(10, lineage=True)
        assert [tuple(g.tag) for _, g in tr.groupby("frame")] == [
            (10,), (10, 12), (10, 12, 13), (10, 12, 14, 13)]
        assert dict(zip(tr.tag, tr.generation)) == {10: 0, 12: 1, 14: 1, 13: 2}
        assert tr[tr.born].tag.tolist() == [12, 13, 14]
        assert tr[tr.divided][["frame", "tag"]].values.tolist() == [[1, 10], [2, 12], [3, 10]]
        assert tr[tr.divided].daughters.tolist() == [(12,), (13,), (14,)]
        # ... and its ancestors' track up to its birth
        tr = traj.follow(13, lineage=True)
        assert tr[["frame", "tag", "generation"]].values.tolist() == [
            [0, 10, -2], [1, 12, -1], [2, 13, 0], [3, 13, 0]]
        assert tr.born.tolist() == [False, True, True, False]
        el = traj.follow(13, "element", lineage=True)
        assert len(el) == 8 and el.generation.tolist()[:2] == [-2, -2]


def _dividing_frames():
    """Cell 10 (length 1 l0 along x) drifts +0.05 l0 per frame and divides between frames 2
    and 3 as the engine divides (step/division.py): it keeps its first element a and gets a new
    one 0.4 l0 from it; the daughter 11 takes its second element b and a new one beside b."""
    frames = []
    for k in range(5):
        a = np.array([[2.0 + 0.05 * k, 3.0]])
        if k < 3:
            p1, p2, tags, par = a, a + [1.0, 0.0], [10], [-1]
            bs = []
        else:
            p1 = np.vstack([a, a + [1.0, 0.0]])
            p2 = p1 + [0.4, 0.0]
            tags, par, bs = [10, 11], [-1, 10], ([(10, 11)] if k == 3 else [])
        fr = frame_from_arrays(p1, p2, 20.0, 10.0, time=float(k), step=10 * k, cell_id=tags,
                               parent=par, divisions=np.full((len(bs), 2), 2.6))
        fr.division_mother[:] = [m for m, _ in bs]
        fr.division_daughter[:] = [d for _, d in bs]
        frames.append(fr)
    return frames


def test_follow_marks_the_half_cell_jump_of_a_division(tmp_path):
    """The followed centre jumps by about half the mother's length where the cell divides:
    every such jump of the track is on a ``divided`` row naming the new daughter, and leaving
    the ``divided`` rows out of the steps leaves the cell's own drift only."""
    path = write_trajectory(tmp_path / "div.gsd", _dividing_frames())
    with epifinger.open(path) as traj:
        tr = traj.follow(10)
        assert (tr.tag == 10).all() and tr.frame.tolist() == [0, 1, 2, 3, 4]
        step = np.hypot(tr.x.diff(), tr.y.diff()).to_numpy()
        jumps = np.flatnonzero(step > 0.2)
        assert jumps.tolist() == [3]  # 2.55 + 0.5 -> 2.6 + 0.2: 0.25 l0 back
        assert step[3] == pytest.approx(0.25, abs=1e-6)
        # the jump is marked, with the tag of the daughter that left
        assert tr.divided.dtype == bool and tr.divided.tolist() == [False] * 3 + [True, False]
        assert tr.divided.to_numpy()[jumps].all()
        assert tr.daughters.tolist() == [(), (), (), (11,), ()]
        # without the divided rows the track is the drift alone
        dx = tr.x.diff().where(~tr.divided).dropna().to_numpy()
        assert dx == pytest.approx([0.05, 0.05, 0.05], abs=1e-6)
        # the daughter's own track starts there, born
        d = traj.follow(11)
        assert d.frame.tolist() == [3, 4] and d.born.tolist() == [True, False]
        assert not d.divided.any()
        # the same marks per element and in the line through the cell
        el = traj.follow(10, "element")
        assert el[el.divided].frame.tolist() == [3, 3]
        ln = traj.follow(10, lineage=True)
        assert ln[ln.divided][["frame", "tag"]].values.tolist() == [[3, 10]]


def test_the_reported_g_of_a_leader_is_one_and_the_state_keeps_zero(tmp_path):
    import gsd.hoomd

    from epifinger.io.trajectory import make_frame
    from epifinger.state import LEADER, State

    s = State.from_cells(np.array([[1.0, 1.0], [4.0, 1.0], [7.0, 1.0]]),
                         np.array([[1.5, 1.0], [4.5, 1.0], [7.5, 1.0]]))
    s.ctype[2] = LEADER
    s.g[:6] = [0.0, 0.0, 0.4, 0.6, 0.0, 0.0]
    with gsd.hoomd.open(str(tmp_path / "g.gsd"), "w") as f:
        f.append(make_frame(s, (10.0, 5.0), 0.0, np.zeros((0, 4)), False))
    assert s.g[4] == s.g[5] == 0.0  # the engine's own g of a leader is untouched
    with epifinger.open(tmp_path / "g.gsd") as traj:
        fr = traj[0]
        np.testing.assert_allclose(fr.g, [0.0, 0.0, 0.4, 0.6, 1.0, 1.0], atol=1e-7)
        np.testing.assert_allclose(fr.to_dataframe("cell").g, [0.0, 0.5, 1.0], atol=1e-7)
        np.testing.assert_allclose(traj.to_dataframe().g, [0.0, 0.5, 1.0], atol=1e-7)


def test_the_analysis_modules_import_one_way():
    """No circle among the analysis modules (issue 18): every import, lazy or for typing only,
    of one module of ``analysis/`` by another, as an arrow; the arrows have no loop."""
    import ast

    pkg = ROOT / "src" / "epifinger" / "analysis"
    names = {p.stem for p in pkg.glob("*.py")} - {"__init__"}
    arrows = {}
    for name in names:
        tree = ast.parse((pkg / f"{name}.py").read_text())
        arrows[name] = {n.module for n in ast.walk(tree)
                        if isinstance(n, ast.ImportFrom) and n.level == 1 and n.module in names}
        arrows[name] |= {a.name for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)
                         and n.level == 1 and n.module is None for a in n.names
                         if a.name in names}
    state = {}

    def visit(m, path):
        state[m] = "open"
        for k in sorted(arrows[m]):
            assert state.get(k) != "open", " -> ".join([*path, m, k])
            if k not in state:
                visit(k, [*path, m])
        state[m] = "done"

    for m in sorted(names):
        if m not in state:
            visit(m, [])
    assert "series" in arrows["frames"] and "frames" not in arrows["series"]
    assert arrows["frame"] == set()  # the floor


def _sheet_frames():
    """A flat sheet, then a finger led by a leader, then the same finger without its leader
    and with loose cells above the sheet: the finger is still one (it had a leader)."""
    Lx, Ly = 60.0, 45.0
    flat = lattice_sheet(Lx, Ly, gaussian_front(15.0, []), time=0.0, step=0)
    bump = gaussian_front(15.0, [(30.0, 12.0, 3.0)])
    def vel(p):  # faster toward the tip, so the finger's speed profile is defined
        return np.c_[np.zeros(len(p)), 0.002 * p[:, 1]]

    led = lattice_sheet(Lx, Ly, bump, leaders_at=[(30.5, 26.0)], time=1.0, step=10,
                        velocity=vel)
    loose = lattice_sheet(Lx, Ly, bump, time=2.0, step=20, velocity=vel,
                          extra_cells=np.array([[10.5, 35.5], [50.5, 38.5]]))
    for i, fr in enumerate((flat, led, loose)):
        fr.cell_id[:] = np.repeat(np.arange(fr.n_cells), 2)  # the leader keeps its tag
    return [flat, led, loose]


def test_series_over_frames(tmp_path):
    frames = _sheet_frames()
    path = write_trajectory(tmp_path / "s.gsd", frames)
    with epifinger.open(path) as traj:
        s = traj.series()
        assert list(traj.series(every=2).index) == [0, 2]
    assert list(s.columns) == ["time", "step", *SERIES_COLUMNS] and s.index.name == "frame"
    assert s.time.tolist() == [0.0, 1.0, 2.0] and s.step.tolist() == [0, 10, 20]
    assert s.n_fingers.tolist() == [0, 1, 1] and s.leaders.tolist() == [0, 1, 0]
    assert np.isnan(s.finger_length[0])
    assert s.finger_length[1] == pytest.approx(12.0, abs=1.0)
    assert s.finger_length[2] == pytest.approx(s.finger_length[1], abs=0.01)
    assert s.baseline.to_numpy() == pytest.approx([15.0] * 3, abs=0.6)
    assert s.front_std.to_numpy() == pytest.approx([0.0] * 3, abs=0.05)
    assert s.detached_cells.tolist() == [0, 0, 2] and s.detached_small.tolist() == [0, 0, 2]
    assert s.n_cells.tolist() == [fr.n_cells for fr in frames]
    # the last frame with the leader history: as analyze, not as the frame alone
    assert analyze_front(frames[2]).fingers == []
    a = epifinger.analyze(path, time=2.0)
    assert s.finger_length[2] == pytest.approx(max(f["length"] for f in a["fingers"]), abs=0.005)
    assert s.front_std[2] == pytest.approx(a["front_std"], abs=0.005)  # analyze rounds


# ---------------------------------------------------------------------------- metadata
def _latest_release(changelog: str) -> str:
    for line in changelog.splitlines():
        m = re.match(r"^## \[?v?(\d+\.\d+\.\d+[^\]\s]*)", line)
        if m:
            return m.group(1)
    raise AssertionError("CHANGELOG.md has no release header '## X.Y.Z'")


def test_version_changelog_citation_license_agree():
    v = epifinger.__version__
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert pyproject["version"] == v
    assert _latest_release((ROOT / "CHANGELOG.md").read_text()) == v
    cff = (ROOT / "CITATION.cff").read_text()
    assert re.search(rf"^version: \"?{re.escape(v)}\"?$", cff, re.M)
    assert "2001.11663" in cff and "cff-version:" in cff
    assert pyproject["license"] == "MIT"
    assert (ROOT / "LICENSE").read_text().startswith("MIT License")
    assert pyproject["authors"] and "Paper" in pyproject["urls"]


def _project_files():
    out = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard"],
                         cwd=ROOT, capture_output=True, text=True, check=True).stdout
    return [ROOT / p for p in out.split()]


def test_project_docs_stand_alone():
    """No reference to notes outside the repository; docs/CLAIMS.md lists C1-C12."""
    outside = ("../" + "shared", "MODEL" + "_NOTES")
    claims_ref = re.compile(r"(?<!docs/)\bCLAIMS\.md")
    for p in _project_files():
        if p.suffix in (".md", ".py", ".toml", ".cff") and p.is_file():
            text = p.read_text()
            if p.name == "CHANGELOG.md":
                continue  # history may name what was
            assert not any(o in text for o in outside), p
            if p.parent.name != "docs":
                assert not claims_ref.search(text), p
    claims = (ROOT / "docs/CLAIMS.md").read_text()
    for k in range(1, 13):
        assert re.search(rf"^\| C{k} \|", claims, re.M), f"C{k}"
