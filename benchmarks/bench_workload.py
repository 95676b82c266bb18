"""The real workload: a paper-scale S1 segment, its rate against the regular-cell benchmark,
and where its step goes, pass by pass (issue 19).

    python benchmarks/bench_workload.py --run FOLDER   [--steps 4000 | --until T] [--threads 1]
    python benchmarks/bench_workload.py --strip FOLDER [--preset s1] [--set KEY=VALUE ...]
                                        [--rounds 3] [--regular-n 50000] [--regular-seconds 3]
                                        [--reps 15] [--output-reps 5] [--tmp DIR] [--json]

``--run FOLDER``: a run folder, resumed from its checkpoint as ``epifinger resume`` builds it
(the folder's config.toml, the checkpoint's state and random generator, the neighbour list
rebuilt from the reference positions); e.g. an S1 run made by
``epifinger run s1 --from STRIP --until 500 -o FOLDER`` times the segment t = 500-600, where
the fingers are long.  ``--strip FOLDER``: a prepared strip (a prepare folder, or a run
folder's ``strip/``) released with ``--preset`` (default s1, every rule on, dt = 0.0025) as
``epifinger run PRESET --from FOLDER`` starts it: the segment t = 0-100.  ``--set`` changes
the config in both cases.  Nothing is written into the given folder: the state is loaded into
memory, and the output timings write into a temporary folder (under ``--tmp``; put it on the
disk of the real runs, the checkpoint is fsync'ed).

Printed (``--json``: the same as one JSON object):

* the segment's element-steps per second (``--steps`` steps, default 4000 = 10 t0 at dt =
  0.0025, or up to ``--until`` t0 after the release), each round from the same state (the
  same trajectory, bitwise, as the real run), on ``--threads`` threads (default 1);
* alternating with it, in each of ``--rounds`` rounds, the regular-cell benchmark
  (``epifinger.bench.bench``: a walled box of ``--regular-n`` elements, default 50 000, the
  same threads), and the ratio real / regular per round and its median (the issue's target:
  the real step within 15 % of the regular benchmark, a ratio >= 0.85);
* a breakdown of the step at the segment's midpoint (the state of the first round there):
  every compiled pass of ``sim.kernels`` timed alone, as ``step/order.py:_advance`` calls it,
  walking through one step in its order (each pass on the state the earlier passes left;
  before each of its ``--reps`` timed calls the arrays it writes are restored, so each call
  does the work of one step), medians, less the cost of calling it from Python (the same
  call on zero cells, shown as "+py call": the compiled step does not pay it); the calls
  per step (neighbour builds from ``State.ints[I_NBUILDS]`` over the segment, boundary
  detections every boundary.interval, random-buffer refills, sorts and kernel calls counted
  in the segment, divisions from the tag counter); their sum against the measured step, the
  rest as "other"; the driver between chunks as measured inside the segment (the time of
  ``Simulation.advance`` outside the compiled step: refills, sorting); and writing one frame
  and one checkpoint with the runner's writer (``runner._Driver.write_frame``,
  ``.checkpoint``), per call and per step at output.interval and
  output.checkpoint_interval.

Results go in docs/PERFORMANCE.md ("The real workload").
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

# ---------------------------------------------------------------------------- loading


def _overridden(cfg, overrides):
    from epifinger.io.config import parse_override
    for text in overrides:
        sec, key, value = parse_override(text)
        cfg = cfg.replace(**{sec: {key: value}})
    return cfg


class Source:
    """The loaded start of the segment, in memory; :meth:`simulation` builds a fresh
    Simulation from it, as ``epifinger resume`` (``--run``) or ``epifinger run --from``
    (``--strip``) would."""

    def __init__(self, args):
        from epifinger import runner
        from epifinger.io import config as ioc
        from epifinger.io.checkpoint import checkpoint_path, load_state
        from epifinger.params import ConfigError
        from epifinger.state import I_STEP

        self.threads = args.threads
        if args.run:
            folder = Path(args.run)
            self.kind, self.folder = "run", folder
            if not (folder / "config.toml").is_file():
                raise ConfigError(f"{str(folder)!r} is not a run folder (no config.toml)")
            ck = checkpoint_path(folder)
            if not ck.is_file():
                raise ConfigError(f"{str(folder)!r} has no checkpoint (use --strip for a strip)")
            self.cfg = _overridden(runner.load_config(folder), args.set)
            self.state, self.meta = load_state(ck)
            if self.meta.get("phase") != runner.PHASE_RUN:
                raise ConfigError(f"{str(folder)!r} holds a preparation, not a run; give its "
                                  "folder with --strip once it is prepared")
            self.origin = int(self.meta["origin_step"])
        else:
            folder = Path(args.strip)
            if (not (folder / runner.STRIP_FILE).is_file()
                    and (folder / "strip" / runner.STRIP_FILE).is_file()):
                folder = folder / "strip"  # a run folder: the strip it started from
            if not (folder / runner.STRIP_FILE).is_file():
                raise ConfigError(f"--strip {str(folder)!r}: no prepared strip there")
            self.kind, self.folder = "strip", folder
            self.cfg = ioc.load(args.preset, args.set)
            runner._check_strip(self.cfg, runner.load_config(folder), folder)
            self.state, _ = load_state(folder / runner.STRIP_FILE)
            self.meta = None
            self.origin = int(self.state.ints[I_STEP])

    def simulation(self):
        """A fresh Simulation at the start of the segment, and the run's meta."""
        from epifinger import runner
        from epifinger.engine import Simulation
        from epifinger.state import I_NDIVLOG, I_REBUILD, I_WALL_TOP

        cfg = self.cfg
        state = copy.deepcopy(self.state)
        if self.kind == "run":  # runner.resume
            meta = copy.deepcopy(self.meta)
            sim = Simulation(cfg, state, runner._restore_rng(meta["rng"]), self.threads)
            if not state.ints[I_REBUILD]:
                sim.rebuild_from_reference()
        else:  # runner._start_run
            rng = runner.phase_rng(cfg.run.seed, runner.PHASE_RUN)
            state.ints[I_WALL_TOP] = 1
            sim = Simulation(cfg, state, rng, self.threads)
            sim.release()
            state.ints[I_REBUILD] = 1
            state.ints[I_NDIVLOG] = 0
            sim.refill_rng()
            steps = runner._steps
            meta = dict(kind="run", phase=runner.PHASE_RUN, version=runner.__version__,
                        origin_step=self.origin, start_step=self.origin,
                        end_step=self.origin + steps(cfg.run.until, cfg.run.dt),
                        frame_every=max(1, steps(cfg.output.interval, cfg.run.dt)),
                        checkpoint_every=max(1, steps(cfg.output.checkpoint_interval,
                                                      cfg.run.dt)),
                        wall_time_s=0.0, particle_steps=0, cells_start=sim.n_cells)
        sim.origin_step = self.origin
        return sim, meta


