"""``exo identify`` against a rig simulated independently: the paper's load-pressure ODE,
integrated with scipy to 1e-10 (``scripts/rig_log.py``), with its own bulk modulus, piston
friction, valve gain and delay, logged at 1 kHz with noise; and its contracts (a run folder
is a valid log, bad logs exit 2 with one line, keys the log cannot separate are reported,
not made up)."""

import json

import project_scripts
import pytest

from exo.sim import scenario
from exo.tools import cli, identify

rig_log = project_scripts.load("rig_log")
TABLE_1 = {"bulk_modulus": 7.45e8, "viscous_friction": 850.0, "valve_gain": 1.26e-4}
RIG, NOISE = rig_log.RIG, rig_log.NOISE


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    return rig_log.rig_log(tmp_path_factory.mktemp("rig") / "log.csv")


def run(*argv):
    return cli.main(["identify", *map(str, argv)])


@pytest.mark.slow
def test_the_rigs_hydraulics_and_delay_are_recovered(rig, tmp_path, capsys):
    """Bulk modulus, friction and valve gain, each a third or a quarter off Table 1, within
    5 %; the delay within 2 ms; the residual at the log's noise; identified.toml runs."""
    out = tmp_path / "id"
    keys = [f"plant.hydraulics.{name}" for name in TABLE_1]
    code = run("paper-bench", "--data", rig, "--out", out, "--param", "sensor.delay=0:0.1",
               *[text for key in keys for text in ("--param", key)])  # fmt: skip
    assert code == 0, capsys.readouterr().err
    result = json.loads((out / "identification.json").read_text())
    found = {key.rsplit(".", 1)[1]: entry for key, entry in result["parameters"].items()}
    for name in TABLE_1:
        assert abs(RIG[name] / TABLE_1[name] - 1) >= 0.25  # the rig is not Table 1's
        value, (low, high) = found[name]["value"], found[name]["ci95"]
        print(f"{name}: {value:.6g} against {RIG[name]:.6g} ({value / RIG[name] - 1:+.2%})")
        assert value == pytest.approx(RIG[name], rel=0.05)
        assert low < value < high
    assert found["delay"]["value"] == pytest.approx(RIG["delay"], abs=2e-3)
    assert result["residual_rms"]["theta_measured"] < 1.5 * NOISE[0]
    assert result["residual_rms"]["pressure_measured"] < 1.5 * NOISE[1]
    identified = scenario.load(str(out / "identified.toml"))
    assert identified.plant.hydraulics.bulk_modulus == found["bulk_modulus"]["value"]
    assert identified.sensor.delay == found["delay"]["value"]
    assert identified.controller.observer.delays == [identified.sensor.delay] * 2  # derived again
    assert (out / "identification.png").stat().st_size > 0


@pytest.fixture(scope="module")
def two_chamber_rig(tmp_path_factory):
    return rig_log.two_chamber_rig_log(tmp_path_factory.mktemp("rig") / "log.csv")


@pytest.mark.slow
def test_a_two_chamber_rigs_hydraulics_seal_friction_and_delay_are_recovered(
    two_chamber_rig, tmp_path, capsys
):
    """From both chambers' transducers of the two-chamber ODE with Coulomb seal friction
    (scripts/rig_log.py): bulk modulus and valve gain within 5 %, the friction within 10 %
    from a frictionless scenario, the delay within 2 ms, each chamber's residual within
    twice its noise; identified.toml makes the controller believe the two-chamber servo
    and the identified values, and its closed loop runs."""
    out = tmp_path / "id"
    code = run("paper-bench", "--set", "plant.hydraulics.servo_model=two-chamber",
               "--data", two_chamber_rig, "--out", out, "--param", "sensor.delay=0:0.1",
               "--param", "plant.hydraulics.bulk_modulus", "--param", "plant.hydraulics.valve_gain",
               "--param", "plant.hydraulics.coulomb_friction=0:300")  # fmt: skip
    assert code == 0, capsys.readouterr().err
    result = json.loads((out / "identification.json").read_text())
    found = {key.rsplit(".", 1)[1]: entry["value"] for key, entry in result["parameters"].items()}
    truth = rig_log.TWO_CHAMBER_RIG
    print({name: f"{found[name]:.6g} against {truth[name]:.6g}" for name in truth})
    assert found["bulk_modulus"] == pytest.approx(truth["bulk_modulus"], rel=0.05)
    assert found["valve_gain"] == pytest.approx(truth["valve_gain"], rel=0.05)
    assert found["coulomb_friction"] == pytest.approx(truth["coulomb_friction"], rel=0.1)
    assert found["delay"] == pytest.approx(truth["delay"], abs=2e-3)
    for name in identify.CHAMBERS:
        assert result["residual_rms"][name] < 2 * NOISE[1]
    identified = scenario.load(str(out / "identified.toml"))
    believed = identified.controller.nominal.hydraulics
    assert believed.servo_model == "two-chamber"
    assert believed.coulomb_friction == identified.plant.hydraulics.coulomb_friction
    assert believed.bulk_modulus == found["bulk_modulus"]
    assert cli.main(["run", str(out / "identified.toml"), "--set", "duration=0.5",
                     "--out", str(tmp_path / "run")]) == 0  # fmt: skip


