"""Movies of the Voronoi picture through a run (the paper's Movies S1-S7).

Frames are composed directly as RGB arrays (colour look-up tables on the label image, cable links
drawn by sampling points along each bond, a time stamp rasterised with matplotlib's FreeType
wrapper) and piped to ffmpeg by ``imageio-ffmpeg``; no matplotlib figure is drawn per frame, which
keeps rendering at tens of frames per second.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np

from ..analysis.frames import TYPE_BOUNDARY, TYPE_LEADER, Frame, open_trajectory
from ..analysis.voronoi import VoronoiImage, voronoi

__all__ = ["COLOR_MODES", "voronoi_rgb", "render_movie", "movie_frame", "TimeStamp"]

COLOR_MODES = ("type", "speed", "traction", "g")
BACKGROUND = np.array([250, 250, 250], np.uint8)
LEADER_RGB = np.array([214, 39, 40], np.uint8)
BOUNDARY_RGB = np.array([31, 119, 180], np.uint8)
CABLE_RGB = np.array([20, 20, 20], np.uint8)
_CMAPS = {"speed": "viridis", "traction": "magma", "g": "plasma"}


def _lut(name: str) -> np.ndarray:
    import matplotlib

    return (matplotlib.colormaps[name](np.linspace(0, 1, 256))[:, :3] * 255).astype(np.uint8)


_PALE = np.array([[233, 214, 170], [214, 226, 181], [240, 200, 170], [220, 210, 225],
                  [200, 225, 215], [238, 226, 196]], float)


def _regular_palette(cell_id: np.ndarray) -> np.ndarray:
    """Pale, varied colours keyed by cell id, so a cell keeps its colour through a movie
    (visual only: "the coloring is just for visualization")."""
    h = (np.asarray(cell_id, np.uint64) * np.uint64(2654435761)) % np.uint64(2**32)
    h = h.astype(np.int64)
    pal = _PALE[h % len(_PALE)] + ((h >> 8) % 25 - 12)[:, None]
    return np.clip(pal, 0, 255).astype(np.uint8)


def cell_values(frame: Frame, color: str) -> np.ndarray:
    """The scalar drawn per cell (speed, g) or per element (traction magnitude)."""
    if color == "speed":
        return np.hypot(*frame.cell_velocity.T)
    if color == "traction":
        return np.hypot(*frame.traction.T)
    if color == "g":
        return frame.cell_g
    raise ValueError(f"no scalar for colour mode {color!r}")


def voronoi_rgb(
    frame: Frame, vimg: VoronoiImage, color: str = "type", vmax: float | None = None
) -> np.ndarray:
    """RGB image (ny, nx, 3) uint8 of the Voronoi picture; row 0 is the bottom of the box.

    ``color``: ``type`` (regular cells in pale varied colours, boundary blue, leader red),
    ``speed`` (cell speed, viridis, 0..vmax), ``traction`` (|T| of the nearer element, magma,
    0..vmax) or ``g`` (graded value, plasma, 0..1).
    """
    if color not in COLOR_MODES:
        raise ValueError(f"unknown colour mode {color!r}; choose from {', '.join(COLOR_MODES)}")
    lab = vimg.labels
    inside = lab >= 0
    out = np.empty(lab.shape + (3,), np.uint8)
    out[:] = BACKGROUND
    if color == "type":
        pal = _regular_palette(frame.cell_id[0::2])
        ct = frame.cell_type
        pal[ct == TYPE_BOUNDARY] = BOUNDARY_RGB
        pal[ct == TYPE_LEADER] = LEADER_RGB
        out[inside] = pal[lab[inside]]
    else:
        vals = cell_values(frame, color)
        idx = vimg.element[inside] if color == "traction" else lab[inside]
        v = vals[idx]
        top = 1.0 if color == "g" else (vmax if vmax else float(np.percentile(vals, 99) or 1.0))
        k = np.clip((v / top) * 255, 0, 255).astype(np.int64)
        out[inside] = _lut(_CMAPS[color])[k]
    # thin cell borders make cells readable
    edge = np.zeros_like(inside)
    edge[:, 1:] |= (lab[:, 1:] != lab[:, :-1]) & inside[:, 1:]
    edge[1:, :] |= (lab[1:, :] != lab[:-1, :]) & inside[1:, :]
    out[edge] = (out[edge] * 0.75).astype(np.uint8)
    return out


def draw_bonds(img: np.ndarray, frame: Frame, vimg: VoronoiImage, rgb=CABLE_RGB) -> None:
    """Draw the frame's cable bonds (element pairs) into ``img`` (bottom-up rows) in place."""
    b = frame.bonds
    if b.shape[0] == 0:
        return
    a = frame.pos[b[:, 0]]
    c = frame.pos[b[:, 1]].copy()
    if frame.periodic_x:
        c[:, 0] -= frame.Lx * np.round((c[:, 0] - a[:, 0]) / frame.Lx)
    length = np.hypot(*(c - a).T)
    n = np.maximum(2, np.ceil(length / (0.5 * min(vimg.dx, vimg.dy))).astype(np.int64) + 1)
    seg = np.repeat(np.arange(len(b)), n)
    start = np.repeat(np.cumsum(n) - n, n)
    t = (np.arange(n.sum()) - start) / np.repeat(n - 1, n)
    pts = a[seg] + (c[seg] - a[seg]) * t[:, None]
    ny, nx = img.shape[:2]
    i = np.floor(pts[:, 0] / vimg.dx).astype(np.int64)
    j = np.floor((pts[:, 1] - vimg.y0) / vimg.dy).astype(np.int64)
    if frame.periodic_x:
        i %= nx
    ok = (i >= 0) & (i < nx) & (j >= 0) & (j < ny)
    img[j[ok], i[ok]] = rgb


