"""Boundary cells: the quadrant count of the SI ("Boundary cells and the supracellular cable").

Every ``boundary.interval`` after the release.  Element i counts the other cells' elements
within ``boundary.R_nei`` in its quadrants NE, SE, SW, NW (q0..q3; adjacent quadrants are
k, k+1 mod 4).  It *enters* if some q_k <= mean(others) - entry_one, or some adjacent pair
q_k + q_k+1 <= (the other two) - entry_two, with every deficient quadrant holding at most
``max_deficient`` elements (the guard; -1 drops it).  It is *balanced* if every
|q_k - mean(others)| < exit_balance.  A non-leader cell with an entering element becomes a
boundary cell.  A boundary cell with no entering element becomes regular again at once
(``exit_rule = entry_lost``) or only when one of its elements is balanced (``balanced``, the
SI's rule).  Leaders are never boundary cells, and an element within R_nei of a wall never
enters (``boundary.walls_open = false``): a wall is not open space, and chains of boundary cells
pressed along a wall (f_adh 4.8 between them, friction 3) made steps of dt = 0.005 unstable.

The open side (``boundary.max_deficient_open`` >= 0).  The SI's thresholds are absolute
counts: where the sheet is sparse, a front element's lower half-disk holds fewer than
entry_two, and one loose cell above it fails the guard, so such a stretch of front never
enters and the cable has a gap there.  Each element then also counts the other cells'
elements in the ring from R_nei to 2 R_nei, per quadrant (f0..f3).  Where the ring beyond two
adjacent deficient quadrants is open (it holds at most ``open_ratio`` of the other two's),
``open_entry_factor`` x entry_two is deficit enough, with at most ``max_deficient_open``
elements in the two quadrants together.  A hole inside the sheet has a full ring, so this
does not reach the bulk; one quadrant alone is not tested this way (a corner's ring is half
empty well inside the edge of a disk); within 2 R_nei of a shut wall the ring is cut by the
wall and only the SI's test applies.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit, prange

from ..step.layout import BOUNDARY, EXIT_BALANCED, EXIT_ENTRY_LOST, LEADER, REGULAR, chunks
from ..step.terms import Rule
from .grid import disk, min_image, window

ENTER, BALANCED = 1, 2


@njit(cache=True)
def quadrant_counts(i, x, P, radius, bin_start, bin_elems, nbx, nby, sj, sx, sy):
    """Other cells' elements within ``radius`` of element i in NE, SE, SW, NW."""
    m = disk(x[i, 0], x[i, 1], radius, i >> 1, x, P, bin_start, bin_elems, nbx, nby, sj, sx, sy)
    q0 = q1 = q2 = q3 = 0
    for k in range(m):
        if sx[k] >= 0.0:
            if sy[k] >= 0.0:
                q0 += 1
            else:
                q1 += 1
        elif sy[k] < 0.0:
            q2 += 1
        else:
            q3 += 1
    return q0, q1, q2, q3


@njit(cache=True)
def classify(q0, q1, q2, q3, e1, e2, exit_balance, maxdef):
    """ENTER | BALANCED bits of one element from its quadrant counts (the module's rule)."""
    return classify_open(q0, q1, q2, q3, 0, 0, 0, 0, e1, e2, exit_balance, maxdef, -1, 0.0, 1.0)