@pytest.mark.slow
def test_a_chamber_log_needs_a_two_chamber_plant_and_both_chambers(
    two_chamber_rig, tmp_path, capsys
):
    out = tmp_path / "id"
    assert run("paper-bench", "--data", two_chamber_rig, "--out", out, "--param",
               "sensor.delay") == 2  # fmt: skip
    error = capsys.readouterr().err.strip()
    assert error.count("\n") == 0 and "plant has no chambers" in error, error
    one = "\n".join(
        ",".join(row.split(",")[:5]) for row in two_chamber_rig.read_text().splitlines()
    )
    assert run("paper-bench", "--set", "plant.hydraulics.servo_model=two-chamber", "--data",
               _bad(tmp_path, one), "--out", out, "--param", "sensor.delay") == 2  # fmt: skip
    assert "pressure_measured_1 without pressure_measured_2" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.slow
def test_keys_the_log_cannot_separate_get_no_value(rig, tmp_path, capsys):
    """The flow gain is Cd*w*Kv/sqrt(rho): the discharge coefficient and the valve gain
    trade off exactly, so neither is identified and identified.toml keeps the scenario's."""
    out = tmp_path / "id"
    code = run("paper-bench", "--data", rig, "--out", out, "--param", "sensor.delay=0:0.1",
               "--param", "plant.hydraulics.discharge_coefficient=0.4:1",
               "--param", "plant.hydraulics.valve_gain")  # fmt: skip
    assert code == 0
    warned = capsys.readouterr().err
    result = json.loads((out / "identification.json").read_text())["parameters"]
    for key in ("plant.hydraulics.discharge_coefficient", "plant.hydraulics.valve_gain"):
        assert result[key] == {"value": None, "ci95": [None, None], "identifiable": False}
        assert f"{key}: the log cannot identify it" in warned
    kept = scenario.load(str(out / "identified.toml")).plant.hydraulics
    assert (kept.valve_gain, kept.discharge_coefficient) == (1.26e-4, 0.8)


@pytest.mark.slow
def test_a_run_folders_trace_is_a_log_of_its_own_plant(tmp_path, capsys):
    """exo run writes pressure_measured; identifying the bench's delay and bulk modulus
    from its own trace (logged at the step rate) gives them back."""
    settings = ["duration=1.5", "log_rate=10000", "sensor.delay=0.05"]
    assignments = [text for setting in settings for text in ("--set", setting)]
    assert cli.main(["run", "paper-bench", *assignments, "--out", str(tmp_path / "run")]) == 0
    log = identify.read_log(tmp_path / "run" / "trace.csv")
    assert log.pressure is not None and log.t.size == 15000
    code = run("paper-bench", "--data", tmp_path / "run" / "trace.csv", "--out", tmp_path / "id",
               "--param", "sensor.delay=0.02:0.08",
               "--param", "plant.hydraulics.bulk_modulus=5e8:1e9")  # fmt: skip
    assert code == 0, capsys.readouterr().err
    found = json.loads((tmp_path / "id" / "identification.json").read_text())["parameters"]
    assert found["sensor.delay"]["value"] == pytest.approx(0.05, abs=2e-4)
    assert found["plant.hydraulics.bulk_modulus"]["value"] == pytest.approx(7.45e8, rel=0.01)


def _bad(tmp_path, text):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    return path


GOOD = "t,valve_current,theta_measured\n" + "".join(f"{k / 1000},0.1,0\n" for k in range(60))


@pytest.mark.parametrize(
    ("text", "param", "message"),
    [
        ("t,valve_current\n" + "0,1\n" * 60, "sensor.delay", "lacks the column(s) theta_measured"),
        (GOOD.replace("0.005,", "0.001,"), "sensor.delay", "t does not increase at data line"),
        (GOOD.replace("0.01,0.1,0", "0.01,nan,0"), "sensor.delay", "valve_current on data line"),
        ("t,valve_current,theta_measured\n0,0,0\n0.001,0,0\n", "sensor.delay", "2 samples"),
        (GOOD, "controller.smc.lambda1", "not identifiable"),
        (GOOD, "plant.hydraulics.no_such_key", "no such scenario key"),
        (GOOD, "plant.inertia=2:1", "LOW < HIGH"),
    ],
)
def test_a_bad_log_or_key_exits_2_with_one_line(tmp_path, capsys, text, param, message):
    out = tmp_path / "id"
    assert run("paper-bench", "--data", _bad(tmp_path, text), "--out", out, "--param", param) == 2
    error = capsys.readouterr().err.strip()
    assert error.count("\n") == 0 and message in error, error
    assert not out.exists()


def test_a_bad_logs_line_is_the_files_own_line_comments_counted(tmp_path, capsys):
    """GOOD's row t = 0.005 is its line 7; two comment lines above make it line 9."""
    text = "# rig A\n# logged at 1 kHz\n" + GOOD.replace("0.005,", "0.001,")
    out = tmp_path / "id"
    assert run("paper-bench", "--data", _bad(tmp_path, text), "--out", out, "--param",
               "sensor.delay") == 2  # fmt: skip
    assert "t does not increase at data line 9" in capsys.readouterr().err
    lines = GOOD.splitlines(keepends=True)
    text = "".join([*lines[:4], "# a note\n", *lines[4:]]).replace("0.01,0.1,0", "0.01,x,0")
    assert run("paper-bench", "--data", _bad(tmp_path, text), "--out", out, "--param",
               "sensor.delay") == 2  # fmt: skip
    assert "valve_current on data line 13 is not a number" in capsys.readouterr().err
