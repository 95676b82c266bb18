"""The settings of the finger search (:func:`~.fingersearch.find_fingers`), in one frozen
dataclass: the thresholds and fractions of the baseline's iteration (:mod:`.baseline`), the
leader requirement and reach, the tip's depth and the axis method (:mod:`.fingergeom`).
"""

from __future__ import annotations

from dataclasses import dataclass

from .fingergeom import AXES, AXIS

__all__ = ["FingerSearch"]


@dataclass(frozen=True)
class FingerSearch:
    """The settings of the finger search (defaults: the docs/CLAIMS.md definitions).

    Attributes
    ----------
    threshold : float
        A core is the body more than this above y_b [l0].
    wall_margin : float
        Cores reaching into, and tips lying in, this margin of a side wall [l0] are the cells
        climbing the wall (not when periodic in x).
    require_leader : bool
        Keep only regions holding a leader now, or a cell whose id is in ``leader_ids`` (cells
        that have been leaders: "containing, or having contained, a leader").
    tip_depth : float
        The tip point is the centroid of the finger's pixels within this of its far end [l0].
    max_iter : int
        Steps of the baseline iteration at most.
    leader_reach : float
        A leader counts as in a region when it lies within this distance [l0] of the body
        (4-connected pixel steps; >= 0): the opening strips the one-cell chain a tip's
        leader may sit at the end of.
    max_window_frac : float
        A region whose base window spans more than this fraction of the front's columns is a
        raised part of the sheet, not a finger.
    min_outside_frac : float
        Without the leader requirement: the baseline is the sheet's front level, and the
        iteration keeps its last baseline whose fingers' windows left at least this fraction
        of the valid front outside them.  On a rough leaderless front, leaving the bumps out
        lowers the median, which raises more bumps, until only the troughs are left and the
        bumps are measured from them.  (With leaders, only fingers are left out.)
    axis : {"base_tip", "principal", "midline"}
        How the finger's axis e_f is drawn (None: :data:`~.fingergeom.AXIS`, ``"midline"``).
        ``"midline"``: the least-squares line through the centroids of the mask's rows from
        L/3 to 3L/4 above y_b, which neither a skirt at the base nor the tip's rounding
        reaches.  ``"base_tip"`` (the default before ``ANALYSIS_VERSION`` 4): from the base
        point (centroid of the mask's lowest 1 l0) to the tip point, so a skirt on one side of
        the base tilts it.  ``"principal"``: the principal axis of the mask's pixels (through
        their centroid) nearest to the base-to-tip direction (a one-sided skirt tilts it nearly
        as much).  With the first and the last, the base point is where the axis crosses y_b.
        L_f is y_tip - y_b whatever the axis.
    """

    threshold: float = 3.0
    wall_margin: float = 5.0
    require_leader: bool = True
    tip_depth: float = 1.0
    max_iter: int = 10
    leader_reach: float = 2.5
    max_window_frac: float = 0.5
    min_outside_frac: float = 0.5
    axis: str | None = AXIS

    def __post_init__(self):
        if self.axis is None:
            object.__setattr__(self, "axis", AXIS)
        if self.axis not in AXES:
            raise ValueError(f"axis = {self.axis!r}: must be one of {', '.join(AXES)}")
        if not self.leader_reach >= 0.0:
            raise ValueError(f"leader_reach = {self.leader_reach!r}: must be >= 0 [l0]")

    def mask_tol(self, dy: float) -> float:
        """How far above y_b a column lies to be in a finger's mask below its core [l0]: half
        the threshold (half a pixel at least)."""
        return max(0.5 * self.threshold, 0.5 * dy)

    def window_tol(self, dy: float) -> float:
        """How far above y_b a column lies to be in a core's base window [l0].  With the
        leader requirement, clearly above, by half the threshold (the columns a fraction of l0
        above y_b are the sheet's front, and they stay in the median); without it, by half a
        pixel (there the windows are what tells a broad wave from a finger)."""
        return self.mask_tol(dy) if self.require_leader else 0.5 * dy
