"""Output folders: the one rule every command follows before it writes (docs/CLI.md).

Three ways a command uses its output, each only with a folder of the command's own kind
(:data:`KINDS`: a run folder for run, demo and branch, a preparation folder for prepare, a sweep,
a claims report, a figures or a fields folder):

``replace``  (run, prepare, demo, branch) the folder is the command's own.  A new path is
             created; an existing one is refused unless ``force``, and ``force`` replaces only an
             empty folder or a folder of the command's kind that epifinger wrote (it holds the
             marker file, and nothing epifinger does not know, in any of its subfolders).  The
             new folder is written beside the old one and swapped in when the command ends
             (:class:`Replacement`), so a failure halfway leaves the old folder as it was.
``take_up``  (sweep, claims) a rerun goes on where the last one stopped: a new or empty folder,
             or one of the command's own kind, is used; any other folder is refused.
``files``    (figures, fields) named files are written into a folder: a new or empty one, or
             one of the command's kind (``RUN/figures``, ``RUN/fields``); another epifinger
             folder (a run folder itself) is refused, so that it holds only what it knows.

Whatever the mode, a path that is empty, the working directory or a folder above it, the home
folder or the file system's root is refused: no epifinger command writes there.  The one file
that ``movie -o FILE`` writes is checked by :func:`check_output_file`.  Refusals raise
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

__all__ = ["OutputRefused", "KINDS", "folder_kind", "check_output", "check_output_file",
           "unknown_entries", "known_file", "Replacement", "mark_folder"]


class OutputRefused(ValueError):
    """The output path given cannot be used; the message is one line for the user."""


@dataclass(frozen=True)
class Tree:
    """What a folder epifinger writes may hold: the files (globs) and the subfolders (globs,
    each with the :class:`Tree` of what it holds; None: anything, not looked into)."""

    files: tuple[str, ...]
    folders: tuple[tuple[str, "Tree | None"], ...] = ()


@dataclass(frozen=True)
class Kind:
    """A kind of folder epifinger writes: the marker file that says so, what such a folder may
    hold (:class:`Tree`), and its name in messages."""

    marker: str
    tree: Tree
    what: str


_TMP = ("*.tmp", ".lock")
_CHECKPOINT = Tree(("state.npz", *_TMP))
#: a preparation folder (``epifinger prepare``, and the ``strip/`` of a run folder)
_PREPARE = Tree(("folder.json", "config.toml", "summary.json", "prepare.gsd", "strip.npz",
                 *_TMP), (("checkpoint", _CHECKPOINT),))
_FIGURES = Tree(("figures.json", "*.png", "*.pdf", "*.csv", *_TMP))
_FIELDS = Tree(("fields.json", "fields_*", *_TMP))
#: a run folder (``run``, ``demo``, ``branch``), with what the analysis commands write into it
_RUN = Tree(("folder.json", "config.toml", "summary.json", "trajectory.gsd", "snapshot*.png",
             "movie*.mp4", "movie*.gif", *_TMP),
            (("checkpoint", _CHECKPOINT), ("strip", _PREPARE), ("figures", _FIGURES),
             ("fields", _FIELDS)))

#: every kind of folder epifinger writes, by the name its marker file says (a run and a
#: preparation folder share the marker ``folder.json``, whose ``kind`` tells them apart)
KINDS: dict[str, Kind] = {
    "run": Kind("folder.json", _RUN, "a run folder"),
    "prepare": Kind("folder.json", _PREPARE, "a preparation folder"),
    "sweep": Kind("spec.json", Tree(("spec.json", "results.*", "sweep.log", *_TMP),
                                    (("runs", None),)), "a sweep folder"),
    "report": Kind("report.json", Tree(("report.json", "claims.json", "index.html",
                                        "timing.json", *_TMP),
                                       (("configs", None), ("strip", None), ("sweeps", None),
                                        ("figures", None))), "a claims report folder"),
    "figures": Kind("figures.json", _FIGURES, "a figures folder"),
    "fields": Kind("fields.json", _FIELDS, "a fields folder"),
}

#: the marker a replaced folder is built in, beside the folder it replaces
_NEW, _OLD = ".epifinger-new", ".epifinger-old"


def folder_kind(path: str | os.PathLike) -> str | None:
    """The kind of epifinger folder ``path`` is (a key of :data:`KINDS`), or None."""
    import json

    p = Path(path)
    if (p / "folder.json").is_file():  # a run or a preparation folder: its kind says which
        try:
            kind = json.loads((p / "folder.json").read_text()).get("kind")
        except (OSError, ValueError, AttributeError):
            kind = None
        if kind not in ("run", "prepare"):  # (as `epifinger resume` reads it)
            kind = "run" if (p / "strip").is_dir() else "prepare"
        return kind
    for name, kind in KINDS.items():
        if (p / kind.marker).is_file():
            return name
    return None


def _unknown(path: Path, tree: Tree, prefix: str = "") -> list[str]:
    out = []
    for e in sorted(path.iterdir(), key=lambda e: e.name):
        rel = prefix + e.name
        if e.is_symlink():  # epifinger writes no links: whatever it points to is not its own
            out.append(rel)
        elif e.is_dir():
            sub = [t for pat, t in tree.folders if fnmatch.fnmatchcase(e.name, pat)]
            if not sub:
                out.append(rel + "/")
            elif sub[0] is not None:
                out += _unknown(e, sub[0], rel + "/")
        elif not any(fnmatch.fnmatchcase(e.name, pat) for pat in tree.files):
            out.append(rel)
    return out


def unknown_entries(path: Path, kind: str) -> list[str]:
    """Every path under folder ``path`` (relative to it, a folder with a trailing ``/``) that a
    folder of ``kind`` never holds: its whole tree is looked through (a run folder's
    ``figures/``, ``fields/``, ``strip/`` and ``checkpoint/`` too), but for the subfolders a
    kind does not describe (a sweep's ``runs/``)."""
    return _unknown(Path(path), KINDS[kind].tree)


def known_file(folder: str | os.PathLike, name: str) -> bool:
    """Whether a file ``name`` written directly into ``folder`` is one a folder of its kind
    holds (True for a folder that is no epifinger folder)."""
    kind = folder_kind(folder)
    return kind is None or any(fnmatch.fnmatchcase(name, pat)
                               for pat in KINDS[kind].tree.files)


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
        The output the user gave (a folder).
    mode : {"replace", "take_up", "files"}
        How the command uses it (module docstring).
    force : bool
        ``replace`` only: the user asked to replace an existing folder.
    kind : str
        The kind of folder the command writes (a key of :data:`KINDS`): ``replace`` replaces,
        ``take_up`` takes up and ``files`` writes into only a folder of this kind (or a new or
        empty one).
    option : str
        The option that gave the path, for the message.
    command : str
        The command's name, for the message's advice (``epifinger sweep``); the message does not
        begin with it (the command line prints ``epifinger CMD:`` before every refusal).

    Raises
    ------
    OutputRefused
        The path may not be used (the message says why and what to do).
    """
    if mode not in ("replace", "take_up", "files"):
        raise ValueError(f"mode {mode!r}: one of replace, take_up, files")
    raw = os.fspath(path)
    if raw.strip() == "":
        raise OutputRefused(f"{option} '': the name is empty; give the name of a folder")
    p = Path(raw)
    why = _protected(p)
    if why:
        raise OutputRefused(f"{option} {raw!r} is {why}; epifinger writes only into a "
                            "folder of its own: give a new folder's name")
    if not p.exists():
        return p
    if not p.is_dir():
        raise OutputRefused(f"{option} {raw!r} is a file, not a folder; give a folder's "
                            "name")
    if not any(p.iterdir()):
        return p
    have = folder_kind(p)
    want = KINDS[kind].what
    if have is None:
        advice = {"replace": "--force replaces only a folder epifinger wrote: give a new "
                             "folder's name",
                  "take_up": f"give a new folder, or the folder of an earlier "
                             f"{command or kind} to go on with it",
                  "files": "give a new or empty folder"}[mode]
        raise OutputRefused(f"{option} {raw!r} holds files epifinger did not write "
                            f"({_listing(sorted(e.name for e in p.iterdir()))}); {advice}")
    if have != kind:
        who = f"{command} " if command else ""
        advice = {"replace": f"{who}--force replaces only {want}: give a new folder's name",
                  "take_up": f"give a new folder, or the folder of an earlier "
                             f"{command or kind} to go on with it",
                  "files": f"{who}writes only into a new or empty folder or {want}"}[mode]
        if mode == "take_up":
            raise OutputRefused(f"{option} {raw!r} holds {KINDS[have].what}, not {want}; "
                                f"{advice}")
        raise OutputRefused(f"{option} {raw!r} is {KINDS[have].what}; {advice}")
    if mode == "files":  # files are added beside those of its kind: nothing is deleted
        return p
    if mode == "replace" and not force:
        raise OutputRefused(f"output folder {raw!r} exists; use --force to replace it "
                            f"(only {want} epifinger wrote is replaced)")
    odd = unknown_entries(p, have)
    if odd:
        raise OutputRefused(f"{option} {raw!r} is {KINDS[have].what} but also holds files "
                            f"epifinger does not know ({_listing(odd)}); move them out or give "
                            "another folder")
    return p


def check_output_file(path, *, force: bool = False, option: str = "-o",
                      formats: tuple[str, ...] = ()) -> Path:
    """Check the one file a command writes where the user names it (``movie -o FILE``).

    The file may be written into any folder (the working directory too) but for the home
    folder and the root of the file system themselves; into a folder epifinger wrote only
    under a name such a folder holds (a run folder's ``movie*.mp4``), so that the folder stays
    one epifinger knows.  An existing file is replaced only with ``force``; a folder of that
    name is refused.  ``formats``: the suffixes allowed (``.mp4``, ``.gif``), for the message.
    """
    raw = os.fspath(path)
    files = " or ".join(f"FILE{f}" for f in formats) or "FILE"
    if raw.strip() == "":
        raise OutputRefused(f"{option} '': the name is empty; give the file's name ({files})")
    p = Path(raw)
    if p.is_dir():
        raise OutputRefused(f"{option} {raw!r} is a folder, not a file; give the file's name "
                            f"({files})")
    parent = p.parent
    where = parent.resolve()
    if where == Path(where.anchor) or where == Path.home().resolve():
        what = "the root of the file system" if where == Path(where.anchor) else \
            "the home folder"
        raise OutputRefused(f"{option} {raw!r} would be written directly into {what}, where "
                            "epifinger writes nothing: give a file in a folder (e.g. "
                            f"{os.path.join(str(parent), 'movies', p.name)})")
    if parent.is_dir() and not known_file(parent, p.name):
        kind = KINDS[folder_kind(parent)]
        names = ", ".join(f for f in kind.tree.files if p.suffix and f.endswith(p.suffix))
        hint = f" (it holds files named {names})" if names else ""
        raise OutputRefused(f"{option} {raw!r}: {str(parent)!r} is {kind.what}, which holds no "
                            f"file of that name{hint}; give another name or folder")
    if p.exists() and not force:
        raise OutputRefused(f"{option} {raw!r}: the file exists; use --force to replace it")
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
