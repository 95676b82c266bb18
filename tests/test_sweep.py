"""Sweeps on Dask: tasks, seeds, skipping finished runs, a killed worker, errors, the CLI."""

from __future__ import annotations

import json
import os
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from epifinger.cli import main
from epifinger.io.config import load
from epifinger.params import ConfigError
from epifinger.runner import prepare
from epifinger.sweep import METRICS, load_spec, parse_spec, replicate_seeds, run_sweep

SMALL = ["box.width=20.0", "box.height=30.0", "box.strip_height=8.0", "prepare.relax_time=2.0",
         "output.interval=1.0", "output.checkpoint_interval=2.0", "run.dt=0.01",
         "prepare.dt=0.0", "boundary.enabled=false", "cable.enabled=false"]  # stable at dt 0.01
METRIC_NAMES = ["front_std", "finger_length", "mean_speed", "cells"]


@pytest.fixture(scope="module")
def strip(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "strip"
    prepare(load("demo", SMALL), out, quiet=True)
    return out


@pytest.fixture(scope="module")
def cluster():
    from distributed import Client

    from epifinger.sweep.driver import local_cluster

    c = local_cluster(2)
    client = Client(c)
    yield client
    client.close()
    c.close()


def spec_dict(strip, until=6.0, **kw):
    d = {"base": "demo", "from": str(strip), "until": until, "replicates": 2,
         "root_seed": 20261213, "metrics": METRIC_NAMES, "times": [until],
         "set": SMALL, "grid": {"leader.m_max": [2.5, 4.5]}}
    d.update(kw)
    return d


def test_seed_derivation_is_pinned():
    # SeedSequence(root).spawn(n)[r].generate_state(1, uint32)[0] with the top bit cleared
    assert replicate_seeds(20261213, 3) == [369703956, 1944307185, 1051862449]
    assert replicate_seeds(20261213, 2) == replicate_seeds(20261213, 3)[:2]
    assert replicate_seeds(1, 2) != replicate_seeds(2, 2)


def test_tiny_sweep_gives_one_row_per_point_and_seed_and_reruns_nothing(strip, cluster,
                                                                       tmp_path):
    spec = parse_spec(spec_dict(strip))
    res = run_sweep(spec, tmp_path / "sw", client=cluster, quiet=True)
    df = res.table
    assert len(df) == 4 and res.ran == 4 and res.failed == 0
    assert sorted(df["leader.m_max"]) == [2.5, 2.5, 4.5, 4.5]
    assert set(df["seed"]) == set(replicate_seeds(20261213, 2))
    assert df["key"].nunique() == 4 and (df["error"].fillna("") == "").all()
    assert (df["cells"] > 50).all() and np.isfinite(df["front_std"]).all()
    for name in ("results.csv", "results.parquet", "results.nc"):
        assert (tmp_path / "sw" / name).is_file()
    import pandas as pd
    import xarray as xr
    back = pd.read_parquet(tmp_path / "sw" / "results.parquet")
    assert back["seed"].tolist() == df["seed"].tolist()
    ds = xr.open_dataset(tmp_path / "sw" / "results.nc")
    assert dict(ds.sizes) == {"leader.m_max": 2, "replicate": 2, "time": 1}
    np.testing.assert_allclose(ds["cells"].values.ravel(), df["cells"].to_numpy(float))
    ds.close()
    # every run folder is an ordinary run folder
    run0 = tmp_path / "sw" / "runs" / df["key"][0] / "run"
    assert json.loads((run0 / "summary.json").read_text())["exit_reason"] == "completed"

    stamps = {p: p.stat().st_mtime_ns for p in (tmp_path / "sw" / "runs").glob("*/rows.json")}
    again = run_sweep(spec, tmp_path / "sw", client=cluster, quiet=True)
    assert again.ran == 0 and again.skipped == 4
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps
    assert again.table.equals(df)


def _kill_when(out: Path, ready, killed: dict, timeout=90.0):
    """Kill -9 the worker of the first task folder for which ``ready(folder)`` holds."""
    deadline = time.time() + timeout
    while time.time() < deadline and not killed:
        for task in out.glob("runs/*/task.json"):
            folder = task.parent
            if ready(folder) and not (folder / "rows.json").exists():
                try:
                    pid = json.loads(task.read_text())["pid"]
                except (ValueError, KeyError):
                    continue
                os.kill(pid, signal.SIGKILL)
                killed.update(pid=pid, folder=folder)
                return
        time.sleep(0.01)


def _checkpointed(folder):
    return (folder / "run" / "checkpoint" / "state.npz").is_file()


def _strip_copied_no_checkpoint(folder):
    return (folder / "run" / "strip" / "strip.npz").is_file() and not _checkpointed(folder)


@pytest.fixture(scope="module")
def reference(strip, cluster, tmp_path_factory):
    d = spec_dict(strip, until=60.0, times=[30.0, 60.0])
    out = tmp_path_factory.mktemp("ref") / "ref"
    res = run_sweep(parse_spec(d), out, client=cluster, quiet=True)
    assert len(res.table) == 8 and res.failed == 0
    return d, out


@pytest.mark.parametrize("ready", [_checkpointed, _strip_copied_no_checkpoint],
                         ids=["after-a-checkpoint", "before-the-first-checkpoint"])
def test_a_killed_worker_changes_nothing(reference, cluster, tmp_path, ready):
    d, ref = reference
    out = tmp_path / "killed"
    killed = {}
    th = threading.Thread(target=_kill_when, args=(out, ready, killed))
    th.start()
    res = run_sweep(parse_spec(d), out, client=cluster, quiet=True)
    th.join()
    assert killed, "no worker was killed mid-run"
    timing = json.loads((killed["folder"] / "timing.json").read_text())
    assert timing["pid"] != killed["pid"]  # the task was done again, by another process
    assert len(res.table) == 8 and res.unfinished == 0
    assert (out / "results.csv").read_bytes() == (ref / "results.csv").read_bytes()
    # the strip of the killed run is still the given one (not prepared anew)
    strip = Path(d["from"])
    assert ((killed["folder"] / "run" / "strip" / "strip.npz").read_bytes()
            == (strip / "strip.npz").read_bytes())


def test_a_killed_client_then_a_rerun_gives_the_same_table(reference, tmp_path):
    import subprocess
    import sys

    d, ref = reference
    spec = tmp_path / "spec.toml"
    spec.write_text(_toml(dict(d, workers=2)))
    out = tmp_path / "sw"
    cmd = [sys.executable, "-m", "epifinger.cli", "sweep", str(spec), "-o", str(out), "--quiet"]
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                         start_new_session=True)
    deadline = time.time() + 120
    while time.time() < deadline and not any(
            _checkpointed(f.parent) for f in out.glob("runs/*/task.json")):
        time.sleep(0.05)
    os.killpg(p.pid, signal.SIGKILL)  # the client and its workers, as a killed terminal would
    p.wait()
    assert not (out / "results.csv").exists()
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert (out / "results.csv").read_bytes() == (ref / "results.csv").read_bytes()


