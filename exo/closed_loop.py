"""One step of the closed loop, and the loop over many steps.

Data flows one way per step: MuJoCo's first half-step computes positions, velocities and
the (natively delayed) sensors at time t; the reference and the controller turn the late
measurements into a valve current in ``ctrl``; the second half-step integrates P_L
(act_dyn), applies the torque and advances to t + dt.

The same source runs as plain Python (the readable reference) and compiled by
:mod:`exo.native`, where ``physics_step1``/``physics_step2`` become direct calls into
MuJoCo and the whole loop runs without the GIL.
"""

import math
from typing import NamedTuple

import mujoco

from controllers.kernel import kernel
from controllers.load import LoadModel, hip_load
from controllers.observer import ObserverGains, observer_step
from controllers.pid import PidGains, pid_current
from controllers.servo_model import ServoModel
from controllers.smc import SlidingModeGains, sliding_mode_current
from exo.gait import ANKLE, HIP, HIP_MOMENT, KNEE, GaitReference, joint_reference
from exo.references import Signal, evaluate

OBSERVER_SMC, SMC, PID, OPEN_LOOP = 0, 1, 2, 3
CONTROLLER_KINDS = {"observer-smc": OBSERVER_SMC, "smc": SMC, "pid": PID, "open-loop": OPEN_LOOP}

RUNNING, NOT_FINITE, BEYOND_ANGLE = 0, 1, 2  # loop status; the last two: diverged

COLUMNS = (
    "t",  # s
    "theta",  # hip angle, rad
    "theta_ref",
    "theta_measured",  # the late (and noisy) measurement the controller sees
    "theta_hat",  # the angle the controller acts on: the observer's estimate, or measured
    "omega",  # hip velocity, rad/s
    "omega_ref",
    "pressure",  # load pressure P_L, Pa
    "valve_current",  # V
    "hip_torque",  # the servo's torque Omega1*R*P_L, N m
    "knee",  # rad
    "ankle",  # rad
    "knee_ref",
    "ankle_ref",
    "load_torque",  # the controller's model of the leg's load T_L, N m
    "wearer_torque",  # the wearer's own hip torque, N m
)
(
    COL_T, COL_THETA, COL_THETA_REF, COL_THETA_MEASURED, COL_THETA_HAT, COL_OMEGA, COL_OMEGA_REF,
    COL_PRESSURE, COL_VALVE_CURRENT, COL_HIP_TORQUE, COL_KNEE, COL_ANKLE, COL_KNEE_REF,
    COL_ANKLE_REF, COL_LOAD_TORQUE, COL_WEARER_TORQUE,
) = range(len(COLUMNS))  # fmt: skip


class LoopConfig(NamedTuple):
    """Everything constant during a rollout: controller, references and model addresses."""

    controller: int  # one of CONTROLLER_KINDS
    model: ServoModel  # the controller's nominal servo
    load: LoadModel  # the controller's nominal load
    smc: SlidingModeGains
    observer: ObserverGains
    pid: PidGains
    reference: Signal  # hip reference, rad (when not a gait)
    gait: GaitReference  # hip, knee, ankle references and wearer moment (when a gait)
    follows_gait: bool  # the hip reference is ``gait``'s
    current: Signal  # open-loop valve current, V
    valve_actuator: int  # ctrl index of the hydraulic actuator
    knee_actuator: int  # ctrl index of the wearer's knee servo; -1: none (the bench)
    ankle_actuator: int
    knee_lead: float  # s: the servo target leads by kv/kp * velocity (velocity feedforward)
    ankle_lead: float
    wearer_actuator: int  # ctrl index of the wearer's own hip torque; -1: none
    wearer_torque_gain: float  # N m per N m/kg of normative moment (fraction * body mass)
    angle_sensor: int  # sensordata address of the delayed hip angle
    velocity_sensor: int  # ... delayed hip velocity
    torque_sensor: int  # ... delayed hip torque (a pressure transducer times Omega1*R)
    hip_qpos: int  # qpos address of the hip, for the log
    hip_qvel: int
    knee_qpos: int  # -1: none
    ankle_qpos: int
    pressure_act: int  # act address of P_L
    plant_displacement: float  # the plant's Omega1*R, m^3/rad: hip torque per pressure
    timestep: float  # s
    log_every: int  # steps between log rows
    divergence_angle: float  # rad: |theta| beyond this stops the run as diverged


class LoopState(NamedTuple):
    """Mutable controller state, preallocated: nothing is allocated per step."""

    estimate: object  # float64[3]: observer angle, velocity, pressure
    history: object  # float64[n]: ring of past angle estimates
    cursor: object  # int64[1]
    integral: object  # float64[1]: PID error integral
    noise: object  # float64[steps, 3]: measurement noise per step (or empty)
    last: object  # float64[len(COLUMNS)]: this step's controller quantities, for the log


def physics_step1(model, data):
    """MuJoCo's first half-step: positions, velocities, sensors at time t."""
    mujoco.mj_step1(model, data)


def physics_step2(model, data):
    """MuJoCo's second half-step: actuation (act_dyn), acceleration, integration."""
    mujoco.mj_step2(model, data)


