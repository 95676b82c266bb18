"""The intracellular force between a cell's two elements, and the partner's contact inhibition.

Force term (the first of the force pass): along the cell axis u = (x_p - x_i)/l, the force on
element i is -F(l) u with F = ``step.laws.intracellular_force`` (f_contr = the type's
f_contr + its graded increment times the cell's mean g; capped at l_cap, counted in ncap), and
the partner's unit vector u enters the contact-inhibition sum R (n = 1: the partner is always
counted).  l is the cell pass's (or the division's) |x_p - x_i|, no square root here.
Parameters: the step's (``StepParams``: R_contr, f_exp, l_cap) and the type tables.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..step.laws import intracellular_force_inv
from ..step.terms import Rule


@njit(cache=True, inline="always")
def intracellular_term(i, P, tab, st, own, sc, acc):
    fx, fy, mx, my, rx, ry, n, ncap = acc
    x = st.x
    c = i >> 1
    p = i ^ 1
    t = st.ctype[c]
    dx = x[p, 0] - x[i, 0]
    if P.periodic_x > 0.5:
        lx = P.width
        dx -= lx * np.rint(dx / lx)
    dy = x[p, 1] - x[i, 1]
    l = max(st.clen[c], 1e-12)
    inv_l = 1.0 / l
    ux = dx * inv_l
    uy = dy * inv_l
    gc = 0.5 * (st.g[i] + st.g[p])
    fin = intracellular_force_inv(l, inv_l, tab.f_contr[t] + tab.f_contr_ext[t] * gc, P.R_contr,
                                  P.f_exp, P.l_cap)
    return (fx + (-fin) * ux, fy + (-fin) * uy, mx, my, rx + ux, ry + uy, n + 1,
            ncap + (1 if l > P.l_cap else 0))


#: the intracellular rule
RULE = Rule("intracellular", force_terms=(intracellular_term,))
