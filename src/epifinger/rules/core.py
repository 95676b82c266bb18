"""The hard core of a cell: its two elements kept at least about ``cell.l_core`` apart.

The SI says the intracellular force is "only repulsive at extremely short distances" and calls
that a hard core, but at Table S1's values its push apart, f_exp / l, is balanced by the
neighbours' repulsion at l = 0.006-0.02 l0 (docs/MODEL.md, "The hard core"): crowded cells
collapse.  This rule
is the core made explicit (``cell.core``):

- ``"none"`` (the SI's model): no term acts; the step is bitwise that without the rule;
- ``"linear"`` (the default): a cell shorter than its core length l_c adds a linear spring to
  its intracellular force, potential U(l) = k_core (l_c - l)^2 / 2 for l < l_c (0 beyond), so
  the force on element i is -k_core (l_c - l) u, with u the unit vector from i to its partner.

The core length (``cell.core_scale``): ``"fixed"``, l_c = ``cell.l_core`` for every cell; or
``"division"`` (the default, with l_core = 0.45 l0), l_c = l_core R_div / R_div^0, the cell's
division threshold (its type's plus the graded increment R_div_ext g, g the mean of its two
elements) over the regular cell's.  The SI gives the leader and the graded followers their
larger division thresholds to model their larger size; with ``"division"`` their core grows in
proportion (a graded follower's 1 + g times a regular cell's), so the graded pull toward the
leader cannot press them below it.  A leader has a core of its own where
``cell.l_core_leader`` > 0 (the default, 1.1 l0: with twice l_core, 0.9 l0, the pull pressed
the leader down to its core in two of five paper-scale seeds, under the 1 l0 the cell-size
invariant asks of the larger cell; docs/VALIDATION.md).

Force term (after the intracellular one): l is the cell pass's (or the division's)
|x_p - x_i| (``st.clen``), u as in the intracellular term.  Parameters: :class:`CoreParams`.
A linear core needs daughters born outside it (``cell.division_min_radius`` >= ``l_core``,
checked by the Config): one born inside would be thrown apart in one step.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from ..step.laws import core_force, core_length
from ..step.layout import LEADER, REGULAR
from ..step.terms import Rule


class CoreParams(NamedTuple):
    on: float      # 1.0 with cell.core = "linear", else 0.0
    l_core: float  # cell.l_core [l0]
    k_core: float  # cell.k_core [F0 / l0]
    scaled: float  # 1.0 with cell.core_scale = "division", else 0.0
    l_leader: float  # cell.l_core_leader [l0] (0: as the scale gives it)


def parameters(cfg) -> CoreParams:
    c = cfg.cell
    return CoreParams(on=1.0 if c.core == "linear" else 0.0, l_core=c.l_core, k_core=c.k_core,
                      scaled=1.0 if c.core_scale == "division" else 0.0,
                      l_leader=c.l_core_leader)


@njit(cache=True, inline="always")
def core_term(i, P, tab, st, own, sc, acc):
    if own.on < 0.5:
        return acc
    c = i >> 1
    l = st.clen[c]
    t = st.ctype[c]
    # the cell's division threshold, as the cell pass reads it
    r_div = tab.R_div[t] + P.R_div_ext * 0.5 * (st.g[2 * c] + st.g[2 * c + 1])
    l_c = core_length(own.l_core, own.scaled > 0.5, r_div, tab.R_div[REGULAR], t == LEADER,
                      own.l_leader)
    if l >= l_c:
        return acc
    fx, fy, mx, my, rx, ry, n, ncap = acc
    x = st.x
    p = i ^ 1
    dx = x[p, 0] - x[i, 0]
    if P.periodic_x > 0.5:
        lx = P.width
        dx -= lx * np.rint(dx / lx)
    dy = x[p, 1] - x[i, 1]
    inv_l = 1.0 / max(l, 1e-12)
    f = core_force(l, l_c, own.k_core)  # > 0: apart
    return (fx + (-f) * (dx * inv_l), fy + (-f) * (dy * inv_l), mx, my, rx, ry, n, ncap)


#: the hard-core rule
RULE = Rule("core", parameters, force_terms=(core_term,), params=CoreParams)
