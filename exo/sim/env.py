"""A scenario as a dm_control environment, in the style of the dm_control suite.

The agent is the controller: its action is each servo's valve current (V, bounded by the
plant's valve). It observes what a controller on the real exoskeleton would: the late
angles and velocities of the servos' joints (the hips, in the ``measured_hip_*``
observations), the late load pressures, and the references. The reward is the tracking of
the true angles of the servos' joints.

The physics steps through the closed loop's own code (:mod:`exo.sim.loop`, native when numba
works) with the action as an open-loop valve current held over the control step: the
wearer's servos, the valve limits, the sensor delays and noise, and the reset to rest are
those of ``exo run``, and a copy of the physics continues exactly as the original. The
measurement noise of the next step is drawn ahead, so that the observation sees what the
loop's controller sees; :class:`ScenarioController` is the scenario's own controller as a
policy, whose actions make the run ``exo run`` makes (:mod:`exo.gym` is the Gymnasium
environment on the same physics).

    from exo.sim import env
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

from exo.controllers import registry  # noqa: E402
from exo.controllers.open_loop import OpenLoopGains  # noqa: E402
from exo.core.signals import CONSTANT, Signal  # noqa: E402
from exo.sim import loop, plant, scenario, simulation  # noqa: E402
from exo.sim.references import leg_reference  # noqa: E402

CONTROL_TIMESTEP = 1e-3  # s: the valve current is held for 10 physics steps
TRACKING_BOUND = 0.01  # rad: full reward inside this error
TRACKING_MARGIN = 0.1  # rad: the reward falls to 0.1 at this error beyond the bound


def held_current(current):
    """The open-loop gains of a constant valve current (V)."""
    return OpenLoopGains(Signal(CONSTANT, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, float(current)))


class EnvironmentLoop(simulation.ClosedLoop):
    """The closed loop of an environment: the measurement noise of the next step can be
    drawn ahead (:meth:`next_noise`), from the same sequence, for an observation."""

    def reset(self, pressure=None):
        super().reset(pressure)
        self._ahead = None

    def reseed(self, rng):
        """Draw the measurement noise from the numpy Generator ``rng`` from now on."""
        self.rng, self._ahead = rng, None

    def next_noise(self):
        """float64[servos, 3 or 5]: the noise the next step's measurements get (drawn once)."""
        if self._ahead is None:
            self._ahead = super().noise(1)
        return self._ahead[0] if self._ahead.shape[0] else np.zeros((self.servos, 5))

    def noise(self, steps):
        """float64[steps, servos, 3 or 5] as the ClosedLoop draws it, the row drawn ahead
        first."""
        ahead, self._ahead = self._ahead, None
        if ahead is None or not ahead.shape[0]:
            return super().noise(steps)
        return np.concatenate([ahead, super().noise(steps - 1)])


class Physics(dm_mujoco.Physics):
    """The plant's physics with named accessors; it steps through the closed loop."""

    def bind_loop(self, runner):
        """Step through ``runner`` (a ClosedLoop on this physics' model and data)."""
        self._runner = runner
        return self

    @property
    def runner(self):
        return self._runner

    def step(self, nstep=1):
        """``nstep`` closed-loop steps with the valve currents last set by the task; a
        diverging plant raises dm_control's PhysicsError."""
        runner = self._runner
        runner.steps = runner.step + nstep
        if runner.advance(nstep) != loop.RUNNING:
            raise control.PhysicsError(f"the plant diverged at t = {self.data.time:.4f} s")

    def copy(self, share_model=False):
        """A physics that continues exactly as this one: data and loop state copied."""
        twin = super().copy(share_model=share_model)
        runner = copy.copy(self._runner)
        runner.model, runner.data = twin.model.ptr, twin.data.ptr
        runner.state = copy.deepcopy(self._runner.state)
        runner.rng = copy.deepcopy(self._runner.rng)
        runner.log = self._runner.log.copy()
        return twin.bind_loop(runner)

    @property
    def servos(self):
        return self._runner.servos

    def servo_angles(self):
        """True angles of the servos' joints, rad."""
        return self.data.qpos[self._runner.cfg.layout.entries(loop.SERVO_QPOS)]

    def servo_angle(self):
        """True angle of the first servo's joint, rad."""
        return float(self.servo_angles()[0])

    def servo_velocities(self):
        """True velocities of the servos' joints, rad/s."""
        return self.data.qvel[self._runner.cfg.layout.entries(loop.SERVO_QVEL)]

    def load_pressures(self):
        """True load pressures P_L, Pa."""
        return self.data.act[self._runner.cfg.layout.entries(loop.PRESSURE_ACT)]

    def measurements(self):
        """float64[servos, 3]: the late (angle rad, velocity rad/s, pressure Pa) each
        servo's controller sees now, noise included, as :func:`exo.sim.loop.measured` gives
        them."""
        runner = self._runner
        noise = runner.next_noise()
        return np.array([
            loop.measured(self.data.sensordata, runner.cfg.layout, servo, tuple(noise[servo]))
            for servo in range(self.servos)
        ])  # fmt: skip

    def chamber_measurements(self):
        """float64[servos, 2]: the late chamber pressures (P1, P2) in Pa each servo's
        controller sees now, noise included; NaN where the servos have no chambers."""
        runner = self._runner
        noise, layout = runner.next_noise(), runner.cfg.layout
        return np.array([
            loop.chamber_measured(self.data.sensordata, layout, servo, tuple(noise[servo]))
            for servo in range(self.servos)
        ])  # fmt: skip

    def poses(self):
        """Each servo's leg's reference now: (q, q', q'', q''') of its hip, knee and ankle
        (evaluated once per time: the observation, the reward and a policy ask for it)."""
        t = self.data.time
        cached = getattr(self, "_poses", None)
        if cached is None or cached[0] != t:
            cfg = self._runner.cfg
            driven = cfg.layout.entries(loop.SERVO_JOINT)
            poses = [leg_reference(cfg.reference, servo, joint, t) for servo, joint in
                     enumerate(driven)]  # fmt: skip
            cached = self._poses = (t, poses)
        return cached[1]

    def references(self):
        """float64[servos, 2]: each servo's reference angle (rad) and velocity (rad/s) now."""
        driven = self._runner.cfg.layout.entries(loop.SERVO_JOINT)
        return np.array([pose[joint][:2] for pose, joint in zip(self.poses(), driven, strict=True)])

    def gauges(self):
        """float64[gauges]: the logged sensors now, as the trace's gauge columns log them."""
        return self.data.sensordata[self._runner.cfg.layout.entries(loop.GAUGE_SENSOR)]


