"""The paper-bench domain: the rotary servo on a fixed inertia J, without gravity.

``models/paper_bench.xml``: one hinge carrying a rotor of inertia ``plant.inertia``; the
controller's load model is the fixed inertia it believes (``controller.nominal.inertia``)
and no load torque, as in the source paper's Simulink bench.
"""

from exo.core.load import EMPTY_LEG, NONE, LoadModel
from exo.sim import references
from exo.sim.domains import parts

NAME = "paper-bench"
DESCRIPTION = "the source paper's bench: a fixed inertia J, no gravity"
MODEL = "paper_bench.xml"
# the scenario keys it reads that not every domain reads (exo.sim.scenario refuses them elsewhere)
SECTIONS = ("plant.inertia", "controller.nominal.inertia")
PARTS = parts.Parts(hips=(parts.Hip("hip", "hip", "hip_angle", "hip_velocity", "hip_torque"),))
POSED_JOINTS = {"hip": ("theta", "theta_ref")}


def model_parts(scenario):
    """The Parts the loop drives: the servo alone."""
    return PARTS


def wearer_gain(scenario):
    """No wearer on the bench."""
    return 0.0


def spec(scenario):
    """MjSpec of the bench: rotor inertia J, hydraulics, delayed sensors."""
    result = parts.load_spec(MODEL, scenario.timestep)
    result.body("rotor").inertia = [scenario.plant.inertia] * 3
    parts.configure_hips(result, PARTS, scenario.plant.hydraulics)
    parts.delay_sensors(result, PARTS, scenario.sensor)
    return result


def nominal_loads(scenario):
    """The fixed inertia the controller believes, and no load."""
    return (LoadModel(kind=NONE, leg=EMPTY_LEG, inertia=scenario.controller.nominal.inertia),)


def reference(scenario):
    """The scenario's reference, for the one leg."""
    return references.reference(scenario.reference)


def place(model, data):
    """Nothing to place: the leg hangs where its joints put it."""


def animate(model, data, t):
    """Nothing moves in the video but the joints."""
