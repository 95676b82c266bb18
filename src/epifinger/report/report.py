"""``epifinger claims``: run the experiments of C1-C12 as sweeps, evaluate, write the report.

``REPORT/`` holds ``configs/`` (one TOML per experiment at the chosen scale), ``strip/`` (the
prepared strip every run starts from), ``sweeps/NAME/`` (ordinary sweep folders: a rerun skips
what is done; S1's runs, written every t0, serve S7 too: :mod:`.plan`), ``figures/``
(``pooled_<name>.png``: the paper's panels from the runs of all seeds, :mod:`.panels`; and the
panels of the first seed's runs), ``claims.json`` and ``index.html``.
"""

from __future__ import annotations

import html
import json
import math
import os
import time
from pathlib import Path

from ..holdpoint import hold
from ..params import ConfigError
from .evaluate import evaluate, run_quantities
from .plan import ROOT_SEED, SCALES, check_sets, measure_intervals, sweep_specs, write_configs

__all__ = ["claims_report"]

#: claim -> (experiment, time key, panels) shown in its section
FIGURES = {
    "C1": ("s1", "t_main", ["front", "voronoi_finger"]),
    "C2": ("s2", "t_main", ["front"]),
    "C3": ("s6", "t_main", ["front"]),
    "C4": ("s3", "t_c4", ["front", "traction_transverse"]),
    "C5": ("s1", "t_main", ["speed_profile", "velocity_field"]),
    "C6": ("s1", "t_main", ["orientation"]),
    "C7": ("s1", "t_main", ["traction_longitudinal", "traction_pattern"]),
    "C8": ("s1", "t_main", ["traction_transverse"]),
    "C9": ("s4", "end", ["orientation_ablation", "front"]),
    "C10": ("s5", "end", ["orientation_ablation", "front"]),
    "C11": ("s7", "t_main", ["divisions"]),
    "C12": (None, None, ["c12_variants"]),
    "I1": ("s1", "t_main", ["cell_shapes"]),
}


def _prepare_strip(report: Path, s1_config: Path, quiet: bool) -> Path:
    from ..io.checkpoint import checkpoint_path
    from ..io.config import load
    from ..runner import prepare, resume

    strip = report / "strip"
    if (strip / "strip.npz").is_file():
        return strip
    hold("strip")
    cfg = load(s1_config)
    if checkpoint_path(strip).is_file():  # (before its first checkpoint: prepare it again)
        res = resume(strip, quiet=quiet)
    else:
        res = prepare(cfg, strip, force=True, quiet=quiet)
    if res.exit_reason != "completed":
        raise KeyboardInterrupt("the preparation of the strip was interrupted")
    return strip


def _figures(report: Path, scale, runs: dict, per_variant: dict,
             all_runs: dict | None = None) -> dict:
    """The panels of each claim: first the pooled ones (all seeds, :mod:`.panels`), then those
    of the first seed of each experiment.

    ``runs``: experiment -> the first seed's run folder; ``all_runs``: experiment -> every
    completed run, as folders or ``(label, folder)`` pairs.  Returns claim -> entries, each a
    path relative to ``report`` or ``{"missing": ..., "why": ...}`` (a pooled panel that could
    not be made).
    """
    import matplotlib

    matplotlib.use("Agg")
    from ..render import figures as F
    from .panels import claim_panels

    from ..sweep.interrupt import check

    make = getattr(F, "render_figures", None) or F.make_figures
    folder = report / "figures"
    done: dict = {}
    out: dict = {}
    pooled = claim_panels(report, scale, all_runs) if all_runs is not None else {}
    for cid, (exp, when, panels) in FIGURES.items():
        if exp is None:
            continue
        run = runs.get(exp)
        if run is None:
            out[cid] = list(pooled.get(cid, []))
            continue
        t = {"t_main": scale.t_main, "t_c4": scale.t_c4, "end": None}[when]
        sub = folder / f"{exp}_{when}"
        if (exp, when) not in done:
            sub.mkdir(parents=True, exist_ok=True)
            try:
                make(run, t, out=sub)
            except Exception as e:  # a missing panel is shown as missing, not a lost report
                (sub / "error.txt").write_text(f"{type(e).__name__}: {e}\n")
            done[(exp, when)] = sub
            hold("figures")
            # a Ctrl-C whose KeyboardInterrupt matplotlib swallowed (raised inside one of its
            # finalizers or callbacks) stops the figures here
            check()
        files = list(pooled.get(cid, []))
        for p in panels:
            files += sorted(str(f.relative_to(report)) for f in sub.glob(f"{p}*.png"))
        out[cid] = files
    # C12: pass fraction of C1 per variant
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3), layout="constrained")
    names = list(per_variant)
    ax.bar(range(len(names)), [per_variant[n] for n in names], color="tab:blue")
    ax.axhline(0.8, color="k", lw=0.8, ls="--", label="C1 threshold (80 %)")
    ax.set_xticks(range(len(names)), names, rotation=60, ha="right", fontsize=7)
    ax.set_ylabel("C1 pass fraction")
    ax.set_ylim(0, 1.05)
    ax.legend(fontsize=7)
    folder.mkdir(parents=True, exist_ok=True)
    fig.savefig(folder / "c12_variants.png", dpi=120)
    plt.close(fig)
    out["C12"] = ["figures/c12_variants.png"]
    return out


