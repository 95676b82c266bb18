"""``epifinger fields``, ``figures`` and ``movie``: the commands that draw.

They stand above the analysis (``render`` imports ``analysis``, never the other way round).
:func:`add_parsers` adds the three subcommands to the top-level parser; :func:`main` builds a
standalone parser with them and the analysis commands of :mod:`epifinger.analysis.cli`, in the
order ``epifinger --help`` lists them (for tests and ``python -m``). The run is opened, its
times and windows checked and every refusal made with that module's helpers, so the exit codes
are the same: 0 on success, 2 on bad input (one line on stderr, ``epifinger COMMAND: MSG``, no
traceback). An input that could not take effect (a time outside the run's frames, a window
reaching before its first frame, a grid or pixel larger than the box, ``--every`` beyond the
frames) is refused, naming the option and the range it may take; where a refusal would be
wrong (``movie --cable`` on a run without cable links, a time between two frames) a line on
stderr says what is done instead.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from ..analysis.cli import (_BadInput, _check_window, _fail, _open, _time_option, _window_option,
                            add_analyze_parser, add_compare_parser, frame_index)
from ..analysis.runinfo import run_d_max
from ..analysis.measure import FrameMeasures
from ..analysis.window import check_window
from ..cliparse import OneLineParser

__all__ = ["add_parsers", "add_all_parsers", "main", "fields_name", "fields_run",
           "write_demo_outputs"]


def _warn(msg: str) -> None:
    from ..cliparse import warn_line
    warn_line(msg)


def _output_folder(folder, kind: str, *, option: str, command: str,
                   default: bool) -> Path:
    """Check the folder a command writes its files into (:func:`epifinger.outdir.check_output`,
    mode ``files``): new, empty, or one of ``kind`` (not a run folder itself, whose files
    would then be ones a run folder does not hold).  A default folder (``RUN/figures``,
    ``RUN/fields``) written before folders carried a marker, holding only files of its kind, is
    taken as epifinger's and marked."""
    from ..outdir import OutputRefused, check_output, folder_kind, mark_folder, unknown_entries

    p = Path(folder)
    if (default and p.is_dir() and folder_kind(p) is None and any(p.iterdir())
            and not unknown_entries(p, kind)):
        mark_folder(p, kind)
    try:
        # the name as given: '' is refused as empty (Path('') would be the working directory)
        return check_output(folder, "files", kind=kind, option=option, command=command)
    except OutputRefused as e:
        raise _BadInput(str(e)) from None


def _cmd_figures(args) -> int:
    from .figures import render_figures
    from .movie import time_label

    try:
        traj = _open(args.out)
        with traj:
            frame_index(traj, args.time)
            if args.t_removal is not None:
                frame_index(traj, args.t_removal, "--t-removal", notes=False)
            folder = traj.path.parent / "figures"
        _output_folder(folder, "figures", option="figures folder", default=True,
                       command="epifinger figures")
    except _BadInput as e:
        return _fail(str(e), "figures")
    rep = render_figures(args.out, args.time, t_removal=args.t_removal)
    print(f"figures of {args.out} at {time_label(rep.time)} (PNG, PDF and CSV each):")
    for name, paths in rep.written.items():
        print(f"  wrote   {paths[0].stem}")
    by_reason: dict[str, list[str]] = {}
    for name, why in rep.skipped.items():
        by_reason.setdefault(why, []).append(name)
    for why, names in by_reason.items():
        print(f"  skipped {', '.join(names)}: {why}")
    print(f"wrote {len(rep.paths)} files to {rep.folder}")
    return 0


def _movie_output(args, traj) -> Path | None:
    """The movie file of ``-o FILE`` checked (None: the default ``RUN/movie_<color>.mp4``).

    ``-o FILE`` (:func:`epifinger.outdir.check_output_file`): an empty name, a folder, a file
    directly in the home folder or the root, or a name that the epifinger folder it would go
    into never holds, is refused; an existing FILE is replaced only with ``--force``.  The
    default file of a run folder is epifinger's and is replaced (``--force`` has no effect
    there: a warning says so); next to a bare GSD file (no epifinger folder around it) it needs
    ``--force`` too.
    """
    from ..outdir import OutputRefused, check_output_file, folder_kind
    from .movie import MOVIE_FORMATS

    if args.output is None:
        default = traj.path.parent / f"movie_{args.color}.mp4"
        if default.is_dir():
            raise _BadInput(f"{default} is a folder, not a file; give -o FILE")
        if folder_kind(default.parent) is not None:
            if args.force:
                _warn(f"--force has no effect without -o: the movie of the run folder "
                      f"({default}) is epifinger's and is replaced anyway")
        elif default.exists() and not args.force:
            raise _BadInput(f"{default} exists and is not in an epifinger folder; use --force "
                            "to replace it, or -o FILE")
        return None
    try:
        return check_output_file(args.output, force=args.force, formats=MOVIE_FORMATS)
    except OutputRefused as e:
        raise _BadInput(str(e)) from None


