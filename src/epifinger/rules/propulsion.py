"""Contact-inhibited propulsion: m_i = -m0_i R_i / n_i.

Force term (after the forces that build the contact-inhibition sum R and count n: the
partner's and the neighbours' unit vectors toward element i's contacts): m0 is
m_front_motile, m_front_nonmotile (the front element of a motile / non-motile cell) or m_rear,
plus the type's extra propulsion (``Tables.m_max``: the leader's m_max).  Parameters: the
step's (``StepParams``) and the type tables.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..step.terms import Rule

# 1/n for the contact-inhibition count n (a small integer): a look-up instead of a division
INV_N = np.concatenate((np.zeros(1), 1.0 / np.arange(1, 129)))


@njit(cache=True, inline="always")
def propulsion_term(i, P, tab, st, own, sc, acc):
    fx, fy, mx, my, rx, ry, n, ncap = acc
    c = i >> 1
    if (i & 1) == st.front[c]:
        m0 = P.m_front_motile if st.motile[c] else P.m_front_nonmotile
    else:
        m0 = P.m_rear
    m0 += tab.m_max[st.ctype[c]]
    inv_n = INV_N
    mn = -m0 * inv_n[n] if n < len(inv_n) else -m0 / n
    return (fx, fy, mx + mn * rx, my + mn * ry, rx, ry, n, ncap)


#: the propulsion rule
RULE = Rule("propulsion", force_terms=(propulsion_term,))
