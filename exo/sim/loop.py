"""One step of the closed loop, and the loop over many steps.

Data flows one way per step: MuJoCo's first half-step computes positions, velocities and
the (natively delayed) sensors at time t; the references, the wearer and each servo's
controller turn the late measurements into the valve currents in ``ctrl``; the second
half-step integrates the servos' states (act_dyn), applies the torques and advances to
t + dt.

The same source runs as plain Python (the readable reference) and compiled by
:mod:`exo.sim.native`, where ``physics_step1``/``physics_step2`` become direct calls into
MuJoCo and the whole loop runs without the GIL.

A model is seen through its :class:`Layout`: arrays of addresses, one entry per hydraulic
servo (each drives one joint of its own leg: servo k is on leg k), per wearer joint (a
position servo on the reference), per wearer torque and per logged sensor, so a domain that
lacks a part simply has none of it. A trace row holds ``t``, then :data:`SERVO_COLUMNS` for
every servo, two columns (angle and reference) for every wearer joint, one per logged
sensor, and the two chamber pressures P1 and P2 (Pa) of every two-chamber servo and their
late measurements. A two-chamber servo's chamber transducers are the delayed
``actuatorfrc`` sensors of two force-free gauge actuators
(:func:`exo.sim.domains.parts.add_chamber_gauges`) whose ``ctrl`` the loop sets to P1 and P2
every step.
"""

import math
from typing import NamedTuple

import mujoco

from exo.controllers import registry
from exo.core.kernel import kernel
from exo.physics.gait import HIP_MOMENT, leg_gait
from exo.sim.references import Reference, leg_reference

RUNNING, NOT_FINITE, BEYOND_ANGLE = 0, 1, 2  # loop status; the last two: diverged

SERVO_COLUMNS = (  # each servo's quantities, named as a hip's (a domain may name its own)
    "theta",  # the driven joint's angle, rad
    "theta_ref",  # rad
    "theta_measured",  # the late (and noisy) measurement the controller sees, rad
    "theta_hat",  # the angle the controller acts on: the observer's estimate, or measured
    "omega",  # the joint's velocity, rad/s
    "omega_ref",  # rad/s
    "pressure",  # load pressure P_L, Pa
    "pressure_measured",  # the late (and noisy) load pressure the controller sees, Pa
    "valve_current",  # the current applied to the valve, V
    "hip_torque",  # the servo's torque Omega1*R*P_L, N m
    "load_torque",  # the controller's model of the leg's load T_L, N m
    "wearer_torque",  # the wearer's own torque on the joint, N m
)
SERVO_UNITS = ("rad", "rad", "rad", "rad", "rad/s", "rad/s", "Pa", "Pa", "V", "N m", "N m", "N m")
(
    THETA, THETA_REF, THETA_MEASURED, THETA_HAT, OMEGA, OMEGA_REF, PRESSURE, PRESSURE_MEASURED,
    VALVE_CURRENT, SERVO_TORQUE, LOAD_TORQUE, WEARER_TORQUE,
) = range(len(SERVO_COLUMNS))  # fmt: skip
SERVO_WIDTH = len(SERVO_COLUMNS)
WEARER_JOINT_COLUMNS = 2  # a wearer joint's angle and its reference, rad


# Rows of Layout.index (int64) and Layout.value (float64), and how many entries each uses.
(
    VALVE, PRESSURE_ACT, ANGLE_SENSOR, VELOCITY_SENSOR, TORQUE_SENSOR, SERVO_QPOS, SERVO_QVEL,
    SERVO_JOINT, JOINT_CTRL, JOINT_GAIT, JOINT_LEG, JOINT_QPOS, WEARER_CTRL, WEARER_SERVO,
    GAUGE_SENSOR, CHAMBER_ACT, CHAMBER_SERVO, CHAMBER_GAUGE, CHAMBER_SENSOR, WEARER_MOMENT,
) = range(20)  # fmt: skip
VALVE_LIMIT, DISPLACEMENT, JOINT_LEAD, WEARER_GAIN = range(4)
SERVO_ROWS = (
    VALVE, PRESSURE_ACT, ANGLE_SENSOR, VELOCITY_SENSOR, TORQUE_SENSOR, SERVO_QPOS, SERVO_QVEL,
    SERVO_JOINT,
)  # fmt: skip
JOINT_ROWS = (JOINT_CTRL, JOINT_GAIT, JOINT_LEG, JOINT_QPOS)


