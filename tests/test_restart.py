"""Exact restart and thread independence: bitwise equality of whole runs."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import gsd.hoomd
import numba
import numpy as np
import pytest

from epifinger.io.checkpoint import checkpoint_path, load_state
from epifinger.io.config import load
from epifinger.params import ConfigError
from epifinger.runner import prepare, resume, run
from epifinger.state import I_REBUILD, I_SORTED, I_STEP, LEADER

from helpers import REGULAR_ONLY, config, tissue

# small, busy strip: fast divisions and switching so every rule acts in a short run
SMALL = ["box.width=14.0", "box.height=24.0", "box.strip_height=8.0", "prepare.relax_time=5.0",
         "cell.k_div=0.5", "cell.k_plus=1.0", "cell.k_minus0=1.0", "output.interval=0.5",
         "output.checkpoint_interval=2.0", "run.until=6.0", "run.dt=0.01", "prepare.dt=0.0",
         *REGULAR_ONLY]


def small_cfg(*extra):
    return load("demo", SMALL + list(extra))


def assert_same_state(a_dir: Path, b_dir: Path):
    sa, ma = load_state(checkpoint_path(a_dir))
    sb, mb = load_state(checkpoint_path(b_dir))
    aa, ab = sa.to_arrays(), sb.to_arrays()
    assert aa.keys() == ab.keys()
    for k in aa:
        np.testing.assert_array_equal(aa[k], ab[k], err_msg=k)
    assert ma["rng"] == mb["rng"]


def assert_same_trajectory(a: Path, b: Path):
    with gsd.hoomd.open(str(a)) as ta, gsd.hoomd.open(str(b)) as tb:
        assert len(ta) == len(tb)
        for fa, fb in zip(ta, tb):
            assert fa.configuration.step == fb.configuration.step
            np.testing.assert_array_equal(fa.particles.position, fb.particles.position)
            np.testing.assert_array_equal(fa.particles.velocity, fb.particles.velocity)
            np.testing.assert_array_equal(fa.particles.typeid, fb.particles.typeid)
            np.testing.assert_array_equal(fa.bonds.group, fb.bonds.group)
            for key in fa.log:
                np.testing.assert_array_equal(fa.log[key], fb.log[key], err_msg=key)


def test_run_to_T_equals_run_to_half_T_resumed(tmp_path):
    cfg = small_cfg()
    full = run(cfg, tmp_path / "full", quiet=True)
    assert full.exit_reason == "completed"
    assert full.cells_end > full.cells_start  # divisions happened
    half = run(cfg.replace(run={"until": 3.0}), tmp_path / "half", quiet=True)
    assert half.exit_reason == "completed"
    res = resume(tmp_path / "half", until=6.0, quiet=True)
    assert res.exit_reason == "completed"
    assert_same_state(tmp_path / "full", tmp_path / "half")
    assert_same_trajectory(tmp_path / "full" / "trajectory.gsd",
                           tmp_path / "half" / "trajectory.gsd")


def test_prepared_strip_reused_by_later_runs(tmp_path):
    cfg = small_cfg()
    prepare(cfg, tmp_path / "strip", quiet=True)
    a = run(cfg, tmp_path / "a", from_dir=tmp_path / "strip", quiet=True)
    b = run(cfg, tmp_path / "b", quiet=True)  # prepares inline with the same config
    assert a.exit_reason == b.exit_reason == "completed"
    assert_same_state(tmp_path / "a", tmp_path / "b")
    run(cfg.replace(run={"seed": 2}), tmp_path / "c", from_dir=tmp_path / "strip", quiet=True)
    sa, _ = load_state(checkpoint_path(tmp_path / "a"))
    sc, _ = load_state(checkpoint_path(tmp_path / "c"))
    assert not np.array_equal(sa.x[:100], sc.x[:100])  # another seed, another run
    with gsd.hoomd.open(str(tmp_path / "a" / "trajectory.gsd")) as t:
        times = [float(f.log["time"][0]) for f in t]
    assert times[0] == 0.0 and times[-1] == pytest.approx(6.0)
    with gsd.hoomd.open(str(tmp_path / "strip" / "prepare.gsd")) as t:
        ptimes = [float(f.log["time"][0]) for f in t]
    import json
    prep_steps = json.loads((tmp_path / "strip" / "summary.json").read_text())["steps"]
    # the preparation's frames count negative time up to the release at t = 0
    assert ptimes[0] == pytest.approx(-prep_steps * cfg.run.dt) and ptimes[-1] == 0.0
    assert all(b > a for a, b in zip(ptimes, ptimes[1:]))


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 numba threads")
def test_one_thread_equals_two_threads_bitwise():
    from epifinger.engine import SERIAL_BELOW
    cfg = config(box={"width": 60.0, "height": 62.0, "strip_height": 61.0},
                 cell={"k_div": 0.1, "k_plus": 1.0, "R_div": 0.6})
    sims = [tissue(cfg, 0.0, 0.0, 60.0, 60.0, seed=4, threads=t) for t in (1, 2)]
    assert sims[0].state.n_elements > SERIAL_BELOW  # the parallel kernels are used
    assert sims[1].kernels.parallel and not sims[0].kernels.parallel
    for s in sims:
        s.advance(300)
    a, b = sims[0].state.to_arrays(), sims[1].state.to_arrays()
    assert sims[0].n_cells > 3600
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


def _cli(*args, **kw):
    return subprocess.run([sys.executable, "-m", "epifinger.cli", *args], capture_output=True,
                          text=True, **kw)


def _start(args, out):
    return subprocess.Popen([sys.executable, "-m", "epifinger.cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def _wait_for(path: Path, timeout=120.0):
    t0 = time.time()
    while not path.exists():
        if time.time() - t0 > timeout:
            raise TimeoutError(path)
        time.sleep(0.05)


def _long_args(out):
    keep = ("box.", "prepare.", "run.dt")  # the paper's rates: a long, well-behaved run
    sets = [a for s in SMALL if s.startswith(keep) for a in ("--set", s)]
    return ["run", "demo", "-o", str(out), "--quiet", *sets, "--set", "run.until=400.0",
            "--set", "box.periodic_x=true", "--set", "box.height=200.0",
            "--set", "output.checkpoint_interval=5.0", "--set", "output.interval=2.0"]


@pytest.mark.parametrize("how", ["kill9", "sigint"])
def test_interrupted_run_resumes_to_the_same_result(tmp_path, how):
    ref = tmp_path / "ref"
    r = _cli(*_long_args(ref))
    assert r.returncode == 0, r.stderr
    out = tmp_path / "out"
    p = _start(_long_args(out), out)
    _wait_for(checkpoint_path(out))
    time.sleep(0.2)
    p.send_signal(signal.SIGKILL if how == "kill9" else signal.SIGINT)
    _, err = p.communicate(timeout=60)
    if how == "sigint":
        assert p.returncode == 130, err
        import json
        assert json.loads((out / "summary.json").read_text())["exit_reason"] == "interrupted"
    else:
        assert p.returncode == -signal.SIGKILL
    r = _cli("resume", str(out), "--quiet")
    assert r.returncode == 0, r.stderr
    assert_same_state(ref, out)
    assert_same_trajectory(ref / "trajectory.gsd", out / "trajectory.gsd")
    # the file itself, byte for byte (docs/CLI.md), and what `epifinger compare` says of it
    assert (ref / "trajectory.gsd").read_bytes() == (out / "trajectory.gsd").read_bytes()
    r = _cli("compare", str(ref), str(out))
    assert r.returncode == 0 and r.stdout.startswith("equal: "), (r.stdout, r.stderr)


def test_spatial_sort_keeps_every_cell_and_restores_locality():
    """Sorting permutes whole cells (tags, partners, state) and is a pure reordering."""
    cfg = config(box={"width": 30.0, "height": 32.0, "strip_height": 31.0},
                 engine={"sort_interval": 10})
    sim = tissue(cfg, 0.0, 0.0, 30.0, 30.0, seed=2)
    s = sim.state
    n = s.n_cells
    perm = np.random.default_rng(0).permutation(n)
    s.permute_cells(perm)  # scramble, as many divisions would
    before = {int(t): (s.x[2 * c].copy(), s.x[2 * c + 1].copy(), s.clen[c])
              for c, t in enumerate(s.tag[:n])}
    sim.sort_cells()
    after = {int(t): (s.x[2 * c], s.x[2 * c + 1], s.clen[c]) for c, t in enumerate(s.tag[:n])}
    assert before.keys() == after.keys()
    for t in before:
        np.testing.assert_array_equal(before[t][0], after[t][0])
        np.testing.assert_array_equal(before[t][1], after[t][1])
    # cells now run through the bins in order: consecutive cells are close together
    d = np.hypot(*(s.x[2:2 * n:2] - s.x[0:2 * n - 2:2]).T)
    assert np.median(d) < 1.5
    assert s.ints[I_REBUILD] == 1
    sim.advance(25)  # sorts again at steps 10 and 20 and keeps stepping
    assert s.ints[I_SORTED] == 20


def test_cli_runs_with_NUMBA_NUM_THREADS_1_and_2_are_bitwise_equal(tmp_path):
    """The same run in fresh processes limited to 1 and to 2 threads (parallel kernels)."""
    sets = [a for s in SMALL for a in ("--set", s)]
    big = ["--set", "box.width=80.0", "--set", "box.height=60.0", "--set", "box.strip_height=50.0",
           "--set", "run.until=1.0", "--set", "prepare.steady_window=0.5",
           "--set", "prepare.relax_time=0.5"]
    outs = []
    for threads in ("1", "2"):
        out = tmp_path / f"t{threads}"
        env = dict(os.environ, NUMBA_NUM_THREADS=threads)
        r = _cli("run", "demo", "-o", str(out), "--quiet", *sets, *big, env=env)
        assert r.returncode == 0, r.stderr
        outs.append(out)
    s, _ = load_state(checkpoint_path(outs[0]))
    assert s.n_elements > 6000  # large enough for the parallel kernels
    assert json.loads((outs[1] / "summary.json").read_text())["threads"] == 2
    assert_same_state(*outs)
    assert_same_trajectory(outs[0] / "trajectory.gsd", outs[1] / "trajectory.gsd")


class Killed(Exception):
    """What a kill -9 does to the preparation, raised from inside ``save_state``."""


def _prepare_killed_then_resumed(cfg, folder, monkeypatch, before=None, after=None, start=None):
    """Prepare into ``folder`` (or ``start(cfg, folder, quiet=True)``, e.g. ``run``), "killed" at
    the first save where ``before(path, state, meta)`` (instead of saving) or ``after(...)``
    (just after saving) holds; then resume it."""
    import epifinger.runner as R
    real = R.save_state

    def dying(path, state, meta):
        if before is not None and before(path, state, meta):
            raise Killed
        real(path, state, meta)
        if after is not None and after(path, state, meta):
            raise Killed

    monkeypatch.setattr(R, "save_state", dying)
    with pytest.raises(Killed):
        (start or prepare)(cfg, folder, quiet=True)
    monkeypatch.setattr(R, "save_state", real)
    assert resume(folder, quiet=True).exit_reason == "completed"


def assert_same_strip(a_dir: Path, b_dir: Path):
    a, ma = load_state(a_dir / "strip.npz")
    b, mb = load_state(b_dir / "strip.npz")
    for k, v in a.to_arrays().items():
        np.testing.assert_array_equal(v, b.to_arrays()[k], err_msg=k)
    assert ma.get("grown_step") == mb.get("grown_step")
    assert_same_trajectory(a_dir / "prepare.gsd", b_dir / "prepare.gsd")


def test_preparation_killed_after_its_steady_decision_resumes_to_the_same_strip(tmp_path,
                                                                                monkeypatch):
    """A kill while the strip is being saved (after the steady checkpoint) loses nothing."""
    import epifinger.runner as R
    cfg = small_cfg()
    prepare(cfg, tmp_path / "ref", quiet=True)
    _prepare_killed_then_resumed(cfg, tmp_path / "cut", monkeypatch,
                                 before=lambda path, state, meta: path.name == R.STRIP_FILE)
    assert_same_strip(tmp_path / "ref", tmp_path / "cut")


def test_fill_killed_while_growing_resumes_with_the_boosted_rate(tmp_path, monkeypatch):
    """The growth phase's faster divisions are not state: a resume must set them again."""
    cfg = small_cfg("prepare.start_density=0.6", "prepare.density=0.75",
                    "output.checkpoint_interval=1.0")
    prepare(cfg, tmp_path / "ref", quiet=True)
    _, meta = load_state(tmp_path / "ref" / "strip.npz")
    assert meta["grown_step"] > 0  # it did grow
    # a kill just after a checkpoint of the growth phase
    _prepare_killed_then_resumed(
        cfg, tmp_path / "cut", monkeypatch,
        after=lambda path, state, meta: state.ints[I_STEP] > 0 and "grown_step" not in meta)
    assert_same_strip(tmp_path / "ref", tmp_path / "cut")


