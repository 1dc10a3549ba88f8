"""What every domain is built from: its MJCF, hydraulic servos, delayed sensors and wearer parts.

A domain names its parts (:class:`Parts`); from them and a compiled model come the loop's
:class:`exo.sim.loop.Layout` (addresses), and from them alone the trace's layout
(:mod:`exo.sim.domains.trace`), so no code outside a domain asks which domain it is.
"""

import importlib.resources
import math
from typing import NamedTuple

import mujoco
import numpy as np

from exo.core.load import HIP
from exo.physics import actuator, gait
from exo.sim import loop

INTERPOLATION = {"zoh": 0, "linear": 1, "cubic": 2}
LEG = "leg/leg.xml"  # the one leg, in the exoskeleton, of every model with a wearer
SOLES = ("heel", "forefoot_medial", "forefoot_lateral", "toe")  # the leg's contact spheres


class Servo(NamedTuple):
    """A joint driven by a hydraulic servo, with the three sensors its controller reads."""

    actuator: str
    joint: str
    angle_sensor: str  # jointpos, delayed
    velocity_sensor: str  # jointvel, delayed
    torque_sensor: str  # actuatorfrc of the servo (a pressure transducer), delayed
    suffix: str = ""  # of its trace columns, e.g. "_left"
    driven: int = HIP  # which joint of its leg it drives: exo.core.load.HIP, KNEE or ANKLE
    leg: str = ""  # the prefix of its leg's MJCF names, e.g. "left_"
    columns: tuple = loop.SERVO_COLUMNS  # its trace columns' names, before the suffix


class WearerJoint(NamedTuple):
    """A wearer's joint that follows the periodic reference through a position servo (an
    impedance about the reference: its stiffness and damping)."""

    actuator: str
    joint: str
    gait_joint: int  # exo.core.load.HIP, KNEE or ANKLE
    column: str  # its trace column; the reference's is column + "_ref" (each + suffix)
    leg: int = 0  # the leg it is on: the index of that leg's hydraulic servo in Parts.servos
    suffix: str = ""


class WearerTorque(NamedTuple):
    """The wearer's own torque on a joint of a servo's leg: a motor whose torque is a
    normative moment times ``gain``."""

    actuator: str
    servo: int  # index into Parts.servos: the leg it is on
    gain: float  # N m per N m/kg of normative moment (the mass it acts for, kg)
    moment: int = gait.HIP_MOMENT  # exo.physics.gait.HIP_MOMENT, KNEE_MOMENT or ANKLE_MOMENT


class Panel(NamedTuple):
    """A plot panel (and a video overlay line) of gauges of one quantity."""

    title: str  # the plot's axis label, before the unit
    abbreviation: str  # in the video's overlay


class Gauge(NamedTuple):
    """A sensor (one of its values) logged as it is."""

    sensor: str
    column: str
    unit: str
    component: int = 0
    label: str = ""  # in a plot's legend and the overlay, e.g. "left"
    panel: Panel | None = None  # where it is plotted; None: not plotted
    joint: str = ""  # the joint whose value it is, posed in a video; "": none


class Parts(NamedTuple):
    """The parts of a domain's model the loop drives and logs."""

    servos: tuple
    wearer_joints: tuple = ()
    wearers: tuple = ()
    gauges: tuple = ()


def leg_servo(prefix, suffix=""):
    """The hydraulic hip Servo of a leg of ``models/leg/leg.xml`` attached with ``prefix``,
    its trace columns suffixed with ``suffix``."""
    names = ("hip", "hip", "hip_angle", "hip_velocity", "hip_torque")
    return Servo(*(prefix + name for name in names), suffix, HIP, prefix)


def model_path(relative):
    """The path of a file under the package's ``models/`` (installed as ``exo.models``)."""
    path = importlib.resources.files("exo.models").joinpath(relative)
    if not path.is_file():
        raise FileNotFoundError(f"model file '{relative}' is not in the installed package")
    return path


def load_spec(relative, timestep):
    """MjSpec of an MJCF under ``models/`` with the scenario's timestep (s), sized for the
    hydraulic servos' user data (``actuator.NUSER`` values per actuator)."""
    spec = mujoco.MjSpec.from_file(str(model_path(relative)))
    spec.option.timestep = timestep
    spec.nuser_actuator = actuator.NUSER
    return spec