def test_a_rerun_with_another_metric_measures_again_without_running(reference, cluster,
                                                                    tmp_path):
    import shutil

    d, ref = reference
    out = tmp_path / "sw"
    shutil.copytree(ref, out)
    runs = sorted(out.glob("runs/*/run/trajectory.gsd"))
    stamps = {p: p.stat().st_mtime_ns for p in runs}
    res = run_sweep(parse_spec(dict(d, metrics=METRIC_NAMES + ["leaders"])), out,
                    client=cluster, quiet=True)
    assert "leaders" in res.table and res.table["leaders"].notna().all()
    assert {p: p.stat().st_mtime_ns for p in runs} == stamps  # measured, not run again
    res = run_sweep(parse_spec(dict(d, times=[30.0])), out, client=cluster, quiet=True)
    assert sorted(set(res.table["time"])) == [30.0] and res.ran == 0
    # rows measured by another version of the analysis are measured again, not reused
    from epifinger.analysis import ANALYSIS_VERSION

    rows = sorted(out.glob("runs/*/rows.json"))
    assert all(json.loads(p.read_text())["analysis_version"] == ANALYSIS_VERSION for p in rows)
    old = json.loads(rows[0].read_text())
    forged = dict(old, analysis_version=ANALYSIS_VERSION - 1,
                  rows=[dict(r, cells=-1) for r in old["rows"]])
    rows[0].write_text(json.dumps(forged))
    res = run_sweep(parse_spec(dict(d, times=[30.0])), out, client=cluster, quiet=True)
    assert (res.table["cells"] > 0).all()
    assert json.loads(rows[0].read_text())["analysis_version"] == ANALYSIS_VERSION
    assert {p: p.stat().st_mtime_ns for p in runs} == stamps  # measured, not run again