def test_fill_killed_between_growth_checks_resumes_to_the_same_strip(tmp_path, monkeypatch):
    """A checkpoint between two growth checks (checkpoint_interval not a multiple of the
    frames) of a strip that already holds the target: the resume keeps the boost until the
    check and looks at the count at the same steps (regression: it took the resume step as the
    end of the growth, switched the boost off early and, with the steady windows counted from
    there, never looked at a window end)."""
    target = round(0.75 * 14.0 * 8.0)
    cfg = small_cfg("prepare.start_density=0.6", "prepare.density=0.75",
                    "prepare.output_interval=2.0", "output.checkpoint_interval=0.7")
    prepare(cfg, tmp_path / "ref", quiet=True)
    _prepare_killed_then_resumed(
        cfg, tmp_path / "cut", monkeypatch,
        after=lambda path, state, meta: (state.n_cells >= target and "grown_step" not in meta
                                         and state.ints[I_STEP] % 200 != 0))
    assert_same_strip(tmp_path / "ref", tmp_path / "cut")


def test_fill_killed_in_its_steady_windows_resumes_to_the_same_strip(tmp_path, monkeypatch):
    """The window counts the steady decision compares live in the checkpoint's meta."""
    cfg = small_cfg("prepare.start_density=0.6", "prepare.density=0.75",
                    "prepare.fill_until_steady=true", "prepare.steady_window=2.0",
                    "prepare.steady_tol=0.05", "output.checkpoint_interval=1.0")
    prepare(cfg, tmp_path / "ref", quiet=True)
    _, meta = load_state(tmp_path / "ref" / "strip.npz")
    start = meta["grown_step"] + round(cfg.prepare.relax_time / cfg.run.dt)
    assert meta["origin_step"] >= start + 3 * round(2.0 / cfg.run.dt)  # it used the windows
    # a kill just after a checkpoint taken between the first window's end and the decision
    _prepare_killed_then_resumed(
        cfg, tmp_path / "cut", monkeypatch,
        after=lambda path, state, meta: (state.ints[I_STEP] > start + round(2.0 / cfg.run.dt)
                                         and not meta.get("steady")))
    assert_same_strip(tmp_path / "ref", tmp_path / "cut")


