"""Movies and figures of a short synthetic run."""

import numpy as np
import pytest

from epifinger.analysis.frames import open_trajectory
from epifinger.analysis.voronoi import voronoi
from epifinger.render import write_demo_outputs
from epifinger.render.figures import (
    make_figures,
    plot_division_map,
    plot_front,
    plot_orientation,
    plot_profile,
    plot_traction_pattern,
    plot_velocity_field,
    plot_voronoi,
)
from epifinger.render.movie import (
    BACKGROUND,
    LEADER_RGB,
    band_height,
    legend_band,
    movie_frame,
    movie_resolution,
    render_movie,
    voronoi_rgb,
)

from test_analysis_claims import synthetic_run  # noqa: E402


def _read_movie(path):
    """(meta, frames) of an MP4, decoded by the ffmpeg that imageio-ffmpeg ships.

    (``imageio_ffmpeg.read_frames`` leaves its pipes to the garbage collector, which the strict
    warning filter of the test suite turns into errors.)
    """
    import re
    import subprocess

    import imageio_ffmpeg

    res = subprocess.run(
        [imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", "-i", str(path), "-f", "rawvideo",
         "-pix_fmt", "rgb24", "-"],
        capture_output=True, check=True,
    )
    err = res.stderr.decode(errors="replace")
    m = re.search(r"Stream #0.*Video:.*?(\d{2,5})x(\d{2,5})", err)
    w, h = int(m.group(1)), int(m.group(2))
    fps = float(re.search(r"([\d.]+) fps", err).group(1))
    raw = np.frombuffer(res.stdout, np.uint8)
    assert raw.size % (w * h * 3) == 0
    frames = list(raw.reshape(-1, h, w, 3))
    return {"size": (w, h), "fps": fps}, frames


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    folder = synthetic_run(tmp_path_factory.mktemp("render_run"), n=7, demote_at=5)
    # cable bonds in some frames, none in others
    from epifinger.analysis.frames import write_trajectory

    with open_trajectory(folder) as traj:
        frames = list(traj)
    for k, fr in enumerate(frames):
        if k % 2 == 0:
            fr.bonds = np.array([[0, 40], [40, 80]])
    write_trajectory(folder / "trajectory.gsd", frames)
    return folder


