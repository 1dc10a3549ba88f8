"""One step of the closed loop, and the loop over many steps.

Data flows one way per step: MuJoCo's first half-step computes positions, velocities and
the (natively delayed) sensors at time t; :func:`drive` turns the late measurements and
the reference into each hip's valve current in ``ctrl`` (and sets the wearer's servo
targets); the second half-step integrates the servos' states (act_dyn), applies the
torques and advances to t + dt.

The same source runs as plain Python (the readable reference) and compiled by
:mod:`exo.native`, where ``physics_step1``/``physics_step2`` become direct calls into
MuJoCo and the whole loop runs without the GIL.

A model is seen through its :class:`Layout`: arrays of addresses, one entry per hip servo,
per wearer servo, per wearer hip torque and per logged sensor, so a domain that lacks a
part simply has none of it. A trace row holds ``t``, then :data:`HIP_COLUMNS` for every
hip, two columns (angle and reference) for every wearer servo, and one per logged sensor.
"""

import math
from typing import NamedTuple

import mujoco

from controllers import registry
from controllers.kernel import kernel
from exo.gait import HIP_MOMENT, KNEE, joint_reference
from exo.references import Reference, leg_reference

RUNNING, NOT_FINITE, BEYOND_ANGLE = 0, 1, 2  # loop status; the last two: diverged

HIP_COLUMNS = (
    "theta",  # hip angle, rad
    "theta_ref",  # rad
    "theta_measured",  # the late (and noisy) measurement the controller sees, rad
    "theta_hat",  # the angle the controller acts on: the observer's estimate, or measured
    "omega",  # hip velocity, rad/s
    "omega_ref",  # rad/s
    "pressure",  # load pressure P_L, Pa
    "valve_current",  # the current applied to the valve, V
    "hip_torque",  # the servo's torque Omega1*R*P_L, N m
    "load_torque",  # the controller's model of the leg's load T_L, N m
    "wearer_torque",  # the wearer's own hip torque, N m
)
HIP_UNITS = ("rad", "rad", "rad", "rad", "rad/s", "rad/s", "Pa", "V", "N m", "N m", "N m")
(
    THETA, THETA_REF, THETA_MEASURED, THETA_HAT, OMEGA, OMEGA_REF, PRESSURE, VALVE_CURRENT,
    HIP_TORQUE, LOAD_TORQUE, WEARER_TORQUE,
) = range(len(HIP_COLUMNS))  # fmt: skip
HIP_WIDTH = len(HIP_COLUMNS)
SERVO_COLUMNS = 2  # a wearer servo's joint angle and its reference, rad


class Layout(NamedTuple):
    """Where the loop finds each part in a compiled model (int64 and float64 arrays)."""

    valve: object  # int64[H]: ctrl index of each hip's hydraulic actuator
    valve_limit: object  # float64[H]: the plant's valve current limit, V
    pressure_act: object  # int64[H]: act address of each hip's load pressure P_L
    displacement: object  # float64[H]: the plant's Omega1*R, m^3/rad (torque per pressure)
    angle_sensor: object  # int64[H]: sensordata address of the delayed hip angle
    velocity_sensor: object  # int64[H]: ... the delayed hip velocity
    torque_sensor: object  # int64[H]: ... the delayed hip torque (pressure times Omega1*R)
    hip_qpos: object  # int64[H]
    hip_qvel: object  # int64[H]
    servo_ctrl: object  # int64[S]: ctrl index of each wearer servo (knee, ankle)
    servo_joint: object  # int64[S]: its gait joint (exo.gait.KNEE or ANKLE)
    servo_hip: object  # int64[S]: the hip whose leg it is on
    servo_lead: object  # float64[S]: kv/kp, s: the target leads by that times the velocity
    servo_qpos: object  # int64[S]
    wearer_ctrl: object  # int64[W]: ctrl index of a wearer hip torque
    wearer_hip: object  # int64[W]: the hip it acts on
    wearer_gain: float  # N m per N m/kg of normative moment (fraction * body mass)
    gauge_sensor: object  # int64[G]: sensordata addresses logged as they are
    columns: int  # trace columns: 1 + H*len(HIP_COLUMNS) + S*SERVO_COLUMNS + G


class LoopConfig(NamedTuple):
    """Everything constant during a rollout."""

    controllers: tuple  # each hip's controller gains (NamedTuples of the controller's type)
    reference: Reference
    layout: Layout
    timestep: float  # s
    log_every: int  # steps between log rows
    divergence_angle: float  # rad: |theta| beyond this stops the run as diverged


class LoopState(NamedTuple):
    """Mutable state, preallocated: nothing is allocated per step."""

    controllers: tuple  # one controller state per hip
    noise: object  # float64[steps, H, 3]: measurement noise per step (or shape [0, H, 3])
    last: object  # float64[columns]: this step's trace row, as far as it is known


def physics_step1(model, data):
    """MuJoCo's first half-step: positions, velocities, sensors at time t."""
    mujoco.mj_step1(model, data)


def physics_step2(model, data):
    """MuJoCo's second half-step: actuation (act_dyn), acceleration, integration."""
    mujoco.mj_step2(model, data)


@kernel
def hip_column(hip, quantity):
    """Trace column of one of a hip's HIP_COLUMNS."""
    return 1 + hip * HIP_WIDTH + quantity


@kernel
def measured(sensordata, layout, hip, noise):
    """The late (angle rad, velocity rad/s, load pressure Pa) the controller of ``hip``
    sees, with ``noise`` (3 values) added."""
    angle = sensordata[layout.angle_sensor[hip]] + noise[0]
    velocity = sensordata[layout.velocity_sensor[hip]] + noise[1]
    pressure = sensordata[layout.torque_sensor[hip]] / layout.displacement[hip] + noise[2]
    return angle, velocity, pressure