@pytest.mark.parametrize("kind", ["prepare", "run"])
def test_folder_killed_before_its_first_checkpoint_is_refused_by_resume(tmp_path, kind):
    """Nothing to go on from: resume says so (it used to start afresh without a word)."""
    cfg = small_cfg()
    cut = tmp_path / "cut"
    (prepare if kind == "prepare" else run)(cfg, cut, quiet=True)
    # what a kill -9 during the overlap removal leaves: the folder, its kind and its config
    for p in sorted(cut.rglob("*"), reverse=True):
        if p.name not in ("config.toml", "folder.json") or "strip" in p.relative_to(cut).parts:
            p.rmdir() if p.is_dir() else p.unlink()
    assert sorted(p.name for p in cut.iterdir()) == ["config.toml", "folder.json"]
    with pytest.raises(ConfigError, match=f"has no checkpoint to resume from .*epifinger {kind} "
                                          r"CONFIG -o .* --force"):
        resume(cut, quiet=True)
    assert sorted(p.name for p in cut.iterdir()) == ["config.toml", "folder.json"]


def test_run_killed_before_its_first_checkpoint_goes_on_from_its_strip(tmp_path):
    """A run folder whose strip is done (prepared there) but whose run has no checkpoint yet
    releases that strip: the same run as one never killed."""
    cfg = small_cfg()
    ref, cut, cut_from = tmp_path / "ref", tmp_path / "cut", tmp_path / "cut_from"
    run(cfg, ref, quiet=True)
    run(cfg, cut, quiet=True)
    run(cfg, cut_from, from_dir=ref, quiet=True)  # its strip/ is a copy: no checkpoint there
    for folder in (cut, cut_from):
        for p in list(folder.iterdir()):
            if p.name not in ("config.toml", "folder.json", "strip"):
                shutil.rmtree(p) if p.is_dir() else p.unlink()
        assert resume(folder, quiet=True).exit_reason == "completed"
        assert_same_state(ref, folder)
    assert not checkpoint_path(cut_from / "strip").exists()  # the copied strip, not prepared