def _movie_checks(args, traj) -> None:
    """Options that could not take effect on this run: refused (or, for --cable, a warning)."""
    n = len(traj)
    if n > 1 and args.every >= n:
        raise _BadInput(f"--every {args.every}: the run has {n} frames, so the movie would hold "
                        f"only the first; give K from 1 to {n - 1}")
    if args.resolution is not None and args.size is not None:
        raise _BadInput("--resolution and --size both set the pixel size: give one (--size "
                        "is used only without --resolution)")
    first = traj[0]
    side = min(first.Lx, first.Ly)
    if args.resolution is not None and args.resolution > side / 16:
        raise _BadInput(f"--resolution {args.resolution:g}: coarser than the box "
                        f"({first.Lx:g} x {first.Ly:g} l0) can show (fewer than 16 pixels "
                        f"across); give a pixel size from 0 to {side / 16:g} l0")
    if args.cable and not _has_bonds(traj.path):
        _warn(f"--cable: {traj.path} holds no cable links in any frame (cable.enabled = false, "
              "or no boundary cells); nothing to draw")


def _has_bonds(path) -> bool:
    import gsd.fl

    with gsd.fl.open(str(path), "r") as f:
        for k in range(f.nframes):
            if f.chunk_exists(frame=k, name="bonds/N") and \
                    int(f.read_chunk(frame=k, name="bonds/N")[0]) > 0:
                return True
    return False


def _cmd_movie(args) -> int:
    from .movie import MOVIE_FORMATS, render_movie

    if args.fps < 1:
        return _fail(f"--fps must be an integer >= 1, got {args.fps}", "movie")
    if args.every < 1:
        return _fail(f"--every must be an integer >= 1 (use every K-th frame), got "
                     f"{args.every}", "movie")
    if args.size is not None and args.size < 16:
        return _fail(f"--size must be at least 16 pixels, got {args.size}", "movie")
    if args.output and Path(args.output).suffix.lower() not in MOVIE_FORMATS \
            and not Path(args.output).is_dir():
        return _fail(f"-o {args.output}: the movie is written as MP4 or GIF; give a file name "
                     f"ending in {' or '.join(MOVIE_FORMATS)}", "movie")
    try:
        traj = _open(args.out)
        with traj:
            output = _movie_output(args, traj)
            _movie_checks(args, traj)
    except _BadInput as e:
        return _fail(str(e), "movie")
    try:
        path = render_movie(args.out, output, color=args.color, fps=args.fps,
                            cable=args.cable, resolution=args.resolution,
                            size=1080 if args.size is None else args.size,
                            every=args.every, legend=not args.no_legend,
                            progress=None if not args.quiet else False)
    except ValueError as e:
        return _fail(str(e), "movie")
    except (OSError, RuntimeError) as e:  # ffmpeg could not write the file
        lines = [ln.strip() for ln in str(e).splitlines() if ln.strip()]
        return _fail(f"cannot write the movie {args.output or ''}: "
                     f"{lines[-1] if lines else type(e).__name__}".replace("  ", " "), "movie")
    print(path)
    return 0


def fields_name(time: float, grid: float, window: float, kernel: str = "box",
                width: float | None = None) -> str:
    """The stem of the files of ``epifinger fields``: every option that changes them, e.g.
    ``fields_t100_grid2_window10`` (boxes) or ``fields_t100_grid2_window10_gauss3``."""
    from .figures import time_tag

    tail = "" if kernel == "box" else f"_gauss{3.0 if width is None else width:g}"
    return f"fields_{time_tag(time)}_grid{grid:g}_window{window:g}{tail}"


