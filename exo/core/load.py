"""The load a servo sees: a planar thigh-shank-foot chain hanging from a fixed pelvis.

Generalised coordinates q = (hip, knee, ankle), flexion and dorsiflexion positive; the
segments' absolute angles (counter-clockwise in the sagittal plane, x forward, z up) are
phi_thigh = hip, phi_shank = hip - knee, phi_foot = hip - knee + ankle. By d'Alembert's
principle the torque the servo on joint j must supply is

    tau_j = sum_i m_i (d c_i/d q_j) . (c_i'' + g z) + sum_i I_i (d phi_i/d q_j) phi_i''
            + armature * q_j''

with c_i the centres of mass. The servo controller splits it as J(q)*q_j'' + T_L: J is the
chain's inertia about the driven joint at the current pose of the others, T_L everything
else (gravity, and the reaction to the other joints' motion). A leg with no segments and
an armature J is the paper's fixed-inertia bench.
"""

import math
from typing import NamedTuple

from exo.core.kernel import kernel

NONE, LEG = 0, 1  # load models: the paper's fixed J and no load, or the leg
HIP, KNEE, ANKLE = 0, 1, 2  # the chain's joints, in the order of exo.physics.gait's series


class LegModel(NamedTuple):
    """Mass properties of the chain, each segment in its own frame (proximal joint at the
    origin, x forward, z up when standing)."""

    thigh_mass: float  # kg (thigh with the exoskeleton's link and cuff)
    thigh_com_x: float  # m
    thigh_com_z: float  # m
    thigh_inertia: float  # kg m^2, sagittal, about the centre of mass
    knee_x: float  # m, knee in the thigh frame
    knee_z: float
    shank_mass: float
    shank_com_x: float
    shank_com_z: float
    shank_inertia: float
    ankle_x: float  # m, ankle in the shank frame
    ankle_z: float
    foot_mass: float
    foot_com_x: float
    foot_com_z: float
    foot_inertia: float
    armature: float  # kg m^2, the actuator's rotor on the driven joint
    gravity: float  # m/s^2


EMPTY_LEG = LegModel(*([0.0] * len(LegModel._fields)))  # no segments: a fixed inertia alone


class LoadModel(NamedTuple):
    """The controller's load model about the servo's ``joint``: LEG uses ``leg``; NONE has a
    fixed ``inertia`` and no load."""

    kind: int
    leg: LegModel
    inertia: float  # kg m^2, used by NONE
    joint: int = HIP  # HIP, KNEE or ANKLE: the joint the servo drives


@kernel
def rotate(c, s, x, z):
    """(x, z) turned counter-clockwise by the angle whose cosine and sine are (c, s)."""
    return c * x - s * z, s * x + c * z