@kernel
def wearer_step(t, ctrl, cfg, knee, knee_velocity, ankle, ankle_velocity):
    """The wearer's part: knee and ankle servo targets (leading by kv/kp times the
    velocity) and the wearer's own hip torque (N m), which is returned."""
    if cfg.knee_actuator >= 0:
        ctrl[cfg.knee_actuator] = knee + cfg.knee_lead * knee_velocity
        ctrl[cfg.ankle_actuator] = ankle + cfg.ankle_lead * ankle_velocity
    wearer = 0.0
    if cfg.wearer_actuator >= 0 and cfg.follows_gait:
        wearer = cfg.wearer_torque_gain * joint_reference(cfg.gait, HIP_MOMENT, t)[0]
        ctrl[cfg.wearer_actuator] = wearer
    return wearer


@kernel
def control_step(t, step, sensordata, ctrl, cfg, state):
    """Compute and write the valve current (and the wearer's servo targets) at time t.

    The quantities the log wants from the controller go to ``state.last``.
    """
    angle = sensordata[cfg.angle_sensor]
    velocity = sensordata[cfg.velocity_sensor]
    pressure = sensordata[cfg.torque_sensor] / cfg.plant_displacement
    if state.noise.shape[0] > 0:
        angle += state.noise[step, 0]
        velocity += state.noise[step, 1]
        pressure += state.noise[step, 2]
    knee, knee1, knee2 = 0.0, 0.0, 0.0
    ankle, ankle1, ankle2 = 0.0, 0.0, 0.0
    if cfg.follows_gait:
        ref, ref1, ref2, ref3 = joint_reference(cfg.gait, HIP, t)
        knee, knee1, knee2, _ = joint_reference(cfg.gait, KNEE, t)
        ankle, ankle1, ankle2, _ = joint_reference(cfg.gait, ANKLE, t)
    else:
        ref, ref1, ref2, ref3 = evaluate(cfg.reference, t)
    wearer = wearer_step(t, ctrl, cfg, knee, knee1, ankle, ankle1)

    model = cfg.model
    estimate = state.estimate
    kind = cfg.controller
    load_torque = 0.0
    if kind == OBSERVER_SMC:
        theta_hat = estimate[0]
        inertia, load_torque, load_rate = hip_load(
            cfg.load, estimate[0], estimate[1], knee, knee1, knee2, ankle, ankle1, ankle2
        )
        current = sliding_mode_current(
            estimate[0], estimate[1], estimate[2], ref, ref1, ref2, ref3,
            inertia, load_torque, load_rate, model, cfg.smc,
        )  # fmt: skip
        observer_step(
            estimate, state.history, state.cursor, angle, current, inertia, load_torque, model,
            cfg.observer,
        )  # fmt: skip
    elif kind == SMC:
        theta_hat = angle
        inertia, load_torque, load_rate = hip_load(
            cfg.load, angle, velocity, knee, knee1, knee2, ankle, ankle1, ankle2
        )
        current = sliding_mode_current(
            angle, velocity, pressure, ref, ref1, ref2, ref3, inertia, load_torque, load_rate,
            model, cfg.smc,
        )  # fmt: skip
    elif kind == PID:
        theta_hat = angle
        current = pid_current(state.integral, angle, velocity, ref, ref1, cfg.pid)
    else:
        theta_hat = angle
        current = evaluate(cfg.current, t)[0]
    limit = model.max_valve_current
    current = min(max(current, -limit), limit)
    ctrl[cfg.valve_actuator] = current

    last = state.last
    last[COL_THETA_REF] = ref
    last[COL_THETA_MEASURED] = angle
    last[COL_THETA_HAT] = theta_hat
    last[COL_OMEGA_REF] = ref1
    last[COL_VALVE_CURRENT] = current
    last[COL_KNEE_REF] = knee
    last[COL_ANKLE_REF] = ankle
    last[COL_LOAD_TORQUE] = load_torque
    last[COL_WEARER_TORQUE] = wearer


@kernel
def run_steps(
    model, data, qpos, qvel, act, ctrl, sensordata, t, first_step, steps, cfg, state, log, row
):
    """Run up to ``steps`` closed-loop steps from time t (s), logging every ``log_every``
    steps into ``log`` (columns :data:`COLUMNS`) from ``row`` on.

    Returns (steps done, rows written, status); stops early, as NOT_FINITE or
    BEYOND_ANGLE, when the state is no longer finite or |theta| exceeds the divergence angle.
    """
    dt = cfg.timestep
    last = state.last
    for k in range(steps):
        physics_step1(model, data)
        control_step(t, k, sensordata, ctrl, cfg, state)
        theta = qpos[cfg.hip_qpos]
        omega = qvel[cfg.hip_qvel]
        pressure = act[cfg.pressure_act]
        if (first_step + k) % cfg.log_every == 0 and row < log.shape[0]:
            last[COL_T] = t
            last[COL_THETA] = theta
            last[COL_OMEGA] = omega
            last[COL_PRESSURE] = pressure
            last[COL_HIP_TORQUE] = pressure * cfg.plant_displacement
            if cfg.knee_qpos >= 0:
                last[COL_KNEE] = qpos[cfg.knee_qpos]
                last[COL_ANKLE] = qpos[cfg.ankle_qpos]
            for column in range(log.shape[1]):
                log[row, column] = last[column]
            row += 1
        if not (math.isfinite(theta) and math.isfinite(omega) and math.isfinite(pressure)):
            return k, row, NOT_FINITE
        if abs(theta) > cfg.divergence_angle:
            return k, row, BEYOND_ANGLE
        physics_step2(model, data)
        t += dt
    return steps, row, RUNNING