# --------------------------------------------------------------------------- phenotype rules
PHENO = ["leader.enabled=true", "graded.enabled=true", "boundary.enabled=true",
         "cable.enabled=true", "leader.selection_rate=20.0", "leader.side_margin=2.0",
         "leader.exclusion_radius=6.0", "boundary.interval=0.05"]
S4_EVENTS = [{"at": 3.0, "action": "remove_leaders", "forbid_radius": 3.0},
             {"at": 3.0, "action": "remove_cable"}]


def pheno_cfg(*extra):
    return small_cfg(*PHENO, "output.checkpoint_interval=1.0", *extra).replace(events=S4_EVENTS)


def _run_killed_then_resumed(cfg, folder, monkeypatch, at_time):
    """Run into ``folder``, "killed" just after the checkpoint of ``at_time``; then resume."""
    def at(path, state, meta):
        return meta.get("kind") == "run" and state.step == meta["origin_step"] + round(
            at_time / cfg.run.dt)
    _prepare_killed_then_resumed(cfg, folder, monkeypatch, after=at, start=run)


@pytest.mark.parametrize("kill_at", [2.0, 4.0])  # before and after the events at t = 3
def test_run_with_every_phenotype_rule_resumes_bitwise_across_its_events(tmp_path, monkeypatch,
                                                                         kill_at):
    cfg = pheno_cfg()
    ref = run(cfg, tmp_path / "ref", quiet=True)
    assert ref.exit_reason == "completed"
    s, meta = load_state(checkpoint_path(tmp_path / "ref"))
    assert s.ints[19] >= 1 and meta["events_done"] == [0, 1]  # I_REMOVED: leaders were removed
    _run_killed_then_resumed(cfg, tmp_path / "cut", monkeypatch, kill_at)
    assert_same_state(tmp_path / "ref", tmp_path / "cut")
    assert_same_trajectory(tmp_path / "ref" / "trajectory.gsd", tmp_path / "cut" / "trajectory.gsd")
    a = json.loads((tmp_path / "ref" / "summary.json").read_text())
    b = json.loads((tmp_path / "cut" / "summary.json").read_text())
    for k in ("leaders_selected", "leader_demotions", "detachments", "phenotype"):
        assert a[k] == b[k], k