# ---------------------------------------------------------------------------- the segment


class _Counted:
    """The compiled kernels, with the calls of the compiled step counted and timed."""

    def __init__(self, kernels):
        self._k = kernels
        self.calls = 0
        self.time = 0.0

    def advance(self, *args):
        t0 = time.perf_counter()
        code = self._k.advance(*args)
        self.time += time.perf_counter() - t0
        self.calls += 1
        return code

    def __getattr__(self, name):
        return getattr(self._k, name)


class _Timed:
    """A method of the Simulation, counted and timed (set as an instance attribute)."""

    def __init__(self, fn):
        self.fn = fn
        self.calls = 0
        self.time = 0.0

    def __call__(self, *args):
        t0 = time.perf_counter()
        self.fn(*args)
        self.time += time.perf_counter() - t0
        self.calls += 1


def instrument(sim):
    ser = _Counted(sim._serial)
    sim.kernels = ser if sim.kernels is sim._serial else _Counted(sim.kernels)
    sim._serial = ser
    sim.refill_rng = _Timed(sim.refill_rng)
    sim.sort_cells = _Timed(sim.sort_cells)


def drive(sim, meta, end_step):
    """Advance to ``end_step`` in the chunks of the runner's driver (ending at every frame
    step and event; the divisions' log emptied at each frame, as a frame does), applying the
    events due; returns (seconds in ``Simulation.advance``, element-steps)."""
    from epifinger.runner import _steps

    o, fe = meta["origin_step"], meta["frame_every"]
    events = [o + _steps(ev.at, sim.dt) for ev in sim.cfg.events]
    done = meta.setdefault("events_done", [])

    def apply_due():
        for k, st in enumerate(events):
            if st == sim.step and k not in done:
                sim.apply_event(sim.cfg.events[k])
                done.append(k)

    apply_due()
    wall, work = 0.0, 0
    while sim.step < end_step:
        s0 = sim.step
        target = min([end_step, o + (math.floor((s0 - o) / fe) + 1) * fe]
                     + [e for e in events if e > s0])
        n0 = sim.n_cells
        t0 = time.perf_counter()
        sim.advance(target - s0)
        wall += time.perf_counter() - t0
        work += 2 * n0 * (sim.step - s0)
        apply_due()
        if (sim.step - o) % fe == 0:
            sim.pop_divisions()
    return wall, work


