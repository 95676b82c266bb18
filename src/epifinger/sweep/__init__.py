"""Sweeps over parameters and replicate seeds on Dask, resumable point by point (docs/SWEEPS.md).

``load_spec`` reads a spec, ``run_sweep`` runs it; the metrics are listed in ``METRICS``.
"""

from .metrics import METRICS, measure
from .spec import SweepSpec, Task, load_spec, parse_spec, point_key, replicate_seeds

__all__ = ["METRICS", "SweepSpec", "Task", "load_spec", "measure", "parse_spec", "point_key",
           "replicate_seeds", "run_sweep", "SweepResult"]


def __getattr__(name):  # the driver imports dask: only when asked for
    if name in ("run_sweep", "SweepResult"):
        from . import driver
        return getattr(driver, name)
    raise AttributeError(name)
