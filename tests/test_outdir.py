"""The output-folder rule (epifinger.outdir, docs/CLI.md): --force replaces only what epifinger
wrote, protected paths are refused by every command, and a replacement that fails halfway keeps
the old folder.  Each refusal runs in a temporary folder holding unrelated files that must
survive byte for byte."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from epifinger.cli import main
from epifinger.io.config import load
from epifinger.outdir import KINDS, OutputRefused, Replacement, check_output, unknown_entries
from helpers import REGULAR_ONLY

TINY = ["box.width=20.0", "box.height=30.0", "box.strip_height=8.0", "prepare.relax_time=2.0",
        "prepare.steady_window=2.0", "run.until=2.0", "output.interval=1.0", *REGULAR_ONLY]
SETS = sum((["--set", s] for s in TINY), [])


def _tree(root: Path) -> dict:
    """Every file under root with its bytes (what must survive)."""
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file()}


def _rc(argv) -> int:
    """main's exit code, also when argparse refuses (it raises SystemExit)."""
    try:
        return main(argv)
    except SystemExit as e:
        return e.code


def _one_line_refusal(capsys, rc, *words) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1, err
    for w in words:
        assert w in err[0], (w, err[0])
    return err[0]


@pytest.fixture(scope="module")
def strip(tmp_path_factory):
    from epifinger.runner import prepare

    out = tmp_path_factory.mktemp("strip") / "s"
    assert prepare(load("demo", TINY), out, quiet=True).exit_reason == "completed"
    return out


@pytest.fixture(scope="module")
def finished(tmp_path_factory, strip):
    from epifinger.runner import run

    out = tmp_path_factory.mktemp("run") / "r"
    assert run(load("demo", TINY), out, from_dir=strip, quiet=True).exit_reason == "completed"
    return out


@pytest.fixture
def user_folder(tmp_path, monkeypatch):
    """A working directory holding a user's unrelated files (and a notes folder)."""
    work = tmp_path / "work"
    (work / "notes").mkdir(parents=True)
    (work / "notes" / "notes.txt").write_text("my notes\n")
    (work / "data.csv").write_text("a,b\n1,2\n")
    monkeypatch.chdir(work)
    return work


# every command that writes a folder with --force, as argv before "-o PATH --force"
def _replacing(strip, finished):
    return {
        "run": ["run", "demo", *SETS, "--from", str(strip), "--quiet"],
        "prepare": ["prepare", "demo", *SETS, "--quiet"],
        "demo": ["demo", "--quiet"],
        "branch": ["branch", str(finished), "demo", *SETS, "--set", "run.until=3.0",
                   "--quiet"],
    }


@pytest.mark.parametrize("command", ["run", "prepare", "demo", "branch"])
@pytest.mark.parametrize("target", ["notes", "", ".", "..", "~", "/"])
def test_force_refuses_what_epifinger_did_not_write(command, target, user_folder, strip,
                                                    finished, capsys, monkeypatch):
    home = user_folder.parent / "home"
    home.mkdir()
    (home / ".bashrc").write_text("# mine\n")
    monkeypatch.setenv("HOME", str(home))
    before = _tree(user_folder.parent)
    argv = _replacing(strip, finished)[command]
    path = os.path.expanduser(target)
    rc = _rc([*argv, "-o", path, "--force"])
    words = {"notes": ["notes.txt", "did not write"], "": ["''"],
             ".": ["working directory"], "..": ["above the working directory"],
             "~": ["home folder"], "/": ["root of the file system"]}[target]
    _one_line_refusal(capsys, rc, f"epifinger {command}: ", *words)
    assert _tree(user_folder.parent) == before


def test_refusals_without_force_and_of_a_file(user_folder, strip, capsys):
    argv = ["run", "demo", *SETS, "--from", str(strip), "--quiet"]
    rc = main([*argv, "-o", "notes"])
    _one_line_refusal(capsys, rc, "'notes' exists", "--force")
    rc = main([*argv, "-o", "data.csv", "--force"])
    _one_line_refusal(capsys, rc, "'data.csv' is a file, not a folder")
    assert (user_folder / "data.csv").read_text() == "a,b\n1,2\n"


