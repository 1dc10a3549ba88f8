"""Stride-periodic learning: an angle correction of the joint's reference, by gait phase,
learnt from the late tracking errors of the strides already measured, kept only while it
helps.

Walking repeats every stride, and so does most of what the observer's model gets wrong:
the ground's reaction in stance, a leg heavier than believed, the wearer's own torque. Each
leaves a periodic tracking error e(phase), which the late measurement reveals in full one
delay later. The observer-SMC tracks its own reference closely in its model, so lowering
that reference by v(phase) lowers the angle by P v, with P (the loop from reference to
angle) near 1 wherever the joint can move. Iterative learning control,

    v_(j+1) = (1 - f) Q (v_j + gamma * e_j),      e_j = e_0 - P v_j,

converges geometrically, by (1 - f)(1 - gamma P) per update, to the error left

    e_inf / e_0 = f / (1 - (1 - f)(1 - gamma))      (P = 1: 1/3 at gamma 0.5, f 0.2),

for 0 < gamma < 2. The phase filter Q keeps harmonics 0 to H of the stride, Lanczos-weighted
(sinc(k/(H+1)), which damps the Gibbs ringing); the forgetting f keeps v bounded where the
joint cannot follow it (P near 0: the stance leg held by the belt), at gamma (1 - f)/f times
the error there, instead of winding it up stride after stride until the stored force
throws the leg at lift-off.

Each update j is learnt from a stride run wholly under v_j: a change is eased in (a
smoothstep over RAMP of the stride) from when it is learnt, and the next is learnt from the
first stride that began after it was in full, measured a delay later. So the error an
update sees is its own correction's, at any delay, and the update is judged: a stride whose
mean square error exceeds that of the stride under the correction kept before it undoes
the change (eased back to the kept correction) and halves the gain; a change that helped is
kept and the gain doubles back towards ``gain``. Every correction in force therefore
measured no worse than the one before it, and the first no worse than none.

Each joint learns in its own gait phase: its strides begin ``offset`` (s) after the
reference's (the walker's right leg half a stride after the left), so a change is eased in
where its own gait is. v is kept as Fourier coefficients over the stride, so its first three
derivatives, which the SMC needs of its reference, are exact. The error is the late angle
against the reference of its own time, from a ring of the reference back to t - D.

State: one preallocated float64 array (one, as the compiled loop pays per array it passes):
the SCALARS, then the coefficients ``learnt``, ``change`` (the update being eased in),
``sums`` (the stride's error) and ``kept`` (the correction judged last), each 2 x (H+1):
cosines and sines, rad, rad and rad s, then the ring of the joint's reference, one per
control step back to t - D.
"""

import math
from typing import Literal, NamedTuple

import numpy as np
from pydantic import Field

from exo.core.fourier import fourier_pair
from exo.core.kernel import kernel
from exo.core.settings import Settings

NONE, STRIDE = 0, 1
KINDS = {"none": NONE, "stride": STRIDE}
# the state's scalars: steps recorded, the late sample's stride, the time (s) and the squared
# error (rad^2 s) accumulated in it, when the last change was learnt (s), the mean square
# error of the stride under the kept correction (rad^2), the gain in use, and whether a
# change awaits its judgement (1) or not (0)
STEPS, STRIDE_INDEX, ACCUMULATED, ENERGY, UPDATED, BEST, GAIN, PENDING = range(8)
SCALARS = 8
LEARNT, CHANGE, SUMS, KEPT = range(4)  # the coefficient blocks, after the scalars
BLOCKS = 4
RAMP = 0.5  # of the stride: a change is eased in over it


class LearningSettings(Settings):
    """Stride-periodic learning of the reference's correction (observer-smc)."""

    kind: Literal[tuple(KINDS)] = Field(
        "none", description="none, or stride: learn a correction by gait phase"
    )
    gain: float = Field(
        0.5, gt=0, lt=2,
        description="share of a stride's late tracking error corrected, 1 (the most: it "
        "halves after a change that did not help)",
    )  # fmt: skip
    harmonics: int = Field(
        10, ge=1, le=60, description="harmonics of the stride the phase filter keeps"
    )
    forgetting: float = Field(
        0.2, ge=0, lt=1, description="share of the learnt correction forgotten per update, 1"
    )
    start: float | None = Field(
        None, ge=0, le=3600,
        description="strides that begin before this are not learnt from, s; default the "
        "reference's ramp-in",
    )  # fmt: skip


