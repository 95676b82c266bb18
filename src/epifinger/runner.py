"""Run folders: preparing a strip, releasing and running it, resuming; output, checkpoints, signals.

A *prepare folder* holds ``config.toml``, ``prepare.gsd`` (frames of the preparation, times
negative: t0 before release), ``checkpoint/``, ``summary.json`` and, when done, ``strip.npz``
(the walled strip at the moment of release).  A *run folder* holds ``config.toml``,
``trajectory.gsd`` (from the release, t = 0), ``checkpoint/``, ``summary.json`` and ``strip/``
(the prepare folder it started from, or a copy of the strip it was given with ``--from``), so a
run can be repeated from its folder alone.

Randomness: each phase has one ``numpy.random.Generator``, seeded from the config as
``default_rng(SeedSequence([run.seed, phase]))`` (phase 0: preparation, 1: run); its state is in
every checkpoint.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ._notebook import in_notebook as _in_notebook
from . import __version__
from .engine import Simulation, SimulationError, check_threads, division_probability
from .io.checkpoint import checkpoint_path, load_state, save_state
from .io.config import load_toml, to_toml
from .io.trajectory import TrajectoryWriter, make_frame, set_times, truncate_after, wall_log
from .outdir import OutputRefused, Replacement, check_output
from .params import Config, ConfigError, check_preparation
from .protocols import initial_state, remove_overlaps
from .state import (BOUNDARY, I_CAB_BROKEN, I_DEFERRED, I_DEM_BEHIND, I_DEM_FRONT, I_DEMOTED,
                    I_NBUILDS, I_NCAP, I_NDIVLOG, I_NLIMIT, I_NLINKS, I_REBUILD, I_REMOVED,
                    I_SELECTED, I_STEP, I_WALL_TOP, LEADER)

__all__ = ["prepare", "run", "resume", "branch", "RunResult", "OutputExists", "PHASE_PREPARE",
           "PHASE_RUN"]

PHASE_PREPARE, PHASE_RUN = 0, 1
STRIP_FILE = "strip.npz"


class OutputExists(ConfigError):
    """The output folder may not be used: it exists and ``force`` was not given, or ``force``
    was given for a folder epifinger did not write, or it is a protected path
    (:func:`epifinger.outdir.check_output`)."""


@dataclass
class RunResult:
    path: Path
    exit_reason: str
    steps: int
    wall_time_s: float
    cells_start: int
    cells_end: int
    message: str = ""


def phase_rng(seed: int, phase: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([seed, phase]))


def _rng_state(rng: np.random.Generator) -> dict:
    return rng.bit_generator.state


def _restore_rng(state: dict) -> np.random.Generator:
    rng = np.random.default_rng()
    rng.bit_generator.state = state
    return rng


def _steps(t: float, dt: float) -> int:
    return int(round(t / dt))


FOLDER_FILE = "folder.json"  # {"kind": "prepare" | "run"}: what `resume` should do


def claim_folder(out: Path, force: bool, kind: str = "run") -> None:
    """The output rule of :mod:`epifinger.outdir` (``replace``), as a ConfigError: ``force``
    replaces only a folder of ``kind`` (a run folder: ``run``, ``demo``, ``branch``; a
    preparation folder: ``prepare``), never a folder of another kind."""
    try:
        check_output(out, "replace", force=force, kind=kind)
    except OutputRefused as e:
        raise OutputExists(str(e)) from None


def _new_folder(out: Path, kind: str) -> None:
    """Mark the (new, empty) folder ``out`` as a ``kind`` folder: what `resume` should do."""
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ConfigError(f"cannot create the output folder {str(out)!r}: {e.strerror}") from None
    _write_json(out / FOLDER_FILE, {"kind": kind, "version": __version__})


def _folder_kind(out: Path) -> str:
    try:
        return json.loads((out / FOLDER_FILE).read_text())["kind"]
    except (OSError, ValueError, KeyError):
        return "run" if (out / "strip").is_dir() else "prepare"


def _write_json(path: Path, data: dict) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=2) + "\n")
    os.replace(tmp, path)


def load_config(folder: Path) -> Config:
    return Config.from_dict(load_toml(folder / "config.toml"))


# ---------------------------------------------------------------------------- signals
class _Interrupt:
    """SIGINT / SIGTERM set a flag; the driver stops between chunks and checkpoints."""

    def __init__(self):
        self.caught = None

    def __enter__(self):
        self.old = {}
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                self.old[sig] = signal.signal(sig, self._handle)
            except ValueError:  # not the main thread: no handlers
                pass
        return self

    def _handle(self, signum, frame):
        self.caught = signal.Signals(signum).name

    def __exit__(self, *exc):
        for sig, h in self.old.items():
            signal.signal(sig, h)


# ---------------------------------------------------------------------------- progress


class _Progress:
    """Simulated time, cells, particle-steps/s and ETA on stderr (only on a terminal).

    ``total_t`` None: the end is not known in advance (a preparation ends when steady).
    """

    def __init__(self, total_t: float | None, t0: float, quiet: bool, desc: str):
        self.bar = None
        if not quiet and (sys.stderr.isatty() or _in_notebook()):
            from tqdm.auto import tqdm  # a widget in Jupyter, text on a terminal
            if total_t is None:
                fmt = "{desc}: {n:.1f} t0 [{elapsed}{postfix}]"
            else:
                fmt = "{l_bar}{bar}| {n:.1f}/{total:.1f} t0 [{elapsed}<{remaining}{postfix}]"
            self.bar = tqdm(total=None if total_t is None else round(total_t, 6),
                            initial=round(t0, 6), unit="t0", desc=desc, dynamic_ncols=True,
                            bar_format=fmt)
        self.t = t0

    def update(self, t: float, cells: int, rate: float):
        if self.bar is not None:
            self.bar.update(round(t - self.t, 6))
            self.bar.set_postfix_str(f"cells={cells}, {rate:.3g} particle-steps/s",
                                     refresh=False)
        self.t = t

    def close(self):
        if self.bar is not None:
            self.bar.close()


# ---------------------------------------------------------------------------- the driver
class _Driver:
    """Advances a Simulation of one folder, writing frames, checkpoints and the summary."""

    def __init__(self, folder: Path, sim: Simulation, phase: int, meta: dict, traj_name: str,
                 append: bool, quiet: bool):
        self.folder = folder
        self.sim = sim
        sim.origin_step = meta["origin_step"]
        self.phase = phase
        self.meta = meta
        self.cfg = sim.cfg
        self.quiet = quiet
        self.writer = TrajectoryWriter(folder / traj_name, append=append)

    # meta keys: origin_step (t = 0), start_step, end_step, frame_every, checkpoint_every,
    # wall_time_s, particle_steps, cells_start; preparation: next_check, counts, growth_counts,
    # grown_step, steady; last_frame_step, rng
    def time(self, step: int | None = None) -> float:
        step = self.sim.step if step is None else step
        return (step - self.meta["origin_step"]) * self.sim.dt

    def write_frame(self) -> None:
        s = self.sim
        self.meta["last_frame_step"] = s.step
        if self.phase == PHASE_RUN and self.cfg.leader.enabled:
            tags = set(self.meta.get("detached_leaders", []))
            tags |= detached_leaders(s.state, self.cfg)
            self.meta["detached_leaders"] = sorted(tags)
        b, w = self.cfg.box, self.cfg.wall
        walls = wall_log(b.width, b.strip_height, b.periodic_x, s.wall_top, w.range, w.stiffness)
        self.writer.write(make_frame(s.state, (b.width, b.height), self.time(),
                                     s.pop_divisions(), b.periodic_x, walls))

    def checkpoint(self, reason: str = "running") -> None:
        self.meta["rng"] = _rng_state(self.sim.rng)
        save_state(checkpoint_path(self.folder), self.sim.state, self.meta)
        self.summary(reason)

    def summary(self, reason: str, message: str = "") -> dict:
        m = self.meta
        wall = m["wall_time_s"]
        data = {
            "seed": self.cfg.run.seed,
            "version": __version__,
            "steps": self.sim.step - m["start_step"],
            "wall_time_s": wall,
            "particle_steps_per_s": m["particle_steps"] / wall if wall > 0 else 0.0,
            "cells_start": m["cells_start"],
            "cells_end": self.sim.n_cells,
            "exit_reason": reason,
            "phase": "prepare" if self.phase == PHASE_PREPARE else "run",
            "time": self.time(),
            "threads": self.sim.threads,
            # counted by the kernel, never silent: steps with a capped intracellular force,
            # divisions that found no slot, neighbour-list builds
            # (neighbour builds: this folder's own, from its start; the state's counter also
            # holds the preparation's, in neighbour_builds_since_preparation)
            "diagnostics": {"capped_steps": int(self.sim.state.ints[I_NCAP]),
                            "limited_steps": int(self.sim.state.ints[I_NLIMIT])
                            - int(m.get("nlimit_start", 0)),
                            "deferred_divisions": int(self.sim.state.ints[I_DEFERRED]),
                            "neighbour_builds": int(self.sim.state.ints[I_NBUILDS])
                            - int(m.get("nbuilds_start", 0)),
                            "neighbour_builds_since_preparation":
                                int(self.sim.state.ints[I_NBUILDS])},
        }
        if self.phase == PHASE_RUN:
            st = self.sim.state
            ints = st.ints
            n = st.n_cells
            data.update({
                "leaders_selected": int(ints[I_SELECTED]),
                "leader_demotions": int(ints[I_DEMOTED]),
                "detachments": len(m.get("detached_leaders", [])),
                "phenotype": {
                    "leaders_now": int(np.sum(st.ctype[:n] == LEADER)),
                    "demotions_detached": int(ints[I_DEM_BEHIND]),
                    "demotions_overtaken": int(ints[I_DEM_FRONT]),
                    "leaders_removed": int(ints[I_REMOVED]),
                    "boundary_cells": int(np.sum(st.ctype[:n] == BOUNDARY)),
                    "cable_links": int(ints[I_NLINKS]),
                    "cable_overstretched_link_steps": int(ints[I_CAB_BROKEN]),
                    "detached_leader_tags": list(m.get("detached_leaders", [])),
                    "events_applied": list(m.get("events_log", [])),
                },
            })
        bf = m.get("branched_from")
        if bf is not None:  # this folder's own part, from the branch time (`epifinger branch`)
            own_wall = wall - bf["wall_time_s"]
            data["branch"] = {
                "from": bf["run"], "time": bf["time"], "steps": self.sim.step - bf["step"],
                "wall_time_s": own_wall,
                "particle_steps_per_s": (m["particle_steps"] - bf["particle_steps"]) / own_wall
                if own_wall > 0 else 0.0}
        if message:
            data["message"] = message
        _write_json(self.folder / "summary.json", data)
        return data

    def _event_steps(self) -> list[int]:
        """The step of every [[events]] entry (run phase only)."""
        if self.phase != PHASE_RUN:
            return []
        o = self.meta["origin_step"]
        return [o + _steps(ev.at, self.sim.dt) for ev in self.cfg.events]

    def apply_due_events(self) -> None:
        """Apply the events of the current step that are not applied yet (in config order)."""
        done = self.meta.setdefault("events_done", [])
        for k, st in enumerate(self._event_steps()):
            if st == self.sim.step and k not in done:
                what = self.sim.apply_event(self.cfg.events[k])
                done.append(k)
                self.meta.setdefault("events_log", []).append(
                    {"event": k, "time": self.time(), "action": self.cfg.events[k].action,
                     "result": what})

    def _next_event(self, step: int, every: int) -> int:
        o = self.meta["origin_step"]
        return o + (math.floor((step - o) / every) + 1) * every

    def drive(self, end_step: int, stop_check=None) -> str:
        """Run to ``end_step``, or until ``stop_check(step)``, called at ``meta["next_check"]``
        (which it moves on), says done."""
        sim, meta = self.sim, self.meta
        fe, ce = meta["frame_every"], meta["checkpoint_every"]
        if self.phase == PHASE_PREPARE:
            what = ("prepare (until steady)" if self.cfg.prepare.protocol == "proliferate"
                    else "prepare (fill: grow to density, relax, until steady)")
            prog = _Progress(None, self.time(), self.quiet, what)
        else:
            prog = _Progress(self.time(end_step), self.time(), self.quiet, "run")
        chunk = 50
        reason = "completed"
        self.apply_due_events()
        try:
            with _Interrupt() as intr:
                while sim.step < end_step:
                    targets = [end_step, self._next_event(sim.step, fe),
                               self._next_event(sim.step, ce), sim.step + chunk]
                    targets += [e for e in self._event_steps() if e > sim.step]
                    if stop_check is not None:
                        targets.append(meta["next_check"])
                    target = min(targets)
                    n0, s0 = sim.n_cells, sim.step
                    t0 = time.perf_counter()
                    sim.advance(target - s0)
                    el = time.perf_counter() - t0
                    meta["wall_time_s"] += el
                    meta["particle_steps"] += 2 * n0 * (sim.step - s0)
                    # aim at about 0.3 s of stepping per chunk so signals are seen quickly
                    chunk = int(min(max(10, chunk * (0.3 / max(el, 1e-4))), 20000))
                    s = sim.step
                    # the frame of step s is the state the steps made; the events of step s
                    # act after it (so a run that ends at s and one that goes on from there
                    # with events at s share every frame: `branch`)
                    if (s - meta["origin_step"]) % fe == 0:
                        self.write_frame()
                    self.apply_due_events()
                    prog.update(self.time(), sim.n_cells,
                                meta["particle_steps"] / max(meta["wall_time_s"], 1e-9))
                    if stop_check is not None and s == meta["next_check"] and stop_check(s):
                        reason = "steady"
                        break
                    if s < end_step and (s - meta["origin_step"]) % ce == 0:
                        self.checkpoint()
                    if intr.caught:
                        reason = "interrupted"
                        break
        except SimulationError as e:
            prog.close()
            self.writer.close()
            self.summary("blowup", str(e))
            raise
        prog.close()
        if reason != "interrupted" and meta.get("last_frame_step") != sim.step:
            self.write_frame()  # the final state is always a frame
        self.checkpoint(reason)
        self.writer.close()
        return reason


def detached_leaders(state, cfg: Config, min_cells: int = 10) -> set[int]:
    """Tags of the leaders whose cluster is not the sheet (a detachment).

    Clusters: elements connected by their partner and by other cells' elements within
    2 analysis.D_max (where their generalized Voronoi regions can touch: the analysis's tissue
    mask); the sheet is the cluster with the most elements.  A leader counts when
    its cluster has at least ``min_cells`` cells (a leader alone, or with a few cells, is a stray
    cell and is demoted as detached by the eligibility rule).
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    n = state.n_cells
    leaders = np.flatnonzero(state.ctype[:n] == LEADER)
    if len(leaders) == 0:
        return set()
    x = state.x[: 2 * n]
    b = cfg.box
    if b.periodic_x:
        pts = np.column_stack([x[:, 0] % b.width, x[:, 1]])
        tree = cKDTree(pts, boxsize=[b.width, 4.0 * b.height])
    else:
        tree = cKDTree(x)
    pairs = tree.query_pairs(2.0 * cfg.analysis.D_max, output_type="ndarray")
    part = np.column_stack([np.arange(0, 2 * n, 2), np.arange(1, 2 * n, 2)])
    e = np.vstack([pairs, part])
    g = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(2 * n, 2 * n))
    _, lab = connected_components(g, directed=False)
    size = np.bincount(lab)
    sheet = int(np.argmax(size))
    out = set()
    for c in leaders:
        k = lab[2 * c]
        if k != sheet and size[k] >= 2 * min_cells:
            out.add(int(state.tag[c]))
    return out