@kernel
def joint_load(load, angle, velocity, pose):
    """(J kg m^2, T_L N m, dT_L/dt of its gravity part N m/s) for the servo on ``load.joint``
    at ``angle`` (rad) and ``velocity`` (rad/s).

    ``pose`` holds the leg's (q, q', q'', q''') of the hip, the knee and the ankle (rad),
    the other joints' motion the wearer follows; the driven joint's entry is not used (its
    acceleration is J's). T_L opposes positive (flexion) torque.
    """
    if load.kind == NONE:
        return load.inertia, 0.0, 0.0
    leg = load.leg
    j = load.joint
    q1, v1, a1 = pose[HIP][0], pose[HIP][1], pose[HIP][2]
    q2, v2, a2 = pose[KNEE][0], pose[KNEE][1], pose[KNEE][2]
    q3, v3, a3 = pose[ANKLE][0], pose[ANKLE][1], pose[ANKLE][2]
    if j == HIP:
        q1, v1, a1 = angle, velocity, 0.0
    elif j == KNEE:
        q2, v2, a2 = angle, velocity, 0.0
    else:
        q3, v3, a3 = angle, velocity, 0.0
    # w_i = 1 where segment i lies beyond joint j; d_i = d phi_i / d q_j
    w1 = 1.0 if j == HIP else 0.0
    w2 = 1.0 if j != ANKLE else 0.0
    sign = -1.0 if j == KNEE else 1.0
    d1, d2, d3 = sign * w1, sign * w2, sign
    phi1 = q1
    phi2 = q1 - q2
    phi3 = phi2 + q3
    rate1 = v1
    rate2 = v1 - v2
    rate3 = rate2 + v3
    accel1 = a1  # absolute accelerations with q_j'' = 0
    accel2 = a1 - a2
    accel3 = accel2 + a3
    g = leg.gravity

    # the chain's vectors, turned to the current pose
    c1, s1 = math.cos(phi1), math.sin(phi1)
    c2, s2 = math.cos(phi2), math.sin(phi2)
    c3, s3 = math.cos(phi3), math.sin(phi3)
    t1x, t1z = rotate(c1, s1, leg.thigh_com_x, leg.thigh_com_z)
    k1x, k1z = rotate(c1, s1, leg.knee_x, leg.knee_z)
    s2x, s2z = rotate(c2, s2, leg.shank_com_x, leg.shank_com_z)
    a2x, a2z = rotate(c2, s2, leg.ankle_x, leg.ankle_z)
    f3x, f3z = rotate(c3, s3, leg.foot_com_x, leg.foot_com_z)

    inertia = leg.armature + leg.thigh_inertia * d1 * d1 + leg.shank_inertia * d2 * d2
    inertia += leg.foot_inertia * d3 * d3
    torque = leg.thigh_inertia * d1 * accel1 + leg.shank_inertia * d2 * accel2
    torque += leg.foot_inertia * d3 * accel3
    torque_rate = 0.0

    # A vector v on a segment turning at rate r and acceleration a: v'' = -v r^2 + a u(v),
    # u(v) = (-v_z, v_x) its quarter turn. dc_i/dq_j = d_i u(r_i), r_i = c_i less joint j.
    # thigh: c = t
    rx, rz = w1 * t1x, w1 * t1z
    ax = -t1x * rate1 * rate1 - t1z * accel1
    az = -t1z * rate1 * rate1 + t1x * accel1
    inertia += leg.thigh_mass * d1 * d1 * (rx * rx + rz * rz)
    torque += leg.thigh_mass * d1 * (-rz * ax + rx * (az + g))
    torque_rate -= leg.thigh_mass * g * d1 * w1 * t1z * rate1  # d(t1x)/dt = -t1z*rate1

    # shank: c = k + s
    rx, rz = w1 * k1x + w2 * s2x, w1 * k1z + w2 * s2z
    ax = -k1x * rate1 * rate1 - k1z * accel1 - s2x * rate2 * rate2 - s2z * accel2
    az = -k1z * rate1 * rate1 + k1x * accel1 - s2z * rate2 * rate2 + s2x * accel2
    inertia += leg.shank_mass * d2 * d2 * (rx * rx + rz * rz)
    torque += leg.shank_mass * d2 * (-rz * ax + rx * (az + g))
    torque_rate -= leg.shank_mass * g * d2 * (w1 * k1z * rate1 + w2 * s2z * rate2)

    # foot: c = k + a + f
    rx = w1 * k1x + w2 * a2x + f3x
    rz = w1 * k1z + w2 * a2z + f3z
    ax = -k1x * rate1 * rate1 - k1z * accel1 - a2x * rate2 * rate2 - a2z * accel2
    ax += -f3x * rate3 * rate3 - f3z * accel3
    az = -k1z * rate1 * rate1 + k1x * accel1 - a2z * rate2 * rate2 + a2x * accel2
    az += -f3z * rate3 * rate3 + f3x * accel3
    inertia += leg.foot_mass * d3 * d3 * (rx * rx + rz * rz)
    torque += leg.foot_mass * d3 * (-rz * ax + rx * (az + g))
    torque_rate -= leg.foot_mass * g * d3 * (w1 * k1z * rate1 + w2 * a2z * rate2 + f3z * rate3)
    return inertia, torque, torque_rate
