"""Sweep specs: a TOML file naming a base, parameter points, replicate seeds and metrics.

A spec is read, checked and expanded into *tasks* before anything runs: one task per parameter
point and replicate seed, each with its fully resolved :class:`~epifinger.params.Config`, a
stable key and its run folder ``SWEEP/runs/KEY/``.  Every error names the key of the spec that
caused it.

The format (docs/SWEEPS.md)::

    base = "s1"               # a preset or a config file
    from = "strip/"           # optional prepared strip (else each point prepares its own);
                              # relative: to the spec file's folder
    until = 610.0             # optional: run.until of every point (default: the base's)
    replicates = 5
    root_seed = 20261213
    metrics = ["front_std", "finger_length", "finger_width", "f30"]
    times = [550.0, 610.0]    # optional: default [until]
    set = ["output.interval=5.0"]   # optional: overrides applied to every point
    workers = 2               # optional: LocalCluster worker processes (default: the cores)
    [grid]                    # every combination; [[points]] tables instead give explicit points
    "leader.m_max" = [2.5, 3.5, 4.5]
    [slurm]                   # optional: dask_jobqueue.SLURMCluster keywords, plus `jobs`
    cores = 1
    memory = "4GB"
    walltime = "04:00:00"
    jobs = 8

Seeds: replicate ``r`` runs with ``run.seed = SeedSequence(root_seed).spawn(replicates)[r]``
drawn as one 31-bit word (:func:`replicate_seeds`); every point shares the same replicate seeds
(common random numbers), so differences between points are not differences of noise.
"""

from __future__ import annotations

import difflib
import hashlib
import inspect
import itertools
import math
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..io.config import load, parse_override, to_toml, toml_value
from ..params import Config, ConfigError

__all__ = ["SweepSpec", "Task", "load_spec", "parse_spec", "replicate_seeds", "point_key",
           "SPEC_KEYS", "slurm_keywords"]

#: the keys of a spec, with one line each (``epifinger sweep --help`` and docs/SWEEPS.md)
SPEC_KEYS = {
    "base": "a preset name or a config file that every point starts from",
    "from": "a prepared strip (`epifinger prepare`) that every point starts from (optional; "
            "a relative path is relative to the spec file's folder)",
    "until": "run.until of every point [t0 after release] (optional)",
    "replicates": "number of replicate seeds per point (>= 1)",
    "root_seed": "root of the SeedSequence that derives the replicate seeds (>= 0)",
    "metrics": "metric names (`epifinger sweep --metrics`)",
    "times": "times at which the metrics are measured [t0 after release] (default: [until])",
    "set": "overrides applied to every point, as --set takes them (optional)",
    "workers": "worker processes of the LocalCluster (default: the number of cores)",
    "name": "a label for the sweep (optional)",
    "grid": "table: key -> list of values; every combination is a point",
    "points": "list of tables: key -> value; each table is a point",
    "slurm": "table of dask_jobqueue.SLURMCluster keywords, plus `jobs` (jobs to start)",
}


@dataclass(frozen=True)
class Task:
    """One run of a sweep: a parameter point and one replicate seed."""

    key: str
    point: int
    replicate: int
    seed: int
    overrides: dict  # config key -> value of this point
    config_toml: str  # the fully resolved config, seed included
    folder: str  # SWEEP/runs/KEY (absolute when the sweep was expanded)
    from_dir: str | None
    metrics: tuple[str, ...]
    times: tuple[float, ...]
    branch: str | None = None  # the run folder this task goes on from (runner.branch)
    after: str | None = None  # the key of the task that makes that run


