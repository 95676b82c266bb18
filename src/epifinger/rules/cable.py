"""The supracellular cable: links between boundary cells and the cable force.

**Links** (rebuilt with the boundary detection): an element of a boundary cell that is not
within ``cable.tip_radius`` of a leader's centre walks the same kind of elements of other cells
within ``cable.link_max``, nearest first, and keeps k if for every j already kept the angle
j-i-k exceeds 90 degrees ((x_j - x_i) . (x_k - x_i) < 0); in the plane that keeps at most
three.  The link i-k is made when i kept k and k kept i, so links are symmetric and each element
has at most three.

**Force** (every step): along a link of length r, f(r) = -f_contr r/(R - r) + f_exp/r
(``contraction``, the form of the intracellular force) or -f_contr/(R - r) + f_exp/r
(``printed``), evaluated at min(r, contraction_cap R); a link longer than ``break_length``
gives no force until the next rebuild.  Equal and opposite on the two ends (a pair force
between cells, so it enters the traction like the adhesion does).  The law is
``step.laws.cable_force``; the force is a *late term* (``step/terms.py``): it acts after the
leader and boundary stages of the same step, with the links and g they left.
"""

from __future__ import annotations

import math

from typing import NamedTuple

from numba import njit, prange

from ..step.laws import cable_force
from ..step.layout import BOUNDARY, FORM_CONTRACTION, FORM_PRINTED, MAX_LINKS, chunks
from ..step.terms import Rule
from .grid import disk, min_image

CAND_WIDTH = 512  # scratch per chunk for the elements within a disk of R_nei or link_max
# (about 25 at the sheet's density; 512 would need 40 elements per l0^2)


@njit(cache=True)
def linkable(i, ctype, x, lead, nlead, tip2, lx, periodic):
    """An element of a boundary cell outside every leader's tip disk."""
    if ctype[i >> 1] != BOUNDARY:
        return False
    for k in range(nlead):
        dx = min_image(x[i, 0] - lead[k, 0], lx, periodic)
        dy = x[i, 1] - lead[k, 1]
        if dx * dx + dy * dy < tip2:
            return False
    return True


@njit(cache=True)
def select_range(lo, hi, P, cp, x, ctype, bin_start, bin_elems, nbx, nby, lead, nlead, sel,
                 cj, cx, cy, cd):
    """Each linkable element's unhidden nearest neighbours (at most three) into ``sel``.

    Candidates are walked by (distance, index), so the result never depends on the bins.
    ``cj``, ``cx``, ``cy``, ``cd``: this chunk's scratch rows.
    """
    lx = P.width
    periodic = P.periodic_x > 0.5
    tip2 = cp.tip_radius * cp.tip_radius
    for i in range(lo, hi):
        for s in range(MAX_LINKS):
            sel[i, s] = -1
        if not linkable(i, ctype, x, lead, nlead, tip2, lx, periodic):
            continue
        m = disk(x[i, 0], x[i, 1], cp.link_max, i >> 1, x, P, bin_start, bin_elems, nbx, nby,
                 cj, cx, cy)
        nc = 0
        for q in range(m):  # keep the linkable ones, sorted by (distance, index)
            j = cj[q]
            if not linkable(j, ctype, x, lead, nlead, tip2, lx, periodic):
                continue
            dxj, dyj = cx[q], cy[q]  # read before the shift below may overwrite entry q
            d2 = dxj * dxj + dyj * dyj
            p = nc
            while p > 0 and (cd[p - 1] > d2 or (cd[p - 1] == d2 and cj[p - 1] > j)):
                cd[p] = cd[p - 1]
                cj[p] = cj[p - 1]
                cx[p] = cx[p - 1]
                cy[p] = cy[p - 1]
                p -= 1
            cd[p] = d2
            cj[p] = j
            cx[p] = dxj
            cy[p] = dyj
            nc += 1
        kept = 0
        for a in range(nc):
            ok = True
            for s in range(kept):  # hidden: 90 degrees or less from a kept one
                b = sel[i, s]
                if cx[b] * cx[a] + cy[b] * cy[a] >= 0.0:
                    ok = False
                    break
            if ok:
                sel[i, kept] = a  # an index into the candidates for now
                kept += 1
                if kept == MAX_LINKS:
                    break
        for s in range(kept):
            sel[i, s] = cj[sel[i, s]]


