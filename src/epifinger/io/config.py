"""Configuration files: read TOML, apply ``--set`` overrides, resolve presets, write TOML."""

from __future__ import annotations

import dataclasses
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

from ..cliparse import warn_line
from ..params import (SECTIONS, Config, ConfigError, EventParams, _range_text,
                      check_preparation, check_values)

__all__ = ["load", "load_toml", "parse_override", "presets", "preset_dict", "to_toml", "toml_value",
           "base_of", "base_note", "BASE_HELP", "ineffective_key"]

BASE_HELP = (
    "A TOML file may start from a preset with a top-level line preset = \"NAME\" (one of "
    "`epifinger presets`): the keys it sets replace the preset's. A file without that line "
    "starts from the built-in defaults, which are no preset (a 40 x 60 l0 box with a 15 l0 "
    "strip, prepared by the fill protocol to a steady cell count, run to t = 100 t0); "
    "the command then says so on stderr unless the file sets every key (as "
    "the config.toml of a run folder does).")


def presets() -> dict[str, str]:
    """Names of the built-in presets with their one-line descriptions."""
    out = {}
    for p in sorted(resources.files("epifinger.presets").iterdir(), key=lambda p: p.name):
        if p.name.endswith(".toml"):
            first = p.read_text().splitlines()[0]
            out[p.name[:-5]] = first.lstrip("# ").strip()
    return out


def preset_dict(name: str, _seen: tuple[str, ...] = ()) -> dict[str, Any]:
    """The keys a preset sets (on top of the defaults, or of the preset it names as its base)."""
    if name not in presets():
        raise ConfigError(f"unknown preset {name!r}; presets: " + ", ".join(presets()))
    if name in _seen:
        raise ConfigError(f"preset {name!r} names itself as its base (via {' -> '.join(_seen)})")
    text = resources.files("epifinger.presets").joinpath(name + ".toml").read_text()
    d = tomllib.loads(text)
    base = d.pop("preset", None)
    if base is not None:
        d = _deep_update(preset_dict(base, _seen + (name,)), d)
    return d


def load_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML file into nested dicts, with one-line errors."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"config file {str(path)!r} not found")
    try:
        return tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise ConfigError(f"{path} is not valid TOML: {e}") from None


def parse_override(text: str) -> tuple[str, str, Any]:
    """Parse ``section.key=value``; the value is read as a TOML value, else taken as a string."""
    if "=" not in text or "." not in text.split("=", 1)[0]:
        raise ConfigError(f"--set {text!r}: expected section.key=value, e.g. run.seed=3")
    key, raw = text.split("=", 1)
    sec, name = key.strip().split(".", 1)
    raw = raw.strip()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return sec, name, value


def _deep_update(base: dict, new: dict) -> dict:
    for k, v in new.items():
        if isinstance(v, dict) and isinstance(base.get(k), dict):
            _deep_update(base[k], v)
        else:
            base[k] = v
    return base


def load(source: str | Path, overrides: list[str] | tuple[str, ...] = (), *,
         warn: bool = True, prepared: bool = False) -> Config:
    """Resolve a preset name or TOML path plus ``section.key=value`` overrides into a Config.

    A TOML file may name a preset to start from with a top-level ``preset = "NAME"``; without
    it the file starts from the built-in defaults (:data:`BASE_HELP`, :func:`base_note`).
    With ``warn``, an override that has no effect (a key of a mechanism switched off, or of the
    other preparation protocol: :func:`ineffective_key`) is named on stderr, one line each
    (``epifinger run: warning: --set leader.m_max=5: it has no effect: leader.enabled =
    false``).  ``prepared``: the config is that of a run from a strip prepared already
    (``run --from``, ``branch``), whose ``prepare.*`` keys cannot act, so they are not checked
    together (:func:`epifinger.params.check_preparation`).
    """
    src = str(source)
    if src in presets():
        d = preset_dict(src)
    else:
        if not Path(src).exists() and not src.endswith(".toml"):
            raise ConfigError(f"{src!r} is neither a preset ({', '.join(presets())}) nor a file")
        d = load_toml(src)
        base = d.pop("preset", None)
        if base is not None:
            if not isinstance(base, str):
                raise ConfigError("preset must be a string naming a built-in preset")
            d = _deep_update(preset_dict(base), d)
    # every value of the file is checked, also those that an override replaces below
    check_values(d)
    keys = []
    for o in overrides:
        sec, name, value = parse_override(o)
        d.setdefault(sec, {})
        if not isinstance(d[sec], dict):
            raise ConfigError(f"[{sec}] must be a table")
        d[sec][name] = value
        keys.append((o, sec, name))
    cfg = Config.from_dict(d)
    if not prepared:
        check_preparation(cfg)
    if warn:
        for o, sec, name in keys:
            why = ineffective_key(cfg, sec, name)
            if why:
                warn_line(f"--set {o.strip()}: {why}")
    return cfg