def _fmt(v) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return "nan" if not math.isfinite(v) else f"{v:.3g}"
    if isinstance(v, dict):
        return ", ".join(f"{k}: {_fmt(x)}" for k, x in v.items())
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return str(v)


def _figure_html(f) -> str:
    """One entry of a claim's figures: an image (a path) or a missing pooled panel (a dict)."""
    if isinstance(f, dict):
        return (f"<p class='missing'><b>{html.escape(f['missing'])}.png</b> missing: "
                f"{html.escape(f['why'])}</p>")
    name = Path(f).name
    pooled = name.startswith("pooled_")
    parts = Path(f).parts  # figures/EXP_WHEN/NAME: a panel of the first seed's run
    caption = (f"all seeds pooled: {name}" if pooled
               else f"first seed: {parts[1]}/{name}" if len(parts) == 3 else name)
    cls = " class='pooled'" if pooled else ""
    return (f"<figure{cls}><img src='{html.escape(f)}' alt='{html.escape(f)}'>"
            f"<figcaption>{html.escape(caption)}</figcaption></figure>")


def verdict_word(verdict: str, meaningful: bool = True) -> str:
    """The word a verdict is shown with: ``pass``, ``fail``, or, at a scale whose verdicts
    mean nothing (``tiny``), ``meaningless (pass)``."""
    return verdict if meaningful else f"meaningless ({verdict})"


def _css_class(ok: bool, meaningful: bool) -> str:
    """green for a pass, red for a fail; grey for either where verdicts mean nothing."""
    return "void" if not meaningful else ("ok" if ok else "no")


