"""Closed forms for the incompressible active-fluid front (paper, SI "Stability analysis").

Model (lab frame, low Reynolds number), see docs/CONTINUUM.md for the derivation::

    div u = 0,   mu lap u - grad p + a(f) u - b |u|^2 u = 0,   a(f) = a0 + a1 f,
    df/dt = D_f lap f - alpha f,   f = q^2 h at the front (f = -h_yy),

front at ``x = v0 t + h(y, t)``, ``v0 = sqrt(a0 / b)``. Normal modes ``exp(r xi + omega t + i q y)``
with ``xi = x - v0 t`` (the tissue is ``xi < 0``). The Stokes roots are ``r^2 = q^2 +- i q kappa``,
``kappa = sqrt(2 a0 / mu)``; the f roots solve ``D_f r^2 + v0 r - (D_f q^2 + alpha + omega) = 0``.

*Reduced* problem: the paper's quasi-static step, omega dropped in the f roots. *Full* problem:
omega kept, a nonlinear eigenvalue problem solved here by a secant iteration on the closed form.

All functions take ``q`` [1/um] and ``a1`` [Pa s/um] and return ``omega`` [1/s]. The semi-infinite
closed forms broadcast over numpy arrays.
"""

from __future__ import annotations

import numpy as np

from .params import FrontParams, ParameterError

__all__ = [
    "stokes_roots",
    "f_roots",
    "forced_amplitude",
    "omega_semi_infinite",
    "omega_semi_infinite_literal",
    "omega_semi_infinite_printed",
    "omega_semi_infinite_full",
    "omega_strip",
    "a1_critical_longwave",
    "solve_nonlinear_eigenvalue",
]

WALL_F = ("zero", "flux")


def stokes_roots(q, p: FrontParams):
    """Decaying Stokes roots ``r1 = sqrt(q^2 + i q kappa)``, ``r2 = conj(r1)`` (Re > 0) [1/um]."""
    q = np.asarray(q, dtype=float)
    r1 = np.sqrt(q * q + 1j * q * p.kappa)
    return r1, np.conj(r1)


def f_roots(q, p: FrontParams, omega=0.0):
    """Roots ``(r3+, r3-)`` of ``D_f r^2 + v0 r - (D_f q^2 + alpha + omega) = 0`` [1/um].

    ``r3+`` (Re > 0) decays into the tissue from the front; ``r3-`` (Re < 0) from the rear wall.
    With ``omega = 0`` (the paper's reduction) both are real.
    """
    q = np.asarray(q, dtype=float)
    disc = p.v0**2 + 4.0 * p.D_f * (p.D_f * q * q + p.alpha + omega)
    if np.iscomplexobj(omega) or np.any(np.asarray(disc) < 0):
        s = np.sqrt(disc + 0j)
    else:
        s = np.sqrt(disc)
    rp = (-p.v0 + s) / (2.0 * p.D_f)
    # -v0 - s has no cancellation; r3+ via the product of roots is better conditioned when s ~ v0
    rm = (-p.v0 - s) / (2.0 * p.D_f)
    rp = -(p.D_f * q * q + p.alpha + omega) / (p.D_f * rm)
    return rp, rm


def forced_amplitude(s, q, a1, p: FrontParams):
    """u_x amplitude of the Stokes response to one f mode ``exp(s xi)`` of unit amplitude.

    From the linearised x and y momentum balances with ``B = i s A / q`` (continuity)::

        A = a1 v0 / (mu (s^2 - q^2)^2 / q^2 + 2 a0).

    The paper's ``F_A`` is this times ``q^2`` (f = q^2 h at the front, per unit h).
    """
    q = np.asarray(q, dtype=float)
    return a1 * p.v0 / (p.mu * (s * s - q * q) ** 2 / (q * q) + 2.0 * p.a0)


def _omega_semi_from_r3(q, a1, p: FrontParams, r3):
    """Corrected closed form, written in real variables (exact algebra, see docs)."""
    q = np.asarray(q, dtype=float)
    k2 = p.kappa**2
    S = 2.0 * np.sqrt(0.5 * (q * np.sqrt(q * q + k2) + q * q))  # r1 + r2 = 2 Re r1
    rho = q * np.sqrt(q * q + k2)  # r1 r2 = |r1|^2
    FA = q * q * forced_amplitude(r3, q, a1, p)
    den = q * q * (4.0 * rho + k2)
    bracket = 1.0 - (S * r3 * (3 * q * q - r3 * r3) - (q * q + r3 * r3) * (q * q - rho)) / den
    return -p.gamma * q * q * S / (p.mu * (4.0 * rho + k2)) + FA * bracket