class LearningGains(NamedTuple):
    """When and how fast the correction is learnt."""

    kind: int  # NONE or STRIDE
    gain: float  # gamma, the most per update
    harmonics: int  # H
    forgetting: float  # per update
    first_stride: int  # the first stride learnt from (those before ramp in)
    period: float  # s, the stride (0: the reference is not periodic)
    lag: int  # control steps from a measurement's time to now (the believed delay)
    timestep: float  # s, the control period
    offset: float  # s, this joint's strides begin this long after the reference's


def learning_gains(settings, period, delay, timestep, offset=0.0):
    """LearningGains for a reference of ``period`` (s; 0 when not periodic) measured
    ``delay`` (s) late, at the control period ``timestep`` (s), for a joint whose gait runs
    ``offset`` (s) behind the reference's; learning falls back to none when the reference
    is not periodic."""
    kind = KINDS[settings.kind] if period > 0 else NONE
    lag = int(round(delay / timestep))
    offset = offset % period if period > 0 else 0.0
    start = settings.start or 0.0
    first_stride = math.ceil((start - offset) / period - 1e-9) if period > 0 else 0
    return LearningGains(
        kind, settings.gain, settings.harmonics, settings.forgetting, first_stride, period,
        lag, timestep, offset,
    )  # fmt: skip


def new_state(gains):
    """One float64 array (see the module docstring), nothing learnt yet; minimal when
    learning is off."""
    on = gains.kind == STRIDE
    size = SCALARS + 2 * BLOCKS * (gains.harmonics + 1) + gains.lag + 1 if on else SCALARS
    state = np.zeros(size)
    state[STRIDE_INDEX] = -1.0
    state[UPDATED] = -1.0
    state[GAIN] = gains.gain
    return state


@kernel
def blocks(gains, state):
    """The coefficients ``learnt``, ``change``, ``sums`` and ``kept``: a float64[4, 2, H+1]
    view."""
    width = gains.harmonics + 1
    return state[SCALARS : SCALARS + 2 * BLOCKS * width].reshape((BLOCKS, 2, width))


@kernel
def correction(gains, state, t):
    """(v rad, v' rad/s, v'' rad/s^2, v''' rad/s^3): the learnt correction at time t (s),
    which the reference is lowered by: the last correction plus the share of the latest
    change eased in so far (a smoothstep over RAMP of the stride from when it was learnt)."""
    if gains.kind == NONE:
        return 0.0, 0.0, 0.0, 0.0
    updated = state[UPDATED]
    if updated < 0.0:  # nothing learnt yet
        return 0.0, 0.0, 0.0, 0.0
    rate = 2.0 * math.pi / gains.period
    coefficients = blocks(gains, state)
    (v, v1, v2, v3), (d, d1, d2, d3) = fourier_pair(coefficients, LEARNT, CHANGE, rate, t)
    ramp = RAMP * gains.period
    x = (t - updated) / ramp
    share, s1, s2, s3 = 1.0, 0.0, 0.0, 0.0  # the eased share and its time derivatives
    if x < 1.0:
        share = x * x * (3.0 - 2.0 * x)
        s1 = 6.0 * x * (1.0 - x) / ramp
        s2 = (6.0 - 12.0 * x) / (ramp * ramp)
        s3 = -12.0 / (ramp * ramp * ramp)
    return (
        v + share * d,
        v1 + share * d1 + s1 * d,
        v2 + share * d2 + 2.0 * s1 * d1 + s2 * d,
        v3 + share * d3 + 3.0 * s1 * d2 + 3.0 * s2 * d1 + s3 * d,
    )


@kernel
def lanczos(k, harmonics):
    """The phase filter's weight of harmonic k: sinc(k/(H+1)), 1 at k = 0."""
    if k == 0:
        return 1.0
    x = math.pi * k / (harmonics + 1)
    return math.sin(x) / x


