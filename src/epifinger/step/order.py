"""The order of one time step, and its kernels compiled serial and parallel.

:func:`_advance` runs the stages of this package and the phenotype rules of ``rules/`` in the
order its docstring gives (the order is part of the model).  Each pass exists twice, compiled
serial and with ``prange`` over 2+ threads (:class:`Kernels`); the serial one is faster on one
thread and gives bitwise the same results, since every per-element sum is a gather in a fixed
order and every random number sits at a fixed place of the buffer.
"""

from __future__ import annotations

import types

from numba import njit

from ..rules import boundary, cable, leaders
from . import cells, forces, neighbours
from .division import _divide
from .layout import (I_BOUNDARY_OFF, I_CAB_BROKEN, I_CABLE_OFF, I_CURSOR, I_ERR_CELL,
                     I_ERR_CODE, I_NBR_NEED, I_NBUILDS, I_NCAP, I_NCELLS, I_NDIVLOG, I_NLINKS,
                     I_PHENO, I_PHENO_STEP, I_REBUILD, I_STEP, NEED_CAPACITY, NEED_DIVLOG,
                     NEED_NBR, NEED_RNG, OK, P_MAXDIV, P_XI_EXT, Q_BEVERY, Q_BOUNDARY, Q_CABLE)
from .neighbours import grid_shape

# The kernels _advance calls are bound per variant (serial / parallel) by Kernels below.
build_neighbors = force_pass = cell_pass = None
leader_pass = boundary_pass = link_pass = cable_pass = None


def _advance(P, Q, fcontr_t, gfcontr_t, xi_t, inv_xi_t, mextra_t, fadh_t, gadh_t, rdiv_t, ints,
             nsteps, x, v, m, T, g, mext, links, xref, ctype, motile, front, vm, tag, parent, clen,
             rcc, invrcc, rcc_ref, status, divflag, rng_buf, divlog, nbr, nn, bin_start, bin_fill,
             bin_elems, bin_of, hit_j, hit_d, zones, lead, cand, bflags, sel, cj, cx, cy, cd, gt,
             gl, sj, sx, sy):
    """Advance up to ``nsteps`` steps; return a code (OK, NEED_*, ERR_*).

    One step (the order is part of the model; docs/ARCHITECTURE.md):
      0. resources: free cell slots, random uniforms and division-log room for this step, else
         return NEED_* *before* touching the state (the caller grows and calls again);
      1. neighbour list, if flagged (after divisions, an element moved > skin/2, or a cell's
         R_cc grew by more than range_grow);
      2. force pass (parallel over elements): forces, propulsion, velocity, traction;
      3. phenotype rules, once released (``ints[I_PHENO]``; rules/): leader eligibility and
         selection and the graded field (serial, two uniforms), every boundary.interval the
         boundary cells and the cable's links (parallel), then the cable force (parallel);
      4. cell pass (parallel over cells): Euler update, fault checks, lengths, R_cc, velocity
         memory, motility switching, division flags;
      5. a fault stops here with ERR_* (the state of this step is not to be saved);
      6. divisions (serial, in cell order);
      7. step counter.
    """
    maxdiv = int(P[P_MAXDIV])
    nbx, nby = grid_shape(P)
    pheno = ints[I_PHENO] != 0
    bevery = max(1, int(Q[Q_BEVERY]))
    for _ in range(nsteps):
        n = ints[I_NCELLS]
        if len(ctype) - n < maxdiv:
            return NEED_CAPACITY
        if ints[I_CURSOR] + 2 * n + 2 * pheno + 4 * maxdiv > len(rng_buf):
            return NEED_RNG
        if ints[I_NDIVLOG] + maxdiv > len(divlog):
            return NEED_DIVLOG
        if ints[I_REBUILD]:
            most = build_neighbors(P, x, 2 * n, nbr, nn, bin_start, bin_fill, bin_elems, bin_of,
                                   rcc, rcc_ref, False)
            if most > nbr.shape[1]:
                ints[I_NBR_NEED] = most
                return NEED_NBR
            xref[: 2 * n] = x[: 2 * n]
            ints[I_REBUILD] = 0
            ints[I_NBUILDS] += 1
        ncap = force_pass(P, fcontr_t, gfcontr_t, xi_t, inv_xi_t, mextra_t, fadh_t, gadh_t, 2 * n,
                          x, v, m, T, g, mext, ctype, motile, front, clen, rcc, invrcc, nbr, nn,
                          hit_j, hit_d)
        if ncap > 0:
            ints[I_NCAP] += 1
        if pheno:
            cur = ints[I_CURSOR]
            nlead = leader_pass(P, Q, ints, n, x, vm, ctype, motile, front, g, mext, zones,
                                bin_start, bin_elems, nbx, nby, rng_buf[cur], rng_buf[cur + 1],
                                lead, cand, gt, gl, sj, sx, sy)
            ints[I_CURSOR] += 2
            if (Q[Q_BOUNDARY] > 0.5 and ints[I_BOUNDARY_OFF] == 0
                    and (ints[I_STEP] - ints[I_PHENO_STEP]) % bevery == 0):
                boundary_pass(P, Q, n, x, ctype, bin_start, bin_elems, nbx, nby, bflags,
                              cj, cx, cy)
                if Q[Q_CABLE] > 0.5 and ints[I_CABLE_OFF] == 0:
                    ints[I_NLINKS] = link_pass(P, Q, n, x, ctype, bin_start, bin_elems, nbx,
                                               nby, lead, nlead, sel, links, cj, cx, cy, cd)
            if ints[I_NLINKS] > 0:
                ints[I_CAB_BROKEN] += cable_pass(P, Q, xi_t, P[P_XI_EXT], 2 * n, x, v, T, g,
                                                 ctype, links)
        nbad, ndiv, nfar = cell_pass(P, rdiv_t, n, x, v, xref, vm, ctype, motile, front, g, clen,
                                     rcc, invrcc, rcc_ref, status, divflag, rng_buf,
                                     ints[I_CURSOR])
        if nbad > 0:
            for c in range(n):
                if status[c] != 0:
                    ints[I_ERR_CELL] = c
                    ints[I_ERR_CODE] = status[c]
                    return status[c]
        ints[I_CURSOR] += 2 * n
        if ndiv > 0:
            _divide(P, ints, n, x, v, m, T, g, mext, links, vm, ctype, motile, front, tag,
                    parent, clen, rcc, invrcc, divflag, rng_buf, divlog)
            ints[I_REBUILD] = 1
        if nfar > 0:
            ints[I_REBUILD] = 1
        ints[I_STEP] += 1
    return OK