def _validate(q, a1):
    qa = np.asarray(q, dtype=float)
    if not np.all(np.isfinite(qa)) or np.any(qa <= 0):
        raise ParameterError(f"q must be finite and > 0 [1/um], got {q!r}")
    aa = np.asarray(a1, dtype=float)
    if not np.all(np.isfinite(aa)):
        raise ParameterError(f"a1 must be a finite real number (any sign), got {a1!r}")


def omega_semi_infinite(q, a1, p: FrontParams | None = None):
    """Growth rate of the semi-infinite front, paper's reduction (omega dropped in r3) [1/s].

    Corrected closed form (docs/CONTINUUM.md, eq. C1)::

        omega = -gamma q^2 S / (mu (4 rho + kappa^2))
                + F_A [1 - (S r3 (3 q^2 - r3^2) - (q^2 + r3^2)(q^2 - rho))
                           / (q^2 (4 rho + kappa^2))]

    with ``S = r1 + r2``, ``rho = r1 r2 = q sqrt(q^2 + kappa^2)``, ``F_A = q^2 A(r3)``. Real.
    """
    p = p or FrontParams()
    _validate(q, a1)
    r3, _ = f_roots(q, p)
    return np.real(_omega_semi_from_r3(q, a1, p, r3))


def omega_semi_infinite_literal(q, a1, p: FrontParams | None = None):
    """The printed eq. (S4) term by term, with its sign erratum corrected (complex arithmetic)."""
    return _printed(q, a1, p or FrontParams(), corrected=True)


def omega_semi_infinite_printed(q, a1, p: FrontParams | None = None):
    """The paper's eq. (S4) exactly as printed (contains a sign erratum; kept for comparison)."""
    return _printed(q, a1, p or FrontParams(), corrected=False)


def _printed(q, a1, p: FrontParams, corrected: bool):
    _validate(q, a1)
    q = np.asarray(q, dtype=float)
    mu, b, a0, v0 = p.mu, p.b, p.a0, p.v0
    r1 = np.sqrt(q * q + np.sqrt(-2 * q * q * a0 / mu + 0j))
    r2 = np.sqrt(q * q - np.sqrt(-2 * q * q * a0 / mu + 0j))
    r3 = (-v0 + np.sqrt(v0**2 + 4 * p.D_f * (p.D_f * q * q + p.alpha))) / (2 * p.D_f)
    FA = -a1 * v0 * q * q / (
        (1 - r3**2 / q**2) * (mu * (r3**2 - q * q) + a0 - b * v0**2) - 2 * b * v0**2
    )
    T1 = (q * q / mu) * (r2**2 - r1**2) * (
        p.gamma * q * q + mu * r3 / q**2 * (3 * q * q - r3**2) * FA
    )
    T2 = (q * q + r3**2) * FA * (3 * q * q * (r2 - r1) - (r2**3 - r1**3))
    den = (r1 - r2) * (
        3 * q**4 - q * q * r1**2 - 4 * q * q * r1 * r2 - q * q * r2**2 - r1**2 * r2**2
    )
    sign = -1.0 if corrected else 1.0
    return FA - (T1 + sign * T2) / den


def solve_nonlinear_eigenvalue(fun, omega0, *, rtol=1e-13, atol=0.0, maxiter=60):
    """Solve ``omega = fun(omega)`` (complex) by the secant method started at ``omega0``.

    Used for the full problem, where omega enters the f decay rate. Raises RuntimeError if it
    does not converge. ``atol`` [1/s] matters near a threshold, where omega ~ 0.
    """
    w0 = complex(omega0)
    g0 = w0 - fun(w0)
    w1 = w0 + 1e-6 * max(abs(w0), 1e-9)
    g1 = w1 - fun(w1)
    for _ in range(maxiter):
        if g1 == g0:
            return w1
        w2 = w1 - g1 * (w1 - w0) / (g1 - g0)
        if abs(w2 - w1) <= rtol * abs(w2) + atol + 1e-300:
            return w2
        w0, g0, w1 = w1, g1, w2
        g1 = w1 - fun(w1)
    raise RuntimeError(f"nonlinear eigenvalue did not converge from omega0={omega0!r}")


def omega_semi_infinite_full(q, a1, p: FrontParams | None = None) -> complex:
    """Semi-infinite front with omega kept in the f decay rate (the full problem) [1/s].

    Solves ``omega = Omega(q, a1, r3(omega))`` where ``Omega`` is the closed form with a general
    (complex) ``r3``; started from the reduced value. Scalar ``q``, ``a1``.
    """
    p = p or FrontParams()
    _validate(q, a1)
    q = float(q)
    w_red = complex(omega_semi_infinite(q, a1, p))

    def fun(w):
        r3, _ = f_roots(q, p, omega=complex(w))
        return complex(_omega_semi_from_r3(q, a1, p, r3))

    atol = 1e-14 * abs(float(omega_semi_infinite(q, 0.0, p)))
    return solve_nonlinear_eigenvalue(fun, w_red, atol=atol)


