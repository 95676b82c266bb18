"""The surface-tension check of Alert et al.'s model.

SI section "Adding surface tension in Alert et al.'s model".

The paper's linear problem, reproduced as printed (Alert et al.'s own equations S44-S47 are not
re-derived here): in ``x < 0`` a compressible viscous layer with friction,
``eta (2 k^2 - q^2 - 1/lambda^2) v_x + i q k eta v_y = 0`` and
``i q k eta v_x + eta (k^2 - 2 q^2 - 1/lambda^2) v_y = 0``, whose decaying roots are
``k1 = sqrt(q^2 + 1/lambda^2)``, ``k2 = sqrt(q^2 + 1/(2 lambda^2))``, plus the polarity-driven mode
``k3 = q`` with the printed amplitude ``A3 = T0 q^3 lambda^4 dL / (h eta)``; every mode has
``B = i (2 k^2 - q^2 - 1/lambda^2) A / (q k)``. Front conditions at ``x = 0``:
``sigma_xx = 2 eta d_x v_x = -gamma q^2 dL`` and ``sigma_xy = eta (d_x v_y + i q v_x) = 0``.

The quantity of the paper's figure is the front velocity per unit displacement,
``V(q) = dv_x(0) / dL = (A1 + A2 + A3) / dL`` [1/s].
"""

from __future__ import annotations

import numpy as np

from .params import AlertParams, ParameterError

__all__ = ["alert_roots", "alert_A3", "alert_front_velocity", "alert_front_velocity_printed",
           "alert_upper_bound"]


def _check_q(q):
    qa = np.asarray(q, dtype=float)
    if not np.all(np.isfinite(qa)) or np.any(qa <= 0):
        raise ParameterError(f"q must be finite and > 0 [1/um], got {q!r}")
    return qa


def alert_roots(q, p: AlertParams):
    """``(k1, k2, k3) = (sqrt(q^2 + 1/lambda^2), sqrt(q^2 + 1/(2 lambda^2)), q)`` [1/um]."""
    q = _check_q(q)
    m = 1.0 / p.lam**2
    return np.sqrt(q * q + m), np.sqrt(q * q + m / 2), q


def alert_A3(q, p: AlertParams):
    """Printed amplitude of the polarity mode per unit dL, ``T0 q^3 lambda^4 / (h eta)`` [1/s]."""
    q = _check_q(q)
    return p.T0 * q**3 * p.lam**4 / (p.h * p.eta)


def alert_front_velocity_printed(q, p: AlertParams | None = None):
    """``(A1 + A2 + A3) / dL`` with A1, A2 exactly as printed [1/s].

    The printed formulas are algebraically right but cancel catastrophically once
    ``q lambda >> 1``; use :func:`alert_front_velocity` for numbers.
    """
    p = p or AlertParams()
    q = _check_q(q)
    lam, eta, T0, h, g = p.lam, p.eta, p.T0, p.h, p.gamma
    k1, k2, _ = alert_roots(q, p)
    A3 = alert_A3(q, p)
    num1 = -g * q**4 / eta + lam**4 * T0 * q**3 / (h * eta) * (
        -2 * q**3 + 2 * q**2 * k2 - k2 / lam**2
    )
    A1 = num1 / (2 * q**2 * k1 - 2 * q**2 * k2 - k2 / lam**2)
    A2 = (
        -lam**4 * T0 * q / (2 * h * eta) * (2 * q**2 - 1 / lam**2)
        - (1 + 1 / (2 * q**2 * lam**2)) * A1
    )
    return A1 + A2 + A3


def alert_front_velocity(q, p: AlertParams | None = None):
    """Front velocity per unit displacement of the paper's Alert check, stable form [1/s].

    The printed A1, A2 solved exactly, with every cancelling difference removed
    (``k_j - q = (k_j^2 - q^2) / (k_j + q)``), ``m = 1 / lambda^2``::

        V = -gamma q^2 (k1 + k2) / (2 eta (k1 k2 + m/2))
            + A3 m^2 / (2 (k1 k2 + m/2) (k1 + q) (k2 + q)),   A3 = T0 q^3 lambda^4 / (h eta)

    so ``V -> 0`` as ``q -> 0``, ``V ~ -gamma q / eta + T0 / (8 h eta q)`` for
    ``q lambda >> 1``, and ``V <= T0 lambda / (8 sqrt(2) h eta)`` for every q
    (:func:`alert_upper_bound`).
    """
    p = p or AlertParams()
    q = _check_q(q)
    m = 1.0 / p.lam**2
    k1, k2, _ = alert_roots(q, p)
    A3 = alert_A3(q, p)
    K = k1 * k2 + m / 2
    return (-p.gamma * q * q * (k1 + k2) / (2 * p.eta * K)
            + A3 * m * m / (2 * K * (k1 + q) * (k2 + q)))


def alert_upper_bound(p: AlertParams | None = None) -> float:
    """A q-independent upper bound of V(q): ``T0 lambda / (8 sqrt(2) h eta)`` [1/s].

    From ``k1 k2 >= q^2``, ``(k1 + q)(k2 + q) >= 4 q^2`` and
    ``max_q q / (q^2 + m/2) = lambda/sqrt(2)``; the surface-tension term is never positive.
    """
    p = p or AlertParams()
    return float(p.T0 * p.lam / (8 * np.sqrt(2) * p.h * p.eta))