def ineffective_key(cfg: Config, section: str, name: str) -> str:
    """Why key ``section.name`` has no effect on a run of ``cfg`` ('' if it may have one): a key
    of a mechanism that is switched off, or of the other preparation protocol."""
    if name == "enabled" and section != "graded":
        return ""
    if section == "leader" and not cfg.leader.enabled:
        return "it has no effect: leader.enabled = false (no leaders are selected)"
    if section == "graded":
        if name != "enabled" and not cfg.graded.enabled:
            return "it has no effect: graded.enabled = false"
        if cfg.graded.enabled and not cfg.leader.enabled:
            return ("it has no effect: graded followers act around leaders, and "
                    "leader.enabled = false")
    if section == "boundary" and not (cfg.boundary.enabled or cfg.cable.enabled):
        return ("it has no effect: boundary.enabled = false and cable.enabled = false (no "
                "boundary cells are detected)")
    if section == "cable" and not cfg.cable.enabled:
        return "it has no effect: cable.enabled = false"
    if section == "prepare" and name != "protocol":
        doc = {f.name: f.metadata["doc"] for f in dataclasses.fields(cfg.prepare)}.get(name, "")
        for protocol in ("fill", "proliferate"):
            if doc.startswith(protocol + ":") and cfg.prepare.protocol != protocol:
                return (f"it has no effect: it belongs to the {protocol} protocol, and "
                        f"prepare.protocol = {cfg.prepare.protocol!r}")
    return ""


def base_of(source: str | Path) -> str:
    """What ``load(source)`` starts from: ``preset NAME`` or ``the built-in defaults``."""
    src = str(source)
    if src in presets():
        return f"preset {src}"
    base = load_toml(src).get("preset")
    return f"preset {base}" if isinstance(base, str) else "the built-in defaults"


def base_note(source: str | Path) -> str | None:
    """One line for a TOML file that names no preset and leaves keys unset, saying that they
    take the built-in defaults (and which box and protocol that is); None otherwise."""
    src = str(source)
    if src in presets():
        return None
    d = load_toml(src)
    if "preset" in d:
        return None
    unset = [f"{name}.{f.name}" for name, cls in SECTIONS.items() if name != "events"
             for f in dataclasses.fields(cls)
             if not (isinstance(d.get(name), dict) and f.name in d[name])]
    if not unset:
        return None
    c = Config()
    notable = [f"{k} = {toml_value(getattr(getattr(c, k.split('.')[0]), k.split('.')[1]))}"
               for k in ("box.width", "box.height", "box.strip_height", "prepare.protocol",
                         "run.until") if k in unset]
    among = f": {', '.join(notable)}" if notable else ""
    return (f"{src} names no preset, so the {len(unset)} keys it leaves out take the built-in "
            f"defaults{among}; add preset = \"paper\" (or another of `epifinger presets`) "
            "to start from a preset")


def toml_value(v) -> str:
    """One scalar (bool, int, float or str) written as a TOML value; TypeError otherwise."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    raise TypeError(f"cannot write {v!r} as TOML")


def to_toml(cfg: Config, comments: bool = True) -> str:
    """The fully resolved configuration as TOML; with comments giving meaning, unit and range."""
    lines = []
    for name, cls in SECTIONS.items():
        sec = getattr(cfg, name)
        if comments:
            lines.append(f"# {cls.__doc__.splitlines()[0]}")
        lines.append(f"[{name}]")
        for f in dataclasses.fields(sec):
            m = f.metadata
            val = f"{f.name} = {toml_value(getattr(sec, f.name))}"
            if comments:
                unit = f" [{m['unit']}]" if m["unit"] else ""
                val = f"{val:<34} # {m['doc']}{unit}; {_range_text(m)}"
            lines.append(val)
        lines.append("")
    for ev in cfg.events:
        if comments:
            lines.append("# " + EventParams.__doc__.splitlines()[0])
        lines.append("[[events]]")
        for f in dataclasses.fields(ev):
            lines.append(f"{f.name} = {toml_value(getattr(ev, f.name))}")
        lines.append("")
    return "\n".join(lines)
