"""Running a sweep on Dask: the cluster, the tasks, the results table.

The client side of a sweep: it expands the spec into tasks, skips those whose folder holds
``rows.json``, sends the rest to Dask workers (:func:`epifinger.sweep.worker.run_task`), and
writes the tables ``results.csv``, ``results.parquet`` and ``results.nc`` from the rows of every
task folder, so a table always reflects exactly the finished tasks, whichever session ran them.
"""

from __future__ import annotations

import json
import logging
import math
import os
import sys
from dataclasses import dataclass
from pathlib import Path

from ..holdpoint import hold
from ..params import ConfigError
from .metrics import METRICS
from .spec import SweepSpec, Task, spec_to_dict
from .worker import _error_rows, read_rows, rows_cover, run_task, select_rows

__all__ = ["run_sweep", "run_sweeps", "SweepResult", "results_frame", "write_results",
           "local_cluster", "connect", "cluster_options_refused", "slurm_cluster", "slurm_options",
           "cores", "RESULT_FILES"]

RESULT_FILES = ("results.csv", "results.parquet", "results.nc")
# the fill value of a count (an integer metric) in results.nc where no run gave it
_INT_FILL = -1
# one thread of everything per worker; no statistical profiler (it samples the task's thread
# every 10 ms, which only slows a task that spends its time in one compiled call)
_WORKER_ENV = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
               "OPENBLAS_NUM_THREADS": "1", "DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED": "False"}


@dataclass
class SweepResult:
    """What :func:`run_sweep` did: the results table and how many tasks ran.

    ``failed``: runs whose rows hold an error (a blow-up, a bad parameter; a rerun gives the
    same); ``unfinished``: runs that did not end (a worker lost again and again, a cancelled
    task, out of memory); their rows say why, and a rerun of the sweep tries them again.
    """

    path: Path
    table: object  # pandas.DataFrame
    tasks: int
    ran: int
    skipped: int
    failed: int
    files: list
    unfinished: int = 0