@njit(cache=True)
def mutual_range(lo, hi, sel, links):
    """links[i] = the k of sel[i] that also selected i (packed from slot 0); returns the count."""
    n = 0
    for i in range(lo, hi):
        m = 0
        for s in range(MAX_LINKS):
            k = sel[i, s]
            links[i, s] = -1
            if k < 0:
                continue
            back = False
            for s2 in range(MAX_LINKS):
                if sel[k, s2] == i:
                    back = True
            if back:
                links[i, m] = k
                m += 1
        n += m
    return n


def _link_pass(P, cp, n, x, ctype, bin_start, bin_elems, nbx, nby, lead, nlead, sel, links,
               cj, cx, cy, cd):
    """Rebuild every link; returns the number of links (chunks; prange in the parallel
    variant: each element writes only its own rows, chunk ch its own candidate scratch)."""
    ne = 2 * n
    nch = chunks(ne)
    for ch in prange(nch):
        select_range(ch * ne // nch, (ch + 1) * ne // nch, P, cp, x, ctype, bin_start, bin_elems,
                     nbx, nby, lead, nlead, sel, cj[ch], cx[ch], cy[ch], cd[ch])
    ends = 0
    for ch in prange(nch):
        ends += mutual_range(ch * ne // nch, (ch + 1) * ne // nch, sel, links)
    return ends // 2


@njit(cache=True, inline="always")
def cable_term(i, P, tab, st, cp, acc):
    """Late term: the cable force on element i, summed over its links (0 when it has none);
    a link longer than ``break_length`` gives no force and is counted (once per link)."""
    links = st.links
    if links[i, 0] < 0:
        return acc
    x = st.x
    lx = P.width
    periodic = P.periodic_x > 0.5
    f0, fe, R = cp.f_contr, cp.f_exp, cp.R
    form = int(cp.form)
    cap = cp.contraction_cap
    rb = cp.break_length
    nlong = 0
    fx = 0.0
    fy = 0.0
    for s in range(MAX_LINKS):
        k = links[i, s]
        if k < 0:
            break
        dx = min_image(x[k, 0] - x[i, 0], lx, periodic)
        dy = x[k, 1] - x[i, 1]
        r = max(math.sqrt(dx * dx + dy * dy), 1e-12)
        if r > rb:
            nlong += i < k
            continue
        f = cable_force(r, f0, fe, R, form, cap)
        fx -= f * dx / r
        fy -= f * dy / r
    return (acc[0] + fx, acc[1] + fy, acc[2] + nlong, 1)


class CableParams(NamedTuple):
    """The cable's parameters (params.CableParams; ``enabled`` also with the boundary rule off)."""
    enabled: float          # cable.enabled
    f_contr: float          # cable.f_contr
    f_exp: float            # cable.f_exp
    R: float                # cable.R
    form: float             # cable.form (FORM_CONTRACTION, FORM_PRINTED)
    link_max: float         # cable.link_max
    break_length: float     # cable.break_length
    tip_radius: float       # cable.tip_radius
    contraction_cap: float  # cell.contraction_cap (the cap of the force at cap R)


def parameters(cfg) -> CableParams:
    C = cfg.cable
    return CableParams(
        enabled=float(C.enabled), f_contr=C.f_contr, f_exp=C.f_exp, R=C.R,
        form=float(FORM_PRINTED if C.form == "printed" else FORM_CONTRACTION),
        link_max=C.link_max, break_length=C.break_length, tip_radius=C.tip_radius,
        contraction_cap=cfg.cell.contraction_cap)


#: the cable rule: the links stage (right after the boundary stage) and the late cable force
RULE = Rule("cable", parameters, late_terms=(cable_term,), stages={"links": _link_pass},
            params=CableParams)
