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
def interacting(row, n, xi, yi, rc_i, rcc, xf, periodic, lx, hit_j, hd):
    """The first part of the neighbour loop (the module's docstring): the ``n`` entries of
    ``row`` (an element's neighbour list), their (dx, dy, r^2, R_cc of the pair) into the flat
    scratch ``hd`` and their index into ``hit_j``, compacted to those with r < R_cc; returns
    how many.  Shared by the full list's term and the half list's pairs stage."""
    nhit = 0
    for k in range(n):
        j = np.uint64(row[k])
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
    return nhit


@njit(cache=True, inline="always")
def pair_term(i, P, tab, st, own, sc, acc):
    fx, fy, mx, my, rx, ry, n, ncap = acc
    hit_j, hd, xf = sc[0], sc[1], sc[2]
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
    fa_row = tab.f_adh[t]
    ga_row = tab.f_adh_g[t]
    nhit = interacting(nbr[i], st.nn[i], xi, yi, rc_i, rcc, xf, periodic, lx, hit_j, hd)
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


def pair_range_half(lo, hi, lim, P, tab, st, scr, ch, hit_j, hd):
    """The half list's pairs stage (``engine.pair_list = "half"``), elements lo..hi-1 of chunk
    ``ch``, before the force terms: each pair (i, j > i) once.  Returns the number of spilled
    pairs (those with j >= ``lim``).

    The same two loops as :func:`pair_term` over i's half list; for each interacting pair,
    the force on i, f (dx, dy) / r, and the unit vector (dx, dy) / r are added to i's sums
    (in registers, then into ``pacc[i]``) and subtracted from j's (``pacc[j]``, at once) -- a
    Newton scatter, as LAMMPS's and HOOMD-blue's half-list loops do.  The caller runs the
    even chunks, then the odd ones, and ``lim`` is the start of the chunk after next, so no
    two chunks running together write the same element; a pair reaching further (rare: a
    daughter appended at the end of the arrays since the last sort) is kept in the chunk's
    ``pover`` rows and added after the stage, in chunk order.  So every element's sums are
    made in one order whatever the thread count.  The force law is :func:`pair_term`'s with
    the same operands (antisymmetric bit for bit): only the order of the sums differs from the
    full list.
    """
    nbr = st.nbr
    nn = st.nn
    rcc = st.rcc
    invrcc = st.invrcc
    ctype = st.ctype
    g = st.g
    xf = st.x.reshape(-1)
    hf = hd.reshape(-1)
    acc = scr.pacc.reshape(-1)
    over = scr.pover[ch]
    ocap = over.shape[0]
    nover = 0
    lx = P.width
    periodic = P.periodic_x > 0.5
    rrep_f = P.R_rep_factor
    kw = 1.0 / ((1.0 - rrep_f) * (1.0 - rrep_f))
    ka = KA / (1.0 - rrep_f)
    for i in range(lo, hi):
        c = i >> 1
        t = ctype[c]
        xi = xf[2 * i]
        yi = xf[2 * i + 1]
        gi = g[i]
        rc_i = rcc[c]
        ir_i = invrcc[c]
        fa_row = tab.f_adh[t]
        ga_row = tab.f_adh_g[t]
        nhit = interacting(nbr[i], nn[i], xi, yi, rc_i, rcc, xf, periodic, lx, hit_j, hf)
        fx = -0.0
        fy = -0.0
        rx = -0.0
        ry = -0.0
        for h in range(nhit):
            j = np.uint64(hit_j[h])
            cj = j >> 1
            q = 4 * np.uint64(h)
            dx = hf[q]
            dy = hf[q + 1]
            rc = hf[q + 3]
            irc = min(ir_i, invrcc[cj])
            r = max(math.sqrt(hf[q + 2]), 1e-12)
            inv_r = 1.0 / r
            tj = np.uint64(ctype[cj])
            f = pair_force_scaled(rc - r, irc, ka, kw, fa_row[tj] + ga_row[tj] * (gi + g[j]))
            px = f * dx * inv_r
            py = f * dy * inv_r
            ux = dx * inv_r
            uy = dy * inv_r
            fx += px
            fy += py
            rx -= ux
            ry -= uy
            if j < lim:
                w = 5 * j
                acc[w] -= px
                acc[w + 1] -= py
                acc[w + 2] += ux
                acc[w + 3] += uy
                acc[w + 4] += 1.0
            else:
                if nover < ocap:
                    over[nover, 0] = j
                    over[nover, 1] = px
                    over[nover, 2] = py
                    over[nover, 3] = ux
                    over[nover, 4] = uy
                nover += 1
        w = 5 * np.uint64(i)
        acc[w] += fx
        acc[w + 1] += fy
        acc[w + 2] += rx
        acc[w + 3] += ry
        acc[w + 4] += nhit
    return nover


@njit(cache=True, inline="always")
def pair_term_half(i, P, tab, st, own, sc, acc):
    """Element i's pair forces from the half list's pairs stage (``pacc[i]``, summed there in
    a fixed order), which it clears (all zero between force passes)."""
    fx, fy, mx, my, rx, ry, n, ncap = acc
    pacc = sc[3]
    w = 5 * np.uint64(i)
    fx += pacc[w]
    fy += pacc[w + 1]
    rx += pacc[w + 2]
    ry += pacc[w + 3]
    cnt = np.int64(pacc[w + 4])
    pacc[w] = 0.0
    pacc[w + 1] = 0.0
    pacc[w + 2] = 0.0
    pacc[w + 3] = 0.0
    pacc[w + 4] = 0.0
    return (fx, fy, mx, my, rx, ry, n + cnt, ncap)


#: the adhesion rule (over the full list: ``engine.pair_list = "full"``, the default)
RULE = Rule("adhesion", force_terms=(pair_term,))

#: the same rule over the half list (``engine.pair_list = "half"``): the ``pairs`` stage runs
#: before the force terms (``step/forces.py``), and makes the step build a half list
HALF_RULE = Rule("adhesion", force_terms=(pair_term_half,), stages={"pairs": pair_range_half})


def with_pair_list(rules, pair_list: str):
    """``rules`` with the adhesion rule over the ``pair_list`` ("full" or "half")."""
    if pair_list == "full":
        return tuple(rules)
    if pair_list != "half":
        raise ValueError(f"pair_list {pair_list!r}: 'full' or 'half'")
    return tuple(HALF_RULE if r.name == "adhesion" and r.force_terms == (pair_term,) else r
                 for r in rules)
