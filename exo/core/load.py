"""The load the hip servo sees: a planar thigh-shank-foot chain hanging from a fixed pelvis.

Generalised coordinates q = (hip, knee, ankle), flexion and dorsiflexion positive; the
segments' absolute angles (counter-clockwise in the sagittal plane, x forward, z up) are
phi_thigh = hip, phi_shank = hip - knee, phi_foot = hip - knee + ankle. By d'Alembert's
principle the torque the hip must supply is

    tau_hip = sum_i m_i (d c_i/d hip) . (c_i'' + g z) + sum_i I_i phi_i'' + armature * hip''

with c_i the centres of mass. The servo controller splits it as J(q)*hip'' + T_L: J is the
leg's inertia about the hip at the current knee and ankle, T_L everything else (gravity,
and the reaction to the knee and ankle motion). A leg with no segments and an armature J is
the paper's fixed-inertia bench.
"""

import math
from typing import NamedTuple

from exo.core.kernel import kernel

NONE, LEG = 0, 1  # load models: the paper's fixed J and no load, or the leg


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
    armature: float  # kg m^2, the actuator's rotor on the hip
    gravity: float  # m/s^2


EMPTY_LEG = LegModel(*([0.0] * len(LegModel._fields)))  # no segments: a fixed inertia alone


class LoadModel(NamedTuple):
    """The controller's load model: LEG uses ``leg``; NONE has a fixed ``inertia`` and no load."""

    kind: int
    leg: LegModel
    inertia: float  # kg m^2, used by NONE


@kernel
def rotate(c, s, x, z):
    """(x, z) turned counter-clockwise by the angle whose cosine and sine are (c, s)."""
    return c * x - s * z, s * x + c * z


@kernel
def hip_load(load, hip, hip_velocity, knee, knee_velocity, knee_acceleration, ankle,
             ankle_velocity, ankle_acceleration):  # fmt: skip
    """(J kg m^2, T_L N m, dT_L/dt of its gravity part N m/s) for the hip servo.

    T_L opposes positive (flexion) torque; knee and ankle motion come from the gait the
    wearer follows.
    """
    if load.kind == NONE:
        return load.inertia, 0.0, 0.0
    leg = load.leg
    phi1 = hip
    phi2 = hip - knee
    phi3 = phi2 + ankle
    rate1 = hip_velocity
    rate2 = hip_velocity - knee_velocity
    rate3 = rate2 + ankle_velocity
    accel2 = -knee_acceleration  # absolute accelerations with hip'' = 0
    accel3 = accel2 + ankle_acceleration
    g = leg.gravity

    # the chain's vectors, turned to the current pose (v) and a quarter turn on (w = dv/dphi)
    c1, s1 = math.cos(phi1), math.sin(phi1)
    c2, s2 = math.cos(phi2), math.sin(phi2)
    c3, s3 = math.cos(phi3), math.sin(phi3)
    t1x, t1z = rotate(c1, s1, leg.thigh_com_x, leg.thigh_com_z)
    k1x, k1z = rotate(c1, s1, leg.knee_x, leg.knee_z)
    s2x, s2z = rotate(c2, s2, leg.shank_com_x, leg.shank_com_z)
    a2x, a2z = rotate(c2, s2, leg.ankle_x, leg.ankle_z)
    f3x, f3z = rotate(c3, s3, leg.foot_com_x, leg.foot_com_z)

    inertia = leg.armature + leg.thigh_inertia + leg.shank_inertia + leg.foot_inertia
    torque = leg.shank_inertia * accel2 + leg.foot_inertia * accel3
    torque_rate = 0.0

    # thigh: c = R1 t;  dc/dhip = w(t);  c'' = -t*rate1^2 (hip'' = 0)
    jx, jz = -t1z, t1x
    ax, az = -t1x * rate1 * rate1, -t1z * rate1 * rate1
    inertia += leg.thigh_mass * (jx * jx + jz * jz)
    torque += leg.thigh_mass * (jx * ax + jz * (az + g))
    torque_rate -= leg.thigh_mass * g * t1z * rate1  # d(t1x)/dt = -t1z*rate1

    # shank: c = R1 k + R2 s
    jx, jz = -k1z - s2z, k1x + s2x
    ax = -k1x * rate1 * rate1 - s2x * rate2 * rate2 - s2z * accel2
    az = -k1z * rate1 * rate1 - s2z * rate2 * rate2 + s2x * accel2
    inertia += leg.shank_mass * (jx * jx + jz * jz)
    torque += leg.shank_mass * (jx * ax + jz * (az + g))
    torque_rate -= leg.shank_mass * g * (k1z * rate1 + s2z * rate2)

    # foot: c = R1 k + R2 a + R3 f
    jx, jz = -k1z - a2z - f3z, k1x + a2x + f3x
    ax = (
        -k1x * rate1 * rate1
        - a2x * rate2 * rate2
        - f3x * rate3 * rate3
        - a2z * accel2
        - f3z * accel3
    )
    az = (
        -k1z * rate1 * rate1
        - a2z * rate2 * rate2
        - f3z * rate3 * rate3
        + a2x * accel2
        + f3x * accel3
    )
    inertia += leg.foot_mass * (jx * jx + jz * jz)
    torque += leg.foot_mass * (jx * ax + jz * (az + g))
    torque_rate -= leg.foot_mass * g * (k1z * rate1 + a2z * rate2 + f3z * rate3)
    return inertia, torque, torque_rate
