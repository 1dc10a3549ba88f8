"""What every controller is: its settings, how its gains and state are made, and its step.

A controller's step is a ``@kernel`` with one signature for all of them::

    step(gains, state, t, measured, reference, pose) -> (valve_current V, theta_hat rad,
                                                         load_torque N m)

``measured`` is the late (and noisy) (angle rad, velocity rad/s, load pressure Pa, P1 Pa,
P2 Pa) of the servo's joint the sensors report, the chamber pressures NaN where the servo
has none; ``reference`` that joint's reference and its first three derivatives (rad,
rad/s, rad/s^2, rad/s^3); ``pose`` the leg's hip, knee and ankle references, each with
three derivatives: the other joints' motion, which the leg's load model needs
(:func:`exo.core.load.joint_load`). ``theta_hat`` is
the angle the controller acts on and ``load_torque`` its model of the leg's load, both
for the log. ``gains`` is a NamedTuple of the controller's own type (the compiled loop is
specialised on it), ``state`` a NamedTuple of preallocated arrays.
"""

import dataclasses
from collections.abc import Callable
from typing import NamedTuple

from exo.core.load import LoadModel
from exo.core.servo_model import ServoModel


class Nominal(NamedTuple):
    """What a controller's gains are computed from: its beliefs and the loop's timing."""

    servo: ServoModel  # the servo it believes in
    load: LoadModel  # the leg (or fixed inertia) it believes in
    control_period: float  # s
    delay: float  # s, the transport delay of the measurements
    stride_time: float = 0.0  # s, the reference's stride (0: not periodic)
    stride_lag: float = 0.0  # s, this joint's gait behind the reference's (a walker's right leg)
    pressure_delay: float | None = None  # s, the pressure transducers' own; None: ``delay``


@dataclasses.dataclass(frozen=True)
class Controller:
    """A controller kind, as listed in :mod:`exo.controllers.registry`."""

    name: str  # the kind in scenarios (``controller.kind``)
    description: str  # one line
    sections: dict  # {name: default}: the ``controller.NAME`` settings sections it reads
    gains: Callable  # (ControllerSettings, Nominal) -> gains NamedTuple
    new_state: Callable  # (gains, angle rad, pressure Pa) -> state NamedTuple, at rest
    step: Callable  # the @kernel step; see the module docstring
    gains_type: type  # the NamedTuple type ``gains`` returns


class Stateless(NamedTuple):
    """The state of a controller that keeps none."""


def no_state(gains, angle, pressure):
    """The new_state of a controller that keeps none."""
    return Stateless()