# ---------------------------------------------------------------------------- preparation
def preparation_config(cfg: Config) -> Config:
    """The configuration the preparation runs with: ``run.dt`` replaced by ``prepare.dt`` when
    that is set (so presets that run with a smaller step share the paper's strip)."""
    if cfg.prepare.dt > 0 and cfg.prepare.dt != cfg.run.dt:
        return cfg.replace(run={"dt": cfg.prepare.dt})
    return cfg


def _prepare_meta(cfg: Config, n_cells: int) -> dict:
    dt, p = cfg.run.dt, cfg.prepare
    fill = p.protocol == "fill"
    return dict(
        kind="prepare", phase=PHASE_PREPARE, version=__version__,
        origin_step=0,  # provisional: the release time is known only at the end
        end_step=_steps(p.max_time + (p.relax_time if fill else 0.0), dt),
        frame_every=max(1, _steps(p.output_interval, dt)),
        checkpoint_every=max(1, _steps(cfg.output.checkpoint_interval, dt)),
        # the step of the next look at the cell count (the drive stops there): fill looks at
        # once (has it grown?), proliferate at the end of its first window
        next_check=0 if fill else max(1, _steps(p.steady_window, dt)),
        # the counts at the ends of the steady windows (the first: where they start); fill:
        # also the counts of its growth checks, one per frame until it has grown
        counts=[] if fill else [n_cells], growth_counts=[],
        start_step=0, wall_time_s=0.0, particle_steps=0, cells_start=n_cells,
    )


