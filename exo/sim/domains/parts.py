"""What every domain is built from: its MJCF, hip servos, delayed sensors and wearer parts.

A domain names its parts (:class:`Parts`); from them and a compiled model come the loop's
:class:`exo.sim.loop.Layout` (addresses) and the trace's column names and units, so no code
outside a domain asks which domain it is.
"""

import importlib.resources
import math
from typing import NamedTuple

import mujoco
import numpy as np

from exo.physics import actuator
from exo.sim import loop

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
    gait_joint: int  # exo.physics.gait.KNEE or ANKLE
    column: str  # its trace column; the reference's is column + "_ref" (each + suffix)
    hip: int = 0  # index into Parts.hips: the leg it is on
    suffix: str = ""


class Wearer(NamedTuple):
    """The wearer's own hip torque: a motor on a hip."""

    actuator: str
    hip: int  # index into Parts.hips


class Gauge(NamedTuple):
    """A sensor (one of its values) logged as it is."""

    sensor: str
    column: str
    unit: str
    component: int = 0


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


def chamber_gauges(hip):
    """The names of a two-chamber Hip's P1 and P2 gauge actuators and of their sensors."""
    return tuple(f"{hip.actuator}_chamber_{k}" for k in (1, 2)), tuple(
        f"{hip.actuator}_pressure_{k}" for k in (1, 2)
    )


def add_chamber_gauges(spec, hip):
    """A rig's two chamber pressure transducers: two actuators on the hip's joint with no
    transmission (gear 0, so they apply no force) whose force is their ``ctrl``, which the
    loop sets to P1 and P2 (Pa) each step, and their ``actuatorfrc`` sensors, which MuJoCo
    can delay as it delays the others (it cannot delay an activation). Their readings are
    one timestep older than the load pressure's: the hip's force is computed early."""
    actuators, sensors = chamber_gauges(hip)
    for actuator_name, sensor_name in zip(actuators, sensors, strict=True):
        gauge = spec.add_actuator(
            name=actuator_name, target=hip.joint, trntype=mujoco.mjtTrn.mjTRN_JOINT
        )
        gauge.gear = [0.0] * 6
        gauge.gainprm = [1.0] + [0.0] * 9
        gauge.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        spec.add_sensor(
            name=sensor_name, type=mujoco.mjtSensor.mjSENS_ACTUATORFRC,
            objtype=mujoco.mjtObj.mjOBJ_ACTUATOR, objname=actuator_name,
        )  # fmt: skip


def delay_sensors(spec, parts, sensor):
    """Give every hip's sensors the transport delay (SensorSettings) as native MuJoCo
    delays, the ring buffer sized from it; a two-chamber servo gets its two chamber
    pressure transducers (:func:`add_chamber_gauges`)."""
    for hip in parts.hips:
        names = (hip.angle_sensor, hip.velocity_sensor, hip.torque_sensor)
        if spec.actuator(hip.actuator).userdata[actuator.MODEL] == actuator.TWO_CHAMBER:
            add_chamber_gauges(spec, hip)
            names += chamber_gauges(hip)[1]
        for name in names:
            delayed = spec.sensor(name)
            delayed.nsample = history_samples(sensor.delay, spec.option.timestep)
            delayed.delay = float(sensor.delay)
            delayed.interp = INTERPOLATION[sensor.interp]


FRICTION_TIME_CONSTANT = 5  # timesteps: the seal friction constraint's solref time constant


def configure_hips(spec, parts, hydraulics):
    """Every hip's hydraulic actuator, and the piston's viscous and seal (Coulomb) friction
    on its joint, as MuJoCo's joint damping and frictionloss. The friction constraint is
    made stiff (a time constant of a few steps instead of MuJoCo's 0.02 s), so that sliding
    at hip speeds of a few tenths of a rad/s already meets the full Coulomb force, and the
    rotor sticks to within micro-radians below it."""
    if spec.option.integrator == mujoco.mjtIntegrator.mjINT_RK4:
        raise ValueError("the hydraulic servo's update assumes an Euler or implicit integrator")
    for hip in parts.hips:
        actuator.configure(spec, spec.actuator(hip.actuator), hydraulics)
        joint = spec.joint(hip.joint)
        joint.damping[0] = hydraulics.damping
        joint.frictionloss = hydraulics.coulomb_friction * hydraulics.radius
        joint.solref_friction = [FRICTION_TIME_CONSTANT * spec.option.timestep, 1.0]


def two_chamber(model, hip):
    """Whether the servo of a Hip in a compiled model is the two-chamber one."""
    servo = model.actuator(hip.actuator)
    return model.actuator_user[servo.id, actuator.MODEL] == actuator.TWO_CHAMBER