def counts(sim):
    from epifinger.state import BOUNDARY, I_NLINKS, LEADER
    s = sim.state
    n = s.n_cells
    return {"elements": 2 * n, "leaders": int(np.sum(s.ctype[:n] == LEADER)),
            "boundary_cells": int(np.sum(s.ctype[:n] == BOUNDARY)),
            "cable_links": int(s.ints[I_NLINKS])}


def detections(sim, s0, s1):
    """Boundary detections the step makes from step s0 to s1 (every boundary.interval)."""
    from epifinger.state import I_BOUNDARY_OFF, I_PHENO, I_PHENO_STEP
    ints = sim.state.ints
    bp = sim.rule_params["boundary"]
    if not ints[I_PHENO] or bp.enabled < 0.5 or ints[I_BOUNDARY_OFF]:
        return 0
    every = max(1, int(bp.interval_steps))
    p = int(ints[I_PHENO_STEP])
    return (s1 - 1 - p) // every - (s0 - 1 - p) // every


def real_round(source, end_step, mid_step, snapshot: bool):
    """One timed segment; with ``snapshot``, also the state at ``mid_step`` (a copy)."""
    from epifinger.state import I_NBUILDS, I_NEXT_TAG

    sim, meta = source.simulation()
    instrument(sim)
    s0, ints = sim.step, sim.state.ints
    b0, tag0 = int(ints[I_NBUILDS]), int(ints[I_NEXT_TAG])
    start = counts(sim)
    w1, e1 = drive(sim, meta, mid_step)
    snap = None
    if snapshot:
        snap = dict(state=copy.deepcopy(sim.state), rng=copy.deepcopy(sim.rng),
                    bins=[a.copy() for a in (sim.bin_start, sim.bin_fill, sim.bin_elems,
                                             sim.bin_of)], meta=copy.deepcopy(meta))
    w2, e2 = drive(sim, meta, end_step)
    ints = sim.state.ints
    steps = sim.step - s0
    kern = [sim._serial] + ([sim.kernels] if sim.kernels is not sim._serial else [])
    wall = w1 + w2
    return {
        "rate": (e1 + e2) / wall, "wall_s": wall, "steps": steps, "element_steps": e1 + e2,
        "start": start, "end": counts(sim),
        "neighbour_builds": int(ints[I_NBUILDS]) - b0,
        "divisions": int(ints[I_NEXT_TAG]) - tag0,
        "detections": detections(sim, s0, sim.step),
        "kernel_calls": sum(k.calls for k in kern), "kernel_s": sum(k.time for k in kern),
        "refills": sim.refill_rng.calls, "refill_s": sim.refill_rng.time,
        "sorts": sim.sort_cells.calls, "sort_s": sim.sort_cells.time,
    }, snap


# ---------------------------------------------------------------------------- the passes


def _median_time(call, writes, reps):
    """Median over ``reps`` calls (after one untimed) of ``call()``, each on the arrays
    ``writes`` restored to what they held before the first; returns (seconds, last result).
    The arrays are left as one call leaves them (the state after this pass)."""
    saved = [a.copy() for a in writes]
    times, out = [], None
    for k in range(reps + 1):
        for a, b in zip(writes, saved):
            a[...] = b
        t0 = time.perf_counter()
        out = call()
        dt = time.perf_counter() - t0
        if k:
            times.append(dt)
    return float(np.median(times)), out


def _from_snapshot(source, snap):
    from epifinger.engine import Simulation
    sim = Simulation(source.cfg, copy.deepcopy(snap["state"]), copy.deepcopy(snap["rng"]),
                     source.threads)
    sim.bin_start, sim.bin_fill, sim.bin_elems, sim.bin_of = [a.copy() for a in snap["bins"]]
    sim.origin_step = source.origin
    return sim