def _finish_prepare(drv: _Driver) -> RunResult:
    """Drive a preparation until it is done, then save the strip.

    The strip is done when its cell count is steady: it grew by at most ``steady_tol`` per
    ``steady_window``, on average over the last ``steady_windows`` windows.  proliferate counts
    the windows from the start.  fill first grows with ``prepare.growth_boost`` times faster
    divisions until the strip holds ``prepare.density`` (checked every frame; at most
    ``prepare.max_time``), then runs at the model's rates; its windows start
    ``prepare.relax_time`` later (with ``fill_until_steady = false`` it is done then).  Every
    look at the count is at a step stored in the checkpoint (``next_check``), so a resumed
    preparation looks at the same steps.  The decision and the release step are stored in the
    checkpoint written when it is taken, so a preparation killed after it (while the strip is
    saved and the frame times are rewritten) resumes to the same strip without stepping on.
    """
    cfg, meta, sim = drv.cfg, drv.meta, drv.sim
    p, dt = cfg.prepare, cfg.run.dt
    if not meta.get("steady") and "next_check" not in meta:
        raise SimulationError(f"{drv.folder} is a preparation checkpointed by an older epifinger "
                              "(no next_check); prepare it again")
    fill = p.protocol == "fill"
    target = round(p.density * cfg.box.width * cfg.box.strip_height)
    frame, window, k = meta["frame_every"], max(1, _steps(p.steady_window, dt)), p.steady_windows
    relax = _steps(p.relax_time, dt)
    if fill and "grown_step" not in meta:
        # the growth phase: divisions growth_boost times faster (not state: set again on every
        # resume until the strip has grown)
        sim.P = sim.P._replace(p_div=division_probability(p.growth_boost * cfg.cell.k_div, dt))

    def release(step: int) -> bool:
        meta["steady"] = True
        meta["origin_step"] = sim.origin_step = step  # t = 0: the release
        return True

    def check(step: int) -> bool:
        n = sim.n_cells
        if fill and "grown_step" not in meta:
            meta["growth_counts"].append(n)
            if n < target:
                meta["next_check"] = step + frame
                return False
            meta["grown_step"] = step
            sim.P = sim.P._replace(p_div=division_probability(cfg.cell.k_div, dt))
        if fill and not meta["counts"]:  # the windows have not started
            start = meta["grown_step"] + relax
            if step < start:
                meta["next_check"] = start
                return False
            if not p.fill_until_steady:
                return release(step)
        counts = meta["counts"]
        counts.append(n)
        if len(counts) >= max(3, k + 1) and counts[-1] <= counts[-1 - k] * (1 + p.steady_tol) ** k:
            return release(step)
        meta["next_check"] = step + window
        return False

    if meta.get("steady"):
        reason = "steady"
    elif meta["next_check"] == sim.step and check(sim.step):
        reason = "steady"  # already done where it starts (fill without growth or relaxation)
    else:
        reason = drv.drive(meta["end_step"], check)
    res = RunResult(drv.folder, reason, sim.step, meta["wall_time_s"], meta["cells_start"],
                    sim.n_cells)
    if reason == "interrupted":
        return res
    if reason != "steady":
        rho = sim.n_cells / (cfg.box.width * cfg.box.strip_height)
        if fill and "grown_step" not in meta:
            msg = (f"the strip did not grow to prepare.density = {p.density} within "
                   f"prepare.max_time = {p.max_time} t0 (it reached {rho:.3f} cells/l0^2; "
                   "is the density above the steady density of these parameters?)")
        else:
            msg = (f"the strip did not reach a steady cell count within prepare.max_time = "
                   f"{p.max_time} t0 (it holds {rho:.3f} cells/l0^2; the last counts a "
                   f"window apart: {meta['counts'][-4:]}; raise prepare.steady_tol or "
                   "prepare.max_time)")
        drv.summary("not steady", msg)
        raise SimulationError(msg)
    meta["rng"] = _rng_state(sim.rng)
    save_state(drv.folder / STRIP_FILE, sim.state, meta)
    set_times(drv.folder / "prepare.gsd", meta["origin_step"], sim.dt)
    drv.checkpoint("completed")
    res.exit_reason = "completed"
    return res


