"""The hip-exo domain: one leg in the exoskeleton, its pelvis fixed to a test stand.

``models/hip_exo/scene.xml``, the stand, with the leg of ``models/leg/leg.xml`` attached at its
pelvis (:func:`exo.sim.domains.parts.attach_leg`), every leg name prefixed ``right_`` as the
treadmill's right leg's (the 1.75 m, 75 kg subject scaled to the scenario's subject:
:func:`exo.physics.leg.scale`); the hip is the hydraulic servo, the wearer's knee and ankle follow
the periodic reference through stiff position servos, and an optional motor adds the
wearer's own hip torque. The controller's load model is the nominal leg, read from the
same MJCF scaled to what the controller believes.
"""

from exo.physics import gait, leg
from exo.sim.domains import cuffs, parts
from exo.sim.domains.base import Domain

NAME = "hip-exo"
DESCRIPTION = "one leg in the exoskeleton, hanging from a test stand"
MODEL = "hip_exo/scene.xml"
# the scenario keys it reads that not every domain reads (exo.sim.scenario refuses them elsewhere)
SECTIONS = (
    "subject", "wearer.hip_torque_fraction", "wearer.knee_stiffness", "wearer.ankle_stiffness",
    "cuffs", "plant.leg_mass_scale", "plant.exo", "controller.load_model",
    "controller.nominal.leg_mass_scale", "controller.nominal.exo",
)  # fmt: skip
LEG_PREFIX = "right_"  # of the leg's names: it is a right leg, named as the treadmill's
LEG_SITE = "right_hip"  # the scene's site where the leg attaches
HIP = parts.leg_servo(LEG_PREFIX)
WEARER_JOINTS = (
    parts.WearerJoint(f"{LEG_PREFIX}knee", f"{LEG_PREFIX}knee", gait.KNEE, "knee"),
    parts.WearerJoint(f"{LEG_PREFIX}ankle", f"{LEG_PREFIX}ankle", gait.ANKLE, "ankle"),
)
KEYS = ("home", "heel_strike", "seated")  # the leg's poses, the stand's too


def model_parts(scenario):
    """The Parts the loop drives: the hip's servo, the knee and ankle, the wearer's torque."""
    wearers = ()
    if scenario.wearer.hip_torque_fraction > 0:
        subject = scenario.subject
        gain = gait.scaled_mass(scenario.wearer.hip_torque_fraction * subject.mass, subject.height)
        wearers = (parts.WearerTorque(f"{LEG_PREFIX}wearer_hip", 0, gain),)
    the_parts = parts.Parts(servos=(HIP,), wearer_joints=WEARER_JOINTS, wearers=wearers)
    return cuffs.model_parts(the_parts, scenario.cuffs)


def stand_spec(timestep):
    """MjSpec of the stand with the leg attached at its pelvis, unscaled: the leg's names
    prefixed LEG_PREFIX, its keyframes the stand's (KEYS)."""
    spec = parts.load_spec(MODEL, timestep)
    parts.attach_leg(spec, LEG_SITE, LEG_PREFIX)
    for name in KEYS:
        spec.key(LEG_PREFIX + name).name = name
    return spec


def _leg_spec(scenario, leg_mass_scale, exo, hydraulics):
    spec = stand_spec(scenario.timestep)
    for sole in parts.SOLES:  # the stand holds the foot clear of the floor
        spec.delete(spec.geom(LEG_PREFIX + sole))
    leg.scale(spec, scenario.subject, leg_mass_scale, exo, scenario.wearer, LEG_PREFIX)
    cuffs.strap(spec, HIP, scenario.cuffs)
    parts.configure_servos(spec, model_parts(scenario), hydraulics)
    height = leg.hip_height(scenario.subject) + leg.FOOT_CLEARANCE
    spec.body("pelvis").pos = [0.0, 0.0, height]
    post = spec.geom("stand_post")
    post.size[2] = 0.5 * (height + 0.06)
    post.pos[2] = post.size[2]
    spec.geom("stand_arm").pos[2] = height + 0.06
    return spec


def spec(scenario):
    """MjSpec of the scenario's plant, its controller's sensors delayed."""
    plant = scenario.plant
    result = _leg_spec(scenario, plant.leg_mass_scale, plant.exo, plant.hydraulics)
    parts.delay_sensors(result, model_parts(scenario), scenario.sensor)
    return result


def nominal_model(scenario):
    """The compiled leg the controller believes: the nominal leg on the test stand."""
    nominal = scenario.controller.nominal
    return _leg_spec(
        scenario, nominal.leg_mass_scale, nominal.exo, scenario.nominal_hydraulics()
    ).compile()


class HipExo(Domain):
    """One leg on a test stand, its hip the hydraulic servo, the knee and ankle the wearer's."""

    name = NAME
    description = DESCRIPTION
    model_file = MODEL
    sections = SECTIONS

    def parts(self, scenario):
        return model_parts(scenario)

    def spec(self, scenario):
        return spec(scenario)

    def nominal_model(self, scenario):
        return nominal_model(scenario)

    def place(self, model, data):
        cuffs.place(model, data)

    def scores(self, rollout, scenario, scored):
        return cuffs.scores(rollout, scored)


DOMAIN = HipExo()
