"""The compressible variant (SI, "Remove incompressibility in our model").

No pressure and no continuity equation; the viscous stress is ``sigma = mu (grad u + grad u^T)``
(this is the stress the printed boundary conditions and mode equations use), so the force balance is
``mu (lap u + grad div u) + a(f) u - b |u|^2 u = 0``. The front conditions are
``sigma_xx = 2 mu d_x u_x = -gamma q^2 h``, ``sigma_xy = 0`` and ``d_t h = u_x``.

Modes ``exp(r xi + i q y)``: ``mu (r^2 - q^2)^2 = a0 (r^2 - 2 q^2)``, i.e.
``r^2 = q^2 + (c +- sqrt(c^2 - 4 c q^2)) / 2`` with ``c = a0 / mu`` (the printed root has ``a0``
where ``a0 / mu`` belongs). The paper's model has no curvature coupling (a1 = 0); it is
included here (same ``a = a0 + a1 f``, same f equation) as an extension.
"""

from __future__ import annotations

import numpy as np

from .dispersion import _validate, f_roots, solve_nonlinear_eigenvalue
from .params import FrontParams

__all__ = ["compressible_roots", "omega_compressible", "omega_compressible_printed",
           "omega_compressible_full", "a1_critical_longwave_compressible"]


def compressible_roots(q, p: FrontParams):
    """Decaying roots ``(r1, r2)`` (Re > 0) of ``mu (r^2 - q^2)^2 = a0 (r^2 - 2 q^2)`` [1/um]."""
    q = np.asarray(q, dtype=float)
    c = p.a0 / p.mu
    disc = np.sqrt(c * c - 4 * c * q * q + 0j)
    r1 = np.sqrt(q * q + (c + disc) / 2)
    r2 = np.sqrt(q * q + (c - disc) / 2)
    return r1, r2


def _omega_from_r3(q, a1, p: FrontParams, r3):
    q = np.asarray(q, dtype=float)
    mu, a0, c = p.mu, p.a0, p.a0 / p.mu
    r1, r2 = compressible_roots(q, p)
    # surface-tension part (printed form, correct): -gamma q^2 (r1 + r2) / (2 (mu r1 r2 + a0))
    w_gamma = -p.gamma * q * q * (r1 + r2) / (2.0 * (mu * r1 * r2 + a0))
    if np.all(np.asarray(a1) == 0):
        return w_gamma + 0.0 * r3
    # forced response to f = q^2 h exp(r3 xi)
    A3 = -a1 * p.v0 * q * q * (r3 * r3 - 2 * q * q) / (
        2.0 * (mu * (r3 * r3 - q * q) ** 2 - a0 * (r3 * r3 - 2 * q * q))
    )
    # tangential rows: sum_j c_j A_j = 0, c_j = (r_j^2 - c) for free modes,
    # and -q^4 / (r3^2 - 2 q^2) for the forced one (same formula for free modes by the dispersion)
    c1, c2 = r1 * r1 - c, r2 * r2 - c
    c3 = -(q**4) / (r3 * r3 - 2 * q * q)
    # normal row: 2 mu (r1 A1 + r2 A2 + r3 A3) = 0 (gamma part handled above)
    # A1 + A2 = A3 [(c2 - c1) r3 + c3 (r1 - r2)] / (c1 r2 - c2 r1)
    w_a1 = A3 * (1.0 + ((c2 - c1) * r3 + c3 * (r1 - r2)) / (c1 * r2 - c2 * r1))
    return w_gamma + w_a1


def omega_compressible(q, a1=0.0, p: FrontParams | None = None):
    """Growth rate of the compressible semi-infinite front, reduced problem [1/s] (complex array).

    With a1 = 0 it is the paper's ``omega = -gamma q^2 (r1 + r2) / (2 (mu r1 r2 + a0))`` (real and
    negative for every q > 0). With a1 != 0 the curvature term of the incompressible model is added.
    """
    p = p or FrontParams()
    _validate(q, a1)
    r3, _ = f_roots(q, p)
    return _omega_from_r3(q, a1, p, r3)


def omega_compressible_printed(q, p: FrontParams | None = None):
    """The printed compressible result with the printed roots (``a0`` in place of ``a0 / mu``)."""
    p = p or FrontParams()
    _validate(q, 0.0)
    q = np.asarray(q, dtype=float)
    a0, mu = p.a0, p.mu
    disc = np.sqrt(a0 * a0 - 4 * a0 * q * q + 0j)
    r1 = np.sqrt(((2 * q * q + a0) + disc) / 2)
    r2 = np.sqrt(((2 * q * q + a0) - disc) / 2)
    return -(r1 + r2) * p.gamma * q * q / (2 * (mu * r1 * r2 + a0))


def omega_compressible_full(q: float, a1: float, p: FrontParams | None = None) -> complex:
    """Compressible front with omega kept in the f root (nonlinear eigenvalue, secant) [1/s]."""
    p = p or FrontParams()
    _validate(q, a1)
    w0 = complex(omega_compressible(float(q), a1, p))
    qf = float(q)
    return solve_nonlinear_eigenvalue(
        lambda w: complex(_omega_from_r3(qf, a1, p, f_roots(qf, p, omega=complex(w))[0])),
        w0, atol=1e-14 * abs(complex(omega_compressible(float(q), 0.0, p))),
    )


def a1_critical_longwave_compressible(p: FrontParams | None = None) -> float:
    """Long-wave threshold of the compressible front with coupling [Pa s/um].

    ``a1c = gamma (r3(0) + sqrt(a0/mu)) / v0``.

    Identified from the closed form at small q (agrees to 1e-9 over parameter changes of
    gamma, mu, a0, b, D_f, alpha; see tests).
    """
    p = p or FrontParams()
    r30, _ = f_roots(np.array(0.0), p)
    return float(p.gamma * (r30 + np.sqrt(p.a0 / p.mu)) / p.v0)