def test_movie_has_expected_frames_and_size(run, tmp_path):
    path = render_movie(run, tmp_path / "m.mp4", fps=10, resolution=0.2, progress=False)
    meta, frames = _read_movie(path)
    assert len(frames) == 7
    # 60 l0 at 0.2 l0 per pixel = 300 px, padded to a multiple of 16; the height is cropped
    # to 3 l0 above the highest element (about 29.6 l0 -> ~163 px), plus the legend band
    # (40 px at this width), padded to a multiple of 16
    assert meta["size"][0] == 304 and meta["size"][1] % 16 == 0
    with open_trajectory(run) as traj:
        ytop = max(fr.pos[:, 1].max() for fr in traj) + 3.0
    assert meta["size"][1] == -(-(int(round(ytop / 0.2)) + band_height(304)) // 16) * 16
    assert meta["fps"] == 10
    # the band is at the bottom: not the picture's background everywhere, and the same in
    # every frame except where the time stamp is (its left)
    band = [f[-band_height(304):] for f in frames]
    assert (np.abs(band[0].astype(int) - BACKGROUND).sum(-1) > 60).mean() > 0.01
    right = [b[:, 304 // 3 :].astype(int) for b in band]
    assert all(np.abs(r - right[0]).mean() < 2 for r in right)  # (the codec blurs a little)
    left = [b[:, : 304 // 4].astype(int) for b in band]
    assert (np.abs(left[0] - left[-1]).sum(-1) > 60).sum() > 20  # t = 300 t0 vs t = 600 t0
    # the finger grows: more tissue pixels in the last frame than in the first
    tissue = [np.mean(np.abs(f.astype(int) - BACKGROUND).sum(-1) > 30) for f in frames]
    assert tissue[-1] > tissue[0]
    # every 2nd frame, other colour modes
    for color in ("speed", "traction", "g"):
        p = render_movie(run, tmp_path / f"{color}.mp4", color=color, every=2, resolution=0.3,
                         progress=False)
        assert len(_read_movie(p)[1]) == 4


def test_time_stamp_and_cable_are_drawn(run):
    with open_trajectory(run) as traj:
        fr0, fr1 = traj[0], traj[1]
    assert fr0.bonds.shape[0] == 2 and fr1.bonds.shape[0] == 0
    a = movie_frame(fr0, resolution=0.2, stamp=None, cable=False)
    b = movie_frame(fr0, resolution=0.2, stamp=None, cable=True)
    assert (a != b).any()  # the cable changed pixels
    assert np.array_equal(movie_frame(fr1, resolution=0.2, cable=True),
                          movie_frame(fr1, resolution=0.2, cable=False))  # no bonds: nothing
    from epifinger.render.movie import TimeStamp

    c = movie_frame(fr0, resolution=0.2, stamp=TimeStamp(14), scale_bar=False)
    d = movie_frame(fr1, resolution=0.2, stamp=TimeStamp(14), scale_bar=False)
    assert (c[:30, :150] != a[:30, :150]).any()  # text in the top-left corner
    assert (c[:30, :150] != d[:30, :150]).any()  # a different time, a different stamp
    # with a band: the picture is unchanged above it, the stamp goes into the band's left
    band = legend_band(a.shape[1], "type")
    e = movie_frame(fr0, resolution=0.2, stamp=TimeStamp(14), band=band, scale_bar=False)
    hb = band.shape[0]
    H = e.shape[0]
    assert H % 16 == 0 and H >= hb + 150 and e.shape[1] == a.shape[1]
    assert np.array_equal(e[H - hb - 100 : H - hb], a[-100:])  # the picture's bottom rows
    q = a.shape[1] // 4
    assert (e[H - hb :, :q] != band[:, :q]).any()  # the time stamp
    assert np.array_equal(e[H - hb :, a.shape[1] // 3 :], band[:, a.shape[1] // 3 :])
    assert (e[:30, :150] == BACKGROUND).all() and not (c[:30, :150] == BACKGROUND).all()


def test_voronoi_rgb_colours_the_leader_red(run):
    with open_trajectory(run) as traj:
        fr = traj[0]
    v = voronoi(fr)
    img = voronoi_rgb(fr, v, "type")
    lead = fr.leader_cells[0]
    assert (img[v.labels == lead] == LEADER_RGB).all(-1).mean() > 0.5
    assert (img[v.labels < 0] == BACKGROUND).all()
    with pytest.raises(ValueError, match="colour mode"):
        voronoi_rgb(fr, v, "pink")


def test_figures_for_a_short_run(run, tmp_path):
    paths = make_figures(run, out=tmp_path / "fig", time=400.0)
    names = {p.stem for p in paths}
    expected = {"front", "voronoi_finger", "velocity_field", "speed_profile", "orientation",
                "traction_pattern", "traction_longitudinal", "traction_transverse", "divisions",
                "cell_shapes", "orientation_ablation"}
    assert names == {f"{n}_t400" for n in expected}  # the frame's time in every name
    for n in expected:
        for ext in ("png", "pdf", "csv"):
            f = tmp_path / "fig" / f"{n}_t400.{ext}"
            assert f.is_file() and f.stat().st_size > 0, f
    header = (tmp_path / "fig" / "traction_transverse_t400.csv").read_text().splitlines()[0]
    assert header.split(",") == ["finger", "s", "T_t", "count", "sem", "T_in"]
    rows = (tmp_path / "fig" / "speed_profile_t400.csv").read_text().splitlines()
    assert len(rows) == 11  # header + 10 bins for the one finger
    # the division panel at t = 400 counts the divisions up to t = 400 (2 per frame after the
    # first), not those of the whole run
    rows = (tmp_path / "fig" / "divisions_t400.csv").read_text().splitlines()
    assert len(rows) == 1 + 4


def test_division_histogram_covers_the_frames_up_to_the_panel(run):
    from epifinger.render.figures import division_histogram

    with open_trajectory(run) as traj:
        whole = division_histogram(traj)
        upto = division_histogram(traj, upto=2)
    assert whole["counts"].sum() == 12 and whole["t_range"] == (300.0, 600.0)
    assert upto["counts"].sum() == 4 and upto["t_range"] == (300.0, 400.0)
    assert upto["bin_size"] == 2.0 and upto["Lx"] == 60.0 and not upto["periodic_x"]


def test_plot_functions_take_ax_and_return_it(run):
    import matplotlib.pyplot as plt

    from epifinger.analysis.front import analyze_front
    from epifinger.analysis.profiles import (
        orientation,
        speed_profile,
        traction_pattern,
        velocity_field,
    )
    from epifinger.render.figures import division_histogram

    with open_trajectory(run) as traj:
        fr = traj[2]
        dh = division_histogram(traj)
    fa = analyze_front(fr)
    f = fa.fingers[0]
    calls = [
        lambda ax: plot_voronoi(fr, fa.vimg, ax=ax),
        lambda ax: plot_front(fa, ax=ax),
        lambda ax: plot_velocity_field(velocity_field(fr, 2.0, f.elements), ax=ax),
        lambda ax: plot_profile(speed_profile(fr, f, fa.vimg), ax=ax),
        lambda ax: plot_orientation(orientation(fr, f), ax=ax),
        lambda ax: plot_traction_pattern(traction_pattern(fr, f, fa.vimg), ax=ax),
        lambda ax: plot_division_map(dh, ax=ax),
    ]
    for call in calls:
        fig, ax = plt.subplots()
        assert call(ax) is ax
        plt.close(fig)
        new = call(None)
        assert new is not None and hasattr(new, "figure")
        plt.close(new.figure)


def test_write_demo_outputs_and_movie_cli(run, capsys):
    from epifinger.render.cli import main

    paths = write_demo_outputs(run)
    assert (run / "movie_type.mp4") in paths and all(p.exists() for p in paths)
    assert any(p.parent.name == "figures" for p in paths)
    assert main(["movie", str(run), "--color", "g", "--fps", "5", "--quiet",
                 "--size", "320"]) == 0
    assert capsys.readouterr().out.strip().endswith("movie_g.mp4")
    assert len(_read_movie(run / "movie_g.mp4")[1]) == 7
    assert main(["figures", str(run)]) == 0
    assert "figures" in capsys.readouterr().out


def test_default_size_and_the_band_legend_and_colour_bar():
    # 1080 px on the long side, but at least 8 px per l0
    assert movie_resolution(120.0, 60.0) == pytest.approx(120.0 / 1080)
    assert movie_resolution(20.0, 11.0) == pytest.approx(20.0 / 1080)
    assert movie_resolution(400.0, 100.0) == pytest.approx(1 / 8)
    assert movie_resolution(60.0, 30.0, size=240) == pytest.approx(1 / 8)

    def ink(img, rgb):
        return (np.abs(img.astype(int) - np.asarray(rgb)).sum(-1) < 30).sum()

    typ = legend_band(800, "type")
    assert typ.shape == (band_height(800), 800, 3)
    # the legend's patches: the leader's red and the boundary's blue are in the band
    assert ink(typ, LEADER_RGB) > 20 and ink(typ, (31, 119, 180)) > 20
    assert ink(legend_band(800, "type", cable=True), (20, 20, 20)) > ink(typ, (20, 20, 20))
    # the colour bar: viridis from dark purple (0) to yellow (vmax); tick labels follow vmax
    sp = legend_band(800, "speed", vmax=0.3)
    assert ink(sp, (68, 1, 84)) > 10 and ink(sp, (253, 231, 37)) > 10
    assert ink(sp, LEADER_RGB) == 0
    assert not np.array_equal(sp, legend_band(800, "speed", vmax=3.0))
    assert not np.array_equal(sp, legend_band(800, "traction", vmax=0.3))
    g = legend_band(800, "g")
    assert ink(g, (13, 8, 135)) > 10  # plasma's 0
    with pytest.raises(ValueError, match="colour mode"):
        legend_band(800, "pink")


def test_render_movie_refuses_bad_arguments(run, tmp_path):
    for kw, word in [(dict(path=tmp_path / "m.avi"), ".mp4"), (dict(every=0), "every"),
                     (dict(fps=0), "fps")]:
        with pytest.raises(ValueError, match=word):
            render_movie(run, **{"path": tmp_path / "m.mp4", **kw}, progress=False)


def test_the_movie_has_a_scale_bar_in_l0_and_micrometres(run):
    from epifinger.render.movie import (L0_MICROMETRES, TimeStamp, draw_scale_bar,
                                        scale_bar_length, scale_label)

    assert [scale_bar_length(w) for w in (3.0, 12.0, 60.0, 80.0, 400.0)] == \
        [1.0, 2.0, 10.0, 10.0, 50.0]
    assert scale_label(10.0) == f"10 l0 = {10 * L0_MICROMETRES:g} \u00b5m"
    assert scale_label(5.0, 11.0) == "5 l0 = 55 \u00b5m"
    img = np.full((200, 400, 3), 250, np.uint8)
    length = draw_scale_bar(img, 0.1, TimeStamp(12))  # a 40 l0 wide picture: a 5 l0 bar
    assert length == 5.0
    rows = np.flatnonzero((img[:, 391] < 100).all(axis=1))  # the bar's rows, 8 px in
    assert rows.size >= 2 and rows[0] >= 8
    dark = np.flatnonzero((img[rows[0]] < 100).all(axis=1))
    assert dark[-50:].tolist() == list(range(342, 392))  # 5 l0 at 0.1 l0 per pixel
    assert (img[8:40, 150:334] != 250).any()  # its label to its left
    with open_trajectory(run) as traj:
        fr = traj[0]
    with_bar = movie_frame(fr, resolution=0.2, stamp=TimeStamp(14))
    without = movie_frame(fr, resolution=0.2, stamp=TimeStamp(14), scale_bar=False)
    w = with_bar.shape[1]
    assert (with_bar[:40, w // 2:] != without[:40, w // 2:]).any()
    assert np.array_equal(with_bar[:, : w // 4], without[:, : w // 4])


def test_titles_print_the_value_used():
    from epifinger.render.figures import value_text

    assert value_text(0.9955) == "0.9955" and value_text(0.5) == "0.5"
    assert value_text(0.712345) == "0.7123" and value_text(1.0) == "1"
    import matplotlib.pyplot as plt

    from epifinger.analysis.profiles import Orientation

    edges = np.linspace(-180.0, 180.0, 13)
    o = Orientation(theta=np.zeros(3), edges=edges, counts=np.r_[np.zeros(6), 3, np.zeros(5)],
                    f30=0.9955, sideways=0.0, n=3)
    ax = plot_orientation(o)
    assert "f30 = 0.9955" in ax.get_title()
    plt.close(ax.figure)