def prepare(cfg: Config, out: str | Path, force: bool = False, quiet: bool = False,
            threads: int | None = None) -> RunResult:
    """Prepare a walled strip in folder ``out`` by ``cfg.prepare.protocol``.

    Both protocols run the walled strip with every rule on, divisions included
    (docs/PROTOCOLS.md).  fill places the whole strip at ``prepare.start_density``, grows it
    with faster divisions to ``prepare.density``, relaxes it for ``prepare.relax_time`` and
    goes on until the cell count is steady; proliferate grows a seeded block in the centre
    until the cell count is steady.

    Every argument is checked before ``out`` is created: a bad one raises ConfigError and
    leaves no folder behind.
    """
    out = Path(out)
    check_threads(threads)  # before the folder: a refused --threads leaves nothing behind
    check_preparation(cfg)
    claim_folder(out, force, kind="prepare")
    with Replacement(out, keep_on=(SimulationError,)) as work:
        res = _prepare_in(work, cfg, quiet, threads)
    res.path = out
    return res


def _prepare_in(out: Path, cfg: Config, quiet: bool, threads: int | None) -> RunResult:
    _new_folder(out, "prepare")
    (out / "config.toml").write_text(to_toml(cfg))
    cfg = preparation_config(cfg)
    rng = phase_rng(cfg.run.seed, PHASE_PREPARE)
    state = remove_overlaps(cfg, initial_state(cfg, rng), rng, threads=threads)
    sim = Simulation(cfg, state, rng, threads)
    sim.refresh()
    sim.refill_rng()
    drv = _Driver(out, sim, PHASE_PREPARE, _prepare_meta(cfg, sim.n_cells), "prepare.gsd",
                  append=False, quiet=quiet)
    drv.write_frame()
    drv.checkpoint()
    return _finish_prepare(drv)


