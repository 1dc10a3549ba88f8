"""The hip-exo domain: one leg in the exoskeleton, its pelvis fixed to a test stand.

``models/hip_exo/scene.xml`` (the 1.75 m, 75 kg subject) scaled to the scenario's subject
(:func:`exo.physics.leg.scale`); the hip is the hydraulic servo, the wearer's knee and ankle follow
the periodic reference through stiff position servos, and an optional motor adds the
wearer's own hip torque. The controller's load model is the nominal leg, read from the
same MJCF scaled to what the controller believes.
"""

from exo.core.load import LEG, NONE, LoadModel, hip_load
from exo.physics import gait, leg
from exo.sim import references
from exo.sim.domains import parts

NAME = "hip-exo"
DESCRIPTION = "one leg in the exoskeleton, hanging from a test stand"
MODEL = "hip_exo/scene.xml"
# the scenario keys it reads that not every domain reads (exo.sim.scenario refuses them elsewhere)
SECTIONS = (
    "subject", "wearer.hip_torque_fraction", "wearer.knee_stiffness", "wearer.ankle_stiffness",
    "plant.leg_mass_scale", "plant.exo", "controller.load_model",
    "controller.nominal.leg_mass_scale", "controller.nominal.exo",
)  # fmt: skip
HIP = parts.Hip("hip", "hip", "hip_angle", "hip_velocity", "hip_torque")
SERVOS = (
    parts.Servo("knee", "knee", gait.KNEE, "knee"),
    parts.Servo("ankle", "ankle", gait.ANKLE, "ankle"),
)
POSED_JOINTS = {"hip": ("theta", "theta_ref"), "knee": ("knee", "knee_ref"),
                "ankle": ("ankle", "ankle_ref")}  # fmt: skip


def model_parts(scenario):
    """The Parts the loop drives: the hip, the knee and ankle servos, the wearer's torque."""
    wearers = (parts.Wearer("wearer_hip", 0),) if scenario.wearer.hip_torque_fraction > 0 else ()
    return parts.Parts(hips=(HIP,), servos=SERVOS, wearers=wearers)


def wearer_gain(scenario):
    """The wearer's hip torque per normative moment, N m per N m/kg."""
    return scenario.wearer.hip_torque_fraction * scenario.subject.mass


def _leg_spec(scenario, leg_mass_scale, exo, hydraulics):
    spec = parts.load_spec(MODEL, scenario.timestep)
    leg.scale(spec, scenario.subject, leg_mass_scale, exo, scenario.wearer)
    parts.configure_hips(spec, model_parts(scenario), hydraulics)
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


def nominal_loads(scenario):
    """The controller's load model of each hip: the nominal leg, or (``load_model =
    "none"``) the paper's fixed inertia, the nominal leg's standing, and no load."""
    nominal = scenario.controller.nominal
    model = _leg_spec(
        scenario, nominal.leg_mass_scale, nominal.exo, scenario.nominal_hydraulics()
    ).compile()
    nominal_leg = leg.leg_model(model)
    if scenario.controller.load_model == "leg":
        return (LoadModel(kind=LEG, leg=nominal_leg, inertia=0.0),)
    standing = hip_load(LoadModel(LEG, nominal_leg, 0.0), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    return (LoadModel(kind=NONE, leg=nominal_leg, inertia=standing[0]),)


def reference(scenario):
    """The scenario's reference, for the one leg."""
    return references.reference(scenario.reference)


def place(model, data):
    """Nothing to place: the leg hangs where its joints put it."""


def animate(model, data, t):
    """Nothing moves in the video but the joints."""
