"""``epifinger analyze``, ``figures`` and ``movie`` on a short real engine run.

The other analysis and render tests use synthetic trajectories; this one runs the engine (a
20 x 30 walled box, an 8 l0 strip, 6 t0 after release, 7 frames; about a second) and checks
that the three commands work on what the engine really writes.

This run has the phenotype rules off (the demo preset is a small S1; see test_demo.py for a
run with a finger), so it has no finger (a finger must hold, or have held, a leader). For
such a run ``analyze`` reports an empty finger list and ``figures`` writes only the panels
that need no finger (``front`` and ``divisions``); the finger panels
(``voronoi_finger``, ``velocity_field``, ``speed_profile``, ``orientation``,
``traction_pattern``, ``traction_longitudinal``, ``traction_transverse``) and the ablation
panel are skipped. The tests below check that rule both ways, so they keep holding once the
engine makes leaders.
"""

import csv
import json
import math

import numpy as np
import pytest

from epifinger.analysis.frames import open_trajectory
from epifinger.cli import main
from epifinger.io.config import load
from epifinger.outdir import KINDS
from epifinger.render.movie import BACKGROUND, band_height, movie_resolution
from epifinger.runner import run

from helpers import REGULAR_ONLY
from test_render import _read_movie  # noqa: E402

OVERRIDES = [
    "box.width=20.0",
    "box.height=30.0",
    "box.strip_height=8.0",
    "prepare.relax_time=2.0",
    "prepare.steady_window=2.0",
    "run.until=6.0",
    "output.interval=1.0",
    *REGULAR_ONLY,
]
FINGER_PANELS = {"voronoi_finger", "velocity_field", "speed_profile", "orientation",
                 "traction_pattern", "traction_longitudinal", "traction_transverse"}
CONTRACT = {"time", "step", "fingers", "front_std", "baseline", "n_cells", "sheet_cells",
            "detached", "protrusions", "protrusions_per_100", "leaders",
            "velocity_correlation_length", "cell_sizes", "height_spectrum"}