class TimeStamp:
    """Rasterises short strings (the time stamp) with matplotlib's FreeType font."""

    def __init__(self, size_px: int = 18):
        from matplotlib import font_manager, ft2font

        self._font = ft2font.FT2Font(font_manager.findfont("DejaVu Sans"))
        self._font.set_size(size_px, 72)

    def mask(self, text: str) -> np.ndarray:
        self._font.set_text(text, 0.0)
        self._font.draw_glyphs_to_bitmap(antialiased=True)
        return np.asarray(self._font.get_image(), np.float32) / 255.0

    def stamp(self, img: np.ndarray, text: str, xy=(8, 6), rgb=(0, 0, 0)) -> None:
        """Draw ``text`` into a top-down image at pixel ``xy`` (left, top), in place."""
        m = self.mask(text)
        h, w = m.shape
        x0, y0 = xy
        h = min(h, img.shape[0] - y0)
        w = min(w, img.shape[1] - x0)
        if h <= 0 or w <= 0:
            return
        m = m[:h, :w, None]
        region = img[y0 : y0 + h, x0 : x0 + w].astype(np.float32)
        img[y0 : y0 + h, x0 : x0 + w] = (region * (1 - m) + np.asarray(rgb, np.float32) * m).astype(
            np.uint8
        )