@kernel
def drive_wearer(t, ctrl, reference, layout, hip, pose, last):
    """The wearer's part of the leg of ``hip`` at t: knee and ankle servo targets from the
    leg's ``pose`` (leading by kv/kp times the velocity) and the wearer's own hip torque;
    their references go to ``last``."""
    if not reference.periodic:
        return
    first_servo = 1 + layout.valve.shape[0] * HIP_WIDTH
    for servo in range(layout.servo_ctrl.shape[0]):
        if layout.servo_hip[servo] != hip:
            continue
        offset = 0 if layout.servo_joint[servo] == KNEE else 3
        angle = pose[offset]
        ctrl[layout.servo_ctrl[servo]] = angle + layout.servo_lead[servo] * pose[offset + 1]
        last[first_servo + SERVO_COLUMNS * servo + 1] = angle
    for wearer in range(layout.wearer_ctrl.shape[0]):
        if layout.wearer_hip[wearer] == hip:
            torque = layout.wearer_gain * joint_reference(reference.gait, HIP_MOMENT, t)[0]
            ctrl[layout.wearer_ctrl[wearer]] = torque
            last[hip_column(hip, WEARER_TORQUE)] = torque


@kernel
def drive(t, step, sensordata, ctrl, cfg, state):
    """Write every hip's valve current (and the wearer's servo targets) at time t; the
    controller's quantities for the log go to ``state.last``."""
    layout = cfg.layout
    last = state.last
    for hip in range(layout.valve.shape[0]):
        reference, pose = leg_reference(cfg.reference, t)
        drive_wearer(t, ctrl, cfg.reference, layout, hip, pose, last)
        noise = (0.0, 0.0, 0.0)
        if state.noise.shape[0] > 0:
            noise = (
                state.noise[step, hip, 0],
                state.noise[step, hip, 1],
                state.noise[step, hip, 2],
            )
        late = measured(sensordata, layout, hip, noise)
        current, theta_hat, load_torque = registry.step(
            cfg.controllers[hip], state.controllers[hip], t, late, reference, pose
        )
        limit = layout.valve_limit[hip]
        current = min(max(current, -limit), limit)
        ctrl[layout.valve[hip]] = current
        last[hip_column(hip, THETA_REF)] = reference[0]
        last[hip_column(hip, THETA_MEASURED)] = late[0]
        last[hip_column(hip, THETA_HAT)] = theta_hat
        last[hip_column(hip, OMEGA_REF)] = reference[1]
        last[hip_column(hip, VALVE_CURRENT)] = current
        last[hip_column(hip, LOAD_TORQUE)] = load_torque


@kernel
def record(t, qpos, qvel, act, sensordata, layout, last):
    """Complete ``last`` with the plant's state at t: the trace row."""
    last[0] = t
    for hip in range(layout.valve.shape[0]):
        pressure = act[layout.pressure_act[hip]]
        last[hip_column(hip, THETA)] = qpos[layout.hip_qpos[hip]]
        last[hip_column(hip, OMEGA)] = qvel[layout.hip_qvel[hip]]
        last[hip_column(hip, PRESSURE)] = pressure
        last[hip_column(hip, HIP_TORQUE)] = pressure * layout.displacement[hip]
    first_servo = 1 + layout.valve.shape[0] * HIP_WIDTH
    for servo in range(layout.servo_qpos.shape[0]):
        last[first_servo + SERVO_COLUMNS * servo] = qpos[layout.servo_qpos[servo]]
    first_gauge = first_servo + SERVO_COLUMNS * layout.servo_qpos.shape[0]
    for gauge in range(layout.gauge_sensor.shape[0]):
        last[first_gauge + gauge] = sensordata[layout.gauge_sensor[gauge]]


@kernel
def status(qpos, qvel, act, layout, divergence_angle):
    """RUNNING, or why the run diverged: NOT_FINITE or BEYOND_ANGLE."""
    for hip in range(layout.valve.shape[0]):
        theta = qpos[layout.hip_qpos[hip]]
        finite = math.isfinite(theta) and math.isfinite(qvel[layout.hip_qvel[hip]])
        if not (finite and math.isfinite(act[layout.pressure_act[hip]])):
            return NOT_FINITE
        if abs(theta) > divergence_angle:
            return BEYOND_ANGLE
    return RUNNING


@kernel
def run_steps(
    model, data, qpos, qvel, act, ctrl, sensordata, t, first_step, steps, cfg, state, log, row
):
    """Run up to ``steps`` closed-loop steps from time t (s), logging every ``log_every``
    steps into ``log`` from ``row`` on.

    Returns (steps done, rows written, status); stops early, as NOT_FINITE or
    BEYOND_ANGLE, when the state is no longer finite or a hip's |theta| exceeds the
    divergence angle.
    """
    dt = cfg.timestep
    layout = cfg.layout
    last = state.last
    for k in range(steps):
        physics_step1(model, data)
        drive(t, k, sensordata, ctrl, cfg, state)
        if (first_step + k) % cfg.log_every == 0 and row < log.shape[0]:
            record(t, qpos, qvel, act, sensordata, layout, last)
            for column in range(log.shape[1]):
                log[row, column] = last[column]
            row += 1
        condition = status(qpos, qvel, act, layout, cfg.divergence_angle)
        if condition != RUNNING:
            return k, row, condition
        physics_step2(model, data)
        t += dt
    return steps, row, RUNNING