@pytest.fixture(scope="module")
def real_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("real_run") / "r"
    res = run(load("demo", OVERRIDES), out, quiet=True)
    assert res.exit_reason == "completed"
    with open_trajectory(out) as traj:
        frames = list(traj)
    assert [fr.time for fr in frames] == [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    return out, frames


def _analyze(out, capsys, *extra):
    assert main(["analyze", str(out), "--json", *extra]) == 0
    return json.loads(capsys.readouterr().out)


def _csv(path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    header, body = rows[0], rows[1:]
    assert all(len(r) == len(header) for r in body), path
    return header, body


def test_analyze_json_contract(real_run, capsys):
    out, frames = real_run
    last = frames[-1]
    d = _analyze(out, capsys)
    assert set(d) == CONTRACT
    assert isinstance(d["time"], float) and d["time"] == last.time == 6.0
    assert isinstance(d["step"], int) and d["step"] == last.step
    assert isinstance(d["front_std"], float) and math.isfinite(d["front_std"])
    # a flat strip 6 t0 after release: rough at the scale of a cell, not zero, not huge
    assert 0.0 < d["front_std"] < 1.0
    assert isinstance(d["baseline"], float)
    for k in ("n_cells", "sheet_cells", "protrusions", "leaders"):
        assert isinstance(d[k], int), k
    assert isinstance(d["protrusions_per_100"], float)
    assert d["cell_sizes"]["cells"] == last.n_cells and 0.0 <= d["cell_sizes"]["frac_below_0.1"]
    hs = d["height_spectrum"]  # the flat strip's front: small modes summing to its variance
    assert len(hs["q"]) == len(hs["power"]) == round(hs["length"]) - 1  # 1 l0 bins
    assert sum(hs["power"]) == pytest.approx(hs["variance"], rel=0.01, abs=1e-4)
    assert set(d["detached"]) == {"small", "clusters", "cells", "clusters_with_leader"}
    assert all(isinstance(v, int) for v in d["detached"].values())
    assert d["n_cells"] == last.n_cells
    assert d["sheet_cells"] + d["detached"]["cells"] == d["n_cells"]
    assert d["sheet_cells"] > 0.9 * d["n_cells"]  # the strip is one sheet
    # no leaders in the engine yet, hence no finger
    assert d["leaders"] == 0 and d["fingers"] == []
    # the baseline is the top of the strip: compare with the highest element of each
    # 1 l0 column (element centres, so about one element radius below the tissue's edge)
    x, y = last.pos[:, 0], last.pos[:, 1]
    tops = [y[(x >= a) & (x < a + 1)].max() for a in range(int(last.Lx))]
    assert abs(d["baseline"] - np.median(tops)) < 1.5
    # --time picks the nearest frame
    d3 = _analyze(out, capsys, "--time", "3.2")
    assert d3["time"] == 3.0 and d3["step"] == frames[3].step < d["step"]


def test_figures_of_a_leaderless_run(real_run, capsys):
    out, frames = real_run
    d = _analyze(out, capsys)
    assert main(["figures", str(out)]) == 0
    folder = out / "figures"
    printed = capsys.readouterr().out
    marker = folder / KINDS["figures"].marker  # the folder says epifinger wrote it
    assert marker.is_file()
    files = sorted(p for p in folder.iterdir() if p != marker)
    assert f"wrote {len(files)} files to {folder}" in printed
    # every name ends in the frame's time (t = 6): NAME_t6.png
    assert all(p.stem.endswith("_t6") for p in files)
    names = {p.stem[: -len("_t6")] for p in files}
    assert {"front", "divisions"} <= names
    # finger panels exactly when there are fingers (none yet: no leaders), no ablation panel
    assert (names & FINGER_PANELS) == (FINGER_PANELS if d["fingers"] else set())
    assert "orientation_ablation" not in names
    if not d["fingers"]:  # and it says why
        assert "no finger: the leaders are off in this run (leader.enabled = false" in printed
    for n in names:
        png, pdf, cv = (folder / f"{n}_t6.{ext}" for ext in ("png", "pdf", "csv"))
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", png
        assert pdf.read_bytes()[:5] == b"%PDF-", pdf
        assert cv.stat().st_size > 0, cv
        _csv(cv)
    assert len(files) == 3 * len(names)

    header, rows = _csv(folder / "front_t6.csv")
    assert header == ["x", "h", "valid", "baseline"]
    a = np.array(rows, float)
    last = frames[-1]
    assert np.all(np.diff(a[:, 0]) > 0) and 0 <= a[0, 0] and a[-1, 0] <= last.Lx
    assert a.shape[0] >= last.Lx / 2  # bins no wider than 2 l0 across the box
    valid = a[:, 2] == 1
    assert np.all(np.isfinite(a[valid, 1]))
    # walled box: the columns next to the side walls are left out, the middle is kept
    assert not valid[0] and not valid[-1] and valid[a.shape[0] // 2]
    np.testing.assert_allclose(a[:, 3], d["baseline"], atol=1e-3)
    # std(h) over the valid columns is the front_std that analyze reports (no finger)
    assert np.std(a[valid, 1]) == pytest.approx(d["front_std"], abs=1e-3)

    header, rows = _csv(folder / "divisions_t6.csv")
    assert header == ["t", "x", "y", "depth_below_last_front"]
    assert len(rows) == sum(fr.divisions.shape[0] for fr in frames)


def test_movie_has_one_frame_per_trajectory_frame(real_run, capsys):
    out, frames = real_run
    assert main(["movie", str(out), "--quiet"]) == 0
    path = out / "movie_type.mp4"
    assert capsys.readouterr().out.strip() == str(path)
    meta, pics = _read_movie(path)
    assert len(pics) == len(frames) == 7
    assert meta["fps"] == 15
    # 1080 px on the longer side of the picture (at least 8 px per l0), padded to a multiple
    # of 16; height cropped 3 l0 above the top element; a legend band under the picture
    ytop = max(fr.pos[:, 1].max() for fr in frames) + 3.0
    res = movie_resolution(frames[0].Lx, ytop)
    assert max(frames[0].Lx, ytop) / res == pytest.approx(1080) and res <= 1 / 8
    ny = round(ytop / res)
    W = -(-round(frames[0].Lx / res) // 16) * 16
    hb = band_height(W)
    assert meta["size"] == (W, -(-(ny + hb) // 16) * 16)
    for k, (fr, img) in enumerate(zip(frames, pics)):
        H = img.shape[0]
        pic, band = img[: H - hb], img[H - hb :]
        tissue = np.abs(pic.astype(int) - BACKGROUND).sum(-1) > 30
        Hp = tissue.shape[0]
        # the strip fills the bottom of the picture
        assert tissue[int(0.7 * Hp):].mean() > 0.8, k
        # the highest tissue row sits just above the highest element (the left half: the
        # scale bar sits in the top-right corner)
        rows = np.flatnonzero(tissue[:, : W // 2].any(1))
        y_edge = (Hp - rows[0]) * res
        assert 0.0 < y_edge - fr.pos[:, 1].max() < 1.2, k
        # a time stamp at the left of the band, different in every frame; the legend on the
        # right of the band is the same in every frame
        ink = np.abs(band[:, : W // 4].astype(int) - BACKGROUND).sum(-1) > 30
        assert ink.sum() > 20, k
        if k:
            prev = pics[k - 1][H - hb :]
            assert (np.abs(band[:, : W // 4].astype(int) - prev[:, : W // 4]).sum(-1)
                    > 30).sum() > 10, k
            assert np.abs(band[:, W // 3 :].astype(int) - prev[:, W // 3 :]).mean() < 2, k