def test_a_branch_from_the_end_of_a_run_is_bitwise_the_run_from_the_strip(tmp_path):
    """S4 = S1 to t_r, then the removal: branching S1's finished run at t_r gives the same
    frames (the frame at t_r shows the leaders, the events act after it) and the same end."""
    from epifinger.runner import branch

    cfg = pheno_cfg("run.until=5.0")  # events at t = 3, on the frame and checkpoint grid
    assert run(cfg, tmp_path / "ref", quiet=True).exit_reason == "completed"
    grown = cfg.replace(run={"until": 3.0}, events=[])
    assert run(grown, tmp_path / "grown", quiet=True).exit_reason == "completed"
    res = branch(tmp_path / "grown", cfg, tmp_path / "br", quiet=True)
    assert res.exit_reason == "completed"
    assert_same_state(tmp_path / "ref", tmp_path / "br")
    assert_same_trajectory(tmp_path / "ref" / "trajectory.gsd", tmp_path / "br" / "trajectory.gsd")
    a = json.loads((tmp_path / "ref" / "summary.json").read_text())
    b = json.loads((tmp_path / "br" / "summary.json").read_text())
    assert b["exit_reason"] == "completed" and b["time"] == a["time"] == 5.0
    for k in ("leaders_selected", "leader_demotions", "detachments", "phenotype"):
        assert a[k] == b[k], k
    assert a["phenotype"]["leaders_removed"] >= 1  # the events did act
    with gsd.hoomd.open(str(tmp_path / "br" / "trajectory.gsd")) as t:
        by_t = {round(float(f.log["time"][0]), 6): (f.particles.typeid, int(f.bonds.N or 0))
                for f in t}
    # the frame at t = 3 is the state before the removals, the next one after them
    assert np.any(by_t[3.0][0] == LEADER) and by_t[3.0][1] > 0 and by_t[3.5][1] == 0
    _, meta = load_state(checkpoint_path(tmp_path / "br"))
    assert meta["branched_from"]["time"] == 3.0
    assert load_state(checkpoint_path(tmp_path / "grown"))[1].get("branched_from") is None


