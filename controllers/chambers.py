"""The observer-SMC's belief in the two-chamber servo (``docs/physics.md`` §12).

The observer predicts both chamber pressures P1 and P2 with the plant's own update (the
laminar-turbulent orifice, the chamber volumes at the estimated angle, backward Euler for
both chambers: :func:`exo.core.chambers.chamber_pressures`), then the velocity and the angle
as :func:`exo.controllers.observer.observer_step` does. Two late corrections act on it:

- the angle's innovation on the angle (L1), the velocity (L2) and the load pressure
  P_L = P1 - eta*P2 (L3), this last along (1, -eta)/(1 + eta^2), which leaves the
  pressures' sum m = eta*P1 + P2 alone;
- the chamber transducers' innovation of m (against the estimate of the transducers' own
  delay ago), with the gain L1, along (eta, 1)/(1 + eta^2), which leaves P_L alone. The
  angle sees P_L but never m, which sets the valve's flow gains;
- with a load observer (``controller.observer.load_bandwidth``) and prompt transducers,
  their innovation of P_L along (1, -eta)/(1 + eta^2), on the velocity and on the torque the
  load model lacks, with the load-pressure observer's gains
  (:func:`exo.controllers.observer.load_observer_gains`, its psi1 and psi2 the two-chamber
  servo's load-pressure equivalents).

The SMC's surface asks for a rate of P_L (:func:`exo.controllers.smc.sliding_mode_flow`);
:func:`chamber_valve_current` inverts the direction-dependent flow map for the current that
gives it.

State, preallocated: ``pressures`` (P1, P2 Pa), ``history`` (the ring of past estimates of
m, one per step) and ``cursor`` (as the angle ring's).
"""

from typing import NamedTuple

import numpy as np

from exo.controllers.observer import (
    history_length,
    load_observer_gains,
    past_angle,
    record_angle,
    rotor_step,
    seen_angle,
)  # fmt: skip
from exo.core.chambers import MIN_VOLUME, chamber_pressures, orifice
from exo.core.kernel import kernel


class ChamberState(NamedTuple):
    """The estimate of the chamber pressures and the ring of its past sums m = eta*P1 + P2."""

    pressures: object  # float64[2]: P1, P2 (Pa)
    history: object  # float64[n]: past sums m (Pa)
    cursor: object  # int64[2]: samples recorded, the newest one's slot


def null_pressures(servo, load_pressure):
    """(P1, P2) in Pa at rest with P1 - eta*P2 = ``load_pressure`` (Pa) and P1 + P2 =
    Ps + Pt, the null the plant starts from (``docs/physics.md`` §7)."""
    chambers = servo.chambers
    eta = chambers.eta
    total = servo.supply_pressure + chambers.tank_pressure
    chamber_2 = (total - load_pressure) / (1.0 + eta)
    return total - chamber_2, chamber_2


def new_state(observer_gains, servo, load_pressure):
    """At rest at the null holding ``load_pressure`` (Pa), with a full history; with no
    chambers believed, empty arrays (the load-pressure observer keeps none)."""
    if not servo.chambers.two_chamber:
        return ChamberState(np.zeros(2), np.zeros(1), np.zeros(2, dtype=np.int64))
    pressures = np.array(null_pressures(servo, load_pressure), dtype=np.float64)
    history = np.full(history_length(observer_gains), pressure_sum(servo.chambers, *pressures))
    return ChamberState(pressures, history, np.zeros(2, dtype=np.int64))


@kernel
def pressure_sum(chambers, chamber_1, chamber_2):
    """m = eta*P1 + P2 (Pa): the chamber pressures' part that P_L misses."""
    return chambers.eta * chamber_1 + chamber_2


@kernel
def chamber_volumes(chambers, angle):
    """(V1(theta), V2(theta)) in m^3 at the angle (rad), as the plant bounds them."""
    space_1 = chambers.volume_1 + chambers.displacement_1 * angle
    space_2 = chambers.volume_2 - chambers.displacement_2 * angle
    return (
        max(space_1, MIN_VOLUME * chambers.volume_1),
        max(space_2, MIN_VOLUME * chambers.volume_2),
    )


