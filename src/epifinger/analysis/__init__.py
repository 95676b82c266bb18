"""Analysis of trajectories: generalized Voronoi picture, front and fingers, profiles, claims.

What one frame yields is measured in :mod:`.measure` (:class:`FrameMeasures`); the thresholds
of the claims are :mod:`.criteria`'s.  Reads ``trajectory.gsd`` files (or arrays) only; never
imports the engine, but for :mod:`.stress`, which evaluates the model's force laws
(``step/laws.py``) with the engine's type tables (``engine.build_parameters``, imported when a
``ForceModel`` is made).

``ANALYSIS_VERSION`` counts changes of what the analysis measures (a definition of the front,
the fingers or a profile, not a refactoring): measurements cached on disk (the claims report's
``claims.json`` and a sweep's ``rows.json`` next to each run) carry it, and a cache of another
version is measured again from the trajectory.
"""

from .frames import (
    Frame,
    Trajectory,
    frame_from_arrays,
    open_trajectory,
    read_frame,
    write_trajectory,
)
from .front import FrontAnalysis, Finger, analyze_front
from .measure import FrameMeasures
from .voronoi import VoronoiImage, voronoi, voronoi_arrays
from .window import DEFAULT_WINDOW, windowed_frame

#: bumped whenever a measured quantity's definition changes (see the module docstring)
ANALYSIS_VERSION = 6  # 3: velocities from displacements over 10 t0, tractions averaged;
#                        4: the finger axis through the row centroids (front.AXIS = "midline"),
#                        C1's speed test on the speeds; 5: the cell sizes of S1 (invariant I1);
#                        6: the claims and sweeps measure with the run's own analysis.D_max
#                        (0.75 before, whatever the run's), as analyze and figures do

__all__ = [
    "ANALYSIS_VERSION",
    "Frame",
    "Trajectory",
    "open_trajectory",
    "read_frame",
    "write_trajectory",
    "frame_from_arrays",
    "VoronoiImage",
    "voronoi",
    "voronoi_arrays",
    "DEFAULT_WINDOW",
    "windowed_frame",
    "FrontAnalysis",
    "Finger",
    "analyze_front",
    "FrameMeasures",
]