def test_a_branch_refuses_what_the_source_run_did_not_do(tmp_path):
    from epifinger.runner import branch

    grown = pheno_cfg("run.until=3.0").replace(events=[])
    run(grown, tmp_path / "grown", quiet=True)
    cfg = pheno_cfg("run.until=5.0")
    with pytest.raises(ConfigError, match="cell.k_div = 0.25 differs"):
        branch(tmp_path / "grown", cfg.replace(cell={"k_div": 0.25}), tmp_path / "b1")
    early = [{"at": 2.0, "action": "remove_cable"}]
    with pytest.raises(ConfigError, match="remove_cable at t = 2 is before the branch time 3"):
        branch(tmp_path / "grown", cfg.replace(events=early), tmp_path / "b2")
    with pytest.raises(ConfigError, match="run.until = 3 is not after the branch time 3"):
        branch(tmp_path / "grown", cfg.replace(run={"until": 3.0}), tmp_path / "b3")
    assert not (tmp_path / "b1").exists() and not (tmp_path / "b2").exists()
    # an unfinished run cannot be branched
    s = json.loads((tmp_path / "grown" / "summary.json").read_text())
    s["exit_reason"] = "interrupted"
    (tmp_path / "grown" / "summary.json").write_text(json.dumps(s))
    with pytest.raises(ConfigError, match="has not completed"):
        branch(tmp_path / "grown", cfg, tmp_path / "b4")


