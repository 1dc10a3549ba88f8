"""The leg as a dm_control environment, in the style of the dm_control suite.

The agent is the controller: its action is the valve current (V). It observes what a
controller on the real exoskeleton would: the late hip angle and velocity, the late load
pressure, and the reference. The reward is the tracking of the true hip angle.

    from exo import env
    environment = env.load("hip-gait", ["sensor.delay=0.5"])
    timestep = environment.reset()
    timestep = environment.step([0.1])
"""

import collections
import copy
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
from dm_control import mujoco as dm_mujoco  # noqa: E402
from dm_control.mujoco import wrapper  # noqa: E402
from dm_control.rl import control  # noqa: E402
from dm_control.suite import base  # noqa: E402
from dm_control.utils import rewards  # noqa: E402
from dm_env import specs  # noqa: E402

from exo import closed_loop, gait, models, native, references, scenario, simulation  # noqa: E402
from exo.actuator import hydraulic_callback  # noqa: E402

CONTROL_TIMESTEP = 1e-3  # s: the valve current is held for 10 physics steps
TRACKING_BOUND = 0.01  # rad: full reward inside this error
TRACKING_MARGIN = 0.1  # rad: the reward falls to 0.1 at this error beyond the bound


class Physics(dm_mujoco.Physics):
    """The leg's physics with named accessors; every step runs with the hydraulic callback."""

    def step(self, nstep=1):
        callback = native.act_dyn() if native.available() else None
        with hydraulic_callback(callback):
            super().step(nstep)

    def hip_angle(self):
        """True hip angle, rad."""
        return self.named.data.qpos["hip"].item()

    def hip_velocity(self):
        """True hip velocity, rad/s."""
        return self.named.data.qvel["hip"].item()

    def measured_hip_angle(self):
        """The hip angle as the late sensor reports it, rad."""
        return self.named.data.sensordata["hip_angle"].item()

    def measured_hip_velocity(self):
        """The hip velocity as the late sensor reports it, rad/s."""
        return self.named.data.sensordata["hip_velocity"].item()

    def load_pressure(self):
        """True load pressure P_L, Pa."""
        valve = self.model.ptr.actuator(models.HIP_ACTUATOR)
        return self.data.act[valve.actadr[0] + valve.actnum[0] - 1].item()

    def measured_load_pressure(self, displacement):
        """The load pressure as the late sensor reports it, Pa."""
        return self.named.data.sensordata["hip_torque"].item() / displacement


class HipTracking(base.Task):
    """Track the scenario's hip reference with the valve current as the action."""

    def __init__(self, the_scenario, model, random=None):
        self._cfg = simulation.loop_config(the_scenario, model)
        super().__init__(random=random)

    def reference(self, time):
        """(angle rad, velocity rad/s) of the hip reference at ``time``."""
        cfg = self._cfg
        if cfg.follows_gait:
            return gait.joint_reference(cfg.gait, gait.HIP, time)[:2]
        return references.evaluate(cfg.reference, time)[:2]

    def initialize_episode(self, physics):
        """At rest at the reference's first pose, the pressure holding the leg."""
        simulation.initial_state(physics.model.ptr, physics.data.ptr, self._cfg)

    def before_step(self, action, physics):
        """The valve current from the action; the wearer's knee and ankle follow the gait
        (and the wearer adds its own hip torque, if the scenario says so)."""
        cfg = self._cfg
        time = physics.data.time
        if cfg.follows_gait:
            knee = gait.joint_reference(cfg.gait, gait.KNEE, time)
            ankle = gait.joint_reference(cfg.gait, gait.ANKLE, time)
            closed_loop.wearer_step(
                time, physics.data.ctrl, cfg, knee[0], knee[1], ankle[0], ankle[1]
            )
        limit = cfg.model.max_valve_current
        physics.data.ctrl[cfg.valve_actuator] = np.clip(np.asarray(action).item(), -limit, limit)

    def action_spec(self, physics):
        limit = self._cfg.model.max_valve_current
        return specs.BoundedArray(
            shape=(1,),
            dtype=np.float64,
            minimum=np.full(1, -limit),
            maximum=np.full(1, limit),
            name="valve_current",
        )

    def get_observation(self, physics):
        """The late sensors and the reference (angles rad, velocities rad/s, pressure MPa)."""
        angle, velocity = self.reference(physics.data.time)
        displacement = self._cfg.plant_displacement
        return collections.OrderedDict(
            measured_hip_angle=np.array([physics.measured_hip_angle()]),
            measured_hip_velocity=np.array([physics.measured_hip_velocity()]),
            measured_pressure=np.array([physics.measured_load_pressure(displacement) / 1e6]),
            reference=np.array([angle, velocity]),
        )

    def get_reward(self, physics):
        """1 within 0.01 rad of the reference, smoothly less beyond."""
        error = physics.hip_angle() - self.reference(physics.data.time)[0]
        return rewards.tolerance(
            error, bounds=(-TRACKING_BOUND, TRACKING_BOUND), margin=TRACKING_MARGIN,
            sigmoid="gaussian",
        )  # fmt: skip


def load(name="hip-gait", assignments=(), control_timestep=CONTROL_TIMESTEP, random=None):
    """The control.Environment of a hip-exo scenario; an episode lasts its duration."""
    the_scenario = scenario.load(name, assignments)
    if the_scenario.model != "hip-exo":
        raise scenario.ScenarioError(f"scenario '{name}' is not a hip-exo scenario")
    model = copy.copy(simulation.plant_model(the_scenario))  # dm_control edits its options
    physics = Physics.from_model(wrapper.MjModel(model))
    task = HipTracking(the_scenario, model, random=random)
    return control.Environment(
        physics, task, time_limit=the_scenario.duration, control_timestep=control_timestep
    )