def test_a_failed_point_is_a_row_with_its_error(strip, cluster, tmp_path):
    import pandas as pd

    d = spec_dict(strip, until=2.0, times=[2.0], replicates=1)
    del d["grid"]  # with boundary cells, dt = 0.1 blows up within a few steps
    # (the step limit off there: with it the blow-up is a run of shortened moves)
    d["points"] = [{"run.dt": 0.01},
                   {"run.dt": 0.1, "boundary.enabled": True, "engine.step_limit": 0.0}]
    res = run_sweep(parse_spec(d), tmp_path / "sw", client=cluster, quiet=True)
    df = res.table
    assert len(df) == 2 and res.failed == 1
    bad = df[df["run.dt"] == 0.1].iloc[0]
    assert bad["error"].startswith("blow-up") and pd.isna(bad["cells"])  # a count: <NA>
    good = df[df["run.dt"] == 0.01].iloc[0]
    assert good["error"] == "" and good["cells"] > 50


def _toml(d: dict) -> str:
    """A spec dict as TOML: scalars and lists (JSON's syntax is TOML's), then the tables."""
    lines = [f"{k} = {json.dumps(v)}" for k, v in d.items() if not isinstance(v, dict)]
    for k, v in d.items():
        if isinstance(v, dict):
            lines += [f"[{k}]"] + [f"{json.dumps(kk)} = {json.dumps(vv)}" for kk, vv in v.items()]
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("change, words", [
    ({"colour": 1}, "unknown key 'colour'"),
    ({"metrics": ["front_std", "beauty"]}, "unknown metric 'beauty'"),
    ({"grid": {}}, "grid is empty"),
    ({"grid": {"leader.m_max": []}}, "'leader.m_max' must be a non-empty list"),
    ({"grid": {"leader.m_max": [-1.0]}}, "leader.m_max"),
    ({"grid": {"leader.nonsense": [1.0]}}, "leader.nonsense"),
    ({"replicates": 0}, "replicates = 0"),
    ({"times": [100.0]}, "after until"),
    ({"grid": None, "points": [{"leader.m_max": 2.5}, {"leader.m_max": -2.0}]},
     "point 1 .*leader.m_max"),
    ({"grid": None, "points": [{"leader.m_max": 2.5}, {"leader.m_max": 2.5}]},
     "points 0 and 1 are the same run"),
    ({"set": SMALL + ["cell.xi=-1.0"]}, "cell.xi"),
    ({"grid": {"run.until": [5.0, 6.0]}}, "sets run.until"),
    ({"slurm": {"jobs": 0}}, "slurm.jobs"),
])
def test_bad_spec_names_the_key_before_anything_runs(strip, tmp_path, change, words):
    d = spec_dict(strip)
    d.update(change)
    d = {k: v for k, v in d.items() if v is not None}
    with pytest.raises(ConfigError, match=words.replace("(", r"\(")):
        spec = parse_spec(d)
        run_sweep(spec, tmp_path / "sw", quiet=True)
    assert not (tmp_path / "sw").exists()


def test_cli_lists_metrics_and_refuses_a_bad_spec(tmp_path, capsys):
    assert main(["sweep", "--metrics"]) == 0
    out = capsys.readouterr().out
    for name in METRICS:
        assert name in out
    for name in ("front_std", "finger_length", "finger_width", "f30"):
        assert name in METRICS
    bad = tmp_path / "bad.toml"
    bad.write_text('base = "s1"\nroot_seed = 1\nmetrics = ["front_std"]\n[grid]\n')
    assert main(["sweep", str(bad), "-o", str(tmp_path / "sw")]) == 2
    assert "grid is empty" in capsys.readouterr().err
    assert not (tmp_path / "sw").exists()