class Layout(NamedTuple):
    """Where the loop finds each part in a compiled model.

    Two arrays hold every address and value, one row per kind of entry and one column per
    part (the rows above): a hydraulic servo's ``index[VALVE, servo]`` is its ctrl index,
    ``index[PRESSURE_ACT, servo]`` the act address of its P_L, ``index[ANGLE_SENSOR,
    servo]`` (and VELOCITY, TORQUE) the sensordata address of its delayed sensors,
    SERVO_QPOS and SERVO_QVEL its joint's, SERVO_JOINT which joint of its leg it drives
    (exo.core.load.HIP, KNEE or ANKLE); a wearer joint's JOINT_CTRL, JOINT_GAIT (the same
    HIP, KNEE or ANKLE), JOINT_LEG (the leg it is on) and JOINT_QPOS; a wearer torque's
    WEARER_CTRL, WEARER_SERVO (the leg it is on) and WEARER_MOMENT (which normative moment
    it applies: exo.physics.gait.HIP_MOMENT, KNEE_MOMENT or ANKLE_MOMENT, with
    ``value[WEARER_GAIN, wearer]`` N m per N m/kg); a logged sensor's GAUGE_SENSOR; a
    two-chamber servo's
    CHAMBER_ACT (the act address of P2), CHAMBER_SERVO, CHAMBER_GAUGE (the ctrl index of its
    P1 gauge, P2's the next) and CHAMBER_SENSOR (the sensordata address of P1's late
    reading, P2's the next); every servo is two-chamber or none is.
    ``value[VALVE_LIMIT, servo]`` is the plant's valve limit (V), ``value[DISPLACEMENT,
    servo]`` its Omega1*R (m^3/rad), ``value[JOINT_LEAD, joint]`` how far (s) a wearer
    joint's target leads its reference. (Two arrays, not one per row: the compiled loop
    passes them by reference count, which costs per array.)
    """

    index: object  # int64[20, width]
    value: object  # float64[4, width]
    servos: int
    wearer_joints: int
    wearers: int
    gauges: int
    chambers: int
    chamber_eta: float  # Omega2/Omega1 of the plant: P1 = P_L + eta*P2
    columns: int  # trace columns: 1 + servos*SERVO_WIDTH + wearer_joints*2 + gauges + 4*chambers

    def entries(self, row, values=False):
        """The used entries of an index row (or, with ``values``, of a value row)."""
        if values:
            counts = {JOINT_LEAD: self.wearer_joints, WEARER_GAIN: self.wearers}
            return self.value[row, : counts.get(row, self.servos)]
        counts = {WEARER_CTRL: self.wearers, WEARER_SERVO: self.wearers,
                  WEARER_MOMENT: self.wearers,
                  GAUGE_SENSOR: self.gauges, CHAMBER_ACT: self.chambers,
                  CHAMBER_SERVO: self.chambers, CHAMBER_GAUGE: self.chambers,
                  CHAMBER_SENSOR: self.chambers}  # fmt: skip
        count = self.wearer_joints if row in JOINT_ROWS else counts.get(row, self.servos)
        return self.index[row, :count]


class LoopConfig(NamedTuple):
    """Everything constant during a rollout."""

    controllers: tuple  # each servo's controller gains (NamedTuples of the controller's type)
    reference: Reference
    layout: Layout
    timestep: float  # s, of the physics
    control_every: int  # physics steps per control period
    log_every: int  # steps between log rows
    divergence_angle: float  # rad: |theta| beyond this stops the run as diverged


class LoopState(NamedTuple):
    """Mutable state, preallocated: nothing is allocated per step."""

    controllers: tuple  # one controller state per servo
    noise: object  # float64[steps, S, 3 or 5]: measurement noise per step (or [0, S, 3 or 5])
    last: object  # float64[columns]: this step's trace row, as far as it is known


def physics_step1(model, data):
    """MuJoCo's first half-step: positions, velocities, sensors at time t."""
    mujoco.mj_step1(model, data)


