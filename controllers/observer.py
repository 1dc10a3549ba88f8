"""The delayed-output observer (the paper's eq. 22-25).

    xhat' = A*xhat + B*u0 + [0, a_L, 0] + L*(y(t) - (xhat1(t - D1) + xhat1(t - D2))/2)

with y(t) = theta(t - D) the late measurement. It is a real-time simulation of the
nominal servo model, slowly corrected by the late measurement (Smith-predictor-like).
Its error obeys s + L1*exp(-s*D) = 0: stable while L1*D < pi/2, best near L1*D = 1/e,
hence the default L = [0.37/D, 0, 0].

State lives in preallocated arrays so that a step allocates nothing:
``estimate`` (3: angle rad, velocity rad/s, pressure Pa), ``history`` (the ring of past
angle estimates, one per step) and ``cursor`` (2 ints: the number of samples recorded,
and the newest one's slot).
"""

import math
from typing import Annotated, NamedTuple

import numpy as np
from pydantic import Field

from exo.core.kernel import kernel
from exo.core.servo_model import orifice_step
from exo.core.settings import Settings

OPTIMAL_GAIN_DELAY_PRODUCT = 0.37  # L1*D near 1/e gives the fastest non-oscillating error decay
MIN_DELAY_FOR_GAIN = 0.01  # s: the default gain at delay 0 is 0.37/0.01 = 37 1/s
STABILITY_LIMIT = math.pi / 2  # L1*D beyond this: the estimate's error grows
MAX_LOAD_BANDWIDTH = 2000.0  # rad/s: p*h stays below 0.2 at the 1e-4 s control period


class ObserverSettings(Settings):
    """Delayed-output observer; its gain and delays default from the sensor delay."""

    gain: list[float] = Field(
        [], max_length=3,
        description="[L1 1/s, L2 1/s^2, L3 Pa/(rad s)]; [] = [gain_delay_product/D, 0, 0]",
    )  # fmt: skip
    delays: list[Annotated[float, Field(ge=0, le=10)]] = Field(
        [], max_length=2,
        description="[D1, D2] the estimate is compared at, s; [] = delay_ratio x sensor delay",
    )  # fmt: skip
    gain_delay_product: float = Field(
        OPTIMAL_GAIN_DELAY_PRODUCT, gt=0, lt=STABILITY_LIMIT,
        description="L1*D when gain = [] (stable below pi/2; 1/e is best)",
    )  # fmt: skip
    delay_ratio: float = Field(
        1.0, ge=0, le=3, description="the delay the observer assumes, x the sensor delay"
    )
    load_bandwidth: float = Field(
        0.0, ge=0, le=MAX_LOAD_BANDWIDTH,
        description="the load observer's triple pole, rad/s: the torque the load model lacks "
        "estimated from the prompt pressure (needs sensor.pressure_delay = 0); 0 = off",
    )  # fmt: skip

    def derive(self, sensor_delay, warn):
        """Fill the gain and the delays left empty from the sensor delay (s); returns the
        names of the fields filled. ``warn(message)`` is told of a gain the observer is
        unstable with."""
        filled = []
        if not self.delays:
            self.delays = [self.delay_ratio * sensor_delay] * 2
            filled.append("delays")
        elif len(self.delays) == 1:
            self.delays = self.delays * 2
        if not self.gain:
            delay = 0.5 * sum(self.delays)
            self.gain = [default_gain(delay, self.gain_delay_product), 0.0, 0.0]
            filled.append("gain")
        elif len(self.gain) != 3:
            raise ValueError("controller.observer.gain needs 3 values [L1, L2, L3]")
        else:
            product = self.gain[0] * 0.5 * sum(self.delays)
            if product >= STABILITY_LIMIT:
                warn(
                    f"controller.observer.gain: L1*D = {product:.3g} is beyond pi/2, where the "
                    "observer's error grows (s + L1*exp(-s*D) = 0 has unstable roots)"
                )
        return filled


class ObserverGains(NamedTuple):
    """Observer gains and the two delays it compares its angle estimate at."""

    gain_angle: float  # L1, 1/s
    gain_velocity: float  # L2, 1/s^2
    gain_pressure: float  # L3, Pa/(rad s)
    delay_1: float  # D1, s
    delay_2: float  # D2, s
    timestep: float  # s, the observer's integration step (the control period)
    load_bandwidth: float = 0.0  # rad/s, the load observer's triple pole; 0 = off
    pressure_delay: float = 0.0  # s, the chamber transducers' delay their readings are compared at


def observer_gains(settings, timestep, pressure_delay=None):
    """ObserverGains of derived ObserverSettings at the control period ``timestep`` (s), the
    pressure transducers ``pressure_delay`` (s) late (None: as the angle, the mean of the
    observer's delays)."""
    delay_1, delay_2 = settings.delays
    gain_angle, gain_velocity, gain_pressure = settings.gain
    if pressure_delay is None:
        pressure_delay = 0.5 * (delay_1 + delay_2)
    return ObserverGains(
        gain_angle, gain_velocity, gain_pressure, delay_1, delay_2, timestep,
        settings.load_bandwidth, pressure_delay,
    )  # fmt: skip


def default_gain(delay, gain_delay_product=OPTIMAL_GAIN_DELAY_PRODUCT):
    """L1 = product/D (1/s) for the delay D (s); 0.37/D is the best-damped choice."""
    return gain_delay_product / max(delay, MIN_DELAY_FOR_GAIN)


def history_length(gains):
    """Samples the rings must hold to reach back the longest of D1, D2 and the pressure
    transducers' delay."""
    longest = max(gains.delay_1, gains.delay_2, gains.pressure_delay)
    return int(math.ceil(longest / gains.timestep)) + 2


