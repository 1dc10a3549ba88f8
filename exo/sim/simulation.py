"""Run a scenario: its compiled plant, its controllers, the closed loop, the trace.

``simulate(scenario)`` returns a :class:`Rollout` whose trace holds the domain's columns
(its :class:`exo.sim.domains.trace.TraceLayout`) at the scenario's log rate. A run that
diverges stops there, says so, and keeps what it computed.
"""

import dataclasses
import time

import mujoco
import numpy as np

from exo.controllers import registry
from exo.core import held_signals
from exo.physics.actuator import hydraulic_callback
from exo.sim import loop, plant, references
from exo.sim.domains import parts
from exo.sim.loop import BEYOND_ANGLE, NOT_FINITE, RUNNING, LoopConfig, LoopState

CHUNK_STEPS = 5000  # steps per call into the loop: bounds the noise buffer, keeps Ctrl-C prompt
FALLEN = max(RUNNING, NOT_FINITE, BEYOND_ANGLE) + 1  # the domain's plant fell (checked per chunk)
WARNINGS = {
    mujoco.mjtWarning.mjWARN_INERTIA: "a body's inertia is not physical",
    mujoco.mjtWarning.mjWARN_CONTACTFULL: "the contact buffer was full",
    mujoco.mjtWarning.mjWARN_CNSTRFULL: "the constraint buffer was full",
    mujoco.mjtWarning.mjWARN_BADQPOS: "a position became NaN or huge",
    mujoco.mjtWarning.mjWARN_BADQVEL: "a velocity became NaN or huge",
    mujoco.mjtWarning.mjWARN_BADQACC: "an acceleration became NaN or huge: unstable",
    mujoco.mjtWarning.mjWARN_BADCTRL: "a control became NaN or huge",
}


def quiet_mujoco_warnings():
    """Keep MuJoCo from writing MUJOCO_LOG.TXT into the working folder: each run reports
    its own warnings (:attr:`Rollout.warnings`, from its data's counters) instead."""
    mujoco.set_mju_user_warning(lambda message: None)


def mujoco_warnings(data):
    """One line per kind of warning MuJoCo counted on ``data``."""
    return [
        f"MuJoCo: {meaning} ({data.warning[int(kind)].number} times, last at index "
        f"{data.warning[int(kind)].lastinfo})"
        for kind, meaning in WARNINGS.items()
        if data.warning[int(kind)].number > 0
    ]


@dataclasses.dataclass
class Rollout:
    """The outcome of one run."""

    trace: np.ndarray  # rows x len(columns)
    layout: object  # the domain's TraceLayout: what each column holds
    diverged: bool
    message: str
    steps: int
    wall_time: float  # s, stepping only
    backend: str
    warnings: list = dataclasses.field(default_factory=list)  # MuJoCo's, one line each

    @property
    def columns(self):
        return self.layout.columns

    @property
    def units(self):
        return self.layout.units

    def column(self, name):
        """One trace column by name."""
        return self.trace[:, self.columns.index(name)]

    @property
    def steps_per_second(self):
        return self.steps / self.wall_time if self.wall_time > 0 else float("nan")


def log_every(scenario):
    """Steps between trace rows."""
    return max(1, round(1.0 / (scenario.log_rate * scenario.timestep)))


def loop_config(scenario, model, controllers=None, the_domain=None):
    """The LoopConfig of a scenario on its compiled plant model; ``controllers`` (gains,
    one per servo) replace the scenario's controller (the environment's actions);
    ``the_domain`` the scenario's domain."""
    domain = the_domain or plant.domain(scenario)
    if controllers is None:
        controller = registry.CONTROLLERS[scenario.controller.kind]
        controllers = tuple(
            controller.gains(scenario.controller, nominal)
            for nominal in plant.nominal(scenario, domain)
        )
    return LoopConfig(
        controllers=controllers,
        reference=domain.reference(scenario),
        layout=parts.layout(model, domain.parts(scenario)),
        timestep=scenario.timestep,
        control_every=round(scenario.controller.control_period / scenario.timestep),
        log_every=log_every(scenario),
        divergence_angle=scenario.metrics.divergence_angle,
    )


