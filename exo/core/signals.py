"""Test signals with analytic derivatives up to the third.

Every signal returns (value, first, second, third derivative) at time t (s). The same
signals drive the hip reference (rad) and the open-loop valve current (V).

- ``step``: a step of ``amplitude`` at ``start`` through a 4th-order critically damped
  pre-filter of bandwidth w: A*(1 - exp(-x)*(1 + x + x^2/2 + x^3/6)), x = w*(t - start),
  so the reference and its first three derivatives are continuous; bandwidth 0 gives the
  raw, unfiltered step of the paper.
- ``sine``: A*sin(2*pi*f*(t - start)).
- ``chirp``: a linear sweep from ``frequency`` to ``frequency_end`` over ``sweep_time``.
- ``constant``: ``offset`` alone.
All add ``offset``; before ``start`` every signal is at rest at ``offset``.
"""

import math
from typing import Literal, NamedTuple

from pydantic import Field

from exo.core.kernel import kernel
from exo.core.settings import Settings

STEP, SINE, CHIRP, CONSTANT = 0, 1, 2, 3
SIGNAL_KINDS = {"step": STEP, "sine": SINE, "chirp": CHIRP, "constant": CONSTANT}


class SignalSettings(Settings):
    """A test signal: a hip reference (rad) or an open-loop valve current (V)."""

    kind: Literal[tuple(SIGNAL_KINDS)] = Field(
        "step", description="signal shape: step (pre-filtered), sine, chirp or constant"
    )
    amplitude: float = Field(0.5, description="amplitude, rad (reference) or V (valve current)")
    frequency: float = Field(1.0, ge=0, le=1000, description="sine frequency, chirp start, Hz")
    frequency_end: float = Field(5.0, ge=0, le=1000, description="chirp end frequency, Hz")
    sweep_time: float = Field(0.0, ge=0, description="chirp sweep duration, s; 0 = the run")
    start: float = Field(0.0, ge=0, description="time the signal starts, s")
    bandwidth: float = Field(
        60.0, ge=0, le=1e4, description="step pre-filter bandwidth, rad/s; 0 = a raw step"
    )
    offset: float = Field(0.0, description="constant added, rad or V")


class Signal(NamedTuple):
    """A test signal; see the module docstring."""

    kind: int
    amplitude: float
    frequency: float  # Hz
    frequency_end: float  # Hz (chirp)
    sweep_time: float  # s (chirp)
    start: float  # s
    bandwidth: float  # rad/s (step pre-filter)
    offset: float


def signal(settings):
    """The kernel Signal of a SignalSettings whose sweep time is resolved."""
    return Signal(
        kind=SIGNAL_KINDS[settings.kind],
        amplitude=settings.amplitude,
        frequency=settings.frequency,
        frequency_end=settings.frequency_end,
        sweep_time=settings.sweep_time,
        start=settings.start,
        bandwidth=settings.bandwidth,
        offset=settings.offset,
    )


@kernel
def smooth_step(amplitude, bandwidth, tau):
    """Filtered step and three derivatives, ``tau`` s after the step; bandwidth 0 is the
    raw step (its derivatives taken as zero)."""
    if bandwidth <= 0.0:
        return (amplitude if tau >= 0.0 else 0.0), 0.0, 0.0, 0.0
    if tau <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    x = bandwidth * tau
    decay = math.exp(-x)
    x2 = x * x
    x3 = x2 * x
    value = amplitude * (1.0 - decay * (1.0 + x + 0.5 * x2 + x3 / 6.0))
    first = amplitude * bandwidth * decay * x3 / 6.0
    second = amplitude * bandwidth * bandwidth * decay * (0.5 * x2 - x3 / 6.0)
    third = amplitude * bandwidth * bandwidth * bandwidth * decay * (x - x2 + x3 / 6.0)
    return value, first, second, third


@kernel
def sinusoid(amplitude, phase, rate, rate1):
    """A*sin(phase(t)) and three derivatives, for phase rate ``rate`` (rad/s) and its
    derivative ``rate1`` (rad/s^2, constant)."""
    s = math.sin(phase)
    c = math.cos(phase)
    value = amplitude * s
    first = amplitude * c * rate
    second = amplitude * (c * rate1 - s * rate * rate)
    third = amplitude * (-c * rate * rate * rate - 3.0 * s * rate * rate1)
    return value, first, second, third


@kernel
def evaluate(signal, t):
    """(value, first, second, third derivative) of ``signal`` at t (s)."""
    tau = t - signal.start
    value, first, second, third = 0.0, 0.0, 0.0, 0.0
    if signal.kind == STEP:
        value, first, second, third = smooth_step(signal.amplitude, signal.bandwidth, tau)
    elif tau > 0.0 and signal.kind == SINE:
        omega = 2.0 * math.pi * signal.frequency
        value, first, second, third = sinusoid(signal.amplitude, omega * tau, omega, 0.0)
    elif tau > 0.0 and signal.kind == CHIRP:
        sweep = 2.0 * math.pi * (signal.frequency_end - signal.frequency) / signal.sweep_time
        omega0 = 2.0 * math.pi * signal.frequency
        if tau <= signal.sweep_time:
            phase = omega0 * tau + 0.5 * sweep * tau * tau
            value, first, second, third = sinusoid(
                signal.amplitude, phase, omega0 + sweep * tau, sweep
            )
        else:
            omega1 = 2.0 * math.pi * signal.frequency_end
            phase = omega0 * signal.sweep_time + 0.5 * sweep * signal.sweep_time * signal.sweep_time
            phase += omega1 * (tau - signal.sweep_time)
            value, first, second, third = sinusoid(signal.amplitude, phase, omega1, 0.0)
    return value + signal.offset, first, second, third
