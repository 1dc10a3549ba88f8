"""The dm_control environment: correct specs, and a random-action episode runs headless."""

import numpy as np
import pytest
from dm_env import StepType

from exo import env


@pytest.fixture(scope="module")
def environment():
    return env.load("hip-gait", ["duration=0.3", "sensor.delay=0.1"])


def test_specs_describe_the_valve_current_and_the_observations(environment):
    action = environment.action_spec()
    assert action.shape == (1,)
    assert action.minimum[0] == -10.0 and action.maximum[0] == 10.0
    observation = environment.observation_spec()
    assert set(observation) == {
        "measured_hip_angle", "measured_hip_velocity", "measured_pressure", "reference",
    }  # fmt: skip
    assert observation["reference"].shape == (2,)


def test_random_action_episode_runs_headless(environment):
    rng = np.random.default_rng(0)
    timestep = environment.reset()
    assert timestep.step_type == StepType.FIRST
    # at rest, the late sensor reports the initial pose and the pressure holds the leg
    physics = environment.physics
    assert timestep.observation["measured_hip_angle"][0] == pytest.approx(physics.hip_angle())
    assert timestep.observation["measured_pressure"][0] > 0.5
    spec = environment.action_spec()
    steps, rewards = 0, []
    while not timestep.last():
        action = rng.uniform(spec.minimum, spec.maximum) * 0.05
        timestep = environment.step(action)
        environment.observation_spec()["reference"].validate(timestep.observation["reference"])
        rewards.append(timestep.reward)
        steps += 1
    assert steps == 300  # 0.3 s at 1 kHz
    assert all(0.0 <= r <= 1.0 for r in rewards)
    assert np.isfinite(physics.hip_angle())


def test_holding_the_valve_shut_keeps_the_leg_near_its_start(environment):
    timestep = environment.reset()
    start = environment.physics.hip_angle()
    for _ in range(100):
        timestep = environment.step([0.0])
    assert abs(environment.physics.hip_angle() - start) < 0.01
    assert timestep.reward > 0.5