def initial_state(model, data, scenario, cfg, pressure=None, the_domain=None):
    """Put the plant at rest at the reference's first pose of every leg
    (``plant.initial_angle`` overriding the servos' joints), placed by its domain (a
    walker's pelvis set down on the belt), each load pressure holding its leg against
    gravity unless ``pressure`` (Pa) is given; the sensor histories agree with that rest.
    Returns the (servo angles rad, pressures Pa) of every servo."""
    layout = cfg.layout
    mujoco.mj_resetData(model, data)
    angles = np.zeros(layout.servos)
    for s in range(layout.servos):
        driven = layout.index[loop.SERVO_JOINT, s]
        pose = references.initial_pose(cfg.reference, s, driven)
        angle = pose[driven]
        if scenario.plant.initial_angle is not None:
            angle = scenario.plant.initial_angle
        angles[s] = angle
        data.qpos[layout.index[loop.SERVO_QPOS, s]] = angle
        start = references.leg_reference(cfg.reference, s, driven, 0.0)
        for joint in range(layout.wearer_joints):
            if layout.index[loop.JOINT_LEG, joint] == s:
                data.qpos[layout.index[loop.JOINT_QPOS, joint]] = pose[
                    layout.index[loop.JOINT_GAIT, joint]
                ]
                target = loop.wearer_joint_target(start, layout, joint)
                data.ctrl[layout.index[loop.JOINT_CTRL, joint]] = target
    (the_domain or plant.domain(scenario)).place(model, data)
    displacement = layout.entries(loop.DISPLACEMENT, values=True)
    if pressure is None:
        mujoco.mj_forward(model, data)
        pressures = data.qfrc_bias[layout.entries(loop.SERVO_QVEL)] / displacement
    else:
        pressures = np.full(layout.servos, float(pressure))
    data.act[layout.entries(loop.PRESSURE_ACT)] = pressures
    hydraulics = scenario.plant.hydraulics
    chambers = zip(
        layout.entries(loop.CHAMBER_ACT), layout.entries(loop.CHAMBER_SERVO), strict=True
    )
    rest = {}
    for c, (chamber, s) in enumerate(chambers):
        data.act[chamber] = hydraulics.null_pressures(pressures[s])[1]
        gauge, sensor = layout.index[loop.CHAMBER_GAUGE, c], layout.index[loop.CHAMBER_SENSOR, c]
        data.ctrl[gauge : gauge + 2] = hydraulics.null_pressures(pressures[s])
        rest[sensor], rest[sensor + 1] = hydraulics.null_pressures(pressures[s])
    mujoco.mj_forward(model, data)
    for s in range(layout.servos):
        rest[layout.index[loop.ANGLE_SENSOR, s]] = angles[s]
        rest[layout.index[loop.VELOCITY_SENSOR, s]] = 0.0
        rest[layout.index[loop.TORQUE_SENSOR, s]] = pressures[s] * displacement[s]
    for sensor in range(model.nsensor):
        nsample = int(model.sensor_history[sensor, 0])
        if nsample > 0:
            value = rest[int(model.sensor_adr[sensor])]
            mujoco.mj_initSensorHistory(model, data, sensor, None, np.full(nsample, value), 0.0)
    return angles, pressures


# Below this many steps "auto" runs Python: starting numba and loading the cached loop
# (about 1.5 s) outlasts stepping that many in Python (about 0.3 ms a step on the gait).
NATIVE_MIN_STEPS = 3000


def choose_backend(requested, steps=None):
    """'native' or 'python' for a requested backend ('auto', 'native' or 'python'); "auto"
    runs Python for a run of fewer than ``NATIVE_MIN_STEPS`` steps."""
    if requested == "python" or (
        requested == "auto" and steps is not None and steps < NATIVE_MIN_STEPS
    ):
        return "python"
    from exo.sim import native  # imports numba: only when the native path may run

    if native.available():
        return "native"
    native.notify_fallback()
    return "python"


