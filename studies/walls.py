"""What the side walls do to the sheet: climbing, detached cells, boundary cells inside, holes.

    python studies/walls.py RUN [RUN ...] [--times 300 610] [--contact 1.2] [--json OUT.json]

Per run and time (the frame nearest each time, t0 since the release), read-only:

- ``front``: the sheet's front height away from the walls, the median of h(x) (the front
  analysis' ``sheet_front``, 1 l0 bins) over ``MID_MARGIN`` < x < Lx - ``MID_MARGIN``;
- ``L_top``, ``R_top``: the highest element within ``--wall-band`` (2 l0) of the left and the
  right wall, whatever cluster it belongs to; ``L_climb``, ``R_climb``: the same less ``front``;
- ``detached``: cells not connected to the main sheet (elements joined within ``--contact``
  l0, the two elements of a cell always; the sheet is the largest cluster), ``det_wall`` those
  whose centre lies within ``WALL_NEAR`` (5 l0) of a side wall, ``clusters`` the clusters they
  form;
- boundary cells (``cell_type`` 1): ``bnd`` all of them, ``b_wall`` those within ``WALL_NEAR``
  of a side wall (``b_wall_in``: of those, the ones more than ``--depth`` inside), ``b_deep``
  the sheet's other boundary cells whose centre lies more than ``--depth`` (3 l0) inside the
  sheet (from the open space above it: the distance transform of
  the sheet with its holes filled, the walls closed; a vertical depth below h(x) would count
  the cells on a finger's steep flanks), ``b_hole`` those of b_deep within ``HOLE_NEAR``
  (2.5 l0) of a hole;
- ``holes``: empty regions inside the sheet larger than ``--hole-area`` (2 l0^2): pixels of
  the Voronoi picture (0.1 l0; a pixel is tissue when an element is within D_max = 0.75 l0)
  that are not the sheet but are enclosed by it, a side wall or the bottom wall counting as
  closed (``holes_wall``: those touching a wall; ``holes_lead``: those whose centroid lies
  within ``LEADER_NEAR`` (20 l0, the S1 presets' graded.R_LC) of a leader's centre);
  ``hole_area`` their total area [l0^2].

A periodic run has no side walls: L/R columns are then empty and nothing is near a wall.
Prints one row per run and time, then the mean and range over the runs per time.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

MID_MARGIN = 20.0  # the front's median is taken this far from the side walls [l0]
WALL_NEAR = 5.0    # a detached or boundary cell this near a side wall is counted as at it [l0]
HOLE_NEAR = 2.5    # a deep boundary cell this near a hole pixel is counted as by a hole [l0]
LEADER_NEAR = 20.0  # a hole whose centroid lies this near a leader's centre (graded.R_LC) [l0]

COLS = ("t", "cells", "front", "L_top", "R_top", "L_climb", "R_climb", "detached", "det_wall",
        "clusters", "bnd", "b_wall", "b_wall_in", "b_deep", "b_hole", "holes", "holes_wall",
        "holes_lead", "hole_area")


def clusters(pos: np.ndarray, lx: float, periodic: bool, contact: float) -> np.ndarray:
    """Cluster label of every cell (elements within ``contact`` joined; a cell's two elements
    always), the main sheet (largest cluster) labelled 0."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    ne = len(pos)
    if periodic:
        pts = np.column_stack([pos[:, 0] % lx, pos[:, 1] - pos[:, 1].min()])
        tree = cKDTree(pts, boxsize=[lx, 4.0 * (np.ptp(pos[:, 1]) + 1.0)])
    else:
        tree = cKDTree(pos)
    pairs = tree.query_pairs(contact, output_type="ndarray")
    own = np.column_stack([np.arange(0, ne, 2), np.arange(1, ne, 2)])
    e = np.vstack([pairs.reshape(-1, 2), own])
    g = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(ne, ne))
    _, lab = connected_components(g, directed=False)
    lab = lab[0::2]
    order = np.argsort(-np.bincount(lab), kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    return rank[lab]


def holes(sheet: np.ndarray, dx: float, dy: float, periodic: bool, min_area: float):
    """(hole labels (ny, nx), kept labels, touching-a-wall flags, areas [l0^2], depth (ny, nx))
    of the empty regions enclosed by the sheet mask, a side wall (unless periodic) and the
    bottom wall closed; ``depth`` is every pixel's distance to the open space above the sheet
    (the empty pixels not enclosed) [l0]."""
    from scipy import ndimage

    ny, nx = sheet.shape
    if periodic:  # three copies side by side: a hole across the seam is enclosed in the middle
        pad = np.pad(np.tile(sheet, (1, 3)), ((1, 1), (0, 0)), constant_values=False)
        pad[0] = True
        filled = ndimage.binary_fill_holes(pad)
        depth = ndimage.distance_transform_edt(filled, sampling=(dy, dx))
        filled, depth = filled[1:-1, nx:2 * nx], depth[1:-1, nx:2 * nx]
    else:
        pad = np.pad(sheet, 1, constant_values=True)
        pad[-1] = False  # the open top
        filled = ndimage.binary_fill_holes(pad)
        depth = ndimage.distance_transform_edt(filled, sampling=(dy, dx))
        filled, depth = filled[1:-1, 1:-1], depth[1:-1, 1:-1]
    empty = filled & ~sheet
    lab, n = ndimage.label(empty)
    if periodic and n:  # one hole across the seam is one hole
        for a, b in zip(lab[:, 0], lab[:, -1]):
            a, b = int(a), int(b)
            if a and b and a != b:
                lab[lab == b] = a
        _, lab = np.unique(lab, return_inverse=True)
        lab = lab.reshape(empty.shape)
        n = int(lab.max())
    if n == 0:
        return lab, np.zeros(0, int), np.zeros(0, bool), np.zeros(0), depth
    area = np.bincount(lab.ravel(), minlength=n + 1)[1:] * dx * dy
    keep = np.flatnonzero(area > min_area) + 1
    edge = np.zeros(n + 1, bool)
    edge[np.unique(lab[0])] = True  # the bottom wall
    if not periodic:
        edge[np.unique(lab[:, 0])] = True
        edge[np.unique(lab[:, -1])] = True
    edge[0] = False
    return lab, keep, edge[keep], area[keep - 1], depth


def measure(frame, *, wall_band: float = 2.0, contact: float = 1.2, depth: float = 3.0,
            hole_area: float = 2.0) -> dict:
    """The row of one frame (the module's columns)."""
    from scipy import ndimage

    from epifinger.analysis.frontline import sheet_front

    pos = np.asarray(frame.pos, np.float64)
    lx = float(frame.Lx)
    periodic = bool(frame.periodic_x)
    centre = 0.5 * (pos[0::2] + pos[1::2])
    if periodic:
        d = pos[0::2] - pos[1::2]
        centre = pos[1::2] + 0.5 * (d - lx * np.round(d / lx))
        centre[:, 0] %= lx
    ncell = len(centre)
    ctype = np.asarray(frame.typeid)[0::2]

    vimg, body, front = sheet_front(frame)
    mid = (front.x > MID_MARGIN) & (front.x < lx - MID_MARGIN)
    h_mid = float(np.nanmedian(front.h[mid]))
    row = {"t": float(frame.time), "cells": ncell, "front": h_mid}
    for side, sel in (("L", pos[:, 0] < wall_band), ("R", pos[:, 0] > lx - wall_band)):
        top = float(pos[sel, 1].max()) if (not periodic and sel.any()) else float("nan")
        row[f"{side}_top"] = top
        row[f"{side}_climb"] = top - h_mid

    lab = clusters(pos, lx, periodic, contact)
    det = lab > 0
    at_wall = np.zeros(ncell, bool)
    if not periodic:
        at_wall = (centre[:, 0] < WALL_NEAR) | (centre[:, 0] > lx - WALL_NEAR)
    row["detached"] = int(det.sum())
    row["det_wall"] = int((det & at_wall).sum())
    row["clusters"] = int(len(np.unique(lab[det])))

    from epifinger.analysis.sheet import sheet_mask

    sheet = sheet_mask(vimg)
    hl, keep, edge, area, inside = holes(sheet, vimg.dx, vimg.dy, periodic, hole_area)
    hole_px = np.isin(hl, keep)
    row["holes"] = int(len(keep))
    row["holes_wall"] = int(edge.sum())
    lead = centre[ctype == 2]
    near = 0
    if len(keep) and len(lead):
        yy, xx = np.nonzero(hole_px)
        cx = ndimage.mean(xx, hl[yy, xx], keep)
        cy = ndimage.mean(yy, hl[yy, xx], keep)
        hc = np.column_stack([(np.asarray(cx) + 0.5) * vimg.dx,
                              vimg.y0 + (np.asarray(cy) + 0.5) * vimg.dy])
        dxl = hc[:, None, 0] - lead[None, :, 0]
        if periodic:
            dxl -= lx * np.round(dxl / lx)
        dl = np.hypot(dxl, hc[:, None, 1] - lead[None, :, 1])
        near = int((dl.min(axis=1) <= LEADER_NEAR).sum())
    row["holes_lead"] = near
    row["hole_area"] = float(area.sum())

    bnd = ctype == 1
    r, c = vimg.pixel_of(centre)
    deep = bnd & ~det & ~at_wall & (inside[r, c] > depth)
    if hole_px.any():
        dist = ndimage.distance_transform_edt(~hole_px, sampling=(vimg.dy, vimg.dx))
        by_hole = dist[r, c] <= HOLE_NEAR
    else:
        by_hole = np.zeros(ncell, bool)
    row["bnd"] = int(bnd.sum())
    row["b_wall"] = int((bnd & at_wall).sum())
    row["b_wall_in"] = int((bnd & at_wall & (inside[r, c] > depth)).sum())
    row["b_deep"] = int(deep.sum())
    row["b_hole"] = int((deep & by_hole).sum())
    return row


def _fmt(v) -> str:
    if isinstance(v, float):
        return "-" if not np.isfinite(v) else f"{v:.1f}"
    return str(v)


def table(rows: list[dict]) -> str:
    head = ["run"] + list(COLS)
    lines = [" ".join(f"{h:>10}" if i else f"{h:<14}" for i, h in enumerate(head))]
    for r in rows:
        cells = [r["run"]] + [_fmt(r[c]) for c in COLS]
        lines.append(" ".join(f"{c:>10}" if i else f"{c:<14}" for i, c in enumerate(cells)))
    for t in sorted({r["t"] for r in rows}):
        sel = [r for r in rows if r["t"] == t]
        if len(sel) < 2:
            continue
        for name, f in (("mean", np.nanmean), ("min", np.nanmin), ("max", np.nanmax)):
            cells = [f"{name} t={t:g}"] + [
                _fmt(float(f([r[c] for r in sel]))) if c != "t" else f"{t:g}" for c in COLS]
            lines.append(" ".join(f"{c:>10}" if i else f"{c:<14}" for i, c in enumerate(cells)))
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+", type=Path, help="run folders (or trajectory.gsd files)")
    ap.add_argument("--times", nargs="+", type=float, default=[610.0],
                    help="times after the release [t0] (the nearest frame)")
    ap.add_argument("--wall-band", type=float, default=2.0,
                    help="elements this near a side wall count for L_top, R_top [l0]")
    ap.add_argument("--contact", type=float, default=1.2,
                    help="elements this near are connected [l0]")
    ap.add_argument("--depth", type=float, default=3.0,
                    help="a boundary cell this far inside the sheet is deep in it [l0]")
    ap.add_argument("--hole-area", type=float, default=2.0,
                    help="smallest hole counted [l0^2]")
    ap.add_argument("--json", type=Path, help="write the rows to this JSON file")
    a = ap.parse_args(argv)

    from epifinger.analysis.frames import open_trajectory

    rows = []
    for run in a.runs:
        with open_trajectory(run) as traj:
            for t in a.times:
                fr = traj.at(t)
                r = measure(fr, wall_band=a.wall_band, contact=a.contact, depth=a.depth,
                            hole_area=a.hole_area)
                rows.append({"run": run.name if run.is_dir() else run.parent.name, **r})
                print(f"{rows[-1]['run']} t={r['t']:g} done", file=sys.stderr)
    print(table(rows))
    if a.json:
        a.json.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
