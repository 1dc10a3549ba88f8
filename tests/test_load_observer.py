"""The load observer on the plant: the prompt pressure's own delay, its refusals, and the
walker it lets the observer-SMC carry at the paper's delays."""

import pytest

from exo.sim import batch, plant, scenario


def test_the_pressure_transducers_take_their_own_delay_and_follow_the_angles_by_default():
    for setting, expected in (([], 0.7), (["sensor.pressure_delay=0"], 0.0),
                              (["sensor.pressure_delay=0.2"], 0.2)):  # fmt: skip
        the_scenario = scenario.load("hip-gait", ["sensor.delay=0.7", *setting])
        model = plant.plant_model(the_scenario)
        angle, pressure = (model.sensor(f"right_hip_{kind}").id for kind in ("angle", "torque"))
        assert model.sensor_delay[angle] == pytest.approx(0.7)
        assert model.sensor_delay[pressure] == pytest.approx(expected)


@pytest.mark.parametrize(
    ("settings", "message"),
    [
        (["controller.observer.load_bandwidth=200"],
         "controller.observer.load_bandwidth = 200 rad/s needs a prompt pressure"),
        (["sensor.pressure_delay=0.00001"], "sensor.pressure_delay = 1e-05 s is shorter"),
    ],
)  # fmt: skip
def test_a_load_observer_it_cannot_run_is_refused_in_one_line(settings, message):
    with pytest.raises(scenario.ScenarioError, match=message) as refused:
        scenario.load("hip-gait", settings)
    assert "\n" not in str(refused.value)


@pytest.mark.slow
def test_the_late_angle_alone_misses_the_walking_target_and_the_load_observer_carries_it():
    """treadmill-walk (observer-SMC, 0.5 s late, stride learning): without the load
    observer the ground's torque on the hip, which the hanging leg's model lacks, passes
    open-loop and each hip misses the walking target, 0.5 deg RMS (or is lost); with it
    each hip is within the target, more than ten times closer."""
    without, with_it = (
        result.metrics
        for result in batch.run_batch(
            [scenario.load("treadmill-walk", ["controller.observer.load_bandwidth=0"]),
             scenario.load("treadmill-walk")]
        )
    )  # fmt: skip
    for side in ("left", "right"):
        key = f"rms_error_deg_{side}"
        assert with_it[key] <= 0.5
        assert without[key] is None or without[key] > max(0.5, 10 * with_it[key])


@pytest.mark.slow
def test_the_two_chamber_walker_is_carried_at_the_longest_delay():
    """treadmill-walk-two-chamber at 1.5 s of delay, with stride learning: the chamber
    observer's load observer on the prompt chamber transducers keeps each hip within the
    walking target, 0.5 deg RMS (without it, 0.7 to 0.8 deg)."""
    metrics = batch.run_batch([scenario.load("treadmill-walk-two-chamber", ["sensor.delay=1.5"])])[
        0
    ].metrics
    for side in ("left", "right"):
        assert metrics[f"rms_error_deg_{side}"] <= 0.5
