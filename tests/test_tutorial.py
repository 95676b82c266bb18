"""docs/TUTORIAL.md runs: its ```python blocks, in order, in one namespace, at a reduced length.

The tutorial's demo run goes to t = 200 and is resumed to 300; here it goes to 8 and 12 (the
strip is prepared as written), so the whole tutorial takes about 20-30 s on one core once the
engine's step is compiled. A block preceded by ``<!-- tutorial: requires MODULE -->`` runs only
where that module can be imported (OVITO and freud are not dependencies of epifinger); one
preceded by ``<!-- tutorial: skip -->`` never runs.
"""

import importlib.util
import re
from pathlib import Path

import numpy as np
import pytest

TUTORIAL = Path(__file__).resolve().parents[1] / "docs" / "TUTORIAL.md"

# the tutorial's lengths -> the test's; each must be in the tutorial exactly as written here
REDUCE = {"until=200": "until=8", "until=300": "until=12", "every=5": "every=2"}
# what the tutorial must show: the public API and the tables
MUST_CALL = ("epifinger.prepare(", "epifinger.run(", "epifinger.resume(", "epifinger.analyze(",
             "epifinger.open(", ".to_dataframe()", '.to_dataframe("cell")', ".series(",
             ".follow(", "make_figures(", "render_movie(", "savefig(")

_BLOCK = re.compile(r"(?:<!-- tutorial: (?P<mark>[^>]*?) -->\n)?```python\n(?P<code>.*?)```",
                    re.S)


def blocks(text: str) -> list[tuple[str, str]]:
    """(mark, code) of every ```python block; mark is '' or the text of the marker line."""
    return [(m.group("mark") or "", m.group("code")) for m in _BLOCK.finditer(text)]


def _runs_here(mark: str) -> bool:
    if not mark:
        return True
    if mark == "skip":
        return False
    what, _, module = mark.partition(" ")
    assert what == "requires" and module, f"unknown tutorial marker {mark!r}"
    return importlib.util.find_spec(module) is not None


def test_blocks_are_found_and_marked_correctly():
    text = TUTORIAL.read_text()
    found = blocks(text)
    assert text.count("```python") == len(found) >= 8
    marks = {m for m, _ in found if m}
    assert marks == {"requires ovito", "requires freud"}, marks
    code = "\n".join(c for _, c in found)
    for call in MUST_CALL:
        assert call in code, call
    for old in REDUCE:
        assert code.count(old) == 1, old


def test_tutorial_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.setenv("QT_QPA_PLATFORM", "offscreen")
    ns: dict = {"__name__": "__tutorial__"}
    ran = 0
    for i, (mark, code) in enumerate(blocks(TUTORIAL.read_text())):
        if not _runs_here(mark):
            continue
        for old, new in REDUCE.items():
            code = code.replace(old, new)
        exec(compile(code, f"{TUTORIAL.name}, python block {i + 1}", "exec"), ns)
        ran += 1
    assert ran >= 8
    out = tmp_path / "tutorial_out"
    assert (out / "strip" / "strip.npz").is_file()
    assert ns["strip"].exit_reason == "completed" and ns["res"].exit_reason == "completed"
    # the run was resumed to the reduced end
    assert ns["report"]["time"] == 12.0
    assert list(ns["series"].time) == [0.0, 4.0, 8.0, 12.0]
    assert ns["last"].time == 12.0 and len(ns["cells"]) == ns["last"].n_cells
    assert len(ns["elements"]) == 2 * len(ns["cells"])
    track = ns["track"]
    assert track.frame.iloc[-1] == 6 and track.frame.is_monotonic_increasing
    assert (track.tag == ns["tag"]).all()
    assert np.isfinite(track[["x", "y", "vx", "vy"]].to_numpy()).all()
    png = out / "tutorial.png"
    assert png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert ns["panels"] and all(p.is_file() for p in ns["panels"])
    assert Path(ns["movie"]).is_file() and Path(ns["movie"]).stat().st_size > 1000


@pytest.mark.parametrize("mark,expected", [("", True), ("skip", False),
                                           ("requires numpy", True),
                                           ("requires no_such_module_here", False)])
def test_markers(mark, expected):
    assert _runs_here(mark) is expected
