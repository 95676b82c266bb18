"""The force pass and the late pass: the rules' terms summed into one force per element, and
the one integrator of it.

Force pass, element i: ``acc = TERMS(i, ...)`` runs every registered force term in order
(``step/terms.py``; by default the intracellular force, the hard core, adhesion, the walls,
contact-inhibited propulsion and the graded pull: ``rules/``), each adding its part into the
force F, the propulsion m, the contact-inhibition sum R and count n; then :func:`integrate`:
m_i kept, v_i = (F_i + m_i) / xi_i, T_i = F_i (= xi_i v_i - m_i, the traction).

Late pass (after the phenotype stages of the step): every late term (the cable force) adds
dF into T and dF / xi into v, with the same friction (:func:`inverse_friction`).  The two
passes keep the sums of the step before this design bit for bit: F is summed in term order
from -0.0 (``-0.0 + x`` is x), and the late force is added to v as dF / xi, not folded into
F + m (the cable acts with the g and the links the phenotype stages left in the same step).

The templates ``_force_range`` / ``_force_pass`` / ``_late_range`` / ``_late_pass`` are
compiled by ``order.Kernels`` with the composed terms bound (``TERMS``, ``LATE``).
"""

from __future__ import annotations

from numba import njit, prange

from .layout import chunks
from .terms import ACC0, LATE0


@njit(cache=True, inline="always")
def inverse_friction(tab, P, t, g):
    """1 / xi of an element of type t with graded g: xi = the type's xi + xi_ext g (the only
    place the friction is inverted)."""
    return tab.inv_xi[t] if g == 0.0 else 1.0 / (tab.xi[t] + P.xi_ext * g)


@njit(cache=True, inline="always")
def integrate(i, P, tab, st, acc):
    """Element i's propulsion, velocity and traction from the summed terms."""
    fx, fy, mx, my = acc[0], acc[1], acc[2], acc[3]
    inv_xi = inverse_friction(tab, P, st.ctype[i >> 1], st.g[i])
    st.m[i, 0] = mx
    st.m[i, 1] = my
    st.v[i, 0] = (fx + mx) * inv_xi
    st.v[i, 1] = (fy + my) * inv_xi
    st.T[i, 0] = fx
    st.T[i, 1] = fy


@njit(cache=True, inline="always")
def integrate_late(i, P, tab, st, fx, fy):
    """A late force added to element i's traction and velocity."""
    inv_xi = inverse_friction(tab, P, st.ctype[i >> 1], st.g[i])
    st.T[i, 0] += fx
    st.T[i, 1] += fy
    st.v[i, 0] += fx * inv_xi
    st.v[i, 1] += fy * inv_xi


def _force_range(lo, hi, P, tab, R, st, scr, hit_j, hit_d):
    """Every force term and the integration of elements lo..hi-1; returns the number whose
    intracellular force was capped.  ``hit_j``, ``hit_d``: this chunk's scratch rows; the
    terms' ``sc`` also carries the half list's pair sums (``pacc`` flat:
    ``rules.adhesion.pair_term_half``)."""
    sc = (hit_j, hit_d.reshape(-1), st.x.reshape(-1), scr.pacc.reshape(-1))
    ncap = 0
    for i in range(lo, hi):
        acc = TERMS(i, P, tab, st, R, sc, ACC0)  # noqa: F821 (bound by order.Kernels)
        ncap += acc[7]
        integrate(i, P, tab, st, acc)
    return ncap


def _force_pass(P, tab, R, st, scr, n_el):
    """The force pass over all elements, in chunks (``prange`` in the parallel variant).

    The chunks call the serial range kernel: numba compiles a plain loop better than a
    ``prange`` body (the parallel variant at one thread was 30 % slower than the serial one).
    Chunk ``ch`` uses the scratch rows ``hit_j[ch]``, ``hit_d[ch]`` (at least ``MAX_CHUNKS``
    rows as wide as the neighbour list).  Returns the number of elements whose intracellular
    force was capped.
    """
    nch = chunks(n_el)
    ncap = 0
    hit_j = scr.hit_j
    hit_d = scr.hit_d
    for ch in prange(nch):
        ncap += force_range(ch * n_el // nch, (ch + 1) * n_el // nch, P, tab, R,  # noqa: F821
                            st, scr, hit_j[ch], hit_d[ch])
    return ncap


def _force_pass_half(P, tab, R, st, scr, n_el):
    """The force pass over the half list (``engine.pair_list = "half"``).

    First the ``pairs`` stage: the even chunks (in parallel), then the odd ones, each pair
    once, scattered into both elements' sums (``pacc``); chunk ``ch`` writes only elements
    below the start of chunk ``ch + 2``, so the chunks running together never write the same
    element; the pairs that reach further are added after, serially, in chunk order.  Then
    :func:`_force_pass`'s loop (the adhesion term reads the sums).  The chunks are fixed, so
    every sum has one order whatever the thread count.  Returns minus the spilled pairs of the
    fullest chunk when they overflowed ``pover`` (nothing else written: the engine enlarges it
    and the step runs again), else the capped count.
    """
    nch = chunks(n_el)
    hit_j = scr.hit_j
    hit_d = scr.hit_d
    pcount = scr.pcount
    for par in range(2):
        for q in prange((nch - par + 1) // 2):
            ch = 2 * q + par
            pcount[ch] = pair_range(ch * n_el // nch, (ch + 1) * n_el // nch,  # noqa: F821
                                    min(n_el, (ch + 2) * n_el // nch), P, tab, st, scr, ch,
                                    hit_j[ch], hit_d[ch])
    most = 0
    for ch in range(nch):
        most = max(most, pcount[ch])
    pacc = scr.pacc
    if most > scr.pover.shape[1]:
        pacc[:n_el] = 0.0
        return -most
    for ch in range(nch):
        over = scr.pover[ch]
        for r in range(pcount[ch]):
            j = int(over[r, 0])
            pacc[j, 0] -= over[r, 1]
            pacc[j, 1] -= over[r, 2]
            pacc[j, 2] += over[r, 3]
            pacc[j, 3] += over[r, 4]
            pacc[j, 4] += 1.0
    ncap = 0
    for ch in prange(nch):
        ncap += force_range(ch * n_el // nch, (ch + 1) * n_el // nch, P, tab, R,  # noqa: F821
                            st, scr, hit_j[ch], hit_d[ch])
    return ncap


def _late_range(lo, hi, P, tab, R, st):
    """Every late term of elements lo..hi-1; returns the sum of their counts."""
    count = 0
    for i in range(lo, hi):
        acc = LATE(i, P, tab, st, R, LATE0)  # noqa: F821 (bound by order.Kernels)
        count += acc[2]
        if acc[3]:
            integrate_late(i, P, tab, st, acc[0], acc[1])
    return count


def _late_pass(P, tab, R, st, n_el):
    """The late pass over all elements (gathered: thread-independent)."""
    nch = chunks(n_el)
    count = 0
    for ch in prange(nch):
        count += late_range(ch * n_el // nch, (ch + 1) * n_el // nch, P, tab, R,  # noqa: F821
                            st)
    return count
