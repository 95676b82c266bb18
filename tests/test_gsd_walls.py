"""The walls in the GSD file: ``log/walls/*`` says which sides are walls, where they stand and
how far they reach, frame by frame (``configuration/box`` is periodic for every GSD reader)."""

import math

import gsd.hoomd
import numpy as np
import pytest

from epifinger.io.config import load
from epifinger.io.trajectory import WALL_SIDES, read_walls
from epifinger.runner import run

from helpers import REGULAR_ONLY

TINY = ["box.width=20.0", "box.height=30.0", "box.strip_height=8.0", "prepare.relax_time=2.0",
        "prepare.steady_window=2.0", "run.until=2.0", "output.interval=1.0",
        "wall.range=0.6", "wall.stiffness=12.0", *REGULAR_ONLY]
KEYS = ("walls/sides", "walls/position", "walls/range", "walls/stiffness", "walls/pbc")


@pytest.fixture(scope="module", params=[False, True], ids=["walled", "periodic"])
def tiny(request, tmp_path_factory):
    periodic = request.param
    out = tmp_path_factory.mktemp("walls") / "r"
    cfg = load("demo", TINY + [f"box.periodic_x={str(periodic).lower()}"])
    assert run(cfg, out, quiet=True).exit_reason == "completed"
    return out, periodic


def _frames(path):
    with gsd.hoomd.open(str(path)) as t:
        return [t[i] for i in range(len(t))]


def _check(fr, periodic: bool, top: bool):
    for key in KEYS:
        assert key in fr.log, key  # written in every frame, not only frame 0
    sides = fr.log["walls/sides"]
    assert sides.dtype == np.uint8 and sides.shape == (4,)
    assert sides.tolist() == [0 if periodic else 1, 0 if periodic else 1, 1, 1 if top else 0]
    pos = fr.log["walls/position"]
    assert pos.dtype == np.float64 and pos.shape == (4,)
    want = [math.nan if periodic else 0.0, math.nan if periodic else 20.0, 0.0,
            8.0 if top else math.nan]
    np.testing.assert_array_equal(pos, want)
    assert fr.log["walls/range"].tolist() == [0.6]
    assert fr.log["walls/stiffness"].tolist() == [12.0]
    assert fr.log["walls/pbc"].dtype == np.uint8
    assert fr.log["walls/pbc"].tolist() == [1 if periodic else 0, 0, 0]
    assert fr.log["periodic_x"].tolist() == [1 if periodic else 0]
    # the box itself is unchanged: [Lx, Ly] of the config, positions centred on it
    assert fr.configuration.box.tolist() == [20.0, 30.0, 1.0, 0.0, 0.0, 0.0]
    w = read_walls(fr)
    assert set(w) == set(WALL_SIDES) | {"range", "stiffness", "pbc"}
    assert w["bottom"] == 0.0 and w["top"] == (8.0 if top else None)
    assert (w["left"], w["right"]) == ((None, None) if periodic else (0.0, 20.0))
    assert w["pbc"] == (periodic, False, False)
    # the elements lie between the walls, in simulation coordinates (position + box / 2)
    y = fr.particles.position[:, 1] + 15.0
    assert y.min() > 0.0 and (not top or y.max() < 8.0 + 0.6)
    if not periodic:
        x = fr.particles.position[:, 0] + 10.0
        assert x.min() > 0.0 and x.max() < 20.0


def test_walls_in_the_run(tiny):
    out, periodic = tiny
    frames = _frames(out / "trajectory.gsd")
    assert len(frames) >= 3
    for fr in frames:  # the run starts at the release: no upper wall in any frame
        _check(fr, periodic, top=False)


def test_walls_in_the_preparation(tiny):
    out, periodic = tiny
    frames = _frames(out / "strip" / "prepare.gsd")
    assert frames and float(frames[0].log["time"][0]) < 0.0
    for fr in frames:  # the upper wall stands through the whole preparation
        _check(fr, periodic, top=True)


def test_read_walls_of_an_older_file():
    assert read_walls(gsd.hoomd.Frame()) is None
