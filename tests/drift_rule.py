"""A rule of one's own, for the tests: a constant drift force on every element.

The whole of it is this file: its parameters, its force term and its ``Rule``; registering it
(``epifinger.step.terms.register(RULE)``) adds the term after the model's, and every
Simulation made afterwards sums it into F (no edit of ``step/``, ``engine.py`` or
``runner.py``).  Its parameters are fixed here (the Config has no ``[drift]`` table); a test
changes them through ``Simulation.rule_params["drift"]``.
"""

from typing import NamedTuple

from numba import njit

from epifinger.step.terms import Rule


class DriftParams(NamedTuple):
    fx: float  # drift force along x [F0]
    fy: float  # drift force along y [F0]


def parameters(cfg) -> DriftParams:
    return DriftParams(fx=0.25, fy=-0.125)


@njit(cache=True, inline="always")
def drift_term(i, P, tab, st, own, sc, acc):
    return (acc[0] + own.fx, acc[1] + own.fy, acc[2], acc[3], acc[4], acc[5], acc[6], acc[7])


RULE = Rule("drift", parameters, force_terms=(drift_term,), params=DriftParams)
