"""The two-chamber servo's chamber pressures over one step (``docs/physics.md`` §7): the
laminar-turbulent orifice and backward Euler per chamber, solved by a monotone Newton
iteration. The plant's update (:mod:`exo.physics.actuator`) and the controller's belief in
it (:mod:`exo.controllers.chambers`) both use it.
"""

import math

from exo.core.kernel import kernel

NEWTON_ITERATIONS = 8  # at most, per chamber and step (about 2 are needed)
NEWTON_TOLERANCE = 100.0  # Pa, of the last step: convergence is quadratic, what remains is << 1 Pa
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
def chamber_pressure(pressure, other, stiffness, opening, source, piston_flow, leakage,
                     laminar_pressure, relief):  # fmt: skip
    """One chamber's pressure (Pa) after a step: the root of the backward-Euler equation

        F(x) = x - P - k*(q*g(source - x) - m - Ct*(x - P_other)) = 0

    k = dt*beta_e/V(theta) (Pa/m^3); q = Cd*w*|x_v|*sqrt(2/rho); ``source`` the port the
    spool opens the chamber to (supply or tank), so q*g(source - x) is the flow into it (g is
    odd: reverse flow when the chamber is above its source); m the piston's flow out of the
    chamber; P_other the other chamber's pressure in the (weak) internal leakage. F
    increases with x; Newton starts from the root with a purely turbulent orifice (|g| <=
    sqrt|dp|), which lies on the outer side of the root, so it converges monotonically.
    Clipped to [0, relief]: cavitation and the relief valve.
    """
    a = 1.0 + stiffness * leakage
    b = stiffness * opening
    c = source - pressure + stiffness * piston_flow + stiffness * leakage * (source - other)
    magnitude = abs(c)
    y = 2.0 * magnitude / (b + math.sqrt(b * b + 4.0 * a * magnitude)) if magnitude > 0.0 else 0.0
    x = source - y * y if c >= 0.0 else source + y * y
    if opening > 0.0:
        for _ in range(NEWTON_ITERATIONS):
            flow, slope = orifice(source - x, laminar_pressure)
            residual = (
                x - pressure - stiffness * (opening * flow - piston_flow - leakage * (x - other))
            )
            step = residual / (1.0 + stiffness * (opening * slope + leakage))
            x -= step
            if abs(step) < NEWTON_TOLERANCE:
                break
    return min(max(x, 0.0), relief)


@kernel
def chamber_pressures(chamber_1, chamber_2, hip_angle, hip_velocity, stroke, dt,
                      bulk_modulus, opening_coefficient, supply_pressure, tank_pressure,
                      volume_1, volume_2, displacement_1, displacement_2, leakage,
                      laminar_pressure, relief):  # fmt: skip
    """(P1, P2) in Pa after ``dt`` (s): backward Euler per chamber, angle and velocity held,
    the internal leakage Gauss-Seidel (chamber 2 sees the new P1). The chamber volumes are
    V1 + Omega1*R*theta and V2 - Omega2*R*theta, never below MIN_VOLUME of their own."""
    opening = opening_coefficient * abs(stroke)
    if stroke >= 0.0:
        source_1, source_2 = supply_pressure, tank_pressure
    else:
        source_1, source_2 = tank_pressure, supply_pressure
    space_1 = max(volume_1 + displacement_1 * hip_angle, MIN_VOLUME * volume_1)
    space_2 = max(volume_2 - displacement_2 * hip_angle, MIN_VOLUME * volume_2)
    new_1 = chamber_pressure(
        chamber_1, chamber_2, dt * bulk_modulus / space_1, opening, source_1,
        displacement_1 * hip_velocity, leakage, laminar_pressure, relief,
    )  # fmt: skip
    new_2 = chamber_pressure(
        chamber_2, new_1, dt * bulk_modulus / space_2, opening, source_2,
        -displacement_2 * hip_velocity, leakage, laminar_pressure, relief,
    )  # fmt: skip
    return new_1, new_2
