"""The third-order servo model the controllers assume (paper notation, SI units).

    theta'  = omega
    omega'  = (displacement*P_L - damping*omega - T_L) / J
    P_L'    = -psi1*omega - psi2*P_L + H*u0,     u0 = sqrt(Ps - sgn(u)*P_L) * u

phi1 = damping/J and phi2 = displacement/J are formed from the inertia J the load model
gives (:mod:`exo.core.load`), which changes with the configuration of the leg.

A belief in the two-chamber servo adds its chambers (:class:`ChamberModel`, the flow map of
``docs/physics.md`` §12, :mod:`exo.controllers.chambers`), a belief in seal friction its
Coulomb torque.
"""

import math
from typing import NamedTuple

from exo.core.kernel import kernel

FRICTION_VELOCITY = 0.02  # rad/s: omega_s of the smooth sign tanh(omega/omega_s) of seal friction


class ChamberModel(NamedTuple):
    """The two-chamber servo a controller believes in (``two_chamber`` False: none)."""

    two_chamber: bool = False
    bulk_modulus: float = 0.0  # beta_e, Pa
    volume_1: float = 0.0  # V1 at theta = 0, m^3
    volume_2: float = 0.0  # V2 at theta = 0, m^3
    displacement_1: float = 0.0  # Omega1*R, m^3/rad
    displacement_2: float = 0.0  # Omega2*R, m^3/rad
    eta: float = 0.0  # Omega2/Omega1
    opening_gain: float = 0.0  # Cd*w*sqrt(2/rho)*Kv: metering per volt, m^3/(s V sqrt(Pa))
    tank_pressure: float = 0.0  # Pt, Pa
    laminar_pressure: float = 1.0  # p_cr, Pa
    relief: float = 0.0  # Pa
    leakage: float = 0.0  # Ct, m^3/(Pa s)


class ServoModel(NamedTuple):
    """Nominal servo coefficients; see the module docstring for the equations."""

    damping: float  # b*R^2, N m s/rad
    displacement: float  # Omega1*R, m^3/rad (torque per pressure, N m/Pa)
    psi1: float  # gamma*Omega1*R, Pa/rad
    psi2: float  # gamma*Ct, 1/s
    flow_gain: float  # H = gamma*Cd*w*Kv/sqrt(rho), Pa/(s V sqrt(Pa))
    supply_pressure: float  # Ps, Pa
    min_pressure: float  # -eta*Ps, Pa (lowest reachable load pressure)
    max_valve_current: float  # |u| limit, V
    coulomb_torque: float = 0.0  # F_c*R, the seal friction's torque, N m
    chambers: ChamberModel = ChamberModel()  # the chambers, when believed two-chamber


@kernel
def pressure_drop(valve_current, pressure, supply_pressure):
    """Pressure across the metering orifice, Ps - sgn(u)*P_L, never negative (Pa)."""
    if valve_current >= 0.0:
        drop = supply_pressure - pressure
    else:
        drop = supply_pressure + pressure
    return max(drop, 0.0)


@kernel
def valve_current_for(flow_cmd, pressure, model, drop_floor):
    """Invert u0 -> u with the valve's saturation applied (V).

    The pressure drop is floored at ``drop_floor`` (Pa): as P_L nears the supply the valve
    passes no flow whatever the current, and the inversion would only chatter at the limit.
    """
    drop = max(pressure_drop(flow_cmd, pressure, model.supply_pressure), drop_floor)
    current = flow_cmd / math.sqrt(drop)
    limit = model.max_valve_current
    return min(max(current, -limit), limit)


@kernel
def orifice_step(explicit, opening, supply_pressure, sign):
    """The load pressure P_new (Pa) solving P_new = explicit + sign*opening*sqrt(Ps - sign*P_new):
    a step whose orifice flow is implicit (backward Euler), everything else in ``explicit``;
    ``opening`` = dt*H*|u| (>= 0), ``sign`` = sgn(u).

    With y = sqrt(Ps - sign*P_new) >= 0 it is the quadratic y^2 + opening*y - c = 0,
    c = Ps - sign*explicit, so the valve never drives P_L past sign*Ps; with c <= 0 it
    passes no flow. Explicit Euler instead overshoots and alternates near that zero.
    """
    c = supply_pressure - sign * explicit
    if c <= 0.0:
        return explicit
    y = 2.0 * c / (opening + math.sqrt(opening * opening + 4.0 * c))  # no cancellation
    return sign * (supply_pressure - y * y)


@kernel
def seal_friction(model, velocity):
    """The believed seal friction torque F_c*R*tanh(omega/omega_s) (N m, opposing
    positive motion) at the estimate's velocity (rad/s): a smooth sign, FRICTION_VELOCITY
    wide. Its rate is not modelled: at each reversal the smooth sign's derivative peaks at
    F_c*R/omega_s times the acceleration where the seals' real force jumps, and fed
    forward that spike throws a light rotor off its reference (docs/physics.md section 12)."""
    if model.coulomb_torque <= 0.0:
        return 0.0
    return model.coulomb_torque * math.tanh(velocity / FRICTION_VELOCITY)
