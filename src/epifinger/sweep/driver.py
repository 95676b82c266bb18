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

from ..params import ConfigError
from .spec import SweepSpec, Task, spec_to_dict
from .worker import read_rows, run_task

__all__ = ["run_sweep", "run_sweeps", "SweepResult", "results_frame", "write_results",
           "local_cluster", "slurm_cluster", "RESULT_FILES"]

RESULT_FILES = ("results.csv", "results.parquet", "results.nc")
_WORKER_ENV = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
               "OPENBLAS_NUM_THREADS": "1"}


@dataclass
class SweepResult:
    """What :func:`run_sweep` did: the results table and how many tasks ran."""

    path: Path
    table: object  # pandas.DataFrame
    tasks: int
    ran: int
    skipped: int
    failed: int
    files: list


def local_cluster(workers: int | None = None):
    """A ``LocalCluster`` of single-thread worker processes, one numba thread each."""
    from dask.distributed import LocalCluster

    n = workers or os.cpu_count() or 1
    return LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                        dashboard_address=":0", silence_logs=logging.ERROR,
                        env=dict(_WORKER_ENV))


def slurm_cluster(spec: SweepSpec):
    """A ``dask_jobqueue.SLURMCluster`` from the spec's ``[slurm]`` table (jobs not started).

    Defaults: one core and one worker process per job, 4 GB, 4 hours, and a prologue that sets
    one numba thread; every key of ``[slurm]`` but ``jobs`` is passed to SLURMCluster as is.
    """
    from dask_jobqueue import SLURMCluster

    opts = {"cores": 1, "processes": 1, "memory": "4GB", "walltime": "04:00:00",
            "scheduler_options": {"dashboard_address": ":0"}}
    opts.update({k: v for k, v in spec.slurm.items() if k != "jobs"})
    prologue = [f"export {k}={v}" for k, v in _WORKER_ENV.items()]
    opts["job_script_prologue"] = prologue + list(opts.get("job_script_prologue", []))
    try:
        return SLURMCluster(**opts)
    except TypeError as e:
        raise ConfigError(f"{spec.source}: [slurm]: {e}") from None


def _columns(spec: SweepSpec) -> list[str]:
    keys: list[str] = []
    for p in spec.points:
        keys += [k for k in p if k not in keys]
    return keys


def results_frame(spec: SweepSpec, tasks: list[Task], rows_of: dict):
    """The tidy table: one row per task and time, in the order of the spec's points."""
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
            rec.update(replicate=t.replicate, seed=t.seed, time=float(r["time"]))
            rec.update({m: float(r.get(m, math.nan)) for m in spec.metrics})
            rec["error"] = r.get("error", "")
            records.append(rec)
    cols = ["key", "point", *keys, "replicate", "seed", "time", *spec.metrics, "error"]
    df = pd.DataFrame.from_records(records, columns=cols)
    if not df.empty:
        df = df.sort_values(["point", "replicate", "time"], kind="stable").reset_index(drop=True)
    return df


def _dataset(spec: SweepSpec, df):
    """The table as an xarray Dataset: grid dims (or ``point``), ``replicate``, ``time``."""
    import numpy as np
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
    data = {m: np.full(shape, np.nan) for m in spec.metrics}
    failed = np.full(shape, -1, np.int8)  # -1: not run
    tpos = {t: i for i, t in enumerate(times)}
    for _, row in df.iterrows():
        ix = index(row) + (int(row["replicate"]), tpos[row["time"]])
        for m in spec.metrics:
            data[m][ix] = row[m]
        failed[ix] = 1 if row["error"] else 0
    all_dims = dims + ["replicate", "time"]
    ds = xr.Dataset({m: (all_dims, v) for m, v in data.items()},
                    coords={**coords, "replicate": reps, "time": np.asarray(times, float)})
    ds["failed"] = (all_dims, failed)
    ds["failed"].attrs["meaning"] = "1: the run failed (see results.csv), 0: ok, -1: not run"
    ds["seed"] = ("replicate", np.asarray(spec.seeds(), np.int64))
    if not spec.is_grid:
        for k in _columns(spec):
            vals = [p.get(k) for p in spec.points]
            if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals):
                ds.coords[k] = ("point", np.asarray(vals, float))
            else:
                ds.coords[k] = ("point", np.asarray(["" if v is None else str(v)
                                                     for v in vals]))
    ds.attrs.update(base=spec.base, root_seed=spec.root_seed, replicates=spec.replicates,
                    spec=json.dumps(spec_to_dict(spec)))
    return ds