def servo_lead(model, servo):
    """How far (s) a position servo's target leads its reference: kv/kp, the velocity
    feedforward that cancels the servo's damping, plus half a timestep, so that the target
    held over a step is the reference at the step's midpoint (second order in dt)."""
    return -servo.biasprm[2] / servo.gainprm[0] + 0.5 * model.opt.timestep


def layout(model, parts, wearer_gain):
    """The loop's Layout of a compiled model; ``wearer_gain`` in N m per N m/kg."""
    hips = parts.hips
    valves = [model.actuator(hip.actuator) for hip in hips]
    servos = [model.actuator(servo.actuator) for servo in parts.servos]
    chambered = [h for h, hip in enumerate(hips) if two_chamber(model, hip)]

    def sensors(names):
        return [model.sensor(name).adr[0] for name in names]

    gauges = [chamber_gauges(hips[h]) for h in chambered]
    for actuator_names, sensor_names in gauges:
        ids = [model.actuator(name).id for name in actuator_names]
        addresses = sensors(sensor_names)
        if ids[1] != ids[0] + 1 or addresses[1] != addresses[0] + 1:
            raise ValueError("a servo's chamber gauges must be adjacent actuators and sensors")

    rows = {
        loop.VALVE: [valve.id for valve in valves],
        loop.PRESSURE_ACT: [valve.actadr[0] + valve.actnum[0] - 1 for valve in valves],
        loop.ANGLE_SENSOR: sensors(hip.angle_sensor for hip in hips),
        loop.VELOCITY_SENSOR: sensors(hip.velocity_sensor for hip in hips),
        loop.TORQUE_SENSOR: sensors(hip.torque_sensor for hip in hips),
        loop.HIP_QPOS: [model.joint(hip.joint).qposadr[0] for hip in hips],
        loop.HIP_QVEL: [model.joint(hip.joint).dofadr[0] for hip in hips],
        loop.SERVO_CTRL: [servo.id for servo in servos],
        loop.SERVO_JOINT: [servo.gait_joint for servo in parts.servos],
        loop.SERVO_HIP: [servo.hip for servo in parts.servos],
        loop.SERVO_QPOS: [model.joint(servo.joint).qposadr[0] for servo in parts.servos],
        loop.WEARER_CTRL: [model.actuator(wearer.actuator).id for wearer in parts.wearers],
        loop.WEARER_HIP: [wearer.hip for wearer in parts.wearers],
        loop.GAUGE_SENSOR: [model.sensor(g.sensor).adr[0] + g.component for g in parts.gauges],
        loop.CHAMBER_ACT: [valves[h].actadr[0] + valves[h].actnum[0] - 2 for h in chambered],
        loop.CHAMBER_HIP: chambered,
        loop.CHAMBER_GAUGE: [model.actuator(names[0]).id for names, _ in gauges],
        loop.CHAMBER_SENSOR: [model.sensor(names[0]).adr[0] for _, names in gauges],
    }
    values = {
        loop.VALVE_LIMIT: [valve.ctrlrange[1] for valve in valves],
        loop.DISPLACEMENT: [valve.gainprm[0] for valve in valves],
        loop.SERVO_LEAD: [servo_lead(model, servo) for servo in servos],
    }
    width = max(1, *(len(entries) for entries in rows.values()))
    index = np.zeros((len(rows), width), dtype=np.int64)
    for row, entries in rows.items():
        index[row, : len(entries)] = entries
    value = np.zeros((len(values), width))
    for row, entries in values.items():
        value[row, : len(entries)] = entries
    columns = 1 + len(hips) * loop.HIP_WIDTH + len(servos) * loop.SERVO_COLUMNS
    return loop.Layout(
        index=index,
        value=value,
        hips=len(hips),
        servos=len(servos),
        wearers=len(parts.wearers),
        gauges=len(parts.gauges),
        chambers=len(chambered),
        wearer_gain=float(wearer_gain),
        chamber_eta=float(model.actuator_user[valves[0].id, actuator.ETA]),
        columns=columns + len(parts.gauges) + 4 * len(chambered),
    )


def columns(parts, two_chamber_servos=False):
    """(names, units) of the trace's columns; ``two_chamber_servos``: every hip's servo is
    the two-chamber one, whose chamber pressures and their late measurements are logged."""
    names, units = ["t"], ["s"]
    for hip in parts.hips:
        names += [name + hip.suffix for name in loop.HIP_COLUMNS]
        units += loop.HIP_UNITS
    for servo in parts.servos:
        names += [servo.column + servo.suffix, servo.column + "_ref" + servo.suffix]
        units += ["rad", "rad"]
    names += [gauge.column for gauge in parts.gauges]
    units += [gauge.unit for gauge in parts.gauges]
    if two_chamber_servos:
        for hip in parts.hips:
            names += [name + hip.suffix for name in ("pressure_1", "pressure_2",
                      "pressure_measured_1", "pressure_measured_2")]  # fmt: skip
            units += ["Pa"] * 4
    return tuple(names), tuple(units)
