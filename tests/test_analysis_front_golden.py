"""The front pipeline's outputs on synthetic sheets, bitwise those of a stored reference.

``tests/data/front_golden.json`` holds a fingerprint (exact float reprs, hashes of the masks)
of everything ``analyze_front`` gives on the sheets below. It was written by the pipeline as
it was before its shortcuts (commit 13e193d: full-image labels, dilations and hole filling),
with ``python tests/test_analysis_front_golden.py --write``; a change of the pipeline that
moves any pixel or cell of these results, or any number by more than rounding, fails here.

Numbers are compared to a relative 1e-12, not bitwise: the finger's axis comes from
``np.polyfit`` and ``np.linalg.eigh``, that is from LAPACK, whose kernels OpenBLAS picks for
the CPU it runs on, so their last bits differ between machines (up to 7e-15 relative on an
AVX-512 machine against the AVX2 one that wrote the reference). Everything else (masks, cell
and element lists, kinds) is compared exactly.
"""

import hashlib
import json
import math
import re
import sys
from pathlib import Path

import numpy as np

from epifinger.analysis.front import analyze_front
from epifinger.analysis.synthetic import gaussian_front, lattice_sheet

GOLDEN = Path(__file__).parent / "data" / "front_golden.json"


def _sheets():
    """(name, frame, analyze_front keywords) of the reference cases."""
    loose = np.array([[6.5, 27.5], [7.3, 27.5], [51.0, 26.0], [51.8, 26.0], [52.6, 26.0]])
    two = lattice_sheet(60.0, 40.0, gaussian_front(14.3, [(18.0, 9.0, 2.2), (42.0, 7.0, 1.8)]),
                        jitter=0.15, leaders_at=[(18.0, 22.5), (42.0, 20.5)],
                        extra_cells=loose, rng=np.random.default_rng(7))
    yield "two_fingers", two, {}
    yield "two_fingers_bumps", two, {"require_leader": False}
    yield "two_fingers_base_tip", two, {"axis": "base_tip"}
    rough = lattice_sheet(50.0, 30.0, gaussian_front(12.1, [(12.0, 2.5, 1.5), (30.0, 4.0, 2.5),
                                                             (40.0, 1.5, 1.0)]),
                          jitter=0.2, rng=np.random.default_rng(8))
    yield "rough_leaderless", rough, {"require_leader": False}
    # a finger and a low plateau beside it (the mask's columns), one leader in the plateau
    plateau = lattice_sheet(50.0, 36.0, gaussian_front(10.2, [(20.0, 10.0, 1.8),
                                                              (31.0, 2.2, 4.0)]),
                            jitter=0.1, leaders_at=[(20.0, 19.5), (31.0, 11.5)],
                            rng=np.random.default_rng(9))
    yield "finger_and_plateau", plateau, {}
    # a sheet that reaches the box's top: no room above the front for a core
    full = lattice_sheet(40.0, 14.0, gaussian_front(13.6, []), jitter=0.1,
                         leaders_at=[(20.0, 13.0)], rng=np.random.default_rng(10))
    yield "sheet_at_the_top", full, {}


def _h(a) -> str:
    a = np.ascontiguousarray(a)
    return hashlib.sha1(str(a.dtype).encode() + str(a.shape).encode() + a.tobytes()).hexdigest()


def _r(v) -> list | str:
    return [repr(float(x)) for x in np.ravel(v)] if np.ndim(v) else repr(float(v))


def fingerprint(fa) -> dict:
    parts = fa.parts
    return {
        "baseline": _r(fa.baseline),
        "front_h": _h(fa.front.h), "front_valid": _h(fa.front.valid),
        "col_top": _h(fa.front.col_top), "body": _h(fa.body), "sheet": _h(parts.sheet),
        "sheet_cells": parts.sheet_cells.tolist(),
        "cell_component": parts.cell_component.tolist(),
        "components": [[c.cells.tolist(), _r(c.area), _r(c.centroid), c.kind, c.has_leader]
                       for c in parts.components],
        "fingers": [{"length": _r(f.length), "width": _r(f.width), "tip": _r(f.tip),
                     "base": _r(f.base), "axis": _r(f.axis), "mask": _h(f.mask),
                     "cells": f.cells.tolist(), "elements": f.elements.tolist(),
                     "leaders": f.leaders.tolist(), "had_leader": bool(f.had_leader),
                     "x_window": _r(f.x_window)} for f in fa.fingers],
        "protrusions": repr(fa.protrusions),
        "front_std": _r(fa.front_std),
    }


def _all() -> dict:
    return {name: fingerprint(analyze_front(fr, **kw)) for name, fr, kw in _sheets()}


# the repr of a float (hashes are hex without '.' or a signed exponent, so never match)
_FLOAT = re.compile(r"-?(\d+\.\d*(e[-+]\d+)?|\d+e[-+]\d+|nan|inf)")
RTOL = 1e-12


def _same(got, want) -> bool:
    """``got`` equals ``want``, float reprs to ``RTOL`` (and nan to nan), all else exactly."""
    if isinstance(want, str) and isinstance(got, str) and _FLOAT.fullmatch(want):
        if not _FLOAT.fullmatch(got):
            return False
        g, w = float(got), float(want)
        return (math.isnan(g) and math.isnan(w)) or math.isclose(g, w, rel_tol=RTOL, abs_tol=RTOL)
    if isinstance(want, list) and isinstance(got, list):
        return len(got) == len(want) and all(_same(g, w) for g, w in zip(got, want))
    if isinstance(want, dict) and isinstance(got, dict):
        return sorted(got) == sorted(want) and all(_same(got[k], want[k]) for k in want)
    return got == want


def test_same_compares_floats_to_rounding_and_the_rest_exactly():
    assert _same(["0.04317831699752473", "5ef6f04a"], ["0.043178316997525015", "5ef6f04a"])
    assert _same("1e-05", "1.0000000000000001e-05") and _same("nan", "nan")
    assert not _same("0.0431783169", "0.04317831699752473")  # a change past rounding
    assert not _same("5ef6f04a", "5ef6f04b")  # a hash (a mask) moved
    assert not _same([502, 503], [502, 504]) and not _same(["1.0"], ["1.0", "2.0"])


def test_front_pipeline_reproduces_the_reference():
    want = json.loads(GOLDEN.read_text())
    got = _all()
    assert sorted(got) == sorted(want)
    for name in want:
        for key in want[name]:
            assert _same(got[name][key], want[name][key]), f"{name}: {key} moved"


def test_the_reference_cases_exercise_the_pipeline():
    """The cases hold what the pipeline must get right: fingers with leaders, bumps without,
    detached components, and a sheet with no room above its front (no finger, no error)."""
    want = json.loads(GOLDEN.read_text())
    assert len(want["two_fingers"]["fingers"]) == 2
    assert len(want["two_fingers"]["components"]) == 2
    assert len(want["rough_leaderless"]["fingers"]) >= 1
    assert want["sheet_at_the_top"]["fingers"] == []


if __name__ == "__main__" and "--write" in sys.argv:
    GOLDEN.write_text(json.dumps(_all(), indent=1, sort_keys=True) + "\n")
    print(f"wrote {GOLDEN}")