@njit(cache=True)
def classify_open(q0, q1, q2, q3, f0, f1, f2, f3, e1, e2, exit_balance, md, mdo, ratio,
                  factor):
    """ENTER | BALANCED bits of one element from its quadrant counts ``q`` within R_nei and,
    with ``mdo`` >= 0, its ring counts ``f`` (R_nei to 2 R_nei).

    The SI's test with the guard: a deficit of e1 (one quadrant) or e2 (two adjacent), each
    deficient quadrant holding at most ``md``.  The open side (``mdo`` >= 0): where the ring
    beyond two adjacent deficient quadrants is open (their ring count at most ``ratio`` times
    the other two's), a deficit of ``factor`` e2 is enough, with at most ``mdo`` elements in
    the two together.  (One quadrant alone is a corner: its ring is half empty already 3 l0
    inside the edge of a disk, so the open side is not used for it.)
    """
    tot = q0 + q1 + q2 + q3
    ftot = f0 + f1 + f2 + f3
    flags = BALANCED
    for k in range(4):
        qk = q0 if k == 0 else q1 if k == 1 else q2 if k == 2 else q3
        qn = q1 if k == 0 else q2 if k == 1 else q3 if k == 2 else q0
        fk = f0 if k == 0 else f1 if k == 1 else f2 if k == 2 else f3
        fn = f1 if k == 0 else f2 if k == 1 else f3 if k == 2 else f0
        d1 = (tot - qk) / 3.0 - qk
        if d1 >= e1 and (md < 0 or qk <= md):
            flags |= ENTER
        if abs(d1) >= exit_balance:
            flags &= ~BALANCED
        pair = qk + qn
        d2 = (tot - pair) - pair
        if d2 >= e2 and (md < 0 or (qk <= md and qn <= md)):
            flags |= ENTER
        elif (mdo >= 0 and d2 >= factor * e2 and pair <= mdo
              and fk + fn <= ratio * (ftot - fk - fn)):
            flags |= ENTER
    return flags


@njit(cache=True, inline="always")
def open_candidate(q0, q1, q2, q3, deficit, mdo):
    """Some two adjacent quadrants hold at most ``mdo`` together and ``deficit`` fewer than the
    other two: the open side's test, less the ring."""
    tot = q0 + q1 + q2 + q3
    for k in range(4):
        qk = q0 if k == 0 else q1 if k == 1 else q2 if k == 2 else q3
        qn = q1 if k == 0 else q2 if k == 1 else q3 if k == 2 else q0
        pair = qk + qn
        if pair <= mdo and tot - 2 * pair >= deficit:
            return True
    return False


@njit(cache=True)
def ring_counts(i, x, P, radius, bin_start, bin_elems, nbx, nby):
    """Other cells' elements from ``radius`` to twice it around element i, in NE, SE, SW, NW
    (the ring of the open side; the disk inside it is :func:`quadrant_counts`)."""
    y0, y1, x0, x1, wrap = window(x[i, 0], x[i, 1], 2.0 * radius, P, nbx, nby)
    lx = P.width
    own = i >> 1
    xi = x[i, 0]
    yi = x[i, 1]
    r2 = radius * radius
    R2 = 4.0 * r2
    f0 = f1 = f2 = f3 = 0
    for row in range(y0, y1 + 1):
        for col in range(x0, x1 + 1):
            b = row * nbx + (col % nbx if wrap else col)
            for k in range(bin_start[b], bin_start[b + 1]):
                j = bin_elems[k]
                if (j >> 1) == own:
                    continue
                dx = min_image(x[j, 0] - xi, lx, wrap)
                dy = x[j, 1] - yi
                d2 = dx * dx + dy * dy
                if d2 < r2 or d2 >= R2:
                    continue
                if dx >= 0.0:
                    if dy >= 0.0:
                        f0 += 1
                    else:
                        f1 += 1
                elif dy < 0.0:
                    f2 += 1
                else:
                    f3 += 1
    return f0, f1, f2, f3


