"""The walls: bottom, top (until the release) and the two sides (unless x is periodic).

Force term: ``step.laws.wall_force`` of the element's distance to each wall, pointing away
from it.  Parameters: the step's (``StepParams``: wall_stiffness, wall_range, y_top (< 0 after
the release), width, periodic_x).
"""

from __future__ import annotations

from numba import njit

from ..step.laws import wall_force
from ..step.terms import Rule


@njit(cache=True, inline="always")
def wall_term(i, P, tab, st, own, sc, acc):
    fx, fy, mx, my, rx, ry, n, ncap = acc
    xi = st.x[i, 0]
    yi = st.x[i, 1]
    k = P.wall_stiffness
    r = P.wall_range
    fy += wall_force(yi, k, r)
    if P.y_top > 0.0:
        fy -= wall_force(P.y_top - yi, k, r)
    if not P.periodic_x > 0.5:
        fx += wall_force(xi, k, r)
        fx -= wall_force(P.width - xi, k, r)
    return (fx, fy, mx, my, rx, ry, n, ncap)


#: the wall rule
RULE = Rule("walls", force_terms=(wall_term,))