def _replace(tmp: Path, final: Path) -> Path:
    os.replace(tmp, final)
    return final


def write_results(spec: SweepSpec, tasks: list[Task], out: Path) -> tuple[object, list[Path]]:
    """Collect the rows of every finished task folder and write the three result files."""
    rows_of = {}
    for t in tasks:
        r = read_rows(t.folder)
        if r is not None:
            rows_of[t.key] = r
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


def run_sweep(spec: SweepSpec, out: str | os.PathLike, *, client=None, scheduler: str | None = None,
              slurm: bool = False, quiet: bool = False) -> SweepResult:
    """Run every unfinished task of ``spec`` and write the results into folder ``out``.

    Parameters
    ----------
    spec : SweepSpec
        A checked spec (:func:`epifinger.sweep.load_spec`).
    out : path
        The sweep folder: ``spec.json``, ``runs/KEY/`` per task, and the result files.
    client : distributed.Client, optional
        Use this client; else ``scheduler`` (an address), ``slurm`` (a SLURMCluster scaled to
        ``[slurm] jobs``) or a LocalCluster of ``spec.workers`` single-thread processes.
    quiet : bool
        No progress bar.

    Returns
    -------
    SweepResult
        The results table (a pandas DataFrame) and the counts of tasks run, skipped, failed.

    A rerun skips finished tasks and takes unfinished ones up from their last checkpoint.
    """
    return run_sweeps([(spec, out)], client=client, scheduler=scheduler, slurm=slurm,
                      quiet=quiet)[0]


def run_sweeps(jobs, *, client=None, scheduler: str | None = None, slurm: bool = False,
               quiet: bool = False) -> list[SweepResult]:
    """Several sweeps ``[(spec, out), ...]`` on one cluster, their tasks sent together.

    The cluster is that of the first spec (``workers``, ``[slurm]``) unless ``client`` or
    ``scheduler`` is given.
    """
    prepared = []
    for spec, out in jobs:  # every value of every point is checked before anything is written
        out = Path(out)
        prepared.append((spec, out, spec.tasks(out)))
    todo = []
    for spec, out, tasks in prepared:
        out.mkdir(parents=True, exist_ok=True)
        (out / "spec.json").write_text(json.dumps(spec_to_dict(spec), indent=2) + "\n")
        todo += [t for t in tasks if read_rows(t.folder) is None]
    total = sum(len(t) for _, _, t in prepared)
    if todo:
        _compute(prepared[0][0], todo, total, client, scheduler, slurm, quiet)
    results = []
    todo_keys = {t.key for t in todo}
    for spec, out, tasks in prepared:
        df, files = write_results(spec, tasks, out)
        failed = int(df.groupby("key")["error"].apply(lambda e: (e != "").any()).sum()) \
            if not df.empty else 0
        ran = sum(t.key in todo_keys for t in tasks)
        results.append(SweepResult(out, df, len(tasks), ran, len(tasks) - ran, failed, files))
    return results


def _compute(spec, todo, total, client, scheduler, slurm, quiet) -> int:
    from dask.distributed import Client, as_completed

    own = []
    if client is None:
        if scheduler:
            client = Client(scheduler)
        elif slurm:
            cluster = slurm_cluster(spec)
            cluster.scale(jobs=int(spec.slurm.get("jobs", 1)))
            own.append(cluster)
            client = Client(cluster)
        else:
            cluster = local_cluster(min(spec.workers or os.cpu_count() or 1, len(todo)))
            own.append(cluster)
            client = Client(cluster)
        own.insert(0, client)
    bar = _progress(total, total - len(todo), quiet)
    done = 0
    try:
        futures = {client.submit(run_task, t, key=f"epifinger-run-{t.key}-{i}", pure=False): t
                   for i, t in enumerate(todo)}
        for fut in as_completed(list(futures)):
            exc = fut.exception()
            if exc is not None:
                if isinstance(exc, InterruptedError):
                    raise KeyboardInterrupt(str(exc))
                # the task never returned (e.g. its workers died again and again): a failed row
                t = futures[fut]
                from .worker import ROWS_FILE, _error_rows, _write_json
                _write_json(Path(t.folder) / ROWS_FILE,
                            _error_rows(t, f"{type(exc).__name__}: {exc}"))
            done += 1
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
        for c in own:
            c.close()
    return done