def cores() -> int:
    """The cores this process may use (its CPU affinity: a SLURM allocation, a container)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def local_cluster(workers: int | None = None, processes: bool = True, own: list | None = None):
    """A ``LocalCluster`` of single-thread worker processes, one numba thread each.

    The workers are started with SIGINT blocked (:func:`.interrupt.starting_workers`): a
    Ctrl-C in the terminal reaches the client only, which stops them.  A signal while they
    start is held back until the cluster is in ``own`` (the list the caller gives
    :func:`.interrupt.close_all`), then raised.  ``processes=False``: the workers are threads
    of this process (``--in-process``; the simulation holds the GIL, so only one of them steps
    at a time).
    """
    from dask.distributed import LocalCluster

    from .interrupt import starting_workers

    own = [] if own is None else own
    with starting_workers(processes):
        if not processes:
            cluster = LocalCluster(n_workers=workers or cores(), threads_per_worker=1,
                                   processes=False, dashboard_address=":0",
                                   silence_logs=logging.ERROR)
        else:
            cluster = LocalCluster(n_workers=workers or cores(), threads_per_worker=1,
                                   processes=True, dashboard_address=":0",
                                   silence_logs=logging.ERROR, env=dict(_WORKER_ENV))
        own.append(cluster)
        hold("cluster")
    return cluster


def connect(address: str, timeout: float = 10.0):
    """A client of the running Dask scheduler at ``address``; ConfigError (one line) when it
    cannot be reached within ``timeout`` seconds.  Called before the command writes anything,
    so that a wrong address leaves nothing behind."""
    import socket

    from dask.distributed import Client
    from distributed.comm import parse_address
    from distributed.comm.addressing import parse_host_port

    def first_line(e) -> str:
        return (str(e).strip().splitlines() or [type(e).__name__])[0]

    try:
        scheme, loc = parse_address(address)
        host, port = parse_host_port(loc) if scheme in ("tcp", "tls") else (None, None)
    except ValueError as e:
        raise ConfigError(f"--scheduler {address}: not a scheduler's address ({first_line(e)}); "
                          "give it as tcp://HOST:PORT") from None
    try:
        if host is not None:  # a quick look first: Dask would retry for 30 s
            socket.create_connection((host, port), timeout=timeout).close()
        return Client(address, timeout=timeout)
    except (OSError, ValueError, TimeoutError) as e:
        raise ConfigError(f"--scheduler {address}: the scheduler could not be reached "
                          f"({first_line(e)}); start it (`dask scheduler`) or give the address "
                          "it prints") from None


def cluster_options_refused(workers, in_process: bool, scheduler, slurm: bool = False) -> str:
    """Why options of the LocalCluster (``--workers``, ``--in-process``) cannot act: with
    ``--scheduler`` or ``--slurm`` the command starts no LocalCluster ('' when they can)."""
    if scheduler and slurm:
        return ("--scheduler and --slurm: give one (the workers are those of the running "
                "scheduler, or SLURM jobs)")
    other = "--scheduler" if scheduler else "--slurm" if slurm else None
    given = [o for o, v in ((f"--workers {workers}", workers is not None),
                            ("--in-process", in_process)) if v]
    if not other or not given:
        return ""
    whose = "the scheduler's" if scheduler else "the spec's [slurm] jobs"
    return (f"{' and '.join(given)}: with {other} no LocalCluster is started (the workers are "
            f"{whose}); give {' and '.join(o.split()[0] for o in given)} or {other}, not both")


def _seconds(walltime: str) -> int:
    parts = [int(p) for p in str(walltime).replace("-", ":").split(":")]
    if len(parts) == 4:  # D-HH:MM:SS
        d, h, m, sec = parts
    else:
        d, (h, m, sec) = 0, ([0] * (3 - len(parts)) + parts)
    return ((d * 24 + h) * 60 + m) * 60 + sec


def slurm_options(spec: SweepSpec) -> dict:
    """The SLURMCluster keywords of the spec's ``[slurm]`` table, with this project's defaults.

    Defaults: one core and one worker process per job, 4 GB, 4 hours, a prologue that sets one
    numba thread, and workers that retire themselves 5 minutes before the walltime
    (``--lifetime``), so a job's end is a graceful hand-over, not a lost worker; every key but
    ``jobs`` is passed to SLURMCluster as is.
    """
    opts = {"cores": 1, "processes": 1, "memory": "4GB", "walltime": "04:00:00",
            "scheduler_options": {"dashboard_address": ":0"}}
    opts.update({k: v for k, v in spec.slurm.items() if k != "jobs"})
    prologue = [f"export {k}={v}" for k, v in _WORKER_ENV.items()]
    opts["job_script_prologue"] = prologue + list(opts.get("job_script_prologue", []))
    if "worker_extra_args" not in opts:
        try:
            life = max(60, _seconds(opts["walltime"]) - 300)
        except ValueError:
            raise ConfigError(f"{spec.source}: [slurm] walltime = {opts['walltime']!r}: expected "
                              "HH:MM:SS or D-HH:MM:SS") from None
        opts["worker_extra_args"] = ["--lifetime", f"{life}s", "--lifetime-stagger", "60s"]
    return opts


def slurm_cluster(spec: SweepSpec):
    """A ``dask_jobqueue.SLURMCluster`` from the spec's ``[slurm]`` table (no job started)."""
    from dask_jobqueue import SLURMCluster

    opts = slurm_options(spec)
    try:
        return SLURMCluster(**opts)
    except (TypeError, ValueError) as e:  # one line: dask_jobqueue's text lists its internals
        first = (str(e).strip().splitlines() or [type(e).__name__])[0]
        raise ConfigError(f"{spec.source}: [slurm]: {first}") from None


def _columns(spec: SweepSpec) -> list[str]:
    keys: list[str] = []
    for p in spec.points:
        keys += [k for k in p if k not in keys]
    return keys


def _param_unit(key: str) -> str:
    """The unit of a config key (``leader.m_max``: F0) from its field metadata; "1" if none."""
    import dataclasses

    from ..params import Config

    sec, _, name = key.partition(".")
    try:
        meta = {f.name: f.metadata for f in dataclasses.fields(getattr(Config(), sec))}[name]
    except (AttributeError, KeyError, TypeError):
        return "1"
    return meta.get("unit") or "1"


