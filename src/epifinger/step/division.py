"""Division: a flagged cell becomes two, placed by four uniforms of the random buffer."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .laws import rcc_of_length
from .layout import (DL_DAUGHTER, DL_MOTHER, DL_X, DL_Y, I_CURSOR, I_DEFERRED, I_NCELLS,
                     I_NDIVLOG, I_NEXT_TAG, LEADER, REGULAR)


@njit(cache=True)
def _place_near(x, src, dst, u1, u2, radius, P):
    """Put element dst uniformly in the annulus division_min_radius < r < radius around src.

    The hole keeps a daughter from being born with l ~ 0, where f_exp / l would throw its
    elements apart in one step.
    """
    r0 = P.division_min_radius
    rad = math.sqrt(r0 * r0 + u1 * (radius * radius - r0 * r0))
    ang = 2.0 * math.pi * u2
    x[dst, 0] = x[src, 0] + rad * math.cos(ang)
    x[dst, 1] = x[src, 1] + rad * math.sin(ang)
    lx = P.width
    if P.periodic_x > 0.5:
        x[dst, 0] -= lx * math.floor(x[dst, 0] / lx)
    else:
        x[dst, 0] = min(max(x[dst, 0], 0.0), lx)
    x[dst, 1] = min(max(x[dst, 1], 0.0), P.height)


@njit(cache=True)
def _divide(P, ints, n_old, x, v, m, T, g, mext, links, vm, ctype, motile, front, tag, parent,
            clen, rcc, invrcc, divflag, rng_buf, divlog):
    """Divide the flagged cells, in cell order.

    Cell c = (a, b) becomes c = (a, a') and d = (b, b'), a' and b' uniform in the annulus
    division_min_radius < r < division_radius around a and b.  Daughters are non-motile, keep
    the velocity memory and the type (a leader's second daughter is regular); d gets a new tag
    and ``parent[d]`` = the tag of c (c keeps its tag and its parent).  Each division appends a
    row to ``divlog``: its centre and the tags of c and d (columns ``DL_*`` of layout.py).
    The cable links of b move with it to 2d; the new elements have none.
    Uses four uniforms per division from the buffer, after the 2 n_cells of the per-cell pass.
    """
    lx = P.width
    periodic = P.periodic_x > 0.5
    radius = P.division_radius
    maxdiv = int(P.max_divisions_per_step)
    cap = len(ctype)
    base = ints[I_CURSOR]
    done = 0
    for c in range(n_old):
        if not divflag[c]:
            continue
        d = ints[I_NCELLS]
        if done >= maxdiv or d >= cap:
            ints[I_DEFERRED] += 1
            continue
        a = 2 * c
        b = 2 * c + 1
        cx = x[b, 0] - x[a, 0]
        if periodic:
            cx -= lx * np.rint(cx / lx)
        k = ints[I_NDIVLOG]
        divlog[k, DL_X] = x[a, 0] + 0.5 * cx
        if periodic:
            divlog[k, DL_X] -= lx * math.floor(divlog[k, DL_X] / lx)
        divlog[k, DL_Y] = 0.5 * (x[a, 1] + x[b, 1])
        divlog[k, DL_MOTHER] = tag[c]
        divlog[k, DL_DAUGHTER] = ints[I_NEXT_TAG]
        ints[I_NDIVLOG] = k + 1
        u = base + 4 * done
        # 2d takes over the old element b with its state of this step; the new elements b (next
        # to a) and 2d + 1 (next to b) had no force pass yet: zero v, m, T (which keeps the
        # frame's total traction) and the g of their sibling
        for e_new, e_old in ((2 * d, b), (2 * d + 1, b), (b, a)):
            fresh = e_new != 2 * d
            v[e_new, 0] = 0.0 if fresh else v[e_old, 0]
            v[e_new, 1] = 0.0 if fresh else v[e_old, 1]
            m[e_new, 0] = 0.0 if fresh else m[e_old, 0]
            m[e_new, 1] = 0.0 if fresh else m[e_old, 1]
            T[e_new, 0] = 0.0 if fresh else T[e_old, 0]
            T[e_new, 1] = 0.0 if fresh else T[e_old, 1]
            g[e_new] = g[e_old]
            mext[e_new, 0] = 0.0 if fresh else mext[e_old, 0]
            mext[e_new, 1] = 0.0 if fresh else mext[e_old, 1]
        if ctype[c] == LEADER and P.leader_daughter_g >= 0.0:
            g[2 * d] = P.leader_daughter_g
            g[2 * d + 1] = P.leader_daughter_g
        for sl in range(links.shape[1]):
            k = links[b, sl]
            links[2 * d, sl] = k
            links[b, sl] = -1
            links[2 * d + 1, sl] = -1
            if k >= 0:
                for s2 in range(links.shape[1]):
                    if links[k, s2] == b:
                        links[k, s2] = 2 * d
        x[2 * d, 0] = x[b, 0]
        x[2 * d, 1] = x[b, 1]
        _place_near(x, a, b, rng_buf[u], rng_buf[u + 1], radius, P)
        _place_near(x, 2 * d, 2 * d + 1, rng_buf[u + 2], rng_buf[u + 3], radius, P)
        ctype[d] = REGULAR if ctype[c] == LEADER else ctype[c]
        motile[c] = 0
        motile[d] = 0
        front[c] = 0
        front[d] = 0
        vm[d, 0] = vm[c, 0]
        vm[d, 1] = vm[c, 1]
        tag[d] = ints[I_NEXT_TAG]
        parent[d] = tag[c]
        ints[I_NEXT_TAG] += 1
        for cc in (c, d):
            px = x[2 * cc, 0] - x[2 * cc + 1, 0]
            if periodic:
                px -= lx * np.rint(px / lx)
            py = x[2 * cc, 1] - x[2 * cc + 1, 1]
            clen[cc] = math.sqrt(px * px + py * py)
            rcc[cc] = rcc_of_length(clen[cc], P.R_cc_factor, P.R_cc_min, P.R_cc_max)
            invrcc[cc] = 1.0 / rcc[cc]
        ints[I_NCELLS] = d + 1
        done += 1
    ints[I_CURSOR] = base + 4 * done
    return done
