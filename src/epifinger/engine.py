"""The engine: compiled steps over a State, driven by a resolved Config.

:class:`Simulation` owns the state, the run's random generator and the parameter vector, and
advances in chunks of compiled steps.  Between chunks (never inside a step) it grows arrays,
refills the random buffer and widens the neighbour list when the kernel asks; these never
change the trajectory, so the result of a run does not depend on how it was chunked, resumed
or threaded.

The order of one step is written once, in the docstring of ``step.order._advance`` (and
in docs/ARCHITECTURE.md): resources, neighbour list, force pass, the phenotype rules once
released (leaders and the graded field, boundary cells, cable links, cable force), cell pass,
faults, divisions.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from . import rules as _rules  # noqa: F401  (registers the model's rules)
from .params import Config, ConfigError
from .rules import adhesion as _adhesion
from .rules import cable as _cable
from .step import layout as lay
from .step import terms
from .step.neighbours import grid_shape
from .step.order import kernels as step_kernels
from .state import (
    BOUNDARY, I_BOUNDARY_OFF, I_CABLE_OFF, I_CURSOR, I_ERR_CELL, I_LEADERS_OFF, I_NBR_NEED,
    I_NCELLS,
    I_NDIVLOG, I_NLINKS, I_NZONES, I_PHENO, I_PHENO_STEP, I_REBUILD, I_REMOVED, I_SORTED,
    I_STEP, I_WALL_TOP, LEADER, MAX_LINKS, REGULAR, State,
)

__all__ = ["Simulation", "SimulationError", "blowup_cause", "build_parameters",
           "rule_parameters", "check_threads", "division_probability",
           "phenotypes_enabled"]


SERIAL_BELOW = 6000  # elements; measured crossover of the serial and 2-thread kernels


def check_threads(threads: int | None) -> int:
    """The thread count to use: ``threads``, or numba's current one; 1..NUMBA_NUM_THREADS."""
    if threads is None:
        return int(numba.get_num_threads())
    most = numba.config.NUMBA_NUM_THREADS
    if not 1 <= int(threads) <= most:
        raise ConfigError(f"--threads {threads}: must be between 1 and NUMBA_NUM_THREADS = {most}")
    return int(threads)


class SimulationError(RuntimeError):
    """The model blew up; the message names the cell, the step and the cause."""


#: the keys of the forces that a blow-up diagnosis compares with their defaults
_FORCE_KEYS = ("cell.m_front_motile", "cell.m_front_nonmotile", "cell.m_rear", "cell.f_contr",
               "cell.f_exp", "adhesion.f_adh_rr", "adhesion.f_adh_rb", "adhesion.f_adh_bb",
               "adhesion.f_adh_leader", "leader.m_max", "leader.f_contr", "boundary.f_contr",
               "graded.f_adh_ext", "graded.f_contr_ext", "cable.f_contr", "wall.stiffness")
#: the friction key of each cell type
_XI_KEYS = {REGULAR: "cell.xi", BOUNDARY: "boundary.xi", LEADER: "leader.xi"}
_FAR_OFF = 2.0  # a value this many times off its default is a suspect


def _value(cfg: Config, key: str):
    sec, name = key.split(".")
    return getattr(getattr(cfg, sec), name)


