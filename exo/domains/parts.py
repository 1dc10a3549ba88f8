"""What every domain is built from: its MJCF, hip servos, delayed sensors and wearer parts.

A domain names its parts (:class:`Parts`); from them and a compiled model come the loop's
:class:`exo.loop.Layout` (addresses) and the trace's column names and units, so no code
outside a domain asks which domain it is.
"""

import importlib.resources
import math
from typing import NamedTuple

import mujoco
import numpy as np

from exo import actuator, loop

INTERPOLATION = {"zoh": 0, "linear": 1, "cubic": 2}


class Hip(NamedTuple):
    """A hip with its hydraulic servo and the three sensors its controller reads."""

    actuator: str
    joint: str
    angle_sensor: str  # jointpos, delayed
    velocity_sensor: str  # jointvel, delayed
    torque_sensor: str  # actuatorfrc of the servo (a pressure transducer), delayed
    suffix: str = ""  # of its trace columns, e.g. "_left"


class Servo(NamedTuple):
    """A wearer's joint that follows the periodic reference through a position servo."""

    actuator: str
    joint: str
    gait_joint: int  # exo.gait.KNEE or ANKLE
    column: str  # its trace column; the reference's is column + "_ref" (each + suffix)
    hip: int = 0  # index into Parts.hips: the leg it is on
    suffix: str = ""


class Wearer(NamedTuple):
    """The wearer's own hip torque: a motor on a hip."""

    actuator: str
    hip: int  # index into Parts.hips


class Gauge(NamedTuple):
    """A sensor logged as it is."""

    sensor: str
    column: str
    unit: str


class Parts(NamedTuple):
    """The parts of a domain's model the loop drives and logs."""

    hips: tuple
    servos: tuple = ()
    wearers: tuple = ()
    gauges: tuple = ()


def model_path(relative):
    """The path of a file under the package's ``models/`` (installed as ``exo.models``)."""
    path = importlib.resources.files("exo.models").joinpath(relative)
    if not path.is_file():
        raise FileNotFoundError(f"model file '{relative}' is not in the installed package")
    return path


def load_spec(relative, timestep):
    """MjSpec of an MJCF under ``models/`` with the scenario's timestep."""
    spec = mujoco.MjSpec.from_file(str(model_path(relative)))
    spec.option.timestep = timestep
    return spec


def history_samples(delay, timestep):
    """Ring-buffer samples that cover ``delay`` (s) at ``timestep`` (s), with one to spare."""
    if delay <= 0:
        return 0
    return int(math.ceil(delay / timestep - 1e-9)) + 2


def delay_sensors(spec, parts, sensor):
    """Give every hip's sensors the transport delay (SensorSettings) as native MuJoCo
    delays, the ring buffer sized from it."""
    for hip in parts.hips:
        for name in (hip.angle_sensor, hip.velocity_sensor, hip.torque_sensor):
            delayed = spec.sensor(name)
            delayed.nsample = history_samples(sensor.delay, spec.option.timestep)
            delayed.delay = float(sensor.delay)
            delayed.interp = INTERPOLATION[sensor.interp]


def configure_hips(spec, parts, hydraulics):
    """Every hip's hydraulic actuator, and the piston friction on its joint."""
    for hip in parts.hips:
        actuator.configure(spec.actuator(hip.actuator), hydraulics)
        spec.joint(hip.joint).damping[0] = hydraulics.damping


def _ints(values):
    return np.array(values, dtype=np.int64)


def _floats(values):
    return np.array(values, dtype=np.float64)


def layout(model, parts, wearer_gain):
    """The loop's Layout of a compiled model; ``wearer_gain`` in N m per N m/kg."""
    hips = parts.hips
    valves = [model.actuator(hip.actuator) for hip in hips]
    servos = [model.actuator(servo.actuator) for servo in parts.servos]
    columns = 1 + len(hips) * len(loop.HIP_COLUMNS) + len(servos) * loop.SERVO_COLUMNS

    def sensor_adr(names):
        return _ints([model.sensor(name).adr[0] for name in names])

    return loop.Layout(
        valve=_ints([valve.id for valve in valves]),
        valve_limit=_floats([valve.ctrlrange[1] for valve in valves]),
        pressure_act=_ints([valve.actadr[0] + valve.actnum[0] - 1 for valve in valves]),
        displacement=_floats([valve.gainprm[0] for valve in valves]),
        angle_sensor=sensor_adr([hip.angle_sensor for hip in hips]),
        velocity_sensor=sensor_adr([hip.velocity_sensor for hip in hips]),
        torque_sensor=sensor_adr([hip.torque_sensor for hip in hips]),
        hip_qpos=_ints([model.joint(hip.joint).qposadr[0] for hip in hips]),
        hip_qvel=_ints([model.joint(hip.joint).dofadr[0] for hip in hips]),
        servo_ctrl=_ints([servo.id for servo in servos]),
        servo_joint=_ints([servo.gait_joint for servo in parts.servos]),
        servo_hip=_ints([servo.hip for servo in parts.servos]),
        servo_lead=_floats([-servo.biasprm[2] / servo.gainprm[0] for servo in servos]),
        servo_qpos=_ints([model.joint(servo.joint).qposadr[0] for servo in parts.servos]),
        wearer_ctrl=_ints([model.actuator(wearer.actuator).id for wearer in parts.wearers]),
        wearer_hip=_ints([wearer.hip for wearer in parts.wearers]),
        wearer_gain=float(wearer_gain),
        gauge_sensor=sensor_adr([gauge.sensor for gauge in parts.gauges]),
        columns=columns + len(parts.gauges),
    )


def columns(parts):
    """(names, units) of the trace's columns."""
    names, units = ["t"], ["s"]
    for hip in parts.hips:
        names += [name + hip.suffix for name in loop.HIP_COLUMNS]
        units += loop.HIP_UNITS
    for servo in parts.servos:
        names += [servo.column + servo.suffix, servo.column + "_ref" + servo.suffix]
        units += ["rad", "rad"]
    names += [gauge.column for gauge in parts.gauges]
    units += [gauge.unit for gauge in parts.gauges]
    return tuple(names), tuple(units)
