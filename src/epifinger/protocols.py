"""Initial tissues: a strip filled at the steady density, or a seeded block that proliferates.

Pure functions of (config, rng) returning a :class:`State`; the run loop of
:mod:`epifinger.runner` takes it from there (relaxation, the steady-state criterion, release).
See docs/PROTOCOLS.md.
"""

from __future__ import annotations

import math

import numpy as np

from .params import Config
from .state import I_STEP, State

__all__ = ["fill_region", "initial_state", "remove_overlaps"]


def cell_lengths(n: int, length: float, spread: float, shape: str,
                 rng: np.random.Generator) -> np.ndarray:
    """n lengths: all ``length`` (spread 0), uniform in ``length +- spread``, or normal with
    standard deviation ``spread`` truncated to ``length +- 2.5 spread`` (redrawn outside)."""
    if spread <= 0:
        return np.full(n, length)
    if shape == "uniform":
        return length + spread * rng.uniform(-1.0, 1.0, n)
    if shape != "normal":
        raise ValueError(f"unknown length shape {shape!r}")
    out = rng.normal(length, spread, n)
    bad = np.abs(out - length) > 2.5 * spread
    while bad.any():
        out[bad] = rng.normal(length, spread, int(bad.sum()))
        bad = np.abs(out - length) > 2.5 * spread
    return out


def fill_region(x0: float, y0: float, width: float, height: float, density: float,
                length: float, rng: np.random.Generator, margin: float = 0.3,
                spread: float = 0.0, shape: str = "uniform"):
    """Cells on a jittered square grid in a rectangle, random orientations.

    Returns front and rear positions, each (n, 2), with n = round(density * width * height)
    cells (at least one) whose elements lie inside the rectangle shrunk by ``margin``; lengths
    from :func:`cell_lengths` (``length``, ``spread``, ``shape``).
    """
    n = max(1, round(density * width * height))
    ny = max(1, round(math.sqrt(n * height / width)))
    nx = max(1, math.ceil(n / ny))
    ix, iy = np.meshgrid(np.arange(nx), np.arange(ny))
    order = np.argsort((iy * nx + ix).ravel(), kind="stable")[:n]
    cx = x0 + (ix.ravel()[order] + 0.5) * width / nx
    cy = y0 + (iy.ravel()[order] + 0.5) * height / ny
    # small jitter: elements of neighbours stay >~ 0.3 l0 apart, so the first steps are gentle
    jitter = 0.05 * min(width / nx, height / ny)
    cx = cx + rng.uniform(-jitter, jitter, n)
    cy = cy + rng.uniform(-jitter, jitter, n)
    ang = rng.uniform(0.0, 2.0 * math.pi, n)
    lengths = cell_lengths(n, length, spread, shape, rng)
    h = 0.5 * lengths[:, None] * np.column_stack([np.cos(ang), np.sin(ang)])
    c = np.column_stack([cx, cy])
    lo = np.array([x0 + margin, y0 + margin])
    hi = np.array([x0 + width - margin, y0 + height - margin])
    front = np.clip(c + h, lo, hi)
    rear = np.clip(c - h, lo, hi)
    return front, rear


def initial_state(cfg: Config, rng: np.random.Generator) -> State:
    """The tissue a preparation starts from, by ``prepare.protocol``.

    fill: the whole walled strip ``[0, width] x [0, strip_height]`` at
    ``prepare.start_density``.  proliferate: a ``seed_width x seed_height`` block at
    ``prepare.seed_density`` in the strip's centre.
    """
    b, p = cfg.box, cfg.prepare
    if p.protocol == "fill":
        f, r = fill_region(0.0, 0.0, b.width, b.strip_height, p.start_density, p.cell_length,
                           rng, spread=p.length_spread, shape=p.length_shape)
    else:
        w = min(p.seed_width, b.width)
        h = min(p.seed_height, b.strip_height)
        f, r = fill_region(0.5 * (b.width - w), 0.5 * (b.strip_height - h), w, h, p.seed_density,
                           p.cell_length, rng)
    s = State.from_cells(f, r)
    return s


def remove_overlaps(cfg: Config, state: State, rng: np.random.Generator, time: float = 0.5,
                    dt: float = 5e-4, threads: int | None = None) -> State:
    """Relax the overlaps of a freshly placed tissue before its dynamics start.

    Runs the model's own forces for ``time`` t0 with a small step and without motility
    switching or division (a purely mechanical relaxation, like an energy minimisation before
    molecular dynamics), then resets the step counter.  A random lattice packing has element
    pairs 0.2 l0 apart whose repulsion would move them by more than ``max_displacement`` in one
    step of the production ``dt``.
    """
    from .engine import Simulation

    warm = cfg.replace(run={"dt": min(dt, cfg.run.dt)},
                       cell={"k_plus": 0.0, "k_minus0": 0.0, "k_div": 0.0})
    sim = Simulation(warm, state, rng, threads)
    sim.refresh()
    sim.refill_rng()
    sim.advance(int(round(time / warm.run.dt)))
    state.ints[I_STEP] = 0
    state.v[:] = 0.0
    return state
