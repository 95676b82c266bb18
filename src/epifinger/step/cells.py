"""The cell pass: the Euler update, fault checks, lengths and R_cc, velocity memory, motility
switching (k_plus, k_minus) and the division flags of every cell.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .laws import rcc_of_length
from .layout import (ERR_BOX, ERR_DISP, ERR_LENGTH, ERR_NAN, LEADER, chunks)


@njit(cache=True)
def cell_range(lo, hi, P, rdiv_t, x, v, xref, vm, ctype, motile, front, g, clen, rcc, invrcc,
               rcc_ref, status, divflag, rng_buf, cursor):
    """Integrate, check, update lengths and velocity memory, switch motility, flag divisions
    of cells lo..hi-1.

    Cell c reads uniforms rng_buf[cursor + 2c] (switching) and rng_buf[cursor + 2c + 1]
    (division).  With ``P.step_limit`` > 0 a move v dt longer than it is shortened to it
    along v, and v with it (v dt stays the move; T, the force, is kept).  Returns (faults,
    divisions flagged, elements past half the skin, elements whose move was shortened).
    """
    dt = P.dt
    lx = P.width
    ly = P.height
    periodic = P.periodic_x > 0.5
    maxd2 = P.max_displacement * P.max_displacement
    limit = P.step_limit
    limit2 = limit * limit
    half_skin2 = 0.25 * P.skin * P.skin
    grow = P.range_grow
    r_contr = P.R_contr
    rcc_f = P.R_cc_factor
    rcc_min = P.R_cc_min
    rcc_max = P.R_cc_max
    a_mem = dt / P.t_relax
    p_plus = P.p_plus
    kminus0_dt = P.k_minus0 * dt
    ctrans = P.c_trans
    # an upper bound of the switching probability (cos a >= -1, 1 - exp(-a) <= a), with a
    # margin for the rounding of cos a
    kminus_max = kminus0_dt * math.exp(ctrans) * (1.0 + 1e-6)
    p_div = P.p_div
    rdiv_ext = P.R_div_ext
    nbad = 0
    ndiv = 0
    nfar = 0
    nlim = 0
    for c in range(lo, hi):
        code = 0
        far = 0
        for e in range(2 * c, 2 * c + 2):
            ddx = v[e, 0] * dt
            ddy = v[e, 1] * dt
            d2 = ddx * ddx + ddy * ddy
            if limit > 0.0 and d2 > limit2:  # (limit < max_displacement: no fault then)
                s = limit / math.hypot(ddx, ddy)  # (d2 may overflow where v is finite)
                ddx *= s
                ddy *= s
                v[e, 0] *= s
                v[e, 1] *= s
                nlim += 1
            elif d2 > maxd2:
                code = ERR_DISP
            x[e, 0] += ddx
            x[e, 1] += ddy
            if not (math.isfinite(x[e, 0]) and math.isfinite(x[e, 1])):
                code = ERR_NAN
            if periodic:
                x[e, 0] -= lx * math.floor(x[e, 0] / lx)
            elif code == 0 and (x[e, 0] < 0.0 or x[e, 0] > lx):
                code = ERR_BOX
            if code == 0 and (x[e, 1] < 0.0 or x[e, 1] > ly):
                code = ERR_BOX
            rx = x[e, 0] - xref[e, 0]
            if periodic:
                rx -= lx * np.rint(rx / lx)
            ry = x[e, 1] - xref[e, 1]
            if rx * rx + ry * ry > half_skin2:
                far = 1
        f = 2 * c + front[c]
        r = f ^ 1
        px = x[f, 0] - x[r, 0]
        if periodic:
            px -= lx * np.rint(px / lx)
        py = x[f, 1] - x[r, 1]
        l = math.sqrt(px * px + py * py)
        if code == 0 and not l < r_contr:
            code = ERR_LENGTH
        clen[c] = l
        rcc[c] = rcc_of_length(l, rcc_f, rcc_min, rcc_max)
        invrcc[c] = 1.0 / rcc[c]
        if rcc[c] > rcc_ref[c] + grow:
            far = 1
        vm[c, 0] += a_mem * (0.5 * (v[2 * c, 0] + v[2 * c + 1, 0]) - vm[c, 0])
        vm[c, 1] += a_mem * (0.5 * (v[2 * c, 1] + v[2 * c + 1, 1]) - vm[c, 1])
        t = ctype[c]
        u = rng_buf[cursor + 2 * c]
        if t == LEADER:
            motile[c] = 1
        elif motile[c]:
            if u < kminus_max:
                # only then can u fall below p = 1 - exp(-k_-0 dt exp(-c cos a)) <= kminus_max:
                # the same decisions, without two exponentials for most motile cells
                vmx = vm[c, 0]
                vmy = vm[c, 1]
                vmn = math.sqrt(vmx * vmx + vmy * vmy)
                cosa = (vmx * px + vmy * py) / (vmn * l) if vmn > 0.0 and l > 0.0 else 0.0
                if u < -math.expm1(-kminus0_dt * math.exp(-ctrans * cosa)):
                    motile[c] = 0
        elif u < p_plus:
            motile[c] = 1
            front[c] = 0 if u < 0.5 * p_plus else 1
        gc = 0.5 * (g[2 * c] + g[2 * c + 1])
        if l > rdiv_t[t] + rdiv_ext * gc and rng_buf[cursor + 2 * c + 1] < p_div:
            divflag[c] = 1
            ndiv += 1
        else:
            divflag[c] = 0
        status[c] = code
        if code != 0:
            nbad += 1
        nfar += far
    return nbad, ndiv, nfar, nlim


def _cell_pass(P, rdiv_t, n_cells, x, v, xref, vm, ctype, motile, front, g, clen, rcc, invrcc,
               rcc_ref, status, divflag, rng_buf, cursor):
    """The cell pass over all cells in chunks; returns (faults, divisions, far elements,
    shortened moves)."""
    nch = chunks(n_cells)
    nbad = 0
    ndiv = 0
    nfar = 0
    nlim = 0
    for ch in prange(nch):
        b, d, f, s = cell_range(ch * n_cells // nch, (ch + 1) * n_cells // nch, P, rdiv_t, x,
                                v, xref, vm, ctype, motile, front, g, clen, rcc, invrcc,
                                rcc_ref, status, divflag, rng_buf, cursor)
        nbad += b
        ndiv += d
        nfar += f
        nlim += s
    return nbad, ndiv, nfar, nlim
