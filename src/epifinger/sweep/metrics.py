"""The metrics a sweep can collect: named numbers of one run at one time.

Each metric reads the run's trajectory only (the analysis of docs/ANALYSIS.md); a metric that
has nothing to measure (no finger at that time) is NaN, never an error.  Finger metrics are
those of the longest finger; fingers are regions of the sheet that hold or held a leader,
unless the run never had one (then ``any_bump`` metrics use the leaderless search).

Each frame is measured by :class:`epifinger.analysis.measure.FrameMeasures` (the windowed frame,
the fingers with the run's leader history, the leaderless bumps), as ``epifinger analyze``, the
figures and the claims report measure it.  ``epifinger sweep --metrics`` lists them with the
line of :data:`METRICS`.
"""

from __future__ import annotations

import json
import math
import tomllib
from functools import cached_property
from pathlib import Path
from typing import Callable, NamedTuple

import numpy as np

from ..analysis.claims import tip_speed_ratio
from ..analysis.criteria import C1_ASPECT, C1_LENGTH
from ..analysis.frames import TYPE_LEADER, open_trajectory
from ..analysis.measure import FrameMeasures

__all__ = ["METRICS", "Metric", "measure", "MetricContext"]


class MetricContext(FrameMeasures):
    """The analysis of one run at one time, computed once and shared by the metrics: the
    measurements of the frame nearest ``time`` (:class:`epifinger.analysis.measure.
    FrameMeasures`, the windowed frame, the fingers with the leader history, the bumps, ...)
    and the run's ``summary`` and ``strip_height``."""

    def __init__(self, run: str | Path, traj, time: float):
        super().__init__(traj, traj.index_at(time))
        self.run = Path(run)
        self.time = float(time)

    @cached_property
    def summary(self) -> dict:
        return json.loads((self.run / "summary.json").read_text())

    @cached_property
    def strip_height(self) -> float:
        cfg = tomllib.loads((self.run / "config.toml").read_text())
        return float(cfg["box"]["strip_height"])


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
        return float(c.longest_metrics.get(key, math.nan))
    return f


def _n_fingers(c):
    return float(len(c.front.fingers))


def _fingers_per_100(c):
    w = c.front.front_width
    return 100.0 * len(c.front.fingers) / w if w > 0 else math.nan


def _finger_length(c):
    return float(c.longest.length) if c.longest is not None else 0.0


def _mean_finger_length(c):
    fs = c.front.fingers
    return float(np.mean([f.length for f in fs])) if fs else math.nan


def _longest_bump(c):
    return float(c.longest_bump)


def _bumps(c):
    return float(c.big_bumps)


def _mean_speed(c):
    return c.mean_speed


def _leaders(c):
    return float(np.sum(c.frame.cell_type == TYPE_LEADER))


def _demotions(c):
    return float(c.demotions)


def _tip_speed_ratio(c):
    if c.longest is None:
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
    "bumps": Metric(f"bumps of the front with L_f >= {C1_LENGTH:g} l0 and L_f/W_f >= "
                    f"{C1_ASPECT:g}, leaders or not", _bumps, "1", integer=True),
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