def fields_run(out: str, time: float | None = None, *, window: float | None = None,
               grid: float = 2.0, output: str | None = None, notes: bool = False,
               kernel: str = "box", width: float | None = None) -> list[Path]:
    """Write the coarse fields of run ``out`` at ``time``: NetCDF, CSV and PNG; returns the paths.

    The files are ``fields_tT_gridL_windowW.nc``, ``.csv`` and ``.png`` (:func:`fields_name`)
    in ``output`` (default ``OUT/fields``), so fields of other times, grids or windows never
    overwrite each other. See :func:`epifinger.analysis.fields.coarse_fields`. Raises
    ``_BadInput`` before anything is written for a missing run, a time outside its frames, a
    window that is negative or reaches before the first frame (None: the default 10 t0), a grid
    <= 0 or larger than the box, or an output folder that holds files epifinger did not write.
    """
    from ..analysis.fields import coarse_fields
    from ..outdir import folder_kind, mark_folder

    if not (float(grid) > 0 and math.isfinite(grid)):
        raise _BadInput(f"--grid {grid}: must be a box side in l0 > 0")
    if kernel not in ("box", "gaussian"):
        raise _BadInput(f"--kernel {kernel}: box or gaussian")
    if width is not None and kernel == "box":
        raise _BadInput("--width: the Gaussian's width; give it with --kernel gaussian")
    if width is not None and not (float(width) > 0 and math.isfinite(width)):
        raise _BadInput(f"--width {width}: must be a standard deviation in l0 > 0")
    if window is not None:
        try:
            check_window(window)
        except ValueError as e:
            raise _BadInput(f"--window: {e}") from None
    traj = _open(out)
    with traj:
        k = frame_index(traj, time, notes=notes)
        window = _check_window(traj, k, window)
        fr = FrameMeasures(traj, k, window=window).frame
        d_max = run_d_max(traj.path)
        forces, stress_frames = _stress_inputs(traj, k, window)
        folder = Path(output) if output is not None else traj.path.parent / "fields"
    side = min(fr.Lx, fr.Ly)
    if grid > side:
        raise _BadInput(f"--grid {grid:g}: larger than the box ({fr.Lx:g} x {fr.Ly:g} l0), "
                        f"whose fields would be one box; give a box side from 0 to {side:g} l0")
    if output is not None:
        folder = _output_folder(output, "fields", option="-o", default=False,
                                command="epifinger fields")
    else:
        _output_folder(folder, "fields", option="fields folder", default=True,
                       command="epifinger fields")
    f = coarse_fields(fr, grid, window=window, forces=forces, stress_frames=stress_frames,
                      kernel=kernel, width=width)
    from .fields import plot_fields

    folder.mkdir(parents=True, exist_ok=True)
    if folder_kind(folder) is None:
        mark_folder(folder, "fields")
    stem = folder / fields_name(fr.time, grid, window, kernel, width)
    paths = f.write(stem)
    fig = plot_fields(fr, f, d_max=d_max)
    png = stem.with_name(stem.name + ".png")
    fig.savefig(png, dpi=150)
    import matplotlib.pyplot as plt
    plt.close(fig)
    return [*paths, png]


def _stress_inputs(traj, k: int, window: float):
    """The run's force parameters and the frames whose stresses the fields average (those of
    the traction's window, :func:`~epifinger.analysis.window.window_traction`); ``(None,
    None)`` without a readable ``config.toml`` next to the trajectory (no stress then)."""
    from ..analysis.stress import ForceModel
    from ..params import ConfigError

    try:
        forces = ForceModel.from_run(traj.path)
    except (OSError, ConfigError):
        return None, None
    times = traj.times
    ks = [j for j in range(k, -1, -1) if times[j] >= times[k] - window - 1e-6]
    return forces, [traj[j] for j in ks]


def _cmd_fields(args) -> int:
    try:
        paths = fields_run(args.out, args.time, window=args.window, grid=args.grid,
                           output=args.output, notes=True, kernel=args.kernel,
                           width=args.width)
    except _BadInput as e:
        return _fail(str(e), "fields")
    for p in paths:
        print(p)
    return 0