@njit(cache=True)
def quadrants_exceed(i, x, P, radius, md, bin_start, bin_elems, nbx, nby, mdo=-1):
    """True if the other cells' elements within ``radius`` of element i shut it out
    (:func:`shut_out`: every quadrant holds more than ``md``, the guard, and every two adjacent
    ones more than ``mdo`` together, the open side's bound; -1: off): then i cannot enter.

    The same disk as :func:`quadrant_counts`, scanned nearest bins first (the 3 x 3 bins around
    i, then the rest of the window), stopping as soon as the counts shut i out: in the bulk of
    the sheet that is after a third of the disk's candidates.
    """
    y0, y1, x0, x1, wrap = window(x[i, 0], x[i, 1], radius, P, nbx, nby)
    lx = P.width
    bx = min(max(int(x[i, 0] / (lx / nbx)), 0), nbx - 1)
    by = min(max(int(x[i, 1] / (P.height / nby)), 0), nby - 1)
    own = i >> 1
    xi = x[i, 0]
    yi = x[i, 1]
    r2 = radius * radius
    c0 = c1 = c2 = c3 = 0
    for p in range(2):
        for row in range(y0, y1 + 1):
            central = abs(row - by) <= 1
            if p == 0 and not central:
                continue
            for seg in range(2):
                if p == 0:
                    if seg == 1:
                        break
                    lo, hi = max(bx - 1, x0), min(bx + 1, x1)
                elif central:
                    lo, hi = (x0, bx - 2) if seg == 0 else (bx + 2, x1)
                else:
                    if seg == 1:
                        break
                    lo, hi = x0, x1
                for col in range(lo, hi + 1):
                    cc = col % nbx if wrap else col
                    b = row * nbx + cc
                    for k in range(bin_start[b], bin_start[b + 1]):
                        j = bin_elems[k]
                        if (j >> 1) == own:
                            continue
                        dx = min_image(x[j, 0] - xi, lx, wrap)
                        dy = x[j, 1] - yi
                        if dx * dx + dy * dy < r2:
                            if dx >= 0.0:
                                if dy >= 0.0:
                                    c0 += 1
                                else:
                                    c1 += 1
                            elif dy < 0.0:
                                c2 += 1
                            else:
                                c3 += 1
                    if shut_out(c0, c1, c2, c3, md, mdo):
                        return True
    return False


@njit(cache=True, inline="always")
def near_wall(xi, yi, R, lx, sides, ytop):
    """Within R of the bottom wall, a side wall (``sides``) or the upper wall (``ytop`` > 0)."""
    return yi < R or (sides and (xi < R or xi > lx - R)) or (ytop > 0.0 and yi > ytop - R)


@njit(cache=True)
def block_exceeds(xi, yi, own, bxs, bys, bcs, nb, r2, md, wrap, lx, mdo=-1):
    """True if the ``nb`` gathered elements (positions ``bxs``, ``bys``, cells ``bcs``) within
    sqrt(r2) of the element at (xi, yi), of cell ``own``, other cells only, already shut it out
    (:func:`shut_out` with ``md`` and ``mdo``).

    A branch-free count over a contiguous block (the 3 x 3 bins around its bin, gathered once
    per bin): the quadrant of a neighbour is as random as a coin, so branches on it are
    mispredicted half the time.  The gathered elements are a subset of the disk's candidates,
    so the counts are lower bounds and True is exact.
    """
    c0 = c1 = c2 = c3 = 0
    for k in range(nb):
        dx = min_image(bxs[k] - xi, lx, wrap)
        dy = bys[k] - yi
        w = (dx * dx + dy * dy < r2) & (bcs[k] != own)
        e = dx >= 0.0
        up = dy >= 0.0
        c0 += w & e & up
        c1 += w & e & (not up)
        c2 += w & (not e) & (not up)
        c3 += w & (not e) & up
    return shut_out(c0, c1, c2, c3, md, mdo)


@njit(cache=True, inline="always")
def shut_out(c0, c1, c2, c3, md, mdo):
    """With at least these counts in the quadrants, no entry: every quadrant holds more than
    ``md`` (the guard) and every two adjacent ones more than ``mdo`` together (the open side;
    -1: off)."""
    return (min(min(c0, c1), min(c2, c3)) > md
            and min(min(c0 + c1, c1 + c2), min(c2 + c3, c3 + c0)) > mdo)


