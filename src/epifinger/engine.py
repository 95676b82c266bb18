"""The engine: compiled steps over a State, driven by a resolved Config.

:class:`Simulation` owns the state, the run's random generator and the parameter vector, and
advances in chunks of compiled steps.  Between chunks (never inside a step) it grows arrays,
refills the random buffer and widens the neighbour list when the kernel asks; these never
change the trajectory, so the result of a run does not depend on how it was chunked, resumed
or threaded.

The order of one step (the kernel ``kernels._advance``)::

    if the neighbour list is stale:              # divisions, or an element moved > skin/2
        rebuild it (stable counting sort into bins, full lists)
    for each element i (parallel):               # forces.pair / intracellular / walls
        F_i = intracellular + sum_j pair force (r < R_cc of the pair) + walls
        R_i, n_i = contact-inhibition vector and count (partner always counted)
        m_i = -m0_i R_i / n_i + mext_i
        v_i = (F_i + m_i) / xi_i ;  T_i = xi_i v_i - m_i
    for each cell c (parallel):                  # rules: integrate, faults, memory, switching
        x += v dt ; fault checks ; l, R_cc ; v_m += dt/t_relax (v_c - v_m)
        motility switching (k_plus, k_minus) ; division flag (l > R_div, k_div)
    divisions, in cell order (serial)            # rules: division
    step += 1

Phenotype rules (leaders, graded followers, boundary cells, cable) slot in as further passes
between the force and cell passes; they feed the per-element arrays ``g`` and ``mext`` and the
per-cell ``ctype`` that the force pass already reads.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from . import kernels as K
from .params import Config, ConfigError
from .state import (
    BOUNDARY, I_CURSOR, I_ERR_CELL, I_NBR_NEED, I_NCELLS, I_NDIVLOG, I_REBUILD, I_SORTED, I_STEP,
    I_WALL_TOP, LEADER, REGULAR, State,
)

__all__ = ["Simulation", "SimulationError", "build_parameters", "check_threads",
           "division_probability"]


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


def division_probability(k_div: float, dt: float) -> float:
    """Probability per step that a cell past its threshold divides: 1 - exp(-k_div dt)."""
    return -math.expm1(-k_div * dt)


def build_parameters(cfg: Config, wall_top: bool = True):
    """The kernel's flat parameter vector and per-type tables from a Config."""
    c, a, b, w = cfg.cell, cfg.adhesion, cfg.box, cfg.wall
    dt = cfg.run.dt
    P = np.zeros(K.N_PARAMS)
    P[K.P_DT] = dt
    P[K.P_LX] = b.width
    P[K.P_LY] = b.height
    P[K.P_YTOP] = b.strip_height if wall_top else -1.0
    P[K.P_WALL_K] = w.stiffness
    P[K.P_WALL_R] = w.range
    P[K.P_RCC_F] = a.R_cc_factor
    P[K.P_RCC_MIN] = a.R_cc_min
    P[K.P_RCC_MAX] = a.R_cc_max
    P[K.P_RREP_F] = a.R_rep_factor
    P[K.P_RCONTR] = c.R_contr
    P[K.P_LCAP] = c.contraction_cap * c.R_contr
    P[K.P_FEXP] = c.f_exp
    P[K.P_M_FM] = c.m_front_motile
    P[K.P_M_FN] = c.m_front_nonmotile
    P[K.P_M_R] = c.m_rear
    P[K.P_P_PLUS] = -math.expm1(-c.k_plus * dt)
    P[K.P_KMINUS0] = c.k_minus0
    P[K.P_CTRANS] = c.c_trans
    P[K.P_TRELAX] = c.t_relax
    P[K.P_P_DIV] = division_probability(c.k_div, dt)
    P[K.P_DIV_R] = c.division_radius
    P[K.P_DIV_RMIN] = c.division_min_radius
    P[K.P_SKIN] = cfg.engine.skin
    P[K.P_MAXDISP] = cfg.engine.max_displacement
    P[K.P_FADH_EXT] = cfg.graded.f_adh_ext
    P[K.P_FCONTR_EXT] = cfg.graded.f_contr_ext
    P[K.P_RDIV_EXT] = cfg.graded.R_div_ext
    P[K.P_XI_EXT] = cfg.graded.xi_ext
    P[K.P_PERIODIC] = 1.0 if b.periodic_x else 0.0
    P[K.P_RLIST] = a.R_cc_max + cfg.engine.range_grow + cfg.engine.skin
    P[K.P_RANGE_GROW] = cfg.engine.range_grow
    P[K.P_MAXDIV] = cfg.engine.max_divisions_per_step

    types = (REGULAR, BOUNDARY, LEADER)
    fcontr = np.array([c.f_contr, cfg.boundary.f_contr, cfg.leader.f_contr])
    xi = np.array([c.xi, c.xi, cfg.leader.xi])
    mextra = np.array([0.0, 0.0, cfg.leader.m_max])
    rdiv = np.array([c.R_div, c.R_div, cfg.leader.R_div])
    fadh = np.empty((3, 3))
    pair = {(REGULAR, REGULAR): a.f_adh_rr, (REGULAR, BOUNDARY): a.f_adh_rb,
            (BOUNDARY, BOUNDARY): a.f_adh_bb}
    for i in types:
        for j in types:
            if LEADER in (i, j):
                fadh[i, j] = a.f_adh_leader
            else:
                fadh[i, j] = pair[(min(i, j), max(i, j))]
    return P, dict(fcontr=fcontr, xi=xi, inv_xi=1.0 / xi, mextra=mextra, fadh=fadh, rdiv=rdiv)