def _strip_front_velocity(q: float, a1: float, p: FrontParams, wall_f: str, w_r3) -> complex:
    """u_x(0) per unit h for the strip, with the f roots evaluated at ``omega = w_r3``.

    Analytic normal modes: Stokes ``exp(+-r_j ...)`` (j = 1, 2), f modes ``r3+-``; each mode is
    normalised to 1 at the end it decays away from, so the 6x6 solve stays well conditioned.
    """
    L = p.L
    r1, r2 = stokes_roots(q, p)
    r1, r2 = complex(r1), complex(r2)
    rp, rm = f_roots(q, p, omega=w_r3)
    rp, rm = complex(rp), complex(rm)
    # f(xi) = Fp e^{rp xi} + Fm e^{rm (xi + L)}
    ep, em = np.exp(-rp * L), np.exp(rm * L)
    if wall_f == "zero":
        M = np.array([[1.0, em], [ep, 1.0]], dtype=complex)
    elif wall_f == "flux":
        M = np.array([[1.0, em], [rp * ep, rm]], dtype=complex)
    else:
        raise ParameterError(f"wall_f must be one of {WALL_F}, got {wall_f!r}")
    Fp, Fm = np.linalg.solve(M, np.array([q * q, 0.0], dtype=complex))
    # forced Stokes response of each f mode
    sA = [
        (rp, forced_amplitude(rp, q, a1, p) * Fp, 0.0),
        (rm, forced_amplitude(rm, q, a1, p) * Fm, -L),
    ]
    # homogeneous modes: exponent, origin (value 1 at xi = origin)
    modes = [(r1, 0.0), (r2, 0.0), (-r1, -L), (-r2, -L)]

    def rows(s, A, origin):
        e0 = np.exp(s * (0.0 - origin))  # value at the front
        eL = np.exp(s * (-L - origin))  # value at the wall
        tang = 1j * (s * s + q * q) / q * e0  # d_x u_y + d_y u_x
        norm = p.mu * s * (3 * q * q - s * s) / (q * q) * e0  # 2 mu d_x u_x - p
        ux_w = eL
        uy_w = 1j * s / q * eL
        return np.array([tang, norm, ux_w, uy_w]) * A, e0 * A

    K = np.zeros((4, 4), dtype=complex)
    ux0 = np.zeros(4, dtype=complex)
    for j, (s, origin) in enumerate(modes):
        K[:, j], ux0[j] = rows(s, 1.0, origin)
    rhs = np.array([0.0, -p.gamma * q * q, 0.0, 0.0], dtype=complex)  # h = 1
    ux_forced = 0.0
    for s, A, origin in sA:
        rr, u0 = rows(s, A, origin)
        rhs -= rr
        ux_forced += u0
    c = np.linalg.solve(K, rhs)
    return complex(ux0 @ c + ux_forced)


def omega_strip(q: float, a1: float, p: FrontParams | None = None, wall_f: str = "zero",
                full: bool = False) -> complex:
    """Growth rate for the strip ``-L < xi < 0`` with a no-slip rear wall moving at v0 [1/s].

    ``wall_f``: ``"zero"`` (f = 0 at the wall) or ``"flux"`` (df/dx = 0 at the wall).
    ``full=False`` is the paper's reduction; ``full=True`` keeps omega in the f roots.
    Analytic normal modes (6x6 solve per q); scalar ``q``, ``a1``.
    """
    p = p or FrontParams()
    _validate(q, a1)
    if wall_f not in WALL_F:
        raise ParameterError(f"wall_f must be one of {WALL_F}, got {wall_f!r}")
    w_red = _strip_front_velocity(float(q), float(a1), p, wall_f, 0.0)
    if not full:
        return w_red
    atol = 1e-14 * abs(_strip_front_velocity(float(q), 0.0, p, wall_f, 0.0))
    return solve_nonlinear_eigenvalue(
        lambda w: _strip_front_velocity(float(q), float(a1), p, wall_f, w), w_red, atol=atol
    )


def a1_critical_longwave(p: FrontParams | None = None) -> float:
    """Long-wave threshold of the semi-infinite front, ``a1c(q -> 0) = gamma r3(0) / v0`` [Pa s/um].

    ``r3(0) = (-v0 + sqrt(v0^2 + 4 D_f alpha)) / (2 D_f)``. It is the infimum of ``a1c(q)``
    (``a1c`` increases with q for the paper's parameters, checked by the threshold routine).
    """
    p = p or FrontParams()
    r30, _ = f_roots(np.array(0.0), p)
    return float(p.gamma * r30 / p.v0)