def results_frame(spec: SweepSpec, tasks: list[Task], rows_of: dict):
    """The tidy table: one row per task and time, in the order of the spec's points.

    ``point``, ``replicate``, ``seed`` and the counts (metrics with ``integer``) are integer
    columns (a count that a failed run did not give is ``<NA>``: pandas' nullable Int64).
    """
    import numpy as np
    import pandas as pd

    keys = _columns(spec)
    records = []
    for t in tasks:
        rows = rows_of.get(t.key)
        if rows is None:
            continue
        for r in rows:
            rec = {"key": t.key, "point": t.point}
            rec.update({k: t.overrides.get(k, np.nan) for k in keys})
            rec.update(replicate=t.replicate, seed=t.seed, time=float(r["time"]),
                       frame_time=float(r.get("frame_time", math.nan)))
            rec.update({m: float(r.get(m, math.nan)) for m in spec.metrics})
            rec["error"] = r.get("error", "")
            records.append(rec)
    cols = ["key", "point", *keys, "replicate", "seed", "time", "frame_time", *spec.metrics,
            "error"]
    df = pd.DataFrame.from_records(records, columns=cols)
    df = df.astype({"point": "int64", "replicate": "int64", "seed": "int64", "time": "float64",
                    "frame_time": "float64"})
    for m in spec.metrics:
        df[m] = df[m].astype("float64")
        if METRICS[m].integer:
            df[m] = df[m].round().astype("Int64")
    if not df.empty:
        df = df.sort_values(["point", "replicate", "time"], kind="stable").reset_index(drop=True)
    return df


def _dataset(spec: SweepSpec, df):
    """The table as an xarray Dataset: grid dims (or ``point``), ``replicate``, ``time``.

    Every variable has ``units`` (the metric registry's, :data:`METRICS`) and ``long_name``;
    a count is int32, with ``_FillValue`` -1 where some run did not give it.
    """
    import numpy as np
    import pandas as pd
    import xarray as xr

    times = sorted(df["time"].unique()) if not df.empty else list(spec.times)
    reps = list(range(spec.replicates))
    if spec.is_grid:
        dims = list(spec.dims)
        coords = {k: list(v) for k, v in spec.dims.items()}
        index = lambda row: tuple(spec.dims[k].index(row[k]) for k in dims)  # noqa: E731
    else:
        dims = ["point"]
        coords = {"point": list(range(len(spec.points)))}
        index = lambda row: (int(row["point"]),)  # noqa: E731
    shape = [len(coords[d]) for d in dims] + [len(reps), len(times)]
    data = {m: (np.full(shape, _INT_FILL, np.int32) if METRICS[m].integer
                else np.full(shape, np.nan)) for m in spec.metrics}
    frame_time = np.full(shape, np.nan)
    failed = np.full(shape, -1, np.int8)  # -1: not run
    tpos = {t: i for i, t in enumerate(times)}
    for _, row in df.iterrows():
        ix = index(row) + (int(row["replicate"]), tpos[row["time"]])
        for m in spec.metrics:
            if not pd.isna(row[m]):
                data[m][ix] = row[m]
        frame_time[ix] = row["frame_time"]
        failed[ix] = 1 if row["error"] else 0
    all_dims = dims + ["replicate", "time"]
    ds = xr.Dataset({m: (all_dims, v) for m, v in data.items()},
                    coords={**coords, "replicate": reps, "time": np.asarray(times, float)})
    for m in spec.metrics:
        ds[m].attrs.update(units=METRICS[m].unit, long_name=METRICS[m].line)
        if METRICS[m].integer and (data[m] == _INT_FILL).any():
            ds[m].encoding["_FillValue"] = np.int32(_INT_FILL)  # xarray reads NaN there
    ds["frame_time"] = (all_dims, frame_time)
    ds["frame_time"].attrs.update(units="t0", long_name="time of the frame measured, the "
                                  "nearest to time (after the release)")
    ds["failed"] = (all_dims, failed)
    ds["failed"].attrs["meaning"] = "1: the run failed (see results.csv), 0: ok, -1: not run"
    ds["seed"] = ("replicate", np.asarray(spec.seeds(), np.int64))
    ds["seed"].attrs["long_name"] = "run.seed of each replicate (the same at every point)"
    ds["time"].attrs.update(units="t0", long_name="time of the measurement after the release")
    ds["replicate"].attrs["long_name"] = "replicate index"
    if not spec.is_grid:
        for k in _columns(spec):
            vals = [p.get(k) for p in spec.points]
            if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals):
                ds.coords[k] = ("point", np.asarray(vals, float))
            else:
                ds.coords[k] = ("point", np.asarray(["" if v is None else str(v)
                                                     for v in vals]))
    for k in _columns(spec):  # an override key: the unit of its config field
        ds[k].attrs.update(units=_param_unit(k), long_name=f"the config key {k}")
    ds.attrs.update(base=spec.base, root_seed=spec.root_seed, replicates=spec.replicates,
                    spec=json.dumps(spec_to_dict(spec)))
    return ds


