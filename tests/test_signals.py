"""Test signals: analytic derivatives against finite differences."""

import numpy as np
import pytest

from exo.core.signals import CHIRP, CONSTANT, SINE, STEP, Signal, evaluate

SIGNALS = {
    "step": Signal(STEP, 0.5, 0.0, 0.0, 1.0, 0.2, 40.0, 0.1),
    "sine": Signal(SINE, 0.35, 1.3, 0.0, 1.0, 0.1, 0.0, -0.05),
    "chirp": Signal(CHIRP, 0.2, 0.5, 3.0, 2.0, 0.0, 0.0, 0.0),
}


def finite_difference(signal, t, order, h=1e-4):
    """Central difference of the derivative one order lower."""
    lower = order - 1
    return (evaluate(signal, t + h)[lower] - evaluate(signal, t - h)[lower]) / (2 * h)


@pytest.mark.parametrize("name", SIGNALS)
@pytest.mark.parametrize("order", [1, 2, 3])
def test_analytic_derivatives_match_finite_differences(name, order):
    signal = SIGNALS[name]
    for t in np.linspace(0.25, 3.0, 24):  # the chirp's sweep ends at 2 s: both sides
        if abs(t - 2.0) < 1e-3:
            continue  # r'' has a kink where the chirp stops sweeping
        analytic = evaluate(signal, t)[order]
        numeric = finite_difference(signal, t, order)
        scale = max(abs(evaluate(signal, s)[order]) for s in np.linspace(0.25, 3.0, 50))
        assert analytic == pytest.approx(numeric, abs=1e-5 * scale), t


def test_filtered_step_starts_at_rest_with_three_continuous_derivatives():
    step = SIGNALS["step"]
    before = evaluate(step, step.start - 1e-9)
    after = evaluate(step, step.start + 1e-9)
    assert before == (step.offset, 0.0, 0.0, 0.0)
    # the jerk grows like A*w^4*tau from zero: no jump at the start
    assert after == pytest.approx(before, abs=step.amplitude * step.bandwidth**4 * 2e-9)
    assert evaluate(step, 5.0)[0] == pytest.approx(step.offset + step.amplitude)


def test_raw_step_and_constant():
    raw = Signal(STEP, 0.5, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
    assert evaluate(raw, 0.0) == (0.5, 0.0, 0.0, 0.0)
    assert evaluate(Signal(CONSTANT, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.2), 3.0) == (
        0.2,
        0.0,
        0.0,
        0.0,
    )


def test_chirp_frequency_sweeps_linearly():
    chirp = SIGNALS["chirp"]
    # instantaneous frequency from the ratio of the first derivative envelope: at the zero
    # crossings of the value, |r'| = A * 2*pi*f(t)
    t = np.linspace(0.0, 2.0, 200001)
    value = np.array([evaluate(chirp, s)[0] for s in t[::100]])
    crossings = np.flatnonzero(np.diff(np.sign(value)) != 0)
    for index in crossings[1:-1]:
        ts = t[::100][index]
        expected = chirp.frequency + (chirp.frequency_end - chirp.frequency) * ts / chirp.sweep_time
        slope = abs(evaluate(chirp, ts)[1]) / (2 * np.pi * chirp.amplitude)
        assert slope == pytest.approx(expected, rel=0.02)
