"""What the command line says on a terminal and where it writes by default: progress while
it works, a default run folder, the video settings a run keeps, the OpenGL fallbacks."""

import fcntl
import json
import os
import pty
import struct
import subprocess
import sys
import termios

import imageio.v2 as imageio
import pytest

import exo as package


def exo(*args, cwd=None, env=None):
    return subprocess.run(
        [sys.executable, "-m", "exo", *args], capture_output=True, text=True, cwd=cwd,
        env=env,
    )  # fmt: skip


def on_a_terminal(*args, cwd):
    """Run ``exo`` with stderr on a pseudo-terminal of 120 columns; returns (code, stderr)."""
    main, terminal = pty.openpty()
    fcntl.ioctl(terminal, termios.TIOCSWINSZ, struct.pack("HHHH", 40, 120, 0, 0))
    process = subprocess.Popen(
        [sys.executable, "-m", "exo", *args], cwd=cwd, stdout=subprocess.DEVNULL,
        stderr=terminal, stdin=subprocess.DEVNULL,
    )  # fmt: skip
    os.close(terminal)
    said = b""
    while True:
        try:
            chunk = os.read(main, 4096)
        except OSError:  # the terminal closed with the process
            break
        if not chunk:
            break
        said += chunk
    os.close(main)
    return process.wait(), said.decode(errors="replace")


@pytest.mark.slow
def test_a_run_on_a_terminal_says_how_far_it_is_and_a_pipe_gets_no_progress(tmp_path):
    code, said = on_a_terminal(
        "run", "hip-gait", "--set", "duration=0.6", "--out", "on_terminal", cwd=tmp_path
    )
    assert code == 0
    assert "simulating" in said and "0.60 s simulated" in said
    piped = exo("run", "hip-gait", "--set", "duration=0.6", "--out", "piped", cwd=tmp_path)
    assert piped.returncode == 0 and "simulat" not in piped.stderr


@pytest.mark.slow
def test_a_run_without_out_writes_a_new_folder_under_runs_and_names_every_file(tmp_path):
    result = exo("run", "hip-gait", "--set", "duration=0.3", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    (folder,) = (tmp_path / "runs").iterdir()
    assert folder.name.startswith("hip-gait-")
    written = result.stdout.splitlines()[-1]
    assert f"runs/{folder.name}/" in written
    for name in ("metrics.json", "trace.csv", "trace.csv-metadata.json", "scenario.toml",
                 "run.json"):  # fmt: skip
        assert name in written and (folder / name).is_file()
    # nothing is scored before metrics.start, and the report says why
    assert "nothing scored" in result.stdout and "metrics.start = 1.175 s" in result.stdout


@pytest.mark.slow
def test_render_follows_the_runs_size_and_frame_rate(tmp_path):
    run = tmp_path / "run"
    result = exo(
        "run", "hip-gait", "--set", "duration=0.5", "--out", str(run), "--video",
        "--width", "96", "--height", "64", "--fps", "12",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert json.loads((run / "run.json").read_text())["video"]["fps"] == 12
    again = exo("render", str(run), "--out", str(tmp_path / "again.mp4"))
    assert again.returncode == 0, again.stderr
    assert "96x64 at 12 fps" in again.stdout
    reader = imageio.get_reader(tmp_path / "again.mp4", format="FFMPEG")
    try:
        assert reader.get_meta_data()["size"] == (96, 64)
        assert reader.count_frames() == 6  # 0.5 s at 12 fps
    finally:
        reader.close()


@pytest.mark.slow
def test_rendering_without_a_display_falls_back_and_a_bad_backend_is_one_warning(tmp_path):
    run = tmp_path / "run"
    assert exo("run", "hip-gait", "--set", "duration=0.2", "--out", str(run)).returncode == 0
    no_display = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    glx = exo("render", str(run), "--out", str(tmp_path / "glx.mp4"),
              env={**no_display, "MUJOCO_GL": "glx"})  # fmt: skip
    assert glx.returncode == 0, glx.stderr
    assert "Traceback" not in glx.stderr and "GLFW" not in glx.stderr
    bogus = exo("render", str(run), "--out", str(tmp_path / "bogus.mp4"),
                env={**os.environ, "MUJOCO_GL": "bogus"})  # fmt: skip
    assert bogus.returncode == 0, bogus.stderr
    assert bogus.stderr.strip().splitlines() == [
        "exo: warning: MUJOCO_GL=bogus is not one of egl, osmesa, glx, glfw or disable; "
        f"using {package.offscreen_backend()}"
    ]


def test_the_scenario_list_lines_up_its_descriptions():
    lines = exo("scenarios").stdout.splitlines()
    starts = {len(line) - len(line.split("  ", 1)[1].lstrip()) for line in lines}
    assert len(lines) >= 7 and len(starts) == 1
