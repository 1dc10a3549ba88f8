"""The hydraulic servo as a MuJoCo user-dynamics actuator.

The actuator's activation is the load pressure P_L (Pa); with spool dynamics it has two
states [x_v (m), P_L]. Its force is Omega1*R*P_L (gain), so ``actuator_force`` is the hip
torque in N m. The hydraulic parameters are written into the compiled model itself
(``actuator_dynprm``), so one callback serves every model in the process and two models
with different hydraulics do not interfere:

    dynprm = [gamma, Cd*w/sqrt(rho), Ps, Omega1*R, Ct, Kv, tau_v]

The valve current is ``ctrl`` (V), clamped by the callback to ``ctrlrange``; P_L is clamped
by MuJoCo to ``actrange`` = [-eta*Ps, Ps].
"""

import contextlib
import threading

import mujoco

from controllers.kernel import kernel
from exo.hydraulics import pressure_rate, spool_rate, valve_flow

GAMMA, ORIFICE, SUPPLY, DISPLACEMENT, LEAKAGE, VALVE_GAIN, SPOOL_TAU = range(7)


def configure(actuator, hydraulics):
    """Write ``hydraulics`` into an MjSpec actuator (before compiling)."""
    actuator.dyntype = mujoco.mjtDyn.mjDYN_USER
    actuator.gaintype = mujoco.mjtGain.mjGAIN_FIXED
    actuator.biastype = mujoco.mjtBias.mjBIAS_NONE
    actuator.actdim = 2 if hydraulics.spool_time_constant > 0 else 1
    actuator.actearly = True  # force from the updated P_L: symplectic in (P_L, omega)
    dynprm = [0.0] * 10
    dynprm[GAMMA] = hydraulics.gamma
    dynprm[ORIFICE] = hydraulics.orifice_coefficient
    dynprm[SUPPLY] = hydraulics.supply_pressure
    dynprm[DISPLACEMENT] = hydraulics.displacement
    dynprm[LEAKAGE] = hydraulics.leakage
    dynprm[VALVE_GAIN] = hydraulics.valve_gain
    dynprm[SPOOL_TAU] = hydraulics.spool_time_constant
    actuator.dynprm = dynprm
    gainprm = [0.0] * 10
    gainprm[0] = hydraulics.displacement
    actuator.gainprm = gainprm
    actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    actuator.ctrlrange = [-hydraulics.max_valve_current, hydraulics.max_valve_current]
    actuator.actlimited = mujoco.mjtLimited.mjLIMITED_TRUE
    actuator.actrange = [hydraulics.min_pressure, hydraulics.supply_pressure]


@kernel
def actuator_rates(valve_current, pressure, hip_velocity, spool_stroke, has_spool, prm):
    """(dx_v/dt, dP_L/dt) of one hydraulic actuator; ``prm`` is its dynprm row.

    Without spool dynamics the stroke is Kv*u and its rate is 0.
    """
    if has_spool:
        stroke = spool_stroke
        stroke_rate = spool_rate(spool_stroke, valve_current, prm[VALVE_GAIN], prm[SPOOL_TAU])
    else:
        stroke = prm[VALVE_GAIN] * valve_current
        stroke_rate = 0.0
    flow = valve_flow(stroke, pressure, prm[SUPPLY], prm[ORIFICE])
    return stroke_rate, pressure_rate(
        flow, hip_velocity, pressure, prm[GAMMA], prm[DISPLACEMENT], prm[LEAKAGE]
    )


def python_act_dyn(m, d, i):
    """mjcb_act_dyn in Python: the readable reference of the native callback."""
    low, high = m.actuator_ctrlrange[i]
    valve_current = min(max(d.ctrl[i], low), high)
    adr = m.actuator_actadr[i]
    n = m.actuator_actnum[i]
    stroke_rate, rate = actuator_rates(
        valve_current,
        d.act[adr + n - 1],
        d.actuator_velocity[i],
        d.act[adr],
        n == 2,
        m.actuator_dynprm[i],
    )
    if n == 2:
        d.act_dot[adr] = stroke_rate
        d.act_dot[adr + 1] = rate
    return rate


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

    ``native`` is the compiled callback from :mod:`exo.native` (a ctypes pointer); None
    installs the Python one. Install after compiling models: MuJoCo cannot compile while a
    Python callback is installed.
    """
    return _CALLBACK.installed(python_act_dyn if native is None else native)
