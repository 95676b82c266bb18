"""Leader cells and their graded followers.

Every step after the release (``step.order._advance``, between the force and the cell pass):

1. **Eligibility** of every leader: the other cells' elements within ``leader.R_nei`` of its
   centre are split into the half-disk behind and the one in front (``leader.direction``).
   Fewer than ``min_behind`` behind (detached) or more than ``max_front`` in front (no longer
   leading): the leader becomes a regular cell.
2. **Selection**: with probability ``1 - exp(-selection_rate dt)`` per step, while fewer than
   ``max_leaders`` lead, one candidate is promoted, drawn uniformly.  A candidate is a cell at
   the front facing open space (at most ``candidate_max_front`` elements in its upper
   half-disk, at least ``min_behind`` below, and eligible), at least ``side_margin`` from a
   side wall, ``exclusion_radius`` from every leader and outside every forbidden disk.  Two
   uniforms per step, at fixed places of the random buffer.
3. **Graded field**: the target of an element within ``graded.R_LC`` of a leader's centre is
   g(d) = (exp(-D d/R_LC) - exp(-D)) / (1 - exp(-D)) (the largest over leaders), elsewhere 0;
   g relaxes toward it, g += a (target - g) with a = 1 - exp(-dt / graded.relax_time) (a = 1:
   g is the target), and the pull is ``mext`` = pull m_max g toward the centre of the leader of
   the largest target (none without a target).

A leader's own elements keep g = 0: its values come from the leader's type tables.  A demoted
leader starts from g = 1, which gives exactly the leader's friction, contraction and division
threshold, and relaxes from there like any element.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from numba import njit


from ..step.layout import (DIR_NORMAL, DIR_POLARITY, DIR_VELOCITY, I_DEMOTED, I_DEM_BEHIND,
                           I_DEM_FRONT, I_LEADERS_OFF, I_NZONES, I_PHENO_STEP, I_SELECTED,
                           I_STEP, LEADER, REGULAR)
from ..step.terms import Rule
from .grid import disk, min_image


@njit(cache=True)
def cell_centre(x, c, lx, periodic):
    """Centre of cell c (periodic: inside [0, lx))."""
    a = 2 * c
    dx = min_image(x[a + 1, 0] - x[a, 0], lx, periodic)
    cx = x[a, 0] + 0.5 * dx
    if periodic:
        cx -= lx * math.floor(cx / lx)
    return cx, 0.5 * (x[a, 1] + x[a + 1, 1])


@njit(cache=True)
def half_counts(cx, cy, ex, ey, radius, own, x, P, bin_start, bin_elems, nbx, nby, sj, sx, sy):
    """Other cells' elements (not of cell ``own``) within ``radius`` of (cx, cy): the numbers
    behind (e . (x_j - c) < 0) and in front (> 0) of the unit direction e.  ``sj``, ``sx``,
    ``sy``: scratch for :func:`grid.disk`."""
    m = disk(cx, cy, radius, own, x, P, bin_start, bin_elems, nbx, nby, sj, sx, sy)
    nb = 0
    nf = 0
    for k in range(m):
        s = sx[k] * ex + sy[k] * ey
        if s < 0.0:
            nb += 1
        elif s > 0.0:
            nf += 1
    return nb, nf


@njit(cache=True)
def leader_direction(c, mode, x, vm, front, lx, periodic):
    """The unit vector 'forward' of the eligibility test (normal: +y)."""
    if mode == DIR_VELOCITY:
        n = math.hypot(vm[c, 0], vm[c, 1])
        if n > 0.0:
            return vm[c, 0] / n, vm[c, 1] / n
    elif mode == DIR_POLARITY:
        f = 2 * c + front[c]
        r = f ^ 1
        px = min_image(x[f, 0] - x[r, 0], lx, periodic)
        py = x[f, 1] - x[r, 1]
        n = math.hypot(px, py)
        if n > 0.0:
            return px / n, py / n
    return 0.0, 1.0


@njit(cache=True)
def eligible(c, cx, cy, lp, x, vm, front, P, bin_start, bin_elems, nbx, nby, sj, sx, sy):
    """0: cell c may lead; 1: too few elements behind (detached); 2: too many in front."""
    lx = P.width
    periodic = P.periodic_x > 0.5
    ex, ey = leader_direction(c, int(lp.direction), x, vm, front, lx, periodic)
    nb, nf = half_counts(cx, cy, ex, ey, lp.R_nei, c, x, P, bin_start, bin_elems, nbx, nby,
                         sj, sx, sy)
    if nb < lp.min_behind:
        return 1
    if nf > lp.max_front:
        return 2
    return 0


@njit(cache=True)
def promote(c, ctype, motile, g, mext, ints):
    """Make cell c a leader: motile at once (the cell pass keeps it so), g = 0, no pull."""
    ctype[c] = LEADER
    motile[c] = 1
    for e in range(2 * c, 2 * c + 2):
        g[e] = 0.0
        mext[e, 0] = 0.0
        mext[e, 1] = 0.0
    ints[I_SELECTED] += 1


@njit(cache=True)
def leader_pass(P, lp, ints, n, x, vm, ctype, motile, front, g, mext, zones, bin_start,
                bin_elems, nbx, nby, u_sel, u_pick, lead, cand, gt, gl, sj, sx, sy):
    """Eligibility, selection and the graded field (serial; see the module docstring).

    ``lead`` (scratch, >= n rows of 3) receives the centres and cell indices of the leaders
    after this pass; returns their number.  ``cand``, ``gt``, ``gl``, ``sj``, ``sx``, ``sy``:
    scratch as long as the elements.
    """
    lx = P.width
    periodic = P.periodic_x > 0.5
    nlead = 0
    # 1. eligibility of every leader
    for c in range(n):
        if ctype[c] != LEADER:
            continue
        cx, cy = cell_centre(x, c, lx, periodic)
        why = eligible(c, cx, cy, lp, x, vm, front, P, bin_start, bin_elems, nbx, nby, sj, sx, sy)
        if why != 0:
            ctype[c] = REGULAR
            if lp.graded > 0.5:
                g[2 * c] = 1.0
                g[2 * c + 1] = 1.0
            ints[I_DEMOTED] += 1
            ints[I_DEM_BEHIND if why == 1 else I_DEM_FRONT] += 1
            continue
        lead[nlead, 0] = cx
        lead[nlead, 1] = cy
        lead[nlead, 2] = c
        nlead += 1
    # 2. selection of a new leader
    maxlead = int(lp.max_leaders)
    started = ints[I_STEP] - ints[I_PHENO_STEP] >= lp.start_step
    if (lp.enabled > 0.5 and ints[I_LEADERS_OFF] == 0 and started and u_sel < lp.p_select
            and (maxlead == 0 or nlead < maxlead)):
        margin = lp.side_margin
        excl2 = lp.exclusion_radius * lp.exclusion_radius
        nz = ints[I_NZONES]
        ncand = 0
        for c in range(n):
            if ctype[c] == LEADER:
                continue
            cx, cy = cell_centre(x, c, lx, periodic)
            if not periodic and (cx < margin or cx > lx - margin):
                continue
            near = False
            for k in range(nlead):
                dx = min_image(cx - lead[k, 0], lx, periodic)
                dy = cy - lead[k, 1]
                if dx * dx + dy * dy < excl2:
                    near = True
            for k in range(nz):
                dx = min_image(cx - zones[k, 0], lx, periodic)
                dy = cy - zones[k, 1]
                if dx * dx + dy * dy < zones[k, 2] * zones[k, 2]:
                    near = True
            if near:
                continue
            nb, nf = half_counts(cx, cy, 0.0, 1.0, lp.R_nei, c, x, P, bin_start, bin_elems,
                                 nbx, nby, sj, sx, sy)
            if nf > lp.candidate_max_front or nb < lp.min_behind:
                continue
            if eligible(c, cx, cy, lp, x, vm, front, P, bin_start, bin_elems, nbx, nby, sj, sx,
                        sy) != 0:
                continue
            cand[ncand] = c
            ncand += 1
        if ncand > 0:
            c = cand[min(int(u_pick * ncand), ncand - 1)]
            promote(c, ctype, motile, g, mext, ints)
            cx, cy = cell_centre(x, c, lx, periodic)
            lead[nlead, 0] = cx
            lead[nlead, 1] = cy
            lead[nlead, 2] = c
            nlead += 1
    # 3. the graded field of the followers (also relaxes what is left after the leaders)
    graded_field(P, lp, n, x, ctype, g, mext, bin_start, bin_elems, nbx, nby, lead,
                 nlead if lp.graded > 0.5 else 0, gt, gl, sj, sx, sy, cand)
    return nlead


@njit(cache=True)
def graded_value(d, D, R_LC):
    """g(d) = (exp(-D d/R_LC) - exp(-D)) / (1 - exp(-D)) for d < R_LC, else 0."""
    return graded_value_e(d, D, R_LC, math.exp(-D))


@njit(cache=True, inline="always")
def graded_value_e(d, D, R_LC, e):
    """:func:`graded_value` with e = exp(-D) given (the field computes it once per pass)."""
    if d >= R_LC:
        return 0.0
    return (math.exp(-D * d / R_LC) - e) / (1.0 - e)


@njit(cache=True)
def graded_field(P, lp, n, x, ctype, g, mext, bin_start, bin_elems, nbx, nby, lead, nlead, gt,
                 gl, sj, sx, sy, seg):
    """g of every element relaxed toward its target, and the pull (see the module docstring).

    ``gt`` and ``gl`` are scratch (target, index of its leader); ``gt`` is zero on entry and
    on return, so it needs no state.  Each leader's disk of R_LC is queried once and kept in
    the scratch ``sj``, ``sx``, ``sy`` (its start and length in ``seg``) for the second loop;
    only if the scratch cannot hold every disk is each disk queried again (the same elements,
    in the same order).
    """
    a = lp.g_relax
    keep = 1.0 - a
    for i in range(2 * n):
        if g[i] != 0.0:
            gi = g[i] * keep
            g[i] = gi if gi > 1e-9 else 0.0
            mext[i, 0] = 0.0
            mext[i, 1] = 0.0
    D = lp.D
    R = lp.R_LC
    eD = math.exp(-D)
    cap = len(sj)
    kept = 2 * nlead <= len(seg)
    off = 0
    for k in range(nlead):  # the largest target over the leaders
        if kept and off < cap:
            m = disk(lead[k, 0], lead[k, 1], R, -1, x, P, bin_start, bin_elems, nbx, nby,
                     sj[off:], sx[off:], sy[off:])
            kept = off + m < cap  # a full scratch may have cut the disk short
        else:
            kept = False
        if not kept:
            off = 0
            m = disk(lead[k, 0], lead[k, 1], R, -1, x, P, bin_start, bin_elems, nbx, nby,
                     sj, sx, sy)
        else:
            seg[2 * k] = off
            seg[2 * k + 1] = m
        for q in range(off, off + m):
            j = sj[q]
            if ctype[j >> 1] != LEADER:
                gv = graded_value_e(math.sqrt(sx[q] * sx[q] + sy[q] * sy[q]), D, R, eD)
                if gv > gt[j]:
                    gt[j] = gv
                    gl[j] = k
        if kept:
            off += m
    pull = lp.m_max * lp.pull_share
    for k in range(nlead):  # apply each target once, with the pull toward its leader
        if kept:
            off = seg[2 * k]
            m = seg[2 * k + 1]
        else:
            off = 0
            m = disk(lead[k, 0], lead[k, 1], R, -1, x, P, bin_start, bin_elems, nbx, nby,
                     sj, sx, sy)
        for q in range(off, off + m):
            j = sj[q]
            if gt[j] > 0.0 and gl[j] == k:
                g[j] += a * gt[j]
                gt[j] = 0.0
                d = math.sqrt(sx[q] * sx[q] + sy[q] * sy[q])
                s = pull * g[j] / d if d > 0.0 else 0.0
                mext[j, 0] = -s * sx[q]
                mext[j, 1] = -s * sy[q]


@njit(cache=True, inline="always")
def pull_term(i, P, tab, st, lp, sc, acc):
    """Force term: the graded pull ``mext`` (the field's state, set by the leader stage of the
    step before) added to the propulsion m; not regulated by contact inhibition."""
    return (acc[0], acc[1], acc[2] + st.mext[i, 0], acc[3] + st.mext[i, 1], acc[4], acc[5],
            acc[6], acc[7])


class LeaderParams(NamedTuple):
    """The leader and graded-follower rules' parameters (params.LeaderParams, GradedParams)."""
    enabled: float              # leader.enabled (selection)
    graded: float               # leader.enabled and graded.enabled
    p_select: float             # 1 - exp(-leader.selection_rate dt)
    max_leaders: float          # leader.max_leaders (0: no limit)
    exclusion_radius: float     # leader.exclusion_radius
    side_margin: float          # leader.side_margin
    start_step: float           # leader.start_time / dt, rounded
    R_nei: float                # leader.R_nei
    min_behind: float           # leader.min_behind
    max_front: float            # leader.max_front
    candidate_max_front: float  # leader.candidate_max_front
    direction: float            # leader.direction (DIR_NORMAL, DIR_VELOCITY, DIR_POLARITY)
    D: float                    # graded.D
    R_LC: float                 # graded.R_LC
    m_max: float                # leader.m_max (the pull is m_max pull_share g)
    pull_share: float           # graded.pull: 1 per element, 0.5 per cell
    g_relax: float              # 1 - exp(-dt / graded.relax_time) (1: no relaxation)


def parameters(cfg) -> LeaderParams:
    dt = cfg.run.dt
    L, G = cfg.leader, cfg.graded
    return LeaderParams(
        enabled=float(L.enabled), graded=float(L.enabled and G.enabled),
        p_select=-math.expm1(-L.selection_rate * dt), max_leaders=float(L.max_leaders),
        exclusion_radius=L.exclusion_radius, side_margin=L.side_margin,
        start_step=float(round(L.start_time / dt)), R_nei=L.R_nei,
        min_behind=float(L.min_behind), max_front=float(L.max_front),
        candidate_max_front=float(L.candidate_max_front),
        direction=float({"normal": DIR_NORMAL, "velocity": DIR_VELOCITY,
                         "polarity": DIR_POLARITY}[L.direction]),
        D=G.D, R_LC=G.R_LC, m_max=L.m_max, pull_share=0.5 if G.pull == "cell" else 1.0,
        g_relax=-math.expm1(-dt / G.relax_time) if G.relax_time > 0 else 1.0)


#: the leader rule: the leader stage (eligibility, selection, graded field) and the pull
RULE = Rule("leaders", parameters, force_terms=(pull_term,), stages={"leaders": leader_pass},
            params=LeaderParams)