# ---------------------------------------------------------------------------- the run
_BOX_KEYS = ("width", "height", "strip_height", "periodic_x")


def _check_strip(cfg: Config, strip_cfg: Config, where: Path) -> None:
    for k in _BOX_KEYS:
        a, b = getattr(cfg.box, k), getattr(strip_cfg.box, k)
        if a != b:
            raise ConfigError(f"box.{k} = {a} differs from the strip in {where} (box.{k} = {b}); "
                              "a run keeps the box of its strip")


def _start_run(out: Path, cfg: Config, quiet: bool, threads: int | None) -> RunResult:
    state, _ = load_state(out / "strip" / STRIP_FILE)
    rng = phase_rng(cfg.run.seed, PHASE_RUN)
    state.ints[I_WALL_TOP] = 1
    sim = Simulation(cfg, state, rng, threads)
    sim.release()
    state.ints[I_REBUILD] = 1
    state.ints[I_NDIVLOG] = 0  # divisions of the preparation are not part of the run
    sim.refill_rng()
    origin = sim.step
    meta = dict(kind="run", phase=PHASE_RUN, version=__version__, origin_step=origin,
                start_step=origin,
                end_step=origin + _steps(cfg.run.until, cfg.run.dt),
                frame_every=max(1, _steps(cfg.output.interval, cfg.run.dt)),
                checkpoint_every=max(1, _steps(cfg.output.checkpoint_interval, cfg.run.dt)),
                wall_time_s=0.0, particle_steps=0, cells_start=sim.n_cells,
                nbuilds_start=int(state.ints[I_NBUILDS]),
                nlimit_start=int(state.ints[I_NLIMIT]))
    drv = _Driver(out, sim, PHASE_RUN, meta, "trajectory.gsd", append=False, quiet=quiet)
    drv.write_frame()
    drv.checkpoint()
    reason = drv.drive(meta["end_step"])
    return RunResult(out, reason, sim.step - origin, meta["wall_time_s"], meta["cells_start"],
                     sim.n_cells)