def blowup_cause(cfg: Config, speed: float, xi: float, types=(REGULAR,)) -> str:
    """The likely cause of an unstable step, in words, for a blow-up message.

    An element moves ``v dt`` per step with ``v = F / xi``, so a step overshoots when the
    friction ``xi`` is tiny, the time step ``run.dt`` is big, or the forces ``F`` (propulsion,
    adhesion, contraction) are set high.  The suspect is the one of these three that lies the
    most times away from its built-in default (at least ``_FAR_OFF`` times); the frictions
    looked at are those of the cell types in ``types``.

    Parameters
    ----------
    cfg : Config
        The configuration the step ran with (``run.dt`` is its time step).
    speed : float
        Speed of the element that overshot [l0/t0] (not finite: unknown).
    xi : float
        Friction of that element [F0 t0/l0].
    types : iterable of int
        Cell types present in the state (whose frictions count).

    Returns
    -------
    str
        One clause: what the element did, and ``likely cause: ...`` with the key to change.
    """
    defaults = Config()
    dt = cfg.run.dt
    dt_key = "run.dt"
    if cfg.prepare.dt > 0 and cfg.prepare.dt == dt:
        dt_key = "run.dt (prepare.dt in a preparation)"
    if math.isfinite(speed):
        what = (f"it moved {speed * dt:.3g} l0 (max {cfg.engine.max_displacement:g}) at "
                f"v = F/xi = {speed:.3g} l0/t0, F = {xi * speed:.3g} F0, xi = {xi:.3g} F0 t0/l0, "
                f"dt = {dt:g} t0")
    else:
        what = f"its velocity F/xi is not finite (xi = {xi:.3g} F0 t0/l0, dt = {dt:g} t0)"
    suspects = []  # (times off the default, text)
    for t in sorted(set(types)):
        key = _XI_KEYS.get(int(t))
        if key is None:
            continue
        v, d = _value(cfg, key), _value(defaults, key)
        suspects.append((d / v, f"the friction {key} = {v:g} F0 t0/l0 is {d / v:.3g} times "
                                f"below its default {d:g}: a tiny friction makes v = F/xi huge; "
                                f"raise {key}"))
    d_dt = defaults.run.dt
    # the advice quotes this config's step: a preset may run below the built-in default (the
    # sN presets and demo at 0.0025, half of it), and going back up to the default is no cure
    suspects.append((dt / d_dt, f"the time step {dt_key} = {dt:g} t0 is {dt / d_dt:.3g} times "
                                f"its default (the built-in {d_dt:g}; a preset may set less): "
                                f"the explicit step overshoots; reduce it below {dt:g} t0, e.g. "
                                f"to {dt / 2:g}"))
    forces = [(_value(cfg, k) / _value(defaults, k), k) for k in _FORCE_KEYS
              if _value(defaults, k) > 0]
    r, k = max(forces)
    suspects.append((r, f"the force {k} = {_value(cfg, k):g} F0 is {r:.3g} times its default "
                        f"{_value(defaults, k):g}: forces that strong need a run.dt below this "
                        f"run's {dt:g} t0, or lower {k}"))
    factor, text = max(suspects, key=lambda s: s[0])
    if factor < _FAR_OFF:
        text = (f"no friction, time step or force is far from its default; the step is "
                f"unstable for these parameters: reduce {dt_key}")
    return f"{what}; likely cause: {text}"


def division_probability(k_div: float, dt: float) -> float:
    """Probability per step that a cell past its threshold divides: 1 - exp(-k_div dt)."""
    return -math.expm1(-k_div * dt)


