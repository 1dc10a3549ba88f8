"""Sweeps: one table row per run, failures recorded, finished runs kept on interrupt."""

import csv
import os
import signal
import subprocess
import sys
import time

import pytest

from exo.tools import sweep


def exo(*args):
    return subprocess.run([sys.executable, "-m", "exo", *args], capture_output=True, text=True)


def rows(path):
    with open(path) as handle:
        return list(csv.DictReader(handle))


@pytest.mark.slow
def test_sweep_over_three_delays_writes_three_rows(tmp_path):
    out = tmp_path / "sweep"
    result = exo(
        "sweep", "hip-gait", "--set", "duration=2.2", "--grid", "sensor.delay=0.2,0.5,1.0",
        "--plot", "--out", str(out),
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    table = rows(out / "results.csv")
    assert [row["sensor.delay"] for row in table] == ["0.2", "0.5", "1.0"]
    assert all(row["status"] == "ok" and float(row["rms_error_deg"]) < 1.0 for row in table)
    assert (out / "runs" / "002" / "metrics.json").is_file()
    assert (out / "error_vs_sensor_delay.png").is_file()
    assert (out / "trajectories.png").is_file()


@pytest.mark.slow
def test_a_failing_run_is_recorded_and_the_others_finish(tmp_path):
    out = tmp_path / "sweep"
    result = exo(
        "sweep",
        "paper-bench",
        "--set",
        "duration=1.2",
        "--grid",
        "sensor.delay=0.2,0.0005,0.5",
        "--grid",
        "timestep=0.001",  # each value runs alone; 0.0005 s is shorter than this step
        "--out",
        str(out),
    )
    assert result.returncode == 0, result.stderr
    table = rows(out / "results.csv")
    assert [row["status"] for row in table] == ["ok", "failed", "ok"]
    assert "sensor.delay" in table[1]["message"]
    assert float(table[2]["rms_error_rad"]) < 1e-3


def test_uncompensated_smc_is_recorded_diverged_or_poor(tmp_path):
    results = sweep.run(
        "paper-bench", ["controller.kind=observer-smc,smc"], ["duration=1.5", "sensor.delay=0.5"],
        tmp_path / "s", progress=False,
    )  # fmt: skip
    assert [r.status for r in results][0] == "ok"
    assert results[1].status == "diverged" or results[1].metrics["rms_error_rad"] > 0.05


@pytest.mark.slow
def test_interrupting_a_sweep_keeps_every_finished_run(tmp_path):
    out = tmp_path / "sweep"
    command = [
        sys.executable, "-m", "exo", "sweep", "paper-bench", "--set", "duration=1.5",
        "--grid", "sensor.delay=0.1,0.2,0.3,0.4,0.5,0.6,0.7,0.8", "--backend", "python",
        "--workers", "1", "--out", str(out),
    ]  # fmt: skip
    process = subprocess.Popen(command, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if (out / "results.csv").is_file() and len(rows(out / "results.csv")) >= 1:
            break
        time.sleep(0.05)
    os.kill(process.pid, signal.SIGINT)
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 130, stderr
    kept = rows(out / "results.csv")
    assert 1 <= len(kept) < 8
    for row in kept:
        assert row["status"] == "ok"
        assert (out / "runs" / row["run"] / "metrics.json").is_file()


def test_the_progress_bar_draws_on_a_terminal_and_prints_nothing_elsewhere(tmp_path, monkeypatch):
    import fcntl
    import pty
    import struct
    import termios

    from exo.tools import progress

    def count_to_three(stderr):
        monkeypatch.setattr(sys, "stderr", stderr)
        bar = progress.bar(3, 1, unit="run")
        bar.update(2)
        bar.close()

    with open(tmp_path / "stderr.txt", "w") as handle:
        count_to_three(handle)
    assert (tmp_path / "stderr.txt").read_text() == ""
    leader, follower = pty.openpty()
    fcntl.ioctl(follower, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 80, 0, 0))  # 80 columns
    with os.fdopen(follower, "w") as terminal:
        count_to_three(terminal)
    drawn = b""
    while True:
        try:
            chunk = os.read(leader, 65536)
        except OSError:  # the terminal closed and read to its end
            break
        if not chunk:
            break
        drawn += chunk
    os.close(leader)
    assert "3/3" in drawn.decode()
