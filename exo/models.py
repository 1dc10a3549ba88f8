"""Build the MuJoCo models of a scenario from the checked-in MJCF, through MjSpec.

The hip actuator gets the plant's hydraulics (:func:`exo.actuator.configure`), the hip
joint the piston friction b*R^2, and the sensors the controller reads get the scenario's
transport delay as MuJoCo's native sensor delay, with the ring buffer sized from it.
"""

import math
import pathlib

import mujoco

from exo import actuator

MODELS_DIR = pathlib.Path(__file__).resolve().parent.parent / "models"
BENCH_XML = MODELS_DIR / "paper_bench.xml"

HIP_ACTUATOR = "hip"
HIP_JOINT = "hip"
# The angle and velocity are position- and velocity-stage sensors, read at time t; the torque
# (the pressure transducer, actuatorfrc) is an acceleration-stage sensor, so the pressure the
# controller reads is one physics step (1e-4 s) older than the angle.
DELAYED_SENSORS = ("hip_angle", "hip_velocity", "hip_torque")
INTERPOLATION = {"zoh": 0, "linear": 1, "cubic": 2}


def history_samples(delay, timestep):
    """Ring-buffer samples that cover ``delay`` (s) at ``timestep`` (s), with one to spare."""
    if delay <= 0:
        return 0
    return int(math.ceil(delay / timestep - 1e-9)) + 2


def delay_sensors(spec, delay, interp, timestep):
    """Give the controller's sensors the transport delay (s) as native MuJoCo delays."""
    for name in DELAYED_SENSORS:
        sensor = spec.sensor(name)
        sensor.nsample = history_samples(delay, timestep)
        sensor.delay = float(delay)
        sensor.interp = INTERPOLATION[interp]


def configure_hip(spec, hydraulics):
    """The hydraulic actuator and the piston friction on the hip joint."""
    actuator.configure(spec.actuator(HIP_ACTUATOR), hydraulics)
    spec.joint(HIP_JOINT).damping[0] = hydraulics.damping


def bench_spec(scenario):
    """MjSpec of the paper's bench for a scenario: rotor inertia J, hydraulics, delays."""
    spec = mujoco.MjSpec.from_file(str(BENCH_XML))
    spec.option.timestep = scenario.timestep
    rotor = spec.body("rotor")
    rotor.inertia = [scenario.plant.inertia] * 3
    configure_hip(spec, scenario.plant.hydraulics)
    delay_sensors(spec, scenario.sensor.delay, scenario.sensor.interp, scenario.timestep)
    return spec
