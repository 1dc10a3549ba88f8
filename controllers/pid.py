"""PID baseline on the measured angle and velocity, with velocity feedforward.

    u = kff*r' + kp*(r - y) + ki*integral(r - y) + kd*(r' - y')

The integral stops while the valve saturates (conditional integration), so it does not
wind up. ``integral`` is a 1-element array holding the error integral (rad s).
"""

from typing import NamedTuple

from controllers.kernel import kernel


class PidGains(NamedTuple):
    """PID gains on the angle error; the valve current comes out in V."""

    kp: float  # V/rad
    ki: float  # V/(rad s)
    kd: float  # V s/rad
    velocity_feedforward: float  # kff, V s/rad (1/no-load velocity gain)
    max_valve_current: float  # V
    timestep: float  # s


@kernel
def pid_current(integral, measured_angle, measured_velocity, ref, ref1, gains):
    """Valve current (V); advances the error integral by one step."""
    error = ref - measured_angle
    unclamped = (
        gains.velocity_feedforward * ref1
        + gains.kp * error
        + gains.ki * integral[0]
        + gains.kd * (ref1 - measured_velocity)
    )
    limit = gains.max_valve_current
    current = min(max(unclamped, -limit), limit)
    if current == unclamped or unclamped * error < 0.0:
        integral[0] += error * gains.timestep
    return current
