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
from epifinger.outdir import (KINDS, OutputRefused, Replacement, check_output, folder_kind,
                              unknown_entries)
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
    rc = main([*argv, "-o", "notes"])  # (not "use --force": it would be refused too)
    _one_line_refusal(capsys, rc, "'notes' holds files epifinger did not write", "notes.txt")
    assert main([*argv, "-o", "r"]) == 0
    rc = main([*argv, "-o", "r"])
    _one_line_refusal(capsys, rc, "'r' exists", "--force")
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
    for folder, kind in ((finished, "run"), (strip, "prepare"), (finished / "strip", "prepare")):
        assert folder_kind(folder) == kind
        assert unknown_entries(folder, kind) == [], folder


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
    # --force replaces only a folder of the command's own kind (a run folder for run)
    for force in (False, True):
        with pytest.raises(OutputRefused, match="is a sweep folder; --force replaces only a "
                                                "run folder"):
            check_output(sweep, "replace", force=force)
    assert check_output(sweep, "replace", force=True, kind="sweep") == sweep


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


# ------------------------------------------------------------------ issue 33, second round
def _fake(folder: Path, kind: str) -> Path:
    """A folder of ``kind`` as epifinger writes it (its marker and a few of its entries)."""
    folder.mkdir(parents=True)
    if kind == "sweep":
        (folder / "spec.json").write_text("{}")
        (folder / "results.csv").write_text("key\n")
        (folder / "runs" / "abc").mkdir(parents=True)
        (folder / "runs" / "abc" / "rows.json").write_text("{}")
    elif kind == "report":
        (folder / "report.json").write_text('{"scale": "tiny"}')
        (folder / "claims.json").write_text("[]")
        (folder / "sweeps" / "s1").mkdir(parents=True)
        (folder / "sweeps" / "s1" / "spec.json").write_text("{}")
    return folder


@pytest.mark.parametrize("command, target, kind", [
    ("run", "sweep", "a sweep folder"),
    ("prepare", "report", "a claims report folder"),
    ("branch", "sweep", "a sweep folder"),
    ("demo", "report", "a claims report folder"),
    ("run", "preparation", "a preparation folder"),
    ("prepare", "run", "a run folder"),
])
def test_force_replaces_only_a_folder_of_the_commands_kind(command, target, kind, user_folder,
                                                          strip, finished, capsys):
    """`run -o SWEEP --force` deleted a whole sweep (and `prepare` a claims report): --force
    replaces only a folder of the kind the command writes."""
    import shutil

    if target == "preparation":
        shutil.copytree(strip, user_folder / "out")
    elif target == "run":
        shutil.copytree(finished, user_folder / "out")
    else:
        _fake(user_folder / "out", target)
    before = _tree(user_folder)
    rc = _rc([*_replacing(strip, finished)[command], "-o", "out", "--force"])
    want = {"prepare": "a preparation folder"}.get(command, "a run folder")
    _one_line_refusal(capsys, rc, f"epifinger {command}: ", f"-o 'out' is {kind}",
                      f"--force replaces only {want}")
    assert _tree(user_folder) == before


@pytest.mark.parametrize("where", ["figures", "fields", "strip", "checkpoint",
                                   "figures/drafts"])
def test_force_refuses_a_users_file_in_a_run_folders_subfolders(where, user_folder, strip,
                                                                capsys):
    """--force looked only at the top level of a run folder: a user's file in its figures/,
    fields/, strip/ or checkpoint/ was deleted with it."""
    argv = ["run", "demo", *SETS, "--from", str(strip), "--quiet"]
    assert main([*argv, "-o", "r"]) == 0
    (user_folder / "r" / where).mkdir(parents=True, exist_ok=True)
    (user_folder / "r" / where / "my_notes.txt").write_text("mine\n")
    before = _tree(user_folder)
    rc = main([*argv, "-o", "r", "--force"])
    named = "figures/drafts/" if where == "figures/drafts" else f"{where}/my_notes.txt"
    _one_line_refusal(capsys, rc, "epifinger run: ", named, "does not know")
    assert _tree(user_folder) == before