def test_the_branch_command_goes_on_from_a_run_and_names_what_differs(tmp_path):
    sets = [a for x in SMALL + PHENO for a in ("--set", x)]
    r = _cli("run", "demo", "--quiet", *sets, "--set", "run.until=2.0", "-o", str(tmp_path / "a"))
    assert r.returncode == 0, r.stderr
    cfg = tmp_path / "abl.toml"
    cfg.write_text('preset = "demo"\n[[events]]\nat = 2.0\naction = "remove_leaders"\n')
    r = _cli("branch", str(tmp_path / "a"), str(cfg), "--quiet", *sets, "--until", "3.0",
             "-o", str(tmp_path / "b"))
    assert r.returncode == 0, r.stderr
    s = json.loads((tmp_path / "b" / "summary.json").read_text())
    assert s["exit_reason"] == "completed" and s["time"] == 3.0
    assert [e["time"] for e in s["phenotype"]["events_applied"]] == [2.0]
    r = _cli("branch", str(tmp_path / "a"), str(cfg), "--quiet", *sets, "--until", "3.0",
             "--set", "run.seed=9", "-o", str(tmp_path / "c"))
    assert r.returncode == 2 and "run.seed = 9 differs" in r.stderr, r.stderr
    assert not (tmp_path / "c").exists()


@pytest.mark.parametrize("event_at, kill_after", [(3.0, 5.0), (40.0, 2.0)])
def test_kill9_of_a_run_with_phenotypes_resumes_bitwise_after_and_before_its_event(
        tmp_path, event_at, kill_after):
    keep = ("box.", "prepare.")  # SMALL's strip; the model's rates and time step
    sets = [a for s in SMALL + PHENO if s.startswith(keep) or s in PHENO for a in ("--set", s)]
    args = ["run", "demo", "--quiet", *sets, "--set", "run.until=150.0", "--set",
            "output.checkpoint_interval=1.0", "--set", "box.width=30.0", "--set",
            "box.height=80.0", "--set", "output.interval=1.0"]
    cfg_file = tmp_path / "s4.toml"
    cfg_file.write_text(f'preset = "demo"\n[[events]]\nat = {event_at}\n'
                        'action = "remove_leaders"\nforbid_radius = 3.0\n')
    args[1] = str(cfg_file)
    ref = tmp_path / "ref"
    r = _cli(*args, "-o", str(ref))
    assert r.returncode == 0, r.stderr
    out = tmp_path / "out"
    p = _start([*args, "-o", str(out)], out)
    t0 = time.time()
    while True:  # kill once the run is past its event
        try:
            if json.loads((out / "summary.json").read_text()).get("time", 0) > kill_after:
                break
        except (OSError, ValueError):
            pass
        assert time.time() - t0 < 120 and p.poll() is None
        time.sleep(0.05)
    p.send_signal(signal.SIGKILL)
    p.communicate(timeout=60)
    assert p.returncode == -signal.SIGKILL
    r = _cli("resume", str(out), "--quiet")
    assert r.returncode == 0, r.stderr
    assert_same_state(ref, out)
    assert_same_trajectory(ref / "trajectory.gsd", out / "trajectory.gsd")
    assert json.loads((ref / "summary.json").read_text())["phenotype"]["leaders_removed"] >= 1


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 numba threads")
def test_one_thread_equals_two_threads_bitwise_with_every_phenotype_rule():
    from epifinger.engine import SERIAL_BELOW
    from epifinger.state import I_NLINKS, I_SELECTED
    cfg = config(box={"width": 60.0, "height": 90.0, "strip_height": 89.0},
                 cell={"k_div": 0.1, "k_plus": 1.0, "R_div": 0.6},
                 leader={"enabled": True, "selection_rate": 50.0, "side_margin": 3.0,
                         "exclusion_radius": 10.0, "max_leaders": 0},
                 graded={"enabled": True}, boundary={"enabled": True, "interval": 0.05},
                 cable={"enabled": True}, run={"dt": 0.002})  # an unrelaxed packing
    sims = [tissue(cfg, 0.0, 0.0, 60.0, 60.0, seed=4, threads=t, wall_top=False) for t in (1, 2)]
    assert sims[0].state.n_elements > SERIAL_BELOW
    for s in sims:
        s.advance(300)
    st = sims[0].state
    assert st.ints[I_SELECTED] >= 2 and st.ints[I_NLINKS] > 10
    a, b = sims[0].state.to_arrays(), sims[1].state.to_arrays()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