def _pass_time(fn, writes, reps):
    """A compiled pass timed from Python: ``fn(k)`` runs it over k cells (the step's size, or
    0 for the cost of the call itself: numba's dispatch of its arguments, which the compiled
    step does not pay).  Returns (seconds of the work, seconds of the call, the result of
    the last call on the full size); the arrays ``writes`` are left as one call leaves them."""
    saved = [a.copy() for a in writes]
    empty, _ = _median_time(lambda: fn(0), writes, reps)
    for a, b in zip(writes, saved):
        a[...] = b
    whole, res = _median_time(lambda: fn(None), writes, reps)
    return max(0.0, whole - empty), empty, res


def passes(source, snap, reps):
    """Each pass of one step timed alone on the snapshot, in the step's order.

    Returns ({name: seconds of work per call}, {name: seconds of the call from Python},
    the kernel variant's name); a pass absent does not run in this workload."""
    from epifinger.engine import SERIAL_BELOW, numba_threads
    from epifinger.rules.leaders import leader_pass
    from epifinger.state import (I_BOUNDARY_OFF, I_CABLE_OFF, I_CURSOR, I_NBUILDS, I_NCELLS,
                                 I_NDIVLOG, I_NLINKS, I_PHENO, I_REBUILD)
    from epifinger.step.division import _divide
    from epifinger.step.neighbours import grid_shape

    sim = _from_snapshot(source, snap)
    s, P, t = sim.state, sim.P, sim.tables
    lq, bq, cq = (sim.rule_params[k] for k in ("leaders", "boundary", "cable"))
    kern = sim._serial if s.n_elements < SERIAL_BELOW else sim.kernels
    out, call = {}, {}

    def run(key, fn, writes):
        out[key], call[key], res = _pass_time(fn, writes, reps)
        return res

    with numba_threads(sim.threads):
        # the random buffer, refilled alone (on copies of the generator)
        rng0 = copy.deepcopy(sim.rng)
        cursor = int(s.ints[I_CURSOR])

        def refill():
            sim.rng = copy.deepcopy(rng0)
            t0 = time.perf_counter()
            sim.refill_rng()
            return time.perf_counter() - t0
        buf0 = s.rng_buf.copy()
        out["refill"] = float(np.median([refill() for _ in range(reps + 1)][1:]))
        s.rng_buf, sim.rng = buf0, rng0
        s.ints[I_CURSOR] = cursor
        # the spatial sort (on copies of the state: it permutes the cells)
        st0 = s

        def sort():
            sim.state = copy.deepcopy(st0)
            t0 = time.perf_counter()
            sim.sort_cells()
            return time.perf_counter() - t0
        out["sort"] = float(np.median([sort() for _ in range(reps + 1)][1:]))
        sim.state = s = st0
        # 0. resources, as the engine provides them before the step
        n = s.n_cells
        maxdiv = int(P.max_divisions_per_step)
        pheno = bool(s.ints[I_PHENO])
        if len(s.ctype) - n < maxdiv:
            s.grow(int(s.capacity * 1.5) + 2 * maxdiv)
            sim._scratch(len(s.x))
        if s.ints[I_CURSOR] + 2 * n + 2 * pheno + 4 * maxdiv > len(s.rng_buf):
            sim.refill_rng()
        if s.ints[I_NDIVLOG] + maxdiv > len(s.divlog):
            s.grow_divlog(2 * len(s.divlog))
        nbx, nby = grid_shape(P)
        bins = (sim.bin_start, sim.bin_fill, sim.bin_elems, sim.bin_of)

        def size(k):
            return n if k is None else k
        # 1. the neighbour list (timed on the state's arrays, then put back: the step builds
        # only when flagged, and the phenotype rules read the bins of the last build)
        saved = [a.copy() for a in (s.nbr, s.nn, *bins, s.rcc_ref)]

        def build(k):
            return kern.build_neighbors(P, s.x, 2 * size(k), s.nbr, s.nn, *bins, s.rcc,
                                        s.rcc_ref, False)
        most = build(None)
        if most > s.nbr.shape[1]:  # as the engine does (the list is built afresh below)
            s.widen_neighbors(int(most * 1.25) + 4)
        most = run("build", build, (s.nbr, s.nn, *bins, s.rcc_ref))
        if s.ints[I_REBUILD]:  # the step would build now: keep it
            s.xref[: 2 * n] = s.x[: 2 * n]
            s.ints[I_REBUILD] = 0
            s.ints[I_NBUILDS] += 1
        else:
            for a, b in zip((s.nbr, s.nn, *bins, s.rcc_ref), saved):
                a[...] = b
        # the compiled step, called for no step: the cost of one call from Python
        st, scr = s.arrays(), sim.scratch()
        args = [P, t, sim.R, s.ints, 0, st, scr]
        out["dispatch"], _ = _median_time(lambda: kern.advance(*args), [], 10 * reps)
        # 2. the force pass
        run("force", lambda k: kern.force_pass(P, t, sim.R, st, scr, 2 * size(k)),
            (s.v, s.m, s.T))
        # 3. the phenotype rules
        if pheno:
            cur = int(s.ints[I_CURSOR])
            lw = (s.ints, s.ctype, s.motile, s.front, s.g, s.mext, sim.lead, sim.cand, sim.gt,
                  sim.gl)

            def lp(q):
                return lambda k: leader_pass(
                    P, q, s.ints, size(k), s.x, s.vm, s.ctype, s.motile, s.front, s.g, s.mext,
                    s.zones, sim.bin_start, sim.bin_elems, nbx, nby, s.rng_buf[cur],
                    s.rng_buf[cur + 1], sim.lead, sim.cand, sim.gt, sim.gl, sim.sj, sim.sx,
                    sim.sy)
            graded = lq.graded > 0.5
            if graded:  # the pass without the graded field (then put back)
                q0 = lq._replace(graded=0.0)
                saved = [a.copy() for a in lw]
                run("leader", lp(q0), lw)
                for a, b in zip(lw, saved):
                    a[...] = b
                bare = out["leader"]
            nlead = run("leader", lp(lq), lw)
            if graded:
                out["graded"], call["graded"] = max(0.0, out["leader"] - bare), 0.0
                out["leader"] = bare
            s.ints[I_CURSOR] += 2
            if bq.enabled > 0.5 and not s.ints[I_BOUNDARY_OFF]:
                run("boundary", lambda k: kern.boundary_pass(
                    P, bq, size(k), s.x, s.ctype, sim.bin_start, sim.bin_elems, nbx, nby,
                    sim.bflags, sim.cj, sim.cx, sim.cy), (s.ctype, sim.bflags))
                if cq.enabled > 0.5 and not s.ints[I_CABLE_OFF]:
                    s.ints[I_NLINKS] = run("links", lambda k: kern.link_pass(
                        P, cq, size(k), s.x, s.ctype, sim.bin_start, sim.bin_elems, nbx, nby,
                        sim.lead, nlead, sim.sel, s.links, sim.cj, sim.cx, sim.cy, sim.cd),
                        (s.links, sim.sel))
            if s.ints[I_NLINKS] > 0:
                run("cable", lambda k: kern.late_pass(P, t, sim.R, st, 2 * size(k)),
                    (s.v, s.T))
        # 4. the cell pass
        nbad, _, _, _ = run("cell", lambda k: kern.cell_pass(
            P, t.R_div, size(k), s.x, s.v, s.xref, s.vm, s.ctype, s.motile, s.front, s.g,
            s.clen, s.rcc, s.invrcc, s.rcc_ref, s.status, s.divflag, s.rng_buf,
            s.ints[I_CURSOR]), (s.x, s.v, s.vm, s.motile, s.front, s.clen, s.rcc, s.invrcc,
                                s.status, s.divflag))
        if nbad:
            raise RuntimeError("a fault in the breakdown's cell pass")
        s.ints[I_CURSOR] += 2 * n
        # 6. one division (the longest cell flagged), on the arrays restored each time
        s.divflag[:n] = 0
        s.divflag[int(np.argmax(s.clen[:n]))] = 1
        run("division", lambda k: _divide(
            P, s.ints, size(k), s.x, s.v, s.m, s.T, s.g, s.mext, s.links, s.vm, s.ctype,
            s.motile, s.front, s.tag, s.parent, s.clen, s.rcc, s.invrcc, s.divflag, s.rng_buf,
            s.divlog), (s.ints, s.x, s.v, s.m, s.T, s.g, s.mext, s.links, s.vm, s.ctype,
                        s.motile, s.front, s.tag, s.parent, s.clen, s.rcc, s.invrcc, s.divflag,
                        s.divlog))
        assert s.ints[I_NCELLS] == n + 1
    return out, call, ("serial" if kern is sim._serial else "parallel")