def run(cfg: Config, out: str | Path, from_dir: str | Path | None = None, force: bool = False,
        quiet: bool = False, threads: int | None = None) -> RunResult:
    """Release a strip and run it to ``cfg.run.until`` in folder ``out``.

    With ``from_dir`` (a finished prepare folder, or a run folder: its ``strip/``) the strip is
    copied into ``out/strip``;
    otherwise it is prepared there first by ``cfg.prepare``.  Every argument (``threads``,
    ``from_dir`` and its box) is checked before ``out`` is created: a bad one raises
    ConfigError and leaves no folder behind.
    """
    out = Path(out)
    check_threads(threads)
    if from_dir is None:  # the strip is prepared here: its keys must hold together
        check_preparation(cfg)
    claim_folder(out, force)
    if from_dir is not None:
        from_dir = Path(from_dir)
        if not (from_dir / STRIP_FILE).is_file() and (from_dir / "strip" / STRIP_FILE).is_file():
            from_dir = from_dir / "strip"  # a run folder: start from the strip it started from
        a, b = from_dir.resolve(), out.resolve()
        if a == b or b in a.parents:
            raise ConfigError(f"--from {str(from_dir)!r} lies in the output folder {str(out)!r}, "
                              "which would be overwritten")
        if not (from_dir / STRIP_FILE).is_file():
            raise ConfigError(f"--from {str(from_dir)!r}: no prepared strip there (expected "
                              f"{from_dir / STRIP_FILE}; make one with `epifinger prepare`)")
        strip_cfg = load_config(from_dir)
        _check_strip(cfg, strip_cfg, from_dir)
        _note_preparation_keys(cfg, strip_cfg)
    with Replacement(out, keep_on=(SimulationError,)) as work:
        res = _run_in(work, cfg, from_dir, quiet, threads)
    res.path = out
    return res


def _note_preparation_keys(cfg: Config, strip_cfg: Config) -> None:
    """Name on stderr the ``prepare.*`` values of ``cfg`` that differ from the strip's: they
    are kept in the run's config.toml (the config is whole) but cannot act on a strip that is
    prepared already."""
    import dataclasses

    differ = [f"prepare.{f.name} = {getattr(cfg.prepare, f.name)!r} (the strip's: "
              f"{getattr(strip_cfg.prepare, f.name)!r})"
              for f in dataclasses.fields(cfg.prepare)
              if getattr(cfg.prepare, f.name) != getattr(strip_cfg.prepare, f.name)]
    if differ:
        from .cliparse import note_line
        note_line(f"{', '.join(differ)} take no effect with --from (the strip is prepared "
                  "already)")


