"""Sliding-mode control of the hydraulic servo (the paper's eq. 14-19, corrected).

With the position, velocity and acceleration errors

    e = x1 - r,  e1 = x2 - r',  e2 = (-phi1*x2 + phi2*x3 + a_L) - r''

(a_L = -T_L/J the load's acceleration) the surface S = e2 + lambda2*e1 + lambda1*e is driven
by S' = -ks*S - K*sat(S/Phi):

    phi2*H*u0 = -(phi1^2 - phi2*psi1)*x2 + (phi1*phi2 + phi2*psi2)*x3 + phi1*a_L - a_L'
                + r''' - lambda2*e2 - lambda1*e1 - ks*S - K*sat(S/Phi)
    u = u0 / sqrt(max(floor, Ps - sgn(u0)*P_L)),   then |u| <= u_max

Corrections against the printed paper: the switching term's sign and its missing phi2, the
linear reaching term ks*S (without it the literal gains never leave S(0)), and r''' from a
pre-filtered reference.
"""

from typing import NamedTuple

from controllers.kernel import kernel
from controllers.servo_model import valve_current_for

SATURATION = 0  # boundary-layer switching sat(S/Phi)
SIGN = 1  # discontinuous switching sgn(S)


class SlidingModeGains(NamedTuple):
    """Gains of the sliding surface and its reaching law."""

    lambda1: float  # surface position gain, 1/s^2 (wc^2 puts a double pole at -wc)
    lambda2: float  # surface velocity gain, 1/s (2*wc)
    reaching_gain: float  # ks, 1/s
    switching_gain: float  # K, rad/s^3
    boundary_layer: float  # Phi, rad/s^2
    switching: int  # SATURATION or SIGN
    drop_floor: float  # Pa: the least pressure drop the current is computed for


@kernel
def switching_function(surface, boundary_layer, switching):
    """sat(S/Phi) or sgn(S)."""
    if switching == SIGN or boundary_layer <= 0.0:
        if surface > 0.0:
            return 1.0
        if surface < 0.0:
            return -1.0
        return 0.0
    ratio = surface / boundary_layer
    return min(max(ratio, -1.0), 1.0)


@kernel
def sliding_mode_current(
    angle,
    velocity,
    pressure,
    ref,
    ref1,
    ref2,
    ref3,
    inertia,
    load_torque,
    load_torque_rate,
    model,
    gains,
):
    """Valve current (V) for the state and the reference with its first three derivatives.

    ``inertia`` (kg m^2), ``load_torque`` (N m, opposing positive motion) and its rate
    (N m/s) come from the load model; the paper's bench has J fixed and no load.
    """
    phi1 = model.damping / inertia
    phi2 = model.displacement / inertia
    load_acceleration = -load_torque / inertia
    load_jerk = -load_torque_rate / inertia
    e = angle - ref
    e1 = velocity - ref1
    e2 = (-phi1 * velocity + phi2 * pressure + load_acceleration) - ref2
    surface = e2 + gains.lambda2 * e1 + gains.lambda1 * e
    switching = switching_function(surface, gains.boundary_layer, gains.switching)
    flow_cmd = (
        -(phi1 * phi1 - phi2 * model.psi1) * velocity
        + (phi1 * phi2 + phi2 * model.psi2) * pressure
        + phi1 * load_acceleration
        - load_jerk
        + ref3
        - gains.lambda2 * e2
        - gains.lambda1 * e1
        - gains.reaching_gain * surface
        - gains.switching_gain * switching
    ) / (phi2 * model.flow_gain)
    return valve_current_for(flow_cmd, pressure, model, gains.drop_floor)
