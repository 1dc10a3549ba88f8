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

With a belief in the two-chamber servo the surface's rate of P_L, H*u0 - psi1*x2 - psi2*x3
(the load-pressure model's psi's cancel), goes through the chambers' flow map instead
(:func:`exo.controllers.chambers.chamber_valve_current`); with a belief in seal friction its
smooth torque joins the load's (``docs/physics.md`` §12).

The ``smc`` controller applies it to the late measurements as if they were the state: the
uncompensated case, whose delay margin is a few milliseconds.
"""

from typing import Literal, NamedTuple

from pydantic import Field

from exo.controllers.base import Controller, no_state
from exo.controllers.chambers import chamber_valve_current
from exo.core.kernel import kernel
from exo.core.load import LoadModel, joint_load
from exo.core.servo_model import ServoModel, seal_friction, valve_current_for
from exo.core.settings import Settings

SATURATION = 0  # boundary-layer switching sat(S/Phi)
SIGN = 1  # discontinuous switching sgn(S)
SWITCHING = {"saturation": SATURATION, "sign": SIGN}


class SmcSettings(Settings):
    """Sliding-mode gains; lambda1 = wc^2, lambda2 = 2*wc put a double pole at -wc."""

    lambda1: float = Field(1600.0, ge=0, description="surface position gain, 1/s^2")
    lambda2: float = Field(80.0, ge=0, description="surface velocity gain, 1/s")
    reaching_gain: float = Field(150.0, ge=0, description="linear reaching gain ks, 1/s")
    switching_gain: float = Field(200.0, ge=0, description="switching gain K, rad/s^3")
    boundary_layer: float = Field(2.0, ge=0, description="boundary layer Phi, rad/s^2")
    switching: Literal[tuple(SWITCHING)] = Field(
        "saturation", description="switching function sat(S/Phi) or sgn(S)"
    )
    pressure_drop_floor: float = Field(
        1e-6,
        gt=0,
        le=1,
        description="least valve pressure drop the current is computed for, x supply pressure "
        "(u = u0/sqrt(max(floor, Ps - sgn(u0) P_L))); about 0.02 calms the valve at the limit",
    )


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
def sliding_mode_flow(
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
    """The valve flow command u0 = H^-1*(phi2*H*u0) of the module docstring, for the state
    and the reference with its first three derivatives.

    ``inertia`` (kg m^2), ``load_torque`` (N m, opposing positive motion) and its rate
    (N m/s) come from the load model; the paper's bench has J fixed and no load.
    """
    per_inertia = 1.0 / inertia
    phi1 = model.damping * per_inertia
    phi2 = model.displacement * per_inertia
    load_acceleration = -load_torque * per_inertia
    load_jerk = -load_torque_rate * per_inertia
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
    return flow_cmd


@kernel
def sliding_mode_current(angle, velocity, pressure, ref, ref1, ref2, ref3, inertia,
                         load_torque, load_torque_rate, model, gains):  # fmt: skip
    """Valve current (V) for the state and the reference with its first three derivatives,
    through the paper's load-pressure flow map (:func:`sliding_mode_flow`)."""
    flow_cmd = sliding_mode_flow(
        angle, velocity, pressure, ref, ref1, ref2, ref3, inertia, load_torque,
        load_torque_rate, model, gains,
    )  # fmt: skip
    return valve_current_for(flow_cmd, pressure, model, gains.drop_floor)


@kernel
def chamber_sliding_mode_current(angle, velocity, chamber_1, chamber_2, ref, ref1, ref2, ref3,
                                 inertia, load_torque, load_torque_rate, model, gains):  # fmt: skip
    """Valve current (V) for the state, the chamber pressures P1 and P2 (Pa) and the
    reference, through the two-chamber flow map: the surface's rate of P_L inverted by
    :func:`exo.controllers.chambers.chamber_valve_current`."""
    eta = model.chambers.eta
    pressure = chamber_1 - eta * chamber_2
    flow_cmd = sliding_mode_flow(
        angle, velocity, pressure, ref, ref1, ref2, ref3, inertia, load_torque,
        load_torque_rate, model, gains,
    )  # fmt: skip
    rate = model.flow_gain * flow_cmd - model.psi1 * velocity - model.psi2 * pressure
    return chamber_valve_current(
        rate, angle, velocity, chamber_1, chamber_2, model, gains.drop_floor
    )


@kernel
def resisting_torque(model, velocity, load_torque):
    """The load torque (N m) with the believed seal friction added at the velocity (rad/s)
    the SMC acts on; the friction's rate is left to the switching term
    (:func:`exo.core.servo_model.seal_friction`), so the load's rate stands for both."""
    return load_torque + seal_friction(model, velocity)


def sliding_mode_gains(settings, servo):
    """SlidingModeGains of SmcSettings for the believed ServoModel."""
    return SlidingModeGains(
        lambda1=settings.lambda1,
        lambda2=settings.lambda2,
        reaching_gain=settings.reaching_gain,
        switching_gain=settings.switching_gain,
        boundary_layer=settings.boundary_layer,
        switching=SWITCHING[settings.switching],
        drop_floor=settings.pressure_drop_floor * servo.supply_pressure,
    )


class SmcGains(NamedTuple):
    """The SMC on the late measurements: its servo and load models and its surface."""

    servo: ServoModel
    load: LoadModel
    sliding_mode: SlidingModeGains


def smc_gains(settings, nominal):
    """SmcGains from the controller settings and the Nominal model."""
    return SmcGains(nominal.servo, nominal.load, sliding_mode_gains(settings.smc, nominal.servo))


@kernel
def smc_step(gains, state, t, measured, reference, pose):
    """The SMC fed the late measurements as if they were the state."""
    angle, velocity, pressure = measured[0], measured[1], measured[2]
    inertia, load_torque, load_rate = joint_load(gains.load, angle, velocity, pose)
    resisting, resisting_rate = resisting_torque(gains.servo, velocity, load_torque), load_rate
    if gains.servo.chambers.two_chamber:
        current = chamber_sliding_mode_current(
            angle, velocity, measured[3], measured[4], reference[0], reference[1],
            reference[2], reference[3], inertia, resisting, resisting_rate, gains.servo,
            gains.sliding_mode,
        )  # fmt: skip
    else:
        current = sliding_mode_current(
            angle, velocity, pressure, reference[0], reference[1], reference[2], reference[3],
            inertia, resisting, resisting_rate, gains.servo, gains.sliding_mode,
        )  # fmt: skip
    return current, angle, load_torque


CONTROLLER = Controller(
    name="smc",
    description="the SMC on the late measurements (the uncompensated case)",
    sections={"smc": SmcSettings()},
    gains=smc_gains,
    new_state=no_state,
    step=smc_step,
    gains_type=SmcGains,
)