@njit(cache=True)
def flags_bins(b_lo, b_hi, P, bp, x, ctype, bin_start, bin_elems, nbx, nby, flags, sj, sx, sy):
    """ENTER / BALANCED flags of the elements in bins b_lo..b_hi-1.

    Where only ENTER matters (``exit_rule = entry_lost``) and the guard holds
    (``max_deficient >= 0``), an element with more than max_deficient elements in every
    quadrant (and, with the open side, more than max_deficient_open in every two adjacent ones)
    cannot enter.  That is most of the sheet, and it is decided cheaply, exactly:

    1. per bin, the elements of its 3 x 3 bins are gathered into the scratch once, and each of
       the bin's elements counts its quadrants over them branch-free (:func:`block_exceeds`);
    2. only the elements that this leaves undecided are looked at alone:
       :func:`quadrants_exceed` over the whole disk (nearest bins first, early exit), then the
       full count and :func:`classify`; where that fails and only the open side could still
       admit the element (:func:`open_candidate`), its ring too and :func:`classify_open`.

    Scratch: ``sj``, ``sx``, ``sy`` (the gathered block in step 1, disk queries in step 2).
    """
    e1, e2, ex, md = bp.entry_one, bp.entry_two, bp.exit_balance, int(bp.max_deficient)
    mdo, ratio, factor = int(bp.max_deficient_open), bp.open_ratio, bp.open_entry_factor
    ring = mdo >= 0  # the open side: the rings are counted where it can decide
    R = bp.R_nei
    r2 = R * R
    lx = P.width
    periodic = P.periodic_x > 0.5
    sides = not periodic
    ytop = P.y_top  # > 0 while the upper wall is in place
    walls_shut = bp.walls_open < 0.5
    quick = md >= 0 and bp.exit_rule != EXIT_BALANCED
    cap = len(sj)
    for b in range(b_lo, b_hi):
        k0, k1 = bin_start[b], bin_start[b + 1]
        if k0 == k1:
            continue
        bx = b % nbx
        by = b // nbx
        nb = 0
        if quick:  # 1. gather the 3 x 3 bins (a row's bins are consecutive in bin_elems)
            for row in range(max(by - 1, 0), min(by + 1, nby - 1) + 1):
                for c in range(bx - 1, bx + 2):
                    col = (c + nbx) % nbx if periodic else c
                    if col < 0 or col >= nbx:
                        continue
                    bb = row * nbx + col
                    for k in range(bin_start[bb], bin_start[bb + 1]):
                        if nb < cap:
                            j = bin_elems[k]
                            sx[nb] = x[j, 0]
                            sy[nb] = x[j, 1]
                            sj[nb] = j >> 1
                        nb += 1
            if nb > cap:
                nb = -1  # a block too dense for the scratch: every element alone
        for k in range(k0, k1):
            i = bin_elems[k]
            flags[i] = -1  # undecided
            if ctype[i >> 1] == LEADER:
                flags[i] = 0
                continue
            if not quick:
                continue
            xi = x[i, 0]
            yi = x[i, 1]
            if ((walls_shut and near_wall(xi, yi, R, lx, sides, ytop))
                    or (nb >= 0 and block_exceeds(xi, yi, i >> 1, sx, sy, sj, nb, r2, md,
                                                  periodic, lx, mdo))):
                flags[i] = 0  # cannot enter; where only entering matters, nothing else is needed
        for k in range(k0, k1):  # 2. the undecided, alone (the scratch now serves the disks)
            i = bin_elems[k]
            if flags[i] != -1:
                continue
            if quick and quadrants_exceed(i, x, P, R, md, bin_start, bin_elems, nbx, nby,
                                          mdo):
                flags[i] = 0
                continue
            q0, q1, q2, q3 = quadrant_counts(i, x, P, R, bin_start, bin_elems, nbx, nby, sj, sx,
                                             sy)
            f = classify(q0, q1, q2, q3, e1, e2, ex, md)
            if (ring and not f & ENTER and open_candidate(q0, q1, q2, q3, factor * e2, mdo)
                    and not (walls_shut and near_wall(x[i, 0], x[i, 1], 2.0 * R, lx, sides,
                                                      ytop))):
                # only the open side can still let it enter: count the rings too
                f0, f1, f2, f3 = ring_counts(i, x, P, R, bin_start, bin_elems, nbx, nby)
                f = classify_open(q0, q1, q2, q3, f0, f1, f2, f3, e1, e2, ex, md, mdo, ratio,
                                  factor)
            if walls_shut and near_wall(x[i, 0], x[i, 1], R, lx, sides, ytop):
                f &= ~ENTER
            flags[i] = f


