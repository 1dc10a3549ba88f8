"""Gait tracking on the leg with the delayed observer-SMC.

Thresholds from the measured benchmark (scripts/leg_study.py, three strides of hip-gait
at 1.1 s): RMS 0.12 deg at delays 0, 0.5 and 1.5 s with the load model; without it
2.5 to 9.4 deg. The tests ask for under 0.25 deg, and five times more without."""

import pytest

from exo.sim import metrics, scenario, simulation

RMS_LIMIT_DEG = 0.25


def gait_rms(*assignments):
    the_scenario = scenario.load("hip-gait", ["duration=3.525", *assignments])  # 3 strides
    result = metrics.compute(simulation.simulate(the_scenario), the_scenario)
    stride = the_scenario.reference.stride_time
    assert the_scenario.metrics.start == pytest.approx(stride)  # strides after the first
    return result


@pytest.mark.parametrize("delay", [0.0, 0.5, 1.5])
def test_hip_gait_tracks_at_every_delay_and_the_load_model_matters(delay):
    with_load = gait_rms(f"sensor.delay={delay}")
    assert not with_load["diverged"]
    assert with_load["rms_error_deg"] < RMS_LIMIT_DEG
    fixed_inertia = gait_rms(f"sensor.delay={delay}", "controller.load_model=none")
    assert fixed_inertia["rms_error_deg"] > 5 * with_load["rms_error_deg"]


def test_sit_to_stand_tracks():
    the_scenario = scenario.load("hip-sit-to-stand")
    result = metrics.compute(simulation.simulate(the_scenario), the_scenario)
    assert not result["diverged"]
    assert result["rms_error_deg"] < RMS_LIMIT_DEG
    assert result["max_abs_hip_torque_nm"] > 20  # it did carry the flexed leg