def _replace(tmp: Path, final: Path) -> Path:
    os.replace(tmp, final)
    return final


def write_results(spec: SweepSpec, tasks: list[Task], out: Path,
                  unfinished: dict | None = None) -> tuple[object, list[Path]]:
    """Collect the rows of every finished task folder (and, for tasks that did not finish in
    this session, a row saying why) and write the three result files."""
    hold("tables")
    rows_of = {}
    for t in tasks:
        stored = read_rows(t.folder)
        if rows_cover(stored, t):
            rows_of[t.key] = select_rows(stored, t)
        elif unfinished and t.key in unfinished:
            rows_of[t.key] = _error_rows(t, f"unfinished: {unfinished[t.key]}")
    df = results_frame(spec, tasks, rows_of)
    files = []
    tmp = out / "results.csv.tmp"
    df.to_csv(tmp, index=False)
    files.append(_replace(tmp, out / "results.csv"))
    tmp = out / "results.parquet.tmp"
    df.to_parquet(tmp, index=False)
    files.append(_replace(tmp, out / "results.parquet"))
    tmp = out / "results.nc.tmp"
    _dataset(spec, df).to_netcdf(tmp, engine="scipy")
    files.append(_replace(tmp, out / "results.nc"))
    return df, files


def _progress(total: int, initial: int, quiet: bool):
    if quiet:
        return None
    from tqdm.auto import tqdm
    return tqdm(total=total, initial=initial, unit="run", desc="sweep", dynamic_ncols=True,
                file=sys.stderr)


def run_sweep(spec: SweepSpec, out: str | os.PathLike, *, client=None,
              scheduler: str | None = None, slurm: bool = False,
              quiet: bool = False, processes: bool = True) -> SweepResult:
    """Run every unfinished task of ``spec`` and write the results into folder ``out``.

    Parameters
    ----------
    spec : SweepSpec
        A checked spec (:func:`epifinger.sweep.load_spec`).
    out : path
        The sweep folder: ``spec.json``, ``runs/KEY/`` per task, and the result files.
    client : distributed.Client, optional
        Use this client; else ``scheduler`` (an address), ``slurm`` (a SLURMCluster of
        ``[slurm] jobs`` jobs) or a LocalCluster of ``spec.workers`` single-thread processes.
    quiet : bool
        No progress bar.
    processes : bool
        False: the LocalCluster's workers are threads of this process.

    Returns
    -------
    SweepResult
        The results table (a pandas DataFrame) and the counts of tasks run, skipped, failed.

    A rerun skips finished tasks and takes unfinished ones up from their last checkpoint.
    ``out`` must be new, empty or a sweep folder (:func:`epifinger.outdir.check_output`).
    """
    return run_sweeps([(spec, out)], client=client, scheduler=scheduler, slurm=slurm,
                      quiet=quiet, processes=processes)[0]


def check_sweep_folder(out, option: str = "-o", command: str = "epifinger sweep") -> Path:
    """The output rule of a sweep folder (``take_up``: new, empty, or a sweep's), as a
    ConfigError whose message is one line."""
    from ..outdir import OutputRefused, check_output

    try:
        return check_output(out, "take_up", kind="sweep", option=option, command=command)
    except OutputRefused as e:
        raise ConfigError(str(e)) from None


