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
from controllers.observer import ObserverGains, observer_step
from controllers.pid import PidGains, pid_current
from controllers.servo_model import ServoModel
from controllers.smc import SlidingModeGains, sliding_mode_current
from exo.references import Signal, evaluate

OBSERVER_SMC, SMC, PID, OPEN_LOOP = 0, 1, 2, 3
CONTROLLER_KINDS = {"observer-smc": OBSERVER_SMC, "smc": SMC, "pid": PID, "open-loop": OPEN_LOOP}

RUNNING, DIVERGED = 0, 1

COLUMNS = (
    "t",
    "theta",
    "theta_ref",
    "theta_measured",
    "theta_hat",
    "omega",
    "omega_ref",
    "pressure",
    "valve_current",
    "hip_torque",
)
(
    COL_T,
    COL_THETA,
    COL_THETA_REF,
    COL_THETA_MEASURED,
    COL_THETA_HAT,
    COL_OMEGA,
    COL_OMEGA_REF,
    COL_PRESSURE,
    COL_VALVE_CURRENT,
    COL_HIP_TORQUE,
) = range(len(COLUMNS))


class LoopConfig(NamedTuple):
    """Everything constant during a rollout: controller, reference and model addresses."""

    controller: int  # one of CONTROLLER_KINDS
    model: ServoModel  # the controller's nominal model
    smc: SlidingModeGains
    observer: ObserverGains
    pid: PidGains
    reference: Signal  # hip reference, rad
    current: Signal  # open-loop valve current, V
    valve_actuator: int  # ctrl index of the hydraulic actuator
    angle_sensor: int  # sensordata address of the delayed hip angle
    velocity_sensor: int  # ... delayed hip velocity
    torque_sensor: int  # ... delayed hip torque (a pressure transducer times Omega1*R)
    hip_qpos: int  # qpos address of the hip, for the log
    hip_qvel: int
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


def physics_step1(model, data):
    """MuJoCo's first half-step: positions, velocities, sensors at time t."""
    mujoco.mj_step1(model, data)


def physics_step2(model, data):
    """MuJoCo's second half-step: actuation (act_dyn), acceleration, integration."""
    mujoco.mj_step2(model, data)


@kernel
def control_step(t, step, sensordata, ctrl, cfg, state):
    """Compute and write the valve current at time t; return (theta_measured, theta_hat,
    reference, reference velocity)."""
    model = cfg.model
    angle = sensordata[cfg.angle_sensor]
    velocity = sensordata[cfg.velocity_sensor]
    pressure = sensordata[cfg.torque_sensor] / cfg.plant_displacement
    if state.noise.shape[0] > 0:
        angle += state.noise[step, 0]
        velocity += state.noise[step, 1]
        pressure += state.noise[step, 2]
    ref, ref1, ref2, ref3 = evaluate(cfg.reference, t)
    kind = cfg.controller
    estimate = state.estimate
    if kind == OBSERVER_SMC:
        theta_hat = estimate[0]
        current = sliding_mode_current(
            estimate[0], estimate[1], estimate[2], ref, ref1, ref2, ref3,
            model.inertia, 0.0, 0.0, model, cfg.smc,
        )  # fmt: skip
        observer_step(
            estimate, state.history, state.cursor, angle, current, model.inertia, 0.0, model,
            cfg.observer,
        )  # fmt: skip
    elif kind == SMC:
        theta_hat = angle
        current = sliding_mode_current(
            angle, velocity, pressure, ref, ref1, ref2, ref3, model.inertia, 0.0, 0.0, model,
            cfg.smc,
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
    return angle, theta_hat, ref, ref1


@kernel
def run_steps(
    model, data, qpos, qvel, act, ctrl, sensordata, t, first_step, steps, cfg, state, log, row
):
    """Run up to ``steps`` closed-loop steps from time t (s), logging every ``log_every``
    steps into ``log`` from ``row`` on.

    Returns (steps done, rows written, status); stops early as DIVERGED when the state is
    no longer finite or |theta| exceeds the divergence angle.
    """
    dt = cfg.timestep
    for k in range(steps):
        physics_step1(model, data)
        measured, theta_hat, ref, ref1 = control_step(t, k, sensordata, ctrl, cfg, state)
        theta = qpos[cfg.hip_qpos]
        omega = qvel[cfg.hip_qvel]
        pressure = act[cfg.pressure_act]
        if (first_step + k) % cfg.log_every == 0 and row < log.shape[0]:
            log[row, COL_T] = t
            log[row, COL_THETA] = theta
            log[row, COL_THETA_REF] = ref
            log[row, COL_THETA_MEASURED] = measured
            log[row, COL_THETA_HAT] = theta_hat
            log[row, COL_OMEGA] = omega
            log[row, COL_OMEGA_REF] = ref1
            log[row, COL_PRESSURE] = pressure
            log[row, COL_VALVE_CURRENT] = ctrl[cfg.valve_actuator]
            log[row, COL_HIP_TORQUE] = pressure * cfg.plant_displacement
            row += 1
        if not (math.isfinite(theta) and math.isfinite(omega) and math.isfinite(pressure)):
            return k, row, DIVERGED
        if abs(theta) > cfg.divergence_angle:
            return k, row, DIVERGED
        physics_step2(model, data)
        t += dt
    return steps, row, RUNNING
