"""Velocities from displacements over a window, time-averaged tractions, and the coarse fields.

The synthetic trajectory moves a lattice sheet with a known velocity field (a shear,
v = (0.1 + 0.02 y, 0), so every cell keeps its y and the answer is exact) while each frame's
stored, instantaneous velocities and tractions carry large noise that cancels over the window.
"""

import numpy as np
import pytest

from epifinger.analysis.fields import coarse_fields
from epifinger.analysis.frames import frame_from_arrays, open_trajectory, write_trajectory
from epifinger.analysis.window import (displacement_velocity, window_start, window_traction,
                                       windowed_frame)

LX, LY = 20.0, 10.0
TIMES = np.arange(0.0, 12.1, 2.0)  # frames every 2 t0 to t = 12


def v_true(y):
    return np.c_[0.1 + 0.02 * y, np.zeros_like(y)]


def T_true(p):
    return np.c_[0.3 + 0.0 * p[:, 0], -0.2 + 0.05 * p[:, 1]]


def _frames(periodic=False, born_at=None):
    xs, ys = np.meshgrid(np.arange(LX) + 0.5, np.arange(LY) + 0.5)
    c0 = np.c_[xs.ravel(), ys.ravel()]
    off = np.array([0.3, 0.0])
    rng = np.random.default_rng(1)
    frames = []
    for k, t in enumerate(TIMES):
        c = c0 + v_true(c0[:, 1]) * t
        if periodic:
            c[:, 0] %= LX
        tags = np.arange(len(c))
        if born_at is not None and t >= born_at:  # one more cell, born at t = born_at
            c = np.vstack([c, [[5.0, 5.2]]])
            tags = np.append(tags, 10_000)
        p1, p2 = c - off, c + off
        pos = np.empty((2 * len(c), 2))
        pos[0::2], pos[1::2] = p1, p2
        noise = rng.normal(0, 1.0, pos.shape)  # instantaneous velocity: noise only
        sign = 1.0 if k % 2 == 0 else -1.0  # traction noise that cancels over an even count
        tra = T_true(pos) + sign * 0.7
        frames.append(frame_from_arrays(p1, p2, LX, LY, time=t, step=k, vel=noise, traction=tra,
                                        cell_id=tags, periodic_x=periodic))
    return frames


@pytest.fixture
def traj(tmp_path):
    path = write_trajectory(tmp_path / "trajectory.gsd", _frames())
    with open_trajectory(path) as t:
        yield t


def test_window_start_is_the_frame_nearest_t_minus_window():
    assert window_start(TIMES, 6, 10.0) == 1  # t = 12: the frame at t = 2
    assert window_start(TIMES, 6, 3.0) in (4, 5)  # 9 is between 8 and 10
    assert window_start(TIMES, 0, 10.0) is None


def test_displacement_velocity_recovers_the_imposed_field(traj):
    k = len(TIMES) - 1
    v = displacement_velocity(traj, k, 10.0)
    y = traj[k].pos[:, 1]
    # positions are stored as float32: the field to 1e-5
    np.testing.assert_allclose(v, v_true(np.round(y - 0.5) + 0.5), atol=1e-5)
    # the stored velocities are the noise, nothing like it
    assert np.abs(traj[k].vel - v_true(y)).mean() > 0.5


def test_window_traction_averages_the_noise_away(traj):
    k = len(TIMES) - 1  # frames t = 2 .. 12: six frames, three of each sign
    T = window_traction(traj, k, 10.0)
    np.testing.assert_allclose(T, T_true(traj[k].pos), atol=1e-5)
    np.testing.assert_allclose(traj[k].traction, T_true(traj[k].pos) + 0.7, atol=1e-5)


def test_windowed_frame_keeps_positions_and_zero_window_is_the_frame(traj):
    k = len(TIMES) - 1
    w = windowed_frame(traj, k, 10.0)
    np.testing.assert_array_equal(w.pos, traj[k].pos)
    assert not np.allclose(w.vel, traj[k].vel)
    z = windowed_frame(traj, k, 0.0)
    np.testing.assert_array_equal(z.vel, traj[k].vel)
    with pytest.raises(ValueError, match="window"):
        windowed_frame(traj, k, -1.0)


def test_a_cell_born_inside_the_window_has_no_velocity(tmp_path):
    path = write_trajectory(tmp_path / "t.gsd", _frames(born_at=6.0))
    with open_trajectory(path) as t:
        k = len(TIMES) - 1
        v = displacement_velocity(t, k, 10.0)
        assert np.isnan(v[-2:]).all() and np.isfinite(v[:-2]).all()
        # the traction of the new cell is averaged over the frames that hold it
        T = window_traction(t, k, 10.0)
        assert np.isfinite(T).all()


def test_periodic_displacement_is_unwrapped(tmp_path):
    path = write_trajectory(tmp_path / "p.gsd", _frames(periodic=True))
    with open_trajectory(path) as t:
        k = len(TIMES) - 1
        v = displacement_velocity(t, k, 12.0)
        y = t[k].pos[:, 1]
        np.testing.assert_allclose(v, v_true(np.round(y - 0.5) + 0.5), atol=1e-5)


