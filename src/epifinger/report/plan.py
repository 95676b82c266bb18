"""Which runs the claims report needs, at which scale, as sweeps.

Every experiment is a config file written into ``REPORT/configs/`` (the experiment's preset plus
the scale's box, times and events) and a sweep of it into ``REPORT/sweeps/NAME/``; all start
from one strip, ``REPORT/strip/``.  The replicate seeds are those of :data:`ROOT_SEED`, the
same for every experiment, so seed k of S1, S4 and S5 share their history up to t_r.  Where
t_r is S1's end (every built-in scale, as in the paper: the removal at 610), S4 and S5 go on
from S1's run of the same seed (:func:`epifinger.runner.branch`): bitwise the runs from the
strip, for the steps after t_r only.

S7 is S1 with a frame every t0 (the division map's cadence), and the output does not act on the
dynamics: S1's runs written every t0 are S7's runs.  So the report runs the S1 sweep with S7's
config (``sweeps/s1/``; there is no ``sweeps/s7/``), gives S4 and S5 S7's output interval (so
they can go on from those runs), and measures S1, S4 and S5 on the frames at S1's own cadence
(:func:`measure_intervals`) and C11 on every frame: bitwise the numbers of separate S1 and S7
sweeps, for 5 runs fewer.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from ..analysis.criteria import C12_VARIATION
from ..io.config import toml_value
from ..params import ConfigError
from ..sweep.spec import parse_spec

__all__ = ["Scale", "SCALES", "EXPERIMENTS", "C12_VARIANTS", "ROOT_SEED", "experiment_config",
           "write_configs", "check_sets", "sweep_specs", "measure_intervals"]

ROOT_SEED = 20010211  # the replicate seeds of every claims report (arXiv:2001.11663)
METRICS = ["finger_length", "finger_width", "f30", "front_std", "n_fingers", "leader_demotions"]


@dataclass(frozen=True)
class Scale:
    """Box and times of a claims report.

    ``t_main``: C1, C2, C3, C5-C8 (610 in the paper); ``t_c4``: C4 (550); ``t_r``: the leader
    removal of S4/S5 (610), measured at ``t_r + delays`` (50, 100, 200); ``tip_window``: the
    interval of C1's tip speed.  ``warning``: printed next to the verdicts of a scale whose
    verdicts mean nothing (empty: none).  ``duration``: how long a report takes on 2 cores
    (``epifinger claims --help``; docs/PERFORMANCE.md).
    """

    name: str
    description: str
    base_sets: tuple  # overrides of every experiment at this scale
    t_main: float
    t_c4: float
    t_r: float
    delays: tuple
    tip_window: tuple
    forbid_radius: float
    warning: str = ""
    duration: str = ""

    @property
    def t_ablation_end(self) -> float:
        return self.t_r + max(self.delays)


def _demo_sets() -> tuple:
    """The keys the demo preset sets on top of s1 (its small box, preparation and output)."""
    d = tomllib.loads(resources.files("epifinger.presets").joinpath("demo.toml").read_text())
    d.pop("preset", None)
    sets = []
    for sec, kv in d.items():
        for k, v in kv.items():
            if sec == "run" and k in ("until", "seed"):
                continue
            sets.append(f"{sec}.{k}={toml_value(v)}")
    return tuple(sets)


def _demo_until() -> float:
    """``run.until`` of the demo preset: the time its finger has grown (`epifinger demo`)."""
    d = tomllib.loads(resources.files("epifinger.presets").joinpath("demo.toml").read_text())
    return float(d["run"]["until"])


def _demo_scale() -> "Scale":
    """The demo's strip to the demo preset's end (520 t0, where `make demo`'s finger has L/W
    1.67 with the hard core; with the SI's law alone at 300 it had 1.06 and C1 failed in every
    seed): C4 at 0.9 of it, as 550 of 610 in
    the paper, the tip speed over its second half, the removal at its end."""
    u = _demo_until()
    return Scale("demo", f"the demo's small strip (80 x 20 l0, one leader) to the demo's "
                 f"t = {u:g}, times scaled", _demo_sets(), u, round(0.9 * u, 6), u,
                 (25.0, 50.0, 100.0), (u / 2, u), 10.0, duration=DEMO_DURATION)


DEMO_DURATION = "about 40 min with --seeds 2 and 1.5 h with 5"


SCALES = {
    "paper": Scale("paper", "the paper's strip (120 x 30 l0, ~3300 cells), its times",
                   (), 610.0, 550.0, 610.0, (50.0, 100.0, 200.0), (300.0, 610.0), 20.0,
                   duration="about 1.5-2.5 h with 5 seeds, plus 10 min for the strip"),
    "demo": _demo_scale(),
    "tiny": Scale("tiny", "a plumbing check of the report (seconds per run; verdicts meaningless)",
                  _demo_sets() + ("box.width=24.0", "box.height=34.0", "box.strip_height=10.0",
                                  "prepare.relax_time=2.0", "output.interval=1.0",
                                  "output.checkpoint_interval=5.0", "run.dt=0.01",
                                  "prepare.dt=0.0", "leader.side_margin=4.0",
                                  "leader.exclusion_radius=10.0"),
                  16.0, 12.0, 16.0, (2.0, 4.0, 8.0), (8.0, 16.0), 4.0,
                  duration="about 2 min with --seeds 1, 3 with 2",
                  warning="--scale tiny is a plumbing check of the report (a 24 x 10 l0 strip "
                          "for 16 t0: too small and too short to grow a finger), so most claims "
                          "fail there whatever the model does; the verdicts below say nothing "
                          "about it: use --scale demo or paper"),
}

#: experiment -> (preset, what it is)
EXPERIMENTS = {
    "s1": ("s1", "leader + graded followers + cable"),
    "s2": ("s2", "no leader"),
    "s3": ("s3", "no cable"),
    "s4": ("s4", "leader removed at t_r, cable kept"),
    "s5": ("s5", "leader and cable removed at t_r"),
    "s6": ("s6", "leader without graded followers"),
    "s7": ("s7", "s1 with divisions recorded every t0"),
}

#: C12: each parameter varied by -30 % and +30 % around the s1 value
C12_VARIANTS = ("leader.m_max", "graded.R_LC", "graded.D", "cable.f_contr",
                "adhesion.f_adh_leader")


def _toml(d: dict) -> str:
    lines = []
    for k, v in d.items():
        if not isinstance(v, (dict, list)):
            lines.append(f"{k} = {toml_value(v)}")
    for k, v in d.items():
        if isinstance(v, dict):
            lines.append(f"\n[{k}]")
            lines += [f"{kk} = {toml_value(vv)}" for kk, vv in v.items()]
    for k, v in d.items():
        if isinstance(v, list):
            for item in v:
                lines.append(f"\n[[{k}]]")
                lines += [f"{kk} = {toml_value(vv)}" for kk, vv in item.items()]
    return "\n".join(lines) + "\n"


def experiment_config(name: str, scale: Scale, sets: tuple = ()) -> str:
    """The TOML of one experiment at one scale (a preset name plus the scale's keys, then the
    report's own ``sets``, ``section.key=value`` each as ``epifinger claims --set`` gives them:
    a model reading applied to every experiment; S4 and S5 with S7's output interval)."""
    from ..io.config import parse_override, preset_dict

    preset = EXPERIMENTS[name][0]
    d: dict = {"preset": preset}
    for s in (*scale.base_sets, *sets):
        sec, k, v = parse_override(s)
        d.setdefault(sec, {})[k] = v
    until = scale.t_ablation_end if name in ("s4", "s5") else scale.t_main
    d.setdefault("run", {})["until"] = until
    if name in ("s4", "s5"):  # written as often as S7, whose runs S1's are (the module's doc)
        d.setdefault("output", {}).setdefault("interval",
                                              preset_dict("s7")["output"]["interval"])
    events = preset_dict(preset).get("events", [])
    if events:  # the removals move to this scale's t_r
        d["events"] = [dict(e, at=scale.t_r) for e in events]
        for e in d["events"]:
            if "forbid_radius" in e:
                e["forbid_radius"] = scale.forbid_radius
    return _toml(d)


def check_sets(scale: Scale, sets: tuple) -> None:
    """Refuse ``sets`` (a :class:`~epifinger.params.ConfigError` naming the key) when one is
    not a parameter, its value is out of range in any experiment's config at ``scale``, or it
    acts in none of them (``io.config.ineffective_key`` in every experiment: a key of a
    mechanism no experiment switches on)."""
    import tempfile

    from ..io.config import ineffective_key, load, parse_override

    if not sets:
        return
    why: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in EXPERIMENTS:
            p = Path(tmp) / f"{name}.toml"
            p.write_text(experiment_config(name, scale, sets))
            cfg = load(p, warn=False)
            for x in sets:
                sec, key, _ = parse_override(x)
                why.setdefault(x, []).append(ineffective_key(cfg, sec, key))
    for x, reasons in why.items():
        if all(reasons):
            raise ConfigError(f"--set {x}: {reasons[0]} in every experiment of the report")


def write_configs(folder: Path, scale: Scale, sets: tuple = ()) -> dict[str, Path]:
    """Every experiment's config (:func:`experiment_config`, with the report's ``sets``) as
    ``folder/NAME.toml``, each checked first (:func:`check_sets`)."""
    check_sets(scale, sets)
    texts = {name: experiment_config(name, scale, sets) for name in EXPERIMENTS}
    folder.mkdir(parents=True, exist_ok=True)
    out = {}
    for name in EXPERIMENTS:
        p = folder / f"{name}.toml"
        text = texts[name]
        if not p.is_file() or p.read_text() != text:
            p.write_text(text)
        out[name] = p
    return out


def measure_intervals(configs: dict[str, Path]) -> dict[str, float | None]:
    """experiment -> the frame interval [t0] its runs are measured at (None: every frame).

    S1's, S4's and S5's runs are written at S7's cadence (the module's doc) and measured at
    S1's own; the other experiments are measured on every frame they have.
    """
    from ..io.config import load

    own = load(configs["s1"]).output.interval
    written = load(configs["s7"]).output.interval
    iv = None if abs(own - written) < 1e-12 else own
    return {name: (iv if name in ("s1", "s4", "s5") else None) for name in configs}


def sweep_specs(report: Path, scale: Scale, seeds: int, configs: dict[str, Path],
                workers: int | None = None) -> dict:
    """name -> (SweepSpec, sweep folder) for every experiment but S7 (S1's runs are S7's, the
    module's doc) and for C12's variants."""
    from ..io.config import load

    if seeds < 1:
        raise ConfigError(f"--seeds {seeds}: must be >= 1")
    strip = str(report / "strip")
    specs = {}
    for name, cfg in configs.items():
        if name == "s7":
            continue
        if name == "s1":
            cfg = configs["s7"]
        until = scale.t_ablation_end if name in ("s4", "s5") else scale.t_main
        times = sorted({scale.t_main, scale.t_c4} if name not in ("s4", "s5")
                       else {scale.t_r, *(scale.t_r + d for d in scale.delays)})
        d = {"base": str(cfg), "from": strip, "until": until, "replicates": seeds,
             "root_seed": ROOT_SEED, "metrics": METRICS, "times": times, "name": name}
        if workers:
            d["workers"] = workers
        specs[name] = (parse_spec(d, source=f"claims:{name}"), report / "sweeps" / name)
    if abs(scale.t_r - scale.t_main) < 1e-9:  # the ablations go on from S1's runs at t_r
        for name in ("s4", "s5"):
            specs[name][0].branch = specs["s1"]
    base = load(configs["s1"])
    points = []
    for key in C12_VARIANTS:
        sec, k = key.split(".")
        v0 = getattr(getattr(base, sec), k)
        points += [{key: round(v0 * (1 - C12_VARIATION), 12)},
                   {key: round(v0 * (1 + C12_VARIATION), 12)}]
    d = {"base": str(configs["s1"]), "from": strip, "until": scale.t_main, "replicates": seeds,
         "root_seed": ROOT_SEED, "metrics": METRICS, "times": [scale.t_main],
         "points": points, "name": "c12"}
    if workers:
        d["workers"] = workers
    specs["c12"] = (parse_spec(d, source="claims:c12"), report / "sweeps" / "c12")
    return specs
