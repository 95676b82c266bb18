"""Shared builders for the engine tests (small tissues, isolated cells, reference forces)."""

from __future__ import annotations

import math

import numpy as np

from epifinger.engine import Simulation
from epifinger.params import Config
from epifinger.protocols import fill_region
from epifinger.state import State


# the demo preset is a small S1: these overrides make it the regular-cell engine
REGULAR_ONLY = ["leader.enabled=false", "graded.enabled=false", "boundary.enabled=false",
                "cable.enabled=false"]


def config(**sections) -> Config:
    return Config().replace(**sections)


def isolated_cells(n: int, length: float, spacing: float = 3.0, margin: float = 2.0,
                   rng=None):
    """n cells on a square lattice far apart (no two cells interact); returns (cfg_box, f, r)."""
    rng = rng or np.random.default_rng(0)
    k = math.ceil(math.sqrt(n))
    side = 2 * margin + spacing * k
    ix, iy = np.divmod(np.arange(n), k)
    c = np.column_stack([margin + spacing * (ix + 0.5), margin + spacing * (iy + 0.5)])
    ang = rng.uniform(0, 2 * np.pi, n)
    h = 0.5 * length * np.column_stack([np.cos(ang), np.sin(ang)])
    box = {"width": side, "height": side + 1.0, "strip_height": side + 0.5}
    return box, c + h, c - h


def make_sim(cfg: Config, front, rear, seed: int = 0, threads: int = 1, wall_top=True,
             motile=None) -> Simulation:
    s = State.from_cells(np.asarray(front, float), np.asarray(rear, float))
    if motile is not None:
        s.motile[: len(front)] = motile
    rng = np.random.default_rng(seed)
    sim = Simulation(cfg, s, rng, threads=threads)
    if not wall_top:
        sim.release()
    sim.refresh()
    sim.refill_rng()
    return sim


def tissue(cfg: Config, x0, y0, w, h, seed=0, **kw) -> Simulation:
    rng = np.random.default_rng(seed)
    f, r = fill_region(x0, y0, w, h, 1.0, 0.63, rng)
    return make_sim(cfg, f, r, seed=seed, **kw)


def reference_forces(cfg: Config, sim: Simulation):
    """Brute-force numpy forces (all pairs, no neighbour list): F, m, v of every element.

    An independent implementation of the force pass from the formulas of the paper's SI, used
    to check the compiled kernel and its neighbour list.
    """
    s = sim.state
    n = s.n_cells
    x = s.x[: 2 * n].copy()
    ne = 2 * n
    cell = np.arange(ne) // 2
    a, c = cfg.adhesion, cfg.cell
    lx = cfg.box.width
    d = x[0::2] - x[1::2]
    if cfg.box.periodic_x:
        d[:, 0] -= lx * np.rint(d[:, 0] / lx)
    length = np.hypot(d[:, 0], d[:, 1])
    rcc = np.clip(a.R_cc_factor * length, a.R_cc_min, a.R_cc_max)
    F = np.zeros((ne, 2))
    R = np.zeros((ne, 2))
    cnt = np.ones(ne)
    for i in range(ne):
        p = i ^ 1
        dp = x[p] - x[i]
        if cfg.box.periodic_x:
            dp[0] -= lx * np.rint(dp[0] / lx)
        l = np.hypot(*dp)
        u = dp / l
        le = min(l, c.contraction_cap * c.R_contr)
        fin = -c.f_contr * le / (c.R_contr - le) + c.f_exp / le
        if c.core == "linear" and l < c.l_core:  # the hard core (rules/core.py)
            fin += c.k_core * (c.l_core - l)
        F[i] -= fin * u
        R[i] += u
        dx = x[i] - x
        if cfg.box.periodic_x:
            dx[:, 0] -= lx * np.rint(dx[:, 0] / lx)
        r = np.hypot(dx[:, 0], dx[:, 1])
        B = np.maximum(rcc[cell[i]], rcc[cell])
        mask = (cell != cell[i]) & (r < B)
        B = B[mask]
        rr = r[mask]
        w = (1 - a.R_rep_factor) * B
        A = a.f_adh_rr * 3 ** 1.5 / (2 * w)
        C = A / w ** 2
        f = -A * (B - rr) + C * (B - rr) ** 3
        e = dx[mask] / rr[:, None]
        F[i] += (f[:, None] * e).sum(0)
        R[i] -= e.sum(0)
        cnt[i] += mask.sum()
    wk, wr = cfg.wall.stiffness, cfg.wall.range
    F[:, 1] += np.where(x[:, 1] < wr, wk * (wr - x[:, 1]), 0)
    if sim.wall_top:
        yt = cfg.box.strip_height
        F[:, 1] -= np.where(yt - x[:, 1] < wr, wk * (wr - (yt - x[:, 1])), 0)
    if not cfg.box.periodic_x:
        F[:, 0] += np.where(x[:, 0] < wr, wk * (wr - x[:, 0]), 0)
        F[:, 0] -= np.where(lx - x[:, 0] < wr, wk * (wr - (lx - x[:, 0])), 0)
    front = 2 * np.arange(n) + s.front[:n]
    is_front = np.zeros(ne, bool)
    is_front[front] = True
    mot = np.repeat(s.motile[:n].astype(bool), 2)
    m0 = np.where(is_front, np.where(mot, c.m_front_motile, c.m_front_nonmotile), c.m_rear)
    m = -m0[:, None] * R / cnt[:, None]
    v = (F + m) / c.xi
    return F, m, v


def rules_off(sim):
    """Every rule parameter of ``sim`` set to 0 (no phenotype stage acts in its steps)."""
    sim.rule_params = {k: type(p)(*(0.0 for _ in p)) for k, p in sim.rule_params.items()}
