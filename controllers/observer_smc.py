"""The paper's proposal: the sliding-mode controller on the delayed-output observer's states.

Each step the SMC (:mod:`exo.controllers.smc`) computes the valve current from the observer's
estimate of (angle, velocity, load pressure) and the load model's inertia and load at that
estimate; the observer (:mod:`exo.controllers.observer`) then advances its estimate with that
current and the late angle measurement. With a belief in the two-chamber servo both do so
through its chambers (:mod:`exo.controllers.chambers`); with a belief in seal friction its
smooth torque joins the load model's in both (``docs/physics.md`` §12).
"""

from typing import NamedTuple

from exo.controllers import chambers, learning, observer
from exo.controllers.base import Controller
from exo.controllers.learning import LearningGains, LearningSettings
from exo.controllers.observer import ObserverGains, ObserverSettings, observer_step
from exo.controllers.smc import (
    SlidingModeGains,
    SmcSettings,
    chamber_sliding_mode_current,
    resisting_torque,
    sliding_mode_current,
    sliding_mode_gains,
)
from exo.core.kernel import kernel
from exo.core.load import LoadModel, joint_load
from exo.core.servo_model import ServoModel


class ObserverSmcGains(NamedTuple):
    """The believed servo and load, the surface and the observer."""

    servo: ServoModel
    load: LoadModel
    sliding_mode: SlidingModeGains
    observer: ObserverGains
    learning: LearningGains


class ObserverState(NamedTuple):
    """The observer's estimate (angle rad, velocity rad/s, pressure Pa), the ring of past
    angle estimates and its cursor, the load observer's missing torque, and what the stride
    learning has learnt."""

    estimate: object  # float64[3]
    history: object  # float64[n]
    cursor: object  # int64[2]: samples recorded, the newest one's slot
    load: object  # float64[2]: the load observer's torque the model lacks (N m), its rate (N m/s)
    learning: object  # float64[n]: the stride learning's state (exo.controllers.learning)
    chambers: object  # ChamberState: the chamber pressures' estimate (exo.controllers.chambers)


def gains(settings, nominal):
    """ObserverSmcGains from the controller settings and the Nominal model."""
    observer_gains = observer.observer_gains(
        settings.observer, nominal.control_period, nominal.pressure_delay
    )
    believed_delay = 0.5 * (observer_gains.delay_1 + observer_gains.delay_2)
    return ObserverSmcGains(
        servo=nominal.servo,
        load=nominal.load,
        sliding_mode=sliding_mode_gains(settings.smc, nominal.servo),
        observer=observer_gains,
        learning=learning.learning_gains(
            settings.learning,
            nominal.stride_time,
            believed_delay,
            nominal.control_period,
            nominal.stride_lag,
        ),
    )


def new_state(gains, angle, pressure):
    """At rest at ``angle`` (rad) and ``pressure`` (Pa), with a full history and nothing
    learnt."""
    return ObserverState(
        *observer.new_state(gains.observer, angle=angle, pressure=pressure),
        learning.new_state(gains.learning),
        chambers.new_state(gains.observer, gains.servo, pressure),
    )


@kernel(inline=True)
def step(gains, state, t, measured, reference, pose):
    """The SMC on the estimate towards the reference less the learnt correction, then the
    observer advanced with its current, and the learning given the late angle."""
    estimate = state.estimate
    inertia, load_torque, load_rate = joint_load(gains.load, estimate[0], estimate[1], pose)
    believed = resisting_torque(gains.servo, estimate[1], load_torque)
    resisting = believed + state.load[0]  # the load observer's missing torque (0 without)
    resisting_rate = load_rate + state.load[1]
    v, v1, v2, v3 = learning.correction(gains.learning, state.learning, t)
    theta_hat = estimate[0]
    if gains.servo.chambers.two_chamber:
        pressures = state.chambers.pressures
        current = chamber_sliding_mode_current(
            estimate[0], estimate[1], pressures[0], pressures[1], reference[0] - v,
            reference[1] - v1, reference[2] - v2, reference[3] - v3, inertia, resisting,
            resisting_rate, gains.servo, gains.sliding_mode,
        )  # fmt: skip
        chambers.chamber_observer_step(
            estimate, state.history, state.cursor, state.chambers, state.load, measured,
            current, inertia, believed, gains.servo, gains.observer,
        )  # fmt: skip
    else:
        current = sliding_mode_current(
            estimate[0], estimate[1], estimate[2], reference[0] - v, reference[1] - v1,
            reference[2] - v2, reference[3] - v3, inertia, resisting, resisting_rate,
            gains.servo, gains.sliding_mode,
        )  # fmt: skip
        observer_step(
            estimate, state.history, state.cursor, state.load, measured[0], measured[2],
            current, inertia, believed, gains.servo, gains.observer,
        )  # fmt: skip
    learning.learn(gains.learning, state.learning, t, measured[0], reference[0])
    return current, theta_hat, load_torque + state.load[0]


CONTROLLER = Controller(
    name="observer-smc",
    description="the SMC on the delay-compensating observer's states (the paper's proposal)",
    sections={"smc": SmcSettings(), "observer": ObserverSettings(), "learning": LearningSettings()},
    gains=gains,
    new_state=new_state,
    step=step,
    gains_type=ObserverSmcGains,
)