def build_parameters(cfg: Config, wall_top: bool = True):
    """The step's parameters (``step.layout.StepParams``, by name) and the per-type tables
    (``step.layout.Tables``) from a Config."""
    c, a, b, w = cfg.cell, cfg.adhesion, cfg.box, cfg.wall
    dt = cfg.run.dt
    P = lay.StepParams(
        dt=dt, width=b.width, height=b.height,
        y_top=b.strip_height if wall_top else -1.0,
        wall_stiffness=w.stiffness, wall_range=w.range,
        R_cc_factor=a.R_cc_factor, R_cc_min=a.R_cc_min, R_cc_max=a.R_cc_max,
        R_rep_factor=a.R_rep_factor, R_contr=c.R_contr,
        l_cap=c.contraction_cap * c.R_contr, f_exp=c.f_exp,
        m_front_motile=c.m_front_motile, m_front_nonmotile=c.m_front_nonmotile,
        m_rear=c.m_rear, p_plus=-math.expm1(-c.k_plus * dt), k_minus0=c.k_minus0,
        c_trans=c.c_trans, t_relax=c.t_relax, p_div=division_probability(c.k_div, dt),
        division_radius=c.division_radius, skin=cfg.engine.skin,
        max_displacement=cfg.engine.max_displacement, R_div_ext=cfg.graded.R_div_ext,
        xi_ext=cfg.graded.xi_ext, periodic_x=1.0 if b.periodic_x else 0.0,
        R_list=a.R_cc_max + cfg.engine.range_grow + cfg.engine.skin,
        max_divisions_per_step=float(cfg.engine.max_divisions_per_step),
        range_grow=cfg.engine.range_grow, division_min_radius=c.division_min_radius,
        # (without the graded field nothing would relax it back: the daughter copies g = 0)
        leader_daughter_g=(1.0 if cfg.graded.enabled and cfg.graded.leader_daughter_g == "one"
                           else -1.0),
        step_limit=cfg.engine.step_limit)
    P = lay.StepParams(*(float(v) for v in P))

    types = (REGULAR, BOUNDARY, LEADER)
    fcontr = np.array([c.f_contr, cfg.boundary.f_contr, cfg.leader.f_contr])
    xi = np.array([c.xi, cfg.boundary.xi, cfg.leader.xi])
    mextra = np.array([0.0, 0.0, cfg.leader.m_max])
    rdiv = np.array([c.R_div, c.R_div, cfg.leader.R_div])
    fadh = np.empty((3, 3))
    # graded adhesion: f_adh_ext mean(g) between followers (regular or boundary); a pair with a
    # leader has f_adh_leader whatever the follower's g (SI, "The leader cell and its effects")
    pair = {(REGULAR, REGULAR): a.f_adh_rr, (REGULAR, BOUNDARY): a.f_adh_rb,
            (BOUNDARY, BOUNDARY): a.f_adh_bb}
    for i in types:
        for j in types:
            if LEADER in (i, j):
                fadh[i, j] = a.f_adh_leader
            else:
                fadh[i, j] = pair[(min(i, j), max(i, j))]
    G = cfg.graded
    # the graded increments at g = 1 (graded.rule): "added", the SI's increments on top of every
    # follower's own base value; "interpolate", each follower goes from its own base value to
    # what a regular follower reaches at g = 1 (regular base + increment), so no boundary cell
    # or pair exceeds it (a regular cell's increment is the SI's, exactly)
    gfcontr = np.full(3, G.f_contr_ext)
    gadh = np.full((3, 3), 0.5 * G.f_adh_ext)
    if G.rule == "interpolate":
        for t in types:
            gfcontr[t] = max(0.0, G.f_contr_ext + (c.f_contr - fcontr[t]))
            for u in types:
                gadh[t, u] = 0.5 * max(0.0, G.f_adh_ext + (a.f_adh_rr - fadh[t, u]))
    gadh[LEADER, :] = 0.0
    gadh[:, LEADER] = 0.0
    return P, lay.Tables(f_contr=fcontr, f_contr_ext=gfcontr, xi=xi, inv_xi=1.0 / xi,
                         m_max=mextra, f_adh=fadh, f_adh_g=gadh, R_div=rdiv)


def phenotypes_enabled(cfg: Config) -> bool:
    """Whether any phenotype rule acts after the release (else none runs, no uniform is drawn)."""
    return cfg.leader.enabled or cfg.boundary.enabled or cfg.cable.enabled


def rule_parameters(cfg: Config, rules=None) -> dict:
    """Each rule's parameters from a Config, by rule name (default: the registered rules)."""
    rules = terms.registered() if rules is None else rules
    return {r.name: r.parameters(cfg) for r in rules}