def output_times(source, snap, reps, tmp):
    """One frame and one checkpoint written by the runner's driver into a temporary folder."""
    from epifinger import runner
    from epifinger.io.trajectory import make_frame

    sim = _from_snapshot(source, snap)
    meta = copy.deepcopy(snap["meta"])
    with tempfile.TemporaryDirectory(dir=tmp, prefix="bench_workload_") as d:
        drv = runner._Driver(Path(d), sim, runner.PHASE_RUN, meta, "trajectory.gsd",
                             append=False, quiet=True)
        frame, detach, make, ck = [], [], [], []
        b = sim.cfg.box
        for k in range(reps + 1):
            t0 = time.perf_counter()
            drv.write_frame()
            t1 = time.perf_counter()
            drv.checkpoint()
            t2 = time.perf_counter()
            runner.detached_leaders(sim.state, sim.cfg)
            t3 = time.perf_counter()
            make_frame(sim.state, (b.width, b.height), drv.time(), sim.pop_divisions(),
                       b.periodic_x)
            t4 = time.perf_counter()
            if k:
                frame.append(t1 - t0)
                ck.append(t2 - t1)
                detach.append(t3 - t2)
                make.append(t4 - t3)
        drv.writer.close()
    return {"frame": float(np.median(frame)), "checkpoint": float(np.median(ck)),
            "frame_detached_leaders": float(np.median(detach)),
            "frame_make": float(np.median(make))}


