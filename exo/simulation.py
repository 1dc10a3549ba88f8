"""Run a scenario: build the model, set up the controller, step the closed loop, keep the trace.

``simulate(scenario)`` returns a :class:`Rollout` whose trace holds the columns of
:data:`exo.closed_loop.COLUMNS` at the scenario's log rate. A run that diverges stops
there, says so, and keeps what it computed.
"""

import dataclasses
import functools
import time

import mujoco
import numpy as np

from controllers import observer
from controllers.load import LEG, NONE, LegModel, LoadModel, hip_load
from controllers.observer import ObserverGains
from controllers.pid import PidGains
from controllers.smc import SATURATION, SIGN, SlidingModeGains
from exo import closed_loop, gait, leg, models, native
from exo.actuator import hydraulic_callback
from exo.closed_loop import (
    BEYOND_ANGLE,
    COLUMNS,
    CONTROLLER_KINDS,
    NOT_FINITE,
    RUNNING,
    LoopConfig,
    LoopState,
)  # fmt: skip
from exo.gait import ANKLE, GAIT, HIP, KNEE, SIT_TO_STAND, GaitReference, joint_reference
from exo.references import CONSTANT, PERIODIC_KINDS, SIGNAL_KINDS, Signal
from exo.scenario import Scenario

CHUNK_STEPS = 5000  # steps per call into the loop: bounds the noise buffer, keeps Ctrl-C prompt
EMPTY_LEG = LegModel(*([0.0] * len(LegModel._fields)))  # the bench: no segments


@dataclasses.dataclass
class Rollout:
    """The outcome of one run."""

    trace: np.ndarray  # rows x len(columns)
    columns: tuple
    diverged: bool
    message: str
    steps: int
    wall_time: float  # s, stepping only
    backend: str

    def column(self, name):
        """One trace column by name."""
        return self.trace[:, self.columns.index(name)]

    @property
    def steps_per_second(self):
        return self.steps / self.wall_time if self.wall_time > 0 else float("nan")


def signal(settings):
    """The kernel Signal of a SignalSettings."""
    return Signal(
        kind=SIGNAL_KINDS.get(settings.kind, CONSTANT),  # gaits come from GaitReference
        amplitude=settings.amplitude,
        frequency=settings.frequency,
        frequency_end=settings.frequency_end,
        sweep_time=settings.sweep_time,
        start=settings.start,
        bandwidth=settings.bandwidth,
        offset=settings.offset,
    )


def _plant_key(scenario):
    """The settings a compiled plant depends on, as a hashable key."""
    return scenario.model_dump_json(
        include={"model", "timestep", "subject", "wearer", "plant", "sensor"}
    )


@functools.lru_cache(maxsize=32)
def _compiled_plant(key):
    scenario = Scenario.model_validate_json(key)
    if scenario.model == "hip-exo":
        return leg.plant_spec(scenario).compile()
    return models.bench_spec(scenario).compile()


def plant_model(scenario):
    """The compiled MjModel of the scenario's plant, its sensors delayed.

    Compiled models are cached and shared (MuJoCo only reads them while stepping): a batch
    of rollouts on one plant compiles it once. Do not modify the returned model; copy it.
    """
    return _compiled_plant(_plant_key(scenario))


@functools.lru_cache(maxsize=32)
def _nominal_leg(key):
    return leg.leg_model(leg.nominal_model(Scenario.model_validate_json(key)))