def run_sweeps(jobs, *, client=None, scheduler: str | None = None, slurm: bool = False,
               quiet: bool = False, processes: bool = True) -> list[SweepResult]:
    """Several sweeps ``[(spec, out), ...]`` on one cluster, their tasks sent together.

    The cluster is that of the first spec (``workers``, ``[slurm]``) unless ``client`` or
    ``scheduler`` is given.  Every spec, every point, every output folder and the cluster's
    options are checked before anything is written.
    """
    prepared = []
    for spec, out in jobs:
        out = check_sweep_folder(out)
        prepared.append((spec, out, spec.tasks(out)))
    if slurm and client is None and scheduler is None:
        slurm_options(prepared[0][0])  # a bad [slurm] table fails here, before any folder
    owned = False
    if client is None and scheduler:  # an address that cannot be reached: before any folder
        client, owned = connect(scheduler), True
    todo = []
    for spec, out, tasks in prepared:
        out.mkdir(parents=True, exist_ok=True)
        (out / "spec.json").write_text(json.dumps(spec_to_dict(spec), indent=2) + "\n")
        todo += [t for t in tasks if not rows_cover(read_rows(t.folder), t)]
    total = sum(len(t) for _, _, t in prepared)
    unfinished: dict = {}
    if todo or owned:
        unfinished = _compute(prepared[0][0], todo, total, client, slurm, quiet, processes,
                              owned)
    results = []
    todo_keys = {t.key for t in todo}
    for spec, out, tasks in prepared:
        df, files = write_results(spec, tasks, out, unfinished)
        err = df["error"].fillna("")
        bad = set(df.loc[err != "", "key"])
        left = {t.key for t in tasks} & set(unfinished)
        ran = sum(t.key in todo_keys and t.key not in left for t in tasks)
        skipped = sum(t.key not in todo_keys for t in tasks)
        results.append(SweepResult(out, df, len(tasks), ran, skipped, len(bad - left), files,
                                   len(left)))
    return results


def _compute(spec, todo, total, client, slurm, quiet, processes=True, owned=False) -> dict:
    """Send the tasks to the cluster; returns key -> why, for the tasks that did not finish.

    ``client``: None starts a cluster here (``slurm``: SLURM jobs, else a LocalCluster);
    ``owned``: the client was made for this sweep and is closed at its end.  A
    KeyboardInterrupt (Ctrl-C, or SIGTERM under :class:`.interrupt.Guard`) goes through: the
    clusters started here lose their workers at once and get a few seconds to close
    (:func:`.interrupt.close_all`); what the runs wrote is on disk, and a rerun goes on.
    """
    import dask
    from dask.distributed import Client, as_completed

    from .interrupt import close_all

    own = [client] if owned else []
    bar = None
    unfinished: dict = {}
    interrupted = False
    try:
        if client is None:
            if slurm:
                with dask.config.set({"distributed.scheduler.allowed-failures": 10}):
                    cluster = slurm_cluster(spec)
                jobs = int(spec.slurm.get("jobs", 1))
                cluster.adapt(minimum_jobs=jobs, maximum_jobs=jobs)  # jobs that end: replaced
                own.append(cluster)
            else:
                # in `own` before a signal held back during its start is raised
                cluster = local_cluster(min(spec.workers or cores(), len(todo)), processes,
                                        own)
            client = Client(cluster)
            own.insert(0, client)
        bar = _progress(total, total - len(todo), quiet)
        futures = {}
        by_key = {}
        for i, t in enumerate(sorted(todo, key=lambda t: t.after is not None)):
            # a branch waits for the task whose run it goes on from (when that one is to run)
            dep = [by_key[t.after]] if t.after in by_key else []
            fut = client.submit(run_task, t, *dep, key=f"epifinger-run-{t.key}-{i}", pure=False)
            futures[fut] = t
            by_key[t.key] = fut
        for fut in as_completed(list(futures)):
            t = futures[fut]
            if fut.status == "cancelled":
                unfinished[t.key] = "the task was cancelled (scheduler restarted or lost)"
            elif fut.status == "error":
                exc = fut.exception()
                if isinstance(exc, InterruptedError):
                    raise KeyboardInterrupt(str(exc))
                # not stored: a rerun tries again (a worker lost again and again, no memory...)
                unfinished[t.key] = f"{type(exc).__name__}: {exc}"
            if bar is not None:
                bar.update(1)
    except KeyboardInterrupt:
        interrupted = True
        raise
    finally:
        if bar is not None:
            bar.close()
        close_all(own, interrupted)
    return unfinished
