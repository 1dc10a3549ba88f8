"""The paper-bench domain: the rotary servo on a fixed inertia J, without gravity.

``models/paper_bench.xml``: one hinge carrying a rotor of inertia ``plant.inertia``; the
controller's load model is the fixed inertia it believes (``controller.nominal.inertia``)
and no load torque, as in the source paper's Simulink bench.
"""

from exo.core.load import EMPTY_LEG, NONE, LoadModel
from exo.sim.domains import parts
from exo.sim.domains.base import Domain

NAME = "paper-bench"
DESCRIPTION = "the source paper's bench: a fixed inertia J, no gravity"
MODEL = "paper_bench.xml"
# the scenario keys it reads that not every domain reads (exo.sim.scenario refuses them elsewhere)
SECTIONS = ("plant.inertia", "controller.nominal.inertia")
PARTS = parts.Parts(servos=(parts.Servo("hip", "hip", "hip_angle", "hip_velocity", "hip_torque"),))


def spec(scenario):
    """MjSpec of the bench: rotor inertia J, hydraulics, delayed sensors."""
    result = parts.load_spec(MODEL, scenario.timestep)
    result.body("rotor").inertia = [scenario.plant.inertia] * 3
    parts.configure_servos(result, PARTS, scenario.plant.hydraulics)
    parts.delay_sensors(result, PARTS, scenario.sensor)
    return result


def nominal_loads(scenario):
    """The fixed inertia the controller believes, and no load."""
    return (LoadModel(kind=NONE, leg=EMPTY_LEG, inertia=scenario.controller.nominal.inertia),)


class PaperBench(Domain):
    """The rotary servo on a fixed inertia J, without gravity, and no wearer."""

    name = NAME
    description = DESCRIPTION
    model_file = MODEL
    sections = SECTIONS

    def parts(self, scenario):
        return PARTS

    def spec(self, scenario):
        return spec(scenario)

    def nominal_loads(self, scenario):
        return nominal_loads(scenario)


DOMAIN = PaperBench()
