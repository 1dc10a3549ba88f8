"""The two-chamber servo's chamber pressures over one step (``docs/physics.md`` §7): the
laminar-turbulent orifice and backward Euler for both chambers together, solved by Newton's
method. The plant's update (:mod:`exo.physics.actuator`) and the controller's belief in it
(:mod:`exo.controllers.chambers`) both use it.
"""

import math

from exo.core.kernel import kernel

NEWTON_ITERATIONS = 8  # at most, per step (one is what a drop above about 1 MPa needs)
NEWTON_TOLERANCE = 1.0  # Pa: the error left after a Newton step, predicted from its size
MIN_VOLUME = 0.05  # of a chamber's volume: the dead volume it never goes below


@kernel
def orifice(drop, laminar_pressure):
    """Simscape's laminar-turbulent orifice g(dp) = dp/(dp^2 + p_cr^2)^(1/4) (times
    Cd*w*|x_v|*sqrt(2/rho) the flow, m^3/s) and dg/d(dp); reverse flow for dp < 0."""
    laminar = laminar_pressure * laminar_pressure
    square = drop * drop + laminar
    inverse = 1.0 / (square * math.sqrt(math.sqrt(square)))  # (dp^2 + p_cr^2)^(-5/4)
    return drop * square * inverse, (0.5 * drop * drop + laminar) * inverse


@kernel
def turbulent_root(pressure, other, stiffness, opening, source, piston_flow, leakage):
    """The root x (Pa) of the backward-Euler equation of one chamber (below) with a purely
    turbulent orifice (|g| = sqrt|dp|) and the other chamber at ``other``: a quadratic in
    sqrt|source - x|. It lies on the outer side of the laminar-turbulent root."""
    a = 1.0 + stiffness * leakage
    b = stiffness * opening
    c = source - pressure + stiffness * piston_flow + stiffness * leakage * (source - other)
    magnitude = abs(c)
    y = 2.0 * magnitude / (b + math.sqrt(b * b + 4.0 * a * magnitude)) if magnitude > 0.0 else 0.0
    return source - y * y if c >= 0.0 else source + y * y


@kernel
def chamber_pressures(chamber_1, chamber_2, hip_angle, hip_velocity, stroke, dt,
                      bulk_modulus, opening_coefficient, supply_pressure, tank_pressure,
                      volume_1, volume_2, displacement_1, displacement_2, leakage,
                      laminar_pressure, relief):  # fmt: skip
    """(P1, P2) in Pa after ``dt`` (s), the angle and velocity held: the roots of both
    chambers' backward-Euler equations

        F_i(x) = x_i - P_i - k_i*(q*g(s_i - x_i) - m_i - Ct*(x_i - x_j)) = 0

    k_i = dt*beta_e/V_i(theta) (Pa/m^3), V1 + Omega1*R*theta and V2 - Omega2*R*theta never
    below MIN_VOLUME of their own; q = Cd*w*|x_v|*sqrt(2/rho); s_i the port the spool opens
    chamber i to (supply or tank), so q*g(s_i - x_i) is the flow into it (g is odd); m_i
    the piston's flow out of it (Omega1*R*omega, -Omega2*R*omega); Ct the internal leakage
    between them. Newton's method on the pair (the leakage couples them) starts from each
    chamber's turbulent root (:func:`turbulent_root`) and stops when the error its last
    step leaves, |F''|/(2F')*step^2 per chamber, is below NEWTON_TOLERANCE. Each chamber is
    then clipped to [0, relief]: cavitation and the relief valve.
    """
    opening = opening_coefficient * abs(stroke)
    if stroke >= 0.0:
        source_1, source_2 = supply_pressure, tank_pressure
    else:
        source_1, source_2 = tank_pressure, supply_pressure
    stiffness_1 = dt * bulk_modulus / max(volume_1 + displacement_1 * hip_angle,
                                          MIN_VOLUME * volume_1)  # fmt: skip
    stiffness_2 = dt * bulk_modulus / max(volume_2 - displacement_2 * hip_angle,
                                          MIN_VOLUME * volume_2)  # fmt: skip
    flow_1 = displacement_1 * hip_velocity
    flow_2 = -displacement_2 * hip_velocity
    x_1 = turbulent_root(chamber_1, chamber_2, stiffness_1, opening, source_1, flow_1, leakage)
    x_2 = turbulent_root(chamber_2, chamber_1, stiffness_2, opening, source_2, flow_2, leakage)
    laminar = laminar_pressure * laminar_pressure
    metering_1 = stiffness_1 * opening  # k*q
    metering_2 = stiffness_2 * opening
    leak_1 = stiffness_1 * leakage  # k*Ct = -dF1/dx2
    leak_2 = stiffness_2 * leakage
    for _ in range(NEWTON_ITERATIONS):
        drop_1 = source_1 - x_1
        drop_2 = source_2 - x_2
        square_1 = drop_1 * drop_1 + laminar
        square_2 = drop_2 * drop_2 + laminar
        power_1 = square_1 * math.sqrt(math.sqrt(square_1))  # (dp^2 + p_cr^2)^(5/4)
        power_2 = square_2 * math.sqrt(math.sqrt(square_2))
        inverse_1 = 1.0 / power_1
        inverse_2 = 1.0 / power_2
        slope_1 = metering_1 * (0.5 * drop_1 * drop_1 + laminar) * inverse_1
        slope_2 = metering_2 * (0.5 * drop_2 * drop_2 + laminar) * inverse_2
        residual_1 = x_1 - chamber_1 - stiffness_1 * (
            opening * drop_1 * square_1 * inverse_1 - flow_1
        ) + leak_1 * (x_1 - x_2)  # fmt: skip
        residual_2 = x_2 - chamber_2 - stiffness_2 * (
            opening * drop_2 * square_2 * inverse_2 - flow_2
        ) + leak_2 * (x_2 - x_1)  # fmt: skip
        diagonal_1 = 1.0 + slope_1 + leak_1  # dF1/dx1
        diagonal_2 = 1.0 + slope_2 + leak_2
        inverse_determinant = 1.0 / (diagonal_1 * diagonal_2 - leak_1 * leak_2)
        step_1 = (diagonal_2 * residual_1 + leak_1 * residual_2) * inverse_determinant
        step_2 = (diagonal_1 * residual_2 + leak_2 * residual_1) * inverse_determinant
        x_1 -= step_1
        x_2 -= step_2
        # |F''| = k*q*|g''|, g'' = -dp*(dp^2/4 + 3/2*p_cr^2)*(dp^2 + p_cr^2)^(-9/4):
        # the error left is |F''|/(2F')*step^2, compared without a division
        curvature_1 = metering_1 * abs(drop_1) * (0.25 * drop_1 * drop_1 + 1.5 * laminar)
        curvature_2 = metering_2 * abs(drop_2) * (0.25 * drop_2 * drop_2 + 1.5 * laminar)
        if (
            curvature_1 * step_1 * step_1 < 2.0 * NEWTON_TOLERANCE * diagonal_1 * power_1 * square_1
            and curvature_2 * step_2 * step_2
            < 2.0 * NEWTON_TOLERANCE * diagonal_2 * power_2 * square_2
        ):
            break
    return min(max(x_1, 0.0), relief), min(max(x_2, 0.0), relief)