class HipTracking(base.Task):
    """Track the scenario's reference of each servo's joint with the valve currents as the
    action."""

    def __init__(self, the_scenario, random=None):
        self._scenario = the_scenario
        super().__init__(random=random)

    def initialize_episode(self, physics):
        """At rest at the reference's first pose, the pressures holding the legs, exactly as
        ``exo run`` starts; the observation is made at the new time."""
        physics.runner.reset()
        loop.physics_step1(physics.model.ptr, physics.data.ptr)

    def before_step(self, action, physics):
        """The action as each servo's valve current, held over the control step."""
        currents = np.asarray(action, dtype=float).reshape(-1)
        runner = physics.runner
        runner.cfg = runner.cfg._replace(controllers=tuple(held_current(c) for c in currents))

    def after_step(self, physics):
        """Sensors at the new time, for the observation."""
        loop.physics_step1(physics.model.ptr, physics.data.ptr)

    def action_spec(self, physics):
        limit = physics.runner.cfg.layout.entries(loop.VALVE_LIMIT, values=True)
        return specs.BoundedArray(
            shape=limit.shape, dtype=np.float64, minimum=-limit, maximum=limit,
            name="valve_current",
        )  # fmt: skip

    def get_observation(self, physics):
        """The late sensors and the reference (angles rad, velocities rad/s, pressure MPa)."""
        late = physics.measurements()
        return collections.OrderedDict(
            measured_hip_angle=late[:, 0],
            measured_hip_velocity=late[:, 1],
            measured_pressure=late[:, 2] / 1e6,
            reference=physics.references().reshape(-1),
        )

    def get_reward(self, physics):
        """1 within 0.01 rad of the reference, smoothly less beyond (mean over the servos)."""
        error = physics.servo_angles() - physics.references()[:, 0]
        return float(
            np.mean(
                rewards.tolerance(
                    error,
                    bounds=(-TRACKING_BOUND, TRACKING_BOUND),
                    margin=TRACKING_MARGIN,
                    sigmoid="gaussian",
                )  # fmt: skip
            )
        )


class ScenarioController:
    """The scenario's own controller of every servo as a policy: the valve currents (V) it
    computes from what the physics' sensors report now, exactly as the closed loop of
    ``exo run`` does. Its state starts at the physics' rest; call it once per control
    step, from the first."""

    def __init__(self, physics):
        runner = physics.runner
        self.gains = simulation.loop_config(
            runner.scenario, runner.model, the_domain=runner.domain
        ).controllers
        self.limits = runner.cfg.layout.entries(loop.VALVE_LIMIT, values=True)
        self.reset(physics)

    def reset(self, physics):
        """Back to the state at the physics' rest (after its reset)."""
        self.states = [
            registry.STATES[type(gains)](gains, angle, pressure)
            for gains, angle, pressure in zip(
                self.gains, physics.servo_angles(), physics.load_pressures(), strict=True
            )
        ]

    def __call__(self, physics):
        """float64[servos]: each servo's valve current now, clamped to the plant's valve."""
        t = physics.data.time
        driven = physics.runner.cfg.layout.entries(loop.SERVO_JOINT)
        late = np.hstack([physics.measurements(), physics.chamber_measurements()])
        currents = np.array([
            registry.step(gains, state, t, tuple(measured), pose[joint], pose)[0]
            for gains, state, measured, pose, joint in zip(
                self.gains, self.states, late, physics.poses(), driven, strict=True
            )
        ])  # fmt: skip
        return np.clip(currents, -self.limits, self.limits)


def bound_physics(the_scenario):
    """The Physics of a scenario, stepping through its closed loop (valve currents held)."""
    servos = len(plant.domain(the_scenario).parts(the_scenario).servos)
    runner = EnvironmentLoop(the_scenario, controllers=(held_current(0.0),) * servos)
    model = copy.copy(runner.model)  # dm_control edits its options
    physics = Physics.from_model(wrapper.MjModel(model))
    runner.model, runner.data = physics.model.ptr, physics.data.ptr
    return physics.bind_loop(runner)


def load(name="hip-gait", assignments=(), control_timestep=CONTROL_TIMESTEP, random=None):
    """The control.Environment of a scenario; an episode lasts its duration."""
    the_scenario = scenario.load(name, assignments)
    physics = bound_physics(the_scenario)
    task = HipTracking(the_scenario, random=random)
    return control.Environment(
        physics, task, time_limit=the_scenario.duration, control_timestep=control_timestep
    )