@kernel
def close_stride(gains, state, t):
    """At time t (s), the late stride just measured: if it was whole, after the ramp-in and
    wholly under the correction in force, judge the last change by it (keep it, or ease
    back to the kept correction at half the gain) and learn the next change from it; then
    start the next stride."""
    coefficients = blocks(gains, state)
    learnt, change, sums, kept = (
        coefficients[LEARNT],
        coefficients[CHANGE],
        coefficients[SUMS],
        coefficients[KEPT],
    )
    full = state[ACCUMULATED] >= gains.period - 1.5 * gains.timestep
    began = state[STRIDE_INDEX] * gains.period + gains.offset  # s, the stride's first sample
    updated = state[UPDATED]
    settled = updated < 0.0 or began >= updated + RAMP * gains.period - 0.5 * gains.timestep
    if full and settled and state[STRIDE_INDEX] >= gains.first_stride:
        error = state[ENERGY] / state[ACCUMULATED]  # rad^2, the stride's mean square
        for k in range(gains.harmonics + 1):
            for row in range(2):
                learnt[row, k] += change[row, k]  # the change is in full by now
                change[row, k] = 0.0
        if state[PENDING] > 0.0 and error > state[BEST]:  # it did not help: undo it
            for k in range(gains.harmonics + 1):
                for row in range(2):
                    change[row, k] = kept[row, k] - learnt[row, k]
            state[GAIN] *= 0.5
            state[PENDING] = 0.0
        else:
            if state[PENDING] > 0.0:
                state[GAIN] = min(2.0 * state[GAIN], gains.gain)
            state[BEST] = error
            keep = 1.0 - gains.forgetting
            for k in range(gains.harmonics + 1):
                scale = (1.0 if k == 0 else 2.0) / gains.period
                weight = keep * lanczos(k, gains.harmonics)
                for row in range(2):
                    kept[row, k] = learnt[row, k]
                    target = weight * (learnt[row, k] + state[GAIN] * scale * sums[row, k])
                    change[row, k] = target - learnt[row, k]
            state[PENDING] = 1.0
        state[UPDATED] = t
    for k in range(gains.harmonics + 1):
        sums[0, k] = 0.0
        sums[1, k] = 0.0
    state[ACCUMULATED] = 0.0
    state[ENERGY] = 0.0


@kernel
def learn(gains, state, t, measured_angle, reference_angle):
    """Record the joint's reference (rad) of time t (s) and take in the late measured
    angle (rad) of time t - lag, against the reference of its time."""
    if gains.kind == NONE:
        return
    ring = SCALARS + 2 * BLOCKS * (gains.harmonics + 1)  # the reference ring follows
    rows = gains.lag + 1
    recorded = int(state[STEPS])
    state[ring + recorded % rows] = reference_angle
    state[STEPS] = recorded + 1
    if recorded < gains.lag:  # no late sample of the run yet
        return
    h = gains.timestep
    error = measured_angle - state[ring + (recorded - gains.lag) % rows]
    t_late = t - gains.lag * h
    stride = math.floor((t_late - gains.offset) / gains.period + 1e-9)
    if stride != state[STRIDE_INDEX]:
        if state[ACCUMULATED] > 0.0:
            close_stride(gains, state, t)
        state[STRIDE_INDEX] = stride
    state[ACCUMULATED] += h
    began = stride * gains.period + gains.offset  # s: a stride that began easing a change in,
    updated = state[UPDATED]  # or before the ramp-in, is not learnt from: its sums are skipped
    if stride < gains.first_stride or (
        updated >= 0.0 and began < updated + RAMP * gains.period - 0.5 * h
    ):
        return
    sums = blocks(gains, state)[SUMS]
    phase = 2.0 * math.pi * t_late / gains.period
    c1, s1 = math.cos(phase), math.sin(phase)
    c, s = 1.0, 0.0
    sums[0, 0] += error * h
    for k in range(1, gains.harmonics + 1):
        c, s = c * c1 - s * s1, s * c1 + c * s1
        sums[0, k] += error * h * c
        sums[1, k] += error * h * s
    state[ENERGY] += error * error * h
