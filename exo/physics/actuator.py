"""The hydraulic servo as a MuJoCo user-dynamics actuator.

The actuator's last activation is the load pressure P_L (Pa), its force Omega1*R*P_L
(gain), so ``actuator_force`` is the hip torque in N m in both servo models. Its
activations are

    load-pressure model:  [P_L],      with spool dynamics [x_v (m), P_L]
    two-chamber model:    [P2, P_L],  with spool dynamics [x_v, P2, P_L]

(P1 = P_L + eta*P2). The hydraulic parameters are written into the compiled model itself,
as the actuator's user data (``actuator_user``, :data:`PARAMETERS` in this order), so one
callback serves every model in the process and two models with different hydraulics do not
interfere.

Each step the callback computes the servo's states one timestep on (backward Euler with
the hip velocity held, :mod:`exo.physics.hydraulics`) and returns the rates that carry MuJoCo's
explicit Euler step exactly there. The valve current is ``ctrl`` (V), clamped by the
callback to ``ctrlrange``.
"""

import contextlib
import math
import threading

import mujoco

from exo.core.chambers import chamber_pressures
from exo.core.kernel import kernel
from exo.physics.hydraulics import load_pressure_step, spool_stroke

LOAD_PRESSURE, TWO_CHAMBER = 0, 1
MODELS = {"load-pressure": LOAD_PRESSURE, "two-chamber": TWO_CHAMBER}
PARAMETERS = (
    "model",  # LOAD_PRESSURE or TWO_CHAMBER
    "timestep",  # s: the step the update is computed over
    "spool_decay",  # exp(-dt/tau_v); 0 without spool dynamics
    "valve_gain",  # Kv, m/V
    "supply_pressure",  # Pa
    "displacement",  # Omega1*R, m^3/rad
    "leakage",  # Ct, m^3/(Pa s)
    "gamma",  # load-pressure: 2*(1 + eta^2)*beta_e/Vt, Pa/m^3
    "orifice",  # load-pressure: Cd*w/sqrt(rho)
    "bulk_modulus",  # two-chamber: beta_e, Pa
    "chamber_orifice",  # two-chamber: Cd*w*sqrt(2/rho)
    "tank_pressure",  # Pa
    "volume_1",  # m^3
    "volume_2",  # m^3
    "displacement_2",  # Omega2*R, m^3/rad
    "eta",  # Omega2/Omega1
    "laminar_pressure",  # p_cr, Pa
    "relief",  # Pa
)
(
    MODEL, TIMESTEP, SPOOL_DECAY, VALVE_GAIN, SUPPLY, DISPLACEMENT, LEAKAGE, GAMMA, ORIFICE,
    BULK_MODULUS, CHAMBER_ORIFICE, TANK, VOLUME_1, VOLUME_2, DISPLACEMENT_2, ETA, LAMINAR,
    RELIEF,
) = range(len(PARAMETERS))  # fmt: skip
NUSER = len(PARAMETERS)


def parameters(hydraulics, timestep):
    """The user-data row of an actuator with ``hydraulics``, stepped every ``timestep`` (s)."""
    tau = hydraulics.spool_time_constant
    values = {
        "model": MODELS[hydraulics.servo_model],
        "timestep": timestep,
        "spool_decay": math.exp(-timestep / tau) if tau > 0 else 0.0,
        "valve_gain": hydraulics.valve_gain,
        "supply_pressure": hydraulics.supply_pressure,
        "displacement": hydraulics.displacement,
        "leakage": hydraulics.leakage,
        "gamma": hydraulics.gamma,
        "orifice": hydraulics.orifice_coefficient,
        "bulk_modulus": hydraulics.bulk_modulus,
        "chamber_orifice": hydraulics.chamber_orifice_coefficient,
        "tank_pressure": hydraulics.tank_pressure,
        "volume_1": hydraulics.volume_1,
        "volume_2": hydraulics.volume_2,
        "displacement_2": hydraulics.area_2 * hydraulics.radius,
        "eta": hydraulics.eta,
        "laminar_pressure": hydraulics.laminar_pressure,
        "relief": hydraulics.relief,
    }
    return [float(values[name]) for name in PARAMETERS]


def configure(spec, actuator, hydraulics):
    """Write ``hydraulics`` into an MjSpec actuator of ``spec`` (before compiling)."""
    spec.nuser_actuator = NUSER
    states = 1 if hydraulics.servo_model == "load-pressure" else 2
    actuator.dyntype = mujoco.mjtDyn.mjDYN_USER
    actuator.gaintype = mujoco.mjtGain.mjGAIN_FIXED
    actuator.biastype = mujoco.mjtBias.mjBIAS_NONE
    actuator.actdim = states + (1 if hydraulics.spool_time_constant > 0 else 0)
    actuator.actearly = True  # force from the updated P_L: symplectic in (P_L, omega)
    actuator.userdata = parameters(hydraulics, spec.option.timestep)
    gainprm = [0.0] * 10
    gainprm[0] = hydraulics.displacement
    actuator.gainprm = gainprm
    actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    actuator.ctrlrange = [-hydraulics.max_valve_current, hydraulics.max_valve_current]
    actuator.actlimited = mujoco.mjtLimited.mjLIMITED_TRUE
    actuator.actrange = [hydraulics.min_pressure, hydraulics.max_pressure]


