"""The rollout metrics: the hydraulic energy against closed forms and the trace's own motion,
the servo's efficiency against energy conservation, and the peaks over the scored window.

The supply delivers Ps*Q with Q the filling chamber's displacement times the hip speed
(Omega1*R while chamber 1 fills, omega > 0; Omega2*R while chamber 2 does), the piston's
leakage Ct*|P_L| and the valve's null leakage (``docs/physics.md`` §1). Over a sinusoid
theta = a*sin(W*t) of period T the kinematic part sweeps both chambers once each, so the
supplied volume is 2*a*R*(Omega1 + Omega2) + Ct*p0*2*T/pi (for P_L = p0*sin) + Q_null*T.
"""

import math
import subprocess
import sys

import numpy as np
import pytest

from exo.physics.hydraulics import RATING_PRESSURE, HydraulicParameters
from exo.sim import metrics, scenario, simulation

SHORT = ["duration=3.0", "metrics.start=1.0"]


@pytest.fixture(scope="module")
def bench():
    the_scenario = scenario.load("paper-bench", SHORT)
    rollout = simulation.simulate(the_scenario)
    return the_scenario, rollout, metrics.compute(rollout, the_scenario)


def test_the_supply_flow_of_a_sinusoid_is_the_swept_volume_of_both_chambers():
    h = HydraulicParameters(supply_pressure=16e6)
    a, period, p0 = 0.4, 1.1, 3e6  # rad, s, Pa
    t = np.linspace(0.0, period, 200_001)
    w = 2 * math.pi / period
    flow = h.supply_flow(a * w * np.cos(w * t), p0 * np.sin(w * t))
    swept = 2 * a * h.radius * (h.area_1 + h.area_2)
    null = h.null_leakage * math.sqrt(16e6 / RATING_PRESSURE) * period
    expected = swept + h.leakage * p0 * 2 * period / math.pi + null
    assert np.trapezoid(flow, t) == pytest.approx(expected, rel=1e-7)
    # the areas differ (eta = 2.04): the larger one fills on the way back
    assert h.area_2 / h.area_1 == pytest.approx(2.042, abs=1e-3)


def test_the_hydraulic_energy_is_the_supply_pressure_times_the_volume_the_trace_sweeps(bench):
    """By hand from the trace: the angle's rises fill chamber 1, its falls chamber 2."""
    the_scenario, rollout, result = bench
    h = the_scenario.plant.hydraulics
    t = rollout.column("t")
    scored = t >= the_scenario.metrics.start
    theta = rollout.column("theta")[scored]
    steps = np.diff(theta)
    swept = h.radius * (h.area_1 * steps[steps > 0].sum() - h.area_2 * steps[steps < 0].sum())
    leak = h.leakage * np.trapezoid(np.abs(rollout.column("pressure")[scored]), t[scored])
    null = h.null_leakage_flow * (t[scored][-1] - t[scored][0])
    assert swept > 4 * 0.3 * h.radius * h.area_1  # two periods of a 0.35 rad sine: it moved
    expected = h.supply_pressure * (swept + leak + null)
    assert result["hydraulic_energy_j"] == pytest.approx(expected, rel=2e-3)


def test_the_servo_delivers_less_than_it_draws(bench):
    """Energy conservation: the positive work of the servo's torque at the hip (by hand
    from the trace) is a fraction of the supply's energy."""
    the_scenario, rollout, result = bench
    t = rollout.column("t")
    scored = t >= the_scenario.metrics.start
    power = rollout.column("hip_torque") * rollout.column("omega")
    work = np.sum(np.maximum(power[scored], 0.0)[1:] * np.diff(t[scored]))  # right Riemann sum
    assert result["hip_positive_work_j"] == pytest.approx(work, rel=1e-2)
    assert 0.0 < result["servo_efficiency"] < 1.0
    assert result["servo_efficiency"] == pytest.approx(
        result["hip_positive_work_j"] / result["hydraulic_energy_j"]
    )


def test_the_null_leakage_adds_its_flow_at_the_supply_and_moves_nothing(bench):
    the_scenario, rollout, result = bench
    tight = scenario.load("paper-bench", [*SHORT, "plant.hydraulics.null_leakage=0"])
    sealed = simulation.simulate(tight)
    np.testing.assert_array_equal(sealed.trace, rollout.trace)
    t = rollout.column("t")
    scored_time = t[-1] - t[t >= the_scenario.metrics.start][0]
    h = the_scenario.plant.hydraulics
    flow = h.null_leakage * math.sqrt(h.supply_pressure / RATING_PRESSURE)  # m^3/s
    added = result["hydraulic_energy_j"] - metrics.compute(sealed, tight)["hydraulic_energy_j"]
    assert added == pytest.approx(h.supply_pressure * flow * scored_time, rel=1e-9)


def test_the_peaks_are_taken_over_the_scored_window():
    """A step at 0.2 s drives the servo hard; scored from 1.5 s on, the peaks are the
    settled servo's, as every other metric is."""
    the_scenario = scenario.load("paper-bench", [
        "duration=2.5", "metrics.start=1.5", "reference.kind=step", "reference.amplitude=0.3",
        "reference.start=0.2", "sensor.delay=0.0",
    ])  # fmt: skip
    rollout = simulation.simulate(the_scenario)
    result = metrics.compute(rollout, the_scenario)
    scored = rollout.column("t") >= 1.5
    for key, column in (("max_abs_pressure_pa", "pressure"), ("max_abs_hip_torque_nm",
                        "hip_torque"), ("max_abs_valve_current", "valve_current")):  # fmt: skip
        values = np.abs(rollout.column(column))
        assert result[key] == values[scored].max(), key
        assert values.max() > 2 * result[key], key  # the step's transient is left out


@pytest.mark.parametrize(("value", "words"), [
    ("-1e-6", "greater than or equal to 0"), ("0.01", "less than or equal to 0.001"),
])  # fmt: skip
def test_a_null_leakage_out_of_range_exits_2_with_one_line(tmp_path, value, words):
    result = subprocess.run(
        [sys.executable, "-m", "exo", "run", "paper-bench", "--set",
         f"plant.hydraulics.null_leakage={value}", "--out", str(tmp_path / "run")],
        capture_output=True, text=True,
    )  # fmt: skip
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "'plant.hydraulics.null_leakage'" in lines[0]
    assert words in lines[0] and "m^3/s" in lines[0] and "Traceback" not in result.stderr


def test_each_whole_stride_of_a_joint_s_own_strides_gives_its_rms_error():
    """An error of k mrad through stride k (strides of 1 s beginning 0.5 s after each whole
    second: a walker's right leg) gives k mrad per whole stride; the partial strides at the
    ends are left out."""
    t = np.arange(0.0, 4.0, 1e-3)
    error = np.floor(t - 0.5) * 1e-3
    values = metrics.stride_rms_deg(t, error, 1.0, 0.5)
    np.testing.assert_allclose(values, np.degrees([0.0, 1e-3, 2e-3]), atol=1e-12)