def _positive_float(s):
    try:
        v = float(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {s!r}") from None
    if not (v > 0 and math.isfinite(v)):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {s}")
    return v


def _int(s: str) -> int:
    try:
        return int(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {s!r}") from None


def add_parsers(subparsers) -> None:
    """Add ``fields``, ``figures`` and ``movie`` to the subparsers of the top-level CLI."""
    p = subparsers.add_parser(
        "fields", help="coarse velocity and traction fields (PIV, traction microscopy)",
        description="The coarse-grained velocity (cell displacements over a window, as PIV "
        "measures it) and traction stress (the traction T = xi v - m of the elements per box "
        "area, averaged over the window's frames, as traction microscopy gives it) and the "
        "intercellular stress (sxx, sxy, syy: the virials of the pair forces split over the "
        "boxes by length, per box area, tension positive, as monolayer stress microscopy "
        "reports it; with s_mean, s1, s2, s_angle; averaged over the same frames; from the "
        "run's config.toml, none without it) on square boxes, at time T. Writes "
        "OUT/fields/fields_tT_gridL_windowW.nc (NetCDF: "
        "xarray.open_dataset), .csv (one row per non-empty box) and .png (velocity arrows "
        "over the Voronoi picture, traction as a colour map), so other times, grids and "
        "windows never overwrite them. Lengths in l0, speeds in l0/t0, tractions in F0/l0^2, "
        "stresses in F0/l0.")
    p.add_argument("out", metavar="OUT", help="run folder (holding trajectory.gsd)")
    _time_option(p)
    _window_option(p)
    p.add_argument("--grid", type=_positive_float, default=2.0, metavar="L",
                   help="box side [l0], > 0 and at most the box's shorter side (default 2)")
    p.add_argument("--kernel", choices=("box", "gaussian"), default="box",
                   help="coarse-graining of the traction and the stress: box (sums per box "
                   "area, pairs split over the boxes by length; default) or gaussian (smooth "
                   "fields at the box centres, the Gaussian of standard deviation --width; "
                   "files named ..._gaussW; docs/ANALYSIS.md)")
    p.add_argument("--width", type=_positive_float, default=None, metavar="W",
                   help="with --kernel gaussian: the Gaussian's standard deviation [l0] "
                   "(default 3)")
    p.add_argument("-o", "--output", default=None, metavar="DIR",
                   help="folder for the files: a new or empty one, or a fields folder "
                   "epifinger wrote (default: OUT/fields; not a run folder itself)")
    p.set_defaults(func=_cmd_fields)

    p = subparsers.add_parser(
        "figures", help="the paper's figure panels as PNG, PDF and CSV",
        description="Write the figure panels of a run at time T (PNG, PDF and the CSV of what "
        "each plots) into OUT/figures/, named NAME_tT (e.g. front_t610.png), so panels of "
        "different times do not overwrite each other. Prints which panels were written and "
        "which were skipped, and why.")
    p.add_argument("out", metavar="OUT", help="run folder (holding trajectory.gsd)")
    _time_option(p)
    p.add_argument("--t-removal", type=float, default=None, metavar="TR",
                   help="leader-removal time [t0] of an ablation run, within the run's frames "
                   "(default: detected)")
    p.set_defaults(func=_cmd_figures)

    p = subparsers.add_parser(
        "movie", help="an MP4 (or GIF) of the Voronoi picture through the run",
        description="Render the Voronoi picture of every frame to an MP4 (H.264, through "
        "imageio-ffmpeg) or, for -o FILE.gif, a GIF. By default the longer side of the picture "
        "is 1080 px (at least 8 px per l0), and a band under it holds the time stamp "
        "(t = 60 t0) and the legend of the cell types or the colour bar of the scalar.")
    p.add_argument("out", metavar="OUT", help="run folder (holding trajectory.gsd)")
    p.add_argument("--color", choices=["type", "speed", "traction", "g"], default="type",
                   help="colour cells by type, speed [l0/t0], traction magnitude [F0] of the "
                   "nearer element, or graded value g (0..1) (default: type)")
    p.add_argument("--fps", type=_int, default=15, metavar="N",
                   help="frames per second, >= 1 (default 15)")
    p.add_argument("--cable", action="store_true", help="draw cable links (GSD bonds) if present")
    p.add_argument("-o", "--output", default=None, metavar="FILE",
                   help="output file, .mp4 or .gif; an existing file is replaced only with "
                   "--force (default: OUT/movie_<color>.mp4, replaced)")
    p.add_argument("--force", action="store_true",
                   help="replace the file of -o FILE if it exists")
    p.add_argument("--resolution", type=_positive_float, default=None, metavar="DX",
                   help="pixel size [l0], at most 1/16 of the box's shorter side (default: "
                   "from --size; not with --size)")
    p.add_argument("--size", type=_int, default=None, metavar="PX",
                   help="pixels on the longer side of the picture, but never fewer than 8 per "
                   "l0 (default 1080; not with --resolution)")
    p.add_argument("--every", type=_int, default=1, metavar="K",
                   help="use every K-th frame, K >= 1 and below the number of frames "
                   "(default 1: all)")
    p.add_argument("--no-legend", action="store_true",
                   help="no band with legend or colour bar (the time stamp goes top-left)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_movie)


def add_all_parsers(subparsers) -> None:
    """Add the analysis commands and the drawing commands, in the order ``epifinger --help``
    lists them: ``analyze``, ``fields``, ``figures``, ``movie``, ``compare``."""
    add_analyze_parser(subparsers)
    add_parsers(subparsers)
    add_compare_parser(subparsers)


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="epifinger", description="epifinger analysis and drawing "
                           "commands")
    sub = parser.add_subparsers(dest="command", required=True)
    add_all_parsers(sub)
    return parser


def main(argv=None) -> int:
    """Standalone entry point with the analysis and drawing subcommands."""
    from ..cliparse import run_command

    return run_command(build_parser(), argv)


def write_demo_outputs(out_dir) -> list[Path]:
    """Movie and figures of a run folder (see :func:`epifinger.render.write_demo_outputs`)."""
    from . import write_demo_outputs as _w

    return _w(out_dir)


if __name__ == "__main__":
    sys.exit(main())
