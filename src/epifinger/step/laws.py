"""The force laws of the model, one function each (paper SI, "Dynamics in our model").

Scalar functions of a distance, inlined into the passes that call them (the rules' terms in
``rules/``: each law is written here once, and a pass that evaluates a law calls its function);
the energies are for the tests (F = -dU/dr) and the analysis.
"""

from __future__ import annotations

import math

from numba import njit

from .layout import FORM_PRINTED

# 3^(3/2) / 2: A = f_adh * 3^(3/2) / (2 (R_cc - R_rep)) puts the force minimum at exactly -f_adh.
KA = 3.0 ** 1.5 / 2.0



@njit(cache=True, inline="always")
def pair_force_scaled(d, irc, ka, kw, f_adh):
    """:func:`pair_force` as the force pass calls it, with its divisions hoisted: d = R_cc - r,
    irc = 1 / R_cc, ka = KA / (1 - rrep_f), kw = 1 / (1 - rrep_f)^2 (so w = (1 - rrep_f) R_cc,
    A = f_adh ka irc, (B - r)^2 / w^2 = d^2 irc^2 kw); the caller keeps only pairs with r < R_cc.
    """
    return f_adh * ka * irc * d * (d * d * irc * irc * kw - 1.0)


@njit(cache=True, inline="always")
def pair_force(r, rcc, rrep_f, f_adh):
    """Intercellular force magnitude along the unit vector from j to i (positive: repulsive).

    F(r) = -A (B - r) + C (B - r)^3 for r < B, else 0, with B = R_cc,
    A = f_adh 3^(3/2) / (2 (R_cc - R_rep)), C = A / (R_cc - R_rep)^2, R_rep = rrep_f R_cc
    (paper SI, "Dynamics in our model").  Zero at R_rep and R_cc; minimum -f_adh at
    R_cc - (R_cc - R_rep)/sqrt(3).  Evaluated by :func:`pair_force_scaled`.
    """
    if r >= rcc:
        return 0.0
    q = 1.0 - rrep_f
    return pair_force_scaled(rcc - r, 1.0 / rcc, KA / q, 1.0 / (q * q), f_adh)


@njit(cache=True, inline="always")
def pair_energy(r, rcc, rrep_f, f_adh):
    """The potential U(r) with F = -dU/dr, U(R_cc) = 0 (for tests and analysis)."""
    if r >= rcc:
        return 0.0
    w = (1.0 - rrep_f) * rcc
    d = rcc - r
    a = f_adh * KA / w
    return -a * d * d / 2.0 + a * d ** 4 / (4.0 * w * w)


@njit(cache=True, inline="always")
def intracellular_force_inv(l, inv_l, f_contr, r_contr, f_exp, l_cap):
    """:func:`intracellular_force` as the force pass calls it, with 1 / l given (one division
    fewer below the cap: f_exp / l as f_exp inv_l)."""
    if l > l_cap:
        return -f_contr * l_cap / (r_contr - l_cap) + f_exp / l_cap
    return -f_contr * l / (r_contr - l) + f_exp * inv_l


@njit(cache=True, inline="always")
def intracellular_force(l, f_contr, r_contr, f_exp, l_cap):
    """Intracellular force on the front element along r_hat = (x_f - x_r)/l (negative: contractile).

    F(l) = -f_contr l / (R_contr - l) + f_exp / l (paper SI), evaluated at min(l, l_cap) so that
    it stays finite; the engine stops a run whose cell reaches R_contr.  Evaluated by
    :func:`intracellular_force_inv`.
    """
    le = min(l, l_cap)
    return intracellular_force_inv(le, 1.0 / le, f_contr, r_contr, f_exp, l_cap)


@njit(cache=True, inline="always")
def intracellular_energy(l, f_contr, r_contr, f_exp):
    """U(l) with F = -dU/dl for l < R_contr (uncapped)."""
    return -f_contr * (r_contr * math.log(r_contr - l) + l) - f_exp * math.log(l)


@njit(cache=True, inline="always")
def core_force(l, l_core, k_core):
    """The hard core's push apart (> 0) on a cell of length l: k_core (l_core - l) below l_core."""
    return k_core * (l_core - l) if l < l_core else 0.0


@njit(cache=True, inline="always")
def core_length(l_core, scaled, r_div, r_div0, leader=False, l_leader=0.0):
    """A cell's core length: ``l_core``, or with ``scaled`` (cell.core_scale = "division")
    ``l_core r_div / r_div0``, its division threshold r_div (type value plus the graded
    increment) over the regular cell's r_div0: a leader (1.8 / 0.9) has twice the core.  A
    ``leader`` has ``l_leader`` instead where that is > 0 (cell.l_core_leader)."""
    if leader and l_leader > 0.0:
        return l_leader
    return l_core * (r_div / r_div0) if scaled else l_core


@njit(cache=True, inline="always")
def core_energy(l, l_core, k_core):
    """U(l) = k_core (l_core - l)^2 / 2 below l_core, 0 beyond: core_force = -dU/dl."""
    return 0.5 * k_core * (l_core - l) ** 2 if l < l_core else 0.0


@njit(cache=True, inline="always")
def wall_force(d, k, rng):
    """Soft wall: F = k (range - d) at distance d < range from a wall, pointing away from it."""
    return k * (rng - d) if d < rng else 0.0


@njit(cache=True, inline="always")
def cable_force(r, f_contr, f_exp, R, form, cap):
    """Cable force magnitude along a link of length r (negative: contractile): the
    ``contraction`` form -f_contr r/(R - r) + f_exp/r or the ``printed`` form
    -f_contr/(R - r) + f_exp/r, evaluated at min(r, cap R)."""
    re = min(r, cap * R)
    if form == FORM_PRINTED:
        return -f_contr / (R - re) + f_exp / re
    return -f_contr * re / (R - re) + f_exp / re


@njit(cache=True, inline="always")
def rcc_of_length(l, f, rmin, rmax):
    """R_cc = clamp(f l, R_cc_min, R_cc_max) of a cell of length l."""
    return min(max(f * l, rmin), rmax)