def _html(records: list[dict], figs: dict, meta: dict, meaningful: bool = True) -> str:
    rows = []
    for r in records:
        seeds = "".join(
            f"<tr><td>{html.escape(s)}</td><td class='{_css_class(v.get('pass'), meaningful)}'>"
            f"{verdict_word('pass' if v.get('pass') else 'fail', meaningful)}</td><td>"
            f"{html.escape(_fmt({k: x for k, x in v.items() if k != 'pass'}))}</td></tr>"
            for s, v in r["values"].items())
        extra = {k: v for k, v in r.items() if k not in (
            "id", "claim", "criterion", "values", "pass_fraction", "verdict", "figures",
            "missing_figures", "meaningful")}
        imgs = "".join(_figure_html(f) for f in figs.get(r["id"], [])) or \
            "<p><i>no figure (no run or no finger to draw)</i></p>"
        css = _css_class(r['verdict'] == 'pass', meaningful)
        word = verdict_word(r['verdict'], meaningful)
        rows.append(f"""
<section id="{r['id']}">
<h2>{r['id']}: <span class="{css}">{word}</span>
 ({r['pass_fraction']:.0%} of seeds)</h2>
<p class="claim">{html.escape(r['claim'])}</p>
<p><b>Criterion:</b> {html.escape(r['criterion'])}</p>
{'<p><b>Also:</b> ' + html.escape(_fmt(extra)) + '</p>' if extra else ''}
<table><tr><th>seed</th><th>verdict</th><th>values</th></tr>{seeds}</table>
<div class="figs">{imgs}</div>
</section>""")
    summary = "".join(f"<li><a href='#{r['id']}'>{r['id']}</a>: <span class="
                      f"'{_css_class(r['verdict'] == 'pass', meaningful)}'>"
                      f"{verdict_word(r['verdict'], meaningful)}</span> "
                      f"({r['pass_fraction']:.0%})</li>" for r in records)
    warning = (f"<p class='warning'><b>Note:</b> {html.escape(meta['warning'])}</p>"
               if meta.get("warning") else "")
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>epifinger claims report</title>
<style>
body {{ font-family: sans-serif; max-width: 1100px; margin: 2em auto; line-height: 1.4; }}
.ok {{ color: #1a7f37; font-weight: bold; }} .no {{ color: #b42318; font-weight: bold; }}
.void {{ color: #777; font-weight: bold; }}
.warning {{ background: #eee; border-left: 4px solid #777; padding: 0.5em; }}
table {{ border-collapse: collapse; font-size: 0.85em; }}
td, th {{ border: 1px solid #ccc; padding: 2px 6px; vertical-align: top; }}
.figs {{ display: flex; flex-wrap: wrap; gap: 1em; }} img {{ max-width: 480px; }}
.claim {{ font-style: italic; }}
.missing {{ color: #8a5a00; font-size: 0.9em; flex-basis: 100%; }}
figure.pooled img {{ max-width: 100%; }}
</style></head><body>
<h1>epifinger claims report</h1>
<p>Scale <b>{html.escape(meta['scale'])}</b> ({html.escape(meta['scale_description'])}),
{meta['seeds']} seeds (SeedSequence root {meta['root_seed']}), epifinger {meta['version']},
{meta['runs']} runs, written {html.escape(meta['written'])}.{_sets_html(meta)}
Criteria: docs/CLAIMS.md. A claim passes when at least 80 % of seeds pass.
Each section shows first the paper's panel reproduced from the runs of all seeds, pooled
(<code>figures/pooled_*.png</code>: median and interquartile range over the fingers of all
seeds, velocities over 10 t0), then the panels of the first seed's run.</p>
{warning}
<ul>{summary}</ul>
{''.join(rows)}
</body></html>
"""


def claims_report(out: str | os.PathLike, seeds: int = 5, scale: str = "demo", *,
                  workers: int | None = None, scheduler: str | None = None,
                  quiet: bool = False, processes: bool = True,
                  sets: tuple | list = ()) -> list[dict]:
    """Run (or take up) every experiment of the claims at ``scale`` and write the report.

    Parameters
    ----------
    out : path
        The report folder (``claims.json``, ``index.html``, the runs under ``sweeps/``).
    seeds : int
        Replicate seeds per experiment and per C12 variant.
    scale : {"demo", "paper", "tiny"}
        The demo's small strip to the demo's end (the default), the paper's strip and times,
        or a plumbing check whose verdicts mean nothing.
    processes : bool
        False: the LocalCluster's workers are threads of this process (``--in-process``).
    sets : sequence of str
        ``section.key=value`` overrides applied to every experiment's config after the scale's
        own keys (``--set``: a model reading, e.g. ``cell.core=none``); kept in
        ``report.json``, so a report folder holds one set of them (another is refused).

    ``out`` must be new, empty or a claims report folder (:func:`epifinger.outdir.check_output`):
    a folder of other files is refused before anything is written.  A KeyboardInterrupt
    (Ctrl-C; SIGTERM under :class:`epifinger.sweep.interrupt.Guard`) at any stage stops the
    workers at once; a rerun goes on where this one stopped.

    Returns
    -------
    list of dict
        The records of ``claims.json``, one per claim C1-C12.
    """
    from .. import __version__
    from ..sweep.driver import run_sweeps

    if scale not in SCALES:
        raise ConfigError(f"--scale {scale!r}: one of {', '.join(SCALES)}")
    if seeds < 1:
        raise ConfigError(f"--seeds {seeds}: must be >= 1")
    if workers is not None and workers < 1:
        raise ConfigError(f"--workers {workers}: must be >= 1")
    from ..sweep.driver import cluster_options_refused

    why = cluster_options_refused(workers, not processes, scheduler)
    if why:
        raise ConfigError(why)
    sc = SCALES[scale]
    sets = [str(x).strip() for x in sets]
    check_sets(sc, tuple(sets))  # a key that is no parameter: refused before anything is written
    from ..outdir import OutputRefused, check_output

    try:
        report = check_output(out, "take_up", kind="report", option="-o",
                              command="epifinger claims")
    except OutputRefused as e:
        raise ConfigError(str(e)) from None
    from dask.distributed import Client

    from ..sweep.driver import connect, cores, local_cluster
    from ..sweep.interrupt import check, close_all

    own = []
    interrupted = False
    # a scheduler that cannot be reached is refused before anything is written
    client = connect(scheduler) if scheduler else None
    if client is not None:
        own.append(client)
    try:
        report.mkdir(parents=True, exist_ok=True)
        marker = report / "report.json"
        if marker.is_file():
            old = json.loads(marker.read_text())
            if old.get("scale") != scale:
                raise ConfigError(f"{report} holds a report at scale {old.get('scale')!r}; "
                                  "give another folder for scale " + repr(scale))
            if old.get("sets", []) != sets:
                had = " ".join(f"--set {x}" for x in old.get("sets", [])) or "no --set"
                raise ConfigError(f"{report} holds a report made with {had}; give another "
                                  "folder for other --set keys (its strip and runs are "
                                  "those of its own)")
        configs = write_configs(report / "configs", sc, tuple(sets))
        marker.write_text(json.dumps({"scale": scale, "seeds": seeds, "sets": sets}) + "\n")
        _prepare_strip(report, configs["s1"], quiet)
        specs = sweep_specs(report, sc, seeds, configs, workers)
        if client is None:
            # in `own` before a signal held back during the workers' start is raised
            local_cluster(workers or cores(), processes, own)
            client = Client(own[-1])
            own.insert(0, client)
        results = dict(zip(specs, run_sweeps(list(specs.values()), client=client,
                                             quiet=quiet)))
        # what each run contributes, measured on the workers (cached next to each run)
        # S1's runs are S7's too (plan's doc): measured at S1's cadence, with C11's divisions
        intervals = measure_intervals(configs)
        jobs = []
        for name, (spec, sw) in specs.items():
            for t in spec.tasks(sw):
                jobs.append((name, t))
        futures = client.map(_quantities, [t for _, t in jobs],
                             [("s1" if n == "c12" else n) for n, _ in jobs],
                             [sc] * len(jobs), [intervals.get(n) for n, _ in jobs],
                             [n == "s1" for n, _ in jobs], pure=False)
        measured = client.gather(futures)
    except KeyboardInterrupt:
        interrupted = True
        raise
    finally:
        close_all(own, interrupted)
    seed_list = specs["s1"][0].seeds()
    q: dict = {name: {} for name in specs}
    first_runs: dict = {}
    all_runs: dict = {}  # experiment -> [(seed label, run, interval)] of every completed run
    for (name, t), qt in zip(jobs, measured):
        if name == "c12":
            (key, val), = t.overrides.items()
            q["c12"].setdefault(f"{key} = {val:g}", {})[t.seed] = qt
            continue
        q[name][t.seed] = qt
        run = Path(t.folder) / "run"
        if not (run / "trajectory.gsd").is_file():
            continue
        if name not in first_runs:
            first_runs[name] = run
        if qt is not None and qt.get("exit_reason") == "completed":
            all_runs.setdefault(name, []).append((f"seed {t.seed}", run, intervals.get(name)))
    q["s7"] = q["s1"]  # C11's divisions are measured on S1's runs, on every frame
    if "s1" in first_runs:
        first_runs["s7"] = first_runs["s1"]
    if "s1" in all_runs:
        all_runs["s7"] = all_runs["s1"]
    records = evaluate(q, seed_list, sc)
    per_variant = next(r for r in records if r["id"] == "C12")["variants"]
    hold("report")
    figs = _figures(report, sc, first_runs, per_variant, all_runs)
    for r in records:
        r["meaningful"] = not sc.warning  # False: a plumbing check's verdict (--scale tiny)
        got = figs.get(r["id"], [])
        r["figures"] = [f for f in got if isinstance(f, str)]
        missing = [f for f in got if isinstance(f, dict)]
        if missing:
            r["missing_figures"] = missing
    check()  # a signal whose KeyboardInterrupt was swallowed (in a finalizer): no report
    tmp = report / "claims.json.tmp"
    tmp.write_text(json.dumps(_finite(records), indent=1, allow_nan=False,
                              default=_json_default) + "\n")
    os.replace(tmp, report / "claims.json")
    meta = {"scale": scale, "scale_description": sc.description, "warning": sc.warning,
            "seeds": seeds, "sets": sets,
            "root_seed": ROOT_SEED, "version": __version__,
            "runs": sum(r.tasks for r in results.values()),
            "written": time.strftime("%Y-%m-%d %H:%M")}
    tmp = report / "index.html.tmp"
    tmp.write_text(_html(records, figs, meta, meaningful=not sc.warning))
    os.replace(tmp, report / "index.html")
    return records


def _sets_html(meta: dict) -> str:
    """The report's --set keys, as a sentence of index.html (empty without any)."""
    sets = meta.get("sets") or []
    if not sets:
        return ""
    keys = ", ".join(f"<code>{html.escape(x)}</code>" for x in sets)
    return f"\nEvery experiment with {keys} (<code>--set</code>)."


def _finite(v):
    """NaN and infinities as null: claims.json is strict JSON."""
    if isinstance(v, dict):
        return {str(k): _finite(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_finite(x) for x in v]
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if hasattr(v, "item") and not isinstance(v, (str, bytes)):  # numpy scalars
        return _finite(v.item())
    return v


def _json_default(v):
    try:
        return float(v)
    except (TypeError, ValueError):
        return str(v)


def _quantities(task, experiment: str, sc, interval: float | None = None,
                divisions: bool | None = None) -> dict | None:
    from ..sweep.worker import read_rows

    hold("measure")
    run = Path(task.folder) / "run"
    stored = read_rows(task.folder)
    if stored is None:
        return None
    errs = [r.get("error") for r in stored["rows"]]
    if any(errs):
        return {"exit_reason": "failed", "error": errs[0]}
    try:
        return run_quantities(run, experiment, sc, interval=interval, divisions=divisions)
    except Exception as e:  # a run the analysis cannot read is a failed seed, with its error
        return {"exit_reason": "failed", "error": f"{type(e).__name__}: {e}"}

