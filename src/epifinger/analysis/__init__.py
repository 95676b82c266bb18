"""Analysis of trajectories: generalized Voronoi picture, front and fingers, profiles, claims.

Reads ``trajectory.gsd`` files (or arrays) only; never imports the engine.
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
from .voronoi import VoronoiImage, voronoi, voronoi_arrays

__all__ = [
    "Frame",
    "Trajectory",
    "open_trajectory",
    "read_frame",
    "write_trajectory",
    "frame_from_arrays",
    "VoronoiImage",
    "voronoi",
    "voronoi_arrays",
    "FrontAnalysis",
    "Finger",
    "analyze_front",
]
