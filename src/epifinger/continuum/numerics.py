"""Independent numerical solutions of the same linearised front problems.

Nothing here uses the hand-derived roots, mode shapes or closed forms of :mod:`.dispersion`,
:mod:`.compressible` or :mod:`.alert`. Two methods:

1. **Boundary-condition determinant** (:func:`omega_det`): the linearised ODEs in ``xi`` are written
   as a first-order system ``Y' = M(q, omega) Y``; its eigenvalues and eigenvectors are computed
   numerically (``numpy.linalg.eig``), the decaying ones (semi-infinite) or all of them (strip) are
   combined, and the determinant of the boundary conditions, ``det K(omega)``, is driven to zero by
   a complex secant iteration (root finding). Works for the incompressible and the compressible
   model.
2. **Chebyshev collocation** of the strip (:func:`omega_chebyshev`): stream function ``psi``
   (``u_x = i q psi``, ``u_y = -psi'``) and ``f`` on Chebyshev-Gauss-Lobatto points, boundary rows
   replacing end-point rows, and the front height ``h`` as an extra unknown. The result is a
   generalised eigenproblem ``A x = omega B x`` solved by ``scipy.linalg.eig``. In the reduced
   problem ``B`` has a single non-zero entry (the kinematic row), in the full problem also the
   ``f`` rows.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from .params import FrontParams, ParameterError

__all__ = ["ode_matrix", "omega_det", "omega_chebyshev", "cheb", "chebyshev_spectrum",
           "default_chebyshev_order",
           "alert_front_velocity_modes"]


def ode_matrix(q: float, a1: float, p: FrontParams, omega: complex = 0.0, *,
               compressible: bool = False, full: bool = False) -> np.ndarray:
    """First-order system ``Y' = M Y`` of the linearised equations (6 x 6, complex).

    Incompressible, ``Y = (u_x, u_y, u_y', P, f, f')`` with ``P = p / mu``. Compressible (stress
    ``mu (grad u + grad u^T)``, no pressure), ``Y = (u_x, u_x', u_y, u_y', f, f')``. The linear
    coefficients of ``a u - b |u|^2 u`` are evaluated from ``a0`` and ``b`` directly
    (``a0 - 3 b v0^2`` along x, ``a0 - b v0^2`` along y).
    """
    mu, v0, D = p.mu, p.v0, p.D_f
    cx = (p.a0 - 3.0 * p.b * v0**2) / mu
    cy = (p.a0 - p.b * v0**2) / mu
    g = a1 * v0 / mu
    w = omega if full else 0.0
    M = np.zeros((6, 6), dtype=complex)
    iq = 1j * q
    if not compressible:
        M[0, 1] = -iq  # u_x' = -i q u_y
        M[1, 2] = 1.0
        M[2, 1] = q * q - cy  # u_y'' = (q^2 - cy) u_y + i q P
        M[2, 3] = iq
        M[3, 0] = -(q * q) + cx  # P' = u_x'' - q^2 u_x + cx u_x + g f, u_x'' = -i q u_y'
        M[3, 2] = -iq
        M[3, 4] = g
    else:
        # x: 2 u_x'' - q^2 u_x + i q u_y' + cx u_x + g f = 0
        M[0, 1] = 1.0
        M[1, 0] = (q * q - cx) / 2.0
        M[1, 3] = -iq / 2.0
        M[1, 4] = -g / 2.0
        # y: u_y'' - 2 q^2 u_y + i q u_x' + cy u_y = 0
        M[2, 3] = 1.0
        M[3, 2] = 2 * q * q - cy
        M[3, 1] = -iq
    M[4, 5] = 1.0
    M[5, 4] = (D * q * q + p.alpha + w) / D
    M[5, 5] = -v0 / D
    return M


def _bc_rows(q: float, p: FrontParams, compressible: bool):
    """Rows (acting on Y) of the front conditions: kinematic u_x, tangential, normal, f."""
    iq = 1j * q
    mu = p.mu
    kin = np.zeros(6, dtype=complex)
    tan = np.zeros(6, dtype=complex)
    nor = np.zeros(6, dtype=complex)
    fr = np.zeros(6, dtype=complex)
    kin[0] = 1.0
    fr[4] = 1.0
    if not compressible:
        tan[2] = 1.0  # u_y' + i q u_x
        tan[0] = iq
        nor[1] = 2 * mu * (-iq)  # 2 mu u_x' - p, u_x' = -i q u_y
        nor[3] = -mu
    else:
        tan[3] = 1.0
        tan[0] = iq
        nor[1] = 2 * mu
    wall_ux = np.zeros(6, dtype=complex)
    wall_uy = np.zeros(6, dtype=complex)
    wall_ux[0] = 1.0
    wall_uy[2 if compressible else 1] = 1.0
    return kin, tan, nor, fr, wall_ux, wall_uy


def _det_K(q, a1, p, omega, geometry, wall_f, compressible, full):
    """The boundary-condition matrix K(omega) on (mode amplitudes, h); returns det K, scaled."""
    M = ode_matrix(q, a1, p, omega, compressible=compressible, full=full)
    lam, V = np.linalg.eig(M)
    kin, tan, nor, fr, wux, wuy = _bc_rows(q, p, compressible)
    wf = np.zeros(6, dtype=complex)
    if wall_f == "zero":
        wf[4] = 1.0
    elif wall_f == "flux":
        wf[5] = 1.0
    else:
        raise ParameterError(f"wall_f must be 'zero' or 'flux', got {wall_f!r}")
    V = V / np.linalg.norm(V, axis=0)
    if geometry == "semi-infinite":
        keep = np.real(lam) > 0
        if keep.sum() != 3:
            raise RuntimeError(f"expected 3 decaying modes, found {keep.sum()} at q={q}")
        Vk = V[:, keep]
        K = np.zeros((4, 4), dtype=complex)
        K[0, :3] = kin @ Vk
        K[1, :3] = tan @ Vk
        K[2, :3] = nor @ Vk
        K[3, :3] = fr @ Vk
        K[:, 3] = [-omega, 0.0, p.gamma * q * q, -q * q]
    elif geometry == "strip":
        L = p.L
        # each mode normalised to 1 at the end it decays away from
        front = np.where(np.real(lam) > 0, 1.0, np.exp(lam * L))
        wall = np.where(np.real(lam) > 0, np.exp(-lam * L), 1.0)
        Vf, Vw = V * front, V * wall
        K = np.zeros((7, 7), dtype=complex)
        for i, row in enumerate((kin, tan, nor, fr)):
            K[i, :6] = row @ Vf
        for i, row in enumerate((wux, wuy, wf)):
            K[4 + i, :6] = row @ Vw
        K[:4, 6] = [-omega, 0.0, p.gamma * q * q, -q * q]
    else:
        raise ParameterError(f"geometry must be 'semi-infinite' or 'strip', got {geometry!r}")
    return np.linalg.det(K), K


def omega_det(q: float, a1: float, p: FrontParams | None = None, *, geometry: str = "semi-infinite",
              wall_f: str = "zero", compressible: bool = False, full: bool = False,
              omega0: complex | None = None, rtol: float = 1e-13, maxiter: int = 80) -> complex:
    """Growth rate from ``det K(omega) = 0`` by complex secant root finding [1/s].

    ``omega0`` is the starting guess (default: the root of the reduced problem, where the
    determinant is affine in omega and two secant steps are exact).
    """
    p = p or FrontParams()
    if not (np.isfinite(q) and q > 0):
        raise ParameterError(f"q must be finite and > 0 [1/um], got {q!r}")

    def d(w, fl):
        return _det_K(q, a1, p, w, geometry, wall_f, compressible, fl)[0]

    # reduced problem: det is affine in omega -> exact from two evaluations
    d0, d1 = d(0.0, False), d(1.0, False)
    w_red = -d0 / (d1 - d0)
    if not full:
        return complex(w_red)
    # absolute scale for convergence near a threshold (omega ~ 0): the a1 = 0 growth rate
    e0, e1 = _det_K(q, 0.0, p, 0.0, geometry, wall_f, compressible, False)[0], \
        _det_K(q, 0.0, p, 1.0, geometry, wall_f, compressible, False)[0]
    atol = 1e-14 * abs(e0 / (e1 - e0))
    w0 = complex(w_red if omega0 is None else omega0)
    w1 = w0 * (1 + 1e-6) + 1e-10
    g0, g1 = d(w0, True), d(w1, True)
    for _ in range(maxiter):
        if g1 == g0:
            return w1
        w2 = w1 - g1 * (w1 - w0) / (g1 - g0)
        if abs(w2 - w1) <= rtol * abs(w2) + atol + 1e-300:
            return complex(w2)
        w0, g0, w1 = w1, g1, w2
        g1 = d(w1, True)
    raise RuntimeError(f"det K(omega) root finding did not converge at q={q}, a1={a1}")


def cheb(N: int):
    """Chebyshev differentiation matrix and points on [-1, 1].

    Trefethen, Spectral Methods in MATLAB (2000), program ``cheb``.
    """
    x = np.cos(np.pi * np.arange(N + 1) / N)
    c = np.hstack([2.0, np.ones(N - 1), 2.0]) * (-1.0) ** np.arange(N + 1)
    X = np.tile(x, (N + 1, 1)).T
    dX = X - X.T
    Dm = np.outer(c, 1.0 / c) / (dX + np.eye(N + 1))
    Dm = Dm - np.diag(Dm.sum(axis=1))
    return Dm, x


def _cheb_system(q, a1, p: FrontParams, N: int, wall_f: str, full: bool):
    """Collocation matrices on the unknowns ``(psi, zeta, f, h)``, ``zeta = psi'' - q^2 psi``.

    Writing the fourth-order stream-function equation as two second-order ones keeps the
    round-off of the differentiation matrices at O(N^4) instead of O(N^8).
    """
    L = p.L
    Dm, _ = cheb(N)
    # xi = L (s - 1) / 2 : s = 1 -> front (index 0), s = -1 -> wall (index N)
    D1 = Dm * (2.0 / L)
    D2 = D1 @ D1
    I = np.eye(N + 1)
    mu, v0, D = p.mu, p.v0, p.D_f
    cx = (p.a0 - 3.0 * p.b * v0**2) / mu
    cy = (p.a0 - p.b * v0**2) / mu
    g = a1 * v0 / mu
    n = N + 1
    A = np.zeros((3 * n + 1, 3 * n + 1), dtype=complex)
    B = np.zeros_like(A)
    S, Z, F, H = slice(0, n), slice(n, 2 * n), slice(2 * n, 3 * n), 3 * n
    # zeta - (psi'' - q^2 psi) = 0
    A[S, S] = -(D2 - q * q * I)
    A[S, Z] = I
    # d4 psi - (2 q^2 - cy) d2 psi + (q^4 - q^2 cx) psi + i q g f = 0 becomes
    # d2 zeta - (q^2 - cy) zeta + q^2 (cy - cx) psi + i q g f = 0
    A[Z, Z] = D2 - (q * q - cy) * I
    A[Z, S] = q * q * (cy - cx) * I
    A[Z, F] = 1j * q * g * I
    # D (d2 f - q^2 f) + v0 d f - alpha f = omega f   (omega only in the full problem)
    A[F, F] = D * (D2 - q * q * I) + v0 * D1 - p.alpha * I
    if full:
        B[F, F] = I
    front, wall = 0, N
    for r in (front, wall, n + front, n + wall, 2 * n + front, 2 * n + wall):
        A[r, :] = 0.0
        B[r, :] = 0.0
    # front tangential stress: d2 psi + q^2 psi = zeta + 2 q^2 psi = 0
    A[front, n + front] = 1.0
    A[front, front] = 2 * q * q
    # wall: u_x = i q psi = 0
    A[wall, wall] = 1.0
    # front normal stress: d3 psi - (3 q^2 - cy) d psi = d zeta - (2 q^2 - cy) d psi,
    # + i gamma q^3 h / mu
    A[n + front, Z] = D1[front]
    A[n + front, S] = -(2 * q * q - cy) * D1[front]
    A[n + front, H] = 1j * p.gamma / mu * q**3
    # wall: u_y = -d psi = 0
    A[n + wall, S] = D1[wall]
    # f(0) = q^2 h
    A[2 * n + front, 2 * n + front] = 1.0
    A[2 * n + front, H] = -q * q
    if wall_f == "zero":
        A[2 * n + wall, 2 * n + wall] = 1.0
    elif wall_f == "flux":
        A[2 * n + wall, F] = D1[wall]
    else:
        raise ParameterError(f"wall_f must be 'zero' or 'flux', got {wall_f!r}")
    # kinematic: omega h = u_x(0) = i q psi(0)
    A[H, front] = 1j * q
    B[H, H] = 1.0
    return A, B


def default_chebyshev_order(q: float, p: FrontParams) -> int:
    """Polynomial degree resolving the front boundary layer ``exp(q xi)`` on ``[-L, 0]``."""
    return int(min(160, max(40, 30 + 5 * np.sqrt(q * p.L))))


def chebyshev_spectrum(q: float, a1: float, p: FrontParams | None = None, *, N: int | None = None,
                       wall_f: str = "zero", full: bool = False) -> np.ndarray:
    """All finite eigenvalues of the Chebyshev discretisation of the strip (QZ) [1/s]."""
    p = p or FrontParams()
    N = N or default_chebyshev_order(q, p)
    A, B = _cheb_system(q, a1, p, N, wall_f, full)
    w = scipy.linalg.eig(A, B, right=False)
    return w[np.isfinite(w) & (np.abs(w) < 1e12)]


def omega_chebyshev(q: float, a1: float, p: FrontParams | None = None, *, N: int | None = None,
                    wall_f: str = "zero", full: bool = False, polish: int = 4) -> complex:
    """Front growth rate of the strip from the Chebyshev generalised eigenproblem [1/s].

    The QZ algorithm gives all finite eigenvalues of ``A x = omega B x``; the front mode is the one
    with the largest real part (reduced problem: the only finite one; full problem: the f modes
    decay at rates above ``alpha + D_f q^2``). QZ is backward stable in the norm of ``(A, B)``,
    which is dominated by the ``D_f`` rows, so the small front eigenvalue is then polished by
    ``polish`` steps of inverse iteration with the QZ value as shift (same matrices):
    ``omega = sigma + x_h / y_h`` with ``(A - sigma B) y = B x``.
    """
    if not (np.isfinite(q) and q > 0):
        raise ParameterError(f"q must be finite and > 0 [1/um], got {q!r}")
    p = p or FrontParams()
    N = N or default_chebyshev_order(q, p)
    A, B = _cheb_system(q, a1, p, N, wall_f, full)
    w = scipy.linalg.eig(A, B, right=False)
    w = w[np.isfinite(w) & (np.abs(w) < 1e12)]
    if w.size == 0:
        raise RuntimeError("no finite eigenvalue found")
    sigma = complex(w[np.argmax(np.real(w))])
    if polish <= 0:
        return sigma
    lu = scipy.linalg.lu_factor(A - sigma * B)
    x = np.ones(A.shape[0], dtype=complex)
    est = sigma
    for _ in range(polish):
        y = scipy.linalg.lu_solve(lu, B @ x)
        est = sigma + x[-1] / y[-1]
        x = y / np.linalg.norm(y)
    return complex(est)


def alert_front_velocity_modes(q: float, p=None) -> complex:
    """Front velocity per unit dL of the paper's Alert check, from numerical modes [1/s].

    The homogeneous force balance is written as ``Y' = M Y`` with ``Y = (v_x, v_x', v_y, v_y')``;
    its two decaying eigenvectors are found numerically. The polarity mode ``exp(q x)`` enters with
    the printed amplitude ``A3`` and ``B3 = i (q^2 - 1/lambda^2) A3 / q^2`` (the printed A-B
    relation at ``k = q``). The two stress conditions are then solved with ``numpy.linalg.solve``.
    """
    from .params import AlertParams

    p = p or AlertParams()
    if not (np.isfinite(q) and q > 0):
        raise ParameterError(f"q must be finite and > 0 [1/um], got {q!r}")
    m = 1.0 / p.lam**2
    iq = 1j * q
    M = np.zeros((4, 4), dtype=complex)
    # 2 v_x'' - (q^2 + m) v_x + i q v_y' = 0 ;  v_y'' - (2 q^2 + m) v_y + i q v_x' = 0
    M[0, 1] = 1.0
    M[1, 0] = (q * q + m) / 2
    M[1, 3] = -iq / 2
    M[2, 3] = 1.0
    M[3, 2] = 2 * q * q + m
    M[3, 1] = -iq
    lam, V = np.linalg.eig(M)
    Vk = V[:, np.real(lam) > 0]
    if Vk.shape[1] != 2:
        raise RuntimeError("expected two decaying modes")
    A3 = p.T0 * q**3 * p.lam**4 / (p.h * p.eta)
    B3 = 1j * (q * q - m) * A3 / (q * q)
    Y3 = np.array([A3, q * A3, B3, q * B3])
    nor = np.array([0, 2 * p.eta, 0, 0], dtype=complex)  # sigma_xx = 2 eta v_x'
    tan = np.array([iq, 0, 0, 1.0], dtype=complex)  # v_y' + i q v_x
    K = np.array([nor @ Vk, tan @ Vk])
    rhs = np.array([-p.gamma * q * q - nor @ Y3, -(tan @ Y3)])
    c = np.linalg.solve(K, rhs)
    return complex((Vk[0] @ c) + A3)
