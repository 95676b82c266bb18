"""Compiled kernels of one time step: neighbour list, forces, per-cell rules, division.

Pure functions over the arrays of :class:`epifinger.state.State` and a flat parameter vector
(``P``, named indices ``P_*``) plus small per-type tables.  No I/O, no allocation inside
:func:`advance`, no Python loop over particles or cells.

Every per-element quantity is *gathered*: element ``i`` sums its own pair forces over a full
neighbour list in a fixed order, so the result does not depend on the number of threads.  The
random numbers of a step are read from a buffer filled by the run's ``numpy.random.Generator``
at fixed positions (two uniforms per cell, four per division), so the per-cell pass is parallel
and still reproducible.

Each kernel exists twice, compiled serial and with ``prange`` over 2+ threads (``VARIANTS``);
the serial one is faster on one thread and gives bitwise the same results.
"""

from __future__ import annotations

import math
import types

import numpy as np
from numba import njit, prange

from .rules.params import Q_BEVERY, Q_BOUNDARY, Q_CABLE
from .state import (
    I_BOUNDARY_OFF, I_CAB_BROKEN, I_CABLE_OFF, I_CURSOR, I_DEFERRED, I_ERR_CELL, I_ERR_CODE,
    I_NBR_NEED,
    I_NBUILDS, I_NCAP, I_NCELLS, I_NDIVLOG, I_NEXT_TAG, I_NLINKS, I_PHENO, I_PHENO_STEP,
    I_REBUILD, I_STEP, LEADER, REGULAR,
)

# ---------------------------------------------------------------------------- parameter vector
(P_DT, P_LX, P_LY, P_YTOP, P_WALL_K, P_WALL_R, P_RCC_F, P_RCC_MIN, P_RCC_MAX, P_RREP_F,
 P_RCONTR, P_LCAP, P_FEXP, P_M_FM, P_M_FN, P_M_R, P_P_PLUS, P_KMINUS0, P_CTRANS, P_TRELAX,
 P_P_DIV, P_DIV_R, P_SKIN, P_MAXDISP, P_FADH_EXT, P_FCONTR_EXT, P_RDIV_EXT, P_XI_EXT,
 P_PERIODIC, P_RLIST, P_MAXDIV, P_RANGE_GROW, P_DIV_RMIN) = range(33)
N_PARAMS = 33

# ---------------------------------------------------------------------------- return codes
OK = 0
NEED_CAPACITY = 1   # fewer free cell slots than max_divisions_per_step
NEED_RNG = 2        # the random buffer cannot serve the next step
NEED_DIVLOG = 3     # the division log is full
NEED_NBR = 4        # a neighbour list overflowed its width
ERR_NAN = 10        # a non-finite position
ERR_DISP = 11       # an element moved more than max_displacement in one step
ERR_BOX = 12        # an element left the box
ERR_LENGTH = 13     # a cell reached the divergence R_contr of the intracellular force
ERROR_TEXT = {
    ERR_NAN: "a position became NaN or infinite",
    ERR_DISP: "an element moved more than engine.max_displacement in one step (the step is "
              "unstable: reduce run.dt)",
    ERR_BOX: "an element left the box",
    ERR_LENGTH: "the cell reached the divergence of the intracellular force (l >= R_contr)",
}

# 1/n for the contact-inhibition count n (a small integer): a look-up instead of a division
INV_N = np.concatenate((np.zeros(1), 1.0 / np.arange(1, 129)))

# the most chunks a parallel pass splits into (the force pass has a scratch row per chunk)
MAX_CHUNKS = 256

# 3^(3/2) / 2: A = f_adh * 3^(3/2) / (2 (R_cc - R_rep)) puts the force minimum at exactly -f_adh.
KA = 3.0 ** 1.5 / 2.0


# ---------------------------------------------------------------------------- force laws
@njit(cache=True, inline="always")
def pair_force(r, rcc, rrep_f, f_adh):
    """Intercellular force magnitude along the unit vector from j to i (positive: repulsive).

    F(r) = -A (B - r) + C (B - r)^3 for r < B, else 0, with B = R_cc,
    A = f_adh 3^(3/2) / (2 (R_cc - R_rep)), C = A / (R_cc - R_rep)^2, R_rep = rrep_f R_cc
    (paper SI, "Dynamics in our model").  Zero at R_rep and R_cc; minimum -f_adh at
    R_cc - (R_cc - R_rep)/sqrt(3).
    """
    if r >= rcc:
        return 0.0
    w = (1.0 - rrep_f) * rcc
    d = rcc - r
    a = f_adh * KA / w
    return a * d * (d * d / (w * w) - 1.0)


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
def intracellular_force(l, f_contr, r_contr, f_exp, l_cap):
    """Intracellular force on the front element along r_hat = (x_f - x_r)/l (negative: contractile).

    F(l) = -f_contr l / (R_contr - l) + f_exp / l (paper SI), evaluated at min(l, l_cap) so that
    it stays finite; the engine stops a run whose cell reaches R_contr.
    """
    le = min(l, l_cap)
    return -f_contr * le / (r_contr - le) + f_exp / le