def physics_step2(model, data):
    """MuJoCo's second half-step: actuation (act_dyn), acceleration, integration."""
    mujoco.mj_step2(model, data)


@kernel
def servo_column(servo, quantity):
    """Trace column of one of a servo's SERVO_COLUMNS."""
    return 1 + servo * SERVO_WIDTH + quantity


@kernel
def wearer_joint_target(pose, layout, joint):
    """The position-servo target of a wearer joint, rad: its reference in ``pose`` (the
    leg's (q, q', q'', q''') per joint) leading by its JOINT_LEAD times the velocity."""
    reference = pose[layout.index[JOINT_GAIT, joint]]
    return reference[0] + layout.value[JOINT_LEAD, joint] * reference[1]


@kernel
def measured(sensordata, layout, servo, noise):
    """The late (angle rad, velocity rad/s, load pressure Pa) the controller of ``servo``
    sees, with ``noise`` (3 values) added."""
    index = layout.index
    angle = sensordata[index[ANGLE_SENSOR, servo]] + noise[0]
    velocity = sensordata[index[VELOCITY_SENSOR, servo]] + noise[1]
    pressure = (
        sensordata[index[TORQUE_SENSOR, servo]] / layout.value[DISPLACEMENT, servo] + noise[2]
    )
    return angle, velocity, pressure


@kernel
def chamber_measured(sensordata, layout, servo, noise):
    """The late chamber pressures (P1, P2) in Pa the controller of ``servo`` sees, with
    ``noise`` (the 4th and 5th of 5 values) added: NaN where the servo has no chambers."""
    if layout.chambers == 0:
        return math.nan, math.nan
    address = layout.index[CHAMBER_SENSOR, servo]
    return sensordata[address] + noise[3], sensordata[address + 1] + noise[4]


@kernel
def set_chamber_gauges(act, ctrl, layout):
    """Hand each two-chamber servo's P1 and P2 (Pa) to its gauges, which MuJoCo delays."""
    index = layout.index
    for chamber in range(layout.chambers):
        chamber_2 = act[index[CHAMBER_ACT, chamber]]
        pressure = act[index[PRESSURE_ACT, index[CHAMBER_SERVO, chamber]]]
        ctrl[index[CHAMBER_GAUGE, chamber]] = pressure + layout.chamber_eta * chamber_2
        ctrl[index[CHAMBER_GAUGE, chamber] + 1] = chamber_2


@kernel
def record(t, qpos, qvel, act, sensordata, layout, last):
    """Complete ``last`` with the plant's state at t: the trace row."""
    index = layout.index
    last[0] = t
    for servo in range(layout.servos):
        pressure = act[index[PRESSURE_ACT, servo]]
        last[servo_column(servo, THETA)] = qpos[index[SERVO_QPOS, servo]]
        last[servo_column(servo, OMEGA)] = qvel[index[SERVO_QVEL, servo]]
        last[servo_column(servo, PRESSURE)] = pressure
        last[servo_column(servo, SERVO_TORQUE)] = pressure * layout.value[DISPLACEMENT, servo]
    first_joint = 1 + layout.servos * SERVO_WIDTH
    for joint in range(layout.wearer_joints):
        last[first_joint + WEARER_JOINT_COLUMNS * joint] = qpos[index[JOINT_QPOS, joint]]
    first_gauge = first_joint + WEARER_JOINT_COLUMNS * layout.wearer_joints
    for gauge in range(layout.gauges):
        last[first_gauge + gauge] = sensordata[index[GAUGE_SENSOR, gauge]]
    first_chamber = first_gauge + layout.gauges
    for chamber in range(layout.chambers):
        chamber_2 = act[index[CHAMBER_ACT, chamber]]
        pressure = act[index[PRESSURE_ACT, index[CHAMBER_SERVO, chamber]]]
        last[first_chamber + 4 * chamber] = pressure + layout.chamber_eta * chamber_2
        last[first_chamber + 4 * chamber + 1] = chamber_2


