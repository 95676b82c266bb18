"""Movies of the Voronoi picture through a run (the paper's Movies S1-S7).

Frames are composed directly as RGB arrays (colour look-up tables on the label image, cable links
drawn by sampling points along each bond, a time stamp rasterised with matplotlib's FreeType
wrapper) and piped to ffmpeg by ``imageio-ffmpeg``. The band under the picture (the legend of the
types, or the colour bar of the scalar) is drawn once per movie with matplotlib and pasted into
every frame; no matplotlib figure is drawn per frame, which keeps rendering at tens of frames per
second.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np

from .._notebook import in_notebook as _in_notebook
from ..analysis.frames import TYPE_BOUNDARY, TYPE_LEADER, Frame, open_trajectory
from ..analysis.runinfo import run_d_max
from ..analysis.voronoi import VoronoiImage, voronoi

__all__ = ["COLOR_MODES", "MOVIE_FORMATS", "voronoi_rgb", "render_movie", "movie_frame",
           "legend_band", "movie_resolution", "time_label", "TimeStamp", "type_handles",
           "TYPE_LABELS", "L0_MICROMETRES", "draw_scale_bar", "scale_bar_length", "scale_label"]

COLOR_MODES = ("type", "speed", "traction", "g")
MOVIE_FORMATS = (".mp4", ".gif")
DEFAULT_SIZE = 1080  # pixels on the long side of the picture
MIN_PX_PER_L0 = 8  # a cell (about 1 l0) stays visible
COLOR_LABELS = {"speed": "cell speed [l0/t0]", "traction": "|traction| of the element [F0]",
                "g": "graded value g"}
BACKGROUND = np.array([250, 250, 250], np.uint8)
LEADER_RGB = np.array([214, 39, 40], np.uint8)
BOUNDARY_RGB = np.array([31, 119, 180], np.uint8)
CABLE_RGB = np.array([20, 20, 20], np.uint8)
_CMAPS = {"speed": "viridis", "traction": "magma", "g": "plasma"}
#: legend labels of the type colours, shared by the movie's band and the figures
TYPE_LABELS = ("regular (colour per cell)", "boundary", "leader")
#: l0 in micrometres for the scale bar's second label: a calibration, not a model value (an
#: MDCK cell of 150-250 um^2 at the strip's 1.15 l0^2 per cell gives l0 of 11-15 um;
#: docs/MODEL.md, "Mapping to um, hours and Pa")
L0_MICROMETRES = 12.0
_NICE = (1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0)


def scale_bar_length(width: float) -> float:
    """The scale bar's length [l0] for a picture ``width`` l0 wide: the longest of 1, 2, 5, 10,
    20, 50, 100 l0 that is at most a fifth of the width (1 l0 for narrower pictures)."""
    fits = [v for v in _NICE if v <= 0.2 * width]
    return fits[-1] if fits else _NICE[0]


def scale_label(length: float, l0_um: float = L0_MICROMETRES) -> str:
    """``10 l0 = 120 µm`` (the bar's length in l0 and, at ``l0_um`` µm per l0, in µm)."""
    return f"{length:g} l0 = {length * l0_um:g} \u00b5m"


def draw_scale_bar(img: np.ndarray, resolution: float, stamp: "TimeStamp", *,
                   l0_um: float = L0_MICROMETRES, margin_px: int = 8) -> float:
    """Draw a scale bar into the top-right corner of a top-down picture of pixel size
    ``resolution`` [l0], ``margin_px`` from the edges, with its label (:func:`scale_label`) to
    its left, in place; returns its length [l0]."""
    h, w = img.shape[:2]
    length = scale_bar_length(w * resolution)
    n = max(1, int(round(length / resolution)))
    text = scale_label(length, l0_um)
    th, tw = stamp.mask(text).shape
    thick = max(2, h // 200)
    x1 = w - margin_px
    x0 = max(0, x1 - n)
    yb = margin_px + max(0, (th - thick) // 2)  # the bar level with the label's middle
    img[yb:yb + thick, x0:x1] = CABLE_RGB
    stamp.stamp(img, text, xy=(max(0, x0 - tw - margin_px), margin_px))
    return length


def time_label(t: float) -> str:
    """The one time format of movies, figures and snapshots: ``t = 60 t0`` (at most 2 decimals)."""
    s = f"{float(t):.2f}".rstrip("0").rstrip(".")
    return f"t = {'0' if s in ('-0', '') else s} t0"


def movie_resolution(Lx: float, height: float, size: int = DEFAULT_SIZE) -> float:
    """Default pixel size [l0]: ``size`` pixels on the longer side of the picture, but never
    fewer than 8 pixels per l0 (a large box gives a larger movie rather than invisible cells)."""
    return min(max(Lx, height) / size, 1.0 / MIN_PX_PER_L0)


def type_handles(edgecolor="0.45") -> list:
    """Legend patches of the ``type`` colours: regular (their mean pale colour), boundary, leader.

    One definition for the movie's band and the figures, so a colour means the same everywhere.
    """
    from matplotlib.patches import Patch

    regular = np.clip(_PALE.mean(0), 0, 255) / 255.0
    colours = (regular, BOUNDARY_RGB / 255.0, LEADER_RGB / 255.0)
    return [Patch(fc=c, ec=edgecolor, label=lab) for c, lab in zip(colours, TYPE_LABELS)]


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
    frame: Frame,
    vimg: VoronoiImage,
    color: str = "type",
    vmax: float | None = None,
    edge_width: int = 1,
) -> np.ndarray:
    """RGB image (ny, nx, 3) uint8 of the Voronoi picture; row 0 is the bottom of the box.

    ``color``: ``type`` (regular cells in pale varied colours, boundary blue, leader red),
    ``speed`` (cell speed, viridis, 0..vmax), ``traction`` (|T| of the nearer element, magma,
    0..vmax) or ``g`` (graded value, plasma, 0..1). Cell borders are darkened over
    ``edge_width`` pixels (a picture on a fine grid needs more than one to show them).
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
    for _ in range(1, edge_width):  # widen toward the lower-left, within the tissue
        grown = edge.copy()
        grown[:, :-1] |= edge[:, 1:]
        grown[:-1, :] |= edge[1:, :]
        edge = grown & inside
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
    band: np.ndarray | None = None,
    d_max: float = 0.75,
    block: int = 16,
    scale_bar: bool = True,
) -> np.ndarray:
    """One top-down RGB movie frame, padded to a multiple of ``block`` pixels.

    ``band`` (:func:`legend_band`, as wide as the padded picture) goes under the picture, with
    the time stamp at its left; without a band the stamp is drawn in the top-left corner.
    With ``scale_bar`` (and a ``stamp`` to write its label) the picture's top-right corner
    holds a scale bar labelled in l0 and µm (:func:`draw_scale_bar`).
    """
    vimg = voronoi(frame, resolution=resolution, y_range=y_range, d_max=d_max)
    img = voronoi_rgb(frame, vimg, color, vmax)
    if cable:
        draw_bonds(img, frame, vimg)
    img = np.ascontiguousarray(img[::-1])
    if scale_bar and stamp is not None:
        draw_scale_bar(img, vimg.dx, stamp)
    ny, nx = img.shape[:2]
    hb = 0 if band is None else band.shape[0]
    W = -(-nx // block) * block
    if band is not None and band.shape[1] != W:
        raise ValueError(f"the band is {band.shape[1]} px wide, the frame {W} px")
    H = -(-(ny + hb) // block) * block
    if (H, W) != (ny, nx):
        pad = np.empty((H, W, 3), np.uint8)
        pad[:] = BACKGROUND
        pad[H - hb - ny : H - hb, :nx] = img
        img = pad
    if band is not None:
        img[H - hb :] = band
    if stamp is not None:
        text = time_label(frame.time)
        if band is None:
            stamp.stamp(img, text)
        else:
            th = stamp.mask(text).shape[0]
            stamp.stamp(img, text, xy=(max(4, hb // 6), H - hb + max(0, (hb - th) // 2)))
    return np.ascontiguousarray(img)


def band_height(width: int) -> int:
    """Height [px] of the legend band under a picture ``width`` pixels wide."""
    return int(np.clip(round(width / 16), 40, 96))


def legend_band(
    width: int,
    color: str = "type",
    *,
    vmax: float | None = None,
    cable: bool = False,
    height: int | None = None,
) -> np.ndarray:
    """The band under the movie's picture (RGB, ``height`` x ``width``), drawn with matplotlib.

    ``type``: a legend of the cell types (and of the cable with ``cable``); ``speed``,
    ``traction``, ``g``: a colour bar from 0 to ``vmax`` (1 for g) with its quantity and unit.
    The left quarter is left free for the time stamp.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    if color not in COLOR_MODES:
        raise ValueError(f"unknown colour mode {color!r}; choose from {', '.join(COLOR_MODES)}")
    h = height or band_height(width)
    dpi = 100.0
    bg = BACKGROUND / 255.0
    fig = Figure(figsize=(width / dpi, h / dpi), dpi=dpi, facecolor=bg)
    FigureCanvasAgg(fig)
    font = max(7.0, 0.26 * h * 72.0 / dpi)  # points
    cable_handle = Line2D([], [], color=CABLE_RGB / 255.0, lw=1.5, label="cable link")
    if color == "type":
        handles = type_handles()
        if cable:
            handles.append(cable_handle)
        ncol = len(handles) if width >= 640 else 2
        fig.legend(handles=handles, loc="center right", ncol=ncol, frameon=False, fontsize=font,
                   handlelength=1.2, columnspacing=1.0, borderaxespad=0.2, labelspacing=0.2)
    else:
        top = 1.0 if color == "g" else float(vmax) if vmax else 1.0
        x0 = 0.62 if cable else 0.5
        cax = fig.add_axes((x0, 0.52, 0.96 - x0, 0.26))
        sm = ScalarMappable(norm=Normalize(0.0, top), cmap=_CMAPS[color])
        cb = fig.colorbar(sm, cax=cax, orientation="horizontal")
        cb.ax.tick_params(labelsize=0.85 * font, length=2, pad=1)
        cb.outline.set_linewidth(0.5)
        fig.text(x0 - 0.01, 0.65, COLOR_LABELS[color], ha="right", va="center", fontsize=font)
        if cable:
            fig.legend(handles=[cable_handle], loc="center", bbox_to_anchor=(0.33, 0.5),
                       frameon=False, fontsize=font, handlelength=1.2)
    fig.canvas.draw()
    rgb = np.asarray(fig.canvas.buffer_rgba())[..., :3]
    out = np.empty((h, width, 3), np.uint8)
    out[:] = BACKGROUND
    hh, ww = min(h, rgb.shape[0]), min(width, rgb.shape[1])
    out[:hh, :ww] = rgb[:hh, :ww]
    return out


def _progress(total, enabled):
    from tqdm.auto import tqdm  # a widget in Jupyter, text on a terminal

    return tqdm(total=total, unit="frame", disable=not enabled, file=sys.stderr)


def render_movie(
    run: str | os.PathLike,
    path: str | os.PathLike | None = None,
    *,
    color: str = "type",
    fps: int = 15,
    cable: bool = False,
    resolution: float | None = None,
    size: int = DEFAULT_SIZE,
    every: int = 1,
    legend: bool = True,
    d_max: float | None = None,
    progress: bool | None = None,
    quality: int = 6,
) -> Path:
    """Write a movie (MP4, or GIF for a ``.gif`` path) of every ``every``-th frame of a run.

    The picture covers the full box width and, in height, the bottom wall up to 3 l0 above the
    highest element seen in the run (the empty top of the box is cropped). The pixel size is
    ``resolution`` [l0] (default: ``size`` pixels on the longer side, at least 8 pixels per l0).
    With ``legend`` a band under the picture holds the time stamp (``t = 60 t0``) and the
    legend of the types (``type``) or the colour bar (``speed``, ``traction``, ``g``). Colour
    scales of ``speed`` and ``traction`` are fixed over the movie (99th percentile over up to 20
    sampled frames). ``d_max``: D_max of the Voronoi picture (default: ``analysis.D_max`` of the
    run's config.toml, else 0.75). Returns the path of the movie (default
    ``run/movie_<color>.mp4``).
    """
    import imageio_ffmpeg

    if color not in COLOR_MODES:
        raise ValueError(f"unknown colour mode {color!r}; choose from {', '.join(COLOR_MODES)}")
    if fps < 1:
        raise ValueError(f"fps must be an integer >= 1, got {fps}")
    if every < 1:
        raise ValueError(f"every must be an integer >= 1 (every K-th frame), got {every}")
    if size < 16:
        raise ValueError(f"size must be at least 16 pixels, got {size}")
    if path is not None and Path(path).suffix.lower() not in MOVIE_FORMATS:
        raise ValueError(f"{path}: a movie file must end in {' or '.join(MOVIE_FORMATS)} "
                         "(MP4 or GIF)")
    with open_trajectory(run) as traj:
        n = len(traj)
        if n == 0:
            raise ValueError(f"{traj.path} holds no frames")
        if d_max is None:
            d_max = run_d_max(traj.path)
        idx = list(range(0, n, every))
        run_dir = traj.path.parent
        out = Path(path) if path is not None else run_dir / f"movie_{color}.mp4"
        gif = out.suffix.lower() == ".gif"
        first = traj[idx[0]]
        ymax = 0.0
        sample = set(idx[:: max(1, len(idx) // 20)])
        vals = []
        for k in idx:
            fr = traj[k]
            if fr.n_elements:
                ymax = max(ymax, float(fr.pos[:, 1].max()))
            if k in sample and color in ("speed", "traction") and fr.n_elements:
                vals.append(np.percentile(cell_values(fr, color), 99))
        # one scale for the whole movie (the colour bar's), 1 when nothing moves
        vmax = float(np.max(vals)) if vals and np.max(vals) > 0 else 1.0
        ytop = min(first.Ly, ymax + 3.0) if ymax > 0 else first.Ly
        if resolution is None:
            resolution = movie_resolution(first.Lx, ytop, size)
        nx_pad = -(-max(1, int(round(first.Lx / resolution))) // 16) * 16
        band = legend_band(nx_pad, color, vmax=vmax, cable=cable) if legend else None
        if band is not None:
            stamp = TimeStamp(size_px=max(10, int(round(0.4 * band.shape[0]))))
        else:
            stamp = TimeStamp(size_px=max(12, int(round(min(first.Lx, ytop) / resolution / 30))))
        kw = dict(color=color, resolution=resolution, y_range=(0.0, ytop), vmax=vmax,
                  cable=cable, stamp=stamp, band=band, d_max=d_max)
        img0 = movie_frame(first, **kw)
        H, W = img0.shape[:2]
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_name(out.stem + ".part" + out.suffix)
        if gif:  # one palette for the whole movie
            enc = dict(codec="gif", pix_fmt_out="rgb8", quality=None, output_params=[
                "-filter_complex", "split[a][b];[a]palettegen=stats_mode=full[p];[b][p]paletteuse"])
        else:
            enc = dict(quality=quality)
        writer = imageio_ffmpeg.write_frames(
            str(tmp), (W, H), fps=fps, macro_block_size=1, ffmpeg_log_level="error", **enc)
        writer.send(None)
        enabled = (sys.stderr.isatty() or _in_notebook()) if progress is None else progress
        try:
            with _progress(len(idx), enabled) as bar:
                for m, k in enumerate(idx):
                    img = img0 if m == 0 else movie_frame(traj[k], **kw)
                    if img.shape[:2] != (H, W):  # box changed size: keep the first frame's
                        fixed = np.empty((H, W, 3), np.uint8)
                        fixed[:] = BACKGROUND
                        h, w = min(H, img.shape[0]), min(W, img.shape[1])
                        fixed[H - h :, :w] = img[img.shape[0] - h :, :w]
                        img = fixed
                    writer.send(img)
                    bar.update(1)
        except BaseException:
            try:
                writer.close()
            finally:
                tmp.unlink(missing_ok=True)
            raise
        writer.close()
        os.replace(tmp, out)
    return out