@kernel
def chamber_valve_current(pressure_rate, angle, velocity, chamber_1, chamber_2, model,
                          drop_floor):  # fmt: skip
    """The valve current (V) that gives P_L = P1 - eta*P2 the rate ``pressure_rate``
    (Pa/s) at the state (angle rad, velocity rad/s, P1 and P2 Pa), the valve's saturation
    applied: the two-chamber flow map inverted,

        P_L' = u*G(sgn u) - (k1*Omega1 + eta*k2*Omega2)*R*omega - Ct*(k1 + eta*k2)*(P1 - P2)
        G(+) = c*(k1*g(Ps - P1) + eta*k2*g(P2 - Pt)),  G(-) = c*(k1*g(P1 - Pt) + eta*k2*g(Ps - P2))

    with k_i = beta_e/V_i(theta), c = Cd*w*sqrt(2/rho)*Kv and g the laminar-turbulent
    orifice: the chamber being filled from the supply, the other emptied to the tank. Each
    drop is floored at ``drop_floor`` (Pa), as the load-pressure inversion floors its one.
    """
    chambers = model.chambers
    space_1, space_2 = chamber_volumes(chambers, angle)
    stiffness_1 = chambers.bulk_modulus / space_1
    weight_2 = chambers.eta * chambers.bulk_modulus / space_2
    flow = (
        pressure_rate
        + (stiffness_1 * chambers.displacement_1 + weight_2 * chambers.displacement_2) * velocity
        + chambers.leakage * (stiffness_1 + weight_2) * (chamber_1 - chamber_2)
    )
    supply, tank = model.supply_pressure, chambers.tank_pressure
    if flow >= 0.0:
        drop_1, drop_2 = supply - chamber_1, chamber_2 - tank
    else:
        drop_1, drop_2 = chamber_1 - tank, supply - chamber_2
    laminar = chambers.laminar_pressure
    gain = chambers.opening_gain * (
        stiffness_1 * orifice(max(drop_1, drop_floor), laminar)[0]
        + weight_2 * orifice(max(drop_2, drop_floor), laminar)[0]
    )
    limit = model.max_valve_current
    return min(max(flow / gain, -limit), limit)


@kernel
def chamber_observer_step(estimate, history, cursor, state, load, measured, valve_current,
                          inertia, load_torque, model, gains):  # fmt: skip
    """Advance the estimate (angle, velocity, P_L) and the chamber pressures by one step
    with the applied valve current (V) and the measurements ``measured`` (angle rad,
    velocity, P_L, P1, P2 Pa), and with a load observer ``load``: the torque (N m) the load
    model lacks, added to ``load_torque``, and its rate (N m/s); see the module docstring."""
    h = gains.timestep
    chambers = model.chambers
    eta = chambers.eta
    spread = 1.0 + eta * eta
    angle = estimate[0]
    velocity = estimate[1]
    innovation = measured[0] - seen_angle(history, cursor, gains)
    seen_sum = past_angle(state.history, state.cursor, gains.pressure_delay, h)
    sum_innovation = pressure_sum(chambers, measured[3], measured[4]) - seen_sum
    load_correction = h * gains.gain_pressure * innovation / spread
    sum_correction = h * gains.gain_angle * sum_innovation / spread
    if gains.load_bandwidth > 0.0:  # the prompt transducers' P_L against the estimate's
        gain_p, gain_w, gain_d = load_observer_gains(model, inertia, gains.load_bandwidth)
        estimated = state.pressures[0] - eta * state.pressures[1]
        missing = measured[3] - eta * measured[4] - estimated
        load_correction += h * gain_p * missing / spread
        estimate[1] = velocity + h * gain_w * missing
        load[1] = gain_d * missing
        load[0] += h * load[1]
    chamber_1 = state.pressures[0] + load_correction + eta * sum_correction
    chamber_2 = state.pressures[1] - eta * load_correction + sum_correction
    chamber_1, chamber_2 = chamber_pressures(
        chamber_1, chamber_2, angle, velocity, valve_current, h, chambers.bulk_modulus,
        chambers.opening_gain, model.supply_pressure, chambers.tank_pressure,
        chambers.volume_1, chambers.volume_2, chambers.displacement_1, chambers.displacement_2,
        chambers.leakage, chambers.laminar_pressure, chambers.relief,
    )  # fmt: skip
    rotor_step(estimate, model, gains, chamber_1 - eta * chamber_2, inertia,
               load_torque + load[0], innovation, h)  # fmt: skip
    state.pressures[0] = chamber_1
    state.pressures[1] = chamber_2
    record_angle(history, cursor, estimate[0])
    record_angle(state.history, state.cursor, pressure_sum(chambers, chamber_1, chamber_2))
