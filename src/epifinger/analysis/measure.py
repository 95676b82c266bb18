"""What one frame of a run yields, measured in one place, each quantity once, when first asked.

:class:`FrameMeasures` is the home of every per-frame measurement: ``epifinger analyze``
(and ``epifinger.analyze``), the figures, the fields, the claims report's per-run quantities
and pooled panels, and a sweep's metrics all read a frame's numbers from it, so they are the
same numbers, measured the same way::

    m = FrameMeasures(traj, traj.index_at(610.0))
    m.front.fingers        # the fingers (the run's leader history up to the frame)
    m.finger_metrics       # one dict per finger (claims.finger_metrics)
    m.longest_metrics      # that of the longest finger ({} without one)

Each quantity is one function of the measures, registered under its name in
:data:`QUANTITIES` by :func:`quantity`; ``m.NAME`` computes it on first use and keeps it (the
quantities it reads are computed once too).  The frame is measured as docs/CLAIMS.md says: its
velocities are the cells' displacements over ``window`` t0 and its tractions the mean over the
same frames (:func:`~.window.windowed_frame`), its fingers are the bumps of the front that hold
or held a leader (the leader history up to the frame, :func:`~.claims.leader_history`), on a
Voronoi picture of ``d_max``.

To add a measured quantity: write ``@quantity("one line") def name(m): ...`` below, reading
the others as ``m.frame``, ``m.front``, ...; nothing else changes.
"""

from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np

from .claims import finger_metrics, leader_demotions, leader_history
from .criteria import meets_c1_size
from .frames import Frame, Trajectory
from .front import analyze_front
from .profiles import orientation, speed_profile, traction_longitudinal, traction_transverse
from .runinfo import no_finger_reason, run_d_max
from .shape import cell_sizes
from .spectrum import profile_spectrum
from .velcorr import velocity_correlation
from .window import DEFAULT_WINDOW, windowed_frame

__all__ = ["FrameMeasures", "Quantity", "QUANTITIES", "quantity"]


class Quantity(NamedTuple):
    """One registered quantity: what it is (one line) and ``fn(FrameMeasures) -> value``."""

    line: str
    fn: Callable


#: name -> Quantity: every quantity a :class:`FrameMeasures` offers, in the order registered
QUANTITIES: dict[str, Quantity] = {}


def quantity(line: str, name: str | None = None):
    """Register the decorated ``fn(m)`` as the quantity ``name`` (default: the function's
    own name), ``m.NAME``."""

    def register(fn):
        key = fn.__name__ if name is None else name
        if key in QUANTITIES:
            raise ValueError(f"quantity {key!r} is registered twice")
        QUANTITIES[key] = Quantity(line, fn)
        return fn

    return register


class FrameMeasures:
    """The measurements of frame ``index`` of ``traj``, each computed once, when first asked.

    Parameters
    ----------
    traj : Trajectory
        The run (open while quantities are asked for).
    index : int
        The frame.
    window : float
        Velocities as displacements over ``window`` t0 before the frame, tractions averaged
        over those frames (default 10 t0, docs/CLAIMS.md; 0: the stored values).
    d_max : float, optional
        D_max of the Voronoi picture [l0]; default the run's own ``analysis.D_max``
        (:func:`~.runinfo.run_d_max`: 0.75, Table S1, where the run has no config), so that
        every consumer measures a run with the same D_max.
    require_leader : bool
        Whether a finger must hold or have held a leader (False: every bump, ``--any-bump``).
    n_bins : int
        Bins of the profiles along a finger.

    Every name of :data:`QUANTITIES` is an attribute: ``m.front``, ``m.finger_metrics``, ...
    """

    def __init__(self, traj: Trajectory, index: int, *, window: float = DEFAULT_WINDOW,
                 d_max: float | None = None, require_leader: bool = True, n_bins: int = 10):
        self.traj = traj
        self.index = int(index)
        self.window = window
        self.d_max = run_d_max(traj.path) if d_max is None else d_max
        self.require_leader = require_leader
        self.n_bins = n_bins

    def __getattr__(self, name: str):
        # only for names not yet in the instance: a quantity computed once, then kept there
        q = QUANTITIES.get(name)
        if q is None:
            raise AttributeError(f"{type(self).__name__} has no quantity {name!r} "
                                 f"(registered: {', '.join(QUANTITIES)})")
        value = q.fn(self)
        self.__dict__[name] = value
        return value

    def measured(self) -> list[str]:
        """The quantities computed so far."""
        return [n for n in QUANTITIES if n in self.__dict__]


# ------------------------------------------------------------------------------ the frame
@quantity("the frame as stored (instantaneous velocities and tractions)")
def stored(m: FrameMeasures) -> Frame:
    return m.traj[m.index]