@dataclass
class SweepSpec:
    """A checked sweep spec (see the module docstring for the keys)."""

    base: str
    replicates: int
    root_seed: int
    metrics: tuple[str, ...]
    times: tuple[float, ...] = ()
    from_dir: str | None = None
    until: float | None = None
    sets: tuple[str, ...] = ()
    workers: int | None = None
    name: str = ""
    dims: dict = field(default_factory=dict)  # grid: key -> values (ordered); empty for points
    points: list = field(default_factory=list)  # one dict key -> value per point
    slurm: dict = field(default_factory=dict)
    source: str = "<spec>"
    #: (source spec, its sweep folder): replicate r of every point goes on from the end of
    #: replicate r of the source's single point (:func:`epifinger.runner.branch`) instead of
    #: starting from the strip; the same runs, for the steps after the source's end only.
    #: Python API only (the claims report's ablations); a spec file has no such key.
    branch: tuple | None = None

    @property
    def is_grid(self) -> bool:
        return bool(self.dims)

    def seeds(self) -> list[int]:
        return replicate_seeds(self.root_seed, self.replicates)

    def tasks(self, out: str | os.PathLike) -> list[Task]:
        """Every (point, replicate) with its resolved config; checks every value first."""
        out = Path(out).resolve()
        strip = strip_folder(self.from_dir) if self.from_dir else None
        strip_id = _strip_identity(strip) if strip else ""
        seeds = self.seeds()
        sources = self._branch_sources(seeds)
        tasks = []
        keys: dict = {}
        for p, ov in enumerate(self.points):
            try:
                sets = list(self.sets) + [f"{k}={toml_value(v)}" for k, v in ov.items()]
            except TypeError as e:
                raise ConfigError(f"{self.source}: point {p}: {e} (a value must be a number, "
                                  "a boolean or a string)") from None
            if self.until is not None:
                sets.append(f"run.until={self.until!r}")
            try:
                cfg = load(self.base, sets)
            except ConfigError as e:
                where = ", ".join(f"{k} = {v!r}" for k, v in ov.items()) or "the base"
                raise ConfigError(f"{self.source}: point {p} ({where}): {e}") from None
            if self.times and max(self.times) > cfg.run.until + 1e-9:
                raise ConfigError(f"{self.source}: times: {max(self.times):g} is after "
                                  f"run.until = {cfg.run.until:g} of point {p}")
            late = [e for e in cfg.events if e.at > cfg.run.until + 1e-9]
            if late:
                raise ConfigError(f"{self.source}: point {p}: the event {late[0].action} at "
                                  f"t = {late[0].at:g} is after run.until = {cfg.run.until:g}, "
                                  "so it would never happen (raise until)")
            if self.until is not None and "run.until" in ov:
                raise ConfigError(f"{self.source}: point {p} sets run.until, which the spec's "
                                  "until replaces; give one of them")
            for r, seed in enumerate(seeds):
                c = cfg.replace(run={"seed": seed})
                text = to_toml(c, comments=False)
                src_task = sources[r] if sources else None
                if src_task is not None:
                    from ..runner import branch_mismatch

                    src_cfg = resolved_config(src_task)
                    why = branch_mismatch(src_cfg, c, src_cfg.run.until)
                    if why:
                        raise ConfigError(f"{self.source}: point {p}: branch: {why}")
                key = point_key(text, strip_id + (f"\0branch:{src_task.key}" if src_task else ""))
                if key in keys:
                    raise ConfigError(f"{self.source}: points {keys[key]} and {p} are the same "
                                      "run (the same resolved config and seed)")
                keys[key] = p
                tasks.append(Task(key=key, point=p, replicate=r, seed=seed, overrides=dict(ov),
                                  config_toml=text, folder=str(out / "runs" / key),
                                  from_dir=str(strip.resolve()) if strip else None,
                                  metrics=self.metrics,
                                  times=self.times or (float(c.run.until),),
                                  branch=str(Path(src_task.folder) / "run") if src_task else None,
                                  after=src_task.key if src_task else None))
        return tasks

    def _branch_sources(self, seeds: list[int]) -> list | None:
        """The source task of each replicate (``branch``), checked: one point, the same seeds
        and strip."""
        if self.branch is None:
            return None
        src_spec, src_out = self.branch
        if len(src_spec.points) != 1:
            raise ConfigError(f"{self.source}: branch: the source sweep {src_spec.source} has "
                              f"{len(src_spec.points)} points; it must have one")
        if src_spec.seeds()[:len(seeds)] != seeds:
            raise ConfigError(f"{self.source}: branch: the source sweep {src_spec.source} has "
                              "other replicate seeds (root_seed and replicates must match)")
        if src_spec.from_dir != self.from_dir:
            raise ConfigError(f"{self.source}: branch: the source sweep {src_spec.source} "
                              "starts from another strip")
        return src_spec.tasks(src_out)[:len(seeds)]


def replicate_seeds(root_seed: int, replicates: int) -> list[int]:
    """The run seeds of the replicates: the first 32-bit word of each child of
    ``SeedSequence(root_seed)``, its top bit cleared (31 bits: an int32 in every table format).

    Stable across runs, platforms and numpy versions (SeedSequence's hashing is specified).
    """
    children = np.random.SeedSequence(int(root_seed)).spawn(int(replicates))
    return [int(c.generate_state(1, np.uint32)[0]) & 0x7FFFFFFF for c in children]


def point_key(config_toml: str, strip_id: str = "") -> str:
    """Stable key of a run: SHA-256 of its resolved config (seed included) and its strip."""
    h = hashlib.sha256(config_toml.encode())
    h.update(b"\0strip:" + strip_id.encode())
    return h.hexdigest()[:16]


