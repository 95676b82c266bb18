"""docs/TUTORIAL.md runs: its ```python blocks, in order, in one namespace; its numbers are checked.

The tutorial's demo run goes to t = 200 and is resumed to 300. The default test runs it to 8 and 12
(the strip is prepared as written), so the whole tutorial takes about 20-30 s on one core once the
engine's step is compiled, and checks the numbers of the text that do not depend on the run's
length (or that scale with it, as the steps do). ``test_tutorial_full_length`` (``make
validate``) runs the blocks as written, about 2-3 minutes, and checks every number of the text.

A block preceded by ``<!-- tutorial: requires MODULE -->`` runs only where that module can be
imported (OVITO and freud are not dependencies of epifinger); one preceded by
``<!-- tutorial: skip -->`` never runs. The numbers of those two blocks are measured here from the
same trajectory with gsd and scipy.

How the numbers are checked: ``CHECKS`` is a table of (regex on the tutorial's prose, how to
measure the number from what the blocks left, tolerance, at which length). The regex's group
``v`` is the number; its other groups are arguments that the measurement reads from the text too
(a time window, a cut-off). So an edit of the prose that changes a number, without the code
behind it, fails; a number added to the prose without a check, or an exemption in ``UNCHECKED``,
fails ``test_every_number_of_the_text_is_checked``. Counts (cells, steps, frames, elements,
clusters, times of events) are exact, and so are the outputs the text quotes (``You should see
`...` ``) at the full length: the run is deterministic for its seed, whatever the number of
threads. Times of the blocks (``about 5 s``) are not checked.
"""

from __future__ import annotations

import contextlib
import importlib.util
import io
import math
import re
import sys
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
import pytest

TUTORIAL = Path(__file__).resolve().parents[1] / "docs" / "TUTORIAL.md"

