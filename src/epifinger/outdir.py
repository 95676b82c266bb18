"""Output folders: the one rule every command follows before it writes (docs/CLI.md).

Three ways a command uses its output:

``replace``  (run, prepare, demo, branch) the folder is the command's own.  A new path is
             created; an existing one is refused unless ``force``, and ``force`` replaces only an
             empty folder or a folder epifinger wrote (it holds a marker file, and nothing
             epifinger does not know).  The new folder is written beside the old one and swapped
             in when the command ends (:class:`Replacement`), so a failure halfway leaves the
             old folder as it was.
``take_up``  (sweep, claims) a rerun goes on where the last one stopped: a new or empty folder,
             or one of the command's own kind, is used; any other folder is refused.
``files``    (figures, fields, movie) named files are written into a folder: a new or empty one,
             or one epifinger wrote (a run folder, a figures or fields folder).

Whatever the mode, a path that is empty, the working directory or a folder above it, the home
folder or the file system's root is refused: no epifinger command writes there.  Refusals raise
:class:`OutputRefused` with one line naming the option, the path and what to do.

This module imports nothing of the package: the engine's runner and the analysis layer's
commands both follow it.
"""

from __future__ import annotations

import fnmatch
import os
import shutil
from dataclasses import dataclass
from pathlib import Path

__all__ = ["OutputRefused", "KINDS", "folder_kind", "check_output", "Replacement",
           "mark_folder"]


class OutputRefused(ValueError):
    """The output path given cannot be used; the message is one line for the user."""


@dataclass(frozen=True)
class Kind:
    """A kind of folder epifinger writes: the marker file that says so, and every top-level
    entry (a glob) that such a folder may hold."""

    marker: str
    entries: tuple[str, ...]
    what: str


_RUN_ENTRIES = ("folder.json", "config.toml", "summary.json", "trajectory.gsd", "prepare.gsd",
                "checkpoint", "strip", "strip.npz", "figures", "fields", "snapshot*.png",
                "movie*.mp4", "movie*.gif", "*.tmp", ".lock", "*.partial.*")

#: every kind of folder epifinger writes, by the name its marker file says
KINDS: dict[str, Kind] = {
    "run": Kind("folder.json", _RUN_ENTRIES, "a run or preparation folder"),
    "sweep": Kind("spec.json", ("spec.json", "runs", "results.*", "*.tmp", ".lock",
                                "sweep.log"), "a sweep folder"),
    "report": Kind("report.json", ("report.json", "configs", "strip", "sweeps", "figures",
                                   "claims.json", "index.html", "timing.json", "*.tmp",
                                   ".lock"), "a claims report folder"),
    "figures": Kind("figures.json", ("figures.json", "*.png", "*.pdf", "*.csv", "*.tmp"),
                    "a figures folder"),
    "fields": Kind("fields.json", ("fields.json", "fields_*", "*.tmp"), "a fields folder"),
}

#: the marker a replaced folder is built in, beside the folder it replaces
_NEW, _OLD = ".epifinger-new", ".epifinger-old"


def folder_kind(path: str | os.PathLike) -> str | None:
    """The kind of epifinger folder ``path`` is (a key of :data:`KINDS`), or None."""
    p = Path(path)
    for name, kind in KINDS.items():
        if (p / kind.marker).is_file():
            return name
    return None


def unknown_entries(path: Path, kind: str) -> list[str]:
    """The top-level entries of folder ``path`` that a folder of ``kind`` never holds."""
    pats = KINDS[kind].entries
    return sorted(e.name for e in path.iterdir()
                  if not any(fnmatch.fnmatchcase(e.name, p) for p in pats))


def _protected(path: Path) -> str:
    """Why no command may write into ``path`` itself ('' if it may)."""
    p = path.resolve()
    cwd = Path.cwd().resolve()
    if p == Path(p.anchor):
        return "the root of the file system"
    if p == Path.home().resolve():
        return "the home folder"
    if p == cwd:
        return "the working directory"
    if p in cwd.parents:
        return "a folder above the working directory"
    return ""


def _listing(names: list[str], n: int = 3) -> str:
    more = f" and {len(names) - n} more" if len(names) > n else ""
    return ", ".join(names[:n]) + more


