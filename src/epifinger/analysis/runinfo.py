"""What the commands and pictures of a run need to know about it besides its frames.

:func:`run_d_max` reads the run's D_max from its ``config.toml``, :func:`run_event_times` the
times of its ``[[events]]`` of one action; :func:`no_finger_reason` says
in words why a frame has no finger. Both sit in the analysis package, below ``render`` (the
pictures and ``render.cli``, the commands that draw) and ``analysis.cli``, which use them: the
analysis never imports the figures or the commands that draw.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .voronoi import D_MAX_DEFAULT

__all__ = ["run_d_max", "run_event_times", "no_finger_reason"]


def run_d_max(path) -> float:
    """``analysis.D_max`` [l0] of a run, from the ``config.toml`` next to its trajectory.

    Parameters
    ----------
    path : str or os.PathLike
        A run or prepare folder, or its GSD file.

    Returns
    -------
    float
        The configured D_max, or 0.75 (Table S1) when there is no readable config.toml or it
        holds no positive finite ``analysis.D_max``.
    """
    import tomllib

    p = Path(path)
    cfg = (p if p.is_dir() else p.parent) / "config.toml"
    try:
        v = tomllib.loads(cfg.read_text()).get("analysis", {}).get("D_max", D_MAX_DEFAULT)
    except (OSError, tomllib.TOMLDecodeError, UnicodeDecodeError, AttributeError):
        return D_MAX_DEFAULT
    ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0
    return float(v) if ok else D_MAX_DEFAULT


def run_event_times(path, action: str) -> list[float] | None:
    """The times [t0] of a run's ``[[events]]`` entries with ``action``, sorted.

    ``path`` is a run folder or its GSD file; None when there is no readable ``config.toml``
    next to it (a trajectory copied out of its folder).
    """
    import tomllib

    p = Path(path)
    cfg = (p if p.is_dir() else p.parent) / "config.toml"
    try:
        events = tomllib.loads(cfg.read_text()).get("events", [])
        return sorted(float(e["at"]) for e in events if e.get("action") == action)
    except (OSError, tomllib.TOMLDecodeError, UnicodeDecodeError, AttributeError, KeyError,
            TypeError, ValueError):
        return None


def no_finger_reason(traj, k: int, fa, hist: set, require_leader: bool = True) -> str:
    """Why frame ``k`` of ``traj`` has no finger, in words.

    Parameters
    ----------
    traj : Trajectory
        The run.
    k : int
        Index of the frame.
    fa : FrontAnalysis
        :func:`~epifinger.analysis.front.analyze_front` of that frame.
    hist : set
        Cell ids that have been leaders up to frame ``k``
        (:func:`~epifinger.analysis.claims.leader_history`).
    require_leader : bool
        Whether a finger had to hold a leader (``False``: ``--any-bump``).

    Returns
    -------
    str
        One sentence starting with ``no finger:``.
    """
    from .frame import _typeid_cells

    fr = traj[k]
    if not fa.front.valid.any():
        return "no finger: no sheet front to measure (empty frame or no valid column)"
    rise = "rises 3 l0 above the baseline"
    yb = f"y_b = {fa.baseline:.2f} l0" if math.isfinite(fa.baseline) else "no baseline"
    if not require_leader:
        return f"no finger: no bump of the front {rise} ({yb})"
    if fr.leader_cells.size == 0 and not hist:
        later = [t for t, _, lead in _typeid_cells(traj) if t > fr.time and lead.any()]
        if later:
            return (f"no finger: no leader yet at t = {fr.time:g} t0 (the first is seen at "
                    f"t = {later[0]:g} t0)")
        # none up to the last frame written: the run stopped (or is still running) before a
        # leader was selected, or it selects none at all (its config.toml says which)
        import tomllib

        path = getattr(traj, "path", None)
        try:
            cfg = tomllib.loads((Path(path).parent / "config.toml").read_text())
            leader = cfg.get("leader", {}) if isinstance(cfg.get("leader"), dict) else {}
        except (TypeError, OSError, tomllib.TOMLDecodeError, UnicodeDecodeError):
            leader = {}
        must = "a finger must hold, or have held, a leader"
        if leader.get("enabled") is False:
            return f"no finger: the leaders are off in this run (leader.enabled = false; {must})"
        last = float(traj.times[-1]) if len(traj) else fr.time
        text = f"no finger: no leader selected yet at t = {fr.time:g} t0"
        if last > fr.time:
            text += f", nor up to the last frame at t = {last:g} t0"
        start = leader.get("start_time")
        if isinstance(start, (int, float)) and not isinstance(start, bool) and start > last:
            text += f"; the selection starts at leader.start_time = {start:g} t0"
        return f"{text} ({must})"
    parts = fa.parts
    if fr.leader_cells.size and any(c.kind == "cluster" and c.has_leader
                                    for c in parts.components):
        if not np.isin(fr.leader_cells, parts.sheet_cells).any():
            return "no finger: the leaders are in clusters detached from the sheet"
    return (f"no finger: no bump of the front that holds a current or past leader {rise} "
            f"({yb}; `--any-bump` counts bumps without a leader)")