def _run_in(out: Path, cfg: Config, from_dir: Path | None, quiet: bool,
            threads: int | None) -> RunResult:
    _new_folder(out, "run")
    (out / "config.toml").write_text(to_toml(cfg))
    if from_dir is not None:
        (out / "strip").mkdir()
        _write_json(out / "strip" / FOLDER_FILE, {"kind": "prepare", "version": __version__})
        for name in ("config.toml", "summary.json", STRIP_FILE):  # the strip last: it marks done
            if (from_dir / name).exists():
                tmp = out / "strip" / (name + ".tmp")
                shutil.copy2(from_dir / name, tmp)
                os.replace(tmp, out / "strip" / name)
    else:
        try:
            res = prepare(cfg, out / "strip", quiet=quiet, threads=threads)
        except SimulationError as e:
            _write_json(out / "summary.json", {
                "seed": cfg.run.seed, "version": __version__, "steps": 0, "wall_time_s": 0.0,
                "particle_steps_per_s": 0.0, "cells_start": 0, "cells_end": 0,
                "exit_reason": "blowup", "phase": "prepare", "message": str(e)})
            raise
        if res.exit_reason != "completed":
            return res
    return _start_run(out, cfg, quiet, threads)


def resume(out: str | Path, until: float | None = None, quiet: bool = False,
           threads: int | None = None) -> RunResult:
    """Continue a prepare or run folder from its last checkpoint (optionally to a new end).

    A run folder whose run has no checkpoint yet goes on from its strip: it resumes the strip's
    preparation (or takes the finished strip), then releases it.  A folder with nothing to go
    on from (no checkpoint, and for a run folder no strip with one either: the command stopped
    before its first checkpoint, or was refused) raises ConfigError saying so; it is not
    started afresh behind the user's back.
    """
    out = Path(out)
    check_threads(threads)
    if not (out / "config.toml").is_file():
        raise ConfigError(f"{str(out)!r} is not a run folder (no config.toml)")
    cfg = load_config(out)
    if until is not None:
        cfg = cfg.replace(run={"until": until})
    kind = _folder_kind(out)
    if until is not None and kind == "prepare":
        raise ConfigError(f"resume --until: {str(out)!r} is a preparation folder, which runs "
                          "until its cell count is steady (prepare.max_time at most); --until "
                          "applies to run folders")
    ck = checkpoint_path(out)
    if not ck.is_file():
        strip = out / "strip"
        if kind == "run" and checkpoint_path(strip).is_file():
            res = resume(strip, quiet=quiet, threads=threads)  # the preparation goes on
            if res.exit_reason != "completed":
                return res
        elif not (kind == "run" and (strip / STRIP_FILE).is_file()):  # (else: a copied strip)
            cmd = "run CONFIG" if kind == "run" else "prepare CONFIG"
            raise ConfigError(f"{str(out)!r} has no checkpoint to resume from (it stopped "
                              "before its first one); start it again with `epifinger "
                              f"{cmd} -o {out} --force`")
        (out / "config.toml").write_text(to_toml(cfg))
        return _start_run(out, cfg, quiet, threads)
    state, meta = load_state(ck)
    phase = meta["phase"]
    if phase == PHASE_PREPARE:
        cfg = preparation_config(cfg)
    if phase == PHASE_PREPARE and (out / STRIP_FILE).is_file() and meta.get("steady"):
        set_times(out / "prepare.gsd", meta["origin_step"], cfg.run.dt)  # if a kill came first
        summary = json.loads((out / "summary.json").read_text())
        if summary.get("exit_reason") != "completed":
            summary.update(exit_reason="completed", time=0.0)
            _write_json(out / "summary.json", summary)
        return RunResult(out, "completed", int(state.ints[I_STEP]), meta["wall_time_s"],
                         meta["cells_start"], state.n_cells, "the strip is already prepared")
    sim = Simulation(cfg, state, _restore_rng(meta["rng"]), threads)
    if not state.ints[I_REBUILD]:
        sim.rebuild_from_reference()
    if phase == PHASE_RUN:
        meta["end_step"] = meta["origin_step"] + _steps(cfg.run.until, cfg.run.dt)
        if meta["end_step"] <= sim.step:
            t = (sim.step - meta["origin_step"]) * cfg.run.dt
            if until is None:
                raise ConfigError(f"{str(out)!r} is complete (t = {t:.6g} t0 = run.until); to go "
                                  f"on, resume it with --until T, T > {t:.6g}")
            raise ConfigError(f"--until {until:g} is not after the checkpoint's time {t:.6g} t0 "
                              f"of {str(out)!r}; give T > {t:.6g}")
        (out / "config.toml").write_text(to_toml(cfg))
    traj = "prepare.gsd" if phase == PHASE_PREPARE else "trajectory.gsd"
    truncate_after(out / traj, sim.step)
    drv = _Driver(out, sim, phase, meta, traj, append=True, quiet=quiet)
    if phase == PHASE_PREPARE:
        return _finish_prepare(drv)
    reason = drv.drive(meta["end_step"])
    return RunResult(out, reason, sim.step - meta["origin_step"], meta["wall_time_s"],
                     meta["cells_start"], sim.n_cells)


