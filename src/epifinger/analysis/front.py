"""The front pipeline of one frame: sheet, body, front h(x), baseline, fingers, protrusions.

All geometry is measured on the generalized Voronoi mask (:mod:`.voronoi`), never on the highest
element of a column: the edge of this tissue is a thinning gradient with loose cells in it.

:func:`analyze_front` runs the pipeline; each of its parts is a module, and every name of
theirs is importable from here as before the split:

1. :mod:`.sheet`: the **components** of the tissue mask (4-connected; joined across the seam
   when periodic in x); the **sheet** is the largest one, every other component is *detached*
   (``"small"``: fewer than ``cluster_min`` cells, loose cells and chains; or ``"cluster"``);
   :func:`detachment_series` over a trajectory.
2. :mod:`.body`: the **body**, the sheet after a morphological opening with a disk of radius
   ``open_radius`` (default 0.75 l0), which removes every structure narrower than 1.5 l0
   (one-cell chains); the removed, attached pieces are the **one-cell protrusions** (width <=
   1.5 l0; counted when at least ``min_length`` = 3 l0 long).
3. :mod:`.frontline`: the **front** h(x): per pixel column, the top edge of the highest body
   pixel; averaged over 1 l0 bins; bins within ``wall_margin`` (5 l0) of a side wall are left
   out (not when periodic); the picture it is measured on (:func:`front_picture`).
4. :mod:`.baseline`: the **cores** (the body above ``y_b + threshold``, 3 l0), their base
   windows, and the **baseline** ``y_b``, the median of h over valid bins outside the
   fingers' base windows, iterated to a fixed point.
5. :mod:`.fingersearch`: the **finger search** (:func:`find_fingers`, under the settings of a
   :class:`FingerSearch`, :mod:`.fingersettings`): the leaders, each core's mask, and which
   are fingers.
6. :mod:`.fingergeom`: a **finger's geometry** (:class:`Finger`): ``L_f = y_tip - y_b``, the
   axis e_f (``axis="midline"``: the least-squares line through the centroids of the mask's
   rows between L_f/3 and 3 L_f/4 above ``y_b``), base and tip points, ``W_f`` the chord at
   mid-height through the axis, times ``|e_f . y|``.

Here: :func:`analyze_front`, :class:`FrontAnalysis`, and :func:`front_roughness` (std(h) outside
the fingers' footprints), which needs both the front and the fingers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# the parts, and their private helpers (the tests of the shortcuts read them from here)
from .baseline import Baseline, _label_from_row, _windows_for_cores  # noqa: F401
from .body import _disk, _fill_holes, body_mask, protrusions  # noqa: F401
from .fingergeom import (  # noqa: F401
    AXES,
    AXIS,
    Finger,
    _base_tip_along,
    _midline_axis,
    _principal_axis,
)
from .fingersearch import _near_set, find_fingers  # noqa: F401
from .fingersettings import FingerSearch
from .frame import Frame
from .frontline import (  # noqa: F401
    CROP_MARGIN,
    FrontGrid,
    FrontProfile,
    _first_row_above,
    front_picture,
    front_profile,
    sheet_front,
)
from .sheet import (  # noqa: F401
    _EIGHT,
    _FOUR,
    Component,
    TissueParts,
    _centres_of_components,
    _label_components,
    _largest,
    _largest_share,
    detachment_series,
    sheet_mask,
    tissue_parts,
)
from .voronoi import VoronoiImage

__all__ = [
    "TissueParts",
    "Component",
    "FrontProfile",
    "Finger",
    "FrontAnalysis",
    "FingerSearch",
    "tissue_parts",
    "sheet_mask",
    "front_picture",
    "sheet_front",
    "body_mask",
    "front_profile",
    "find_fingers",
    "protrusions",
    "analyze_front",
    "detachment_series",
    "front_roughness",
]


def front_roughness(front: FrontProfile, fingers: list[Finger] | None = None) -> float:
    """std(h) [l0] over valid bins outside the fingers' base windows."""
    sel = front.valid.copy()
    for f in fingers or []:
        a, b = f.x_window
        sel &= ~((front.x >= a) & (front.x <= b))
    return float(np.std(front.h[sel])) if sel.any() else float("nan")


@dataclass
class FrontAnalysis:
    """Everything :func:`analyze_front` measures on one frame (``parts``: None when it was
    asked for no census of the detached components)."""

    frame: Frame
    vimg: VoronoiImage
    parts: TissueParts | None
    body: np.ndarray
    front: FrontProfile
    baseline: float
    fingers: list[Finger]
    protrusions: list[dict]
    params: dict

    @property
    def front_std(self) -> float:
        return front_roughness(self.front, self.fingers)

    @property
    def front_width(self) -> float:
        """Width of the front used for statistics [l0] (valid bins)."""
        return float(self.front.valid.sum() * self.front.bin_width)

    def protrusions_per_100(self) -> float:
        w = self.front_width
        return 100.0 * len(self.protrusions) / w if w > 0 else float("nan")


def analyze_front(
    frame: Frame,
    *,
    vimg: VoronoiImage | None = None,
    resolution: float = 0.1,
    d_max: float = 0.75,
    open_radius: float = 0.75,
    bin_width: float = 1.0,
    wall_margin: float = 5.0,
    threshold: float = 3.0,
    require_leader: bool = True,
    leader_ids=None,
    cluster_min: int = 10,
    protrusion_min_length: float = 3.0,
    protrusion_max_width: float = 1.5,
    with_protrusions: bool = True,
    with_components: bool = True,
    axis: str | None = None,
) -> FrontAnalysis:
    """Run the whole front pipeline on one frame (defaults: the docs/CLAIMS.md definitions).

    ``with_protrusions=False`` skips the one-cell protrusions (their list is then empty), and
    ``with_components=False`` the census of the detached components (``parts`` is then None):
    for the time series that need only the front and the fingers, which are the same.
    ``axis``: how each finger's axis is drawn (:func:`find_fingers`; None: :data:`AXIS`).
    """
    axis = AXIS if axis is None else axis
    if vimg is None:
        vimg = front_picture(frame, resolution=resolution, d_max=d_max, open_radius=open_radius)
    if with_components:
        parts = tissue_parts(frame, vimg, cluster_min=cluster_min)
        sheet = parts.sheet
    else:
        parts, sheet = None, sheet_mask(vimg)
    body = body_mask(sheet, vimg.dx, open_radius, vimg.periodic_x)
    front = front_profile(body, vimg, bin_width=bin_width, wall_margin=wall_margin)
    search = FingerSearch(threshold=threshold, wall_margin=wall_margin,
                          require_leader=require_leader, axis=axis)
    fingers, yb = find_fingers(body, vimg, front, frame, leader_ids=leader_ids, settings=search)
    prot = protrusions(
        sheet,
        body,
        vimg,
        max_width=protrusion_max_width,
        min_length=protrusion_min_length,
        wall_margin=wall_margin,
    ) if with_protrusions else []
    params = dict(
        resolution=resolution,
        d_max=d_max,
        open_radius=open_radius,
        bin_width=bin_width,
        wall_margin=wall_margin,
        threshold=threshold,
        require_leader=require_leader,
        axis=axis,
    )
    return FrontAnalysis(frame, vimg, parts, body, front, yb, fingers, prot, params)