def check_output(path, mode: str, *, force: bool = False, kind: str = "run",
                 option: str = "-o", command: str = "") -> Path:
    """Check that ``command`` may write its output at ``path``; returns it as a Path.

    Parameters
    ----------
    path : str or path
        The output the user gave (a folder; for ``movie``, the folder of its file).
    mode : {"replace", "take_up", "files"}
        How the command uses it (module docstring).
    force : bool
        ``replace`` only: the user asked to replace an existing folder.
    kind : str
        The kind of folder the command writes (a key of :data:`KINDS`).
    option : str
        The option that gave the path, for the message.
    command : str
        The command's name, for the message (``epifinger run``).

    Raises
    ------
    OutputRefused
        The path may not be used (the message says why and what to do).
    """
    who = f"{command}: " if command else ""
    raw = os.fspath(path)
    if raw.strip() == "":
        raise OutputRefused(f"{who}{option} '': give the name of a folder")
    p = Path(raw)
    why = _protected(p)
    if why:
        raise OutputRefused(f"{who}{option} {raw!r} is {why}; epifinger writes only into a "
                            "folder of its own: give a new folder's name")
    if not p.exists():
        return p
    if not p.is_dir():
        raise OutputRefused(f"{who}{option} {raw!r} is a file, not a folder; give a folder's "
                            "name")
    empty = not any(p.iterdir())
    if empty:
        return p
    have = folder_kind(p)
    if mode == "replace":
        if not force:
            raise OutputRefused(f"{who}output folder {raw!r} exists; use --force to replace it "
                                "(only a folder epifinger wrote is replaced)")
        if have is None:
            raise OutputRefused(
                f"{who}{option} {raw!r} holds files epifinger did not write "
                f"({_listing(sorted(e.name for e in p.iterdir()))}); --force replaces only a "
                "folder epifinger wrote: give a new folder's name")
    elif mode == "take_up":
        if have != kind:
            what = f"{KINDS[have].what}, not {KINDS[kind].what}" if have else \
                "files epifinger did not write (" + _listing(
                    sorted(e.name for e in p.iterdir())) + ")"
            raise OutputRefused(f"{who}{option} {raw!r} holds {what}; give a new folder, or "
                                f"the folder of an earlier {command or kind} to go on with it")
    elif mode == "files":
        if have is None:
            raise OutputRefused(
                f"{who}{option} {raw!r} holds files epifinger did not write "
                f"({_listing(sorted(e.name for e in p.iterdir()))}); give a new or empty folder")
        return p
    else:
        raise ValueError(f"mode {mode!r}: one of replace, take_up, files")
    odd = unknown_entries(p, have)
    if odd:
        raise OutputRefused(f"{who}{option} {raw!r} is {KINDS[have].what} but also holds files "
                            f"epifinger does not know ({_listing(odd)}); move them out or give "
                            "another folder")
    return p


def mark_folder(path: str | os.PathLike, kind: str, **info) -> None:
    """Write the marker file of a folder of ``kind`` into ``path`` (created if missing)."""
    import json

    p = Path(path)
    p.mkdir(parents=True, exist_ok=True)
    marker = p / KINDS[kind].marker
    if not marker.is_file():
        tmp = marker.with_name(marker.name + ".tmp")
        tmp.write_text(json.dumps({"kind": kind, **info}, indent=2) + "\n")
        os.replace(tmp, marker)


class Replacement:
    """A folder replaced without a moment in which neither the old nor the new one is whole.

    ``with Replacement(out) as work:`` gives the folder to write into: ``out`` itself when
    ``out`` does not exist (or is empty), else the sibling ``.NAME.epifinger-new``.  When the
    block ends normally (the command ran to its end, was interrupted with a checkpoint, or blew
    up: its new folder says so), the old folder is removed and the new one takes its name.
    When it ends with any other exception, the old folder stays as it was and the partial new
    one is removed.  A kill -9 in between leaves the old folder whole; the next replacement
    clears what the killed one left beside it.
    """

    def __init__(self, out: str | os.PathLike, keep_on=()):
        self.out = Path(out)
        self.keep_on = tuple(keep_on)  # exceptions after which the new folder replaces the old
        self.new = self.out.with_name(f".{self.out.name}{_NEW}")
        self.old = self.out.with_name(f".{self.out.name}{_OLD}")
        self.swap = self.out.exists() and any(self.out.iterdir())

    def __enter__(self) -> Path:
        for leftover in (self.new, self.old):
            if leftover.exists():
                shutil.rmtree(leftover)
        if self.out.exists() and not self.swap:  # an empty folder: written in place
            self.out.rmdir()
        work = self.new if self.swap else self.out
        try:
            work.mkdir(parents=True)
        except OSError as e:
            raise OutputRefused(f"cannot create the output folder {str(self.out)!r}: "
                                f"{e.strerror}") from None
        return work

    def __exit__(self, exc_type, exc, tb):
        if not self.swap:
            return False
        if exc_type is None or (self.keep_on and issubclass(exc_type, self.keep_on)):
            os.replace(self.out, self.old)
            os.replace(self.new, self.out)
            shutil.rmtree(self.old, ignore_errors=True)
        else:
            shutil.rmtree(self.new, ignore_errors=True)
        return False
