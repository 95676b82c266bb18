"""Inputs that were accepted and then ignored (issue 33): each is refused in one line naming the
option (or key) and the range it may take, exit 2, or, where refusing would be wrong, named on
stderr with what is done instead.

One test per case.  The trajectory is the sheared lattice sheet of test_analysis_window
(20 x 10 l0, frames every 2 t0 from t = 0 to 12, no cable links).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from epifinger.render.cli import main
from epifinger.analysis.frames import write_trajectory
from epifinger.io.config import load
from epifinger.params import Config, ConfigError

from test_analysis_window import _frames  # noqa: E402


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("refused") / "run"
    folder.mkdir()
    write_trajectory(folder / "trajectory.gsd", _frames())
    return folder


def _refused(capsys, argv, *words):
    """``argv`` exits 2 with one line on stderr holding ``words``; returns that line."""
    rc = main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1, (argv, rc, err)
    assert err[0].startswith(f"epifinger {argv[0]}: "), err
    for w in words:
        assert w in err[0], (w, err[0])
    return err[0]


# ------------------------------------------------------------------ the config (params.py)
def test_an_event_after_run_until_is_refused_naming_both_keys():
    with pytest.raises(ConfigError) as e:
        load("s4", ["run.until=100.0"])
    msg = str(e.value)
    assert "events[0].at = 610" in msg and "run.until = 100" in msg and "never act" in msg
    assert "from 0 to 100" in msg and "\n" not in msg
    # the second event is named when it is the one after the end
    ev = [{"at": 5.0, "action": "stop_leaders"}, {"at": 50.0, "action": "remove_cable"}]
    with pytest.raises(ConfigError, match=r"events\[1\]\.at = 50 .*run\.until = 20"):
        Config().replace(run={"until": 20.0}, events=ev)


def test_an_event_at_run_until_or_before_is_kept():
    # at run.until it acts after the last frame, on the final state a branch or resume goes on
    # from; the presets, the claims report's configs and a branch's config put events there
    assert [e.at for e in load("s4", ["run.until=610.0"]).events] == [610.0, 610.0]
    assert load("s5").run.until == 810.0 and len(load("s5").events) == 3
    assert Config().replace(run={"until": 20.0}, events=[{"at": 20.0}]).events[0].at == 20.0


# ------------------------------------------------------------------ times
@pytest.mark.parametrize("command", ["analyze", "fields", "figures"])
def test_a_time_after_the_last_frame_is_refused_with_the_runs_range(run, capsys, command):
    # 12.9 is within half a frame interval of the last frame: it used to be taken as t = 12
    line = _refused(capsys, [command, str(run), "--time", "12.9"], "--time 12.9",
                    "outside the run", "0-12 t0", "every 2 t0")
    assert command in line
    assert not (run / "fields").exists() and not (run / "figures").exists()


@pytest.mark.parametrize("command", ["analyze", "fields", "figures"])
def test_a_time_before_the_first_frame_is_refused(run, capsys, command):
    _refused(capsys, [command, str(run), "--time", "-0.5"], "--time -0.5", "0-12 t0")


def test_a_time_between_frames_says_which_frame_is_used(run, capsys):
    assert main(["analyze", str(run), "--time", "6.8", "--json", "--window", "0"]) == 0
    cap = capsys.readouterr()
    assert json.loads(cap.out)["time"] == 6.0
    note = cap.err.strip().splitlines()
    assert len(note) == 1 and note[0].startswith("epifinger analyze: note: --time 6.8")
    assert "the nearest frame, t = 6 t0, is used" in note[0]
    # a time on a frame: no note
    assert main(["analyze", str(run), "--time", "6", "--json", "--window", "0"]) == 0
    assert capsys.readouterr().err == ""


def test_figures_t_removal_outside_the_run_is_refused(run, capsys):
    _refused(capsys, ["figures", str(run), "--t-removal", "700"], "--t-removal 700",
             "outside the run", "0-12 t0")
    assert not (run / "figures").exists()


# ------------------------------------------------------------------ windows
def test_analyze_window_longer_than_the_run_is_refused(run, capsys):
    _refused(capsys, ["analyze", str(run), "--window", "500"], "--window 500",
             "longer than the run", "from 0 to 12 t0")
    _refused(capsys, ["analyze", str(run), "--time", "4", "--window", "6"], "--window 6",
             "from 0 to 4 t0")
    # the whole run is allowed, and the default (10 t0) is used as it is at early times
    assert main(["analyze", str(run), "--window", "12", "--json"]) == 0
    assert main(["analyze", str(run), "--time", "4", "--json"]) == 0
    assert capsys.readouterr().err == ""


def test_fields_window_longer_than_the_run_is_refused(run, capsys):
    _refused(capsys, ["fields", str(run), "--window", "500"], "--window 500", "from 0 to 12")
    assert not (run / "fields").exists()


# ------------------------------------------------------------------ fields --grid
def test_fields_grid_larger_than_the_box_is_refused_naming_the_box(run, capsys):
    _refused(capsys, ["fields", str(run), "--grid", "1000"], "--grid 1000",
             "larger than the box (20 x 10 l0)", "from 0 to 10 l0")
    _refused(capsys, ["fields", str(run), "--grid", "15"], "--grid 15", "20 x 10 l0")
    assert not (run / "fields").exists()


# ------------------------------------------------------------------ movie
def test_movie_every_beyond_the_frames_is_refused(run, capsys, tmp_path):
    _refused(capsys, ["movie", str(run), "--quiet", "--every", "7", "-o",
                      str(tmp_path / "m.gif")], "--every 7", "7 frames", "from 1 to 6")
    assert not list(tmp_path.iterdir())


def test_movie_resolution_coarser_than_the_box_is_refused(run, capsys, tmp_path):
    _refused(capsys, ["movie", str(run), "--quiet", "--resolution", "5", "-o",
                      str(tmp_path / "m.gif")], "--resolution 5", "20 x 10 l0",
             "from 0 to 0.625 l0")
    assert not list(tmp_path.iterdir())


def test_movie_size_with_resolution_is_refused(run, capsys, tmp_path):
    # --size was silently ignored when --resolution was given
    _refused(capsys, ["movie", str(run), "--quiet", "--resolution", "0.1", "--size", "200",
                      "-o", str(tmp_path / "m.gif")], "--resolution", "--size")
    assert not list(tmp_path.iterdir())


def test_movie_cable_on_a_run_without_links_warns(run, capsys, tmp_path):
    out = tmp_path / "m.gif"
    assert main(["movie", str(run), "--quiet", "--cable", "--size", "64", "--every", "3",
                 "-o", str(out)]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert out.is_file()
    assert len(err) == 1 and err[0].startswith("epifinger movie: warning: --cable:")
    assert "no cable links" in err[0]


# ------------------------------------------------------------------ --set of a key without effect
@pytest.mark.parametrize("sets, key, why", [
    (["leader.enabled=false", "leader.m_max=5.0"], "leader.m_max", "leader.enabled = false"),
    (["cable.enabled=false", "cable.f_contr=9.0"], "cable.f_contr", "cable.enabled = false"),
    (["cable.enabled=false", "boundary.enabled=false", "boundary.f_contr=3.0"],
     "boundary.f_contr", "boundary.enabled = false"),
    (["graded.enabled=false", "graded.D=3.0"], "graded.D", "graded.enabled = false"),
    (["leader.enabled=false", "graded.R_LC=10.0"], "graded.R_LC", "leader.enabled = false"),
    (["prepare.seed_width=3.0"], "prepare.seed_width", "proliferate protocol"),
    (['prepare.protocol="proliferate"', "prepare.growth_boost=5.0"], "prepare.growth_boost",
     "fill protocol"),
])
def test_a_set_key_of_a_switched_off_mechanism_is_named_on_stderr(capsys, sets, key, why):
    cfg = load("demo", sets)  # accepted: the run is what it would be without the key
    assert isinstance(cfg, Config)
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith(f"epifinger: warning: --set {key}=") and "no effect" in err[0]
    assert why in err[0]
    # a key that acts: no warning
    load("demo", ["leader.m_max=5.0", "cable.f_contr=9.0"])
    assert capsys.readouterr().err == ""


# ------------------------------------------------------------------ the output rule
def test_fields_into_a_folder_with_unrelated_files_is_refused(run, capsys, tmp_path):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("precious")
    _refused(capsys, ["fields", str(run), "-o", str(mine)], "-o", "notes.txt",
             "epifinger did not write")
    assert sorted(p.name for p in mine.iterdir()) == ["notes.txt"]
    assert (mine / "notes.txt").read_text() == "precious"


def test_fields_and_figures_folders_carry_a_marker_and_are_written_again(run, capsys, tmp_path):
    new = tmp_path / "new"
    assert main(["fields", str(run), "-o", str(new)]) == 0
    assert json.loads((new / "fields.json").read_text())["kind"] == "fields"
    assert main(["fields", str(run), "-o", str(new), "--grid", "4"]) == 0  # its own: taken up
    assert len(list(new.glob("fields_t12_grid*"))) == 6
    capsys.readouterr()


def test_figures_into_a_default_folder_with_unrelated_files_is_refused(tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    write_trajectory(run / "trajectory.gsd", _frames())
    (run / "figures").mkdir()
    (run / "figures" / "notes.txt").write_text("precious")
    _refused(capsys, ["figures", str(run)], "figures", "notes.txt")
    assert [p.name for p in (run / "figures").iterdir()] == ["notes.txt"]


def test_movie_over_an_existing_file_needs_force(run, capsys, tmp_path):
    old = tmp_path / "existing.mp4"
    old.write_bytes(b"my movie")
    _refused(capsys, ["movie", str(run), "--quiet", "--size", "64", "-o", str(old)],
             "existing.mp4", "--force")
    assert old.read_bytes() == b"my movie"
    assert main(["movie", str(run), "--quiet", "--size", "64", "--every", "3", "-o", str(old),
                 "--force"]) == 0
    assert old.read_bytes() != b"my movie" and old.stat().st_size > 1000
    capsys.readouterr()


def test_movie_into_a_folder_is_refused(run, capsys, tmp_path):
    folder = tmp_path / "m.mp4"
    folder.mkdir()
    _refused(capsys, ["movie", str(run), "--quiet", "-o", str(folder)], "is a folder, not a file")
    assert not list(folder.iterdir())


# ------------------------------------------------------------------ the blow-up message
def test_blowup_advice_quotes_the_configs_time_step():
    from epifinger.engine import blowup_cause
    from epifinger.state import REGULAR

    # the demo preset runs at 0.0025, half the built-in default: the advice is about 0.0025
    demo = load("demo")
    assert demo.run.dt == 0.0025
    strong = demo.replace(adhesion={"f_adh_rr": 70.0})
    cause = blowup_cause(strong, 50.0, 3.0, [REGULAR]).split("likely cause: ")[1]
    assert "adhesion.f_adh_rr" in cause and "below this run's 0.0025 t0" in cause
    big = demo.replace(run={"dt": 0.02})
    cause = blowup_cause(big, 50.0, 3.0, [REGULAR]).split("likely cause: ")[1]
    assert cause.startswith("the time step run.dt = 0.02 t0")
    assert "reduce it below 0.02 t0, e.g. to 0.01" in cause
    assert np.isfinite(demo.run.dt)


def test_compare_says_equal_or_names_the_first_difference(run, capsys, tmp_path):
    import shutil

    same = tmp_path / "same"
    same.mkdir()
    shutil.copy(run / "trajectory.gsd", same / "trajectory.gsd")
    assert main(["compare", str(run), str(same)]) == 0
    assert capsys.readouterr().out.startswith("equal: 7 frames")
    frames = _frames()
    frames[3].pos = frames[3].pos.copy()
    frames[3].pos[5, 0] += 1e-3  # one coordinate of one element, in one frame
    other = tmp_path / "other"
    other.mkdir()
    write_trajectory(other / "trajectory.gsd", frames)
    assert main(["compare", str(run), str(other)]) == 1
    out = capsys.readouterr().out
    assert out.startswith("differ: frame 3") and "particles/position" in out, out
    assert main(["compare", "--json", str(run), str(other)]) == 1
    d = json.loads(capsys.readouterr().out)
    assert d["equal"] is False and d["difference"]["frame"] == 3
    short = tmp_path / "short"
    short.mkdir()
    write_trajectory(short / "trajectory.gsd", _frames()[:4])
    assert main(["compare", str(run), str(short)]) == 1
    assert "frames" in capsys.readouterr().out
    _refused(capsys, ["compare", str(run), str(tmp_path / "missing")], "missing")