def test_a_bad_slurm_option_fails_before_any_folder(strip, tmp_path):
    d = spec_dict(strip, slurm={"walltime": "soon"})
    with pytest.raises(ConfigError, match="walltime"):
        run_sweep(parse_spec(d), tmp_path / "sw", slurm=True, quiet=True)
    assert not (tmp_path / "sw").exists()


def test_an_event_after_until_is_refused(strip, tmp_path):
    cfg = tmp_path / "s4.toml"
    cfg.write_text('preset = "demo"\n[[events]]\nat = 8.0\naction = "remove_leaders"\n')
    d = spec_dict(strip, base=str(cfg))
    with pytest.raises(ConfigError,
                       match=r"events\[0\]\.at = 8 \(remove_leaders\) is after run\.until = 6"):
        parse_spec(d).tasks(tmp_path / "sw")


def test_slurm_dry_run_prints_the_job_script(tmp_path, capsys):
    spec = tmp_path / "s.toml"
    spec.write_text('base = "s1"\nroot_seed = 1\nreplicates = 3\nmetrics = ["front_std"]\n'
                    '[grid]\n"leader.m_max" = [2.5, 3.5]\n'
                    '[slurm]\nqueue = "short"\nwalltime = "01:00:00"\njobs = 4\n')
    assert main(["sweep", str(spec), "--slurm", "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "#SBATCH" in out and "-p short" in out and "01:00:00" in out
    assert "export NUMBA_NUM_THREADS=1" in out and "6 runs" in out
    assert "--lifetime 3300s" in out  # workers retire 5 min before the walltime


def test_spec_file_round_trip(strip, tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(f'base = "demo"\nfrom = "{strip}"\nreplicates = 2\nroot_seed = 5\n'
                 'metrics = ["cells"]\n[[points]]\n"leader.m_max" = 2.5\n'
                 '[[points]]\n"leader.m_max" = 3.5\n"graded.R_LC" = 8.0\n')
    spec = load_spec(p)
    tasks = spec.tasks(tmp_path / "sw")
    assert len(tasks) == 4 and len({t.key for t in tasks}) == 4
    assert [t.overrides for t in tasks[2:]] == [{"leader.m_max": 3.5, "graded.R_LC": 8.0}] * 2
    assert spec.tasks(tmp_path / "sw") == tasks  # keys are stable
    assert load(spec.base).run.seed not in {t.seed for t in tasks}


@pytest.mark.parametrize("name, grid", [("dt_convergence", True), ("phase_diagram", True),
                                        ("phase_diagram_demo", True), ("demo_seeds", False),
                                        ("core_readings_s1", False), ("core_readings_s6", False)])
def test_the_study_specs_are_valid(name, grid):
    root = Path(__file__).resolve().parents[1]
    spec = load_spec(root / "studies" / f"{name}.toml")
    assert spec.is_grid == grid and spec.replicates >= 2
    for p in spec.points:  # every point resolves to a valid config
        sets = list(spec.sets) + [f"{k}={v!r}" for k, v in p.items()]
        load(spec.base, sets)


# --------------------------------------------------------------------------- edges (issue 20)
def _fake_strip(folder: Path) -> Path:
    """A folder that passes for a prepared strip (``from`` only needs its strip.npz)."""
    folder.mkdir(parents=True)
    (folder / "strip.npz").write_bytes(b"not a real strip")
    return folder


def test_a_relative_from_is_relative_to_the_spec_file(tmp_path, monkeypatch):
    strip = _fake_strip(tmp_path / "studies" / "out" / "strip")
    spec = tmp_path / "studies" / "s.toml"
    spec.write_text('base = "demo"\nfrom = "out/strip"\nroot_seed = 1\nmetrics = ["cells"]\n')
    for cwd in (tmp_path, tmp_path / "studies", strip):  # wherever the command runs
        monkeypatch.chdir(cwd)
        s = load_spec(os.path.relpath(spec, cwd))
        assert Path(s.from_dir).resolve() == strip
        (task,) = s.tasks(tmp_path / "sw")
        assert task.from_dir == str(strip)
    # an absolute from stays as it is; a dict spec (the API) keeps the current folder
    spec.write_text(f'base = "demo"\nfrom = "{strip}"\nroot_seed = 1\nmetrics = ["cells"]\n')
    assert load_spec(spec).from_dir == str(strip)
    monkeypatch.chdir(tmp_path / "studies")
    d = {"base": "demo", "from": "out/strip", "root_seed": 1, "metrics": ["cells"]}
    assert parse_spec(d).tasks(tmp_path / "sw")[0].from_dir == str(strip)


@pytest.mark.parametrize("name", ["dt_convergence", "phase_diagram", "phase_diagram_demo",
                                  "demo_seeds"])
def test_the_study_specs_start_from_the_strip_their_comment_prepares(name, tmp_path,
                                                                     monkeypatch):
    root = Path(__file__).resolve().parents[1]
    path = root / "studies" / f"{name}.toml"
    monkeypatch.chdir(tmp_path)  # not the repository root: the spec's folder counts
    spec = load_spec(path)
    prep = next(line for line in path.read_text().splitlines()
                if line.startswith("#") and "epifinger prepare" in line)
    target = prep.split(" -o ")[1].split()[0]  # the README/comment runs it at the repo root
    assert Path(spec.from_dir) == root / target


def test_a_misspelt_slurm_key_is_one_line_naming_it(tmp_path, capsys):
    d = {"base": "demo", "root_seed": 1, "metrics": ["cells"],
         "slurm": {"queu": "short", "jobs": 2}}
    with pytest.raises(ConfigError) as e:
        parse_spec(d, source="s.toml")
    msg = str(e.value)
    assert "\n" not in msg and "'queu'" in msg and "did you mean 'queue'" in msg
    assert "allowed: " in msg and "walltime" in msg and "jobs" in msg
    assert "job_kwargs" not in msg and "job_cls" not in msg  # no internal arguments
    d["slurm"] = {"queue": "short", "account": "me", "job_script_prologue": [], "jobs": 2}
    parse_spec(d)  # the real keywords pass
    spec = tmp_path / "s.toml"
    spec.write_text('base = "demo"\nroot_seed = 1\nmetrics = ["cells"]\n'
                    '[slurm]\nwaltime = "01:00:00"\n')
    for argv in (["--slurm", "--dry-run"], ["--slurm", "-o", str(tmp_path / "sw")]):
        assert main(["sweep", str(spec), *argv]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("epifinger sweep: ")
        assert "'waltime'" in err[0] and "'walltime'" in err[0]
    assert not (tmp_path / "sw").exists()


# ------------------------------------------------------------ the tables' columns (issue 20)
def test_the_tables_have_integer_counts_units_and_documented_columns(strip, cluster, tmp_path):
    import pandas as pd
    import pyarrow.parquet as pq
    import xarray as xr

    from epifinger.sweep.driver import _dataset

    d = spec_dict(strip, until=2.0, times=[2.0], replicates=1,
                  metrics=["front_std", "cells", "leaders", "mean_speed"])
    del d["grid"]  # with boundary cells, dt = 0.1 blows up within a few steps
    # (the step limit off there: with it the blow-up is a run of shortened moves)
    d["points"] = [{"run.dt": 0.01},
                   {"run.dt": 0.1, "boundary.enabled": True, "engine.step_limit": 0.0}]
    spec = parse_spec(d)
    df = run_sweep(spec, tmp_path / "sw", client=cluster, quiet=True).table
    ints = ["point", "replicate", "seed"]
    assert all(df[c].dtype == np.int64 for c in ints)
    assert str(df["cells"].dtype) == str(df["leaders"].dtype) == "Int64"
    assert df["front_std"].dtype == df["frame_time"].dtype == np.float64
    good, bad = df.iloc[0], df.iloc[1]
    assert good["cells"] > 50 and good["leaders"] == 0 and pd.isna(bad["cells"])
    assert good["frame_time"] == 2.0

    # csv: integers without a decimal point, an empty field where a failed run gave none
    csv = (tmp_path / "sw" / "results.csv").read_text().splitlines()
    head = csv[0].split(",")
    row0, row1 = (dict(zip(head, line.split(","))) for line in csv[1:3])
    assert row0["cells"] == str(good["cells"]) and "." not in row0["cells"]
    assert row0["seed"] == str(good["seed"]) and row1["cells"] == ""
    # parquet: int64 columns (nullable), read back as they were
    schema = pq.read_schema(tmp_path / "sw" / "results.parquet")
    assert all(str(schema.field(c).type) == "int64" for c in [*ints, "cells", "leaders"])
    assert str(schema.field("front_std").type) == "double"
    cols = [*ints, "time", "frame_time", *spec.metrics]
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "sw" / "results.parquet")[cols],
                                  df[cols])
    # netcdf: every metric with its unit; a count is int32 on disk, -1 its fill value
    with xr.open_dataset(tmp_path / "sw" / "results.nc", mask_and_scale=False) as raw:
        assert raw["cells"].dtype == np.int32 and raw["cells"].attrs["_FillValue"] == -1
        assert raw["cells"].values.ravel().tolist() == [good["cells"], -1]
    with xr.open_dataset(tmp_path / "sw" / "results.nc") as ds:
        units = {m: ds[m].attrs["units"] for m in spec.metrics}
        assert units == {m: METRICS[m].unit for m in spec.metrics}
        assert units == {"front_std": "l0", "cells": "1", "leaders": "1", "mean_speed": "l0/t0"}
        assert all(ds[m].attrs["long_name"] == METRICS[m].line for m in spec.metrics)
        assert np.isnan(ds["cells"].values.ravel()[1])  # the fill reads as NaN
        assert ds["frame_time"].attrs["units"] == ds["time"].attrs["units"] == "t0"
        assert ds["frame_time"].values.ravel()[0] == 2.0
        assert ds["run.dt"].attrs["units"] == "t0" and ds["seed"].dtype.kind == "i"
    # without a missing count (the good point alone), the count reads back as an integer
    one = parse_spec(dict(d, points=d["points"][:1]))
    _dataset(one, df.iloc[:1]).to_netcdf(tmp_path / "ok.nc", engine="scipy")
    with xr.open_dataset(tmp_path / "ok.nc") as ds:
        assert ds["cells"].dtype == np.int32 and ds["leaders"].dtype == np.int32
    # every column and every metric's unit are in docs/SWEEPS.md
    doc = (Path(__file__).resolve().parents[1] / "docs" / "SWEEPS.md").read_text()
    for c in df.columns:
        if c not in spec.metrics and c not in ("run.dt", "boundary.enabled",
                                                "engine.step_limit"):
            assert f"| `{c}`" in doc, c
    for name, m in METRICS.items():
        assert f"`{name}`" in doc and (m.unit == "1" or f"[{m.unit}]" in doc), name
    assert all(METRICS[m].integer for m in ("n_fingers", "bumps", "cells", "leaders",
                                             "leader_demotions", "detachments"))


def test_a_run_killed_before_its_first_checkpoint_starts_again_in_a_sweep(tmp_path):
    """`resume` refuses a folder with nothing to go on from; the sweep's worker, which owns its
    run folders, starts such a run again instead of storing that refusal as the run's row."""
    from epifinger.sweep.worker import _advance

    d = {"base": "demo", "until": 2.0, "root_seed": 1, "metrics": ["cells"], "set": SMALL}
    (task,) = parse_spec(d).tasks(tmp_path / "sw")
    run = Path(task.folder) / "run"
    for folder, kind in ((run, "run"), (run / "strip", "prepare")):  # what a kill -9 leaves
        folder.mkdir(parents=True)
        (folder / "config.toml").write_text(task.config_toml)
        (folder / "folder.json").write_text(json.dumps({"kind": kind}))
    assert _advance(task, run)["exit_reason"] == "completed"
    assert (run / "trajectory.gsd").is_file()
