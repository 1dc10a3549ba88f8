"""One step of the closed loop, and the loop over many steps.

Data flows one way per step: MuJoCo's first half-step computes positions, velocities and
the (natively delayed) sensors at time t; the references, the wearer and each hip's
controller turn the late measurements into the valve currents in ``ctrl``; the second
half-step integrates the servos' states (act_dyn), applies the torques and advances to
t + dt.

The same source runs as plain Python (the readable reference) and compiled by
:mod:`exo.sim.native`, where ``physics_step1``/``physics_step2`` become direct calls into
MuJoCo and the whole loop runs without the GIL.

A model is seen through its :class:`Layout`: arrays of addresses, one entry per hip servo,
per wearer servo, per wearer hip torque and per logged sensor, so a domain that lacks a
part simply has none of it. A trace row holds ``t``, then :data:`HIP_COLUMNS` for every
hip, two columns (angle and reference) for every wearer servo, one per logged sensor, and
the two chamber pressures P1 and P2 (Pa) of every two-chamber servo and their late
measurements. A two-chamber servo's chamber transducers are the delayed ``actuatorfrc``
sensors of two force-free gauge actuators (:func:`exo.sim.domains.parts.add_chamber_gauges`)
whose ``ctrl`` the loop sets to P1 and P2 every step.
"""

import math
from typing import NamedTuple

import mujoco

from exo.controllers import registry
from exo.core.kernel import kernel
from exo.physics.gait import KNEE, hip_moment
from exo.sim.references import Reference, leg_reference

RUNNING, NOT_FINITE, BEYOND_ANGLE = 0, 1, 2  # loop status; the last two: diverged

HIP_COLUMNS = (
    "theta",  # hip angle, rad
    "theta_ref",  # rad
    "theta_measured",  # the late (and noisy) measurement the controller sees, rad
    "theta_hat",  # the angle the controller acts on: the observer's estimate, or measured
    "omega",  # hip velocity, rad/s
    "omega_ref",  # rad/s
    "pressure",  # load pressure P_L, Pa
    "pressure_measured",  # the late (and noisy) load pressure the controller sees, Pa
    "valve_current",  # the current applied to the valve, V
    "hip_torque",  # the servo's torque Omega1*R*P_L, N m
    "load_torque",  # the controller's model of the leg's load T_L, N m
    "wearer_torque",  # the wearer's own hip torque, N m
)
HIP_UNITS = ("rad", "rad", "rad", "rad", "rad/s", "rad/s", "Pa", "Pa", "V", "N m", "N m", "N m")
(
    THETA, THETA_REF, THETA_MEASURED, THETA_HAT, OMEGA, OMEGA_REF, PRESSURE, PRESSURE_MEASURED,
    VALVE_CURRENT, HIP_TORQUE, LOAD_TORQUE, WEARER_TORQUE,
) = range(len(HIP_COLUMNS))  # fmt: skip
HIP_WIDTH = len(HIP_COLUMNS)
SERVO_COLUMNS = 2  # a wearer servo's joint angle and its reference, rad


# Rows of Layout.index (int64) and Layout.value (float64), and how many entries each uses.
(
    VALVE, PRESSURE_ACT, ANGLE_SENSOR, VELOCITY_SENSOR, TORQUE_SENSOR, HIP_QPOS, HIP_QVEL,
    SERVO_CTRL, SERVO_JOINT, SERVO_HIP, SERVO_QPOS, WEARER_CTRL, WEARER_HIP, GAUGE_SENSOR,
    CHAMBER_ACT, CHAMBER_HIP, CHAMBER_GAUGE, CHAMBER_SENSOR,
) = range(18)  # fmt: skip
VALVE_LIMIT, DISPLACEMENT, SERVO_LEAD = range(3)
HIP_ROWS = (VALVE, PRESSURE_ACT, ANGLE_SENSOR, VELOCITY_SENSOR, TORQUE_SENSOR, HIP_QPOS, HIP_QVEL)
SERVO_ROWS = (SERVO_CTRL, SERVO_JOINT, SERVO_HIP, SERVO_QPOS)


