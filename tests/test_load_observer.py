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
        (["controller.observer.load_bandwidth=200", "sensor.pressure_delay=0",
          "plant.hydraulics.servo_model=two-chamber",
          "controller.nominal.hydraulics.servo_model=two-chamber"],
         "applies to a load-pressure servo model only"),
        (["sensor.pressure_delay=0.00001"], "sensor.pressure_delay = 1e-05 s is shorter"),
    ],
)  # fmt: skip
def test_a_load_observer_it_cannot_run_is_refused_in_one_line(settings, message):
    with pytest.raises(scenario.ScenarioError, match=message) as refused:
        scenario.load("hip-gait", settings)
    assert "\n" not in str(refused.value)


@pytest.mark.slow
def test_the_late_angle_alone_loses_the_walker_and_the_load_observer_carries_it():
    """treadmill-walk (observer-SMC, 0.5 s late, stride learning): without the load
    observer the ground's torque on the hip, which the hanging leg's model lacks, passes
    open-loop and the hip is lost at the first strides; with it each hip is within the
    walking target, 0.5 deg RMS."""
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
        assert without[key] is None or without[key] > 5.0
