"""Sharp edges of the command line: config bases, movie formats, D_max, --from, progress bars,
help texts, and the explanations of ``analyze`` and ``figures``."""

from __future__ import annotations

import argparse
import json
import math

import numpy as np
import pytest

from epifinger.analysis.cli import analyze_run, run_d_max
from epifinger.render.cli import main as analysis_main
from epifinger.analysis.frames import write_trajectory
from epifinger.analysis.synthetic import gaussian_front, lattice_sheet
from epifinger.cli import build_parser, main
from epifinger.io.config import load, to_toml

from helpers import REGULAR_ONLY
from test_analysis_claims import synthetic_run  # noqa: E402
from test_render import _read_movie  # noqa: E402

TINY = ["box.width=20.0", "box.height=30.0", "box.strip_height=8.0", "prepare.relax_time=2.0",
        "prepare.steady_window=2.0", "run.until=2.0", "output.interval=1.0", *REGULAR_ONLY]


def _one_line_error(capsys, rc, *words):
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1, err
    for w in words:
        assert w in err[0], (w, err[0])
    return err[0]


# ------------------------------------------------------------------------ config base
def test_config_file_without_preset_says_which_base(tmp_path, capsys):
    bare = tmp_path / "bare.toml"
    bare.write_text("[run]\nuntil = 5.0\n[box]\nwidth = 30.0\n")
    assert main(["config", str(bare)]) == 0
    cap = capsys.readouterr()
    assert "[box]" in cap.out and "width = 30.0" in cap.out
    note = cap.err.strip().splitlines()
    assert len(note) == 1 and "names no preset" in note[0] and "built-in defaults" in note[0]
    # it names the defaults the file left out (not the keys it set)
    assert "box.height = 60.0" in note[0] and 'prepare.protocol = "fill"' in note[0]
    assert "box.width" not in note[0] and "run.until" not in note[0]
    # a file that names its preset, or sets every key (a run's config.toml): no note
    named = tmp_path / "named.toml"
    named.write_text('preset = "demo"\n[run]\nuntil = 5.0\n')
    full = tmp_path / "full.toml"
    full.write_text(to_toml(load("demo")))
    for f in (named, full):
        assert main(["config", str(f)]) == 0
        assert capsys.readouterr().err == ""
    # documented in `epifinger config --help`
    with pytest.raises(SystemExit):
        main(["config", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert 'preset = "NAME"' in text and "built-in defaults" in text


# ------------------------------------------------------------------------ movie
@pytest.fixture(scope="module")
def synth(tmp_path_factory):
    return synthetic_run(tmp_path_factory.mktemp("edges_run"), n=5, demote_at=4)


def test_movie_refuses_other_formats_and_every_0(synth, tmp_path, capsys):
    for argv, words in [
        (["-o", str(tmp_path / "m.avi")], ["-o", ".mp4", ".gif"]),
        (["-o", str(tmp_path / "m")], ["-o", ".mp4"]),
        (["--every", "0"], ["--every", ">= 1"]),
        (["--every", "-2"], ["--every", ">= 1"]),
        (["--fps", "0"], ["--fps", ">= 1"]),
        (["--size", "4"], ["--size"]),
    ]:
        rc = analysis_main(["movie", str(synth), "--quiet", *argv])
        _one_line_error(capsys, rc, *words)
    assert not list(tmp_path.iterdir())  # nothing written


def test_movie_writes_gif(synth, tmp_path, capsys):
    out = tmp_path / "m.gif"
    rc = analysis_main(["movie", str(synth), "--quiet", "-o", str(out), "--size", "240",
                        "--every", "2"])
    assert rc == 0 and capsys.readouterr().out.strip() == str(out)
    assert out.read_bytes()[:6] == b"GIF89a"
    meta, frames = _read_movie(out)
    assert len(frames) == 3  # frames 0, 2, 4
    assert meta["size"][0] == 480  # --size 240 would be 4 px per l0: 8 px per l0 at least
    assert not list(tmp_path.glob("*.part*"))


def test_movie_write_failure_is_one_line(synth, tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    rc = analysis_main(["movie", str(synth), "--quiet", "--size", "64", "-o",
                        str(blocker / "m.mp4")])
    _one_line_error(capsys, rc, "epifinger movie: ")


# ------------------------------------------------------------------------ D_max
def test_analysis_D_max_is_read_from_the_run(synth, tmp_path, capsys):
    assert run_d_max(synth) == 0.75  # no config.toml: Table S1
    base = analyze_run(str(synth))
    (synth / "config.toml").write_text("[analysis]\nD_max = 0.5\n")
    try:
        assert run_d_max(synth) == 0.5 and run_d_max(synth / "trajectory.gsd") == 0.5
        small = analyze_run(str(synth))
        assert small == analyze_run(str(synth), d_max=0.5)
        # a tighter tissue mask: the top edge of the sheet, and so the baseline, is lower
        assert small["baseline"] < base["baseline"] - 0.1
        assert base == analyze_run(str(synth), d_max=0.75)
    finally:
        (synth / "config.toml").unlink()


# ------------------------------------------------------------------------ analyze, figures
@pytest.fixture(scope="module")
def leaderless(tmp_path_factory):
    """A flat sheet with one 6 l0 bump and no leader, at t = 0 and t = 10."""
    folder = tmp_path_factory.mktemp("leaderless")
    h = gaussian_front(15.3, [(30.0, 6.0, 3.0)])
    frames = [lattice_sheet(60.0, 40.0, h, time=t, step=100 * k,
                            velocity=lambda p: np.c_[np.zeros(len(p)), 0.01 * p[:, 1]])
              for k, t in enumerate((0, 10))]
    write_trajectory(folder / "trajectory.gsd", frames)
    return folder


def test_analyze_says_why_there_is_no_finger_and_any_bump_finds_it(leaderless, capsys):
    assert analysis_main(["analyze", str(leaderless)]) == 0
    out = capsys.readouterr().out
    # the run may just have stopped before its first leader: it says when it looked
    assert ("no finger: no leader selected yet at t = 10 t0 (a finger must hold, or have "
            "held, a leader)") in out
    assert analysis_main(["analyze", str(leaderless), "--time", "0"]) == 0
    assert ("no leader selected yet at t = 0 t0, nor up to the last frame at t = 10 t0"
            in capsys.readouterr().out)
    # what the run's config says: leaders off, or a selection that starts after the last frame
    for toml, words in [("[leader]\nenabled = false\n", "the leaders are off in this run "
                         "(leader.enabled = false"),
                        ("[leader]\nenabled = true\nstart_time = 50.0\n",
                         "yet at t = 10 t0; the selection starts at leader.start_time = 50 t0")]:
        (leaderless / "config.toml").write_text(toml)
        try:
            assert analysis_main(["analyze", str(leaderless)]) == 0
            assert words in capsys.readouterr().out
        finally:
            (leaderless / "config.toml").unlink()
    assert analysis_main(["analyze", str(leaderless), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["fingers"] == [] and "no_finger" not in d  # the JSON keys stay the contract's
    assert analysis_main(["analyze", str(leaderless), "--json", "--any-bump"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert len(d["fingers"]) == 1 and d["fingers"][0]["leaders"] == 0
    assert d["fingers"][0]["length"] == pytest.approx(6.0, abs=1.0)
    assert analysis_main(["analyze", str(leaderless), "--any-bump"]) == 0
    assert "no finger" not in capsys.readouterr().out


def test_analyze_json_floats_are_rounded(synth, capsys):
    assert analysis_main(["analyze", str(synth), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["fingers"]

    def floats(v, key=None):
        if isinstance(v, float):
            yield key, v
        elif isinstance(v, dict):
            for k, x in v.items():
                yield from floats(x, k)
        elif isinstance(v, list):
            for x in v:
                yield from floats(x, key)

    seen = list(floats(d))
    assert len(seen) > 15
    for key, v in seen:
        if key in ("length", "width", "tip_x", "tip_y", "base_x", "baseline", "front_std"):
            assert v == round(v, 3), (key, v)
        elif key != "time":
            assert v == float(f"{v:.4g}"), (key, v)


def test_figures_name_files_by_time_and_say_what_was_skipped(leaderless, tmp_path, capsys):
    for t in ("0", "10"):
        assert analysis_main(["figures", str(leaderless), "--time", t]) == 0
        out = capsys.readouterr().out
        assert f"at t = {t} t0" in out
        assert f"wrote   front_t{t}" in out and f"wrote   divisions_t{t}" in out
        assert ("skipped voronoi_finger, velocity_field, speed_profile, orientation, "
                "traction_pattern, traction_longitudinal, traction_transverse: no finger: "
                f"no leader selected yet at t = {t} t0") in out
        assert "skipped orientation_ablation: not an ablation run" in out
    names = sorted(p.name for p in (leaderless / "figures").iterdir() if p.name != "figures.json")
    # both times are there: --time 10 did not overwrite the panels of t = 0
    assert names == sorted(f"{n}_t{t}.{e}" for n in ("front", "divisions", "cell_shapes")
                           for t in ("0", "10") for e in ("png", "pdf", "csv"))


# ------------------------------------------------------------------------ runner
@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    from epifinger.runner import run

    out = tmp_path_factory.mktemp("tiny") / "r"
    assert run(load("demo", TINY), out, quiet=True).exit_reason == "completed"
    return out


def test_from_a_run_folder_uses_its_strip(tiny_run, tmp_path, capsys):
    out2 = tmp_path / "r2"
    assert main(["run", "demo", *sum((["--set", s] for s in TINY), []), "--from",
                 str(tiny_run), "-o", str(out2), "--quiet"]) == 0
    a = np.load(tiny_run / "strip" / "strip.npz")
    b = np.load(out2 / "strip" / "strip.npz")
    assert set(a.files) == set(b.files) and all(np.array_equal(a[k], b[k]) for k in a.files)
    # a folder with neither: still the one-line error naming --from
    rc = main(["run", "demo", "--from", str(tmp_path), "-o", str(tmp_path / "r3"), "--quiet"])
    _one_line_error(capsys, rc, "--from", "strip.npz")


def test_analyze_of_a_prepare_folder_points_to_prepare_gsd(tiny_run, capsys):
    strip = tiny_run / "strip"
    rc = analysis_main(["analyze", str(strip)])
    _one_line_error(capsys, rc, "prepare folder", str(strip / "prepare.gsd"))
    assert analysis_main(["analyze", str(strip / "prepare.gsd"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["time"] <= 0.0


def test_progress_bars_use_tqdm_auto_in_jupyter(monkeypatch):
    import tqdm.auto

    from epifinger import runner
    from epifinger.render import movie

    assert not runner._in_notebook() and not movie._in_notebook()  # pytest is no notebook
    monkeypatch.setattr(runner, "_in_notebook", lambda: True)
    p = runner._Progress(10.0, 0.0, quiet=False, desc="run")
    try:
        assert isinstance(p.bar, tqdm.auto.tqdm)  # shown although stderr is no terminal
    finally:
        p.close()
    assert runner._Progress(10.0, 0.0, quiet=True, desc="run").bar is None
    with movie._progress(3, True) as bar:
        assert isinstance(bar, tqdm.auto.tqdm)


# ------------------------------------------------------------------------ help texts
def _walk(parser: argparse.ArgumentParser, path=()):
    yield path, parser
    for a in parser._actions:
        if isinstance(a, argparse._SubParsersAction):
            for name, sp in a.choices.items():
                yield from _walk(sp, path + (name,))


def test_every_option_has_help_and_bench_threads_agree_with_run():
    ap = build_parser()
    missing = []
    for path, p in _walk(ap):
        for a in p._actions:
            if isinstance(a, (argparse._HelpAction, argparse._SubParsersAction)):
                continue
            if not a.help:
                missing.append(" ".join(path) + " " + (a.option_strings or [a.dest])[0])
    assert not missing, missing
    top = ap.format_help()
    assert "parses arguments" not in top and "leader-cell fingering" in top
    assert "exit codes" in top
    assert ap.parse_args(["bench"]).threads is None  # as run: NUMBA_NUM_THREADS
    assert ap.parse_args(["run", "demo", "-o", "x"]).threads is None
    sub = dict(_walk(ap))
    bench_help = " ".join(sub[("bench",)].format_help().split())
    assert "NUMBA_NUM_THREADS, as for run" in bench_help


def test_time_label_is_one_format():
    from epifinger.render.movie import time_label

    assert time_label(60.0) == "t = 60 t0"
    assert time_label(60.5) == "t = 60.5 t0"
    assert time_label(0.30000000000000004) == "t = 0.3 t0"
    assert time_label(-5.0) == "t = -5 t0" and time_label(-0.001) == "t = 0 t0"
    assert math.isclose(float(time_label(610.25).split()[2]), 610.25)


# ------------------------------------------------------------------------ edges (issue 20)
def test_a_refused_argument_leaves_no_folder_behind(tmp_path, capsys):
    import numba

    most = numba.config.NUMBA_NUM_THREADS
    out = tmp_path / "o"
    for cmd in (["run", "demo"], ["prepare", "demo"], ["demo"]):
        for bad in ("0", str(most + 6)):
            rc = main([*cmd, "-o", str(out), "--threads", bad, "--quiet"])
            _one_line_error(capsys, rc, f"--threads {bad}", f"NUMBA_NUM_THREADS = {most}")
            assert not out.exists(), (cmd, bad)
    for argv, words in [(["--set", "cell.xi=-1.0"], ["cell.xi"]),
                        (["--set", "run.nonsense=1"], ["run.nonsense", "allowed keys"]),
                        (["--until", "-5"], ["run.until"]),
                        (["--from", str(tmp_path / "none")], ["--from", "strip.npz"])]:
        rc = main(["run", "demo", "-o", str(out), "--quiet", *argv])
        _one_line_error(capsys, rc, *words)
        assert not out.exists(), argv
    # the retry with a good value is not refused for a folder the bad one left
    assert main(["run", "demo", "-o", str(out), "--threads", "0"]) == 2
    capsys.readouterr()
    assert not out.exists()


@pytest.mark.parametrize("kind", ["run", "prepare"])
def test_resume_of_a_folder_without_a_checkpoint_says_so(tmp_path, capsys, kind):
    folder = tmp_path / "cut"
    folder.mkdir()
    (folder / "config.toml").write_text(to_toml(load("demo", TINY)))
    (folder / "folder.json").write_text(json.dumps({"kind": kind}))
    rc = main(["resume", str(folder), "--quiet"])
    line = _one_line_error(capsys, rc, "no checkpoint to resume from", "--force", str(folder))
    assert f"epifinger {kind} CONFIG -o" in line
    assert sorted(p.name for p in folder.iterdir()) == ["config.toml", "folder.json"]
    rc = main(["resume", str(folder), "--threads", "0"])  # checked before anything else
    _one_line_error(capsys, rc, "--threads 0")


def test_blow_up_is_said_once(tmp_path, capsys, monkeypatch):
    from epifinger import runner
    from epifinger.engine import SimulationError

    def blows_up(*a, **kw):
        raise SimulationError("blow-up at step 7 (t = 0.035 t0 since the release): cell 3 ...")

    monkeypatch.setattr(runner, "run", blows_up)
    assert main(["run", "demo", "-o", str(tmp_path / "o"), "--quiet"]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["epifinger run: blow-up at step 7 (t = 0.035 t0 since the release): cell 3 ..."]


def test_commands_have_a_description_and_demo_takes_threads(capsys):
    for cmd in ("run", "prepare", "resume", "branch", "presets", "bench", "demo"):
        with pytest.raises(SystemExit):
            main([cmd, "--help"])
        text = capsys.readouterr().out
        under_usage = text.split("\n\n")[1]  # argparse: usage, description, arguments
        assert not under_usage.startswith(("positional arguments", "options")), cmd
        words = " ".join(under_usage.split())
        assert len(words) > 60 and words[-1] in ".)", (cmd, words)
    ap = build_parser()
    assert ap.parse_args(["demo"]).threads is None
    assert ap.parse_args(["demo", "--threads", "2"]).threads == 2
    sub = dict(_walk(ap))
    assert "NUMBA_NUM_THREADS" in " ".join(sub[("demo",)].format_help().split())
