"""Videos and plots written by the command line: decodable, the right size and length."""

import json
import subprocess
import sys

import imageio.v2 as imageio
import pytest

from exo.tools import video


def exo(*args):
    return subprocess.run([sys.executable, "-m", "exo", *args], capture_output=True, text=True)


@pytest.mark.slow
def test_gait_run_writes_a_video_a_plot_metrics_and_a_trace(tmp_path):
    out = tmp_path / "gait"
    result = exo(
        "run", "hip-gait", "--set", "duration=2", "--video", "--plot", "--width", "320",
        "--height", "240", "--fps", "25", "--out", str(out),
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert json.loads((out / "metrics.json").read_text())["diverged"] is False
    assert (out / "trace.csv").read_text().startswith("t,theta,theta_ref")
    plot = imageio.imread(out / "plot.png")
    assert plot.ndim == 3 and plot.shape[0] > 200
    reader = imageio.get_reader(out / "video.mp4", format="FFMPEG")
    frames = [frame for frame in reader]
    assert reader.get_meta_data()["fps"] == pytest.approx(25)
    reader.close()
    assert len(frames) == 50  # 2 s at 25 frames per simulated second
    assert frames[0].shape == (240, 320, 3)
    assert frames[-1].std() > 5  # a picture, not a blank frame
    data = (out / "video.mp4").read_bytes()
    assert 0 < data.index(b"moov") < data.index(b"mdat")  # the index first: it streams


@pytest.mark.slow
def test_render_a_saved_run_larger_than_the_default_buffer(tmp_path):
    out = tmp_path / "bench"
    assert exo("run", "paper-bench", "--set", "duration=0.2", "--out", str(out)).returncode == 0
    path = tmp_path / "wide.mp4"
    result = exo(
        "render", str(out), "--out", str(path), "--width", "1400", "--height", "200", "--fps", "20"
    )
    assert result.returncode == 0, result.stderr
    assert video.count_frames(path) == 4
    assert imageio.get_reader(path, format="FFMPEG").get_meta_data()["size"] == (1400, 200)


def test_frame_times_follow_simulation_time():
    times = video.frame_times(2.0, 30)
    assert len(times) == 60 and times[0] == 0.0 and times[-1] == pytest.approx(59 / 30)


def test_odd_video_size_is_refused_in_one_line(tmp_path):
    result = exo("run", "paper-bench", "--video", "--width", "321", "--out", str(tmp_path / "x"))
    assert result.returncode == 2
    assert len(result.stderr.strip().splitlines()) == 1 and "--width" in result.stderr
    assert not (tmp_path / "x").exists()


@pytest.mark.slow
def test_treadmill_run_shows_both_legs_and_the_moving_belt(tmp_path):
    """Two frames a stride apart differ where the legs and the belt's stripes are, and the
    plot gains the ground-reaction panel."""
    out = tmp_path / "walk"
    result = exo(
        "run", "treadmill-walk", "--set", "duration=1.2", "--video", "--plot", "--width", "320",
        "--height", "240", "--fps", "10", "--out", str(out),
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    frames = [frame.astype(float) for frame in imageio.get_reader(out / "video.mp4")]
    assert len(frames) == 12
    belt_rows = slice(int(240 * 0.8), 240)  # the belt along the bottom of the side view
    assert abs(frames[2] - frames[7]).mean() > 1  # the legs moved
    assert abs(frames[2][belt_rows] - frames[3][belt_rows]).mean() > 0.5  # the stripes moved
    single = imageio.imread(tmp_path / "walk" / "plot.png")
    assert single.shape[0] > 1100  # five panels: hips, errors, pressures, currents, GRFs


@pytest.mark.parametrize("name", ["hip-gait", "treadmill-walk"])
def test_every_camera_keeps_the_whole_figure_in_frame_through_a_stride(name):
    """The centre and the top of every geom of the leg (and of the walker's torso) project
    inside a 4:3 frame, 5 % in from its edges, at each 0.1 s of a stride: the pinhole
    camera's closed form."""
    import mujoco
    import numpy as np

    from exo.sim import scenario, simulation

    loop = simulation.ClosedLoop(scenario.load(name, ["duration=1.3"]))
    m, d = loop.model, loop.data
    figure = [g for g in range(m.ngeom) if m.body_rootid[m.geom_bodyid[g]] != 0]
    worst = {}
    while loop.step < loop.steps:
        loop.advance(1000)
        mujoco.mj_forward(m, d)
        for camera in range(m.ncam):
            half_height = np.tan(np.radians(m.cam_fovy[camera]) / 2)
            tops = d.geom_xpos[figure] + np.outer(m.geom_rbound[figure], [0.0, 0.0, 1.0])
            points = np.concatenate([d.geom_xpos[figure], tops])
            frame = d.cam_xmat[camera].reshape(3, 3).T @ (points - d.cam_xpos[camera]).T
            depth = -frame[2]
            extent = np.maximum(
                np.abs(frame[0]) / (half_height * 4 / 3), np.abs(frame[1]) / half_height
            )
            worst[m.camera(camera).name] = max(
                worst.get(m.camera(camera).name, 0), np.max(extent / depth)
            )
    assert sorted(worst) == ["front_quarter", "side"]
    assert max(worst.values()) < 0.95, worst