class ClosedLoop:
    """A scenario's model, data and controller states, ready to step; ``the_domain`` is the
    scenario's domain unless given."""

    def __init__(self, scenario, backend=None, controllers=None, the_domain=None):
        self.scenario = scenario
        self.domain = the_domain or plant.domain(scenario)
        self.steps = int(round(scenario.duration / scenario.timestep))
        self.backend = choose_backend(backend or scenario.backend, self.steps)
        self.model = plant.plant_model(scenario, self.domain)
        self.data = mujoco.MjData(self.model)
        self.cfg = loop_config(scenario, self.model, controllers, self.domain)
        self.trace_layout = self.domain.trace(scenario)
        self.rows = self.steps // self.cfg.log_every + 1
        noise = scenario.sensor.noise
        transducers = [noise.pressure] * 2 if self.cfg.layout.chambers else []  # P1 and P2
        self.noise_std = np.array([noise.angle, noise.velocity, noise.pressure, *transducers])
        self.reset()

    @property
    def servos(self):
        return self.cfg.layout.servos

    def reset(self, pressure=None):
        """Back to t = 0 at rest, controller states and noise sequence included; the load
        pressures hold the legs unless ``pressure`` (Pa) is given."""
        angles, pressures = initial_state(
            self.model, self.data, self.scenario, self.cfg, pressure, self.domain
        )
        self.state = LoopState(
            controllers=tuple(
                registry.STATES[type(gains)](gains, angle, p)
                for gains, angle, p in zip(self.cfg.controllers, angles, pressures, strict=True)
            ),
            noise=np.zeros((0, self.servos, self.noise_std.size)),
            last=np.zeros(self.cfg.layout.columns),
        )
        self.rng = np.random.default_rng(self.scenario.seed)
        self.log = np.full((self.rows, self.cfg.layout.columns), np.nan)
        self.row = 0
        self.step = 0
        self.wall_time = 0.0
        self.compiled_for = None  # the controllers' types the loop was last called with
        self.fall = None  # why the plant fell, once it has

    def noise(self, steps):
        """float64[steps, servos, 3] of measurement noise (angle, velocity, load pressure;
        then P1 and P2 on a two-chamber servo: 5), drawn from the run's generator."""
        if not self.noise_std.any():
            return np.zeros((0, self.servos, self.noise_std.size))
        return self.rng.standard_normal((steps, self.servos, self.noise_std.size)) * self.noise_std

    def advance(self, steps, progress=None):
        """Step up to ``steps`` more (to the end at most); returns the loop status."""
        m, d, cfg = self.model, self.data, self.cfg
        if self.backend == "native":
            from exo.sim import native

            run_steps, handles, callback = (
                native.run_steps,
                (m._address, d._address),
                native.act_dyn(),
            )
        else:
            run_steps, handles, callback = loop.run_steps, (m, d), None
        status = RUNNING
        wall = 0.0
        end = min(self.steps, self.step + steps)
        with hydraulic_callback(callback):
            kinds = (*map(type, cfg.controllers), *map(type, self.state.controllers))
            if kinds != self.compiled_for:
                # zero steps: compiles (or loads) the loop for these types, untimed, with
                # the signals held (numba's compiler drops an exception raised inside it)
                with held_signals.held():
                    run_steps(
                        *handles, d.qpos, d.qvel, d.act, d.ctrl, d.sensordata, d.time,
                        self.step, 0, cfg, self.state, self.log, self.row,
                    )  # fmt: skip
                self.compiled_for = kinds
            while self.step < end and status == RUNNING:
                chunk = min(CHUNK_STEPS, end - self.step)
                state = self.state._replace(noise=self.noise(chunk))
                start = time.perf_counter()
                done, self.row, status = run_steps(
                    *handles, d.qpos, d.qvel, d.act, d.ctrl, d.sensordata, d.time, self.step,
                    chunk, cfg, state, self.log, self.row,
                )  # fmt: skip
                wall += time.perf_counter() - start
                self.step += done
                self.fall = self.domain.fallen(m, d) if status == RUNNING else None
                if self.fall is not None:
                    status = FALLEN
                if progress is not None:
                    progress(done)
        self.wall_time += wall
        return status

    def run(self, progress=None):
        """Step to the end or to divergence; returns the Rollout."""
        return self.finish(self.advance(self.steps - self.step, progress))

    def finish(self, status):
        """The Rollout of what has been stepped, ``status`` the last loop status."""
        diverged = status != RUNNING
        reason = {
            NOT_FINITE: "the state is no longer finite",
            BEYOND_ANGLE: "|servo angle| > metrics.divergence_angle = "
            f"{self.cfg.divergence_angle} rad",
            FALLEN: self.fall,
        }
        message = (
            f"diverged at t = {self.data.time:.4f} s ({reason[status]}); the trace is kept "
            "up to there"
            if diverged
            else "completed"
        )
        return Rollout(
            trace=self.log[: self.row].copy(),
            layout=self.trace_layout,
            diverged=diverged,
            message=message,
            steps=self.step,
            wall_time=self.wall_time,
            backend=self.backend,
            warnings=mujoco_warnings(self.data),
        )


def simulate(scenario, backend=None, progress=None, the_domain=None):
    """Run a scenario to the end (or to divergence); returns its Rollout."""
    return ClosedLoop(scenario, backend, the_domain=the_domain).run(progress)
