"""One entry point for every variant, and the derived quantities (threshold, q*, band).

``geometry``: ``"semi-infinite"`` or ``"strip"`` (rear wall at ``xi = -L``, no slip);
``wall_f``: ``"zero"`` (f = 0 at the wall) or ``"flux"`` (df/dx = 0); ``compressible``: the SI
variant, which as printed has no f field (a1 does not enter; ``couple_f=True`` keeps the
curvature coupling, an extension that destabilises above a1 = 140.8 Pa s/um, docs/CONTINUUM.md
§5); ``full``: keep omega in the decay rate of f (nonlinear eigenvalue) instead of the paper's
reduction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from . import compressible as _comp
from . import dispersion as _disp
from . import numerics as _num
from .params import FrontParams, ParameterError, check_a1, check_wavenumber

__all__ = ["GEOMETRIES", "omega", "a1_critical", "threshold", "most_unstable", "Threshold",
           "MostUnstable"]

GEOMETRIES = ("semi-infinite", "strip")


def _check_variant(geometry: str, wall_f: str) -> None:
    if geometry not in GEOMETRIES:
        raise ParameterError(f"geometry must be one of {GEOMETRIES}, got {geometry!r}")
    if wall_f not in _disp.WALL_F:
        raise ParameterError(f"wall_f must be one of {_disp.WALL_F}, got {wall_f!r}")


def omega(q: float, a1: float, params: FrontParams | None = None, *,
          geometry: str = "semi-infinite", wall_f: str = "zero", compressible: bool = False,
          full: bool = False, couple_f: bool = False) -> complex:
    """Growth rate ``omega`` [1/s] of a front mode of wavenumber ``q`` [1/um] at coupling ``a1``.

    Closed forms where they exist (semi-infinite, incompressible or compressible; analytic normal
    modes for the incompressible strip); the compressible strip uses the boundary-condition
    determinant of :mod:`.numerics`. Raises :class:`ParameterError` on bad input.
    """
    p = params or FrontParams()
    q = check_wavenumber(q)
    a1 = check_a1(a1)
    _check_variant(geometry, wall_f)
    if compressible and not couple_f:
        a1 = 0.0  # the SI's compressible model: no curvature-driven propulsion at the front
    if geometry == "semi-infinite":
        if compressible:
            if full:
                return _comp.omega_compressible_full(q, a1, p)
            return complex(_comp.omega_compressible(q, a1, p))
        if full:
            return _disp.omega_semi_infinite_full(q, a1, p)
        return complex(_disp.omega_semi_infinite(q, a1, p))
    if compressible:
        return _num.omega_det(q, a1, p, geometry="strip", wall_f=wall_f, compressible=True,
                              full=full)
    return _disp.omega_strip(q, a1, p, wall_f=wall_f, full=full)


def a1_critical(q: float, params: FrontParams | None = None, *, geometry: str = "semi-infinite",
                wall_f: str = "zero", compressible: bool = False, couple_f: bool = False) -> float:
    """Critical coupling ``a1c(q)`` [Pa s/um] at which ``Re omega(q)`` changes sign.

    In the reduced problem the f field does not depend on the flow, so omega is affine in a1:
    ``a1c = -omega(q, 0) / (omega(q, 1) - omega(q, 0))``. At a real crossing omega = 0, so the
    full problem has the same threshold. ``inf`` where a1 does not destabilise.
    """
    kw = dict(geometry=geometry, wall_f=wall_f, compressible=compressible, couple_f=couple_f)
    w0 = omega(q, 0.0, params, **kw).real
    w1 = omega(q, 1.0, params, **kw).real - w0
    if w1 <= 0:
        return float("inf")
    return float(-w0 / w1)


@dataclass(frozen=True)
class Threshold:
    """Onset of the instability: the smallest a1 with an unstable mode, and where in q it appears.

    ``q_limit = 0.0`` means the infimum is the long-wave limit ``q -> 0``.
    """

    a1_critical: float
    q_limit: float


#: a grid minimum of a1c(q) within this relative distance of a1c at the smallest q, or at a q
#: below LONGWAVE_QL / (the longest length of the model), is the long-wave limit (threshold)
LONGWAVE_RTOL = 1e-6
LONGWAVE_QL = 1e-3


def _longest_length(p: FrontParams, geometry: str) -> float:
    """The longest length of the front model [um]: L (strip), 1/kappa, sqrt(D_f/alpha)."""
    lengths = [1.0 / p.kappa]
    if geometry == "strip":
        lengths.append(p.L)
    lengths.append(math.sqrt(p.D_f / p.alpha) if p.alpha > 0 else math.inf)
    return max(lengths)


def threshold(params: FrontParams | None = None, *, geometry: str = "semi-infinite",
              wall_f: str = "zero", compressible: bool = False, couple_f: bool = False,
              qmin: float = 1e-6, qmax: float = 10.0, n: int = 121) -> Threshold:
    """``inf_q a1c(q)`` and the q where it is reached.

    Semi-infinite incompressible front: ``a1c`` increases with q (checked on the grid) and the
    infimum is the analytic long-wave limit ``gamma r3(0) / v0``. Otherwise ``a1c`` is minimised on
    a log grid ``[qmin, qmax]`` [1/um]; a minimum at the smallest q is extrapolated to ``q -> 0``
    (Richardson, error linear in q) and reported with ``q_limit = 0``.  So is a minimum where
    ``a1c`` is flat down to the smallest q: within a relative ``LONGWAVE_RTOL`` of the value
    there, or at a q below ``LONGWAVE_QL`` over the model's longest length (the strip's L, the
    hydrodynamic 1/kappa, the signal's sqrt(D_f/alpha)), where a1c(q) - a1c(0) ~ (q l)^2 lies
    under the round-off of the solve.  A grid point a hair lower there is noise, not a finite
    wavelength (without this the strip of ``L = 50`` reported q = 1.4e-6 1/um, a wavelength of
    4.5 m).
    """
    p = params or FrontParams()
    _check_variant(geometry, wall_f)
    kw = dict(geometry=geometry, wall_f=wall_f, compressible=compressible, couple_f=couple_f)
    qs = np.logspace(np.log10(qmin), np.log10(qmax), n)
    a = np.array([a1_critical(q, p, **kw) for q in qs])
    if not np.isfinite(a).any():
        return Threshold(float("inf"), float("nan"))  # a1 never destabilises
    i = int(np.argmin(a))
    if i > 0 and (qs[i] * _longest_length(p, geometry) < LONGWAVE_QL
                  or (np.isfinite(a[0]) and a[0] - a[i] <= LONGWAVE_RTOL * abs(a[i]))):
        i = 0  # flat down to the smallest q within round-off: the long-wave limit
    if geometry == "semi-infinite" and i == 0:
        if compressible:
            return Threshold(_comp.a1_critical_longwave_compressible(p), 0.0)
        return Threshold(_disp.a1_critical_longwave(p), 0.0)
    if i == 0:
        # below ~1e-7 1/um the strip's 6x6 solve loses digits; the error of a1c is linear in q
        q1 = max(qmin, 1e-6)
        a_1, a_2 = a1_critical(q1, p, **kw), a1_critical(q1 / 2, p, **kw)
        return Threshold(float(2 * a_2 - a_1), 0.0)
    if i == n - 1:
        return Threshold(float(a[i]), float(qs[i]))
    res = minimize_scalar(lambda lq: a1_critical(10.0**lq, p, **kw),
                          bounds=(np.log10(qs[i - 1]), np.log10(qs[i + 1])), method="bounded",
                          options={"xatol": 1e-10})
    return Threshold(float(res.fun), float(10.0**res.x))


@dataclass(frozen=True)
class MostUnstable:
    """Most unstable wavenumber ``q_star`` [1/um], its growth rate ``omega_star`` [1/s] and the
    unstable band ``(qmin, qmax)`` [1/um] (``qmin = 0`` for a long-wave band). All ``None`` when no
    mode grows."""

    q_star: float | None
    omega_star: float | None
    band: tuple[float, float] | None


def most_unstable(a1: float, params: FrontParams | None = None, *,
                  geometry: str = "semi-infinite", wall_f: str = "zero",
                  compressible: bool = False, full: bool = False, couple_f: bool = False,
                  qmin: float = 1e-5, qmax: float = 10.0, n: int = 241) -> MostUnstable:
    """Maximum of ``Re omega(q)`` over ``q`` in ``[qmin, qmax]``, and the band where it is > 0."""
    p = params or FrontParams()
    a1 = check_a1(a1)
    kw = dict(geometry=geometry, wall_f=wall_f, compressible=compressible, full=full,
              couple_f=couple_f)

    def g(q):
        return omega(q, a1, p, **kw).real

    qs = np.logspace(np.log10(qmin), np.log10(qmax), n)
    if geometry == "semi-infinite" and not compressible and not full:
        w = np.asarray(_disp.omega_semi_infinite(qs, a1, p))
    else:
        w = np.array([g(q) for q in qs])
    if not np.any(w > 0):
        return MostUnstable(None, None, None)
    i = int(np.argmax(w))
    lo, hi = max(i - 1, 0), min(i + 1, n - 1)
    res = minimize_scalar(lambda lq: -g(10.0**lq), bounds=(np.log10(qs[lo]), np.log10(qs[hi])),
                          method="bounded", options={"xatol": 1e-10})
    q_star, w_star = float(10.0**res.x), float(-res.fun)
    if w[i] > w_star:
        q_star, w_star = float(qs[i]), float(w[i])
    # band edges around the maximum
    j = i
    while j > 0 and w[j - 1] > 0:
        j -= 1
    b_lo = 0.0 if j == 0 else float(brentq(g, qs[j - 1], qs[j], xtol=1e-14, rtol=1e-12))
    k = i
    while k < n - 1 and w[k + 1] > 0:
        k += 1
    b_hi = float(qs[k]) if k == n - 1 else float(brentq(g, qs[k], qs[k + 1], xtol=1e-14,
                                                       rtol=1e-12))
    return MostUnstable(q_star, w_star, (b_lo, b_hi))
