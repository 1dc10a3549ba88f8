"""Stride-periodic learning: an angle correction of the hip reference, by gait phase, learnt
from the late tracking errors of the strides already measured.

Walking repeats every stride, and so does most of what the observer's model gets wrong:
the ground's reaction in stance, a leg heavier than believed, the wearer's own torque. Each
leaves a periodic tracking error e(phase), which the late measurement reveals in full one
delay later. The observer-SMC tracks its own reference closely in its model, so lowering
that reference by v(phase) lowers the angle by P v, with P (the loop from reference to
angle) near 1 wherever the hip can move. Iterative learning control,

    v_(k+1) = (1 - f) Q (v_k + gamma * e_k),      e_k = e_0 - P v_k,

converges geometrically, by (1 - f)(1 - gamma P) per stride, to the error left

    e_inf / e_0 = f / (1 - (1 - f)(1 - gamma))      (P = 1: 1/3 at gamma 0.5, f 0.2),

for 0 < gamma < 2. The phase filter Q keeps harmonics 0 to H of the stride, Lanczos-weighted
(sinc(k/(H+1)), which damps the Gibbs ringing); the forgetting f keeps v bounded where the
hip cannot follow it (P near 0: the stance leg held by the belt), at gamma (1 - f)/f times
the error there, instead of winding it up stride after stride until the stored force
throws the leg at lift-off.

v is kept as Fourier coefficients over the stride, so its first three derivatives, which
the SMC needs of its reference, are exact. An update is ramped in linearly over the stride
after it is learnt (it would otherwise step the reference wherever the gait is when the
stride's error becomes known); the next update comes as the ramp ends. Only strides
measured in full, and begun after the reference's ramp-in, are learnt from: with a delay D
the last stride whose error is known ended before t - D (with D longer than a stride, the
one before the last). The error is the late angle against the reference of its own time,
from a ring of the reference back to t - D.

State: one preallocated float64 array (one, as the compiled loop pays per array it passes):
four scalars (steps recorded, the stride the late sample is in, the time accumulated in
it, and when the last update was learnt), then the coefficients ``learnt``, ``change``
(the update being ramped in) and ``sums`` (each 2 x (H+1): cosines and sines, rad, rad and
rad s), then the ring of the hip reference, one per control step back to t - D.
"""

import math
from typing import Literal, NamedTuple

import numpy as np
from pydantic import Field

from exo.core.fourier import fourier
from exo.core.kernel import kernel
from exo.core.settings import Settings

NONE, STRIDE = 0, 1
KINDS = {"none": NONE, "stride": STRIDE}
STEPS, STRIDE_INDEX, ACCUMULATED, UPDATED = range(4)  # the state's scalars
SCALARS = 4
LEARNT, CHANGE, SUMS = range(3)  # the coefficient blocks, after the scalars


class LearningSettings(Settings):
    """Stride-periodic learning of the hip reference's correction (observer-smc)."""

    kind: Literal[tuple(KINDS)] = Field(
        "none", description="none, or stride: learn a correction by gait phase"
    )
    gain: float = Field(
        0.5, gt=0, lt=2, description="share of a stride's late tracking error corrected, 1"
    )
    harmonics: int = Field(
        10, ge=1, le=60, description="harmonics of the stride the phase filter keeps"
    )
    forgetting: float = Field(
        0.2, ge=0, lt=1, description="share of the learnt correction forgotten per stride, 1"
    )
    start: float | None = Field(
        None, ge=0, le=3600,
        description="strides that begin before this are not learnt from, s; default the "
        "reference's ramp-in",
    )  # fmt: skip


class LearningGains(NamedTuple):
    """When and how fast the correction is learnt."""

    kind: int  # NONE or STRIDE
    gain: float  # gamma, per stride
    harmonics: int  # H
    forgetting: float  # per stride
    first_stride: int  # the first stride learnt from (those before ramp in)
    period: float  # s, the stride (0: the reference is not periodic)
    lag: int  # control steps from a measurement's time to now (the believed delay)
    timestep: float  # s, the control period


def learning_gains(settings, period, delay, timestep):
    """LearningGains for a reference of ``period`` (s; 0 when not periodic) measured
    ``delay`` (s) late, at the control period ``timestep`` (s); learning falls back to none
    when the reference is not periodic."""
    kind = KINDS[settings.kind] if period > 0 else NONE
    lag = int(round(delay / timestep))
    first_stride = math.ceil((settings.start or 0.0) / period - 1e-9) if period > 0 else 0
    return LearningGains(
        kind, settings.gain, settings.harmonics, settings.forgetting, first_stride, period,
        lag, timestep,
    )  # fmt: skip