def test_force_replaces_an_epifinger_folder_and_uses_an_empty_one(user_folder, strip, capsys):
    argv = ["run", "demo", *SETS, "--from", str(strip), "--quiet"]
    assert main([*argv, "-o", "r"]) == 0
    first = (user_folder / "r" / "trajectory.gsd").read_bytes()
    (user_folder / "r" / "figures").mkdir()  # its own outputs do not stop a replacement
    assert main([*argv, "-o", "r", "--force", "--set", "run.seed=5"]) == 0
    assert (user_folder / "r" / "trajectory.gsd").read_bytes() != first
    assert not (user_folder / "r" / "figures").exists()
    from epifinger.runner import load_config
    assert load_config(user_folder / "r").run.seed == 5
    assert sorted(p.name for p in user_folder.iterdir()) == ["data.csv", "notes", "r"]
    (user_folder / "empty").mkdir()
    assert main([*argv, "-o", "empty"]) == 0
    assert (user_folder / "empty" / "trajectory.gsd").is_file()
    capsys.readouterr()


def test_force_refuses_a_run_folder_holding_a_users_file(user_folder, strip, capsys):
    argv = ["run", "demo", *SETS, "--from", str(strip), "--quiet"]
    assert main([*argv, "-o", "r"]) == 0
    (user_folder / "r" / "my_analysis.ipynb").write_text("{}")
    before = _tree(user_folder / "r")
    rc = main([*argv, "-o", "r", "--force"])
    _one_line_refusal(capsys, rc, "my_analysis.ipynb", "does not know")
    assert _tree(user_folder / "r") == before


def test_a_replacement_that_fails_halfway_keeps_the_old_folder(user_folder, strip,
                                                               monkeypatch, capsys):
    from epifinger import runner

    argv = ["run", "demo", *SETS, "--from", str(strip), "--quiet"]
    assert main([*argv, "-o", "r"]) == 0
    before = _tree(user_folder / "r")

    def fails(*a, **kw):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(runner, "_start_run", fails)
    with pytest.raises(OSError):
        main([*argv, "-o", "r", "--force", "--set", "run.seed=9"])
    assert _tree(user_folder / "r") == before
    assert sorted(p.name for p in user_folder.iterdir()) == ["data.csv", "notes", "r"]


def test_a_blown_up_replacement_replaces(tmp_path):
    """A blow-up is the new run's result: its folder (with the summary saying so) replaces the
    old one; the swap leaves nothing beside it."""
    from epifinger.engine import SimulationError

    out = tmp_path / "r"
    out.mkdir()
    (out / "folder.json").write_text("{}")
    with pytest.raises(SimulationError):
        with Replacement(out, keep_on=(SimulationError,)) as work:
            assert work != out and work.parent == out.parent
            (work / "summary.json").write_text('{"exit_reason": "blowup"}')
            raise SimulationError("blow-up")
    assert sorted(p.name for p in out.iterdir()) == ["summary.json"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]


def test_a_killed_replacement_leaves_the_old_folder_and_is_cleared_next_time(tmp_path):
    out = tmp_path / "r"
    out.mkdir()
    (out / "folder.json").write_text("{}")
    rep = Replacement(out)
    work = rep.__enter__()  # then "kill -9": __exit__ never runs
    (work / "trajectory.gsd").write_text("partial")
    assert sorted(p.name for p in out.iterdir()) == ["folder.json"]
    with Replacement(out) as work2:
        assert work2 == work and not any(work2.iterdir())  # the leftover was cleared
        (work2 / "folder.json").write_text('{"new": 1}')
    assert (out / "folder.json").read_text() == '{"new": 1}'
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]


def test_the_folders_epifinger_writes_hold_only_known_entries(finished, strip):
    """Every entry a real run or preparation folder holds is known to the rule (else --force
    would refuse epifinger's own folders)."""
    for folder in (finished, strip, finished / "strip"):
        assert unknown_entries(folder, "run") == [], folder