def branch_mismatch(src: Config, cfg: Config, t_b: float) -> str:
    """Why ``cfg`` cannot go on from the end (time ``t_b``) of a run of ``src`` as if it had run
    from the start; empty if it can.

    It can when every key is the same but ``run.until`` (later than ``t_b``) and the events:
    those of ``src`` come first, in the same order, and the others are at ``t_b`` or later.
    """
    a, b = src.to_dict(), cfg.to_dict()
    ea, eb = a.pop("events", []), b.pop("events", [])
    if cfg.run.until <= t_b + 1e-9:
        return f"run.until = {cfg.run.until:g} is not after the branch time {t_b:g}"
    if eb[:len(ea)] != ea:
        return "its [[events]] do not begin with those of the run it goes on from"
    early = [e for e in eb[len(ea):] if e["at"] < t_b - 1e-9]
    if early:
        return (f"its event {early[0]['action']} at t = {early[0]['at']:g} is before the "
                f"branch time {t_b:g}, so the run it goes on from did not have it")
    a["run"].pop("until")
    b["run"].pop("until")
    for sec in a:
        for k in a[sec]:
            if a[sec][k] != b[sec].get(k):
                return (f"{sec}.{k} = {b[sec].get(k)!r} differs from the run it goes on from "
                        f"({a[sec][k]!r})")
    return ""


def branch(src: str | Path, cfg: Config, out: str | Path, force: bool = False,
           quiet: bool = False, threads: int | None = None) -> RunResult:
    """Go on from the end of the completed run ``src`` with ``cfg``, in the new folder ``out``.

    ``cfg`` must be ``src``'s config but for a later ``run.until`` and events added at or after
    ``src``'s end (an ablation at the end of a run that grew the fingers).  ``out`` starts as a
    copy of ``src`` (its strip, its frames, its last checkpoint) and is resumed: the run of
    ``cfg`` from the strip would pass through the same state at ``src``'s end, write the same
    frames up to there (a frame shows the state before the events of its step) and apply its
    events to the same state with the same generator, so ``out`` is bitwise that run
    (``tests/test_restart.py``), for the cost of the steps after the branch time only.  The
    checkpoint's ``branched_from`` says where it came from; ``summary.json``'s wall time and
    particle-steps, like the state's, count from the release, the source's steps included, and
    its ``branch`` entry (like the returned RunResult) counts the branch's own steps and time.
    The source's figures, fields, movies and snapshots are not copied: they describe it.
    """
    src, out = Path(src), Path(out)
    check_threads(threads)
    claim_folder(out, force)
    if not (src / "config.toml").is_file() or _folder_kind(src) != "run":
        raise ConfigError(f"{str(src)!r} is not a run folder")
    try:
        done = json.loads((src / "summary.json").read_text()).get("exit_reason") == "completed"
    except (OSError, ValueError):
        done = False
    if not done or not checkpoint_path(src).is_file():
        raise ConfigError(f"the run {str(src)!r} has not completed (resume it first)")
    state, meta = load_state(checkpoint_path(src))
    src_cfg = load_config(src)
    t_b = (int(state.ints[I_STEP]) - meta["origin_step"]) * src_cfg.run.dt
    why = branch_mismatch(src_cfg, cfg, t_b)
    if why:
        raise ConfigError(f"branch from {str(src)!r}: {why}")
    a, b = src.resolve(), out.resolve()
    if a == b or b in a.parents or a in b.parents:
        raise ConfigError(f"{str(out)!r} and {str(src)!r} lie in each other")
    with Replacement(out, keep_on=(SimulationError,)) as work:
        # the source's run, not its pictures: figures, fields, movies and snapshots describe
        # the source and are not copied
        shutil.copytree(src, work, dirs_exist_ok=True, ignore=shutil.ignore_patterns(
            "*.tmp", ".lock", "figures", "fields", "movie*.mp4", "movie*.gif", "snapshot*.png"))
        (work / "config.toml").write_text(to_toml(cfg))
        meta["branched_from"] = {"run": str(a), "time": t_b, "step": int(state.ints[I_STEP]),
                                 "wall_time_s": meta["wall_time_s"],
                                 "particle_steps": meta["particle_steps"]}
        save_state(checkpoint_path(work), state, meta)
        summary = json.loads((work / "summary.json").read_text())
        summary["exit_reason"] = "running"  # not done until resumed to cfg's end
        _write_json(work / "summary.json", summary)
        res = resume(work, quiet=quiet, threads=threads)
    res.path = out
    # the report line counts the branch's own steps and stepping time (summary.json's
    # "branch" entry too); the totals from the release stay in summary.json
    res.steps -= int(state.ints[I_STEP]) - meta["origin_step"]
    res.wall_time_s -= meta["branched_from"]["wall_time_s"]
    res.message = (res.message + "; " if res.message else "") + \
        f"branched from {str(src)!r} at t = {t_b:g}"
    return res