class Simulation:
    """A tissue advancing under one Config.

    Parameters
    ----------
    cfg : the resolved configuration.
    state : the tissue; its ``ints[I_WALL_TOP]`` says whether the upper wall is in place.
    rng : the run's only random generator (it fills ``state.rng_buf``).
    threads : number of threads (default: numba's current setting).  One thread uses the serial
        kernels; results are bitwise identical for any number.
    """

    def __init__(self, cfg: Config, state: State, rng: np.random.Generator,
                 threads: int | None = None):
        self.cfg = cfg
        self.state = state
        self.rng = rng
        self.threads = check_threads(threads)
        self.kernels = K.kernels(self.threads)
        self._serial = K.kernels(1)
        self.origin_step = 0  # step of t = 0 (the release), for messages; set by the runner
        self.P, self.tables = build_parameters(cfg, bool(state.ints[I_WALL_TOP]))
        nbx, nby = K.grid_shape(self.P)
        self.bin_start = np.zeros(nbx * nby + 1, np.int64)
        self.bin_fill = np.zeros(nbx * nby, np.int64)
        self._scratch(len(state.x))

    def _scratch(self, n_el):
        self.bin_elems = np.zeros(n_el, np.int64)
        self.bin_of = np.zeros(n_el, np.int64)

    def _hit_scratch(self):
        """The force pass's per-chunk scratch, as wide as the neighbour list (not state)."""
        width = self.state.nbr.shape[1]
        if getattr(self, "hit_j", None) is None or self.hit_j.shape[1] != width:
            self.hit_j = np.zeros((K.MAX_CHUNKS, width), np.int32)
            self.hit_d = np.zeros((K.MAX_CHUNKS, width, 4))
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
        """Remove the upper wall (the paper's release of the strip)."""
        self.state.ints[I_WALL_TOP] = 0
        self.P[K.P_YTOP] = -1.0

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
        nbx, nby = K.grid_shape(self.P)
        x = s.x[0 : 2 * n : 2]
        bx = np.clip((x[:, 0] / self.P[K.P_LX] * nbx).astype(np.int64), 0, nbx - 1)
        by = np.clip((x[:, 1] / self.P[K.P_LY] * nby).astype(np.int64), 0, nby - 1)
        perm = np.argsort(by * nbx + bx, kind="stable")
        if np.any(perm != np.arange(n)):
            s.permute_cells(perm)
        s.ints[I_SORTED] = self.step

    def advance(self, nsteps: int) -> None:
        """Advance exactly ``nsteps`` steps (unless a fault raises :class:`SimulationError`)."""
        s = self.state
        target = self.step + nsteps
        every = self.cfg.engine.sort_interval
        t = self.tables
        # Small tissues step faster on one thread (the parallel regions' start-up dominates);
        # the kernels give bitwise the same results either way.
        kern = self._serial if s.n_elements < SERIAL_BELOW else self.kernels
        with numba_threads(self.threads):
            while self.step < target:
                if self.step % every == 0 and s.ints[I_SORTED] != self.step:
                    self.sort_cells()
                stop = min(target, (self.step // every + 1) * every)
                code = kern.advance(
                    self.P, t["fcontr"], t["xi"], t["inv_xi"], t["mextra"], t["fadh"], t["rdiv"],
                    s.ints, stop - self.step,
                    s.x, s.v, s.m, s.T, s.g, s.mext, s.xref,
                    s.ctype, s.motile, s.front, s.vm, s.tag, s.clen, s.rcc, s.invrcc, s.rcc_ref,
                    s.status, s.divflag, s.rng_buf, s.divlog, s.nbr, s.nn,
                    self.bin_start, self.bin_fill, self.bin_elems, self.bin_of,
                    *self._hit_scratch())
                if code == K.OK:
                    continue
                if code == K.NEED_CAPACITY:
                    s.grow(int(s.capacity * 1.5) + 2 * self.cfg.engine.max_divisions_per_step)
                    self._scratch(len(s.x))
                elif code == K.NEED_RNG:
                    self.refill_rng()
                elif code == K.NEED_DIVLOG:
                    s.grow_divlog(2 * len(s.divlog))
                elif code == K.NEED_NBR:
                    s.widen_neighbors(int(s.ints[I_NBR_NEED] * 1.25) + 4)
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
        cause = K.ERROR_TEXT.get(code, str(code))
        if code == K.ERR_BOX and max(s.x[e, 1] for e in elems) > self.cfg.box.height:
            cause += (f" through the top (box.height = {self.cfg.box.height}): the box is too "
                      "small for this run")
        t = self.cfg.run.dt * (self.step + 1 - self.origin_step)
        return SimulationError(
            f"blow-up at step {self.step + 1} (t = {t:.6g} t0 since the release): cell {c} "
            f"(tag {int(s.tag[c])}, elements {elems[0]} and {elems[1]} at {where}, length "
            f"{s.clen[c]:.4g}): {cause}")

    # ------------------------------------------------------------------ observables
    def pending_divisions(self) -> np.ndarray:
        """Division centres since the last call, shape (K, 2); clears the log."""
        s = self.state
        k = int(s.ints[I_NDIVLOG])
        out = s.divlog[:k].copy()
        s.ints[I_NDIVLOG] = 0
        return out

    @property
    def n_cells(self) -> int:
        return int(self.state.ints[I_NCELLS])


class numba_threads:
    """Context manager setting numba's thread count for the duration of a block."""

    def __init__(self, n: int):
        self.n = max(1, min(int(n), numba.config.NUMBA_NUM_THREADS))

    def __enter__(self):
        self.old = numba.get_num_threads()
        numba.set_num_threads(self.n)

    def __exit__(self, *exc):
        numba.set_num_threads(self.old)