def movie_frame(
    frame: Frame,
    *,
    color: str = "type",
    resolution: float = 0.1,
    y_range: tuple[float, float] | None = None,
    vmax: float | None = None,
    cable: bool = False,
    stamp: TimeStamp | None = None,
    block: int = 16,
) -> np.ndarray:
    """One top-down RGB movie frame, padded to a multiple of ``block`` pixels."""
    vimg = voronoi(frame, resolution=resolution, y_range=y_range)
    img = voronoi_rgb(frame, vimg, color, vmax)
    if cable:
        draw_bonds(img, frame, vimg)
    img = img[::-1]
    ny, nx = img.shape[:2]
    H, W = -(-ny // block) * block, -(-nx // block) * block
    if (H, W) != (ny, nx):
        pad = np.empty((H, W, 3), np.uint8)
        pad[:] = BACKGROUND
        pad[H - ny :, :nx] = img
        img = pad
    if stamp is not None:
        stamp.stamp(img, f"t = {frame.time:.1f}")
    return np.ascontiguousarray(img)


def _progress(total, enabled):
    from tqdm import tqdm

    return tqdm(total=total, unit="frame", disable=not enabled, file=sys.stderr)


def render_movie(
    run: str | os.PathLike,
    path: str | os.PathLike | None = None,
    *,
    color: str = "type",
    fps: int = 15,
    cable: bool = False,
    resolution: float | None = None,
    max_pixels: int = 1280,
    every: int = 1,
    progress: bool | None = None,
    quality: int = 6,
) -> Path:
    """Write an MP4 of the Voronoi picture of every ``every``-th frame of a run.

    The picture covers the full box width and, in height, the bottom wall up to 3 l0 above the
    highest element seen in the run (the empty top of the box is cropped). The pixel size is
    ``resolution`` [l0] (default: 0.1 l0, coarser if needed so the longer side is at most
    ``max_pixels``). Colour scales of ``speed`` and ``traction`` are fixed over the movie (99th
    percentile over up to 20 sampled frames). Returns the path of the MP4 (default
    ``run/movie_<color>.mp4``).
    """
    import imageio_ffmpeg

    if color not in COLOR_MODES:
        raise ValueError(f"unknown colour mode {color!r}; choose from {', '.join(COLOR_MODES)}")
    if fps < 1:
        raise ValueError("fps must be at least 1")
    with open_trajectory(run) as traj:
        n = len(traj)
        if n == 0:
            raise ValueError(f"{traj.path} holds no frames")
        idx = list(range(0, n, max(1, every)))
        run_dir = traj.path.parent
        out = Path(path) if path is not None else run_dir / f"movie_{color}.mp4"
        first = traj[idx[0]]
        ymax = 0.0
        sample = idx[:: max(1, len(idx) // 20)]
        vals = []
        for k in idx:
            fr = traj[k]
            if fr.n_elements:
                ymax = max(ymax, float(fr.pos[:, 1].max()))
            if k in sample and color in ("speed", "traction") and fr.n_elements:
                vals.append(np.percentile(cell_values(fr, color), 99))
        vmax = float(np.max(vals)) if vals and np.max(vals) > 0 else None
        ytop = min(first.Ly, ymax + 3.0) if ymax > 0 else first.Ly
        if resolution is None:
            resolution = max(0.1, max(first.Lx, ytop) / max_pixels)
        stamp = TimeStamp(size_px=max(12, int(round(min(first.Lx, ytop) / resolution / 30))))
        img0 = movie_frame(first, color=color, resolution=resolution, y_range=(0.0, ytop),
                           vmax=vmax, cable=cable, stamp=stamp)
        H, W = img0.shape[:2]
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_name(out.stem + ".part" + out.suffix)
        writer = imageio_ffmpeg.write_frames(
            str(tmp), (W, H), fps=fps, macro_block_size=1, quality=quality,
            ffmpeg_log_level="error",
        )
        writer.send(None)
        enabled = sys.stderr.isatty() if progress is None else progress
        try:
            with _progress(len(idx), enabled) as bar:
                for m, k in enumerate(idx):
                    img = img0 if m == 0 else movie_frame(
                        traj[k], color=color, resolution=resolution, y_range=(0.0, ytop),
                        vmax=vmax, cable=cable, stamp=stamp)
                    if img.shape[:2] != (H, W):  # box changed size: keep the first frame's
                        fixed = np.empty((H, W, 3), np.uint8)
                        fixed[:] = BACKGROUND
                        h, w = min(H, img.shape[0]), min(W, img.shape[1])
                        fixed[H - h :, :w] = img[img.shape[0] - h :, :w]
                        img = fixed
                    writer.send(img)
                    bar.update(1)
        finally:
            writer.close()
        os.replace(tmp, out)
    return out
