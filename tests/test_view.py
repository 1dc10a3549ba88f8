"""``exo view``: the closed loop live in MuJoCo's viewer, under a virtual display (Xvfb)."""

import os
import shutil
import subprocess
import sys

import pytest


def exo(*args, env=None, wrapper=()):
    return subprocess.run(
        [*wrapper, sys.executable, "-m", "exo", *args], capture_output=True, text=True,
        env=env, timeout=600,
    )  # fmt: skip


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("xvfb-run") is None, reason="no xvfb-run (apt-get install xvfb)")
def test_view_runs_the_closed_loop_in_the_viewer_to_the_end():
    result = exo(
        "view", "hip-gait", "--set", "duration=0.4", "--speed", "4", "--exit-at-end",
        wrapper=("xvfb-run", "-a", "-s", "-screen 0 1024x768x24"),
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "hip-gait: completed at t = 0.40 s"


def test_view_without_a_display_says_how_to_get_one():
    environment = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    result = exo("view", "hip-gait", env=environment)
    assert result.returncode == 2
    (line,) = result.stderr.strip().splitlines()
    assert "needs a display" in line and "xvfb-run -a exo view" in line