def strip_folder(from_dir: str) -> Path:
    """The prepared strip named by ``from``: a prepare folder, or a run folder's ``strip/``."""
    p = Path(from_dir)
    if (p / "strip.npz").is_file():
        return p
    if (p / "strip" / "strip.npz").is_file():
        return p / "strip"
    raise ConfigError(f"from = {from_dir!r}: no prepared strip there (expected "
                      f"{p / 'strip.npz'}; make one with `epifinger prepare`)")


def _strip_identity(strip: Path) -> str:
    f = strip / "strip.npz"
    h = hashlib.sha256()
    with open(f, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _check_override_key(src: str, where: str, key: str) -> None:
    if not isinstance(key, str) or "." not in key:
        raise ConfigError(f"{src}: {where}: {key!r} is not a config key (expected "
                          "'section.key', e.g. \"leader.m_max\")")
    parse_override(f"{key}=0")


def slurm_keywords() -> tuple[str, ...] | None:
    """The keys a spec's ``[slurm]`` table may hold: ``jobs`` and the keywords that
    ``dask_jobqueue.SLURMCluster`` takes (its own and those of its job class), sorted.

    Returns
    -------
    tuple of str or None
        The allowed keys; None when dask_jobqueue cannot be imported (nothing to check
        against).
    """
    try:
        from dask_jobqueue import SLURMCluster
    except ImportError:  # pragma: no cover - a dependency
        return None
    internal = {"self", "job_cls", "job_kwargs", "base_class_kwargs", "scheduler", "loop",
                "kwargs", "args"}
    keys = {"jobs"}
    for fn in (SLURMCluster.__init__, SLURMCluster.job_cls.__init__,
               *(c.__init__ for c in SLURMCluster.job_cls.__mro__[1:] if "__init__" in vars(c))):
        try:
            params = inspect.signature(fn).parameters.values()
        except (TypeError, ValueError):  # pragma: no cover - a builtin
            continue
        keys |= {q.name for q in params if q.kind in (q.POSITIONAL_OR_KEYWORD, q.KEYWORD_ONLY)}
    keys -= internal
    keys.discard("name")  # the cluster's and each job's name: set by the cluster
    return tuple(sorted(keys))


def _check_slurm(src: str, slurm: dict) -> None:
    allowed = slurm_keywords() if slurm else None
    if allowed is None:
        return
    for k in slurm:
        if k not in allowed:
            near = difflib.get_close_matches(k, allowed, n=1)
            hint = f" (did you mean {near[0]!r}?)" if near else ""
            raise ConfigError(f"{src}: [slurm] {k!r} is not a SLURMCluster keyword{hint}; "
                              "allowed: " + ", ".join(allowed))


def parse_spec(d: dict, source: str = "<spec>", folder: str | os.PathLike | None = None
               ) -> SweepSpec:
    """Check a spec given as nested dicts (as read from TOML) and return a :class:`SweepSpec`.

    Parameters
    ----------
    d : dict
        The spec's keys (``SPEC_KEYS``).
    source : str
        What the error messages call the spec (its file name).
    folder : path, optional
        The folder a relative ``from`` is relative to (:func:`load_spec`: the spec file's
        folder); None: the current folder.

    Returns
    -------
    SweepSpec
        The checked spec; ``from_dir`` is ``from`` joined to ``folder``.

    Raises
    ------
    epifinger.params.ConfigError
        A key or value that is not allowed; the message names it.
    """
    from .metrics import METRICS

    src = source
    unknown = sorted(set(d) - set(SPEC_KEYS))
    if unknown:
        raise ConfigError(f"{src}: unknown key {unknown[0]!r}; allowed keys: "
                          + ", ".join(SPEC_KEYS))
    if "base" not in d:
        raise ConfigError(f"{src}: base is missing (a preset name or a config file)")
    base = d["base"]
    if not isinstance(base, str) or not base:
        raise ConfigError(f"{src}: base must be a preset name or a config file, got {base!r}")

    def integer(k, lo, default=None):
        v = d.get(k, default)
        if v is None:
            raise ConfigError(f"{src}: {k} is missing ({SPEC_KEYS[k]})")
        if not isinstance(v, int) or isinstance(v, bool) or v < lo:
            raise ConfigError(f"{src}: {k} = {v!r}: must be an integer >= {lo}")
        return v

    replicates = integer("replicates", 1, 1)
    root_seed = integer("root_seed", 0)
    workers = integer("workers", 1) if "workers" in d else None

    metrics = d.get("metrics")
    if not isinstance(metrics, list) or not metrics:
        raise ConfigError(f"{src}: metrics must be a non-empty list of metric names "
                          "(`epifinger sweep --metrics`)")
    for m in metrics:
        if m not in METRICS:
            raise ConfigError(f"{src}: metrics: unknown metric {m!r}; known: "
                              + ", ".join(METRICS))
    if len(set(metrics)) != len(metrics):
        raise ConfigError(f"{src}: metrics: a metric is named twice")

    until = d.get("until")
    if until is not None and (not _is_number(until) or not math.isfinite(until) or until <= 0):
        raise ConfigError(f"{src}: until = {until!r}: must be a number > 0 [t0]")
    times = d.get("times", [])
    if not isinstance(times, list) or any(not _is_number(t) or not math.isfinite(t) or t <= 0
                                          for t in times):
        raise ConfigError(f"{src}: times = {times!r}: must be a list of numbers > 0 [t0]")
    if until is not None and times and max(times) > until + 1e-9:
        raise ConfigError(f"{src}: times: {max(times):g} is after until = {until:g}")
    times = tuple(sorted({float(t) for t in times}))

    sets = d.get("set", [])
    if not isinstance(sets, list) or any(not isinstance(s, str) for s in sets):
        raise ConfigError(f"{src}: set must be a list of 'section.key=value' strings")
    for s in sets:
        parse_override(s)

    from_dir = d.get("from")
    if from_dir is not None and (not isinstance(from_dir, str) or not from_dir):
        raise ConfigError(f"{src}: from must be a folder (a prepared strip)")
    if from_dir is not None and folder is not None and not Path(from_dir).is_absolute():
        from_dir = os.path.normpath(Path(folder) / from_dir)  # relative to the spec's folder

    if "grid" in d and "points" in d:
        raise ConfigError(f"{src}: give either [grid] or [[points]], not both")
    dims: dict = {}
    points: list = []
    if "grid" in d:
        g = d["grid"]
        if not isinstance(g, dict) or not g:
            raise ConfigError(f"{src}: grid is empty: give at least one key with a list of values")
        for k, vals in g.items():
            _check_override_key(src, "grid", k)
            if not isinstance(vals, list) or not vals:
                raise ConfigError(f"{src}: grid: {k!r} must be a non-empty list of values")
            if len(set(map(repr, vals))) != len(vals):
                raise ConfigError(f"{src}: grid: {k!r} names a value twice")
            dims[k] = list(vals)
        points = [dict(zip(dims, combo)) for combo in itertools.product(*dims.values())]
    elif "points" in d:
        pts = d["points"]
        if not isinstance(pts, list) or not pts:
            raise ConfigError(f"{src}: points is empty: give at least one [[points]] table")
        for i, p in enumerate(pts):
            if not isinstance(p, dict):
                raise ConfigError(f"{src}: points[{i}] must be a table of key = value")
            for k in p:
                _check_override_key(src, f"points[{i}]", k)
            points.append(dict(p))
    else:
        points = [{}]  # replicates of the base alone

    slurm = d.get("slurm", {})
    if not isinstance(slurm, dict):
        raise ConfigError(f"{src}: slurm must be a table of SLURMCluster keywords")
    if "jobs" in slurm and (not isinstance(slurm["jobs"], int) or slurm["jobs"] < 1):
        raise ConfigError(f"{src}: slurm.jobs = {slurm['jobs']!r}: must be an integer >= 1")
    _check_slurm(src, slurm)

    return SweepSpec(base=base, replicates=replicates, root_seed=root_seed,
                     metrics=tuple(metrics), times=times, from_dir=from_dir, until=until,
                     sets=tuple(sets), workers=workers, name=str(d.get("name", "")),
                     dims=dims, points=points, slurm=dict(slurm), source=src)


def load_spec(path: str | os.PathLike) -> SweepSpec:
    """Read and check a spec file; a relative ``from`` in it is relative to its folder."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"sweep spec {str(p)!r} not found")
    try:
        d = tomllib.loads(p.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise ConfigError(f"{p} is not valid TOML: {e}") from None
    return parse_spec(d, source=str(p), folder=p.parent)


def spec_to_dict(spec: SweepSpec) -> dict[str, Any]:
    """The spec as the nested dicts of its TOML (written to ``SWEEP/spec.json``)."""
    d: dict[str, Any] = {"base": spec.base, "replicates": spec.replicates,
                         "root_seed": spec.root_seed, "metrics": list(spec.metrics)}
    if spec.times:
        d["times"] = list(spec.times)
    if spec.from_dir:
        d["from"] = spec.from_dir
    if spec.until is not None:
        d["until"] = spec.until
    if spec.sets:
        d["set"] = list(spec.sets)
    if spec.name:
        d["name"] = spec.name
    if spec.dims:
        d["grid"] = spec.dims
    elif spec.points != [{}]:
        d["points"] = spec.points
    if spec.slurm:
        d["slurm"] = spec.slurm
    if spec.branch is not None:  # for the record (not a key of a spec file)
        d["branch"] = str(spec.branch[1])
    return d


def resolved_config(task: Task) -> Config:
    return Config.from_dict(tomllib.loads(task.config_toml))
