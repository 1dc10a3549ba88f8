"""The third-order servo model the controllers assume (paper notation, SI units).

    theta'  = omega
    omega'  = (displacement*P_L - damping*omega - T_L) / J
    P_L'    = -psi1*omega - psi2*P_L + H*u0,     u0 = sqrt(Ps - sgn(u)*P_L) * u

phi1 = damping/J and phi2 = displacement/J are formed from the inertia J the load model
gives (:mod:`exo.core.load`), which changes with the configuration of the leg.
"""

import math
from typing import NamedTuple

from exo.core.kernel import kernel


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