class Layout(NamedTuple):
    """Where the loop finds each part in a compiled model.

    Two arrays hold every address and value, one row per kind of entry and one column per
    part (the rows above): a hip servo's ``index[VALVE, hip]`` is its ctrl index,
    ``index[PRESSURE_ACT, hip]`` the act address of its P_L, ``index[ANGLE_SENSOR, hip]``
    (and VELOCITY, TORQUE) the sensordata address of its delayed sensors, HIP_QPOS and
    HIP_QVEL its joint's; a wearer servo's SERVO_CTRL, SERVO_JOINT (exo.physics.gait.KNEE or ANKLE),
    SERVO_HIP (the leg it is on) and SERVO_QPOS; a wearer hip torque's WEARER_CTRL and
    WEARER_HIP; a logged sensor's GAUGE_SENSOR; a two-chamber servo's CHAMBER_ACT (the act
    address of P2), CHAMBER_HIP, CHAMBER_GAUGE (the ctrl index of its P1 gauge, P2's the
    next) and CHAMBER_SENSOR (the sensordata address of P1's late reading, P2's the next);
    every hip's servo is two-chamber or none is. ``value[VALVE_LIMIT, hip]`` is the plant's
    valve limit (V), ``value[DISPLACEMENT, hip]`` its Omega1*R (m^3/rad),
    ``value[SERVO_LEAD, servo]`` how far (s) a servo's target leads its reference. (Two
    arrays, not one per row: the compiled loop passes them by reference count, which costs
    per array.)
    """

    index: object  # int64[18, width]
    value: object  # float64[3, width]
    hips: int
    servos: int
    wearers: int
    gauges: int
    chambers: int
    wearer_gain: float  # N m per N m/kg of normative moment (fraction * body mass)
    chamber_eta: float  # Omega2/Omega1 of the plant: P1 = P_L + eta*P2
    columns: int  # trace columns: 1 + hips*HIP_WIDTH + servos*SERVO_COLUMNS + gauges + 4*chambers

    def entries(self, row, values=False):
        """The used entries of an index row (or, with ``values``, of a value row)."""
        if values:
            count = self.servos if row == SERVO_LEAD else self.hips
            return self.value[row, :count]
        counts = {WEARER_CTRL: self.wearers, WEARER_HIP: self.wearers,
                  GAUGE_SENSOR: self.gauges, CHAMBER_ACT: self.chambers,
                  CHAMBER_HIP: self.chambers, CHAMBER_GAUGE: self.chambers,
                  CHAMBER_SENSOR: self.chambers}  # fmt: skip
        count = self.servos if row in SERVO_ROWS else counts.get(row, self.hips)
        return self.index[row, :count]


class LoopConfig(NamedTuple):
    """Everything constant during a rollout."""

    controllers: tuple  # each hip's controller gains (NamedTuples of the controller's type)
    reference: Reference
    layout: Layout
    timestep: float  # s, of the physics
    control_every: int  # physics steps per control period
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
    index = layout.index
    angle = sensordata[index[ANGLE_SENSOR, hip]] + noise[0]
    velocity = sensordata[index[VELOCITY_SENSOR, hip]] + noise[1]
    pressure = sensordata[index[TORQUE_SENSOR, hip]] / layout.value[DISPLACEMENT, hip] + noise[2]
    return angle, velocity, pressure


@kernel
def chamber_measured(sensordata, layout, hip):
    """The late chamber pressures (P1, P2) in Pa the controller of ``hip`` sees: NaN where
    the servo has no chambers."""
    if layout.chambers == 0:
        return math.nan, math.nan
    address = layout.index[CHAMBER_SENSOR, hip]
    return sensordata[address], sensordata[address + 1]


@kernel
def set_chamber_gauges(act, ctrl, layout):
    """Hand each two-chamber servo's P1 and P2 (Pa) to its gauges, which MuJoCo delays."""
    index = layout.index
    for chamber in range(layout.chambers):
        chamber_2 = act[index[CHAMBER_ACT, chamber]]
        pressure = act[index[PRESSURE_ACT, index[CHAMBER_HIP, chamber]]]
        ctrl[index[CHAMBER_GAUGE, chamber]] = pressure + layout.chamber_eta * chamber_2
        ctrl[index[CHAMBER_GAUGE, chamber] + 1] = chamber_2


@kernel
def record(t, qpos, qvel, act, sensordata, layout, last):
    """Complete ``last`` with the plant's state at t: the trace row."""
    index = layout.index
    last[0] = t
    for hip in range(layout.hips):
        pressure = act[index[PRESSURE_ACT, hip]]
        last[hip_column(hip, THETA)] = qpos[index[HIP_QPOS, hip]]
        last[hip_column(hip, OMEGA)] = qvel[index[HIP_QVEL, hip]]
        last[hip_column(hip, PRESSURE)] = pressure
        last[hip_column(hip, HIP_TORQUE)] = pressure * layout.value[DISPLACEMENT, hip]
    first_servo = 1 + layout.hips * HIP_WIDTH
    for servo in range(layout.servos):
        last[first_servo + SERVO_COLUMNS * servo] = qpos[index[SERVO_QPOS, servo]]
    first_gauge = first_servo + SERVO_COLUMNS * layout.servos
    for gauge in range(layout.gauges):
        last[first_gauge + gauge] = sensordata[index[GAUGE_SENSOR, gauge]]
    first_chamber = first_gauge + layout.gauges
    for chamber in range(layout.chambers):
        chamber_2 = act[index[CHAMBER_ACT, chamber]]
        pressure = act[index[PRESSURE_ACT, index[CHAMBER_HIP, chamber]]]
        last[first_chamber + 4 * chamber] = pressure + layout.chamber_eta * chamber_2
        last[first_chamber + 4 * chamber + 1] = chamber_2


