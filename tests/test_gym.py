"""The Gymnasium environments: Gymnasium's own checks, the ids, seeding, and that an episode
driven by the scenario's own controller is ``exo run``'s run, trace for trace."""

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import exo.gym
from exo.sim import scenario, simulation

SHORT = ["duration=0.05"]
NOISY = ["sensor.delay=0.01", "sensor.noise.angle=1e-3", "sensor.noise.velocity=1e-2",
         "sensor.noise.pressure=1e4"]  # fmt: skip


def test_every_builtin_scenario_has_an_id():
    ids = {exo.gym.env_id(name) for name in scenario.builtin_names()}
    assert {"exo/HipGait-v0", "exo/TreadmillWalk-v0", "exo/HipGaitTwoChamberMatched-v0"} <= ids
    assert ids <= set(gymnasium.registry)


# the action space is the valve's volts, the angles unbounded: what the plant has
@pytest.mark.slow
@pytest.mark.filterwarnings("ignore:.*(symmetric and normalized|infinity)")
@pytest.mark.parametrize("env_id", ["exo/HipGait-v0", "exo/TreadmillWalk-v0"])
def test_passes_gymnasiums_checks(env_id):
    environment = gymnasium.make(env_id, overrides=SHORT, render_mode="rgb_array")
    check_env(environment.unwrapped)
    environment.reset(seed=0)
    image = environment.render()
    assert image.shape == (480, 640, 3) and image.dtype == np.uint8
    assert image.std() > 10  # a scene, not a blank frame
    environment.close()


def test_the_action_space_is_the_plants_valve():
    environment = gymnasium.make(
        "exo/HipGait-v0", overrides=[*SHORT, "plant.hydraulics.max_valve_current=8"]
    )
    assert environment.action_space.high[0] == 8.0 and environment.action_space.low[0] == -8.0


def test_bad_overrides_are_refused_naming_the_key():
    with pytest.raises(scenario.ScenarioError, match="sensor.delay"):
        gymnasium.make("exo/HipGait-v0", overrides=["sensor.delay=-1"])


def episode(environment, seed, steps=30):
    observations = [environment.reset(seed=seed)[0]]
    for _ in range(steps):
        observations.append(environment.step([0.2])[0])
    return np.array([o["measured_hip_angle"] for o in observations])


def test_the_same_seed_gives_the_same_observations():
    environment = gymnasium.make("exo/HipGait-v0", overrides=[*SHORT, *NOISY])
    first, again, other = episode(environment, 7), episode(environment, 7), episode(environment, 8)
    np.testing.assert_array_equal(first, again)
    assert np.abs(first - other).max() > 1e-4  # the noise is the seed's


def test_truncated_at_the_duration_and_terminated_on_divergence():
    environment = gymnasium.make("exo/HipGait-v0", overrides=["duration=0.003"])
    environment.reset(seed=0)
    flags = [environment.step([0.0])[2:4] for _ in range(30)]
    assert flags == [(False, False)] * 29 + [(False, True)]  # 30 steps of 0.1 ms
    diverging = gymnasium.make(
        "exo/HipGait-v0",
        overrides=["duration=2", "controller.control_period=0.001", "metrics.divergence_angle=0.5"],
    )
    diverging.reset(seed=0)
    for _ in range(2000):
        _, reward, terminated, truncated, info = diverging.step([10.0])  # the valve wide open
        if terminated or truncated:
            break
    assert terminated and not truncated and reward == 0.0
    assert abs(diverging.unwrapped.physics.servo_angle()) > 0.5 and info["time"] < 2


def controlled_episode(name, overrides):
    """(the rows of every step, exo run's rollout) of the scenario driven by its own
    controller through the environment, noise seeded as exo run's."""
    the_scenario = scenario.load(name, overrides)
    environment = exo.gym.ResidualController(
        gymnasium.make(exo.gym.env_id(name), overrides=overrides)
    )
    physics = environment.unwrapped.physics
    observation, info = environment.reset(seed=the_scenario.seed)
    rows = [(info["time"], physics.servo_angles().copy(), observation)]
    truncated = False
    while not truncated:
        observation, _, terminated, truncated, info = environment.step(np.zeros(physics.servos))
        assert not terminated
        rows.append((info["time"], physics.servo_angles().copy(), observation))
    return rows, simulation.simulate(the_scenario)


def logged(rows, rollout):
    """The rows at the trace's times."""
    times = rollout.column("t")
    every = round((times[1] - times[0]) / (rows[1][0] - rows[0][0]))
    picked = rows[::every][: len(times)]
    np.testing.assert_allclose([row[0] for row in picked], times, rtol=0, atol=1e-12)
    return picked


@pytest.mark.slow
def test_the_observer_smcs_own_currents_make_exo_runs_trace():
    overrides = ["duration=0.15", *NOISY]
    rows, rollout = controlled_episode("hip-gait", overrides)
    assert scenario.load("hip-gait", overrides).controller.kind == "observer-smc"
    picked = logged(rows, rollout)
    servo = rollout.layout.servos[0]
    angles = np.array([row[1][0] for row in picked])
    np.testing.assert_allclose(angles, rollout.column(servo.angle), rtol=1e-9, atol=0)
    measured = np.array([row[2]["measured_hip_angle"][0] for row in picked])
    np.testing.assert_allclose(measured[1:], rollout.column(servo.measured)[1:], rtol=1e-9)
    shut = gymnasium.make("exo/HipGait-v0", overrides=overrides)  # no controller: apart
    shut.reset(seed=0)
    held = [shut.step([0.0])[4]["time"] for _ in range(len(rows) - 1)]
    assert held[-1] == pytest.approx(rows[-1][0])
    last = rows[-1][1][0]
    assert abs((shut.unwrapped.physics.servo_angle() - last) / last) > 1e-6


@pytest.mark.slow
def test_the_treadmill_observes_the_traces_ground_reactions():
    overrides = ["duration=0.1"]
    rows, rollout = controlled_episode("treadmill-walk", overrides)
    picked = logged(rows, rollout)
    environment = gymnasium.make("exo/TreadmillWalk-v0", overrides=overrides).unwrapped
    model = environment.physics.model.ptr
    for servo, trace in enumerate(rollout.layout.servos):
        angles = np.array([row[1][servo] for row in picked])
        np.testing.assert_allclose(angles, rollout.column(trace.angle), rtol=1e-9, atol=0)
    compared = 0
    for gauge in rollout.layout.gauges:
        sensor = model.sensor(gauge.sensor).id
        if sensor in environment.feet:
            foot = environment.feet.index(sensor)
            observed = [row[2]["ground_reaction"][foot, gauge.component] for row in picked]
            np.testing.assert_allclose(observed, rollout.column(gauge.column), rtol=1e-9)
            compared += 1
    assert compared >= 2  # both feet's vertical reactions at least
    contact = np.array([row[2]["contact"] for row in picked])
    assert contact.any(axis=0).all()  # each foot on the belt some of the time
    phase = np.array([row[2]["gait_phase"] for row in picked])
    np.testing.assert_allclose((phase[:, 1] - phase[:, 0]) % 1.0, 0.5, atol=1e-9)