# ---------------------------------------------------------------------------- the report

ROWS = [  # key, label, what counts its calls per step
    ("build", "neighbour-list build", "neighbour_builds"),
    ("force", "force pass", "step"),
    ("leader", "leader pass (eligibility, selection)", "step"),
    ("graded", "graded field", "step"),
    ("boundary", "boundary detection", "detections"),
    ("links", "cable links", "detections"),
    ("cable", "cable force", "step"),
    ("cell", "cell pass", "step"),
    ("division", "divisions (one)", "divisions"),
    ("refill", "random buffer refill", "refills"),
    ("sort", "sort of the cells", "sorts"),
    ("dispatch", "call of the compiled step", "kernel_calls"),
]


def breakdown(pass_s, call_s, seg, n_el, measured_step, out_s, meta):
    rows = []
    for key, label, per in ROWS:
        if key not in pass_s:
            continue
        rate = 1.0 if per == "step" else seg[per] / seg["steps"]
        rows.append({"pass": key, "label": label, "per_call_ms": 1e3 * pass_s[key],
                     "python_call_ms": 1e3 * call_s[key] if key in call_s else None,
                     "calls_per_step": rate, "per_step_ms": 1e3 * pass_s[key] * rate,
                     "ns_per_element_step": 1e9 * pass_s[key] * rate / n_el})
    total = sum(r["per_step_ms"] for r in rows)
    for r in rows:
        r["share_of_measured"] = r["per_step_ms"] / (1e3 * measured_step)
    fe, ce = meta["frame_every"], meta["checkpoint_every"]
    output = [{"pass": k, "label": label, "per_call_ms": 1e3 * out_s[k],
               "calls_per_step": 1.0 / every, "per_step_ms": 1e3 * out_s[k] / every,
               "ns_per_element_step": 1e9 * out_s[k] / every / n_el}
              for k, label, every in (("frame", "frame (write_frame)", fe),
                                      ("checkpoint", "checkpoint", ce))]
    return {"elements": n_el, "passes": rows, "sum_ms": total,
            "measured_step_ms": 1e3 * measured_step,
            "other_ms": 1e3 * measured_step - total,
            "sum_ns_per_element_step": 1e6 * total / n_el,
            "measured_ns_per_element_step": 1e9 * measured_step / n_el,
            "output": output, "output_parts_ms": {k: 1e3 * v for k, v in out_s.items()},
            "step_with_output_ms": 1e3 * measured_step + sum(o["per_step_ms"] for o in output)}


