"""The force pass: every element's forces, contact-inhibited propulsion, velocity and traction.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .laws import KA, intracellular_force, wall_force
from .layout import (P_FEXP, P_LCAP, P_LX, P_M_FM, P_M_FN, P_M_R, P_PERIODIC,
                     P_RCONTR, P_RREP_F, P_WALL_K, P_WALL_R, P_XI_EXT, P_YTOP, chunks)

# 1/n for the contact-inhibition count n (a small integer): a look-up instead of a division
INV_N = np.concatenate((np.zeros(1), 1.0 / np.arange(1, 129)))



@njit(cache=True)
def force_range(lo, hi, P, fcontr_t, gfcontr_t, xi_t, inv_xi_t, mextra_t, fadh_t, gadh_t, x, v,
                m, T, g, mext, ctype, motile, front, clen, rcc, invrcc, nbr, nn, hit_j, hit_d):
    """Forces, contact-inhibited propulsion, velocity and traction of elements lo..hi-1.

    For element i of cell c (partner p = i ^ 1), type t:
    the intracellular force has f_contr = fcontr_t[t] + gfcontr_t[t] mean(g) (the graded
    increment of the type, ``graded.rule``);
    F_i = intracellular (along the cell axis) + sum_j pair_force (other cells within R_cc of the
    pair, f_adh = fadh_t[t_i, t_j] + gadh_t[t_i, t_j] (g_i + g_j): the graded increase
    f_adh_ext mean(g) between followers, none for a pair with a leader) + walls; R_i = sum of
    unit vectors from i to the partner and to those j, n_i their count;
    m_i = -m0_i R_i / n_i + mext_i; v_i = (F_i + m_i) / xi_i; T_i = xi_i v_i - m_i = F_i.

    The neighbour loop runs in two parts.  The first walks the whole list without a branch
    and compacts the interacting entries (about a third of them) into the scratch ``hit_j``
    (index) and ``hit_d`` (dx, dy, r^2, R_cc of the pair); the second does the square root,
    the division and the force law for those only, in list order.  A branch per entry was
    mispredicted often enough to cost a third of the pass; the sums are the same, in the same
    order, so the result is bitwise that of the one-loop form.  The loops index with unsigned
    integers (numba adds a test for negative indices to every signed one) and read ``x`` and
    the scratch through flat views (an index shifted, not multiplied by a run-time stride):
    fewer instructions per listed neighbour, the same arithmetic.
    """
    lx = P[P_LX]
    periodic = P[P_PERIODIC] > 0.5
    wall_k = P[P_WALL_K]
    wall_r = P[P_WALL_R]
    ytop = P[P_YTOP]
    wall_top = P[P_YTOP] > 0.0
    rrep_f = P[P_RREP_F]
    kw = 1.0 / ((1.0 - rrep_f) * (1.0 - rrep_f))
    ka = KA / (1.0 - rrep_f)
    r_contr = P[P_RCONTR]
    l_cap = P[P_LCAP]
    f_exp = P[P_FEXP]
    xi_ext = P[P_XI_EXT]
    inv_n = INV_N
    # flat views: x[j] and the scratch rows by shifts instead of multiplications by a stride
    xf = x.reshape(-1)
    hd = hit_d.reshape(-1)
    ncap = 0
    for i in range(lo, hi):
        c = i >> 1
        p = i ^ 1
        t = ctype[c]
        xi = x[i, 0]
        yi = x[i, 1]
        gi = g[i]
        # partner: intracellular force and the partner's contact-inhibition vector
        dx = x[p, 0] - xi
        if periodic:
            dx -= lx * np.rint(dx / lx)
        dy = x[p, 1] - yi
        # the cell pass (or the division) left |x_p - x_i| in clen: no square root here
        l = max(clen[c], 1e-12)
        inv_l = 1.0 / l
        ux = dx * inv_l
        uy = dy * inv_l
        gc = 0.5 * (gi + g[p])
        # intracellular_force with one division fewer (f_exp / l from 1 / l)
        if l > l_cap:
            fin = intracellular_force(l, fcontr_t[t] + gfcontr_t[t] * gc, r_contr, f_exp, l_cap)
        else:
            fin = -(fcontr_t[t] + gfcontr_t[t] * gc) * l / (r_contr - l) + f_exp * inv_l
        if l > l_cap:
            ncap += 1
        fx = -fin * ux
        fy = -fin * uy
        rx = ux
        ry = uy
        n = 1
        # other cells: adhesion/repulsion and contact inhibition within R_cc of the pair
        rc_i = rcc[c]
        ir_i = invrcc[c]
        nhit = 0
        fa_row = fadh_t[t]
        ga_row = gadh_t[t]
        for k in range(nn[i]):
            j = np.uint64(nbr[i, k])
            dx = xi - xf[2 * j]
            if periodic:
                dx -= lx * np.rint(dx / lx)
            dy = yi - xf[2 * j + 1]
            r2 = dx * dx + dy * dy
            rc = max(rc_i, rcc[j >> 1])  # R_cc of the pair: of the longer cell
            hit_j[nhit] = j
            q = 4 * np.uint64(nhit)
            hd[q] = dx
            hd[q + 1] = dy
            hd[q + 2] = r2
            hd[q + 3] = rc
            nhit += r2 < rc * rc
        for k in range(nhit):
            j = np.uint64(hit_j[k])
            cj = j >> 1
            q = 4 * np.uint64(k)
            dx = hd[q]
            dy = hd[q + 1]
            rc = hd[q + 3]
            irc = min(ir_i, invrcc[cj])
            r = max(math.sqrt(hd[q + 2]), 1e-12)  # coincident elements: no force, no NaN
            inv_r = 1.0 / r
            tj = np.uint64(ctype[cj])
            f_adh = fa_row[tj] + ga_row[tj] * (gi + g[j])
            d = rc - r
            # pair_force with the divisions hoisted: w = (1 - rrep_f) R_cc
            f = f_adh * ka * irc * d * (d * d * irc * irc * kw - 1.0)
            fx += f * dx * inv_r
            fy += f * dy * inv_r
            rx -= dx * inv_r
            ry -= dy * inv_r
        n += nhit
        # walls
        fy += wall_force(yi, wall_k, wall_r)
        if wall_top:
            fy -= wall_force(ytop - yi, wall_k, wall_r)
        if not periodic:
            fx += wall_force(xi, wall_k, wall_r)
            fx -= wall_force(lx - xi, wall_k, wall_r)
        # propulsion: front of a motile cell, front of a non-motile cell, or rear
        is_front = (i & 1) == front[c]
        if is_front:
            m0 = P[P_M_FM] if motile[c] else P[P_M_FN]
        else:
            m0 = P[P_M_R]
        m0 += mextra_t[t]
        mn = -m0 * inv_n[n] if n < len(inv_n) else -m0 / n
        mx = mn * rx + mext[i, 0]
        my = mn * ry + mext[i, 1]
        inv_xi = inv_xi_t[t] if gi == 0.0 else 1.0 / (xi_t[t] + xi_ext * gi)
        m[i, 0] = mx
        m[i, 1] = my
        v[i, 0] = (fx + mx) * inv_xi
        v[i, 1] = (fy + my) * inv_xi
        T[i, 0] = fx
        T[i, 1] = fy
    return ncap


def _force_pass(P, fcontr_t, gfcontr_t, xi_t, inv_xi_t, mextra_t, fadh_t, gadh_t, n_el, x, v, m,
                T, g, mext, ctype, motile, front, clen, rcc, invrcc, nbr, nn, hit_j, hit_d):
    """The force pass over all elements, in chunks (``prange`` in the parallel variant).

    The chunks call the serial :func:`force_range`: numba compiles a plain loop better than a
    ``prange`` body (the parallel variant at one thread was 30 % slower than the serial one).
    Chunk ``ch`` uses the scratch rows ``hit_j[ch]``, ``hit_d[ch]`` (at least ``MAX_CHUNKS``
    rows as wide as the neighbour list).  Returns the number of elements whose intracellular
    force was capped.
    """
    nch = chunks(n_el)
    ncap = 0
    for ch in prange(nch):
        ncap += force_range(ch * n_el // nch, (ch + 1) * n_el // nch, P, fcontr_t, gfcontr_t,
                            xi_t, inv_xi_t, mextra_t, fadh_t, gadh_t, x, v, m, T, g, mext, ctype,
                            motile, front, clen, rcc, invrcc, nbr, nn, hit_j[ch], hit_d[ch])
    return ncap