def load_model(scenario):
    """The controller's load model: the nominal leg, or the fixed inertia J of the paper."""
    if scenario.model != "hip-exo":
        return LoadModel(kind=NONE, leg=EMPTY_LEG, inertia=scenario.controller.nominal.inertia)
    nominal_leg = _nominal_leg(
        scenario.model_dump_json(
            include={"timestep": True, "subject": True, "wearer": True, "controller": {"nominal"}}
        )
    )
    if scenario.controller.load_model == "leg":
        return LoadModel(kind=LEG, leg=nominal_leg, inertia=0.0)
    # the paper's controller: a fixed J, the nominal leg's inertia standing, and no load
    standing = hip_load(LoadModel(LEG, nominal_leg, 0.0), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    return LoadModel(kind=NONE, leg=nominal_leg, inertia=standing[0])


def gait_reference(scenario):
    """The GaitReference of the scenario (a placeholder when the reference is no gait)."""
    reference = scenario.reference
    coefficients = gait.coefficients(reference.pelvic_tilt)
    return GaitReference(
        kind=SIT_TO_STAND if reference.kind == "sit-to-stand" else GAIT,
        coefficients=coefficients,
        stride_time=reference.stride_time,
        ramp_time=reference.ramp_time,
        amplitude_scale=reference.amplitude_scale,
        sit_angles=np.radians(np.array(reference.sit_angles, dtype=float)),
        starts=gait.series_starts(coefficients),
    )


def loop_config(scenario, model):
    """The LoopConfig of a scenario on its compiled plant model."""
    ctl = scenario.controller
    nominal = scenario.nominal_hydraulics()
    delay_1, delay_2 = ctl.observer.delays
    hip = model.joint(models.HIP_JOINT)
    valve = model.actuator(models.HIP_ACTUATOR)
    sensor_adr = {name: int(model.sensor(name).adr[0]) for name in models.DELAYED_SENSORS}
    log_every = max(1, round(1.0 / (scenario.log_rate * scenario.timestep)))
    on_leg = scenario.model == "hip-exo"

    def actuator(name):
        return int(model.actuator(name).id) if on_leg else -1

    def joint_qpos(name):
        return int(model.joint(name).qposadr[0]) if on_leg else -1

    def servo_lead(name):
        """kv/kp of a position servo, s: its target leads by that times the velocity."""
        if not on_leg:
            return 0.0
        servo = model.actuator(name)
        return float(-servo.biasprm[2] / servo.gainprm[0])

    wearer_gain = scenario.wearer.hip_torque_fraction * scenario.subject.mass
    return LoopConfig(
        controller=CONTROLLER_KINDS[ctl.kind],
        model=nominal.servo_model(),
        load=load_model(scenario),
        smc=SlidingModeGains(
            lambda1=ctl.smc.lambda1,
            lambda2=ctl.smc.lambda2,
            reaching_gain=ctl.smc.reaching_gain,
            switching_gain=ctl.smc.switching_gain,
            boundary_layer=ctl.smc.boundary_layer,
            switching=SIGN if ctl.smc.switching == "sign" else SATURATION,
            drop_floor=ctl.smc.pressure_drop_floor * nominal.supply_pressure,
        ),
        observer=ObserverGains(
            gain_angle=ctl.observer.gain[0],
            gain_velocity=ctl.observer.gain[1],
            gain_pressure=ctl.observer.gain[2],
            delay_1=delay_1,
            delay_2=delay_2,
            timestep=scenario.timestep,
        ),
        pid=PidGains(
            kp=ctl.pid.kp,
            ki=ctl.pid.ki,
            kd=ctl.pid.kd,
            velocity_feedforward=ctl.pid.velocity_feedforward,
            max_valve_current=nominal.max_valve_current,
            timestep=scenario.timestep,
        ),
        reference=signal(scenario.reference),
        gait=gait_reference(scenario),
        follows_gait=scenario.reference.kind in PERIODIC_KINDS,
        current=signal(ctl.current),
        valve_actuator=int(valve.id),
        knee_actuator=actuator("knee"),
        ankle_actuator=actuator("ankle"),
        knee_lead=servo_lead("knee"),
        ankle_lead=servo_lead("ankle"),
        wearer_actuator=actuator("wearer_hip") if wearer_gain > 0 else -1,
        wearer_torque_gain=wearer_gain,
        angle_sensor=sensor_adr["hip_angle"],
        velocity_sensor=sensor_adr["hip_velocity"],
        torque_sensor=sensor_adr["hip_torque"],
        hip_qpos=int(hip.qposadr[0]),
        hip_qvel=int(hip.dofadr[0]),
        knee_qpos=joint_qpos("knee"),
        ankle_qpos=joint_qpos("ankle"),
        pressure_act=int(valve.actadr[0] + valve.actnum[0] - 1),
        plant_displacement=scenario.plant.hydraulics.displacement,
        timestep=scenario.timestep,
        log_every=log_every,
        divergence_angle=scenario.metrics.divergence_angle,
    )


def initial_pose(cfg, hip=None):
    """(hip, knee, ankle) at t = 0, rad: the gait's first sample, or standing; ``hip``
    overrides the hip angle."""
    pose = (0.0, 0.0, 0.0)
    if cfg.follows_gait:
        pose = tuple(joint_reference(cfg.gait, joint, 0.0)[0] for joint in (HIP, KNEE, ANKLE))
    return (pose[0] if hip is None else hip, pose[1], pose[2])


def initial_state(model, data, cfg, hip=None, pressure=None):
    """Put the plant at rest at its initial pose (``hip`` rad overriding the hip angle),
    the load pressure holding it against gravity unless ``pressure`` (Pa) is given; the
    sensor histories agree with that rest. Returns (hip angle rad, pressure Pa)."""
    mujoco.mj_resetData(model, data)
    hip, knee, ankle = initial_pose(cfg, hip)
    data.qpos[cfg.hip_qpos] = hip
    if cfg.knee_qpos >= 0:
        data.qpos[cfg.knee_qpos] = knee
        data.qpos[cfg.ankle_qpos] = ankle
        data.ctrl[cfg.knee_actuator] = knee
        data.ctrl[cfg.ankle_actuator] = ankle
    if pressure is None:
        mujoco.mj_forward(model, data)
        pressure = data.qfrc_bias[cfg.hip_qvel] / cfg.plant_displacement
    data.act[cfg.pressure_act] = pressure
    mujoco.mj_forward(model, data)
    values = {
        "hip_angle": hip,
        "hip_velocity": 0.0,
        "hip_torque": pressure * cfg.plant_displacement,
    }
    for name, value in values.items():
        sensor = model.sensor(name)
        nsample = int(model.sensor_history[sensor.id, 0])
        if nsample > 0:
            mujoco.mj_initSensorHistory(model, data, sensor.id, None, np.full(nsample, value), 0.0)
    return hip, pressure


def choose_backend(requested):
    """'native' or 'python' for a requested backend ('auto', 'native' or 'python')."""
    if requested == "python":
        return "python"
    if native.available():
        return "native"
    native.notify_fallback()
    return "python"


class ClosedLoop:
    """A scenario's model, data and controller state, ready to step."""

    def __init__(self, scenario, backend=None):
        self.scenario = scenario
        self.backend = choose_backend(backend or scenario.backend)
        self.model = plant_model(scenario)
        self.data = mujoco.MjData(self.model)
        self.cfg = loop_config(scenario, self.model)
        self.steps = int(round(scenario.duration / scenario.timestep))
        self.rows = self.steps // self.cfg.log_every + 1
        self.reset()

    def reset(self, pressure=None):
        """Back to t = 0 at rest, controller state and noise sequence included; the load
        pressure holds the leg unless ``pressure`` (Pa) is given."""
        cfg = self.cfg
        hip, pressure = initial_state(
            self.model, self.data, cfg, self.scenario.plant.initial_angle, pressure
        )
        estimate, history, cursor = observer.new_state(cfg.observer, angle=hip, pressure=pressure)
        self.state = LoopState(
            estimate, history, cursor, np.zeros(1), np.zeros((0, 3)), np.zeros(len(COLUMNS))
        )
        self.noise_std = np.array(
            [
                self.scenario.sensor.noise.angle,
                self.scenario.sensor.noise.velocity,
                self.scenario.sensor.noise.pressure,
            ]
        )
        self.rng = np.random.default_rng(self.scenario.seed)
        self.log = np.full((self.rows, len(COLUMNS)), np.nan)
        self.row = 0
        self.step = 0

    def _noise(self, steps):
        if not self.noise_std.any():
            return np.zeros((0, 3))
        return self.rng.standard_normal((steps, 3)) * self.noise_std

    def run(self, progress=None):
        """Step to the end or to divergence; returns the Rollout."""
        m, d, cfg = self.model, self.data, self.cfg
        if self.backend == "native":
            run_steps, handles, callback = (
                native.run_steps,
                (m._address, d._address),
                native.act_dyn(),
            )
        else:
            run_steps, handles, callback = closed_loop.run_steps, (m, d), None
        status = RUNNING
        wall = 0.0
        with hydraulic_callback(callback):
            run_steps(  # zero steps: compiles (or loads) the native loop outside the timing
                *handles, d.qpos, d.qvel, d.act, d.ctrl, d.sensordata, d.time, self.step, 0,
                cfg, self.state, self.log, self.row,
            )  # fmt: skip
            while self.step < self.steps and status == RUNNING:
                steps = min(CHUNK_STEPS, self.steps - self.step)
                state = self.state._replace(noise=self._noise(steps))
                start = time.perf_counter()
                done, self.row, status = run_steps(
                    *handles, d.qpos, d.qvel, d.act, d.ctrl, d.sensordata, d.time, self.step,
                    steps, cfg, state, self.log, self.row,
                )  # fmt: skip
                wall += time.perf_counter() - start
                self.step += done
                if progress is not None:
                    progress(done)
        diverged = status != RUNNING
        reason = {
            NOT_FINITE: "the state is no longer finite",
            BEYOND_ANGLE: f"|hip angle| > metrics.divergence_angle = {cfg.divergence_angle} rad",
        }
        message = (
            f"diverged at t = {d.time:.4f} s ({reason[status]}); the trace is kept up to there"
            if diverged
            else "completed"
        )
        return Rollout(
            trace=self.log[: self.row].copy(),
            columns=COLUMNS,
            diverged=diverged,
            message=message,
            steps=self.step,
            wall_time=wall,
            backend=self.backend,
        )


def simulate(scenario, backend=None, progress=None):
    """Run a scenario to the end (or to divergence); returns its Rollout."""
    return ClosedLoop(scenario, backend).run(progress)