def print_report(r):
    w = r["workload"]
    print(f"real workload: {w['source']} ({w['kind']}), t = {w['t_start']:g} -> {w['t_end']:g} "
          f"t0, {w['steps']} steps of dt = {w['dt']:g}, {w['threads']} thread(s), "
          f"{w['kernels']} kernels")
    a, b = w["start"], w["end"]
    print(f"  elements {a['elements']} -> {b['elements']}, leaders {a['leaders']} -> "
          f"{b['leaders']}, boundary cells {a['boundary_cells']} -> {b['boundary_cells']}, "
          f"cable links {a['cable_links']} -> {b['cable_links']}")
    seg = w["segment"]
    print(f"  per {seg['steps']} steps: {seg['neighbour_builds']} neighbour builds, "
          f"{seg['detections']} boundary detections, {seg['divisions']} divisions, "
          f"{seg['refills']} refills, {seg['sorts']} sorts, {seg['kernel_calls']} calls of the "
          "compiled step")
    print()
    print(f"{'round':>5} {'real [el-steps/s]':>18} {'regular ' + str(r['regular_n']):>16} "
          f"{'real/regular':>13}")
    for k, x in enumerate(r["rounds"], 1):
        print(f"{k:>5} {x['real']:>18.4g} {x['regular']:>16.4g} {x['ratio']:>13.3f}")
    m = r["median"]
    print(f"{'median':>5} {m['real']:>17.4g} {m['regular']:>16.4g} {m['ratio']:>13.3f}"
          f"   (ratio of medians {m['ratio_of_medians']:.3f}; target >= 0.85)")
    print()
    d = r["breakdown"]
    print(f"breakdown at t = {d['t']:g} t0 ({d['elements']} elements), each pass alone, medians "
          f"of {d['reps']} calls")
    print(f"{'pass':<38} {'ms/call':>9} {'(+py call)':>10} {'calls/step':>11} {'ms/step':>9} "
          f"{'ns/el-step':>11} {'share':>6}")

    def line(label, per_call, rate, per_step, ns, share=None, py=None):
        pc = f"{per_call:>9.4f}" if per_call is not None else " " * 9
        pp = f"{py:>10.4f}" if py is not None else " " * 10
        rt = f"{rate:>11.4g}" if rate is not None else " " * 11
        sh = f"{100 * share:>5.1f}%" if share is not None else ""
        print(f"{label:<38} {pc} {pp} {rt} {per_step:>9.4f} {ns:>11.2f} {sh}")
    ms, n_el = d["measured_step_ms"], d["elements"]
    for p in d["passes"]:
        line(p["label"], p["per_call_ms"], p["calls_per_step"], p["per_step_ms"],
             p["ns_per_element_step"], p["share_of_measured"], p["python_call_ms"])
    line("sum of the passes", None, None, d["sum_ms"], d["sum_ns_per_element_step"],
         d["sum_ms"] / ms)
    line("measured step (segment median)", None, None, ms, d["measured_ns_per_element_step"],
         1.0)
    line("other (measured - sum)", None, None, d["other_ms"], 1e6 * d["other_ms"] / n_el,
         d["other_ms"] / ms)
    dr = r["driver_in_segment"]
    print(f"driver between chunks, in the segment (advance minus the compiled step): "
          f"{dr['per_step_ms']:.4f} ms/step ({100 * dr['per_step_ms'] / ms:.1f} %; refills "
          f"{dr['refill_per_step_ms']:.4f}, sorts {dr['sort_per_step_ms']:.4f}, the rest "
          f"{dr['rest_per_step_ms']:.4f})")
    for p in d["output"]:
        line("output: " + p["label"], p["per_call_ms"], p["calls_per_step"], p["per_step_ms"],
             p["ns_per_element_step"], p["per_step_ms"] / ms)
    op = d["output_parts_ms"]
    print(f"  (a frame: detached_leaders {op['frame_detached_leaders']:.3f} ms, make_frame "
          f"{op['frame_make']:.3f} ms, the rest is the GSD write and flush)")
    print(f"step with output: {d['step_with_output_ms']:.4f} ms "
          f"({1e6 * d['step_with_output_ms'] / n_el:.2f} ns per element-step)")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    src = ap.add_mutually_exclusive_group(required=True)
    src.add_argument("--run", metavar="FOLDER", help="a run folder: start from its checkpoint")
    src.add_argument("--strip", metavar="FOLDER", help="a prepared strip: release it")
    ap.add_argument("--preset", default="s1", help="config of --strip (a preset or TOML file; "
                    "default s1)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="change a setting of the config, e.g. run.dt=0.005")
    seg = ap.add_mutually_exclusive_group()
    seg.add_argument("--steps", type=int, default=None,
                     help="length of the segment in steps (default 4000)")
    seg.add_argument("--until", type=float, default=None,
                     help="end of the segment, t0 after the release")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--regular-n", type=int, default=50000,
                    help="elements of the regular-cell benchmark (default 50000)")
    ap.add_argument("--regular-seconds", type=float, default=3.0,
                    help="timed seconds of the regular benchmark per round (default 3)")
    ap.add_argument("--reps", type=int, default=15, help="timed calls per pass (median)")
    ap.add_argument("--output-reps", type=int, default=5,
                    help="frames and checkpoints written for their timing (median)")
    ap.add_argument("--tmp", default=None, help="where the output timings write (a temporary "
                    "folder inside it; default: the system's)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)

    from epifinger.bench import bench
    from epifinger.engine import check_threads
    from epifinger.params import ConfigError
    from epifinger.runner import _steps

    if args.rounds < 1 or args.reps < 1 or args.output_reps < 1:
        sys.exit("bench_workload: --rounds, --reps and --output-reps must be at least 1")
    try:
        args.threads = check_threads(args.threads)
        source = Source(args)
    except ConfigError as e:
        sys.exit(f"bench_workload: {e}")
    sim, meta = source.simulation()
    dt, start = sim.dt, sim.step
    if args.until is not None:
        end = source.origin + _steps(args.until, dt)
        if end <= start:
            sys.exit(f"bench_workload: --until {args.until:g} is not after the start, t = "
                     f"{(start - source.origin) * dt:g} t0")
    else:
        end = start + (4000 if args.steps is None else args.steps)
        if end <= start:
            sys.exit("bench_workload: --steps must be positive")
    mid = start + (end - start) // 2
    sim.advance(min(20, end - start))  # loads the compiled kernels (not timed)
    del sim

    rounds, segs, snap = [], [], None
    for k in range(args.rounds):
        r, s = real_round(source, end, mid, snapshot=k == 0)
        snap = s if k == 0 else snap
        segs.append(r)
        g = bench(args.regular_n, threads=args.threads, seconds=args.regular_seconds)
        rounds.append({"real": r["rate"], "regular": g["particle_steps_per_s"],
                       "ratio": r["rate"] / g["particle_steps_per_s"],
                       "regular_elements": g["n_actual"]})
        print(f"round {k + 1}: real {r['rate']:.4g}, regular {g['particle_steps_per_s']:.4g} "
              "element-steps/s", file=sys.stderr)
    seg = segs[0]
    pass_s, call_s, variant = passes(source, snap, args.reps)
    out_s = output_times(source, snap, args.output_reps, args.tmp)
    n_mid = 2 * int(snap["state"].n_cells)
    rate = float(np.median([r["real"] for r in rounds]))
    measured_step = n_mid / rate
    d = breakdown(pass_s, call_s, seg, n_mid, measured_step, out_s, meta)
    d.update(t=(mid - source.origin) * dt, reps=args.reps)
    # the driver inside the segments, per step (median over the rounds)
    drv = [(r["wall_s"] - r["kernel_s"]) / r["steps"] for r in segs]
    result = {
        "workload": {"source": str(source.folder), "kind": source.kind,
                     "config": args.preset if source.kind == "strip" else "config.toml",
                     "set": args.set, "t_start": (start - source.origin) * dt,
                     "t_end": (end - source.origin) * dt, "steps": end - start, "dt": dt,
                     "threads": args.threads, "kernels": variant,
                     "start": seg["start"], "end": seg["end"],
                     "segment": {k: seg[k] for k in ("steps", "neighbour_builds", "detections",
                                                     "divisions", "refills", "sorts",
                                                     "kernel_calls")},
                     "segments": segs},
        "regular_n": args.regular_n,
        "rounds": rounds,
        "median": {"real": rate,
                   "regular": float(np.median([r["regular"] for r in rounds])),
                   "ratio": float(np.median([r["ratio"] for r in rounds]))},
        "breakdown": d,
        "driver_in_segment": {
            "per_step_ms": 1e3 * float(np.median(drv)),
            "refill_per_step_ms": 1e3 * float(np.median([r["refill_s"] / r["steps"]
                                                         for r in segs])),
            "sort_per_step_ms": 1e3 * float(np.median([r["sort_s"] / r["steps"] for r in segs])),
        },
    }
    m = result["median"]
    m["ratio_of_medians"] = m["real"] / m["regular"]
    dr = result["driver_in_segment"]
    dr["rest_per_step_ms"] = dr["per_step_ms"] - dr["refill_per_step_ms"] - dr["sort_per_step_ms"]
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print_report(result)


if __name__ == "__main__":
    main()