def test_coarse_fields_on_the_known_field(traj):
    k = len(TIMES) - 1
    f = coarse_fields(windowed_frame(traj, k, 10.0), grid=2.0, window=10.0)
    assert f.vx.shape == (5, 10) and f.x[0] == 1.0 and f.y[-1] == 9.0
    # each 2 x 2 box holds two rows of cells at y = Y -+ 0.5: their mean velocity is v(Y)
    Y = np.repeat(f.y[:, None], f.x.size, axis=1)
    full = f.count == 8
    assert full.sum() > 30  # the sheet has moved: the boxes it shears across hold fewer
    np.testing.assert_allclose(f.vx[full], (0.1 + 0.02 * Y)[full], atol=1e-5)
    np.testing.assert_allclose(f.vy[full], 0.0, atol=1e-5)
    # traction stress: eight elements of T(p) per 4 l0^2, T linear in y
    np.testing.assert_allclose(f.Tx[full], 8 * 0.3 / 4, atol=1e-5)
    np.testing.assert_allclose(f.Ty[full], (8 * (-0.2 + 0.05 * Y) / 4)[full], atol=1e-5)
    with pytest.raises(ValueError, match="grid"):
        coarse_fields(traj[k], grid=0.0)


def test_fields_files_open_with_xarray_and_carry_units(traj, tmp_path):
    import xarray as xr

    f = coarse_fields(windowed_frame(traj, len(TIMES) - 1, 10.0), grid=2.0, window=10.0)
    nc, csv = f.write(tmp_path / "fields_t12")
    with xr.open_dataset(nc) as ds:
        assert ds["vx"].attrs["units"] == "l0/t0" and ds["Tx"].attrs["units"] == "F0/l0^2"
        assert ds["x"].attrs["units"] == "l0" and ds.attrs["window"] == 10.0
        np.testing.assert_allclose(ds["vx"].values, f.vx, equal_nan=True)
        assert ds["count"].dtype.kind == "i"
    lines = csv.read_text().splitlines()
    assert lines[0].startswith("x [l0],y [l0],vx [l0/t0]")
    # one row per box holding an element with a velocity or a cell's centre
    assert len(lines) - 1 == int(((f.count > 0) | (f.cells > 0)).sum())


def test_fields_command_writes_netcdf_csv_png_and_refuses_bad_arguments(tmp_path, capsys):
    import xarray as xr

    from epifinger.render.cli import main

    run = tmp_path / "run"
    run.mkdir()
    write_trajectory(run / "trajectory.gsd", _frames())
    assert main(["fields", str(run), "--time", "12", "--grid", "2"]) == 0
    out = capsys.readouterr().out.split()
    stem = "fields_t12_grid2_window10"  # every option that changes the files names them
    assert [p.rsplit("/", 1)[-1] for p in out] == [f"{stem}.nc", f"{stem}.csv", f"{stem}.png"]
    with xr.open_dataset(run / "fields" / f"{stem}.nc") as ds:
        full = ds["count"].values == 8
        np.testing.assert_allclose(ds["vx"].values[full],
                                   (0.1 + 0.02 * ds["y"].values[:, None] + 0 * ds["x"].values
                                    )[full], atol=1e-5)
    for bad in (["--grid", "0"], ["--grid", "abc"], ["--window", "-1"], ["--time", "99"]):
        with pytest.raises(SystemExit) as e:
            code = main(["fields", str(run), *bad])
            raise SystemExit(code)
        assert e.value.code == 2, bad
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("epifinger fields: "), (bad, err)
    assert main(["fields", str(tmp_path / "missing")]) == 2


def test_a_view_at_a_longer_interval_is_the_trajectory_written_at_it(tmp_path):
    """A run written every 2 t0 seen every 4 t0 gives the numbers of the run written every 4 t0:
    the windowed fields, the times, and the readers that open the file by its path (the cell
    types, the lineage) follow the view.  The claims report measures S1 so on S7's runs."""
    from epifinger.analysis.frame import _typeid_cells

    frames = _frames(born_at=6.0)
    every2 = write_trajectory(tmp_path / "every2.gsd", frames)
    every4 = write_trajectory(tmp_path / "every4.gsd", [f for f in frames if f.time % 4 == 0])
    with open_trajectory(every2, interval=4.0) as a, open_trajectory(every4) as b, \
            open_trajectory(every2) as full:
        assert len(full) == 7 and len(a) == len(b) == 4
        assert list(a.file_frames) == [0, 2, 4, 6] and np.array_equal(a.times, b.times)
        for k in range(len(b)):
            fa, fb = windowed_frame(a, k, 8.0), windowed_frame(b, k, 8.0)
            for name in ("pos", "vel", "traction", "cell_tag"):
                np.testing.assert_array_equal(getattr(fa, name), getattr(fb, name))
        # the view matters: over every frame the window's traction noise cancels
        assert not np.allclose(windowed_frame(full, 6, 8.0).traction,
                               windowed_frame(a, 3, 8.0).traction)
        ta, tb = list(_typeid_cells(a)), list(_typeid_cells(b))
        assert len(ta) == 4 and all(x[0] == y[0] and np.array_equal(x[1], y[1])
                                    and np.array_equal(x[2], y[2]) for x, y in zip(ta, tb))
        la, lb = a.lineage(), b.lineage()
        assert la.equals(lb) and int(la.loc[la.tag == 10_000, "first_frame"].iloc[0]) == 2
    with pytest.raises(ValueError, match="interval"):
        open_trajectory(every2, interval=0.0)
