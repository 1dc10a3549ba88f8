"""The command line: a run folder with the promised files, and one-line errors."""

import csv
import json
import subprocess
import sys

import pytest

REQUIRED_COLUMNS = {
    "t",
    "theta",
    "theta_ref",
    "theta_measured",
    "pressure_measured",
    "theta_hat",
    "omega",
    "pressure",
    "valve_current",
}
REQUIRED_METRICS = {
    "rms_error_rad", "max_error_rad", "max_abs_pressure_pa", "max_abs_valve_current", "diverged",
    "steps_per_second",
}  # fmt: skip


def exo(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "exo", *args], capture_output=True, text=True, cwd=cwd
    )


@pytest.mark.slow
def test_run_writes_metrics_and_a_trace_at_one_kilohertz(tmp_path):
    out = tmp_path / "run"
    result = exo(
        "run",
        "paper-bench",
        "--set",
        "duration=1.5",
        "--set",
        "sensor.delay=1.0",
        "--out",
        str(out),
    )
    assert result.returncode == 0, result.stderr
    scores = json.loads((out / "metrics.json").read_text())
    assert REQUIRED_METRICS <= scores.keys()
    assert scores["diverged"] is False
    with open(out / "trace.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert REQUIRED_COLUMNS <= rows[0].keys()
    times = [float(row["t"]) for row in rows]
    assert times[1] - times[0] <= 1e-3 + 1e-12
    assert times[-1] == pytest.approx(1.5, abs=2e-3)
    # the resolved scenario reruns unchanged
    again = tmp_path / "again"
    rerun = exo("run", str(out / "scenario.toml"), "--out", str(again))
    assert rerun.returncode == 0, rerun.stderr
    assert (again / "trace.csv").read_text() == (out / "trace.csv").read_text()


@pytest.mark.parametrize(
    ("arguments", "named"),
    [
        (["--set", "sensor.delay=-0.5"], "sensor.delay"),
        (["--set", "sensor.dleay=0.5"], "sensor.dleay"),
        (["--set", "duration=abc"], "duration"),
        (["--set", "controller.kind=lqr"], "controller.kind"),
        (["--set", "reference.amplitude=[1, 2]"], "reference.amplitude"),
        (["--set", "plant.hydraulics.area_1=0"], "plant.hydraulics.area_1"),
        (
            ["--set", "controller.nominal.hydraulics.density=-1"],
            "controller.nominal.hydraulics.density",
        ),
    ],
)
def test_bad_input_exits_2_with_one_line_naming_the_key(tmp_path, arguments, named):
    out = tmp_path / "out"
    result = exo("run", "paper-bench", *arguments, "--out", str(out))
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and named in lines[0], result.stderr
    assert not out.exists()


def test_unknown_scenario_exits_2(tmp_path):
    result = exo("run", "no-such-scenario", "--out", str(tmp_path / "x"))
    assert result.returncode == 2
    assert len(result.stderr.strip().splitlines()) == 1
    assert "no-such-scenario" in result.stderr


def test_show_prints_a_resolved_scenario_that_loads_again(tmp_path):
    result = exo("show", "paper-bench", "--set", "sensor.delay=0.8")
    assert result.returncode == 0, result.stderr
    path = tmp_path / "resolved.toml"
    path.write_text(result.stdout)
    from exo.sim import scenario

    resolved = scenario.load(str(path))
    assert resolved.sensor.delay == 0.8
    assert resolved.controller.observer.delays == [0.8, 0.8]
    assert resolved.controller.observer.gain[0] == pytest.approx(0.37 / 0.8)


@pytest.mark.slow
def test_existing_output_folder_is_not_overwritten_without_force(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    result = exo("run", "paper-bench", "--set", "duration=0.2", "--out", str(out))
    assert result.returncode == 2
    assert len(result.stderr.strip().splitlines()) == 1 and "--force" in result.stderr
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]
    assert (
        exo("run", "paper-bench", "--set", "duration=0.2", "--out", str(out), "--force").returncode
        == 0
    )
    assert (out / "metrics.json").is_file()


@pytest.mark.slow
def test_sweep_with_an_unknown_key_exits_2_in_one_line(tmp_path):
    result = exo(
        "sweep", "paper-bench", "--grid", "sensor.dleay=0.1,0.2", "--out", str(tmp_path / "s")
    )
    assert result.returncode == 2
    assert len(result.stderr.strip().splitlines()) == 1 and "sensor.dleay" in result.stderr
    assert not (tmp_path / "s").exists()


@pytest.mark.slow
def test_help_lists_options_with_units():
    for command in ([], ["run"], ["sweep"], ["render"], ["show"], ["scenarios"]):
        result = exo(*command, "--help")
        assert result.returncode == 0
    run_help = exo("run", "--help").stdout
    assert "--video" in run_help and "pixels" in run_help and "SI units" in run_help
    listing = exo("scenarios").stdout
    assert "hip-gait" in listing and "paper-bench" in listing


@pytest.mark.slow
def test_a_diverging_run_stops_says_so_and_keeps_its_trace(tmp_path):
    out = tmp_path / "unstable"
    # the valve held fully open spins the free rotor past the divergence angle
    result = exo(
        "run", "paper-bench", "--set", "controller.kind=open-loop",
        "--set", "controller.current.kind=constant", "--set", "controller.current.offset=10.0",
        "--out", str(out),
    )  # fmt: skip
    assert result.returncode == 3
    assert "diverged at t =" in result.stdout
    scores = json.loads((out / "metrics.json").read_text())
    assert scores["diverged"] is True and scores["simulated_time_s"] < 5.0
    with open(out / "trace.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert float(rows[-1]["t"]) == pytest.approx(scores["simulated_time_s"], abs=2e-3)
    assert (out / "scenario.toml").is_file()


def test_python_m_exo_prints_the_version():
    import importlib.metadata

    result = exo("--version")
    assert result.returncode == 0
    assert result.stdout.strip() == f"exo {importlib.metadata.version('hydraulic-exo')}"


def test_the_trace_carries_its_units_in_a_csvw_sidecar(tmp_path):
    out = tmp_path / "run"
    result = exo("run", "hip-gait", "--set", "duration=0.1", "--out", str(out))
    assert result.returncode == 0, result.stderr
    with open(out / "trace.csv") as handle:
        header = handle.readline().strip().split(",")
    metadata = json.loads((out / "trace.csv-metadata.json").read_text())
    columns = metadata["tableSchema"]["columns"]
    assert [c["name"] for c in columns] == header
    units = {c["name"]: c["unit"] for c in columns}
    assert units["t"] == "s" and units["theta"] == "rad" and units["pressure"] == "Pa"
    assert units["valve_current"] == "V" and units["hip_torque"] == "N m"