def attach_leg(spec, site, prefix):
    """Attach the leg of ``models/leg/leg.xml`` (the subtree of its thigh, with the actuators,
    sensors and keyframes on it) at a site of ``spec``, its names prefixed with ``prefix``;
    returns the attached thigh."""
    leg = load_spec(LEG, spec.option.timestep)  # the same options: nothing conflicts
    return spec.site(site).attach_body(leg.body("thigh"), prefix, "")


def history_samples(delay, timestep):
    """Ring-buffer samples that cover ``delay`` (s) at ``timestep`` (s), with one to spare."""
    if delay <= 0:
        return 0
    return int(math.ceil(delay / timestep - 1e-9)) + 2


def chamber_gauges(servo):
    """The names of a two-chamber Servo's P1 and P2 gauge actuators and of their sensors."""
    return tuple(f"{servo.actuator}_chamber_{k}" for k in (1, 2)), tuple(
        f"{servo.actuator}_pressure_{k}" for k in (1, 2)
    )


def add_chamber_gauges(spec, servo):
    """A rig's two chamber pressure transducers: two actuators on the servo's joint with no
    transmission (gear 0, so they apply no force) whose force is their ``ctrl``, which the
    loop sets to P1 and P2 (Pa) each step, and their ``actuatorfrc`` sensors, which MuJoCo
    can delay as it delays the others (it cannot delay an activation). Their readings are
    one timestep older than the load pressure's: the servo's force is computed early."""
    actuators, sensors = chamber_gauges(servo)
    for actuator_name, sensor_name in zip(actuators, sensors, strict=True):
        gauge = spec.add_actuator(
            name=actuator_name, target=servo.joint, trntype=mujoco.mjtTrn.mjTRN_JOINT
        )
        gauge.gear = [0.0] * 6
        gauge.gainprm = [1.0] + [0.0] * 9
        gauge.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        spec.add_sensor(
            name=sensor_name, type=mujoco.mjtSensor.mjSENS_ACTUATORFRC,
            objtype=mujoco.mjtObj.mjOBJ_ACTUATOR, objname=actuator_name,
        )  # fmt: skip


def delay_sensors(spec, parts, sensor):
    """Give every servo's sensors the transport delays (SensorSettings: the angle's and
    velocity's, the pressure transducers') as native MuJoCo delays, the ring buffers sized
    from them; a two-chamber servo gets its two chamber pressure transducers
    (:func:`add_chamber_gauges`)."""
    for servo in parts.servos:
        delays = {servo.angle_sensor: sensor.delay, servo.velocity_sensor: sensor.delay}
        pressures = (servo.torque_sensor,)
        if spec.actuator(servo.actuator).userdata[actuator.MODEL] == actuator.TWO_CHAMBER:
            add_chamber_gauges(spec, servo)
            pressures += chamber_gauges(servo)[1]
        pressure_delay = sensor.delay if sensor.pressure_delay is None else sensor.pressure_delay
        delays |= dict.fromkeys(pressures, pressure_delay)
        for name, delay in delays.items():
            delayed = spec.sensor(name)
            delayed.nsample = history_samples(delay, spec.option.timestep)
            delayed.delay = float(delay)
            delayed.interp = INTERPOLATION[sensor.interp]


FRICTION_TIME_CONSTANT = 5  # timesteps: the seal friction constraint's solref time constant


def configure_servos(spec, parts, hydraulics):
    """Every servo's hydraulic actuator, and the piston's viscous and seal (Coulomb) friction
    on its joint, as MuJoCo's joint damping and frictionloss. The friction constraint is
    made stiff (a time constant of a few steps instead of MuJoCo's 0.02 s), so that sliding
    at joint speeds of a few tenths of a rad/s already meets the full Coulomb force, and the
    rotor sticks to within micro-radians below it."""
    if spec.option.integrator == mujoco.mjtIntegrator.mjINT_RK4:
        raise ValueError("the hydraulic servo's update assumes an Euler or implicit integrator")
    for servo in parts.servos:
        actuator.configure(spec, spec.actuator(servo.actuator), hydraulics)
        joint = spec.joint(servo.joint)
        joint.damping[0] = hydraulics.damping
        joint.frictionloss = hydraulics.coulomb_friction * hydraulics.radius
        joint.solref_friction = [FRICTION_TIME_CONSTANT * spec.option.timestep, 1.0]


def two_chamber(model, servo):
    """Whether a Servo in a compiled model is the two-chamber one."""
    valve = model.actuator(servo.actuator)
    return model.actuator_user[valve.id, actuator.MODEL] == actuator.TWO_CHAMBER


