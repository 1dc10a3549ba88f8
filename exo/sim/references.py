"""The reference of a scenario's servos, and the wearer's joints that go with it.

A reference is either a test signal (:mod:`exo.core.signals`: step, sine, chirp,
constant) for the servo's joint alone, or a periodic task of the whole leg
(:mod:`exo.physics.gait`: the normative gait, sit-to-stand), which also gives the joints
the wearer follows and the wearer's own hip moment.
"""

from typing import Literal, NamedTuple

import numpy as np
from pydantic import Field

from exo.core.kernel import kernel
from exo.core.load import ANKLE, HIP, KNEE
from exo.core.signals import CONSTANT, SIGNAL_KINDS, Signal, SignalSettings, evaluate, signal
from exo.physics import gait
from exo.physics.gait import GaitReference, leg_references

PERIODIC_KINDS = {"gait": gait.GAIT, "sit-to-stand": gait.SIT_TO_STAND}
REFERENCE_KINDS = (*SIGNAL_KINDS, *PERIODIC_KINDS)
NORMATIVE_STRIDE_TIME = 1.175  # s: 1/cadence, the normative data's 0.851 strides/s
IDLE_SIGNAL = Signal(CONSTANT, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)  # a periodic reference's


class ReferenceSettings(SignalSettings):
    """The hip reference: a test signal, the normative gait or a sit-to-stand-like task."""

    kind: Literal[REFERENCE_KINDS] = Field(
        "step", description="step (pre-filtered), sine, chirp, constant, gait or sit-to-stand"
    )
    stride_time: float = Field(
        NORMATIVE_STRIDE_TIME, gt=0.3, le=20,
        description="gait stride time (sit-to-stand: cycle time), s; default the data's cadence",
    )  # fmt: skip
    amplitude_scale: float = Field(
        1.0, ge=0, le=2, description="scale of the gait's joint excursions about their means"
    )
    pelvic_tilt: float = Field(
        10.0, ge=-30, le=30, description="pelvic tilt removed from the gait's hip angle, deg"
    )
    ramp_time: float | None = Field(
        None, gt=0, description="ramp-in from rest into the gait, s; default one stride"
    )
    sit_angles: list[float] = Field(
        [80.0, 90.0, 10.0],
        min_length=3,
        max_length=3,
        description="sit-to-stand hip, knee, ankle angles when seated, deg",
    )


class Reference(NamedTuple):
    """A servo reference: ``gait``'s when ``periodic``, else ``signal``'s; each leg's gait
    runs its ``lags`` behind (both legs of a walker half a stride apart)."""

    periodic: bool
    signal: Signal  # rad
    gait: GaitReference  # hip, knee, ankle (rad) and the wearer's hip moment (N m/kg)
    lags: object  # float64[L]: s, each leg's
    starts: object  # float64[H, 4]: each leg's series at t = 0, unscaled, for the ramp-in


def gait_reference(settings, kind):
    """The GaitReference of resolved ReferenceSettings as a periodic task of ``kind``."""
    coefficients = gait.coefficients(settings.pelvic_tilt)
    return GaitReference(
        kind=kind,
        coefficients=coefficients,
        stride_time=settings.stride_time,
        ramp_time=settings.ramp_time,
        amplitude_scale=settings.amplitude_scale,
        sit_angles=np.radians(np.array(settings.sit_angles, dtype=float)),
        starts=gait.series_starts(coefficients),
    )


def reference(settings, lags=(0.0,), coefficients=None):
    """The Reference of resolved ReferenceSettings for legs ``lags`` s behind (one per servo);
    ``coefficients`` replace the normative gait's series (a domain's own gait)."""
    lags = np.array(lags, dtype=float)
    if settings.kind in PERIODIC_KINDS:
        periodic = gait_reference(settings, PERIODIC_KINDS[settings.kind])
        if coefficients is not None:
            periodic = periodic._replace(
                coefficients=coefficients, starts=gait.series_starts(coefficients)
            )
        starts = np.array(
            [gait.series_at(periodic.coefficients, settings.stride_time, -lag) for lag in lags]
        )
        return Reference(True, IDLE_SIGNAL, periodic, lags, starts)
    # a signal: the gait is there for its type only, never evaluated
    idle = gait_reference(settings, gait.GAIT)
    return Reference(False, signal(settings), idle, lags, np.zeros((lags.size, 4)))


@kernel
def leg_reference(reference, leg, joint, t):
    """The (q, q', q'', q''') of the hip, the knee and the ankle (rad) of ``leg`` at t (s),
    whose servo drives ``joint`` (exo.core.load.HIP, KNEE or ANKLE): a signal drives that
    joint alone and leaves the others at rest."""
    if not reference.periodic:
        driven = evaluate(reference.signal, t)
        rest = (0.0, 0.0, 0.0, 0.0)
        return (
            driven if joint == HIP else rest, driven if joint == KNEE else rest,
            driven if joint == ANKLE else rest,
        )  # fmt: skip
    return leg_references(reference.gait, t, reference.lags[leg], reference.starts[leg])


def initial_pose(reference, leg, joint):
    """(hip, knee, ankle) of ``leg`` at t = 0, rad: the periodic task's first pose, or
    standing (a signal, a step at t = 0 included, starts from rest at zero)."""
    if not reference.periodic:
        return 0.0, 0.0, 0.0
    hip, knee, ankle = leg_reference(reference, leg, joint, 0.0)
    return hip[0], knee[0], ankle[0]