@njit(cache=True)
def types_range(lo, hi, ctype, flags, need_balance):
    for c in range(lo, hi):
        t = ctype[c]
        if t == LEADER:
            continue
        f = flags[2 * c] | flags[2 * c + 1]
        if f & ENTER:
            ctype[c] = BOUNDARY
        elif t == BOUNDARY and (f & BALANCED or not need_balance):
            ctype[c] = REGULAR


def _boundary_pass(P, bp, n, x, ctype, bin_start, bin_elems, nbx, nby, flags, cj, cx, cy):
    """Boundary detection over all elements, then all cells (chunks; prange in the parallel
    variant; each element and cell writes only its own entry; chunk ch uses scratch row ch).

    The elements are handled bin by bin (the bins of the last neighbour build, which hold
    every element); chunk ch takes the bins whose first element falls in its equal share of
    ``bin_elems``."""
    ne = 2 * n
    nbins = nbx * nby
    nch = chunks(ne)
    for ch in prange(nch):
        b_lo = np.searchsorted(bin_start[:nbins], ch * ne // nch)
        b_hi = np.searchsorted(bin_start[:nbins], (ch + 1) * ne // nch)
        flags_bins(b_lo, b_hi, P, bp, x, ctype, bin_start, bin_elems, nbx, nby, flags, cj[ch],
                   cx[ch], cy[ch])
    nch = chunks(n)
    for ch in prange(nch):
        types_range(ch * n // nch, (ch + 1) * n // nch, ctype, flags,
                    bp.exit_rule == EXIT_BALANCED)


class BoundaryParams(NamedTuple):
    """The boundary rule's parameters (params.BoundaryParams)."""
    enabled: float             # boundary.enabled or cable.enabled (the cable needs them)
    R_nei: float               # boundary.R_nei
    entry_one: float           # boundary.entry_one
    entry_two: float           # boundary.entry_two
    exit_balance: float        # boundary.exit_balance
    max_deficient: float       # boundary.max_deficient
    interval_steps: float      # boundary.interval / run.dt, rounded, at least 1
    walls_open: float          # boundary.walls_open
    exit_rule: float           # boundary.exit_rule (EXIT_ENTRY_LOST, EXIT_BALANCED)
    max_deficient_open: float  # boundary.max_deficient_open
    open_ratio: float          # boundary.open_ratio
    open_entry_factor: float   # boundary.open_entry_factor


def parameters(cfg) -> BoundaryParams:
    B, C = cfg.boundary, cfg.cable
    return BoundaryParams(
        enabled=float(B.enabled or C.enabled), R_nei=B.R_nei, entry_one=B.entry_one,
        entry_two=B.entry_two, exit_balance=B.exit_balance, max_deficient=B.max_deficient,
        interval_steps=float(max(1, round(B.interval / cfg.run.dt))),
        walls_open=float(B.walls_open),
        exit_rule=float(EXIT_BALANCED if B.exit_rule == "balanced" else EXIT_ENTRY_LOST),
        max_deficient_open=B.max_deficient_open, open_ratio=B.open_ratio,
        open_entry_factor=B.open_entry_factor)


#: the boundary rule: the boundary stage, every boundary.interval after the release
RULE = Rule("boundary", parameters, stages={"boundary": _boundary_pass}, params=BoundaryParams)