def new_state(gains):
    """One float64 array (see the module docstring), nothing learnt yet; minimal when
    learning is off."""
    on = gains.kind == STRIDE
    size = SCALARS + 6 * (gains.harmonics + 1) + gains.lag + 1 if on else SCALARS
    state = np.zeros(size)
    state[STRIDE_INDEX] = -1.0
    state[UPDATED] = -1.0
    return state


@kernel
def blocks(gains, state):
    """The coefficients ``learnt``, ``change`` and ``sums``: a float64[3, 2, H+1] view."""
    width = gains.harmonics + 1
    return state[SCALARS : SCALARS + 6 * width].reshape((3, 2, width))


@kernel
def correction(gains, state, t):
    """(v rad, v' rad/s, v'' rad/s^2, v''' rad/s^3): the learnt correction at time t (s),
    which the hip reference is lowered by: the last correction plus the share of the
    latest change ramped in so far (linearly over the stride after it was learnt)."""
    if gains.kind == NONE:
        return 0.0, 0.0, 0.0, 0.0
    rate = 2.0 * math.pi / gains.period
    coefficients = blocks(gains, state)
    v, v1, v2, v3 = fourier(coefficients, LEARNT, rate, t)
    updated = state[UPDATED]
    if updated < 0.0:
        return v, v1, v2, v3
    share = min((t - updated) / gains.period, 1.0)
    ramp = 1.0 / gains.period if share < 1.0 else 0.0  # d(share)/dt
    d, d1, d2, d3 = fourier(coefficients, CHANGE, rate, t)
    return (
        v + share * d,
        v1 + share * d1 + ramp * d,
        v2 + share * d2 + 2.0 * ramp * d1,
        v3 + share * d3 + 3.0 * ramp * d2,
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
    """At time t (s): learn from the stride just measured, if in full and after the ramp-in,
    then start the next one. The previous change is complete by now (a stride has
    passed); the new one is ramped in from t."""
    coefficients = blocks(gains, state)
    learnt, change, sums = coefficients[LEARNT], coefficients[CHANGE], coefficients[SUMS]
    full = state[ACCUMULATED] >= gains.period - 1.5 * gains.timestep
    if full and state[STRIDE_INDEX] >= gains.first_stride:
        keep = 1.0 - gains.forgetting
        for k in range(gains.harmonics + 1):
            scale = (1.0 if k == 0 else 2.0) / gains.period
            weight = keep * lanczos(k, gains.harmonics)
            for row in range(2):
                learnt[row, k] += change[row, k]
                target = weight * (learnt[row, k] + gains.gain * scale * sums[row, k])
                change[row, k] = target - learnt[row, k]
        state[UPDATED] = t
    for k in range(gains.harmonics + 1):
        sums[0, k] = 0.0
        sums[1, k] = 0.0
    state[ACCUMULATED] = 0.0


@kernel
def learn(gains, state, t, measured_angle, reference_angle):
    """Record the hip reference (rad) of time t (s) and take in the late measured angle
    (rad) of time t - lag, against the reference of its time."""
    if gains.kind == NONE:
        return
    ring = SCALARS + 6 * (gains.harmonics + 1)  # the reference ring follows the coefficients
    rows = gains.lag + 1
    recorded = int(state[STEPS])
    state[ring + recorded % rows] = reference_angle
    state[STEPS] = recorded + 1
    if recorded < gains.lag:  # no late sample of the run yet
        return
    h = gains.timestep
    error = measured_angle - state[ring + (recorded - gains.lag) % rows]
    t_late = t - gains.lag * h
    stride = math.floor(t_late / gains.period + 1e-9)
    if stride != state[STRIDE_INDEX]:
        if state[STRIDE_INDEX] >= 0.0:
            close_stride(gains, state, t)
        state[STRIDE_INDEX] = stride
    sums = blocks(gains, state)[SUMS]
    phase = 2.0 * math.pi * t_late / gains.period
    c1, s1 = math.cos(phase), math.sin(phase)
    c, s = 1.0, 0.0
    sums[0, 0] += error * h
    for k in range(1, gains.harmonics + 1):
        c, s = c * c1 - s * s1, s * c1 + c * s1
        sums[0, k] += error * h * c
        sums[1, k] += error * h * s
    state[ACCUMULATED] += h
