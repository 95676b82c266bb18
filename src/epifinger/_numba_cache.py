"""Numba's on-disk cache, keyed by the compiled sources as a whole.

Numba invalidates a cached function when *its own* file changes, not when a function it calls
from another file does: after an edit of ``rules/grid.py`` the cached step of ``step/order.py``
would still run the old rule.  Every source file that uses numba is therefore hashed together,
and the cache lives in a folder named after that hash (under ``$EPIFINGER_CACHE_DIR``, else
``$XDG_CACHE_HOME/epifinger`` or ``~/.cache/epifinger``), so any change compiles everything
afresh once.  A ``NUMBA_CACHE_DIR`` set by the user is left alone.
"""

from __future__ import annotations

import hashlib
import os
import re
from pathlib import Path

_USES_NUMBA = re.compile(rb"^\s*(from numba\b|import numba\b)", re.MULTILINE)


def sources_hash() -> str:
    """Hash of every module of the package that imports numba (their text, in path order)."""
    root = Path(__file__).parent
    h = hashlib.sha256()
    for p in sorted(root.rglob("*.py")):
        text = p.read_bytes()
        if _USES_NUMBA.search(text):
            h.update(p.relative_to(root).as_posix().encode())
            h.update(text)
    return h.hexdigest()[:16]


def configure() -> None:
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    base = os.environ.get("EPIFINGER_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"),
        "epifinger")
    path = os.path.join(base, "numba-" + sources_hash())
    try:
        os.makedirs(path, exist_ok=True)
    except OSError:
        return  # not writable: numba's default (next to the sources) or no cache
    os.environ["NUMBA_CACHE_DIR"] = path
    import numba
    numba.config.CACHE_DIR = path
