"""The dm_control environment: dm_env's contract, correct specs, a random-action episode
headless, the same start as ``exo run``, and physics copies that continue identically."""

import mujoco
import numpy as np
import pytest
from absl.testing import absltest
from dm_env import StepType, test_utils

from exo.sim import env, scenario, simulation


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
    assert timestep.observation["measured_hip_angle"][0] == pytest.approx(physics.servo_angle())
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
    assert np.isfinite(physics.servo_angle())


def test_holding_the_valve_shut_keeps_the_leg_near_its_start(environment):
    timestep = environment.reset()
    start = environment.physics.servo_angle()
    for _ in range(100):
        timestep = environment.step([0.0])
    assert abs(environment.physics.servo_angle() - start) < 0.01
    assert timestep.reward > 0.5


class TestEnvironmentConformance(test_utils.EnvironmentTestMixin, absltest.TestCase):
    """dm_env's own contract checks, through a whole episode."""

    def make_object_under_test(self):
        return env.load("hip-gait", ["duration=0.03", "sensor.delay=0.01"])

    def make_action_sequence(self):
        for _ in range(40):  # past the 30-step episode: LAST, then a new FIRST
            yield self.make_action()


def test_reset_starts_as_exo_run_does():
    """The initial angle, the noise and the plant's valve bound come from the scenario."""
    noisy = env.load(
        "hip-gait",
        ["duration=0.1", "plant.initial_angle=0.5", "sensor.delay=0.02",
         "sensor.noise.angle=2e-3", "seed=3", "plant.hydraulics.max_valve_current=8",
         "controller.nominal.hydraulics.max_valve_current=6"],
    )  # fmt: skip
    first = noisy.reset()
    assert noisy.physics.servo_angle() == 0.5
    assert noisy.action_spec().maximum[0] == 8.0  # the plant's valve, not the belief
    offset = first.observation["measured_hip_angle"][0] - 0.5
    assert 0 < abs(offset) < 0.01  # noise of 2 mrad on the late angle
    again = env.load(
        "hip-gait",
        ["duration=0.1", "plant.initial_angle=0.5", "sensor.delay=0.02",
         "sensor.noise.angle=2e-3", "seed=3"],
    ).reset()  # fmt: skip
    assert again.observation["measured_hip_angle"][0] == first.observation["measured_hip_angle"][0]
    # the loop's own start: the same angle, pressure and first logged sensor values
    loop = simulation.ClosedLoop(scenario.load("hip-gait", ["plant.initial_angle=0.5"]))
    assert noisy.physics.load_pressures()[0] == pytest.approx(loop.data.act[0], rel=1e-12)


def test_a_physics_copy_continues_exactly_as_the_original():
    environment = env.load("hip-gait", ["duration=0.2", "sensor.delay=0.01"])
    environment.reset()
    for _ in range(20):
        environment.step([0.5])
    original = environment.physics
    twin = original.copy()
    for _ in range(30):
        environment.task.before_step([0.5], original)
        environment.task.before_step([0.5], twin)
        original.step(10)
        twin.step(10)
    np.testing.assert_array_equal(twin.data.qpos, original.data.qpos)
    np.testing.assert_array_equal(twin.data.act, original.data.act)
    np.testing.assert_array_equal(twin.data.sensordata, original.data.sensordata)


def test_stepping_keeps_the_users_own_act_dyn_callback():
    def users_callback(model, data, actuator):
        return 0.0

    environment = env.load("hip-gait", ["duration=0.02"])
    environment.reset()
    mujoco.set_mjcb_act_dyn(users_callback)
    try:
        environment.step([0.0])
        assert mujoco.get_mjcb_act_dyn() is users_callback
    finally:
        mujoco.set_mjcb_act_dyn(None)
