"""Throughput of the whole step at the paper's density (2 elements per l0^2)."""

from __future__ import annotations

import math
import time

import numpy as np

from .engine import Simulation
from .params import Config
from .protocols import fill_region
from .state import State

__all__ = ["bench_config", "bench_state", "bench"]


def bench_config(n_particles: int, seed: int = 1, pair_list: str = "full") -> Config:
    """A square walled box holding ``n_particles`` elements at 1 cell per l0^2."""
    side = math.sqrt(n_particles / 2.0)
    return Config().replace(run={"seed": seed}, box={"width": side, "height": side + 2.0,
                                                     "strip_height": side + 1.0},
                            engine={"pair_list": pair_list})


def bench_state(cfg: Config, rng: np.random.Generator) -> State:
    b = cfg.box
    f, r = fill_region(0.0, 0.0, b.width, b.width, 1.0, cfg.prepare.cell_length, rng)
    return State.from_cells(f, r)


def bench(n_particles: int, threads: int = 1, seconds: float = 2.0, warmup: int = 300,
          repeats: int = 3, pair_list: str = "full") -> dict:
    """Particle-steps per second of the full step (forces, rules, divisions), median of repeats.

    Returns ``{"n", "threads", "particle_steps_per_s", "steps", "state_bytes_per_particle",
    "n_actual"}``: ``n`` as asked, ``n_actual`` the elements after the warm-up (divisions).
    """
    cfg = bench_config(n_particles, pair_list=pair_list)
    rng = np.random.default_rng(1)
    sim = Simulation(cfg, bench_state(cfg, rng), rng, threads=threads)
    sim.refresh()
    sim.refill_rng()
    sim.advance(warmup)  # compiles (cached after the first time) and lets the packing relax
    t0 = time.perf_counter()
    sim.advance(20)
    per_step = max((time.perf_counter() - t0) / 20, 1e-7)
    steps = max(20, int(seconds / repeats / per_step))
    rates = []
    for _ in range(repeats):
        n0 = 2 * sim.n_cells
        t0 = time.perf_counter()
        sim.advance(steps)
        rates.append(n0 * steps / (time.perf_counter() - t0))
    s = sim.state
    nbytes = sum(getattr(s, f).nbytes for f in s.__dataclass_fields__)
    return {"n": n_particles, "n_actual": 2 * sim.n_cells, "threads": threads,
            "particle_steps_per_s": float(np.median(rates)), "steps": steps * repeats,
            "state_bytes_per_particle": nbytes / (2 * sim.n_cells)}