def new_state(gains, angle=0.0, velocity=0.0, pressure=0.0):
    """(estimate, history, cursor, load) arrays, at rest at the given state with a full
    history and no missing load torque."""
    estimate = np.array([angle, velocity, pressure], dtype=np.float64)
    history = np.full(history_length(gains), angle, dtype=np.float64)
    cursor = np.zeros(2, dtype=np.int64)
    return estimate, history, cursor, np.zeros(2, dtype=np.float64)


@kernel
def ring_index(position, back, size):
    """The ring slot ``back`` samples before ``position`` (0 <= back < size)."""
    index = position - back
    return index + size if index < 0 else index


@kernel
def past_angle(history, cursor, delay, timestep):
    """Linearly interpolated angle estimate ``delay`` seconds before the newest sample."""
    size = history.shape[0]
    recorded, position = cursor[0], cursor[1]
    lag = delay / timestep
    back = int(math.floor(lag))
    fraction = lag - back
    if back > recorded:  # before the start: at rest at the first sample, not yet overwritten
        return history[0]
    later = history[ring_index(position, back, size)]
    if fraction <= 0.0 or back + 1 > recorded:
        return later
    earlier = history[ring_index(position, back + 1, size)]
    return later + fraction * (earlier - later)


@kernel
def seen_angle(history, cursor, gains):
    """The estimate the late measurement is compared with: the mean of the ring's values
    ``gains.delay_1`` and ``gains.delay_2`` late (one read when the two are equal)."""
    seen = past_angle(history, cursor, gains.delay_1, gains.timestep)
    if gains.delay_2 == gains.delay_1:
        return seen  # 0.5 * (x + x) is x to the bit
    return 0.5 * (seen + past_angle(history, cursor, gains.delay_2, gains.timestep))


@kernel
def record_angle(history, cursor, angle):
    """Append the newest angle estimate to the ring."""
    cursor[0] += 1
    position = cursor[1] + 1
    cursor[1] = 0 if position == history.shape[0] else position
    history[cursor[1]] = angle


@kernel
def rotor_step(estimate, model, gains, pressure, inertia, load_torque, innovation, h):
    """Advance the estimated angle and velocity of ``estimate`` over ``h`` (s) under the
    load ``pressure`` (Pa), semi-implicitly in the damping, with the angle ``innovation``
    (rad) weighted by the observer's gains; store the pressure as the estimate's third."""
    angle, velocity = estimate[0], estimate[1]
    drive = (model.displacement * pressure - load_torque) / inertia
    velocity = (velocity + h * (drive + gains.gain_velocity * innovation)) / (
        1.0 + h * model.damping / inertia
    )
    estimate[0] = angle + h * (velocity + gains.gain_angle * innovation)
    estimate[1] = velocity
    estimate[2] = pressure


@kernel
def load_observer_gains(model, inertia, bandwidth):
    """(l_p 1/s, l_w rad/(Pa s^2), l_d N m/(Pa s)): the pressure innovation's gains on the
    estimated pressure, velocity and missing load torque that put the three error poles of
    the servo linearised at a closed valve at -``bandwidth`` (rad/s), for the load's
    inertia (kg m^2) at the estimate (``docs/physics.md`` §4). An open valve adds its
    orifice's slope to the leakage's and slows the missing torque's estimate."""
    phi1 = model.damping / inertia
    phi2 = model.displacement / inertia
    p = bandwidth
    leak = model.psi2
    gain_pressure = 3.0 * p - leak - phi1
    gain_velocity = phi2 - (3.0 * p * p - (leak + gain_pressure) * phi1) / model.psi1
    gain_load = p * p * p * inertia / model.psi1
    return gain_pressure, gain_velocity, gain_load


@kernel
def observer_step(
    estimate,
    history,
    cursor,
    load,
    measured_angle,
    measured_pressure,
    valve_current,
    inertia,
    load_torque,
    model,
    gains,
):
    """Advance the estimate by one step with the applied valve current (V), the late
    angle measurement (rad) and, with a load observer, the prompt load pressure (Pa), which
    corrects the pressure, the velocity and ``load``: the torque (N m) the load model lacks,
    added to ``load_torque``, and its rate (N m/s), which the SMC takes with the model's.

    Semi-implicit Euler as the plant is integrated: the pressure first, its orifice flow
    implicit (:func:`exo.core.servo_model.orifice_step`), the velocity from the new
    pressure (the actuator's ``actearly``) with the damping implicit, then the angle from
    the new velocity.
    """
    h = gains.timestep
    velocity = estimate[1]
    pressure = estimate[2]
    innovation = measured_angle - seen_angle(history, cursor, gains)
    rate = -model.psi1 * velocity - model.psi2 * pressure + gains.gain_pressure * innovation
    if gains.load_bandwidth > 0.0:
        gain_p, gain_w, gain_d = load_observer_gains(model, inertia, gains.load_bandwidth)
        missing = measured_pressure - pressure
        rate += gain_p * missing
        estimate[1] = velocity + h * gain_w * missing
        load[1] = gain_d * missing
        load[0] += h * load[1]
    explicit = pressure + h * rate
    sign = 1.0 if valve_current >= 0.0 else -1.0
    opening = h * model.flow_gain * abs(valve_current)
    pressure = orifice_step(explicit, opening, model.supply_pressure, sign)
    pressure = min(max(pressure, model.min_pressure), model.supply_pressure)
    rotor_step(estimate, model, gains, pressure, inertia, load_torque + load[0], innovation, h)
    record_angle(history, cursor, estimate[0])