@quantity("the frame with the window's velocities and tractions (analysis/window.py)")
def frame(m: FrameMeasures) -> Frame:
    return windowed_frame(m.traj, m.index, m.window)


@quantity("cell ids that were leaders in any frame up to this one")
def history(m: FrameMeasures) -> set:
    return leader_history(m.traj, m.index)


@quantity("leader demotions seen between frames up to this frame's time")
def demotions(m: FrameMeasures) -> int:
    return leader_demotions(m.traj, (0.0, m.frame.time))


# ------------------------------------------------------------------------ front and fingers
@quantity("the front and its fingers (analyze_front with the leader history)")
def front(m: FrameMeasures):
    return analyze_front(m.frame, leader_ids=m.history, require_leader=m.require_leader,
                         d_max=m.d_max)


@quantity("the front's bumps, leaders or not (the leaderless search of C2)")
def bumps(m: FrameMeasures):
    return analyze_front(m.frame, require_leader=False, d_max=m.d_max)


@quantity("bumps of the front of C1's size (L_f and L_f/W_f), leaders or not")
def big_bumps(m: FrameMeasures) -> int:
    return sum(1 for f in m.bumps.fingers if meets_c1_size(f.length, f.aspect))


@quantity("L_f of the longest bump of the front, leaders or not, 0 without one [l0]")
def longest_bump(m: FrameMeasures) -> float:
    return max((f.length for f in m.bumps.fingers), default=0.0)


@quantity("the position of the longest finger in front.fingers (None without a finger)")
def longest_index(m: FrameMeasures):
    fs = m.front.fingers
    return max(range(len(fs)), key=lambda i: fs[i].length) if fs else None


@quantity("the longest finger (None without one)")
def longest(m: FrameMeasures):
    i = m.longest_index
    return None if i is None else m.front.fingers[i]


@quantity("claims.finger_metrics of every finger (the rows of epifinger analyze)",
          "finger_metrics")
def _finger_metrics(m: FrameMeasures) -> list[dict]:
    return [finger_metrics(m.frame, f, m.front.vimg) for f in m.front.fingers]


@quantity("claims.finger_metrics of the longest finger ({} without one)")
def longest_metrics(m: FrameMeasures) -> dict:
    if m.longest is None:
        return {}
    if "finger_metrics" in m.__dict__:  # measured already for every finger
        return m.finger_metrics[m.longest_index]
    return finger_metrics(m.frame, m.longest, m.front.vimg)


@quantity("why the frame has no finger, in words (None with one)")
def no_finger(m: FrameMeasures):
    if m.front.fingers:
        return None
    return no_finger_reason(m.traj, m.index, m.front, m.history, m.require_leader)


# ------------------------------------------------------------------- profiles along fingers
@quantity("speed along each finger, n_bins bins of d [l0/t0]")
def speed_profiles(m: FrameMeasures) -> list:
    return [speed_profile(m.frame, f, m.front.vimg, m.n_bins) for f in m.front.fingers]


@quantity("longitudinal traction T_l(d) along each finger [F0]")
def T_l_profiles(m: FrameMeasures) -> list:
    return [traction_longitudinal(m.frame, f, m.front.vimg, m.n_bins) for f in m.front.fingers]


@quantity("(T_t, T_in) across each finger [F0]")
def transverse_profiles(m: FrameMeasures) -> list:
    return [traction_transverse(m.frame, f, m.front.vimg, m.n_bins) for f in m.front.fingers]


@quantity("the orientation of each finger's velocities to its axis (f30, sideways)")
def orientations(m: FrameMeasures) -> list:
    return [orientation(m.frame, f) for f in m.front.fingers]


# -------------------------------------------------------------------------- the whole sheet
@quantity("mean element speed over the window [l0/t0]")
def mean_speed(m: FrameMeasures) -> float:
    v = m.frame.vel
    return float(np.hypot(v[:, 0], v[:, 1]).mean()) if v.size else float("nan")


@quantity("C(r) of the cells' velocity fluctuations and xi_v (analysis/velcorr.py)",
          "velocity_correlation")
def _velocity_correlation(m: FrameMeasures):
    return velocity_correlation(m.frame)


@quantity("the cell-size readings of the frame (analysis/shape.py; positions of the frame)",
          "cell_sizes")
def _cell_sizes(m: FrameMeasures) -> dict:
    return cell_sizes(m.frame)


@quantity("the front's height spectrum (analysis/spectrum.py; None: under 4 bins of front)")
def height_spectrum(m: FrameMeasures):
    try:
        return profile_spectrum(m.front.front, m.frame.periodic_x)
    except ValueError:
        return None

