"""The tissue's components: the sheet and what has come off it.

Step 1 of the front pipeline (:func:`~epifinger.analysis.front.analyze_front`): the
**components** of the tissue mask of the generalized Voronoi picture (:mod:`.voronoi`),
4-connected and joined across the seam when periodic in x.  The **sheet** is the largest one;
every other component is *detached* and is classified as ``"small"`` (fewer than
``cluster_min`` cells: loose cells and chains) or ``"cluster"``.  Each cell belongs to the
component holding most of its pixels.  :func:`detachment_series` counts the detached
material over a trajectory.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from .frame import TYPE_LEADER, Frame
from .voronoi import VoronoiImage, voronoi

__all__ = ["Component", "TissueParts", "tissue_parts", "sheet_mask", "detachment_series"]

#: 4- and 8-connected neighbourhoods of the front's labellings
_FOUR = ndimage.generate_binary_structure(2, 1)
_EIGHT = ndimage.generate_binary_structure(2, 2)


@dataclass
class Component:
    """A detached component of the tissue mask."""

    cells: np.ndarray
    area: float
    centroid: tuple[float, float]
    kind: str  # "small" or "cluster"
    has_leader: bool

    @property
    def n_cells(self) -> int:
        return int(self.cells.size)


@dataclass
class TissueParts:
    """The tissue mask split into the sheet and detached components.

    ``cell_component[c]`` is 0 for sheet cells, k >= 1 for the k-th detached component, -1 for a
    cell that owns no pixel.
    """

    sheet: np.ndarray
    components: list[Component]
    cell_component: np.ndarray
    sheet_cells: np.ndarray

    @property
    def n_detached_cells(self) -> int:
        return int(sum(c.n_cells for c in self.components))

    def count(self, kind: str) -> int:
        return sum(1 for c in self.components if c.kind == kind)


def _label_components(mask: np.ndarray, periodic_x: bool, structure=_FOUR):
    lab, n = ndimage.label(mask, structure=structure)
    if periodic_x and n > 1:
        # union components that touch across the x seam
        parent = np.arange(n + 1)

        def find(a):
            while parent[a] != a:
                parent[a] = parent[parent[a]]
                a = parent[a]
            return a

        left, right = lab[:, 0], lab[:, -1]
        for a, b in zip(left[(left > 0) & (right > 0)], right[(left > 0) & (right > 0)]):
            ra, rb = find(a), find(b)
            if ra != rb:
                parent[max(ra, rb)] = min(ra, rb)
        roots = np.array([find(a) for a in range(n + 1)])
        uniq, new = np.unique(roots, return_inverse=True)
        lab = new[lab].astype(np.int32)
        n = len(uniq) - 1
    return lab, n


def _centres_of_components(lab: np.ndarray, n: int, skip: int) -> np.ndarray:
    """(n, 2) (row, col) pixel centroids of the components 1..n of ``lab``, those of ``skip``
    (the sheet, most of the image) left as NaN: ``ndimage.center_of_mass`` of the others, the
    same sums (each component's pixels in raster order) over their pixels only."""
    rows, cols = np.nonzero((lab > 0) & (lab != skip))
    k = lab[rows, cols]
    cnt = np.bincount(k, minlength=n + 1)[1:].astype(np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        cy = np.bincount(k, weights=rows.astype(np.float64), minlength=n + 1)[1:] / cnt
        cx = np.bincount(k, weights=cols.astype(np.float64), minlength=n + 1)[1:] / cnt
    return np.stack([cy, cx], axis=1)


def _largest(areas: np.ndarray) -> int:
    """The label of the largest component (the first of equals) from the areas of 1..n."""
    return int(np.argmax(areas)) + 1


def sheet_mask(vimg: VoronoiImage) -> np.ndarray:
    """The sheet alone: the largest component of the tissue mask, as :func:`tissue_parts`
    finds it, without the census of the detached components."""
    lab, n = _label_components(vimg.mask, vimg.periodic_x)
    if n == 0:
        return np.zeros_like(vimg.mask)
    return lab == _largest(np.bincount(lab.ravel(), minlength=n + 1)[1:])


def _largest_share(cells: np.ndarray, comps: np.ndarray, ncell: int, n: int,
                   table: bool | None = None):
    """(the cells that own a pixel, each cell's component) from the pixels' cell and component
    labels: the component holding most of the cell's pixels, the lowest label on a tie (0 for
    cells owning none).  The (cell, component) pairs are counted in a table of ncell x (n + 1)
    while it is small against the pixels (``table`` None), else as sorted unique keys; both
    give the keys in ascending order, so the same result."""
    key = cells * (n + 1) + comps
    if table is None:
        table = ncell * (n + 1) <= 4 * key.size + 1024
    if table:
        counts = np.bincount(key, minlength=ncell * (n + 1))
        uk = np.flatnonzero(counts)
        cnt = counts[uk]
    else:
        uk, cnt = np.unique(key, return_counts=True)
    kc, kk = uk // (n + 1), uk % (n + 1)
    best = np.lexsort((-cnt, kc))  # per cell, largest count first
    kc_s, kk_s = kc[best], kk[best]
    first = np.ones(kc_s.size, bool)
    first[1:] = kc_s[1:] != kc_s[:-1]
    cell_label = np.zeros(ncell, np.int64)
    cell_label[kc_s[first]] = kk_s[first]
    return kc_s[first], cell_label


def tissue_parts(
    frame: Frame, vimg: VoronoiImage, *, cluster_min: int = 10
) -> TissueParts:
    """Split the mask into the sheet (largest component) and detached components."""
    lab, n = _label_components(vimg.mask, vimg.periodic_x)
    ncell = frame.n_cells
    cell_comp = np.full(ncell, -1, np.int64)
    if n == 0:
        return TissueParts(np.zeros_like(vimg.mask), [], cell_comp, np.zeros(0, np.int64))
    areas = np.bincount(lab.ravel(), minlength=n + 1)[1:]
    sheet_label = _largest(areas)
    # each cell -> the component holding most of its pixels (the lowest label on a tie)
    owned = vimg.labels >= 0
    cl = vimg.labels[owned].astype(np.int64)
    co = lab[owned]
    cells_owning, cell_label = _largest_share(cl, co, ncell, n)
    # cells owning no pixel: the component at their centre
    none = np.ones(ncell, bool)
    none[cells_owning] = False
    if none.any():
        r, c = vimg.pixel_of(frame.cell_centre[none])
        cell_label[none] = lab[r, c]
    # renumber: sheet -> 0, others -> 1.. in label order, no pixel -> -1
    comps: list[Component] = []
    ctype = frame.cell_type
    remap = {sheet_label: 0}
    com = _centres_of_components(lab, n, sheet_label)
    for k in range(1, n + 1):
        if k == sheet_label:
            continue
        cells = np.flatnonzero(cell_label == k)
        if cells.size == 0:
            continue
        remap[k] = len(comps) + 1
        cy, cx = com[k - 1]
        comps.append(
            Component(
                cells=cells,
                area=float(areas[k - 1] * vimg.dx * vimg.dy),
                centroid=(float((cx + 0.5) * vimg.dx), float(vimg.y0 + (cy + 0.5) * vimg.dy)),
                kind="cluster" if cells.size >= cluster_min else "small",
                has_leader=bool((ctype[cells] == TYPE_LEADER).any()),
            )
        )
    remap_arr = np.full(n + 1, -1, np.int64)
    for k, v in remap.items():
        remap_arr[k] = v
    cell_comp = np.where(cell_label > 0, remap_arr[cell_label], -1)
    sheet = lab == sheet_label
    return TissueParts(sheet, comps, cell_comp, np.flatnonzero(cell_comp == 0))


def detachment_series(traj, *, every: int = 1, cluster_min: int = 10, **kw) -> dict:
    """Detached material over time.

    Returns a dict of arrays over the frames visited: ``time``, ``n_small`` (loose cells and
    chains), ``n_clusters`` (components of >= ``cluster_min`` cells), ``cells_detached``,
    ``clusters_with_leader``, ``fraction_detached`` (of all cells).
    """
    out = {k: [] for k in ("time", "n_small", "n_clusters", "cells_detached",
                           "clusters_with_leader", "fraction_detached")}
    for i in range(0, len(traj), every):
        fr = traj[i]
        vimg = voronoi(fr, **{k: v for k, v in kw.items() if k in ("resolution", "d_max")})
        parts = tissue_parts(fr, vimg, cluster_min=cluster_min)
        out["time"].append(fr.time)
        out["n_small"].append(parts.count("small"))
        out["n_clusters"].append(parts.count("cluster"))
        out["cells_detached"].append(parts.n_detached_cells)
        out["clusters_with_leader"].append(
            sum(1 for c in parts.components if c.kind == "cluster" and c.has_leader)
        )
        out["fraction_detached"].append(parts.n_detached_cells / max(fr.n_cells, 1))
    return {k: np.asarray(v) for k, v in out.items()}
