"""The neighbour list: a stable counting sort of the elements into bins, then a gather.

The bins of the last build are also what the phenotype rules query (``rules/grid.py``).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .layout import chunks
from .terms import bind


@njit(cache=True)
def grid_shape(P):
    """Bins of side >= R_list covering the box (at least 3 across a periodic x)."""
    nbx = max(1, int(P.width / P.R_list))
    nby = max(1, int(P.height / P.R_list))
    if P.periodic_x > 0.5:
        nbx = max(3, nbx)
    return nbx, nby



def _build_neighbors(P, pos, n_el, nbr, nn, bin_start, bin_fill, bin_elems, bin_of, rcc,
                     rcc_ref, keep_ref):
    """Neighbour list: for every element, the other cells' elements that may interact.

    Full list (``HALF`` False, bound by ``order.Kernels``): every such j; half list (``HALF``
    True, ``engine.pair_list = "half"``): only those with j > i, in the same order.

    j is listed for i if |x_i - x_j| < max(R_cc,i, R_cc,j) + range_grow + skin, with the R_cc
    of the build (``rcc_ref``; set from ``rcc`` unless ``keep_ref``, the exact restart).  The
    cell pass asks for a rebuild when an element moved more than skin/2 or a cell's R_cc grew
    by more than range_grow, so every pair within its R_cc is listed.  A stable counting sort
    by bin (side R_cc_max + range_grow + skin), then each element gathers from its 3x3
    surrounding bins in a fixed order: every list has the same content and order whatever the
    thread count.  Returns the largest count (more than ``nbr.shape[1]`` means overflow).
    """
    lx = P.width
    ly = P.height
    if not keep_ref:
        for c in prange(n_el >> 1):
            rcc_ref[c] = rcc[c]
    nbx, nby = grid_shape(P)
    nbins = nbx * nby
    bin_start[:] = 0
    for i in range(n_el):
        bx = min(max(int(pos[i, 0] / lx * nbx), 0), nbx - 1)
        by = min(max(int(pos[i, 1] / ly * nby), 0), nby - 1)
        b = by * nbx + bx
        bin_of[i] = b
        bin_start[b + 1] += 1
    for b in range(nbins):
        bin_start[b + 1] += bin_start[b]
        bin_fill[b] = bin_start[b]
    for i in range(n_el):
        b = bin_of[i]
        bin_elems[bin_fill[b]] = i
        bin_fill[b] += 1
    nch = chunks(n_el)
    most = 0
    for ch in prange(nch):
        got = GATHER(ch * n_el // nch, (ch + 1) * n_el // nch, P, pos, nbr, nn,  # noqa: F821
                     bin_start, bin_elems, bin_of, rcc_ref, nbx, nby)
        most = max(most, got)
    return most


def _gather_range(lo, hi, P, pos, nbr, nn, bin_start, bin_elems, bin_of, rcc_ref, nbx, nby):
    """Neighbour lists of elements lo..hi-1 from the sorted bins; returns the largest count."""
    lx = P.width
    pad = P.range_grow + P.skin
    periodic = P.periodic_x > 0.5
    last = nbr.shape[1] - 1
    most = 0
    for i in range(lo, hi):
        b = bin_of[i]
        bx = b % nbx
        by = b // nbx
        ci = i >> 1
        xi = pos[i, 0]
        yi = pos[i, 1]
        rci = rcc_ref[ci] + pad
        cnt = 0
        for oy in range(-1, 2):
            y = by + oy
            if y < 0 or y >= nby:
                continue
            for ox in range(-1, 2):
                x = bx + ox
                if periodic:
                    x = (x + nbx) % nbx
                elif x < 0 or x >= nbx:
                    continue
                bb = y * nbx + x
                # branch-free: write every candidate, advance only past those listed (the
                # slot after the last is scratch; past the width the list overflows and the
                # caller widens it and rebuilds)
                for k in range(bin_start[bb], bin_start[bb + 1]):
                    j = bin_elems[k]
                    dx = xi - pos[j, 0]
                    if periodic:
                        dx -= lx * np.rint(dx / lx)
                    dy = yi - pos[j, 1]
                    rl = max(rci, rcc_ref[j >> 1] + pad)
                    nbr[i, min(cnt, last)] = j
                    if HALF:  # noqa: F821 (bound below: a constant, folded)
                        cnt += (dx * dx + dy * dy < rl * rl) & ((j >> 1) != ci) & (j > i)
                    else:
                        cnt += (dx * dx + dy * dy < rl * rl) & ((j >> 1) != ci)
        nn[i] = cnt
        most = max(most, cnt)
    return most


#: the full list's gather (every other cell's element in range) and the half list's (j > i)
gather_range = njit(cache=True)(bind(_gather_range, "gather_range", HALF=False))
gather_range_half = njit(cache=True)(bind(_gather_range, "gather_range_half", HALF=True))

