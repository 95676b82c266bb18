"""Configuration: validation, error messages, presets, TOML round trips, the command line."""

import json
import math
import subprocess
import sys

import pytest
from hypothesis import given, settings, strategies as st

from epifinger.cli import main
from epifinger.io.config import load, parse_override, presets, to_toml
from epifinger.params import SECTIONS, Config, ConfigError

from helpers import REGULAR_ONLY


def cli(*args):
    return subprocess.run([sys.executable, "-m", "epifinger.cli", *args], capture_output=True,
                          text=True)


def test_presets_listed_with_descriptions(capsys):
    assert {"demo", "paper"} <= set(presets())
    assert main(["presets"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == len(presets())
    assert all(len(line.split(None, 1)) == 2 for line in out)


@pytest.mark.parametrize("name", sorted(presets()))
def test_config_prints_toml_that_resolves_to_the_same_config(name, tmp_path, capsys):
    assert main(["config", name]) == 0
    text = capsys.readouterr().out
    p = tmp_path / "c.toml"
    p.write_text(text)
    assert load(p) == load(name)
    assert "[run]" in text and "seed =" in text and "[t0]" in text  # commented with units


def test_overrides_and_preset_in_file(tmp_path):
    cfg = load("demo", ["run.seed=11", "box.periodic_x=true", 'prepare.protocol="proliferate"',
                        "prepare.protocol=fill", "cell.k_div=1e-3"])
    assert cfg.run.seed == 11 and cfg.box.periodic_x and cfg.prepare.protocol == "fill"
    assert cfg.cell.k_div == 1e-3
    p = tmp_path / "mine.toml"
    p.write_text('preset = "demo"\n[run]\nseed = 5\n')
    c = load(p)
    assert c.run.seed == 5 and c.box.width == load("demo").box.width
    assert parse_override("output.interval=2") == ("output", "interval", 2)


@pytest.mark.parametrize("sets,needle", [
    (["run.sed=1"], "unknown key run.sed"),
    (["runn.seed=1"], "unknown section [runn]"),
    (["run.dt=-1"], "run.dt = -1.0 is out of range: must be a number > 0.0"),
    (["run.dt=0.5"], "run.dt = 0.5 is out of range"),
    (["run.seed=1.5"], "run.seed = 1.5: must be an integer >= 0"),
    (["run.seed=abc"], "run.seed = 'abc'"),
    (["box.periodic_x=1"], "box.periodic_x = 1: must be true or false"),
    (["prepare.protocol=grow"], "prepare.protocol = 'grow': must be one of 'fill', 'proliferate'"),
    (["box.strip_height=80"], "box.strip_height = 80.0 must be < box.height"),
    (["run.dt"], "expected section.key=value"),
    (["adhesion.R_cc_min=2.0"], "adhesion.R_cc_min = 2.0 must be <= adhesion.R_cc_max"),
    (["prepare.start_density=0.9", "prepare.density=0.8"],
     "prepare.start_density = 0.9 must be <= prepare.density = 0.8"),
])
def test_bad_values_name_key_and_allowed_range(sets, needle):
    with pytest.raises(ConfigError) as e:
        load("demo", sets)
    assert needle in str(e.value)
    assert "\n" not in str(e.value)


def test_cli_bad_input_exits_2_with_one_line_and_no_traceback(tmp_path):
    r = cli("run", "demo", "-o", str(tmp_path / "o"), "--set", "run.dt=-1")
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "run.dt" in r.stderr
    assert "Traceback" not in r.stderr
    r = cli("run", str(tmp_path / "missing.toml"), "-o", str(tmp_path / "o"))
    assert r.returncode == 2 and "not found" in r.stderr
    bad = tmp_path / "bad.toml"
    bad.write_text("[run\nseed = = 3\n")
    r = cli("run", str(bad), "-o", str(tmp_path / "o"))
    assert r.returncode == 2 and "not valid TOML" in r.stderr and "Traceback" not in r.stderr
    r = cli("run", "nosuchpreset", "-o", str(tmp_path / "o"))
    assert r.returncode == 2 and "neither a preset" in r.stderr
    r = cli("run", "demo", "-o", str(tmp_path / "o"), "--from", str(tmp_path / "nostrip"))
    assert r.returncode == 2 and "no prepared strip" in r.stderr


def test_existing_output_is_not_overwritten_without_force(tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    (out / "keep.txt").write_text("precious")
    r = cli("prepare", "demo", "-o", str(out), "--set", "prepare.relax_time=0.5", "--quiet")
    assert r.returncode == 2 and "--force" in r.stderr
    assert (out / "keep.txt").read_text() == "precious"
    # --force replaces only what epifinger wrote: a user's file is never deleted
    r = cli("prepare", "demo", "-o", str(out), "--set", "prepare.relax_time=0.5", "--quiet",
            "--force")
    assert r.returncode == 2 and "keep.txt" in r.stderr
    assert (out / "keep.txt").read_text() == "precious"
    out = tmp_path / "p"
    for force in ((), ("--force",)):  # written, then replaced
        r = cli("prepare", "demo", "-o", str(out), "--set", "prepare.relax_time=0.5", "--quiet",
                *force)
        assert r.returncode == 0, r.stderr
    assert (out / "strip.npz").exists()
    s = json.loads((out / "summary.json").read_text())
    for key in ("seed", "version", "steps", "wall_time_s", "particle_steps_per_s", "cells_start",
                "cells_end", "exit_reason"):
        assert key in s
    # the demo preset fills at the steady density (no growth) and relaxes for 0.5 t0, at the
    # presets' prepare.dt = 0.0025
    assert s["exit_reason"] == "completed" and s["steps"] == round(0.5 / 0.0025)
    d = s["diagnostics"]
    assert d["neighbour_builds"] >= 1 and d["deferred_divisions"] == 0 and d["capped_steps"] == 0
    assert d["limited_steps"] == 0  # engine.step_limit is off by default


def test_resolved_config_is_written_to_the_output_folder(tmp_path):
    out = tmp_path / "o"
    r = cli("prepare", "demo", "-o", str(out), "--quiet", "--set", "prepare.relax_time=0.5",
            "--set", "run.seed=42")
    assert r.returncode == 0, r.stderr
    assert load(out / "config.toml") == load("demo", ["prepare.relax_time=0.5", "run.seed=42"])


# --------------------------------------------------------------------------- property-based
def _valid_value(meta):
    t = meta["type"]
    if t is bool:
        return st.booleans()
    if t is str:
        return st.sampled_from(meta["choices"])
    lo = meta["lo"] if meta["lo"] is not None else -1e6
    hi = meta["hi"] if meta["hi"] is not None else 1e6
    if t is int:
        return st.integers(int(math.ceil(lo)), int(min(hi, 2**31)))
    return st.floats(lo, hi, exclude_min=meta["lo_open"], exclude_max=meta["hi_open"],
                     allow_nan=False, allow_infinity=False)


FIELDS = [(s, f) for s, cls in SECTIONS.items() for f in cls.__dataclass_fields__.values()
          if (s, f.name) not in {("box", "strip_height"), ("box", "height"), ("box", "width"),
                                 ("adhesion", "R_cc_min"), ("adhesion", "R_cc_max"),
                                 ("cell", "division_radius"), ("cell", "division_min_radius"),
                                 ("cell", "core"), ("cell", "l_core"),  # daughters outside
                                 ("engine", "max_displacement"),  # above step_limit
                                 ("prepare", "density"), ("prepare", "start_density"),
                                 ("cable", "link_max"), ("cable", "break_length"),
                                 ("cable", "R"),
                                 ("engine", "step_limit")}]  # below max_displacement


@settings(max_examples=150, deadline=None)
@given(st.data())
def test_valid_values_round_trip_through_toml(data):
    sec, f = data.draw(st.sampled_from(FIELDS))
    value = data.draw(_valid_value(f.metadata))
    cfg = Config().replace(**{sec: {f.name: value}})
    assert getattr(getattr(cfg, sec), f.name) == value
    assert Config.from_dict(__import__("tomllib").loads(to_toml(cfg))) == cfg


@settings(max_examples=150, deadline=None)
@given(st.data())
def test_out_of_range_values_are_rejected_naming_the_key(data):
    numeric = [(s, f) for s, f in FIELDS if f.metadata["type"] in (int, float)
               and (f.metadata["lo"] is not None or f.metadata["hi"] is not None)]
    sec, f = data.draw(st.sampled_from(numeric))
    m = f.metadata
    options = []
    if m["lo"] is not None:
        options.append(m["lo"] - data.draw(st.floats(1e-3, 1e3)) if not m["lo_open"] else m["lo"])
    if m["hi"] is not None:
        options.append(m["hi"] + data.draw(st.floats(1e-3, 1e3)) if not m["hi_open"] else m["hi"])
    bad = data.draw(st.sampled_from(options))
    if m["type"] is int:
        bad = int(math.floor(bad)) if bad < (m["lo"] or 0) else int(math.ceil(bad))
    with pytest.raises(ConfigError, match=f"{sec}.{f.name}"):
        Config().replace(**{sec: {f.name: bad}})


@settings(max_examples=100, deadline=None)
@given(st.from_regex(r"[A-Za-z_][A-Za-z0-9_]{0,11}", fullmatch=True))  # identifiers, drawn
# directly (filtering random text for identifiers tripped hypothesis's filter health check)
def test_unknown_keys_are_rejected(key):
    if key in Config().run.to_dict():
        return
    with pytest.raises(ConfigError, match=f"unknown key run.{key}"):
        Config.from_dict({"run": {key: 1}})


def test_bad_paths_and_files_give_one_line_and_exit_2(tmp_path):
    afile = tmp_path / "afile"
    afile.write_text("x")
    r = cli("run", "demo", "-o", str(afile), "--force")
    assert r.returncode == 2 and "is a file" in r.stderr and "Traceback" not in r.stderr
    r = cli("run", "demo", "-o", "/proc/no/such/dir")
    assert r.returncode == 2 and "cannot create" in r.stderr and "Traceback" not in r.stderr
    r = cli("run", "demo", "-o", str(tmp_path / "o"), "--until", "-5")
    assert r.returncode == 2 and "run.until" in r.stderr
    r = cli("bench", "--threads", "0", "--n", "1000")
    assert r.returncode == 2 and "--threads" in r.stderr
    strip = tmp_path / "s"
    r = cli("prepare", "demo", "-o", str(strip), "--quiet", "--set", "prepare.relax_time=0.5")
    assert r.returncode == 0, r.stderr
    r = cli("run", "demo", "-o", str(strip), "--from", str(strip), "--force")
    # (a preparation folder is replaced only by prepare: the strip a run starts from is kept)
    assert r.returncode == 2 and "is a preparation folder" in r.stderr
    assert (strip / "strip.npz").exists()
    (strip / "checkpoint" / "state.npz").write_bytes(b"not a zip")
    r = cli("resume", str(strip))
    assert r.returncode == 2 and "unreadable" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.parametrize("bad", ['"twelve"', "[1, 2]", "nan"])
def test_a_bad_value_in_a_file_is_refused_even_when_an_option_overrides_it(tmp_path, bad):
    p = tmp_path / "c.toml"
    p.write_text(f'preset = "demo"\n[run]\nuntil = {bad}\n')
    r = cli("run", str(p), "--until", "5", "-o", str(tmp_path / "o"))
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "run.until" in r.stderr
    with pytest.raises(ConfigError, match="run.until"):
        load(p, ["run.until=5.0"])


def test_presets_name_their_base_and_sN_share_the_paper_strip():
    from epifinger.runner import preparation_config
    paper = load("paper")
    for k in range(1, 8):
        c = load(f"s{k}")
        same = {k: v for k, v in c.prepare.to_dict().items() if k != "dt"}
        assert c.box == paper.box and same == {k: v for k, v in paper.prepare.to_dict().items()
                                               if k != "dt"}
        # with the hard core every preset prepares and runs at dt = 0.0025 (docs/TIMESTEP.md)
        assert preparation_config(c).run.dt == preparation_config(paper).run.dt == 0.0025
        assert c.run.dt == paper.run.dt == 0.0025
    assert load("s1").leader.enabled and load("s1").cable.enabled
    assert not load("s2").leader.enabled and not load("s3").cable.enabled
    assert not load("s6").graded.enabled and load("s6").leader.enabled
    assert [e.action for e in load("s5").events] == ["remove_leaders", "stop_leaders",
                                                      "remove_cable"]
    assert [e.at for e in load("s4").events] == [610.0, 610.0]


def test_events_round_trip_through_toml_and_bad_events_are_refused(tmp_path):
    c = load("s5")
    assert Config.from_dict(__import__("tomllib").loads(to_toml(c))) == c
    p = tmp_path / "e.toml"
    p.write_text('preset = "s1"\n[[events]]\nat = 5.0\naction = "explode"\n')
    with pytest.raises(ConfigError, match="events.action"):
        load(p)
    p.write_text('preset = "s1"\n[[events]]\nat = 5.0\naction = "forbid_leaders"\n')
    with pytest.raises(ConfigError, match="radius"):
        load(p)


def test_resume_of_a_finished_run_says_it_is_complete(tmp_path):
    out = tmp_path / "o"
    r = cli("run", "demo", "-o", str(out), "--quiet", "--set", "prepare.relax_time=0.5",
            "--set", "run.until=0.5", *[a for o in REGULAR_ONLY for a in ("--set", o)])
    assert r.returncode == 0, r.stderr
    r = cli("resume", str(out))
    assert r.returncode == 2 and "is complete" in r.stderr and "--until" in r.stderr
    r = cli("resume", str(out), "--until", "0.2")
    assert r.returncode == 2 and "--until 0.2" in r.stderr


def test_base_of_and_base_note(tmp_path):
    from epifinger.io.config import base_note, base_of, to_toml

    bare = tmp_path / "bare.toml"
    bare.write_text("[box]\nwidth = 30.0\n")
    named = tmp_path / "named.toml"
    named.write_text('preset = "s1"\n[box]\nwidth = 30.0\n')
    full = tmp_path / "full.toml"
    full.write_text(to_toml(load(str(bare))))
    assert base_of("paper") == "preset paper" and base_note("paper") is None
    assert base_of(named) == "preset s1" and base_note(named) is None
    assert base_of(bare) == "the built-in defaults"
    note = base_note(bare)
    assert note and "names no preset" in note and "box.strip_height = 15.0" in note
    assert base_note(full) is None  # every key set: the base does not matter
    assert load(str(full)) == load(str(bare))
