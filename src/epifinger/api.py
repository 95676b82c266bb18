"""The public Python API: the functions that the ``epifinger`` command calls.

``import epifinger`` gives :func:`prepare`, :func:`run`, :func:`resume`, :func:`open` and
:func:`analyze`. They take the same inputs as the command line (a preset name or a TOML file,
``section.key=value`` overrides, folders) and return what the engine and the analysis return, so
a script or a notebook does what ``epifinger prepare``, ``run``, ``resume`` and ``analyze`` do::

    import epifinger
    epifinger.prepare("demo", "strip/")
    epifinger.run("demo", "run1/", from_dir="strip/", until=200)
    epifinger.resume("run1/", until=300)
    with epifinger.open("run1/") as traj:
        df = traj.series()
    epifinger.analyze("run1/")["fingers"]

Every import of the engine or the analysis happens inside the functions, so ``import epifinger``
loads neither the engine nor its compiled step.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Sequence

if TYPE_CHECKING:  # only for the annotations
    from .analysis.frames import Trajectory
    from .params import Config
    from .runner import RunResult

__all__ = ["prepare", "run", "resume", "open", "analyze", "load_config"]


def load_config(config: str | os.PathLike | Config = "paper",
                overrides: Sequence[str] | str = (), *, protocol: str | None = None,
                until: float | None = None) -> Config:
    """Resolve a preset, a TOML file or a :class:`~epifinger.params.Config` with overrides.

    Parameters
    ----------
    config : str, path or Config
        A preset name (``epifinger presets``: ``"paper"``, ``"demo"``, ``"s1"``, ...), the path
        of a TOML file (which may start from a preset with ``preset = "NAME"``), or a
        ``Config`` object.
    overrides : sequence of str or str
        ``"section.key=value"`` strings, applied in order, as ``--set`` does on the command line
        (the value is read as a TOML value: ``"run.seed=3"``, ``'prepare.protocol="fill"'``).
    protocol : {"fill", "proliferate"}, optional
        How the strip is prepared (``prepare.protocol``), as ``--protocol``.
    until : float, optional
        End time of the run in t0 since the release (``run.until``), as ``--until``.

    Returns
    -------
    Config
        The fully resolved, validated configuration.

    Raises
    ------
    epifinger.params.ConfigError
        For an unknown preset, a missing file, or a key or value that is not allowed; the
        message names the key and what is allowed (a ``ValueError``).
    """
    from .io.config import load, parse_override
    from .params import Config, ConfigError

    sets = _overrides(overrides)
    if protocol is not None:
        sets.append(f'prepare.protocol="{protocol}"')
    if until is not None:
        sets.append(f"run.until={float(until)!r}")
    if isinstance(config, Config):
        cfg = config
        for o in sets:
            sec, name, value = parse_override(o)
            if sec not in cfg.to_dict() or not isinstance(cfg.to_dict()[sec], dict):
                raise ConfigError(f"--set {o!r}: no table [{sec}]")
            cfg = cfg.replace(**{sec: {name: value}})
        return cfg
    return load(config, sets)


def _overrides(overrides) -> list[str]:
    if overrides is None:
        return []
    if isinstance(overrides, str):
        return [overrides]
    return list(overrides)


def prepare(config: str | os.PathLike | Config, out: str | os.PathLike, *,
            overrides: Sequence[str] | str | None = None, protocol: str | None = None,
            force: bool = False, quiet: bool = False,
            threads: int | None = None) -> RunResult:
    """Prepare a walled strip once, to start runs from (``epifinger prepare``).

    Parameters
    ----------
    config : str, path or Config
        Preset name, TOML file or ``Config`` (see :func:`load_config`).
    out : str or path
        The prepare folder to create: ``config.toml``, ``prepare.gsd`` (frames of the
        preparation, negative times), ``checkpoint/``, ``summary.json`` and, when the strip is
        done, ``strip.npz``.
    overrides : sequence of str or str, optional
        ``"section.key=value"`` overrides (``--set``).
    protocol : {"fill", "proliferate"}, optional
        ``prepare.protocol`` (``--protocol``; docs/PROTOCOLS.md).
    force : bool
        Overwrite ``out`` if it exists (otherwise that is an error).
    quiet : bool
        No progress bar.
    threads : int, optional
        Threads of the compiled step (default ``NUMBA_NUM_THREADS``); the result does not
        depend on it.

    Returns
    -------
    epifinger.runner.RunResult
        ``path``, ``exit_reason`` (``"completed"``, ``"interrupted"``, ``"not steady"``),
        ``steps``, ``wall_time_s``, ``cells_start``, ``cells_end``, ``message``.

    Raises
    ------
    epifinger.params.ConfigError
        Bad input, or ``out`` exists without ``force``.
    epifinger.engine.SimulationError
        A blow-up (the message names the cell, the step and the cause).

    Examples
    --------
    >>> import epifinger
    >>> res = epifinger.prepare("demo", "strip/", force=True)  # doctest: +SKIP
    >>> res.exit_reason  # doctest: +SKIP
    'completed'
    """
    from .runner import prepare as _prepare

    cfg = load_config(config, _overrides(overrides), protocol=protocol)
    return _prepare(cfg, out, force=force, quiet=quiet, threads=threads)


def run(config: str | os.PathLike | Config, out: str | os.PathLike, *,
        from_dir: str | os.PathLike | None = None, until: float | None = None,
        overrides: Sequence[str] | str | None = None, protocol: str | None = None,
        force: bool = False, quiet: bool = False, threads: int | None = None) -> RunResult:
    """Release a strip and run it (``epifinger run``).

    Parameters
    ----------
    config : str, path or Config
        Preset name, TOML file or ``Config`` (see :func:`load_config`).
    out : str or path
        The run folder to create: ``config.toml``, ``trajectory.gsd`` (from the release,
        t = 0), ``checkpoint/``, ``summary.json``, ``strip/`` (docs/OUTPUT.md).
    from_dir : str or path, optional
        A finished prepare folder (:func:`prepare`) whose strip is copied into ``out/strip``.
        Without it the strip is prepared in ``out/strip`` first. The box of the config must be
        the strip's.
    until : float, optional
        End time in t0 since the release (``run.until``, ``--until``).
    overrides : sequence of str or str, optional
        ``"section.key=value"`` overrides (``--set``), e.g. ``["run.seed=2"]``.
    protocol : {"fill", "proliferate"}, optional
        ``prepare.protocol`` when the strip is prepared here.
    force : bool
        Overwrite ``out`` if it exists.
    quiet : bool
        No progress bar.
    threads : int, optional
        Threads of the compiled step; the result does not depend on it.

    Returns
    -------
    epifinger.runner.RunResult
        As for :func:`prepare`; ``exit_reason`` is ``"completed"`` or ``"interrupted"`` (Ctrl-C
        or SIGTERM: the run checkpointed and :func:`resume` continues it).

    Raises
    ------
    epifinger.params.ConfigError
        Bad input, ``out`` exists without ``force``, ``from_dir`` holds no strip or another box.
    epifinger.engine.SimulationError
        A blow-up.

    Examples
    --------
    >>> import epifinger
    >>> epifinger.run("s1", "s1_seed2/", from_dir="strip/", until=610,
    ...               overrides=["run.seed=2"])  # doctest: +SKIP
    """
    from .runner import run as _run

    cfg = load_config(config, _overrides(overrides), protocol=protocol, until=until)
    return _run(cfg, out, from_dir=from_dir, force=force, quiet=quiet, threads=threads)


def resume(out: str | os.PathLike, *, until: float | None = None, quiet: bool = False,
           threads: int | None = None) -> RunResult:
    """Continue a run or prepare folder from its last checkpoint (``epifinger resume``).

    The result is bitwise the one of an uninterrupted run, also after ``kill -9`` (the frames
    written after the checkpoint are dropped and computed again).

    Parameters
    ----------
    out : str or path
        A run folder (:func:`run`) or a prepare folder (:func:`prepare`).
    until : float, optional
        A new end time in t0 since the release; it must lie after the checkpoint. Without it a
        run goes on to its ``run.until``.
    quiet : bool
        No progress bar.
    threads : int, optional
        Threads of the compiled step; the result does not depend on it.

    Returns
    -------
    epifinger.runner.RunResult
        As for :func:`run`.

    Raises
    ------
    epifinger.params.ConfigError
        ``out`` is not a run folder, or it is complete and ``until`` is not after its end.
    epifinger.engine.SimulationError
        A blow-up.
    """
    from .runner import resume as _resume

    return _resume(out, until=until, quiet=quiet, threads=threads)


def open(out: str | os.PathLike) -> Trajectory:
    """Open the trajectory of a run folder (or a ``.gsd`` file) for reading.

    Parameters
    ----------
    out : str or path
        A run folder holding ``trajectory.gsd``, or the path of a GSD file (e.g. the
        ``prepare.gsd`` of a prepare folder).

    Returns
    -------
    epifinger.analysis.frames.Trajectory
        Indexable by frame (``traj[-1]`` is a :class:`~epifinger.analysis.frames.Frame` in
        simulation coordinates), with ``times``, ``at(t)``, ``to_dataframe()``, ``series()``
        and ``follow(tag)``. Use it in a ``with`` block or call ``close()``.

    Raises
    ------
    FileNotFoundError
        No such folder, or no ``trajectory.gsd`` in it.

    Examples
    --------
    >>> import epifinger
    >>> with epifinger.open("run1/") as traj:  # doctest: +SKIP
    ...     cells = traj[-1].to_dataframe("cell")
    """
    from .analysis.frames import open_trajectory

    return open_trajectory(out)


def analyze(out: str | os.PathLike, time: float | None = None) -> dict:
    """The finger metrics of a run at one time (``epifinger analyze --json``).

    Parameters
    ----------
    out : str or path
        A run folder (or a ``.gsd`` file).
    time : float, optional
        Time since the release [t0]; the nearest frame is used. Default: the last frame.

    Returns
    -------
    dict
        ``time``, ``step``, ``fingers`` (one dict per attached finger: ``length`` L_f,
        ``width`` W_f, ``aspect``, ``f30``, ``tip_x``, ``tip_y``, ``n_cells``, ``leaders``,
        profiles' summaries, ...; docs/ANALYSIS.md), ``front_std`` (std(h) outside fingers
        [l0]), ``baseline`` (y_b [l0]), ``n_cells``, ``sheet_cells``, ``detached`` (``small``,
        ``clusters``, ``cells``, ``clusters_with_leader``), ``protrusions``,
        ``protrusions_per_100``, ``leaders``, ``velocity_correlation_length`` (xi_v [l0],
        where the correlation of the cells' velocity fluctuations falls below 1/e). Numbers
        that are not finite are ``None``.

    Raises
    ------
    FileNotFoundError
        No such folder or no trajectory in it.
    ValueError
        The trajectory is unreadable or empty, or ``time`` lies outside the run.
    """
    from .analysis import cli as _cli
    from .analysis.frames import find_trajectory

    find_trajectory(out)  # FileNotFoundError with the path
    try:
        return _cli.analyze_run(str(out), time)
    except _cli._BadInput as e:
        raise ValueError(str(e)) from None