def _copy(fn, name, glb):
    f = types.FunctionType(fn.__code__, glb, name, fn.__defaults__)
    f.__qualname__ = name
    f.__module__ = fn.__module__
    f.__doc__ = fn.__doc__
    return f


class Kernels:
    """The step's kernels compiled for one thread (serial) or several (``prange``)."""

    def __init__(self, parallel: bool):
        suffix = "_par" if parallel else "_ser"

        def variant(fn, name):
            return njit(parallel=parallel, cache=True)(
                _copy(fn, name + suffix, dict(fn.__globals__)))

        self.parallel = parallel
        self.build_neighbors = variant(neighbours._build_neighbors, "build_neighbors")
        self.force_pass = variant(forces._force_pass, "force_pass")
        self.cell_pass = variant(cells._cell_pass, "cell_pass")
        self.boundary_pass = variant(boundary._boundary_pass, "boundary_pass")
        self.link_pass = variant(cable._link_pass, "link_pass")
        self.cable_pass = variant(cable._cable_pass, "cable_pass")
        glb = dict(globals())
        glb.update(build_neighbors=self.build_neighbors, force_pass=self.force_pass,
                   cell_pass=self.cell_pass, leader_pass=leaders.leader_pass,
                   boundary_pass=self.boundary_pass, link_pass=self.link_pass,
                   cable_pass=self.cable_pass)
        self.advance = njit(cache=True)(_copy(_advance, "advance" + suffix, glb))


_VARIANTS: dict[bool, Kernels] = {}


def kernels(threads: int) -> Kernels:
    """The kernels to use with this many threads (serial for one)."""
    par = threads > 1
    if par not in _VARIANTS:
        _VARIANTS[par] = Kernels(par)
    return _VARIANTS[par]
