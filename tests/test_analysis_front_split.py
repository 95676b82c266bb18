"""The front pipeline's results on the paths the golden cases do not take, as before the split
of ``analysis/front.py`` into its parts (issue 34).

``tests/data/front_split.json`` was written by the pipeline as it was before the split (commit
b2caff3, one module of 970 lines) with ``python tests/test_analysis_front_split.py --write``:
a periodic box with a finger across the seam, a leader's finger whose skirt reaches the wall
margin, past leaders given by id, the principal axis, the pipeline without the census, and
``find_fingers`` called directly with every one of its settings away from its default.  Each
finger's numbers (length, width, tip, base, axis, normal, baseline, window), its mask, cells,
elements and leaders are compared, as in ``test_analysis_front_golden`` (floats to a relative
1e-12, the rest exactly).  Also: every name the module had is still importable from
``analysis.front``, and ``FingerSearch`` keeps ``find_fingers``' defaults and keywords.
"""

import json
import sys
from pathlib import Path

import numpy as np
import pytest
from test_analysis_front_golden import _h, _r, _same

from epifinger.analysis.front import analyze_front, find_fingers
from epifinger.analysis.synthetic import gaussian_front, lattice_sheet

REFERENCE = Path(__file__).parent / "data" / "front_split.json"


def _periodic(fr):
    """The frame ``fr`` in a box periodic in x."""
    from epifinger.analysis.frames import frame_from_arrays

    return frame_from_arrays(fr.pos[0::2], fr.pos[1::2], fr.Lx, fr.Ly,
                             cell_type=fr.cell_type, periodic_x=True)


def _cases():
    """(name, frame, analyze_front keywords, find_fingers keywords or None)."""
    seam = gaussian_front(12.2, [(1.5, 9.0, 2.0), (58.5, 9.0, 2.0), (30.0, 7.0, 2.5)])
    per = _periodic(lattice_sheet(60.0, 36.0, seam, jitter=0.12, leaders_at=[(0.5, 20.5),
                                                                              (30.0, 18.5)],
                                  rng=np.random.default_rng(11)))
    yield "periodic_seam", per, {}, None
    yield "periodic_seam_bumps", per, {"require_leader": False}, None
    wall = lattice_sheet(60.0, 40.0, gaussian_front(18.0, [(11.0, 12.0, 4.0), (40.0, 8.0, 2.0)]),
                         jitter=0.1, leaders_at=[(11.0, 29.5), (40.0, 25.5)],
                         rng=np.random.default_rng(12))
    yield "leader_beside_the_wall", wall, {}, None
    yield "leader_beside_the_wall_principal", wall, {"axis": "principal"}, None
    past = lattice_sheet(60.0, 40.0, gaussian_front(14.3, [(18.0, 9.0, 2.2), (42.0, 7.0, 1.8)]),
                         jitter=0.15, rng=np.random.default_rng(13))
    ids = past.cell_id[0::2]
    near = [int(np.argmin(np.hypot(*(past.cell_centre - np.array(q)).T)))
            for q in ((18.0, 22.5), (42.0, 20.5))]
    yield "past_leaders_by_id", past, {"leader_ids": {int(ids[c]) for c in near}}, None
    yield "no_census", wall, {"with_components": False, "with_protrusions": False,
                              "threshold": 2.5, "wall_margin": 4.0, "open_radius": 0.6}, None
    yield "find_fingers_settings", wall, {}, dict(
        threshold=2.5, wall_margin=4.0, tip_depth=0.6, max_iter=4, leader_reach=0.5,
        max_window_frac=0.4, min_outside_frac=0.3, axis="base_tip")
    yield "find_fingers_leaderless_settings", past, {}, dict(
        require_leader=False, threshold=2.0, tip_depth=1.5, max_iter=3,
        max_window_frac=0.6, min_outside_frac=0.4, axis="principal")
    yield "find_fingers_no_frame", wall, {}, dict(frame=None, require_leader=False)


def _finger(f) -> dict:
    return {"length": _r(f.length), "width": _r(f.width), "tip": _r(f.tip), "base": _r(f.base),
            "axis": _r(f.axis), "normal": _r(f.normal), "baseline": _r(f.baseline),
            "mask": _h(f.mask), "cells": f.cells.tolist(), "elements": f.elements.tolist(),
            "leaders": f.leaders.tolist(), "had_leader": bool(f.had_leader),
            "x_window": _r(f.x_window), "aspect": _r(f.aspect)}


