"""Adhesion and repulsion between cells, and the contacts' contact inhibition.

Force term: for element i, every other cell's element j of its neighbour list with r < R_cc of
the pair (that of the longer cell) adds ``step.laws.pair_force_scaled`` (the pair law, with
f_adh = the type pair's f_adh + its graded increment times g_i + g_j: the graded increase
f_adh_ext mean(g) between followers, none for a pair with a leader) along the unit vector
from j to i, and that unit vector's opposite to the contact-inhibition sum R (n counts them).

The neighbour loop runs in two parts.  The first walks the whole list without a branch and
compacts the interacting entries (about a third of them) into the chunk's scratch ``hit_j``
(index) and ``hit_d`` (dx, dy, r^2, R_cc of the pair); the second does the square root, the
division and the force law for those only, in list order.  A branch per entry was
mispredicted often enough to cost a third of the pass; the sums are the same, in the same
order.  The loops index with unsigned integers (numba adds a test for negative indices to
every signed one) and read ``x`` and the scratch through flat views (an index shifted, not
multiplied by a run-time stride).  Parameters: the step's (``StepParams``: R_rep_factor, width,
periodic_x) and the type tables (f_adh, f_adh_g).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..step.laws import KA, pair_force_scaled
from ..step.terms import Rule


@njit(cache=True, inline="always")
def pair_term(i, P, tab, st, own, sc, acc):
    fx, fy, mx, my, rx, ry, n, ncap = acc
    hit_j, hd, xf = sc
    nbr = st.nbr
    rcc = st.rcc
    invrcc = st.invrcc
    ctype = st.ctype
    g = st.g
    lx = P.width
    periodic = P.periodic_x > 0.5
    rrep_f = P.R_rep_factor
    kw = 1.0 / ((1.0 - rrep_f) * (1.0 - rrep_f))
    ka = KA / (1.0 - rrep_f)
    c = i >> 1
    t = ctype[c]
    xi = st.x[i, 0]
    yi = st.x[i, 1]
    gi = g[i]
    rc_i = rcc[c]
    ir_i = invrcc[c]
    nhit = 0
    fa_row = tab.f_adh[t]
    ga_row = tab.f_adh_g[t]
    for k in range(st.nn[i]):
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
        f = pair_force_scaled(rc - r, irc, ka, kw, fa_row[tj] + ga_row[tj] * (gi + g[j]))
        fx += f * dx * inv_r
        fy += f * dy * inv_r
        rx -= dx * inv_r
        ry -= dy * inv_r
    return (fx, fy, mx, my, rx, ry, n + nhit, ncap)


#: the adhesion rule
RULE = Rule("adhesion", force_terms=(pair_term,))