@kernel
def status(qpos, qvel, act, layout, divergence_angle):
    """RUNNING, or why the run diverged: NOT_FINITE or BEYOND_ANGLE."""
    for hip in range(layout.hips):
        theta = qpos[layout.index[HIP_QPOS, hip]]
        finite = math.isfinite(theta) and math.isfinite(qvel[layout.index[HIP_QVEL, hip]])
        if not (finite and math.isfinite(act[layout.index[PRESSURE_ACT, hip]])):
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

    Each step, for every hip: the leg's reference; the wearer's knee and ankle servo
    targets from its pose (each leading by its SERVO_LEAD times the velocity) and the
    wearer's own hip torque, when the reference is periodic; then, every ``control_every``
    steps, the late measurements and the controller's valve current, clamped to the plant's
    valve. The references and the controller's quantities go to ``state.last``, the trace
    row. (One function: the compiled loop pays for every call that passes the
    configuration.)

    Returns (steps done, rows written, status); stops early, as NOT_FINITE or
    BEYOND_ANGLE, when the state is no longer finite or a hip's |theta| exceeds the
    divergence angle.
    """
    dt = cfg.timestep
    layout = cfg.layout
    index = layout.index
    last = state.last
    first_servo = 1 + layout.hips * HIP_WIDTH
    first_chamber = first_servo + SERVO_COLUMNS * layout.servos + layout.gauges
    to_control = -first_step % cfg.control_every  # steps until the next control, log row
    to_log = -first_step % cfg.log_every
    for k in range(steps):
        physics_step1(model, data)
        set_chamber_gauges(act, ctrl, layout)
        for hip in range(layout.hips):
            reference, pose = leg_reference(cfg.reference, hip, t)
            if cfg.reference.periodic:
                for servo in range(layout.servos):
                    if index[SERVO_HIP, servo] == hip:
                        offset = 0 if index[SERVO_JOINT, servo] == KNEE else 3
                        lead = layout.value[SERVO_LEAD, servo]
                        ctrl[index[SERVO_CTRL, servo]] = pose[offset] + lead * pose[offset + 1]
                        last[first_servo + SERVO_COLUMNS * servo + 1] = pose[offset]
                for wearer in range(layout.wearers):
                    if index[WEARER_HIP, wearer] == hip:
                        moment = hip_moment(cfg.reference.gait, t, cfg.reference.lags[hip])
                        ctrl[index[WEARER_CTRL, wearer]] = layout.wearer_gain * moment
                        last[hip_column(hip, WEARER_TORQUE)] = layout.wearer_gain * moment
            if to_control != 0:
                continue
            noise = (0.0, 0.0, 0.0)
            if state.noise.shape[0] > 0:
                noise = (
                    state.noise[k, hip, 0],
                    state.noise[k, hip, 1],
                    state.noise[k, hip, 2],
                )
            angle, velocity, pressure = measured(sensordata, layout, hip, noise)
            chamber_1, chamber_2 = chamber_measured(sensordata, layout, hip)
            late = (angle, velocity, pressure, chamber_1, chamber_2)
            current, theta_hat, load_torque = registry.step(
                cfg.controllers[hip], state.controllers[hip], t, late, reference, pose
            )
            limit = layout.value[VALVE_LIMIT, hip]
            current = min(max(current, -limit), limit)
            ctrl[index[VALVE, hip]] = current
            last[hip_column(hip, THETA_REF)] = reference[0]
            last[hip_column(hip, THETA_MEASURED)] = late[0]
            last[hip_column(hip, PRESSURE_MEASURED)] = late[2]
            last[hip_column(hip, THETA_HAT)] = theta_hat
            last[hip_column(hip, OMEGA_REF)] = reference[1]
            last[hip_column(hip, VALVE_CURRENT)] = current
            last[hip_column(hip, LOAD_TORQUE)] = load_torque
            if layout.chambers > 0:
                last[first_chamber + 4 * hip + 2] = chamber_1
                last[first_chamber + 4 * hip + 3] = chamber_2
        to_control = cfg.control_every - 1 if to_control == 0 else to_control - 1
        if to_log == 0 and row < log.shape[0]:
            record(t, qpos, qvel, act, sensordata, layout, last)
            for column in range(log.shape[1]):
                log[row, column] = last[column]
            row += 1
        to_log = cfg.log_every - 1 if to_log == 0 else to_log - 1
        condition = status(qpos, qvel, act, layout, cfg.divergence_angle)
        if condition != RUNNING:
            return k, row, condition
        physics_step2(model, data)
        t += dt
    return steps, row, RUNNING