def test_check_output_modes(tmp_path):
    sweep = tmp_path / "sw"
    sweep.mkdir()
    (sweep / KINDS["sweep"].marker).write_text("{}")
    assert check_output(sweep, "take_up", kind="sweep") == sweep
    with pytest.raises(OutputRefused, match="a sweep folder, not a claims report folder"):
        check_output(sweep, "take_up", kind="report")
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "x.txt").write_text("x")
    for mode in ("take_up", "files"):
        with pytest.raises(OutputRefused, match="x.txt"):
            check_output(tmp_path / "mine", mode, kind="fields")
    with pytest.raises(OutputRefused, match="exists; use --force"):
        check_output(sweep, "replace")
    assert check_output(sweep, "replace", force=True) == sweep  # a sweep folder epifinger wrote


def test_branch_copies_no_outputs_and_reports_its_own_part(finished, tmp_path, capsys):
    src_summary = json.loads((finished / "summary.json").read_text())
    (finished / "figures").mkdir()
    (finished / "figures" / "front_t2.png").write_bytes(b"png")
    (finished / "movie_type.mp4").write_bytes(b"mp4")
    try:
        out = tmp_path / "b"
        rc = main(["branch", str(finished), "demo", *SETS, "--set", "run.until=3.0", "-o",
                   str(out)])
    finally:
        (finished / "figures" / "front_t2.png").unlink()
        (finished / "figures").rmdir()
        (finished / "movie_type.mp4").unlink()
    assert rc == 0
    line = capsys.readouterr().out.strip().splitlines()[-1]
    summary = json.loads((out / "summary.json").read_text())
    own = summary["branch"]
    assert not (out / "figures").exists() and not (out / "movie_type.mp4").exists()
    steps = round(1.0 / load("demo", TINY).run.dt)  # from t = 2 to t = 3
    assert own["steps"] == steps and own["time"] == pytest.approx(2.0)
    assert f"after {steps} steps" in line and "branched from" in line
    assert own["wall_time_s"] == pytest.approx(summary["wall_time_s"]
                                               - src_summary["wall_time_s"])
    assert f"{own['wall_time_s']:.1f} s stepping" in line


def test_resume_until_refuses_a_preparation_folder(strip, capsys):
    before = _tree(strip)
    rc = main(["resume", str(strip), "--until", "50", "--quiet"])
    _one_line_refusal(capsys, rc, "epifinger resume: ", "preparation folder", "--until")
    assert _tree(strip) == before


def test_bench_refuses_seconds_that_cannot_take_effect(capsys):
    for bad in ("-1", "0", "inf"):
        rc = main(["bench", "--n", "1000", "--seconds", bad])
        _one_line_refusal(capsys, rc, "epifinger bench: ", f"--seconds {float(bad):g}", "> 0")


def test_argparse_errors_are_one_line_in_the_same_form(capsys):
    rc = _rc(["run", "demo", "-o", "x", "--threads", "two"])
    line = _one_line_refusal(capsys, rc, "epifinger run: ", "--threads", "'two'",
                             "epifinger run --help")
    assert "usage" not in line
    rc = _rc(["no-such-command"])
    _one_line_refusal(capsys, rc, "epifinger: ", "no-such-command", "epifinger --help")


def test_run_from_a_strip_refuses_protocol_and_notes_prepare_keys(strip, tmp_path, capsys):
    rc = main(["run", "demo", *SETS, "--from", str(strip), "--protocol", "fill", "-o",
               str(tmp_path / "r")])
    _one_line_refusal(capsys, rc, "epifinger run: ", "--protocol fill", "--from")
    assert not (tmp_path / "r").exists()
    rc = main(["run", "demo", *SETS, "--from", str(strip), "--set", "prepare.density=1.1",
               "-o", str(tmp_path / "r"), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 0 and err == ["epifinger run: note: prepare.density = 1.1 (the strip's: "
                               f"{load('demo').prepare.density!r}) take no effect with --from "
                               "(the strip is prepared already)"]