def fingerprint(fr, kw, ff) -> dict:
    fa = analyze_front(fr, **kw)
    out = {"baseline": _r(fa.baseline), "front_h": _h(fa.front.h), "body": _h(fa.body),
           "params": repr(sorted(fa.params.items())), "front_std": _r(fa.front_std),
           "protrusions": repr(fa.protrusions),
           "parts": None if fa.parts is None else [_h(fa.parts.sheet),
                                                   fa.parts.cell_component.tolist()],
           "fingers": [_finger(f) for f in fa.fingers]}
    if ff is not None:
        ff = dict(ff)
        frame = ff.pop("frame", fr)
        fingers, yb = find_fingers(fa.body, fa.vimg, fa.front, frame, **ff)
        out["direct"] = {"baseline": _r(yb), "fingers": [_finger(f) for f in fingers]}
    return out


def _all() -> dict:
    return {name: fingerprint(fr, kw, ff) for name, fr, kw, ff in _cases()}


def test_the_split_pipeline_reproduces_the_reference():
    want = json.loads(REFERENCE.read_text())
    got = _all()
    assert sorted(got) == sorted(want)
    for name in want:
        assert sorted(got[name]) == sorted(want[name]), name
        for key in want[name]:
            assert _same(got[name][key], want[name][key]), f"{name}: {key} moved"


def test_the_cases_take_the_paths_the_golden_ones_do_not():
    want = json.loads(REFERENCE.read_text())
    assert len(want["periodic_seam"]["fingers"]) == 2
    assert len(want["leader_beside_the_wall"]["fingers"]) == 2
    assert len(want["past_leaders_by_id"]["fingers"]) == 2
    assert want["no_census"]["parts"] is None
    assert len(want["find_fingers_settings"]["direct"]["fingers"]) >= 1
    assert len(want["find_fingers_leaderless_settings"]["direct"]["fingers"]) >= 1


#: every name ``analysis/front.py`` defined before its split (its public ones and the private
#: ones tests read), each still importable from it
FORMER_NAMES = (
    "TissueParts Component FrontProfile Finger FrontAnalysis tissue_parts sheet_mask "
    "front_picture sheet_front body_mask front_profile find_fingers protrusions analyze_front "
    "detachment_series front_roughness CROP_MARGIN AXES AXIS _FOUR _EIGHT _label_components "
    "_centres_of_components _largest _largest_share _disk _fill_holes _windows_for_cores "
    "_principal_axis _base_tip_along _midline_axis _first_row_above _label_from_row _near_set"
).split()


def test_every_former_name_is_importable_from_front():
    from epifinger.analysis import front

    missing = [n for n in FORMER_NAMES if not hasattr(front, n)]
    assert not missing
    assert all(hasattr(front, n) for n in front.__all__)


def test_the_settings_keep_find_fingers_defaults_and_keywords():
    from epifinger.analysis.front import FingerSearch

    # find_fingers' keyword defaults before the split
    assert FingerSearch() == FingerSearch(threshold=3.0, wall_margin=5.0, require_leader=True,
                                          tip_depth=1.0, max_iter=10, leader_reach=2.5,
                                          max_window_frac=0.5, min_outside_frac=0.5,
                                          axis="midline")
    assert FingerSearch(axis=None).axis == "midline"
    fr = next(c[1] for c in _cases() if c[0] == "leader_beside_the_wall")
    fa = analyze_front(fr)
    kw = dict(threshold=2.5, tip_depth=0.6, axis="base_tip")
    by_kw, yb_kw = find_fingers(fa.body, fa.vimg, fa.front, fr, **kw)
    by_settings, yb_s = find_fingers(fa.body, fa.vimg, fa.front, fr,
                                     settings=FingerSearch(**kw))
    # keywords override the settings given
    over, yb_o = find_fingers(fa.body, fa.vimg, fa.front, fr,
                              settings=FingerSearch(threshold=9.0, axis="principal"), **kw)
    for other, yb in ((by_settings, yb_s), (over, yb_o)):
        assert yb == yb_kw and [_finger(f) for f in other] == [_finger(f) for f in by_kw]
    with pytest.raises(TypeError):
        find_fingers(fa.body, fa.vimg, fa.front, fr, treshold=2.0)
    with pytest.raises(ValueError, match="axis = 'leader'"):
        FingerSearch(axis="leader")


if __name__ == "__main__" and "--write" in sys.argv:
    REFERENCE.write_text(json.dumps(_all(), indent=1, sort_keys=True) + "\n")
    print(f"wrote {REFERENCE}")