def test_a_run_folder_with_its_figures_fields_movie_and_snapshot_is_replaced(finished,
                                                                             tmp_path, capsys):
    """What the analysis commands write into a run folder is all known to the rule: the folder
    stays one that --force replaces."""
    import shutil

    from epifinger.demo import snapshot

    run = tmp_path / "r"
    shutil.copytree(finished, run)
    assert main(["figures", str(run)]) == 0
    assert main(["fields", str(run), "--grid", "4"]) == 0
    assert main(["movie", str(run), "--quiet", "--size", "64", "-o",
                 str(run / "movie_small.gif")]) == 0
    snapshot(run)
    assert unknown_entries(run, "run") == []
    assert main(["run", "demo", *SETS, "--from", str(run), "-o", str(run.with_name("r2")),
                 "--quiet"]) == 0
    capsys.readouterr()


def test_fields_writes_into_a_fields_folder_never_into_a_run_folder(finished, tmp_path,
                                                                    capsys):
    """`fields r2 -o r1` wrote its files at the top of the run folder r1, which `--force` then
    refused as files epifinger does not know; `-o ""` used the default folder."""
    import shutil

    r1 = tmp_path / "r1"
    shutil.copytree(finished, r1)
    before = _tree(r1)
    rc = main(["fields", str(finished), "-o", str(r1)])
    _one_line_refusal(capsys, rc, "epifinger fields: ", "is a run folder",
                      "a fields folder")
    assert _tree(r1) == before
    rc = main(["fields", str(finished), "-o", ""])
    _one_line_refusal(capsys, rc, "epifinger fields: ", "-o ''", "empty")
    assert not (finished / "fields").exists()
    assert main(["fields", str(finished), "-o", str(tmp_path / "f")]) == 0  # a new folder
    assert main(["fields", str(finished), "-o", str(tmp_path / "f"), "--grid", "4"]) == 0
    capsys.readouterr()


def test_movie_file_rules(finished, user_folder, monkeypatch, capsys):
    """movie -o FILE: never directly into the home folder or the root, an empty name says so,
    a run folder gets only a name it holds; --force without -o has no effect: a warning."""
    home = user_folder.parent / "home"
    home.mkdir()
    monkeypatch.setenv("HOME", str(home))
    base = ["movie", str(finished), "--quiet", "--size", "64"]
    before = _tree(user_folder.parent)
    rc = main([*base, "-o", str(home / "m.mp4")])
    _one_line_refusal(capsys, rc, "epifinger movie: ", "directly into the home folder")
    rc = main([*base, "-o", ""])
    line = _one_line_refusal(capsys, rc, "epifinger movie: ", "-o ''", "the name is empty")
    assert "is a folder" not in line
    rc = main([*base, "-o", str(finished / "mine.mp4")])
    _one_line_refusal(capsys, rc, "epifinger movie: ", "is a run folder", "movie*.mp4")
    assert _tree(user_folder.parent) == before
    with pytest.raises(OutputRefused, match="directly into the root of the file system"):
        from epifinger.outdir import check_output_file
        check_output_file("/m.mp4")
    # a file of yours, where you say (the working directory included); the run folder's own
    assert main([*base, "-o", "notes/m.gif"]) == 0 and (user_folder / "notes" / "m.gif").is_file()
    assert main([*base, "-o", "m.gif"]) == 0 and (user_folder / "m.gif").is_file()
    capsys.readouterr()
    try:
        assert main([*base, "--force"]) == 0
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("epifinger movie: warning: --force has no "
                                                   "effect without -o"), err
    finally:
        (finished / "movie_type.mp4").unlink(missing_ok=True)


# every command, with what it needs before an unknown option
_ARGV = {"run": ["demo", "-o", "x"], "prepare": ["demo", "-o", "x"], "resume": ["x"],
         "branch": ["x", "demo", "-o", "y"], "presets": [], "config": ["demo"], "bench": [],
         "demo": [], "analyze": ["x"], "fields": ["x"], "figures": ["x"], "movie": ["x"],
         "compare": ["x", "y"], "stability": ["threshold"], "sweep": ["x.toml"],
         "claims": ["-o", "x"]}