@njit(cache=True, inline="always")
def intracellular_energy(l, f_contr, r_contr, f_exp):
    """U(l) with F = -dU/dl for l < R_contr (uncapped)."""
    return -f_contr * (r_contr * math.log(r_contr - l) + l) - f_exp * math.log(l)


@njit(cache=True, inline="always")
def wall_force(d, k, rng):
    """Soft wall: F = k (range - d) at distance d < range from a wall, pointing away from it."""
    return k * (rng - d) if d < rng else 0.0


@njit(cache=True, inline="always")
def rcc_of_length(l, f, rmin, rmax):
    """R_cc = clamp(f l, R_cc_min, R_cc_max) of a cell of length l."""
    return min(max(f * l, rmin), rmax)


# ---------------------------------------------------------------------------- neighbour list
@njit(cache=True)
def _chunks(n):
    """Number of chunks a parallel pass splits n items into (fixed: results never depend on it)."""
    return max(1, min(MAX_CHUNKS, n // 512))


@njit(cache=True)
def grid_shape(P):
    """Bins of side >= P_RLIST covering the box (at least 3 across a periodic x)."""
    nbx = max(1, int(P[P_LX] / P[P_RLIST]))
    nby = max(1, int(P[P_LY] / P[P_RLIST]))
    if P[P_PERIODIC] > 0.5:
        nbx = max(3, nbx)
    return nbx, nby


def _build_neighbors(P, pos, n_el, nbr, nn, bin_start, bin_fill, bin_elems, bin_of, rcc,
                     rcc_ref, keep_ref):
    """Full neighbour list: for every element, the other cells' elements that may interact.

    j is listed for i if |x_i - x_j| < max(R_cc,i, R_cc,j) + range_grow + skin, with the R_cc
    of the build (``rcc_ref``; set from ``rcc`` unless ``keep_ref``, the exact restart).  The
    cell pass asks for a rebuild when an element moved more than skin/2 or a cell's R_cc grew
    by more than range_grow, so every pair within its R_cc is listed.  A stable counting sort
    by bin (side R_cc_max + range_grow + skin), then each element gathers from its 3x3
    surrounding bins in a fixed order: every list has the same content and order whatever the
    thread count.  Returns the largest count (more than ``nbr.shape[1]`` means overflow).
    """
    lx = P[P_LX]
    ly = P[P_LY]
    if not keep_ref:
        for c in prange(n_el >> 1):
            rcc_ref[c] = rcc[c]
    nbx, nby = grid_shape(P)
    nbins = nbx * nby
    bin_start[:] = 0
    for i in range(n_el):
        bx = min(max(int(pos[i, 0] / lx * nbx), 0), nbx - 1)
        by = min(max(int(pos[i, 1] / ly * nby), 0), nby - 1)
        b = by * nbx + bx
        bin_of[i] = b
        bin_start[b + 1] += 1
    for b in range(nbins):
        bin_start[b + 1] += bin_start[b]
        bin_fill[b] = bin_start[b]
    for i in range(n_el):
        b = bin_of[i]
        bin_elems[bin_fill[b]] = i
        bin_fill[b] += 1
    nch = _chunks(n_el)
    most = 0
    for ch in prange(nch):
        most = max(most, gather_range(ch * n_el // nch, (ch + 1) * n_el // nch, P, pos, nbr, nn,
                                      bin_start, bin_elems, bin_of, rcc_ref, nbx, nby))
    return most


@njit(cache=True)
def gather_range(lo, hi, P, pos, nbr, nn, bin_start, bin_elems, bin_of, rcc_ref, nbx, nby):
    """Neighbour lists of elements lo..hi-1 from the sorted bins; returns the largest count."""
    lx = P[P_LX]
    pad = P[P_RANGE_GROW] + P[P_SKIN]
    periodic = P[P_PERIODIC] > 0.5
    last = nbr.shape[1] - 1
    most = 0
    for i in range(lo, hi):
        b = bin_of[i]
        bx = b % nbx
        by = b // nbx
        ci = i >> 1
        xi = pos[i, 0]
        yi = pos[i, 1]
        rci = rcc_ref[ci] + pad
        cnt = 0
        for oy in range(-1, 2):
            y = by + oy
            if y < 0 or y >= nby:
                continue
            for ox in range(-1, 2):
                x = bx + ox
                if periodic:
                    x = (x + nbx) % nbx
                elif x < 0 or x >= nbx:
                    continue
                bb = y * nbx + x
                # branch-free: write every candidate, advance only past those listed (the
                # slot after the last is scratch; past the width the list overflows and the
                # caller widens it and rebuilds)
                for k in range(bin_start[bb], bin_start[bb + 1]):
                    j = bin_elems[k]
                    dx = xi - pos[j, 0]
                    if periodic:
                        dx -= lx * np.rint(dx / lx)
                    dy = yi - pos[j, 1]
                    rl = max(rci, rcc_ref[j >> 1] + pad)
                    nbr[i, min(cnt, last)] = j
                    cnt += (dx * dx + dy * dy < rl * rl) & ((j >> 1) != ci)
        nn[i] = cnt
        most = max(most, cnt)
    return most


# ---------------------------------------------------------------------------- forces
@njit(cache=True)
def force_range(lo, hi, P, fcontr_t, xi_t, inv_xi_t, mextra_t, fadh_t, gadh_t, x, v, m, T, g,
                mext, ctype, motile, front, clen, rcc, invrcc, nbr, nn, hit_j, hit_d):
    """Forces, contact-inhibited propulsion, velocity and traction of elements lo..hi-1.

    For element i of cell c (partner p = i ^ 1):
    F_i = intracellular (along the cell axis) + sum_j pair_force (other cells within R_cc of the
    pair, f_adh = fadh_t[t_i, t_j] + gadh_t[t_i, t_j] (g_i + g_j): the graded increase
    f_adh_ext mean(g) between followers, none for a pair with a leader) + walls; R_i = sum of
    unit vectors from i to the partner and to those j, n_i their count;
    m_i = -m0_i R_i / n_i + mext_i; v_i = (F_i + m_i) / xi_i; T_i = xi_i v_i - m_i = F_i.

    The neighbour loop runs in two parts.  The first walks the whole list without a branch
    and compacts the interacting entries (about a third of them) into the scratch ``hit_j``
    (index) and ``hit_d`` (dx, dy, r^2, R_cc of the pair); the second does the square root,
    the division and the force law for those only, in list order.  A branch per entry was
    mispredicted often enough to cost a third of the pass; the sums are the same, in the same
    order, so the result is bitwise that of the one-loop form.
    """
    lx = P[P_LX]
    periodic = P[P_PERIODIC] > 0.5
    wall_k = P[P_WALL_K]
    wall_r = P[P_WALL_R]
    ytop = P[P_YTOP]
    wall_top = P[P_YTOP] > 0.0
    rrep_f = P[P_RREP_F]
    kw = 1.0 / ((1.0 - rrep_f) * (1.0 - rrep_f))
    ka = KA / (1.0 - rrep_f)
    r_contr = P[P_RCONTR]
    l_cap = P[P_LCAP]
    f_exp = P[P_FEXP]
    fcontr_ext = P[P_FCONTR_EXT]
    xi_ext = P[P_XI_EXT]
    inv_n = INV_N
    ncap = 0
    for i in range(lo, hi):
        c = i >> 1
        p = i ^ 1
        t = ctype[c]
        xi = x[i, 0]
        yi = x[i, 1]
        gi = g[i]
        # partner: intracellular force and the partner's contact-inhibition vector
        dx = x[p, 0] - xi
        if periodic:
            dx -= lx * np.rint(dx / lx)
        dy = x[p, 1] - yi
        # the cell pass (or the division) left |x_p - x_i| in clen: no square root here
        l = max(clen[c], 1e-12)
        inv_l = 1.0 / l
        ux = dx * inv_l
        uy = dy * inv_l
        gc = 0.5 * (gi + g[p])
        # intracellular_force with one division fewer (f_exp / l from 1 / l)
        if l > l_cap:
            fin = intracellular_force(l, fcontr_t[t] + fcontr_ext * gc, r_contr, f_exp, l_cap)
        else:
            fin = -(fcontr_t[t] + fcontr_ext * gc) * l / (r_contr - l) + f_exp * inv_l
        if l > l_cap:
            ncap += 1
        fx = -fin * ux
        fy = -fin * uy
        rx = ux
        ry = uy
        n = 1
        # other cells: adhesion/repulsion and contact inhibition within R_cc of the pair
        rc_i = rcc[c]
        ir_i = invrcc[c]
        nhit = 0
        for k in range(nn[i]):
            j = nbr[i, k]
            dx = xi - x[j, 0]
            if periodic:
                dx -= lx * np.rint(dx / lx)
            dy = yi - x[j, 1]
            r2 = dx * dx + dy * dy
            rc = max(rc_i, rcc[j >> 1])  # R_cc of the pair: of the longer cell
            hit_j[nhit] = j
            hit_d[nhit, 0] = dx
            hit_d[nhit, 1] = dy
            hit_d[nhit, 2] = r2
            hit_d[nhit, 3] = rc
            nhit += r2 < rc * rc
        for k in range(nhit):
            j = hit_j[k]
            cj = j >> 1
            dx = hit_d[k, 0]
            dy = hit_d[k, 1]
            rc = hit_d[k, 3]
            irc = min(ir_i, invrcc[cj])
            r = max(math.sqrt(hit_d[k, 2]), 1e-12)  # coincident elements: no force, no NaN
            inv_r = 1.0 / r
            tj = ctype[cj]
            f_adh = fadh_t[t, tj] + gadh_t[t, tj] * (gi + g[j])
            d = rc - r
            # pair_force with the divisions hoisted: w = (1 - rrep_f) R_cc
            f = f_adh * ka * irc * d * (d * d * irc * irc * kw - 1.0)
            fx += f * dx * inv_r
            fy += f * dy * inv_r
            rx -= dx * inv_r
            ry -= dy * inv_r
        n += nhit
        # walls
        fy += wall_force(yi, wall_k, wall_r)
        if wall_top:
            fy -= wall_force(ytop - yi, wall_k, wall_r)
        if not periodic:
            fx += wall_force(xi, wall_k, wall_r)
            fx -= wall_force(lx - xi, wall_k, wall_r)
        # propulsion: front of a motile cell, front of a non-motile cell, or rear
        is_front = (i & 1) == front[c]
        if is_front:
            m0 = P[P_M_FM] if motile[c] else P[P_M_FN]
        else:
            m0 = P[P_M_R]
        m0 += mextra_t[t]
        mn = -m0 * inv_n[n] if n < len(inv_n) else -m0 / n
        mx = mn * rx + mext[i, 0]
        my = mn * ry + mext[i, 1]
        inv_xi = inv_xi_t[t] if gi == 0.0 else 1.0 / (xi_t[t] + xi_ext * gi)
        m[i, 0] = mx
        m[i, 1] = my
        v[i, 0] = (fx + mx) * inv_xi
        v[i, 1] = (fy + my) * inv_xi
        T[i, 0] = fx
        T[i, 1] = fy
    return ncap


def _force_pass(P, fcontr_t, xi_t, inv_xi_t, mextra_t, fadh_t, gadh_t, n_el, x, v, m, T, g, mext,
                ctype, motile, front, clen, rcc, invrcc, nbr, nn, hit_j, hit_d):
    """The force pass over all elements, in chunks (``prange`` in the parallel variant).

    The chunks call the serial :func:`force_range`: numba compiles a plain loop better than a
    ``prange`` body (the parallel variant at one thread was 30 % slower than the serial one).
    Chunk ``ch`` uses the scratch rows ``hit_j[ch]``, ``hit_d[ch]`` (at least ``MAX_CHUNKS``
    rows as wide as the neighbour list).  Returns the number of elements whose intracellular
    force was capped.
    """
    nch = _chunks(n_el)
    ncap = 0
    for ch in prange(nch):
        ncap += force_range(ch * n_el // nch, (ch + 1) * n_el // nch, P, fcontr_t, xi_t,
                            inv_xi_t, mextra_t, fadh_t, gadh_t, x, v, m, T, g, mext, ctype,
                            motile, front, clen, rcc, invrcc, nbr, nn, hit_j[ch], hit_d[ch])
    return ncap


# ---------------------------------------------------------------------------- per-cell rules
@njit(cache=True)
def cell_range(lo, hi, P, rdiv_t, x, v, xref, vm, ctype, motile, front, g, clen, rcc, invrcc,
               rcc_ref, status, divflag, rng_buf, cursor):
    """Integrate, check, update lengths and velocity memory, switch motility, flag divisions
    of cells lo..hi-1.

    Cell c reads uniforms rng_buf[cursor + 2c] (switching) and rng_buf[cursor + 2c + 1]
    (division).  Returns (faults, divisions flagged, elements past half the skin).
    """
    dt = P[P_DT]
    lx = P[P_LX]
    ly = P[P_LY]
    periodic = P[P_PERIODIC] > 0.5
    maxd2 = P[P_MAXDISP] * P[P_MAXDISP]
    half_skin2 = 0.25 * P[P_SKIN] * P[P_SKIN]
    grow = P[P_RANGE_GROW]
    r_contr = P[P_RCONTR]
    rcc_f = P[P_RCC_F]
    rcc_min = P[P_RCC_MIN]
    rcc_max = P[P_RCC_MAX]
    a_mem = dt / P[P_TRELAX]
    p_plus = P[P_P_PLUS]
    kminus0_dt = P[P_KMINUS0] * dt
    ctrans = P[P_CTRANS]
    # an upper bound of the switching probability (cos a >= -1, 1 - exp(-a) <= a), with a
    # margin for the rounding of cos a
    kminus_max = kminus0_dt * math.exp(ctrans) * (1.0 + 1e-6)
    p_div = P[P_P_DIV]
    rdiv_ext = P[P_RDIV_EXT]
    nbad = 0
    ndiv = 0
    nfar = 0
    for c in range(lo, hi):
        code = 0
        far = 0
        for e in range(2 * c, 2 * c + 2):
            ddx = v[e, 0] * dt
            ddy = v[e, 1] * dt
            if ddx * ddx + ddy * ddy > maxd2:
                code = ERR_DISP
            x[e, 0] += ddx
            x[e, 1] += ddy
            if not (math.isfinite(x[e, 0]) and math.isfinite(x[e, 1])):
                code = ERR_NAN
            if periodic:
                x[e, 0] -= lx * math.floor(x[e, 0] / lx)
            elif code == 0 and (x[e, 0] < 0.0 or x[e, 0] > lx):
                code = ERR_BOX
            if code == 0 and (x[e, 1] < 0.0 or x[e, 1] > ly):
                code = ERR_BOX
            rx = x[e, 0] - xref[e, 0]
            if periodic:
                rx -= lx * np.rint(rx / lx)
            ry = x[e, 1] - xref[e, 1]
            if rx * rx + ry * ry > half_skin2:
                far = 1
        f = 2 * c + front[c]
        r = f ^ 1
        px = x[f, 0] - x[r, 0]
        if periodic:
            px -= lx * np.rint(px / lx)
        py = x[f, 1] - x[r, 1]
        l = math.sqrt(px * px + py * py)
        if code == 0 and not l < r_contr:
            code = ERR_LENGTH
        clen[c] = l
        rcc[c] = rcc_of_length(l, rcc_f, rcc_min, rcc_max)
        invrcc[c] = 1.0 / rcc[c]
        if rcc[c] > rcc_ref[c] + grow:
            far = 1
        vm[c, 0] += a_mem * (0.5 * (v[2 * c, 0] + v[2 * c + 1, 0]) - vm[c, 0])
        vm[c, 1] += a_mem * (0.5 * (v[2 * c, 1] + v[2 * c + 1, 1]) - vm[c, 1])
        t = ctype[c]
        u = rng_buf[cursor + 2 * c]
        if t == LEADER:
            motile[c] = 1
        elif motile[c]:
            if u < kminus_max:
                # only then can u fall below p = 1 - exp(-k_-0 dt exp(-c cos a)) <= kminus_max:
                # the same decisions, without two exponentials for most motile cells
                vmx = vm[c, 0]
                vmy = vm[c, 1]
                vmn = math.sqrt(vmx * vmx + vmy * vmy)
                cosa = (vmx * px + vmy * py) / (vmn * l) if vmn > 0.0 and l > 0.0 else 0.0
                if u < -math.expm1(-kminus0_dt * math.exp(-ctrans * cosa)):
                    motile[c] = 0
        elif u < p_plus:
            motile[c] = 1
            front[c] = 0 if u < 0.5 * p_plus else 1
        gc = 0.5 * (g[2 * c] + g[2 * c + 1])
        if l > rdiv_t[t] + rdiv_ext * gc and rng_buf[cursor + 2 * c + 1] < p_div:
            divflag[c] = 1
            ndiv += 1
        else:
            divflag[c] = 0
        status[c] = code
        if code != 0:
            nbad += 1
        nfar += far
    return nbad, ndiv, nfar


def _cell_pass(P, rdiv_t, n_cells, x, v, xref, vm, ctype, motile, front, g, clen, rcc, invrcc,
               rcc_ref, status, divflag, rng_buf, cursor):
    """The cell pass over all cells in chunks; returns (faults, divisions, far elements)."""
    nch = _chunks(n_cells)
    nbad = 0
    ndiv = 0
    nfar = 0
    for ch in prange(nch):
        b, d, f = cell_range(ch * n_cells // nch, (ch + 1) * n_cells // nch, P, rdiv_t, x, v,
                             xref, vm, ctype, motile, front, g, clen, rcc, invrcc, rcc_ref,
                             status, divflag, rng_buf, cursor)
        nbad += b
        ndiv += d
        nfar += f
    return nbad, ndiv, nfar


@njit(cache=True)
def _place_near(x, src, dst, u1, u2, radius, P):
    """Put element dst uniformly in the annulus division_min_radius < r < radius around src.

    The hole keeps a daughter from being born with l ~ 0, where f_exp / l would throw its
    elements apart in one step.
    """
    r0 = P[P_DIV_RMIN]
    rad = math.sqrt(r0 * r0 + u1 * (radius * radius - r0 * r0))
    ang = 2.0 * math.pi * u2
    x[dst, 0] = x[src, 0] + rad * math.cos(ang)
    x[dst, 1] = x[src, 1] + rad * math.sin(ang)
    lx = P[P_LX]
    if P[P_PERIODIC] > 0.5:
        x[dst, 0] -= lx * math.floor(x[dst, 0] / lx)
    else:
        x[dst, 0] = min(max(x[dst, 0], 0.0), lx)
    x[dst, 1] = min(max(x[dst, 1], 0.0), P[P_LY])


@njit(cache=True)
def _divide(P, ints, n_old, x, v, m, T, g, mext, links, vm, ctype, motile, front, tag, clen, rcc,
            invrcc, divflag, rng_buf, divlog):
    """Divide the flagged cells, in cell order.

    Cell c = (a, b) becomes c = (a, a') and d = (b, b'), a' and b' uniform in the annulus
    division_min_radius < r < division_radius around a and b.  Daughters are non-motile, keep
    the velocity memory and the type (a leader's second daughter is regular); d gets a new tag.
    The cable links of b move with it to 2d; the new elements have none.
    Uses four uniforms per division from the buffer, after the 2 n_cells of the per-cell pass.
    """
    lx = P[P_LX]
    periodic = P[P_PERIODIC] > 0.5
    radius = P[P_DIV_R]
    maxdiv = int(P[P_MAXDIV])
    cap = len(ctype)
    base = ints[I_CURSOR]
    done = 0
    for c in range(n_old):
        if not divflag[c]:
            continue
        d = ints[I_NCELLS]
        if done >= maxdiv or d >= cap:
            ints[I_DEFERRED] += 1
            continue
        a = 2 * c
        b = 2 * c + 1
        cx = x[b, 0] - x[a, 0]
        if periodic:
            cx -= lx * np.rint(cx / lx)
        k = ints[I_NDIVLOG]
        divlog[k, 0] = x[a, 0] + 0.5 * cx
        if periodic:
            divlog[k, 0] -= lx * math.floor(divlog[k, 0] / lx)
        divlog[k, 1] = 0.5 * (x[a, 1] + x[b, 1])
        ints[I_NDIVLOG] = k + 1
        u = base + 4 * done
        # 2d takes over the old element b with its state of this step; the new elements b (next
        # to a) and 2d + 1 (next to b) had no force pass yet: zero v, m, T (which keeps the
        # frame's total traction) and the g of their sibling
        for e_new, e_old in ((2 * d, b), (2 * d + 1, b), (b, a)):
            fresh = e_new != 2 * d
            v[e_new, 0] = 0.0 if fresh else v[e_old, 0]
            v[e_new, 1] = 0.0 if fresh else v[e_old, 1]
            m[e_new, 0] = 0.0 if fresh else m[e_old, 0]
            m[e_new, 1] = 0.0 if fresh else m[e_old, 1]
            T[e_new, 0] = 0.0 if fresh else T[e_old, 0]
            T[e_new, 1] = 0.0 if fresh else T[e_old, 1]
            g[e_new] = g[e_old]
            mext[e_new, 0] = 0.0 if fresh else mext[e_old, 0]
            mext[e_new, 1] = 0.0 if fresh else mext[e_old, 1]
        for sl in range(links.shape[1]):
            k = links[b, sl]
            links[2 * d, sl] = k
            links[b, sl] = -1
            links[2 * d + 1, sl] = -1
            if k >= 0:
                for s2 in range(links.shape[1]):
                    if links[k, s2] == b:
                        links[k, s2] = 2 * d
        x[2 * d, 0] = x[b, 0]
        x[2 * d, 1] = x[b, 1]
        _place_near(x, a, b, rng_buf[u], rng_buf[u + 1], radius, P)
        _place_near(x, 2 * d, 2 * d + 1, rng_buf[u + 2], rng_buf[u + 3], radius, P)
        ctype[d] = REGULAR if ctype[c] == LEADER else ctype[c]
        motile[c] = 0
        motile[d] = 0
        front[c] = 0
        front[d] = 0
        vm[d, 0] = vm[c, 0]
        vm[d, 1] = vm[c, 1]
        tag[d] = ints[I_NEXT_TAG]
        ints[I_NEXT_TAG] += 1
        for cc in (c, d):
            px = x[2 * cc, 0] - x[2 * cc + 1, 0]
            if periodic:
                px -= lx * np.rint(px / lx)
            py = x[2 * cc, 1] - x[2 * cc + 1, 1]
            clen[cc] = math.sqrt(px * px + py * py)
            rcc[cc] = rcc_of_length(clen[cc], P[P_RCC_F], P[P_RCC_MIN], P[P_RCC_MAX])
            invrcc[cc] = 1.0 / rcc[cc]
        ints[I_NCELLS] = d + 1
        done += 1
    ints[I_CURSOR] = base + 4 * done
    return done


# ---------------------------------------------------------------------------- the step loop
# The kernels _advance calls are bound per variant (serial / parallel) by Kernels below.
build_neighbors = force_pass = cell_pass = None
leader_pass = boundary_pass = link_pass = cable_pass = None


def _advance(P, Q, fcontr_t, xi_t, inv_xi_t, mextra_t, fadh_t, gadh_t, rdiv_t, ints, nsteps, x,
             v, m, T, g, mext, links, xref, ctype, motile, front, vm, tag, clen, rcc, invrcc,
             rcc_ref, status, divflag, rng_buf, divlog, nbr, nn, bin_start, bin_fill, bin_elems,
             bin_of, hit_j, hit_d, zones, lead, cand, bflags, sel, cj, cx, cy, cd, gt, gl, sj,
             sx, sy):
    """Advance up to ``nsteps`` steps; return a code (OK, NEED_*, ERR_*).

    One step (the order is part of the model; docs/ARCHITECTURE.md):
      0. resources: free cell slots, random uniforms and division-log room for this step, else
         return NEED_* *before* touching the state (the caller grows and calls again);
      1. neighbour list, if flagged (after divisions, an element moved > skin/2, or a cell's
         R_cc grew by more than range_grow);
      2. force pass (parallel over elements): forces, propulsion, velocity, traction;
      3. phenotype rules, once released (``ints[I_PHENO]``; rules/): leader eligibility and
         selection and the graded field (serial, two uniforms), every boundary.interval the
         boundary cells and the cable's links (parallel), then the cable force (parallel);
      4. cell pass (parallel over cells): Euler update, fault checks, lengths, R_cc, velocity
         memory, motility switching, division flags;
      5. a fault stops here with ERR_* (the state of this step is not to be saved);
      6. divisions (serial, in cell order);
      7. step counter.
    """
    maxdiv = int(P[P_MAXDIV])
    nbx, nby = grid_shape(P)
    pheno = ints[I_PHENO] != 0
    bevery = max(1, int(Q[Q_BEVERY]))
    for _ in range(nsteps):
        n = ints[I_NCELLS]
        if len(ctype) - n < maxdiv:
            return NEED_CAPACITY
        if ints[I_CURSOR] + 2 * n + 2 * pheno + 4 * maxdiv > len(rng_buf):
            return NEED_RNG
        if ints[I_NDIVLOG] + maxdiv > len(divlog):
            return NEED_DIVLOG
        if ints[I_REBUILD]:
            most = build_neighbors(P, x, 2 * n, nbr, nn, bin_start, bin_fill, bin_elems, bin_of,
                                   rcc, rcc_ref, False)
            if most > nbr.shape[1]:
                ints[I_NBR_NEED] = most
                return NEED_NBR
            xref[: 2 * n] = x[: 2 * n]
            ints[I_REBUILD] = 0
            ints[I_NBUILDS] += 1
        ncap = force_pass(P, fcontr_t, xi_t, inv_xi_t, mextra_t, fadh_t, gadh_t, 2 * n, x, v, m,
                          T, g, mext, ctype, motile, front, clen, rcc, invrcc, nbr, nn, hit_j,
                          hit_d)
        if ncap > 0:
            ints[I_NCAP] += 1
        if pheno:
            cur = ints[I_CURSOR]
            nlead = leader_pass(P, Q, ints, n, x, vm, ctype, motile, front, g, mext, zones,
                                bin_start, bin_elems, nbx, nby, rng_buf[cur], rng_buf[cur + 1],
                                lead, cand, gt, gl, sj, sx, sy)
            ints[I_CURSOR] += 2
            if (Q[Q_BOUNDARY] > 0.5 and ints[I_BOUNDARY_OFF] == 0
                    and (ints[I_STEP] - ints[I_PHENO_STEP]) % bevery == 0):
                boundary_pass(P, Q, n, x, ctype, bin_start, bin_elems, nbx, nby, bflags,
                              cj, cx, cy)
                if Q[Q_CABLE] > 0.5 and ints[I_CABLE_OFF] == 0:
                    ints[I_NLINKS] = link_pass(P, Q, n, x, ctype, bin_start, bin_elems, nbx,
                                               nby, lead, nlead, sel, links, cj, cx, cy, cd)
            if ints[I_NLINKS] > 0:
                ints[I_CAB_BROKEN] += cable_pass(P, Q, xi_t, P[P_XI_EXT], 2 * n, x, v, T, g,
                                                 ctype, links)
        nbad, ndiv, nfar = cell_pass(P, rdiv_t, n, x, v, xref, vm, ctype, motile, front, g, clen,
                                     rcc, invrcc, rcc_ref, status, divflag, rng_buf,
                                     ints[I_CURSOR])
        if nbad > 0:
            for c in range(n):
                if status[c] != 0:
                    ints[I_ERR_CELL] = c
                    ints[I_ERR_CODE] = status[c]
                    return status[c]
        ints[I_CURSOR] += 2 * n
        if ndiv > 0:
            _divide(P, ints, n, x, v, m, T, g, mext, links, vm, ctype, motile, front, tag, clen,
                    rcc, invrcc, divflag, rng_buf, divlog)
            ints[I_REBUILD] = 1
        if nfar > 0:
            ints[I_REBUILD] = 1
        ints[I_STEP] += 1
    return OK


# ---------------------------------------------------------------------------- variants
def _copy(fn, name, glb):
    f = types.FunctionType(fn.__code__, glb, name, fn.__defaults__)
    f.__qualname__ = name
    f.__module__ = fn.__module__
    f.__doc__ = fn.__doc__
    return f


class Kernels:
    """The step's kernels compiled for one thread (serial) or several (``prange``)."""

    def __init__(self, parallel: bool):
        from .rules import boundary, cable, leaders

        suffix = "_par" if parallel else "_ser"

        def variant(fn, name):
            return njit(parallel=parallel, cache=True)(
                _copy(fn, name + suffix, dict(fn.__globals__)))

        self.parallel = parallel
        self.build_neighbors = variant(_build_neighbors, "build_neighbors")
        self.force_pass = variant(_force_pass, "force_pass")
        self.cell_pass = variant(_cell_pass, "cell_pass")
        self.boundary_pass = variant(boundary._boundary_pass, "boundary_pass")
        self.link_pass = variant(cable._link_pass, "link_pass")
        self.cable_pass = variant(cable._cable_pass, "cable_pass")
        glb = dict(globals())
        glb.update(build_neighbors=self.build_neighbors, force_pass=self.force_pass,
                   cell_pass=self.cell_pass, leader_pass=leaders.leader_pass,
                   boundary_pass=self.boundary_pass, link_pass=self.link_pass,
                   cable_pass=self.cable_pass)
        self.advance = njit(cache=True)(_copy(_advance, "advance" + suffix, glb))


_VARIANTS: dict[bool, Kernels] = {}


def kernels(threads: int) -> Kernels:
    """The kernels to use with this many threads (serial for one)."""
    par = threads > 1
    if par not in _VARIANTS:
        _VARIANTS[par] = Kernels(par)
    return _VARIANTS[par]