class Simulation:
    """A tissue advancing under one Config.

    Parameters
    ----------
    cfg : the resolved configuration.
    state : the tissue; its ``ints[I_WALL_TOP]`` says whether the upper wall is in place.
    rng : the run's only random generator (it fills ``state.rng_buf``).
    threads : number of threads (default: numba's current setting).  One thread uses the serial
        kernels; results are bitwise identical for any number.
    rules : the step's rules (``step.terms.Rule``), in order (default: the registered ones,
        ``step.terms.registered()``); with ``engine.pair_list = "half"`` the adhesion rule is
        replaced by its half-list form (``rules.adhesion.HALF_RULE``).
    """

    def __init__(self, cfg: Config, state: State, rng: np.random.Generator,
                 threads: int | None = None, rules=None):
        self.cfg = cfg
        self.state = state
        self.rng = rng
        self.threads = check_threads(threads)
        self.rules = terms.registered() if rules is None else tuple(rules)
        self.rules = _adhesion.with_pair_list(self.rules, cfg.engine.pair_list)
        self.kernels = step_kernels(self.threads, self.rules)
        self._serial = step_kernels(1, self.rules)
        self.origin_step = 0  # step of t = 0 (the release), for messages; set by the runner
        self.P, self.tables = build_parameters(cfg, bool(state.ints[I_WALL_TOP]))
        #: each rule's parameters by rule name (replace an entry to change them)
        self.rule_params = rule_parameters(cfg, self.rules)
        nbx, nby = grid_shape(self.P)
        self.bin_start = np.zeros(nbx * nby + 1, np.int64)
        self.bin_fill = np.zeros(nbx * nby, np.int64)
        self.bin_elems = self.bin_of = None
        self._scratch(len(state.x))
        # per-chunk scratch of the disk queries (rules/grid.disk) of the parallel passes
        w = _cable.CAND_WIDTH
        self.cj = np.zeros((lay.MAX_CHUNKS, w), np.int64)
        self.cx = np.zeros((lay.MAX_CHUNKS, w))
        self.cy = np.zeros((lay.MAX_CHUNKS, w))
        self.cd = np.zeros((lay.MAX_CHUNKS, w))

    def _scratch(self, n_el):
        """Per-element scratch of the step, sized by the capacity.  The bins are kept when it
        grows: the phenotype rules read them between neighbour-list builds."""
        old = self.bin_elems, self.bin_of
        self.bin_elems = np.zeros(n_el, np.int64)
        self.bin_of = np.zeros(n_el, np.int64)
        if old[0] is not None:
            self.bin_elems[: len(old[0])] = old[0]
            self.bin_of[: len(old[1])] = old[1]
        self.lead = np.zeros((n_el // 2, 3))
        self.cand = np.zeros(n_el // 2, np.int64)
        self.bflags = np.zeros(n_el, np.int64)
        self.gt = np.zeros(n_el)  # graded targets: all zero between steps
        self.gl = np.zeros(n_el, np.int64)
        self.sj = np.zeros(n_el, np.int64)  # the serial leader pass's disk queries
        self.sx = np.zeros(n_el)
        self.sy = np.zeros(n_el)
        self.sel = np.full((n_el, MAX_LINKS), -1, np.int32)
        self._pair_scratch(n_el)

    def _pair_scratch(self, n_el, spill=None):
        """The half list's per-element pair sums (zero between force passes) and per-chunk
        rows of spilled pairs (a few for the full list)."""
        if not self.kernels.half:
            if getattr(self, "pacc", None) is None:
                self.pacc = np.zeros((1, 5))
                self.pover = np.zeros((lay.MAX_CHUNKS, 1, 5))
                self.pcount = np.zeros(lay.MAX_CHUNKS, np.int64)
            return
        self.pacc = np.zeros((n_el, 5))
        if spill is not None or getattr(self, "pover", None) is None:
            self.pover = np.zeros((lay.MAX_CHUNKS, spill or 64, 5))
            self.pcount = np.zeros(lay.MAX_CHUNKS, np.int64)

    @property
    def R(self) -> tuple:
        """The rules' parameters as the step takes them: one flat tuple (``terms.flatten``)."""
        return terms.flatten(self.rules, self.rule_params)

    def scratch(self) -> lay.Scratch:
        """The step's scratch as its named structure."""
        return lay.Scratch(self.bin_start, self.bin_fill, self.bin_elems, self.bin_of,
                           *self._hit_scratch(), self.lead, self.cand, self.bflags, self.sel,
                           self.cj, self.cx, self.cy, self.cd, self.gt, self.gl, self.sj,
                           self.sx, self.sy, self.pacc, self.pover, self.pcount)

    def _hit_scratch(self):
        """The force pass's per-chunk scratch, as wide as the neighbour list (not state)."""
        width = self.state.nbr.shape[1]
        if getattr(self, "hit_j", None) is None or self.hit_j.shape[1] != width:
            self.hit_j = np.zeros((lay.MAX_CHUNKS, width), np.int32)
            self.hit_d = np.zeros((lay.MAX_CHUNKS, width, 4))
        return self.hit_j, self.hit_d

    # ------------------------------------------------------------------ properties
    @property
    def dt(self) -> float:
        return self.cfg.run.dt

    @property
    def step(self) -> int:
        return int(self.state.ints[I_STEP])

    @property
    def wall_top(self) -> bool:
        return bool(self.state.ints[I_WALL_TOP])

    def release(self) -> None:
        """Remove the upper wall (the paper's release of the strip); the phenotype rules start
        acting at this step (when any is enabled)."""
        self.state.ints[I_WALL_TOP] = 0
        self.P = self.P._replace(y_top=-1.0)
        if phenotypes_enabled(self.cfg):
            self.state.ints[I_PHENO] = 1
            self.state.ints[I_PHENO_STEP] = self.step

    def refresh(self) -> None:
        """Recompute per-cell lengths and R_cc after the state was set from outside the step."""
        s, n = self.state, self.state.n_cells
        d = s.x[0:2 * n:2] - s.x[1:2 * n:2]
        if self.cfg.box.periodic_x:
            d[:, 0] -= self.cfg.box.width * np.rint(d[:, 0] / self.cfg.box.width)
        s.clen[:n] = np.hypot(d[:, 0], d[:, 1])
        a = self.cfg.adhesion
        s.rcc[:n] = np.clip(a.R_cc_factor * s.clen[:n], a.R_cc_min, a.R_cc_max)
        s.invrcc[:n] = 1.0 / s.rcc[:n]
        s.ints[I_REBUILD] = 1

    def rebuild_from_reference(self) -> None:
        """Rebuild the neighbour list from the reference positions (exact restart)."""
        s = self.state
        n_el = s.n_elements
        args = (self.bin_start, self.bin_fill, self.bin_elems, self.bin_of, s.rcc, s.rcc_ref,
                True)
        most = self.kernels.build_neighbors(self.P, s.xref, n_el, s.nbr, s.nn, *args)
        if most > s.nbr.shape[1]:
            s.widen_neighbors(int(most * 1.25) + 4)
            self.kernels.build_neighbors(self.P, s.xref, n_el, s.nbr, s.nn, *args)

    # ------------------------------------------------------------------ stepping
    def sort_cells(self) -> None:
        """Reorder the cells by the bin of their first element (row-major, stable).

        Divisions append daughters at the end of the arrays, so a growing tissue loses memory
        locality (a shuffled 200k-element tissue steps 2x slower).  The engine sorts every
        ``engine.sort_interval`` steps, at the start of the step whose number is a multiple of
        it, so runs stay reproducible however they are chunked or resumed.
        """
        s, n = self.state, self.state.n_cells
        nbx, nby = grid_shape(self.P)
        x = s.x[0 : 2 * n : 2]
        bx = np.clip((x[:, 0] / self.P.width * nbx).astype(np.int64), 0, nbx - 1)
        by = np.clip((x[:, 1] / self.P.height * nby).astype(np.int64), 0, nby - 1)
        perm = np.argsort(by * nbx + bx, kind="stable")
        if np.any(perm != np.arange(n)):
            s.permute_cells(perm)
        s.ints[I_SORTED] = self.step

    def advance(self, nsteps: int) -> None:
        """Advance exactly ``nsteps`` steps (unless a fault raises :class:`SimulationError`)."""
        s = self.state
        target = self.step + nsteps
        every = self.cfg.engine.sort_interval
        # Small tissues step faster on one thread (the parallel regions' start-up dominates);
        # the kernels give bitwise the same results either way.
        kern = self._serial if s.n_elements < SERIAL_BELOW else self.kernels
        with numba_threads(self.threads):
            while self.step < target:
                if self.step % every == 0 and s.ints[I_SORTED] != self.step:
                    self.sort_cells()
                stop = min(target, (self.step // every + 1) * every)
                code = kern.advance(self.P, self.tables, self.R, s.ints, stop - self.step,
                                    s.arrays(), self.scratch())
                if code == lay.OK:
                    continue
                if code == lay.NEED_CAPACITY:
                    s.grow(int(s.capacity * 1.5) + 2 * self.cfg.engine.max_divisions_per_step)
                    self._scratch(len(s.x))
                elif code == lay.NEED_RNG:
                    self.refill_rng()
                elif code == lay.NEED_DIVLOG:
                    s.grow_divlog(2 * len(s.divlog))
                elif code == lay.NEED_NBR:
                    s.widen_neighbors(int(s.ints[I_NBR_NEED] * 1.25) + 4)
                elif code == lay.NEED_PAIRS:
                    self._pair_scratch(len(s.x), int(s.ints[lay.I_PAIR_NEED] * 1.5) + 64)
                else:
                    raise self._fault(code)

    def refill_rng(self) -> None:
        """Refill the random buffer from the run's Generator (sized from the state only)."""
        s = self.state
        need = 2 * s.n_cells + 4 * self.cfg.engine.max_divisions_per_step
        size = max(1 << 16, 16 * need)
        if len(s.rng_buf) < size:
            s.rng_buf = np.empty(size)
        self.rng.random(out=s.rng_buf)
        s.ints[I_CURSOR] = 0

    def _fault(self, code: int) -> SimulationError:
        s = self.state
        c = int(s.ints[I_ERR_CELL])
        elems = (2 * c, 2 * c + 1)
        where = ", ".join(f"({s.x[e, 0]:.3f}, {s.x[e, 1]:.3f})" for e in elems)
        cause = lay.ERROR_TEXT.get(code, str(code))
        if code in (lay.ERR_DISP, lay.ERR_NAN):  # an unstable step: name the likely cause
            e = max(elems, key=lambda e: np.nan_to_num(np.hypot(*s.v[e]), nan=np.inf))
            # the element's friction as the force pass has it: its type's, plus xi_ext g
            xi = float(self.tables.xi[int(s.ctype[c])] + self.P.xi_ext * s.g[e])
            present = np.unique(s.ctype[: s.n_cells])
            cause += ": " + blowup_cause(self.cfg, float(np.hypot(*s.v[e])), xi, present)
        if code == lay.ERR_BOX and max(s.x[e, 1] for e in elems) > self.cfg.box.height:
            cause += (f" through the top (box.height = {self.cfg.box.height}): the box is too "
                      "small for this run")
        t = self.cfg.run.dt * (self.step + 1 - self.origin_step)
        return SimulationError(
            f"blow-up at step {self.step + 1} (t = {t:.6g} t0 since the release): cell {c} "
            f"(tag {int(s.tag[c])}, elements {elems[0]} and {elems[1]} at {where}, length "
            f"{s.clen[c]:.4g}): {cause}")

    # ------------------------------------------------------------------ events
    def leader_cells(self) -> np.ndarray:
        s, n = self.state, self.state.n_cells
        return np.flatnonzero(s.ctype[:n] == LEADER)

    def cell_centres(self, cells: np.ndarray) -> np.ndarray:
        """Centres of the given cells, shape (k, 2) [l0] (periodic x: inside the box)."""
        x = self.state.x
        a, b = x[2 * cells], x[2 * cells + 1]
        d = b - a
        lx = self.cfg.box.width
        if self.cfg.box.periodic_x:
            d[:, 0] -= lx * np.rint(d[:, 0] / lx)
        c = a + 0.5 * d
        if self.cfg.box.periodic_x:
            c[:, 0] %= lx
        return c

    def apply_event(self, ev) -> str:
        """Apply one ``[[events]]`` entry to the state (between steps); returns what it did."""
        s = self.state
        if ev.action == "remove_leaders":
            cells = self.leader_cells()
            centres = self.cell_centres(cells)
            s.ctype[cells] = REGULAR
            # like a demotion: from the leader's values, g = 1
            if self.rule_params["leaders"].graded > 0.5:
                s.g[2 * cells] = 1.0
                s.g[2 * cells + 1] = 1.0
            s.ints[I_REMOVED] += len(cells)
            if ev.forbid_radius > 0:
                for cx, cy in centres:
                    self.forbid_leaders(cx, cy, ev.forbid_radius)
            return f"removed {len(cells)} leader(s)"
        if ev.action == "remove_cable":
            s.ints[I_CABLE_OFF] = 1
            s.ints[I_NLINKS] = 0
            s.links[:] = -1
            return "removed the cable"
        if ev.action == "remove_boundary":
            n = s.n_cells
            b = np.flatnonzero(s.ctype[:n] == BOUNDARY)
            s.ctype[b] = REGULAR
            s.ints[I_BOUNDARY_OFF] = 1
            s.ints[I_CABLE_OFF] = 1
            s.ints[I_NLINKS] = 0
            s.links[:] = -1
            return f"made {len(b)} boundary cell(s) regular; no boundary cells or cable after"
        if ev.action == "forbid_leaders":
            self.forbid_leaders(ev.x, ev.y, ev.radius)
            return f"no new leaders within {ev.radius} of ({ev.x}, {ev.y})"
        if ev.action == "stop_leaders":
            s.ints[I_LEADERS_OFF] = 1
            return "no new leaders"
        raise ValueError(ev.action)

    def update_phenotypes(self, boundary: bool = True, cable: bool = True) -> int:
        """Run the boundary detection (with ``boundary``) and the link rebuild (with ``cable``)
        on the current state, as a step does every boundary.interval (for tests and tools; a
        run never needs it).

        Rebuilds the neighbour list first, like the start of a step.  Returns the link count.
        """
        s = self.state
        n = s.n_cells
        most = self.kernels.build_neighbors(self.P, s.x, 2 * n, s.nbr, s.nn, self.bin_start,
                                            self.bin_fill, self.bin_elems, self.bin_of, s.rcc,
                                            s.rcc_ref, False)
        if most > s.nbr.shape[1]:
            s.widen_neighbors(int(most * 1.25) + 4)
            return self.update_phenotypes(boundary, cable)
        s.xref[: 2 * n] = s.x[: 2 * n]
        s.ints[I_REBUILD] = 0
        nbx, nby = grid_shape(self.P)
        if boundary and self.rule_params["boundary"].enabled > 0.5:
            self.kernels.boundary_pass(self.P, self.rule_params["boundary"], n, s.x, s.ctype,
                                       self.bin_start, self.bin_elems, nbx, nby, self.bflags,
                                       self.cj, self.cx, self.cy)
        if cable:
            cells = self.leader_cells()
            lead = np.zeros((max(1, len(cells)), 3))
            lead[: len(cells), :2] = self.cell_centres(cells)
            lead[: len(cells), 2] = cells
            s.ints[I_NLINKS] = self.kernels.link_pass(
                self.P, self.rule_params["cable"], n, s.x, s.ctype, self.bin_start,
                self.bin_elems, nbx, nby, lead, len(cells), self.sel, s.links, self.cj, self.cx,
                self.cy, self.cd)
        return int(s.ints[I_NLINKS])

    def forbid_leaders(self, x: float, y: float, radius: float) -> None:
        s = self.state
        k = int(s.ints[I_NZONES])
        if k >= len(s.zones):
            raise ConfigError(f"more than {len(s.zones)} forbidden disks for leaders")
        s.zones[k] = (x, y, radius)
        s.ints[I_NZONES] = k + 1

    # ------------------------------------------------------------------ observables
    def pending_divisions(self) -> np.ndarray:
        """Division centres since the last call, shape (K, 2) [l0]; clears the log."""
        return self.pop_divisions()[:, :2]

    def pop_divisions(self) -> np.ndarray:
        """The divisions since the last call, shape (K, 4); clears the log.

        Columns (``step.layout.DL_*``): the centre x, y [l0], the tag of the mother (the cell
        that keeps its tag) and the tag of its new daughter (exact integers in float64).
        """
        s = self.state
        k = int(s.ints[I_NDIVLOG])
        out = s.divlog[:k].copy()
        s.ints[I_NDIVLOG] = 0
        return out

    @property
    def n_cells(self) -> int:
        return int(self.state.ints[I_NCELLS])


# prange iterations (the passes' fixed chunks) grouped into pieces of this many
# (numba.set_parallel_chunksize; 0: one piece per thread).  Only numba's TBB layer hands pieces
# out dynamically; the OpenMP layer (the one a pip install gets) shares them out statically,
# and neither gave a gain measured at 200k elements (docs/PERFORMANCE.md), so the default
# stays.  Results never depend on it.
PARALLEL_CHUNKSIZE = 0


class numba_threads:
    """Context manager setting numba's thread count (and dynamic scheduling of the parallel
    passes) for the duration of a block."""

    def __init__(self, n: int, chunksize: int = PARALLEL_CHUNKSIZE):
        self.n = max(1, min(int(n), numba.config.NUMBA_NUM_THREADS))
        self.chunksize = chunksize

    def __enter__(self):
        self.old = numba.get_num_threads()
        numba.set_num_threads(self.n)
        self.old_chunk = numba.set_parallel_chunksize(self.chunksize if self.n > 1 else 0)

    def __exit__(self, *exc):
        numba.set_parallel_chunksize(self.old_chunk)
        numba.set_num_threads(self.old)