@kernel
def status(qpos, qvel, act, layout, divergence_angle):
    """RUNNING, or why the run diverged: NOT_FINITE or BEYOND_ANGLE."""
    for servo in range(layout.servos):
        theta = qpos[layout.index[SERVO_QPOS, servo]]
        finite = math.isfinite(theta) and math.isfinite(qvel[layout.index[SERVO_QVEL, servo]])
        if not (finite and math.isfinite(act[layout.index[PRESSURE_ACT, servo]])):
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

    Each step, for every servo: its leg's reference; the wearer joints' targets
    (:func:`wearer_joint_target`) and the wearer's own torque, when the reference is
    periodic; then, every ``control_every`` steps, the late measurements and the
    controller's valve current, clamped to the plant's valve. The references and the
    controller's quantities go to ``state.last``, the trace row. (One function: the
    compiled loop pays for every call that passes the configuration.)

    Returns (steps done, rows written, status); stops early, as NOT_FINITE or
    BEYOND_ANGLE, when the state is no longer finite or a servo's |theta| exceeds the
    divergence angle.
    """
    dt = cfg.timestep
    layout = cfg.layout
    index = layout.index
    last = state.last
    first_joint = 1 + layout.servos * SERVO_WIDTH
    first_chamber = first_joint + WEARER_JOINT_COLUMNS * layout.wearer_joints + layout.gauges
    periodic = cfg.reference.periodic
    gait, lags, starts = cfg.reference.gait, cfg.reference.lags, cfg.reference.starts
    to_control = -first_step % cfg.control_every  # steps until the next control, log row
    to_log = -first_step % cfg.log_every
    for k in range(steps):
        physics_step1(model, data)
        set_chamber_gauges(act, ctrl, layout)
        for servo in range(layout.servos):
            driven = index[SERVO_JOINT, servo]
            if not periodic:
                pose = leg_reference(cfg.reference, servo, driven, t)
            else:  # from the gait's parts alone: a call copies the whole Reference it is given
                pose, moments = leg_gait(gait, t, lags[servo], starts[servo])
                for joint in range(layout.wearer_joints):
                    if index[JOINT_LEG, joint] == servo:
                        ctrl[index[JOINT_CTRL, joint]] = wearer_joint_target(pose, layout, joint)
                        gait_joint = index[JOINT_GAIT, joint]
                        last[first_joint + WEARER_JOINT_COLUMNS * joint + 1] = pose[gait_joint][0]
                for wearer in range(layout.wearers):
                    if index[WEARER_SERVO, wearer] == servo:
                        series = index[WEARER_MOMENT, wearer]
                        torque = layout.value[WEARER_GAIN, wearer] * moments[series - HIP_MOMENT]
                        ctrl[index[WEARER_CTRL, wearer]] = torque
                        if series == HIP_MOMENT:
                            last[servo_column(servo, WEARER_TORQUE)] = torque

            if to_control != 0:
                continue
            noise = (0.0, 0.0, 0.0, 0.0, 0.0)
            if state.noise.shape[0] > 0:
                draws = state.noise[k, servo]
                chambers = draws.shape[0] == 5  # the two transducers' draws follow
                noise = (
                    draws[0], draws[1], draws[2], draws[3] if chambers else 0.0,
                    draws[4] if chambers else 0.0,
                )  # fmt: skip
            angle, velocity, pressure = measured(sensordata, layout, servo, noise)
            chamber_1, chamber_2 = chamber_measured(sensordata, layout, servo, noise)
            late = (angle, velocity, pressure, chamber_1, chamber_2)
            reference = pose[driven]
            current, theta_hat, load_torque = registry.step(
                cfg.controllers[servo], state.controllers[servo], t, late, reference, pose
            )
            limit = layout.value[VALVE_LIMIT, servo]
            current = min(max(current, -limit), limit)
            ctrl[index[VALVE, servo]] = current
            last[servo_column(servo, THETA_REF)] = reference[0]
            last[servo_column(servo, THETA_MEASURED)] = late[0]
            last[servo_column(servo, PRESSURE_MEASURED)] = late[2]
            last[servo_column(servo, THETA_HAT)] = theta_hat
            last[servo_column(servo, OMEGA_REF)] = reference[1]
            last[servo_column(servo, VALVE_CURRENT)] = current
            last[servo_column(servo, LOAD_TORQUE)] = load_torque
            if layout.chambers > 0:
                last[first_chamber + 4 * servo + 2] = chamber_1
                last[first_chamber + 4 * servo + 3] = chamber_2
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
