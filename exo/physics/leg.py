"""A human leg in the hip exoskeleton, scaled to a subject through MjSpec, and the analytic
load model the controller takes from it.

``scale`` rewrites every segment's length, mass, centre of mass and inertia of a leg of
``models/leg/leg.xml`` in an MjSpec (the bodies ``thigh``, ``exo_link``, ``exo_cuff``,
``shank`` and ``foot``, with the name prefix it was attached with) from
:mod:`exo.physics.anthropometry`, the exoskeleton's link, cuff and rotor, and the wearer's
knee and ankle servos. ``leg_model`` reads the mass properties of a compiled leg back into
the :class:`exo.core.load.LegModel` of the controller.
"""

import mujoco
import numpy as np

from exo.core.load import LegModel
from exo.physics import anthropometry

REFERENCE_HEIGHT = 1.75  # m, the subject the checked-in MJCF is drawn for
FOOT_CLEARANCE = 0.05  # m between the sole and the floor when standing on the test stand
LINK_COM = 0.45  # exo link centre of mass, of the thigh length below the hip
LINK_LENGTH = 0.8  # exo link length, of the thigh length
CUFF_POSITION = 0.6  # cuff below the hip, of the thigh length
CUFF_RADIUS = 0.08  # m for the reference subject
THIGH_GROUP = ("thigh", "exo_link", "exo_cuff")
SERVO_STIFFNESS = {"knee": 1e4, "ankle": 2e3}  # N m/rad: the kinematic wearer's position servos


def _set_inertial(body, mass, com, inertia):
    body.mass = mass
    body.ipos = com
    body.inertia = inertia


def segments(subject, leg_mass_scale):
    """The anthropometry.Leg of a subject (SubjectSettings) and a leg mass scale."""
    return anthropometry.leg(subject.height, subject.mass, subject.table, leg_mass_scale)


def hip_height(subject):
    """Hip joint above the sole when standing straight, m."""
    leg = segments(subject, 1.0)
    return leg.thigh.length + leg.shank.length + leg.ankle_height


def scale(spec, subject, leg_mass_scale, exo, wearer, prefix=""):
    """Scale the leg named with ``prefix`` in ``spec`` to a subject (SubjectSettings), a
    leg mass scale, the exo (ExoSettings) and the wearer's servos (WearerSettings); returns
    its anthropometry.Leg."""
    leg = segments(subject, leg_mass_scale)
    k = subject.height / REFERENCE_HEIGHT
    thigh, shank, foot = leg.thigh, leg.shank, leg.foot

    def body(name):
        return spec.body(prefix + name)

    def geom(name):
        return spec.geom(prefix + name)

    _set_inertial(
        body("thigh"), thigh.mass, [thigh.com_forward, 0, thigh.com_up],
        [thigh.inertia, thigh.inertia, thigh.inertia_long],
    )  # fmt: skip
    geom("thigh").fromto = [0, 0, -0.02 * k, 0, 0, -(thigh.length - 0.02 * k)]
    geom("thigh").size[0] = 0.065 * k

    link_length = LINK_LENGTH * thigh.length
    link_inertia = exo.link_mass * link_length**2 / 12
    _set_inertial(
        body("exo_link"), exo.link_mass, [0, 0, -LINK_COM * thigh.length],
        [link_inertia, link_inertia, 1e-4 * max(exo.link_mass, 1e-3)],
    )  # fmt: skip
    geom("exo_link").pos[2] = -LINK_COM * thigh.length
    geom("exo_link").size[2] = 0.5 * link_length
    cuff_radius = CUFF_RADIUS * k
    body("exo_cuff").pos = [0, 0, -CUFF_POSITION * thigh.length]
    cuff_inertia = 0.5 * exo.cuff_mass * cuff_radius**2
    _set_inertial(
        body("exo_cuff"), exo.cuff_mass, [0, 0, 0],
        [cuff_inertia, cuff_inertia, 2 * cuff_inertia],  # a thin ring around the thigh
    )  # fmt: skip
    geom("exo_cuff").size[0] = cuff_radius

    body("shank").pos = [0, 0, -thigh.length]
    _set_inertial(
        body("shank"), shank.mass, [shank.com_forward, 0, shank.com_up],
        [shank.inertia, shank.inertia, shank.inertia_long],
    )  # fmt: skip
    geom("shank").fromto = [0, 0, -0.01 * k, 0, 0, -(shank.length - 0.01 * k)]
    geom("shank").size[0] = 0.05 * k

    body("foot").pos = [0, 0, -shank.length]
    _set_inertial(
        body("foot"), foot.mass, [foot.com_forward, 0, foot.com_up],
        [foot.inertia, foot.inertia, foot.inertia_long],
    )  # fmt: skip
    heel_behind = anthropometry.HEEL_BEHIND_ANKLE * foot.length
    geom("foot").size = [0.5 * foot.length, 0.045 * k, 0.5 * leg.ankle_height]
    geom("foot").pos = [0.5 * foot.length - heel_behind, 0, -0.5 * leg.ankle_height]

    spec.joint(prefix + "hip").armature = exo.rotor_inertia
    for name, stiffness in (("knee", wearer.knee_stiffness), ("ankle", wearer.ankle_stiffness)):
        stiffness = stiffness or SERVO_STIFFNESS[name]
        servo = spec.actuator(prefix + name)
        servo.gainprm[0] = stiffness
        servo.biasprm[1] = -stiffness
    return leg


def _group(model, data, names, origin):
    """(mass, com x, com z, sagittal inertia about the com) of rigidly joined bodies,
    in a frame at ``origin`` aligned with the world (the leg standing)."""
    ids = [model.body(name).id for name in names]
    masses = model.body_mass[ids]
    positions = data.xipos[ids][:, [0, 2]] - origin
    mass = masses.sum()
    com = masses @ positions / mass if mass > 0 else np.zeros(2)
    inertia = 0.0
    for body, m, p in zip(ids, masses, positions, strict=True):
        rotation = data.ximat[body].reshape(3, 3)
        inertia += (rotation @ np.diag(model.body_inertia[body]) @ rotation.T)[1, 1]
        inertia += m * np.sum((p - com) ** 2)
    return mass, com[0], com[1], inertia


def leg_model(model, prefix=""):
    """The LegModel of the leg named with ``prefix`` in a compiled model, read standing."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)

    def origin(name):
        return data.xpos[model.body(prefix + name).id][[0, 2]]

    hip, knee, ankle = origin("thigh"), origin("shank"), origin("foot")
    thigh = _group(model, data, [prefix + name for name in THIGH_GROUP], hip)
    shank = _group(model, data, (prefix + "shank",), knee)
    foot = _group(model, data, (prefix + "foot",), ankle)
    return LegModel(
        *thigh, *(knee - hip), *shank, *(ankle - knee), *foot,
        armature=float(model.dof_armature[model.joint(prefix + "hip").dofadr[0]]),
        gravity=float(-model.opt.gravity[2]),
    )  # fmt: skip