# the tutorial's lengths -> the test's; each must be in the tutorial exactly as written here
REDUCE = {"until=200": "until=8", "until=300": "until=12", "every=5": "every=2"}
# what the tutorial must show: the public API and the tables
MUST_CALL = ("epifinger.prepare(", "epifinger.run(", "epifinger.resume(", "epifinger.analyze(",
             "epifinger.open(", ".to_dataframe()", '.to_dataframe("element")', ".series(",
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


# --------------------------------------------------------------------------------------------
# running the tutorial


class _Tee(io.StringIO):
    """Keeps what a block prints and passes it on (shown with ``pytest -s``)."""

    def __init__(self, echo):
        super().__init__()
        self._echo = echo

    def write(self, s):
        self._echo.write(s)
        return super().write(s)


@dataclass
class Tutorial:
    """What the tutorial's blocks left: the namespace after each block, what each printed."""

    root: Path                       # the folder the blocks ran in (tutorial_out/ is below it)
    reduce: dict                     # REDUCE, or {} at the full length
    ran: list = field(default_factory=list)   # (code as written, printed, namespace after it)

    @property
    def full(self) -> bool:
        return not self.reduce

    @property
    def ns(self) -> dict:
        return self.ran[-1][2]

    @property
    def out(self) -> Path:
        return self.root / "tutorial_out"

    def after(self, call: str) -> dict:
        """The namespace right after the (one) block whose code contains ``call``."""
        hits = [ns for code, _, ns in self.ran if call in code]
        assert len(hits) == 1, call
        return hits[0]

    def printed(self, call: str) -> str:
        hits = [p for code, p, _ in self.ran if call in code]
        assert len(hits) == 1, call
        return hits[0]

    def scale(self, key: str) -> float:
        """Reduced / written length of one of REDUCE's keys (1 at the full length)."""
        if not self.reduce:
            return 1.0
        return _num(self.reduce[key]) / _num(key)

    def frames(self):
        import gsd.hoomd

        return gsd.hoomd.open(str(self.out / "run" / "trajectory.gsd"))


def _num(s: str) -> float:
    return float(re.search(r"-?\d+(?:\.\d+)?", s).group())


def run_tutorial(root: Path, reduce: dict) -> Tutorial:
    tut = Tutorial(root, reduce)
    ns: dict = {"__name__": "__tutorial__"}
    with contextlib.chdir(root), pytest.MonkeyPatch.context() as mp:
        mp.setenv("MPLBACKEND", "Agg")
        mp.setenv("QT_QPA_PLATFORM", "offscreen")
        for i, (mark, written) in enumerate(blocks(TUTORIAL.read_text())):
            if not _runs_here(mark):
                continue
            code = written
            for old, new in reduce.items():
                code = code.replace(old, new)
            tee = _Tee(sys.stdout)
            with contextlib.redirect_stdout(tee):
                exec(compile(code, f"{TUTORIAL.name}, python block {i + 1}", "exec"), ns)
            tut.ran.append((written, tee.getvalue(), dict(ns)))
    return tut


@pytest.fixture(scope="module")
def reduced(tmp_path_factory):
    return run_tutorial(tmp_path_factory.mktemp("tutorial"), REDUCE)


# --------------------------------------------------------------------------------------------
# the numbers of the text

ANY = "any"    # does not depend on the run's length: checked at the reduced length too
FULL = "full"  # checked at the full length only (make validate)


def run_scaled(e, tut):      # a number proportional to the length of the run (until=200)
    return e * tut.scale("until=200")


def resume_scaled(e, tut):   # ... to the length of the resumed run (until=300)
    return e * tut.scale("until=300")


def frames_scaled(e, tut):   # frames 0, 2, ..., until: one more than the intervals
    return (e - 1) * tut.scale("until=300") + 1


def every_scaled(e, tut):    # proportional to the series' stride (every=5)
    return e * tut.scale("every=5")


@dataclass(frozen=True)
class Check:
    """A number of the text: group ``v`` of ``pattern``, compared with ``measure(tut, match)``.

    In ``pattern`` a space stands for any run of white space (the prose may be re-wrapped).
    Passes when |measured - expected| <= max(tol, rel * |expected|). ``at``: ANY, FULL, or a
    function (expected, tut) -> the expected value at the reduced length. ``many``: the pattern
    may occur several times, each is checked.
    """

    name: str
    pattern: str
    measure: Callable
    tol: float = 0.0
    rel: float = 0.0
    at: object = FULL
    many: bool = False

    @property
    def regex(self) -> re.Pattern:
        return re.compile(self.pattern.replace(" ", r"\s+"), re.S)

    def applies(self, tut: Tutorial) -> bool:
        return tut.full or self.at is not FULL

    def expected(self, e: float, tut: Tutorial) -> float:
        return e if tut.full or self.at is ANY else self.at(e, tut)

    def ok(self, e: float, m: float) -> bool:
        return abs(m - e) <= max(self.tol, self.rel * abs(e)) + 1e-9


# measurements ---------------------------------------------------------------------------------

def _cfg(tut):
    return tomllib.loads((tut.out / "run" / "config.toml").read_text())


def _report(tut):
    return tut.ns["report"]


def _finger(tut):
    f = _report(tut)["fingers"]
    assert len(f) == 1, f"the text describes one finger, found {len(f)}"
    return f[0]


def _box(tut):
    with tut.frames() as f:
        return f[0].configuration.box[:2]


def _series(tut):
    return tut.ns["series"]


def _first_finger(tut):
    s = _series(tut)
    has = s.finger_length.notna().to_numpy()
    assert has.any(), "no finger in the series"
    return s.iloc[int(np.argmax(has))]


def _track(tut):
    t = tut.ns["track"]
    return t, np.hypot(t.vx, t.vy).to_numpy(), t.time.to_numpy()


def _first_time(tut, cell_type):
    t, _, time = _track(tut)
    hit = (t.type == cell_type).to_numpy()
    assert hit.any(), cell_type
    return float(time[np.argmax(hit)])


def _track_y(tut, time):
    t, _, tt = _track(tut)
    return float(t.y.to_numpy()[np.flatnonzero(np.isclose(tt, time))[0]])


def _climb(tut, a, b):
    return (_track_y(tut, b) - _track_y(tut, a)) / (b - a)


def _end(tut):
    return float(tut.ns["last"].time)


def _baseline_speed(tut, T):
    s = _series(tut)
    return float(s.baseline[np.isclose(s.time, T)].iloc[0] - s.baseline.iloc[0]) / T


def _csv(tut, name):
    import pandas as pd

    (path,) = (tut.out / "run" / "figures").glob(f"{name}_t*.csv")
    return pd.read_csv(path)


def _clusters(tut, r):
    """Clusters of elements within r of each other at the last frame, walls not periodic: what
    the tutorial's OVITO and freud blocks compute. (sizes, largest first; labels; positions)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    with tut.frames() as f:
        p = np.asarray(f[-1].particles.position[:, :2], np.float64)
    pairs = cKDTree(p).query_pairs(r, output_type="ndarray")
    n = len(p)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, lab = connected_components(graph, directed=False)
    return np.sort(np.bincount(lab))[::-1], lab, p


def _piece(tut, r, k):
    """The size of the k-th largest piece outside the sheet (k = 1, 2, ...)."""
    sizes = _clusters(tut, r)[0]
    return sizes[k] if k < len(sizes) else 0


def _single_elements(tut, r):
    return int((_clusters(tut, r)[0][1:] == 1).sum())


def _loose_cells(tut, r):
    """The cells with an element outside the sheet (the largest cluster within r) at the last
    frame, as the text says they are: whole cells (both elements outside it), the detached
    cells of section 4, most of them on the right wall. Their lengths."""
    _, lab, p = _clusters(tut, r)
    out = lab != np.bincount(lab).argmax()
    a, b = out[0::2], out[1::2]          # elements 2c, 2c+1 are cell c
    assert not (a ^ b).any(), np.flatnonzero(a ^ b)   # none with its partner in the sheet
    loose = np.flatnonzero(a)
    assert len(loose) == _report(tut)["detached"]["cells"], loose
    centre_x = (p[2 * loose, 0] + p[2 * loose + 1, 0]) / 2 + _box(tut)[0] / 2
    right = centre_x > _box(tut)[0] - _analysis_default("wall_margin")
    assert 2 * right.sum() > len(loose), centre_x   # most of them on the right wall
    return np.hypot(*(p[2 * loose] - p[2 * loose + 1]).T)


def _code_cutoff(tut):
    code = "\n".join(c for _, c in blocks(TUTORIAL.read_text()))
    cut = {float(a or b) for a, b in re.findall(r"cutoff=([\d.]+)|r_max = ([\d.]+)", code)}
    assert len(cut) == 1, cut
    return cut.pop()


def _written_until(call):
    (code,) = [c for _, c in blocks(TUTORIAL.read_text()) if call in c]
    return float(re.search(r"until=([\d.]+)", code).group(1))


def _analysis_default(name):
    import inspect

    from epifinger.analysis.front import analyze_front

    return float(inspect.signature(analyze_front).parameters[name].default)


def _s1(tut):
    import epifinger

    return epifinger.load_config("s1")


def _g(m, name):
    return float(m[name])


def _prepare_start(tut):
    import gsd.hoomd

    with gsd.hoomd.open(str(tut.out / "strip" / "prepare.gsd")) as f:
        return float(f[0].log["time"][0])


def _frame_interval(tut):
    with tut.frames() as f:
        times = np.array([f[i].log["time"][0] for i in range(len(f))])
    return float(np.unique(np.round(np.diff(times), 9)).item())


def _n_frames(tut):
    with tut.frames() as f:
        return len(f)


def _last_frame(tut):
    with tut.frames() as f:
        return f[-1]


def _type_count(tut, cell_type):
    return int((tut.ns["cells"].type == cell_type).sum())


def _type_y(tut, cell_type):
    c = tut.ns["cells"]
    (y,) = c.y[c.type == cell_type]
    return float(y)


def _wall_top(tut, side):
    """The highest element within the wall margin of one side wall, at the last frame: one of a
    loose cell, as the text says (the sheet does not climb the walls as high)."""
    _, lab, p = _clusters(tut, _code_cutoff(tut))
    Lx, Ly = _box(tut)
    x, y = p[:, 0] + Lx / 2, p[:, 1] + Ly / 2
    margin = _analysis_default("wall_margin")
    near = np.flatnonzero(x > Lx - margin if side == "right" else x < margin)
    i = near[np.argmax(y[near])]
    assert lab[i] != np.bincount(lab).argmax(), (side, x[i], y[i])   # a loose cell's
    return float(y[i])


def _std_before_finger(tut):
    s = _series(tut)
    return float(s.front_std[s.time < _first_finger(tut).time].max())


def _speed_before_promotion(tut):
    _, sp, time = _track(tut)
    return float(sp[(time > 0) & (time < _first_time(tut, "leader"))].min())


def _speed_spike(tut):
    """The largest speed after the release and before the promotion: (speed, time)."""
    _, sp, time = _track(tut)
    sel = np.flatnonzero((time > 0) & (time < _first_time(tut, "leader")))
    i = sel[np.argmax(sp[sel])]
    return float(sp[i]), float(time[i])


def _speed_peak(tut):
    """The largest speed from the promotion (after the release's spike) to t = 100:
    (speed, time)."""
    _, sp, time = _track(tut)
    sel = np.flatnonzero((time >= _first_time(tut, "leader")) & (time <= 100))
    i = sel[np.argmax(sp[sel])]
    return float(sp[i]), float(time[i])


def _speed_last(tut, window):
    _, sp, time = _track(tut)
    return sp[time > _end(tut) - window]


def _orientation_peak(tut):
    o = _csv(tut, "orientation")
    i = int(o["count"].to_numpy().argmax())
    return float(o.theta_lo.iloc[i]), float(o.theta_hi.iloc[i])


def _lean_left(tut):
    ax, ay = _finger(tut)["axis"]
    return math.degrees(math.atan2(-ax, ay))


def _T_l(tut):
    return _csv(tut, "traction_longitudinal")


def _T_l_behind(tut, d):
    p = _T_l(tut)
    return p.T_l[(p.index > 0) & (p.d < d)]


def _T_l_further(tut, d):
    p = _T_l(tut)
    return p.T_l[p.d > d]


def _T_in(tut, s):
    p = _csv(tut, "traction_transverse")
    (v,) = p.T_in[np.isclose(p.s, s)]
    return float(v)


CHECKS = [
    # the introduction
    Check("reduced run length", r"the run to t = (?P<v>\d+), resumed",
          lambda t, m: _num(REDUCE["until=200"]), at=ANY),
    Check("reduced resume length", r"resumed to t = (?P<v>\d+)\)",
          lambda t, m: _num(REDUCE["until=300"]), at=ANY),
    Check("strip width", r"on an (?P<v>\d+) x \d+ l0 strip", lambda t, m: _box(t)[0], at=ANY),
    Check("strip height", r"on an \d+ x (?P<v>\d+) l0 strip",
          lambda t, m: _cfg(t)["box"]["strip_height"], at=ANY),
    Check("box width", r"in an (?P<v>\d+) x \d+ l0 box", lambda t, m: _box(t)[0], at=ANY),
    Check("box height", r"in an \d+ x (?P<v>\d+) l0 box", lambda t, m: _box(t)[1], at=ANY),
    Check("S1 strip width", r"S1 on the (?P<v>\d+) x \d+ l0 strip",
          lambda t, m: _s1(t).box.width, at=ANY),
    Check("S1 strip height", r"S1 on the \d+ x (?P<v>\d+) l0 strip",
          lambda t, m: _s1(t).box.strip_height, at=ANY),
    Check("S1 end", r"(?:t = |until=)(?P<v>610)\b", lambda t, m: _s1(t).run.until, at=ANY,
          many=True),
    Check("run length of section 2", r"\(about [\d-]+ s for (?P<v>\d+) t0\)",
          lambda t, m: _written_until("epifinger.run("), at=ANY),
    Check("resumed length of section 3", r"\(about [\d-]+ s for (?P<v>\d+) t0 more\)",
          lambda t, m: _written_until("epifinger.resume(") - _written_until("epifinger.run("),
          at=ANY),
    # 1. prepare
    Check("steady density", r"steady density \((?P<v>[\d.]+) cells per l0\^2\)",
          lambda t, m: t.ns["strip"].cells_end / (_box(t)[0] * _cfg(t)["box"]["strip_height"]),
          tol=0.005, at=ANY),
    Check("relaxation", r"relaxes it for (?P<v>\d+) t0", at=ANY,
          measure=lambda t, m: -_prepare_start(t)),
    Check("strip cells", r"You should see `completed (?P<v>\d+) cells`",
          lambda t, m: t.ns["strip"].cells_end, at=ANY),
    # 2. run
    Check("run steps", r"`completed (?P<v>\d+) steps, \d+ -> \d+ cells`",
          lambda t, m: t.after("epifinger.run(")["res"].steps, at=run_scaled),
    Check("run cells at the release", r"`completed \d+ steps, (?P<v>\d+) -> \d+ cells`",
          lambda t, m: t.after("epifinger.run(")["res"].cells_start, at=ANY),
    Check("run cells at its end", r"`completed \d+ steps, \d+ -> (?P<v>\d+) cells`",
          lambda t, m: t.after("epifinger.run(")["res"].cells_end),
    Check("time step", r"\(dt = (?P<v>[\d.]+) t0\)", lambda t, m: _cfg(t)["run"]["dt"], at=ANY),
    Check("output interval", r"with a frame every (?P<v>\d+) t0 from the release",
          lambda t, m: _frame_interval(t), at=ANY),
    Check("leader selected (about)", r"selected at the front after about (?P<v>\d+) t0",
          lambda t, m: _first_time(t, "leader"), tol=3),
    Check("leader's first frame", r"the first frame that shows it is at t = (?P<v>\d+)\)",
          lambda t, m: _first_time(t, "leader")),
    # 3. resume
    Check("resumed steps", r"`completed at (?P<v>\d+) steps since the release`",
          lambda t, m: t.after("epifinger.resume(")["res"].steps, at=resume_scaled),
    # the run's end, wherever the text names it (section 4's printed line among them)
    Check("end of the run", r"\bt = (?P<v>300)\b", lambda t, m: _end(t), at=resume_scaled,
          many=True),
    Check("report's time", r"`t = (?P<v>\d+): baseline", lambda t, m: _report(t)["time"],
          at=resume_scaled),
    # 4. analyze
    Check("baseline", r"baseline y_b = (?P<v>[\d.]+),", lambda t, m: _report(t)["baseline"],
          tol=0.2),
    Check("std(h)", r"std\(h\) = (?P<v>[\d.]+), detached",
          lambda t, m: _report(t)["front_std"], rel=0.1),
    Check("detached cells", r"detached cells (?P<v>\d+)`",
          lambda t, m: _report(t)["detached"]["cells"]),
    Check("finger's tip x", r"`finger at x = (?P<v>[\d.]+):", lambda t, m: _finger(t)["tip_x"],
          tol=0.5),
    Check("L_f", r"L_f = (?P<v>[\d.]+), W_f", lambda t, m: _finger(t)["length"], rel=0.05),
    Check("W_f", r"W_f = (?P<v>[\d.]+), f30", lambda t, m: _finger(t)["width"], rel=0.1),
    Check("f30", r"f30 = (?P<v>[\d.]+), \d+ leader", lambda t, m: _finger(t)["f30"], tol=0.03),
    Check("finger's leaders", r"f30 = [\d.]+, (?P<v>\d+) leader\(s\)`",
          lambda t, m: _finger(t)["leaders"]),
    # 5. tables
    Check("regular cells", r"`type` counts (?P<v>\d+) regular cells",
          lambda t, m: _type_count(t, "regular")),
    Check("boundary cells", r"(?P<v>\d+) boundary cells \(the cable",
          lambda t, m: _type_count(t, "boundary")),
    Check("leaders", r"\(the cable runs along them\) and (?P<v>\d+) leader",
          lambda t, m: _type_count(t, "leader")),
    Check("series stride", r"\(every (?P<v>\d+) t0 here;",
          lambda t, m: float(np.unique(np.diff(_series(t).time)).item()), at=every_scaled),
    Check("frames", r"every frame, (?P<v>\d+) of them", lambda t, m: _n_frames(t),
          at=frames_scaled),
    Check("first finger (series)", r"`finger_length` absent until t = (?P<v>\d+)",
          lambda t, m: _first_finger(t).time),
    Check("first L_f (series)", r"where it starts at (?P<v>[\d.]+) l0",
          lambda t, m: _first_finger(t).finger_length, rel=0.05),
    Check("last L_f (series)", r"growing almost linearly to (?P<v>[\d.]+) l0 at",
          lambda t, m: _series(t).finger_length.iloc[-1], rel=0.05),
    Check("std(h) at the release", r"std\(h\) rises from (?P<v>[\d.]+) to",
          lambda t, m: _series(t).front_std.iloc[0], tol=0.01, at=ANY),
    Check("std(h) before the finger", r"rises from [\d.]+ to (?P<v>[\d.]+) l0 before the finger",
          lambda t, m: _std_before_finger(t), rel=0.05),
    Check("std(h) with the finger", r"drops to (?P<v>[\d.]+) l0 when it does",
          lambda t, m: _first_finger(t).front_std, rel=0.05),
    Check("std(h) at the end", r"and rises again to (?P<v>[\d.]+) l0\.",
          lambda t, m: _series(t).front_std.iloc[-1], rel=0.1),
    Check("leader was a boundary cell", r"a boundary cell from t = (?P<v>\d+)\)",
          lambda t, m: _first_time(t, "boundary")),
    Check("leader promoted", r"is promoted at t = (?P<v>\d+) and climbs",
          lambda t, m: _first_time(t, "leader")),
    Check("leader's start y", r"climbs from y of about (?P<v>[\d.]+) to",
          lambda t, m: _track(t)[0].y.iloc[0], tol=0.1),
    Check("leader's end y", r"climbs from y of about [\d.]+ to (?P<v>[\d.]+) l0:",
          lambda t, m: _track(t)[0].y.iloc[-1], tol=0.2),
    Check("leader's climb at first", r"at (?P<v>[\d.]+) l0/t0 over the first (?P<a>\d+) t0",
          lambda t, m: _climb(t, 0, _g(m, "a")), rel=0.1),
    Check("leader's climb next",
          r"over the first (?P<a>\d+) t0, (?P<v>[\d.]+) l0/t0 over the next (?P<b>\d+)",
          lambda t, m: _climb(t, _g(m, "a"), _g(m, "a") + _g(m, "b")), rel=0.1),
    Check("leader's climb later", r"and (?P<v>[\d.]+) l0/t0 from t = (?P<a>\d+) on",
          lambda t, m: _climb(t, _g(m, "a"), _end(t)), rel=0.1),
    Check("leader against the baseline",
          r"(?P<r>[\d.]+) l0/t0 from t = (?P<a>\d+) on, about (?P<v>\d+) times the speed",
          lambda t, m: _climb(t, _g(m, "a"), _end(t)) / _baseline_speed(t, _end(t)), rel=0.15),
    Check("baseline's speed", r"\((?P<v>[\d.]+) l0/t0 over the (?P<T>\d+) t0\)",
          lambda t, m: _baseline_speed(t, _g(m, "T")), rel=0.1),
    # 6. plot
    Check("bump's x", r"a pointed bump near x = (?P<v>\d+)", lambda t, m: _finger(t)["tip_x"],
          tol=1),
    Check("leader's y in the plot", r"the red leader at y of about (?P<v>[\d.]+)",
          lambda t, m: _type_y(t, "leader"), tol=0.3),
    Check("loose cells on the right wall", r"up to y of about (?P<v>\d+) on the right wall",
          lambda t, m: _wall_top(t, "right"), tol=1),
    Check("loose cells on the left wall", r"on the right wall and (?P<v>\d+) on the left one",
          lambda t, m: _wall_top(t, "left"), tol=1),
    Check("wall margin of the front", r"the (?P<v>\d+) l0 next to each wall",
          lambda t, m: _analysis_default("wall_margin"), at=ANY),
    Check("leader's track start", r"of the finger from y of about (?P<v>[\d.]+)\.",
          lambda t, m: _track(t)[0].y.iloc[0], tol=0.1),
    Check("L_f appears (plot)", r"L_f appearing at t = (?P<v>\d+)",
          lambda t, m: _first_finger(t).time),
    Check("first L_f (plot)", r"\((?P<v>[\d.]+) l0, the first frame",
          lambda t, m: _first_finger(t).finger_length, rel=0.05),
    Check("finger threshold", r"the bump is (?P<v>\d+) l0 above the baseline",
          lambda t, m: _analysis_default("threshold"), at=ANY),
    Check("last L_f (plot)", r"rising almost linearly to (?P<v>[\d.]+) l0;",
          lambda t, m: _series(t).finger_length.iloc[-1], rel=0.05),
    Check("std(h) at the end (plot)", r"rising slowly, to (?P<v>[\d.]+) and [\d.]+ l0",
          lambda t, m: _series(t).front_std.iloc[-1], rel=0.1),
    Check("baseline's advance", r"rising slowly, to [\d.]+ and (?P<v>[\d.]+) l0",
          lambda t, m: _series(t).baseline.iloc[-1] - _series(t).baseline.iloc[0], tol=0.1),
    Check("leader's speed spike", r"a spike of (?P<v>[\d.]+) l0/t0 at t = \d+, soon after the",
          lambda t, m: _speed_spike(t)[0], tol=0.02),
    Check("leader's speed spike time", r"l0/t0 at t = (?P<v>\d+), soon after the release",
          lambda t, m: _speed_spike(t)[1]),
    Check("leader's speed before promotion", r"a dip to (?P<v>[\d.]+) l0/t0 before its",
          lambda t, m: _speed_before_promotion(t), tol=0.005),
    Check("leader's speed peak", r"a peak of (?P<v>[\d.]+) l0/t0 at t of about",
          lambda t, m: _speed_peak(t)[0], tol=0.01),
    Check("leader's speed peak time", r"l0/t0 at t of about (?P<v>\d+), then",
          lambda t, m: _speed_peak(t)[1], tol=5),
    Check("leader's speed at the end (low)",
          r"then (?P<v>[\d.]+)-[\d.]+ l0/t0 in the last (?P<w>\d+) t0",
          lambda t, m: _speed_last(t, _g(m, "w")).min(), tol=0.005),
    Check("leader's speed at the end (high)",
          r"then [\d.]+-(?P<v>[\d.]+) l0/t0 in the last (?P<w>\d+) t0",
          lambda t, m: _speed_last(t, _g(m, "w")).max(), tol=0.005),
    # 7. panels
    Check("figure files", r"\((?P<v>\d+) files\)", lambda t, m: len(t.ns["panels"])),
    Check("f30 of the histogram", r"orientation histogram \(f30 = (?P<v>[\d.]+)\)",
          lambda t, m: _csv(t, "orientation").f30.iloc[0], tol=0.03),
    Check("histogram's peak (from)", r"peaks in the bin from (?P<v>-?\d+) to",
          lambda t, m: _orientation_peak(t)[0]),
    Check("histogram's peak (to)", r"peaks in the bin from -?\d+ to (?P<v>-?\d+) degrees",
          lambda t, m: _orientation_peak(t)[1]),
    Check("finger's lean", r"leaning (?P<v>\d+) degrees to the nearest degree",
          lambda t, m: abs(_lean_left(t)), tol=0.5),
    Check("finger's tip x (its axis)", r"its tip and its base both at x = (?P<v>[\d.]+)\)",
          lambda t, m: _finger(t)["tip_x"], tol=0.05),
    Check("finger's base x", r"its tip and its base both at x = (?P<v>[\d.]+)\)",
          lambda t, m: _finger(t)["base_x"], tol=0.05),
    Check("speed along the finger (low)", r"where it is lowest \((?P<v>[\d.]+) l0/t0\)",
          lambda t, m: _csv(t, "speed_profile").speed.min(), rel=0.1),
    Check("speed along the finger (high)",
          r"the half of the finger next to the tip \((?P<v>[\d.]+) l0/t0, its highest\)",
          lambda t, m: _csv(t, "speed_profile").speed.max(), rel=0.1),
    Check("T_l at the tip", r"\(d < (?P<d>[\d.]+): (?P<v>[\d.]+) F0 in the tip bin",
          lambda t, m: _T_l(t).T_l.iloc[0], tol=0.03),
    Check("T_l behind the tip (low)",
          r"\(d < (?P<d>[\d.]+): [\d.]+ F0 in the tip bin, (?P<v>[\d.]+)-[\d.]+ F0 behind",
          lambda t, m: _T_l_behind(t, _g(m, "d")).min(), tol=0.02),
    Check("T_l behind the tip (high)",
          r"\(d < (?P<d>[\d.]+): [\d.]+ F0 in the tip bin, [\d.]+-(?P<v>[\d.]+) F0 behind",
          lambda t, m: _T_l_behind(t, _g(m, "d")).max(), tol=0.02),
    Check("T_l further down (low)",
          r"\(d < (?P<d>[\d.]+):[^;]*?between (?P<v>-?[\d.]+) and -?[\d.]+ F0 further down",
          lambda t, m: _T_l_further(t, _g(m, "d")).min(), tol=0.02),
    Check("T_l further down (high)",
          r"\(d < (?P<d>[\d.]+):[^;]*?between -?[\d.]+ and (?P<v>-?[\d.]+) F0 further down",
          lambda t, m: _T_l_further(t, _g(m, "d")).max(), tol=0.02),
    Check("T_in at the left edge",
          r"T_in of (?P<v>[\d.]+) and [\d.]+ F0 at s = (?P<s>-?[\d.]+) and",
          lambda t, m: _T_in(t, _g(m, "s")), tol=0.02),
    Check("T_in at the right edge",
          r"T_in of [\d.]+ and (?P<v>[\d.]+) F0 at s = -?[\d.]+ and (?P<s>-?[\d.]+)\)",
          lambda t, m: _T_in(t, _g(m, "s")), tol=0.02),
    # 8. OVITO (measured from the GSD file with gsd and scipy)
    Check("box x from", r"x in \[(?P<v>-?\d+), -?\d+\]", lambda t, m: -_box(t)[0] / 2, at=ANY),
    Check("box x to", r"x in \[-?\d+, (?P<v>-?\d+)\]", lambda t, m: _box(t)[0] / 2, at=ANY),
    Check("box y from", r"y in \[(?P<v>-?\d+), -?\d+\]", lambda t, m: -_box(t)[1] / 2, at=ANY),
    Check("box y to", r"y in \[-?\d+, (?P<v>-?\d+)\]", lambda t, m: _box(t)[1] / 2, at=ANY),
    Check("traction components", r"`traction` \((?P<v>\d+) components\)",
          lambda t, m: _last_frame(t).log["particles/traction"].shape[1], at=ANY),
    Check("elements (OVITO)", r"Expect (?P<v>\d+) elements at t =",
          lambda t, m: _last_frame(t).particles.N),
    Check("clusters (OVITO)", r"and (?P<v>\d+) clusters within (?P<r>[\d.]+) l0",
          lambda t, m: len(_clusters(t, _g(m, "r"))[0])),
    Check("cluster cut-off", r"clusters within (?P<v>[\d.]+) l0",
          lambda t, m: _code_cutoff(t), at=ANY),
    Check("sheet's elements (OVITO)",
          r"clusters within (?P<r>[\d.]+) l0, the sheet holding (?P<v>\d+) of the elements",
          lambda t, m: _clusters(t, _g(m, "r"))[0][0]),
    # 9. freud (the same clusters, with r_max of the block)
    Check("positions in the plane", r"\(centred box, z = (?P<v>\d+)\)",
          lambda t, m: float(np.abs(_last_frame(t).particles.position[:, 2]).max()), at=ANY),
    Check("clusters (freud)", r"Expect (?P<v>\d+) clusters at t = \d+:",
          lambda t, m: len(_clusters(t, _code_cutoff(t))[0])),
    Check("sheet's elements (freud)", r"the sheet, with (?P<v>\d+) of the \d+ elements",
          lambda t, m: _clusters(t, _code_cutoff(t))[0][0]),
    Check("elements (freud)", r"the sheet, with \d+ of the (?P<v>\d+) elements",
          lambda t, m: _last_frame(t).particles.N),
    Check("the loose cells' length (shortest)",
          r"its two elements (?P<v>[\d.]+)-[\d.]+ l0 apart",
          lambda t, m: _loose_cells(t, _code_cutoff(t)).min(), tol=0.01),
    Check("the loose cells' length (longest)", r"its two elements [\d.]+-(?P<v>[\d.]+) l0 apart",
          lambda t, m: _loose_cells(t, _code_cutoff(t)).max(), tol=0.01),
    Check("largest loose piece", r"the pieces hold (?P<v>\d+), \d+ and \d+ elements",
          lambda t, m: _piece(t, _code_cutoff(t), 1)),
    Check("second loose piece", r"the pieces hold \d+, (?P<v>\d+) and \d+ elements",
          lambda t, m: _piece(t, _code_cutoff(t), 2)),
    Check("third loose piece", r"the pieces hold \d+, \d+ and (?P<v>\d+) elements",
          lambda t, m: _piece(t, _code_cutoff(t), 3)),
    Check("single elements", r"the other (?P<v>\d+) are single elements",
          lambda t, m: _single_elements(t, _code_cutoff(t))),
]


# numbers of the text that are not checked, and why
UNCHECKED = [
    (r"^## (\d+)\.", "section numbers"),
    (r"about ([\d-]+) (?:s|minutes)\b", "times of the blocks (machine dependent)"),
    (r"(\d+)-core machine|on (\d+) threads", "the machine the times were taken on"),
    (r"(3300) cells", "the paper strip's cells (docs/PERFORMANCE.md), not prepared here"),
    (r"(1)/(6) for random", "the fraction within 30 degrees of uniform directions"),
    (r"within (30) degrees of its axis", "the definition of f30 (docs/ANALYSIS.md)"),
    (r"run\.seed=(\d+)", "command-line and keyword examples"),
    (r"time=(200)\)", "a keyword example"),
    (r"bottom wall is y = (0)", "a definition of the coordinates"),
]

_NUMBER = re.compile(r"(?<![\w.^/])\d+(?:\.\d+)?(?!\w)")


def _prose_numbers(text):
    """(start, end) of every number of the text outside its ```python blocks."""
    code = [m.span() for m in _BLOCK.finditer(text)]
    return [m.span() for m in _NUMBER.finditer(text)
            if not any(a <= m.start() < b for a, b in code)]


def _matches(check, text):
    found = list(check.regex.finditer(text))
    assert found, f"{check.name}: {check.pattern!r} is not in the tutorial"
    assert check.many or len(found) == 1, f"{check.name}: {check.pattern!r} is there " \
                                          f"{len(found)} times"
    return found


def evaluate(tut: Tutorial, text: str, checks=CHECKS) -> tuple[list, list]:
    """Compare the text's numbers with the run's: (passed, failed), each a list of
    (check, match, expected, measured); the failures also as readable lines."""
    passed, failed = [], []
    for c in checks:
        if not c.applies(tut):
            continue
        for m in _matches(c, text):
            e = c.expected(float(m["v"]), tut)
            got = float(c.measure(tut, m))
            (passed if c.ok(e, got) else failed).append((c, m, e, got))
    return passed, failed


def _failures(failed):
    return [f"{c.name}: the text says {m['v']} (expected {e:g} here), measured {got:g}"
            f" (tolerance {max(c.tol, c.rel * abs(e)):g})" for c, m, e, got in failed]


def _perturbed(m):
    """The checked number and one well outside its tolerance, written alike."""
    s = m["v"]
    return s, f"{float(s) + 1e6 + 1:.{len(s.partition('.')[2])}f}"


def check_numbers(tut: Tutorial):
    text = TUTORIAL.read_text()
    passed, failed = evaluate(tut, text)
    assert not failed, "\n".join(["docs/TUTORIAL.md's numbers drifted:"] + _failures(failed))
    # and each check reads its number from the text: a drifted number fails it
    for c, m, _, _ in passed:
        old, new = _perturbed(m)
        a, b = m.span("v")
        drifted = text[:a] + new + text[b:]
        try:  # fails, or no longer finds the number (a pattern that names it: "t = 300")
            _, bad = evaluate(tut, drifted, [c])
            caught = bad or len(c.regex.findall(drifted)) < len(c.regex.findall(text))
        except AssertionError:
            caught = True
        assert caught, f"{c.name}: the check passes with {old} changed to {new}"
    return passed


def check_outputs(tut: Tutorial):
    """Every output the text quotes (``You should see `...` ``, ``Expect `...` ``) is printed:
    as written at the full length (the run is deterministic); at the reduced length with other
    numbers, and without the finger's line (no finger yet)."""
    text = TUTORIAL.read_text()
    quoted = []
    for m in re.finditer(r"(?:You\s+should\s+see|[Ee]xpect)\s+(`[^`]+`(?:\s+and\s+`[^`]+`)?)",
                         text):
        quoted += [" ".join(q.split()) for q in re.findall(r"`([^`]+)`", m.group(1))]
    assert len(quoted) >= 5, quoted
    lines = {ln.strip() for _, p, _ in tut.ran for ln in p.splitlines()}
    for q in quoted:
        if tut.full:
            assert q in lines, f"the tutorial quotes {q!r}, the blocks printed {sorted(lines)}"
        elif not q.startswith("finger at"):
            pat = re.sub(r"\\?-?\d+(?:\\\.\d+)?", r"-?\\d+(?:\\.\\d+)?", re.escape(q))
            assert any(re.fullmatch(pat, ln) for ln in lines), (q, sorted(lines))


def check_file(tut: Tutorial):
    """What section 8 says the GSD file holds (names, not numbers)."""
    f = _last_frame(tut)
    assert list(f.particles.types) == ["regular", "boundary", "leader"]
    for key in ("cell", "front", "motile", "traction", "g"):
        assert f"particles/{key}" in f.log, key
    assert "time" in f.log and f.particles.velocity is not None
    if tut.full:
        assert list(f.bonds.types) == ["cable"] and f.bonds.N > 0


# --------------------------------------------------------------------------------------------
# the tests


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


def test_every_number_of_the_text_is_checked():
    """Each number of the prose is the ``v`` (or an argument) of a check, or in UNCHECKED."""
    text = TUTORIAL.read_text()
    covered = []
    for c in CHECKS:
        for m in _matches(c, text):
            covered += [m.span(g) for g in m.re.groupindex]
    for pat, _ in UNCHECKED:
        for m in re.finditer(pat.replace(" ", r"\s+"), text, re.M):
            covered += [m.span(i) for i in range(1, len(m.groups()) + 1) if m.group(i)]
    loose = [(text.count("\n", 0, a) + 1, text[a:b]) for a, b in _prose_numbers(text)
             if not any(x <= a and b <= y for x, y in covered)]
    assert not loose, f"numbers of docs/TUTORIAL.md (line, number) without a check: {loose}"


def test_tutorial_runs(reduced):
    tut, ns = reduced, reduced.ns
    assert len(tut.ran) >= 8
    out = tut.out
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
    assert ns["panels"] and all((tut.root / p).is_file() for p in ns["panels"])
    movie = tut.root / ns["movie"]   # paths relative to the folder the blocks ran in
    assert movie.is_file() and movie.stat().st_size > 1000


def test_tutorial_numbers_at_reduced_length(reduced):
    passed = check_numbers(reduced)
    assert len(passed) >= 25
    check_outputs(reduced)
    check_file(reduced)


@pytest.mark.validate
def test_tutorial_full_length(tmp_path):
    """The tutorial as written (about 2-3 minutes): every number of the text."""
    tut = run_tutorial(tmp_path, {})
    passed = check_numbers(tut)
    names = {c.name for c, *_ in passed}
    assert names == {c.name for c in CHECKS}, {c.name for c in CHECKS} - names
    check_outputs(tut)
    check_file(tut)
    # the whole run, as the text says
    assert tut.ns["report"]["time"] == 300.0 and len(tut.ns["series"]) == 31


@pytest.mark.parametrize("mark,expected", [("", True), ("skip", False),
                                           ("requires numpy", True),
                                           ("requires no_such_module_here", False)])
def test_markers(mark, expected):
    assert _runs_here(mark) is expected
