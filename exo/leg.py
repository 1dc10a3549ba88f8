"""The hip-exoskeleton leg model, scaled to a subject through MjSpec, and the analytic load
model the controller takes from it.

``leg_spec`` starts from ``models/hip_exo/scene.xml`` (the 1.75 m, 75 kg subject) and
rewrites every segment's length, mass, centre of mass and inertia from
:mod:`exo.anthropometry`, the exoskeleton's link, cuff and rotor, the wearer's knee and
ankle servos, and the hydraulic actuator. ``leg_model`` reads the mass properties of a
compiled leg back into the :class:`controllers.load.LegModel` of the controller.
"""

import mujoco
import numpy as np

from controllers.load import LegModel
from exo import anthropometry, models

LEG_XML = models.MODELS_DIR / "hip_exo" / "scene.xml"
REFERENCE_HEIGHT = 1.75  # m, the subject the checked-in MJCF is drawn for
FOOT_CLEARANCE = 0.05  # m between the sole and the floor when standing
LINK_COM = 0.45  # exo link centre of mass, of the thigh length below the hip
LINK_LENGTH = 0.8  # exo link length, of the thigh length
CUFF_POSITION = 0.6  # cuff below the hip, of the thigh length
CUFF_RADIUS = 0.08  # m for the reference subject
THIGH_GROUP = ("thigh", "exo_link", "exo_cuff")


def _set_inertial(body, mass, com, inertia):
    body.mass = mass
    body.ipos = com
    body.inertia = inertia


def leg_spec(subject, leg_mass_scale, exo, hydraulics, wearer, timestep):
    """MjSpec of the leg for a subject (SubjectSettings), a leg mass scale, the exo
    (ExoSettings), hydraulics and the wearer's servos (WearerSettings)."""
    spec = mujoco.MjSpec.from_file(str(LEG_XML))
    spec.option.timestep = timestep
    leg = anthropometry.leg(subject.height, subject.mass, subject.table, leg_mass_scale)
    k = subject.height / REFERENCE_HEIGHT
    thigh, shank, foot = leg.thigh, leg.shank, leg.foot
    hip_height = thigh.length + shank.length + leg.ankle_height + FOOT_CLEARANCE

    spec.body("pelvis").pos = [0.0, 0.0, hip_height]
    _set_inertial(
        spec.body("thigh"), thigh.mass, [thigh.com_forward, 0, thigh.com_up],
        [thigh.inertia, thigh.inertia, thigh.inertia_long],
    )  # fmt: skip
    spec.geom("thigh").fromto = [0, 0, -0.02 * k, 0, 0, -(thigh.length - 0.02 * k)]
    spec.geom("thigh").size[0] = 0.065 * k

    link_length = LINK_LENGTH * thigh.length
    link_inertia = exo.link_mass * link_length**2 / 12
    _set_inertial(
        spec.body("exo_link"), exo.link_mass, [0, 0, -LINK_COM * thigh.length],
        [link_inertia, link_inertia, 1e-4 * max(exo.link_mass, 1e-3)],
    )  # fmt: skip
    spec.geom("exo_link").pos = [0, 0, -LINK_COM * thigh.length]
    spec.geom("exo_link").size[2] = 0.5 * link_length
    cuff_radius = CUFF_RADIUS * k
    spec.body("exo_cuff").pos = [0, 0, -CUFF_POSITION * thigh.length]
    cuff_inertia = 0.5 * exo.cuff_mass * cuff_radius**2
    _set_inertial(
        spec.body("exo_cuff"), exo.cuff_mass, [0, 0, 0],
        [cuff_inertia, cuff_inertia, 2 * cuff_inertia],  # a thin ring around the thigh
    )  # fmt: skip
    spec.geom("exo_cuff").size[0] = cuff_radius

    spec.body("shank").pos = [0, 0, -thigh.length]
    _set_inertial(
        spec.body("shank"), shank.mass, [shank.com_forward, 0, shank.com_up],
        [shank.inertia, shank.inertia, shank.inertia_long],
    )  # fmt: skip
    spec.geom("shank").fromto = [0, 0, -0.01 * k, 0, 0, -(shank.length - 0.01 * k)]
    spec.geom("shank").size[0] = 0.05 * k

    spec.body("foot").pos = [0, 0, -shank.length]
    _set_inertial(
        spec.body("foot"), foot.mass, [foot.com_forward, 0, foot.com_up],
        [foot.inertia, foot.inertia, foot.inertia_long],
    )  # fmt: skip
    heel_behind = anthropometry.HEEL_BEHIND_ANKLE * foot.length
    spec.geom("foot").size = [0.5 * foot.length, 0.045 * k, 0.5 * leg.ankle_height]
    spec.geom("foot").pos = [0.5 * foot.length - heel_behind, 0, -0.5 * leg.ankle_height]

    spec.joint("hip").armature = exo.rotor_inertia
    models.configure_hip(spec, hydraulics)
    for name, stiffness in (("knee", wearer.knee_stiffness), ("ankle", wearer.ankle_stiffness)):
        servo = spec.actuator(name)
        servo.gainprm[0] = stiffness
        servo.biasprm[1] = -stiffness

    post = spec.geom("stand_post")
    post.size[2] = 0.5 * (hip_height + 0.06)
    post.pos[2] = post.size[2]
    spec.geom("stand_arm").pos[2] = hip_height + 0.06
    return spec


def plant_spec(scenario):
    """MjSpec of the scenario's plant leg, with the delayed sensors."""
    plant = scenario.plant
    spec = leg_spec(
        scenario.subject, plant.leg_mass_scale, plant.exo, plant.hydraulics, scenario.wearer,
        scenario.timestep,
    )  # fmt: skip
    models.delay_sensors(spec, scenario.sensor.delay, scenario.sensor.interp, scenario.timestep)
    return spec


def nominal_model(scenario):
    """The compiled leg the controller believes in (nominal masses, exo and hydraulics)."""
    nominal = scenario.controller.nominal
    spec = leg_spec(
        scenario.subject, nominal.leg_mass_scale, nominal.exo, scenario.nominal_hydraulics(),
        scenario.wearer, scenario.timestep,
    )  # fmt: skip
    return spec.compile()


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


def leg_model(model):
    """The LegModel of a compiled leg, read at the standing pose."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)

    def origin(name):
        return data.xpos[model.body(name).id][[0, 2]]

    hip, knee, ankle = origin("thigh"), origin("shank"), origin("foot")
    thigh = _group(model, data, THIGH_GROUP, hip)
    shank = _group(model, data, ("shank",), knee)
    foot = _group(model, data, ("foot",), ankle)
    return LegModel(
        *thigh, *(knee - hip), *shank, *(ankle - knee), *foot,
        armature=float(model.dof_armature[model.joint("hip").dofadr[0]]),
        gravity=float(-model.opt.gravity[2]),
    )  # fmt: skip
