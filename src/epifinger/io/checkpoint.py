"""Checkpoints: the exact state (every array, the RNG state, counters) in one NPZ file.

``DIR/checkpoint/state.npz`` is written to a temporary file, flushed to disk and renamed over
the previous one, so at every moment a complete checkpoint exists (the previous one is kept
until the new one is complete) and a ``kill -9`` never leaves a half-written file.
"""

from __future__ import annotations

import json
import os
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from ..params import ConfigError
from ..state import State

__all__ = ["save_state", "load_state", "checkpoint_path"]


def checkpoint_path(run_dir: str | Path) -> Path:
    return Path(run_dir) / "checkpoint" / "state.npz"


def save_state(path: str | Path, state: State, meta: dict[str, Any]) -> None:
    """Write ``state`` and JSON-able ``meta`` atomically to ``path`` (an .npz file)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = state.to_arrays()
    arrays["meta_json"] = np.frombuffer(json.dumps(meta).encode(), np.uint8)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as fh:
        np.savez(fh, **arrays)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    dirfd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(dirfd)
    finally:
        os.close(dirfd)


def load_state(path: str | Path) -> tuple[State, dict[str, Any]]:
    """Read a file written by :func:`save_state`."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"no checkpoint at {path}")
    try:
        with np.load(path) as z:
            arrays = {k: z[k] for k in z.files}
        meta = json.loads(arrays.pop("meta_json").tobytes().decode())
        return State.from_arrays(arrays), meta
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError) as e:
        raise ConfigError(f"checkpoint {path} is unreadable ({type(e).__name__}: {e})") from None