def test_an_unknown_option_is_refused_by_its_command(capsys):
    """`epifinger run ... --bogus` said `epifinger: unrecognized arguments` (the top level)."""
    from epifinger.cli import build_parser
    from test_cli_edges import _walk

    commands = {p[0] for p, _ in _walk(build_parser()) if len(p) == 1}
    assert commands == set(_ARGV)  # (a new command: add it above)
    for cmd, argv in _ARGV.items():
        rc = _rc([cmd, *argv, "--bogus", "7"])
        prog = "stability threshold" if cmd == "stability" else cmd  # (a command of a command)
        _one_line_refusal(capsys, rc, f"epifinger {prog}: unrecognized arguments: --bogus 7 "
                                      f"(epifinger {prog} --help)")


def test_sweep_and_claims_refusals_name_the_command_once(user_folder, tmp_path, capsys):
    spec = tmp_path / "spec.toml"
    spec.write_text('base = "demo"\nuntil = 2.0\nroot_seed = 1\nmetrics = ["cells"]\n'
                    'times = [2.0]\n')
    rc = _rc(["sweep", str(spec), "-o", "notes", "--quiet"])
    line = _one_line_refusal(capsys, rc, "epifinger sweep: -o 'notes' holds files")
    assert line.count("epifinger sweep:") == 1
    rc = _rc(["claims", "--scale", "tiny", "-o", "notes"])
    line = _one_line_refusal(capsys, rc, "epifinger claims: -o 'notes' holds files")
    assert line.count("epifinger claims:") == 1
    for cmd in (["claims", "--scale", "tiny"], ["sweep", str(spec)]):
        rc = _rc([*cmd, "-o", ""])
        line = _one_line_refusal(capsys, rc, f"epifinger {cmd[0]}: ", "''", "the name is empty")
        assert "working directory" not in line
    assert sorted(p.name for p in user_folder.iterdir()) == ["data.csv", "notes"]


def test_notes_and_warnings_carry_the_commands_name(capsys):
    assert main(["config", "demo", "--set", "leader.enabled=false", "--set",
                 "leader.m_max=5.0"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("epifinger config: warning: --set leader.m_max")
    load("demo", ["leader.enabled=false", "leader.m_max=5.0"])  # outside a command
    assert capsys.readouterr().err.startswith("epifinger: warning: --set leader.m_max")


def test_run_from_a_strip_notes_a_density_below_the_start_density(strip, tmp_path, capsys):
    """`run --from p1 --set prepare.density=0.5` was refused for prepare.start_density, a key
    of the preparation that cannot act on a prepared strip: it is noted like the others."""
    start = load("demo").prepare.start_density
    rc = main(["run", "demo", *SETS, "--from", str(strip), "--set", "prepare.density=0.5",
               "-o", str(tmp_path / "r"), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 0 and len(err) == 1, err
    assert err[0].startswith("epifinger run: note: prepare.density = 0.5") and "--from" in err[0]
    # preparing with it is still refused, and writes nothing
    rc = main(["prepare", "demo", *SETS, "--set", "prepare.density=0.5", "-o",
               str(tmp_path / "p")])
    _one_line_refusal(capsys, rc, "epifinger prepare: ", f"prepare.start_density = {start}",
                      "prepare.density = 0.5")
    assert not (tmp_path / "p").exists()


def test_an_interrupted_run_says_how_to_go_on(capsys):
    from epifinger.cli import _report
    from epifinger.runner import RunResult

    assert _report(RunResult(Path("my run"), "interrupted", 10, 0.5, 4, 5), quiet=False) == 130
    out = capsys.readouterr().out.strip()
    assert out.startswith("my run: interrupted after 10 steps")
    assert out.endswith("; `epifinger resume 'my run'` goes on")


@pytest.mark.parametrize("target", ["notes", "", "."])
def test_stability_figures_follows_the_output_rule(target, user_folder, capsys):
    """`stability figures -o DIR` wrote its files into any folder, the working directory too."""
    before = _tree(user_folder)
    rc = _rc(["stability", "figures", "-o", target])
    _one_line_refusal(capsys, rc, "epifinger stability figures: ",
                      {"notes": "did not write", "": "empty", ".": "working directory"}[target])
    assert _tree(user_folder) == before
