"""The metrics a sweep can collect: named numbers of one run at one time.

Each metric reads the run's trajectory only (the analysis of docs/ANALYSIS.md); a metric that
has nothing to measure (no finger at that time) is NaN, never an error.  Finger metrics are
those of the longest finger; fingers are regions of the sheet that hold or held a leader,
unless the run never had one (then ``any_bump`` metrics use the leaderless search).

``epifinger sweep --metrics`` lists them with the line of :data:`METRICS`.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, NamedTuple

import numpy as np

__all__ = ["METRICS", "Metric", "measure", "MetricContext"]


@dataclass
class MetricContext:
    """The analysis of one run at one time, computed once and shared by the metrics."""

    run: Path
    traj: object
    time: float
    _cache: dict = field(default_factory=dict)

    def _get(self, name, make):
        if name not in self._cache:
            self._cache[name] = make()
        return self._cache[name]

    @property
    def index(self) -> int:
        return self._get("index", lambda: self.traj.index_at(self.time))

    @property
    def frame(self):
        # velocities as displacements over the window, tractions averaged (analysis/window.py)
        from ..analysis.window import DEFAULT_WINDOW, windowed_frame
        return self._get("frame", lambda: windowed_frame(self.traj, self.index, DEFAULT_WINDOW))

    @property
    def history(self) -> set:
        from ..analysis.claims import leader_history
        return self._get("history", lambda: leader_history(self.traj, self.index))

    @property
    def front(self):
        from ..analysis.front import analyze_front
        return self._get("front", lambda: analyze_front(self.frame, leader_ids=self.history))

    @property
    def bumps(self):
        from ..analysis.front import analyze_front
        return self._get("bumps", lambda: analyze_front(self.frame, require_leader=False))

    @property
    def finger(self):
        fs = self.front.fingers
        return max(fs, key=lambda f: f.length) if fs else None

    @property
    def finger_metrics(self) -> dict:
        from ..analysis.claims import finger_metrics

        def make():
            f = self.finger
            return finger_metrics(self.frame, f, self.front.vimg) if f is not None else {}
        return self._get("finger_metrics", make)

    @property
    def summary(self) -> dict:
        return self._get("summary", lambda: json.loads((self.run / "summary.json").read_text()))

    @property
    def strip_height(self) -> float:
        import tomllib

        def make():
            cfg = tomllib.loads((self.run / "config.toml").read_text())
            return float(cfg["box"]["strip_height"])
        return self._get("strip_height", make)


class Metric(NamedTuple):
    """One metric of the registry: what it is, how it is measured, its unit.

    Attributes
    ----------
    line : str
        One line saying what it measures (``epifinger sweep --metrics``).
    fn : callable
        ``fn(MetricContext) -> float``; NaN when there is nothing to measure.
    unit : str
        Its unit in the simulation's units (``l0``, ``t0``, ``F0``, ``l0/t0``; ``1``:
        dimensionless or a count); the ``units`` attribute of its variable in ``results.nc``.
    integer : bool
        A count: an integer column in ``results.csv``, ``.parquet`` and ``.nc``.
    """

    line: str
    fn: Callable[[MetricContext], float]
    unit: str
    integer: bool = False


def _finger(key):
    def f(c: MetricContext) -> float:
        return float(c.finger_metrics.get(key, math.nan))
    return f


def _n_fingers(c):
    return float(len(c.front.fingers))


def _fingers_per_100(c):
    w = c.front.front_width
    return 100.0 * len(c.front.fingers) / w if w > 0 else math.nan


def _finger_length(c):
    return float(c.finger.length) if c.finger is not None else 0.0


def _mean_finger_length(c):
    fs = c.front.fingers
    return float(np.mean([f.length for f in fs])) if fs else math.nan


def _longest_bump(c):
    return float(max((f.length for f in c.bumps.fingers), default=0.0))


def _bumps(c):
    return float(sum(1 for f in c.bumps.fingers if f.length >= 10.0 and f.aspect >= 1.5))


def _mean_speed(c):
    v = c.frame.vel
    return float(np.hypot(v[:, 0], v[:, 1]).mean()) if v.size else math.nan


def _leaders(c):
    from ..analysis.frames import TYPE_LEADER
    return float(np.sum(c.frame.cell_type == TYPE_LEADER))


def _demotions(c):
    from ..analysis.claims import leader_demotions
    return float(leader_demotions(c.traj, (0.0, c.frame.time)))


def _tip_speed_ratio(c):
    from ..analysis.claims import tip_speed_ratio
    if c.finger is None:
        return math.nan
    t1 = float(c.frame.time)
    rows = tip_speed_ratio(c.traj, 0.49 * t1, t1)
    return float(max((r["ratio"] for r in rows), default=math.nan))


def _cells(c):
    return float(c.frame.cell_type.size)


def _detachments(c):
    return float(c.summary.get("detachments", 0))


#: name -> Metric(one line, function of a MetricContext, unit, integer)
METRICS: dict[str, Metric] = {
    "front_std": Metric("std(h) of the sheet front outside fingers and wall margins [l0]",
                        lambda c: float(c.front.front_std), "l0"),
    "baseline": Metric("baseline height y_b of the front, median h outside fingers [l0]",
                       lambda c: float(c.front.baseline), "l0"),
    "front_height": Metric("advance of the baseline above the strip's initial top, "
                           "y_b - strip_height [l0]",
                           lambda c: float(c.front.baseline) - c.strip_height, "l0"),
    "n_fingers": Metric("number of fingers (regions above y_b + 3 l0 holding or having held a "
                        "leader)", _n_fingers, "1", integer=True),
    "fingers_per_100": Metric("fingers per 100 l0 of front", _fingers_per_100, "1/(100 l0)"),
    "finger_length": Metric("L_f of the longest finger, 0 without a finger [l0]",
                            _finger_length, "l0"),
    "mean_finger_length": Metric("mean L_f over the fingers, NaN without one [l0]",
                                 _mean_finger_length, "l0"),
    "finger_width": Metric("W_f of the longest finger, width at mid-height [l0]",
                           _finger("width"), "l0"),
    "finger_aspect": Metric("L_f / W_f of the longest finger", _finger("aspect"), "1"),
    "f30": Metric("fraction of the longest finger's elements moving within 30 deg of its axis",
                  _finger("f30"), "1"),
    "sideways": Metric("fraction of the longest finger's elements moving at 60-120 deg to its "
                       "axis", _finger("sideways"), "1"),
    "speed_spearman": Metric("Spearman rho between speed and d along the longest finger (C5)",
                             _finger("speed_spearman"), "1"),
    "tip_base_speed_ratio": Metric("speed of the tip bin over the base bin of the longest "
                                   "finger", _finger("tip_base_speed_ratio"), "1"),
    "T_l_tip": Metric("T_l in the tip bin d in [0, 0.1] of the longest finger [F0]",
                      _finger("T_l_tip"), "F0"),
    "T_in_edge": Metric("mean inward transverse traction over |s| >= 0.4 of the longest finger "
                        "[F0]", _finger("T_in_edge"), "F0"),
    "tip_speed_ratio": Metric("tip speed over baseline front speed of the longest finger over "
                              "[0.49 t, t]", _tip_speed_ratio, "1"),
    "longest_bump": Metric("L_f of the longest bump of the front, leaders or not [l0]",
                           _longest_bump, "l0"),
    "bumps": Metric("bumps of the front with L_f >= 10 l0 and L_f/W_f >= 1.5, leaders or not",
                    _bumps, "1", integer=True),
    "mean_speed": Metric("mean element speed [l0/t0]", _mean_speed, "l0/t0"),
    "cells": Metric("number of cells", _cells, "1", integer=True),
    "leaders": Metric("number of leader cells in the frame", _leaders, "1", integer=True),
    "leader_demotions": Metric("leader demotions seen between frames up to t", _demotions, "1",
                               integer=True),
    "detachments": Metric("clusters that broke away holding a leader, over the whole run "
                          "(summary.json)", _detachments, "1", integer=True),
}


def measure(run: str | Path, metrics, times) -> list[dict]:
    """One dict per time: ``time``, ``frame_time`` (of the frame nearest to it, within half an
    output interval) and one value per metric, for the run folder ``run``."""
    from ..analysis.frames import open_trajectory

    run = Path(run)
    rows = []
    with open_trajectory(run) as traj:
        for t in times:
            c = MetricContext(run, traj, float(t))
            row = {"time": float(t), "frame_time": float(c.frame.time)}
            for m in metrics:
                row[m] = float(METRICS[m].fn(c))
            rows.append(row)
    return rows