@kernel
def servo_update(valve_current, act, adr, n, hip_angle, hip_velocity, prm):
    """The servo's states one step on: (x_v, P2, P_L) (x_v and P2 as they are where the
    model has none); ``act`` holds the activations from ``adr``, ``n`` of them, ``prm`` the
    user-data row."""
    two_chamber = prm[MODEL] == TWO_CHAMBER
    has_spool = n == (3 if two_chamber else 2)
    if has_spool:
        stroke = spool_stroke(act[adr], valve_current, prm[VALVE_GAIN], prm[SPOOL_DECAY])
    else:
        stroke = prm[VALVE_GAIN] * valve_current
    dt = prm[TIMESTEP]
    pressure = act[adr + n - 1]
    if not two_chamber:
        new = load_pressure_step(
            pressure, hip_velocity, stroke, dt, prm[GAMMA], prm[ORIFICE], prm[SUPPLY],
            prm[DISPLACEMENT], prm[LEAKAGE],
        )  # fmt: skip
        return stroke, 0.0, new
    chamber_2 = act[adr + n - 2]
    chamber_1, chamber_2 = chamber_pressures(
        pressure + prm[ETA] * chamber_2, chamber_2, hip_angle, hip_velocity, stroke, dt,
        prm[BULK_MODULUS], prm[CHAMBER_ORIFICE], prm[SUPPLY], prm[TANK], prm[VOLUME_1],
        prm[VOLUME_2], prm[DISPLACEMENT], prm[DISPLACEMENT_2], prm[LEAKAGE], prm[LAMINAR],
        prm[RELIEF],
    )  # fmt: skip
    return stroke, chamber_2, chamber_1 - prm[ETA] * chamber_2


@kernel
def write_rates(act, act_dot, adr, n, stroke, chamber_2, pressure, prm):
    """Write the rates that carry MuJoCo's Euler step from ``act`` to the new states, and
    return the load pressure's."""
    dt = prm[TIMESTEP]
    two_chamber = prm[MODEL] == TWO_CHAMBER
    if n == (3 if two_chamber else 2):
        act_dot[adr] = (stroke - act[adr]) / dt
    if two_chamber:
        act_dot[adr + n - 2] = (chamber_2 - act[adr + n - 2]) / dt
    rate = (pressure - act[adr + n - 1]) / dt
    act_dot[adr + n - 1] = rate
    return rate


@kernel
def hydraulic_rates(valve_current, act, act_dot, adr, n, hip_angle, hip_velocity, prm):
    """Advance one servo (:func:`servo_update`, :func:`write_rates`); returns the load
    pressure's rate. An actuator without hydraulic parameters (a model compiled from a
    spec the project did not configure, such as the load model's) has no dynamics."""
    if prm[TIMESTEP] <= 0.0:
        for k in range(n):
            act_dot[adr + k] = 0.0
        return 0.0
    stroke, chamber_2, pressure = servo_update(
        valve_current, act, adr, n, hip_angle, hip_velocity, prm
    )
    return write_rates(act, act_dot, adr, n, stroke, chamber_2, pressure, prm)


def python_act_dyn(m, d, i):
    """mjcb_act_dyn in Python: the readable reference of the native callback."""
    low, high = m.actuator_ctrlrange[i]
    valve_current = min(max(d.ctrl[i], low), high)
    return hydraulic_rates(
        valve_current, d.act, d.act_dot, m.actuator_actadr[i], m.actuator_actnum[i],
        d.actuator_length[i], d.actuator_velocity[i], m.actuator_user[i],
    )  # fmt: skip


class _Callback:
    """The process-wide act_dyn slot, shared by nested and concurrent users; whatever was
    installed before the first user comes back after the last."""

    def __init__(self):
        self.lock = threading.Lock()
        self.users = 0
        self.function = None
        self.previous = None

    @contextlib.contextmanager
    def installed(self, function):
        with self.lock:
            if self.users and self.function is not function:
                raise RuntimeError(
                    "another hydraulic act_dyn callback (Python or native) is in use"
                )
            if not self.users:
                self.previous = mujoco.get_mjcb_act_dyn()
                mujoco.set_mjcb_act_dyn(function)
                self.function = function
            self.users += 1
        try:
            yield
        finally:
            with self.lock:
                self.users -= 1
                if not self.users:
                    mujoco.set_mjcb_act_dyn(self.previous)
                    self.function = self.previous = None


_CALLBACK = _Callback()


def hydraulic_callback(native=None):
    """Context manager that installs the hydraulic act_dyn callback and removes it on exit.

    ``native`` is the compiled callback from :mod:`exo.sim.native` (a ctypes pointer); None
    installs the Python one. Install after compiling models: MuJoCo cannot compile while a
    Python callback is installed.
    """
    return _CALLBACK.installed(python_act_dyn if native is None else native)