def joint_lead(model, position):
    """How far (s) a wearer joint's target leads its reference: kv/kp of its position
    servo (a compiled actuator), the velocity feedforward that cancels the servo's damping,
    plus half a timestep, so that the target held over a step is the reference at the
    step's midpoint (second order in dt)."""
    return -position.biasprm[2] / position.gainprm[0] + 0.5 * model.opt.timestep


def layout(model, parts):
    """The loop's Layout of a compiled model."""
    servos = parts.servos
    valves = [model.actuator(servo.actuator) for servo in servos]
    joints = [model.actuator(joint.actuator) for joint in parts.wearer_joints]
    chambered = [s for s, servo in enumerate(servos) if two_chamber(model, servo)]

    def sensors(names):
        return [model.sensor(name).adr[0] for name in names]

    gauges = [chamber_gauges(servos[s]) for s in chambered]
    for actuator_names, sensor_names in gauges:
        ids = [model.actuator(name).id for name in actuator_names]
        addresses = sensors(sensor_names)
        if ids[1] != ids[0] + 1 or addresses[1] != addresses[0] + 1:
            raise ValueError("a servo's chamber gauges must be adjacent actuators and sensors")

    rows = {
        loop.VALVE: [valve.id for valve in valves],
        loop.PRESSURE_ACT: [valve.actadr[0] + valve.actnum[0] - 1 for valve in valves],
        loop.ANGLE_SENSOR: sensors(servo.angle_sensor for servo in servos),
        loop.VELOCITY_SENSOR: sensors(servo.velocity_sensor for servo in servos),
        loop.TORQUE_SENSOR: sensors(servo.torque_sensor for servo in servos),
        loop.SERVO_QPOS: [model.joint(servo.joint).qposadr[0] for servo in servos],
        loop.SERVO_QVEL: [model.joint(servo.joint).dofadr[0] for servo in servos],
        loop.SERVO_JOINT: [servo.driven for servo in servos],
        loop.JOINT_CTRL: [joint.id for joint in joints],
        loop.JOINT_GAIT: [joint.gait_joint for joint in parts.wearer_joints],
        loop.JOINT_LEG: [joint.leg for joint in parts.wearer_joints],
        loop.JOINT_QPOS: [model.joint(joint.joint).qposadr[0] for joint in parts.wearer_joints],
        loop.WEARER_CTRL: [model.actuator(wearer.actuator).id for wearer in parts.wearers],
        loop.WEARER_SERVO: [wearer.servo for wearer in parts.wearers],
        loop.WEARER_MOMENT: [wearer.moment for wearer in parts.wearers],
        loop.GAUGE_SENSOR: [model.sensor(g.sensor).adr[0] + g.component for g in parts.gauges],
        loop.CHAMBER_ACT: [valves[s].actadr[0] + valves[s].actnum[0] - 2 for s in chambered],
        loop.CHAMBER_SERVO: chambered,
        loop.CHAMBER_GAUGE: [model.actuator(names[0]).id for names, _ in gauges],
        loop.CHAMBER_SENSOR: [model.sensor(names[0]).adr[0] for _, names in gauges],
    }
    values = {
        loop.VALVE_LIMIT: [valve.ctrlrange[1] for valve in valves],
        loop.DISPLACEMENT: [valve.gainprm[0] for valve in valves],
        loop.JOINT_LEAD: [joint_lead(model, joint) for joint in joints],
        loop.WEARER_GAIN: [wearer.gain for wearer in parts.wearers],
    }
    width = max(1, *(len(entries) for entries in rows.values()))
    index = np.zeros((len(rows), width), dtype=np.int64)
    for row, entries in rows.items():
        index[row, : len(entries)] = entries
    value = np.zeros((len(values), width))
    for row, entries in values.items():
        value[row, : len(entries)] = entries
    columns = 1 + len(servos) * loop.SERVO_WIDTH + len(joints) * loop.WEARER_JOINT_COLUMNS
    return loop.Layout(
        index=index,
        value=value,
        servos=len(servos),
        wearer_joints=len(joints),
        wearers=len(parts.wearers),
        gauges=len(parts.gauges),
        chambers=len(chambered),
        chamber_eta=float(model.actuator_user[valves[0].id, actuator.ETA]),
        columns=columns + len(parts.gauges) + 4 * len(chambered),
    )
