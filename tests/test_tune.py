"""Gain tuning: on a Dask LocalCluster and the local pool alike, resumable, and strict
about its search space."""

import csv
import os
import signal
import subprocess
import sys
import time

import pytest

from exo.sim import scenario

SMALL = [
    "--set", "duration=1.6",
    "--condition", "sensor.delay=0.2,0.8",
    "--holdout", "sensor.delay=0.5",
    "--param", "controller.smc.lambda1=400:6400:log",
    "--param", "controller.smc.reaching_gain=20:600:log",
    "--param", "controller.observer.gain_delay_product=0.1:1.2",
]  # fmt: skip


def exo(*args):
    return subprocess.run([sys.executable, "-m", "exo", *args], capture_output=True, text=True)


def trials(path):
    with open(path) as handle:
        return list(csv.DictReader(handle))


@pytest.fixture(scope="module")
def cluster():
    from distributed import LocalCluster

    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as local:
        yield local


@pytest.mark.slow
def test_tuning_on_dask_matches_the_local_pool_and_writes_a_runnable_scenario(tmp_path, cluster):
    on_dask = tmp_path / "dask"
    result = exo(
        "tune",
        "hip-gait",
        "--trials",
        "4",
        "--seed",
        "3",
        "--dask",
        cluster.scheduler_address,
        *SMALL,
        "--out",
        str(on_dask),
    )
    assert result.returncode == 0, result.stderr
    local = tmp_path / "local"
    result = exo(
        "tune",
        "hip-gait",
        "--trials",
        "4",
        "--seed",
        "3",
        "--workers",
        "2",
        *SMALL,
        "--out",
        str(local),
    )
    assert result.returncode == 0, result.stderr
    dask_trials, local_trials = trials(on_dask / "trials.csv"), trials(local / "trials.csv")
    assert len(dask_trials) == 4
    assert dask_trials == local_trials  # the same seed, the same study
    assert dask_trials[0]["controller.smc.lambda1"] == "1600.0"  # the defaults go first
    rerun = exo("run", str(on_dask / "best.toml"), "--out", str(tmp_path / "best"))
    assert rerun.returncode == 0, rerun.stderr
    best = scenario.load(str(on_dask / "best.toml"))
    values = [float(t["value"]) for t in dask_trials]
    chosen = dask_trials[values.index(min(values))]
    assert best.controller.smc.lambda1 == pytest.approx(float(chosen["controller.smc.lambda1"]))
    for name in ("history.png", "comparison.png", "summary.json"):
        assert (on_dask / name).is_file()


@pytest.mark.slow
def test_an_interrupted_study_resumes_without_repeating_finished_trials(tmp_path):
    out = tmp_path / "study"
    command = [
        sys.executable,
        "-m",
        "exo",
        "tune",
        "hip-gait",
        "--trials",
        "60",
        "--workers",
        "1",
        *SMALL,
        "--out",
        str(out),
    ]
    process = subprocess.Popen(command, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline:
        table = out / "trials.csv"
        if table.is_file() and sum(r["state"] == "COMPLETE" for r in trials(table)) >= 2:
            break
        time.sleep(0.05)
    os.kill(process.pid, signal.SIGINT)
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 130, stderr
    finished = [r for r in trials(out / "trials.csv") if r["state"] == "COMPLETE"]
    assert 2 <= len(finished) < 60

    total = len(finished) + 2
    result = exo(
        "tune",
        "hip-gait",
        "--trials",
        str(total),
        "--workers",
        "1",
        *SMALL,
        "--resume",
        "--out",
        str(out),
    )
    assert result.returncode == 0, result.stderr
    resumed = [r for r in trials(out / "trials.csv") if r["state"] == "COMPLETE"]
    assert len(resumed) == total
    assert resumed[: len(finished)] == finished  # kept, not run again


@pytest.mark.parametrize(
    ("param", "named"),
    [
        ("controller.smc.lambda1=5000:400", "controller.smc.lambda1"),
        ("controller.smc.lambdaX=1:2", "controller.smc.lambdaX"),
        ("controller.smc.lambda2=0:100:log", "controller.smc.lambda2"),
        ("controller.smc.lambda2=abc", "controller.smc.lambda2"),
    ],
)
@pytest.mark.slow
def test_an_invalid_search_space_exits_2_in_one_line(tmp_path, param, named):
    result = exo(
        "tune", "hip-gait", "--trials", "2", "--param", param, "--out", str(tmp_path / "t")
    )
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and named in lines[0], result.stderr
    assert not (tmp_path / "t").exists()


@pytest.mark.slow
def test_a_trial_whose_dask_task_fails_is_marked_fail_and_the_study_goes_on(tmp_path):
    """A worker killed under its task (and no retries allowed) fails the trial: FAIL in the
    study, said on stderr, and not given to the sampler as a score."""
    import dask
    from distributed import LocalCluster

    out = tmp_path / "study"
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}), LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
        dashboard_address=None,
    ) as cluster:  # fmt: skip
        command = [
            sys.executable, "-m", "exo", "tune", "hip-gait", "--trials", "2", "--dask",
            cluster.scheduler_address, *SMALL, "--set", "duration=12", "--out", str(out),
        ]  # fmt: skip
        process = subprocess.Popen(command, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 180
        while time.monotonic() < deadline:
            tasks = list(cluster.scheduler.tasks.values())
            if any(task.state == "processing" for task in tasks):
                break
            time.sleep(0.05)
        time.sleep(0.5)  # the task is under way on the worker
        os.kill(next(iter(cluster.workers.values())).pid, signal.SIGKILL)
        _, stderr = process.communicate(timeout=300)
    assert process.returncode == 0, stderr
    assert "trial 0 failed" in stderr and "marked FAIL" in stderr
    table = trials(out / "trials.csv")
    assert [row["state"] for row in table] == ["FAIL", "COMPLETE", "COMPLETE"]
    assert table[0]["value"] == ""
