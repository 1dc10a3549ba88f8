"""Controllers alone, without MuJoCo: the SMC's reaching law, the observer's delay
stability, the PID's anti-windup."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from exo.controllers import observer
from exo.controllers.observer import ObserverGains, observer_step, past_angle
from exo.controllers.pid import PidGains, pid_current
from exo.controllers.smc import SATURATION, SlidingModeGains, sliding_mode_current
from exo.physics.hydraulics import HydraulicParameters

INERTIA = 0.06
HYDRAULICS = HydraulicParameters(max_valve_current=1e3)  # no saturation in these checks
MODEL = HYDRAULICS.servo_coefficients()
GAINS = SlidingModeGains(1600.0, 80.0, 150.0, 200.0, 2.0, SATURATION, 1e5)


def servo_rates(x, current, load_torque=0.0):
    """The servo model of docs/physics.md §1, written out independently."""
    h = HYDRAULICS
    theta, omega, pressure = x
    drop = h.supply_pressure - math.copysign(1.0, current) * pressure
    u0 = math.sqrt(max(drop, 0.0)) * current
    return np.array(
        [
            omega,
            (h.displacement * pressure - h.damping * omega - load_torque) / INERTIA,
            -h.psi1 * omega - h.psi2 * pressure + h.flow_gain * u0,
        ]
    )


@pytest.mark.parametrize("seed", range(5))
def test_smc_enforces_the_reaching_law(seed):
    """dS/dt = -ks*S - K*sat(S/Phi) along the model, for any state and reference."""
    rng = np.random.default_rng(seed)
    x = np.array([rng.uniform(-1, 1), rng.uniform(-3, 3), rng.uniform(-2e6, 2e6)])
    ref = rng.uniform(-1, 1, size=4) * [1, 3, 30, 300]
    load, load_rate = rng.uniform(-20, 20), rng.uniform(-50, 50)
    current = sliding_mode_current(*x, *ref, INERTIA, load, load_rate, MODEL, GAINS)
    dx = servo_rates(x, current, load)

    def surface(x, ref, load):
        acceleration = servo_rates(x, 0.0, load)[1]
        return (
            (acceleration - ref[2])
            + GAINS.lambda2 * (x[1] - ref[1])
            + GAINS.lambda1 * (x[0] - ref[0])
        )

    # dS/dt by the chain rule: S is linear in x and in the reference
    h = HYDRAULICS
    d_acceleration = (h.displacement * dx[2] - h.damping * dx[1] - load_rate) / INERTIA
    s_rate = (
        d_acceleration
        - ref[3]
        + GAINS.lambda2 * (dx[1] - ref[2])
        + GAINS.lambda1 * (dx[0] - ref[1])
    )
    s = surface(x, ref, load)
    expected = -GAINS.reaching_gain * s - GAINS.switching_gain * np.clip(
        s / GAINS.boundary_layer, -1, 1
    )
    assert s_rate == pytest.approx(expected, rel=1e-6, abs=1e-6 * abs(s) + 1e-3)


def test_smc_current_respects_the_valve_limit():
    limited = HydraulicParameters(max_valve_current=2.0).servo_coefficients()
    current = sliding_mode_current(
        100.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, INERTIA, 0, 0, limited, GAINS
    )
    assert current == -2.0


def test_past_angle_interpolates_the_ring_linearly():
    gains = ObserverGains(1.0, 0.0, 0.0, 0.05, 0.05, 0.01)
    _, history, cursor, _ = observer.new_state(gains, angle=0.0)
    for k in range(1, 40):  # the estimate ramps at 1 rad per step
        observer.record_angle(history, cursor, float(k))
    assert past_angle(history, cursor, 0.0, 0.01) == 39.0
    assert past_angle(history, cursor, 0.05, 0.01) == pytest.approx(34.0)
    assert past_angle(history, cursor, 0.0525, 0.01) == pytest.approx(33.75)
    # before the first sample the estimate was at rest at its initial value
    _, fresh, fresh_cursor, _ = observer.new_state(gains, angle=0.3)
    assert past_angle(fresh, fresh_cursor, 0.05, 0.01) == 0.3


def run_observer(delay, gain_angle, duration=6.0, dt=1e-4, offset=0.1, load=None,
                 load_bandwidth=0.0):  # fmt: skip
    """Observer error after ``duration`` against a plant integrated by scipy, under an
    optional ``load(t)`` torque (N m) the observer is not told of; with ``load_bandwidth``
    its load observer reads the plant's prompt pressure. Returns |angle error| per step,
    or (that, the load observer's estimate per step) with a load."""

    def current(t):
        return 0.3 * math.sin(2 * math.pi * 0.7 * t)

    def torque(t):
        return 0.0 if load is None else load(t)

    truth = solve_ivp(
        lambda t, x: servo_rates(x, current(t), torque(t)),
        (0.0, duration),
        [0.0, 0.0, 0.0],
        method="LSODA",
        dense_output=True,
        rtol=1e-10,
        atol=[1e-12, 1e-10, 1e-3],
        max_step=2e-4,
    )
    gains = ObserverGains(gain_angle, 0.0, 0.0, delay, delay, dt, load_bandwidth)
    estimate, history, cursor, missing = observer.new_state(gains, angle=offset)
    errors, estimates = [], []
    steps = round(duration / dt)
    for k in range(steps):
        t = k * dt
        measured = truth.sol(t - delay)[0] if t >= delay else 0.0
        pressure = truth.sol(t)[2]
        observer_step(estimate, history, cursor, missing, measured, pressure, current(t),
                      INERTIA, 0.0, MODEL, gains)  # fmt: skip
        errors.append(estimate[0] - truth.sol(t + dt)[0])
        estimates.append(missing[0])
    if load is None:
        return np.abs(np.array(errors))
    return np.abs(np.array(errors)), np.array(estimates)


@pytest.mark.slow
def test_observer_converges_with_the_default_gain_for_a_late_measurement():
    delay = 0.3
    error = run_observer(delay, observer.default_gain(delay))
    assert error[0] == pytest.approx(0.1, rel=0.01)
    assert error[-2000:].max() < 1e-3  # s + L1*exp(-s*D): decays like exp(-t/(e*D))


@pytest.mark.slow
def test_observer_is_unstable_beyond_the_delay_margin():
    delay = 0.3
    error = run_observer(delay, 2.0 / delay)  # L1*D = 2 > pi/2
    assert error[-2000:].max() > error[0]


def test_the_load_observer_places_the_linearised_servo_errors_poles_at_its_bandwidth():
    """The pressure innovation's gains make the error of (pressure, velocity, missing torque)
    obey e' = A e with A's eigenvalues a triple -p, for inertias from a bench's to a leg's."""
    h = HYDRAULICS
    for inertia in (0.06, 1.0, 3.7):
        for bandwidth in (50.0, 200.0, 1000.0):
            gain_p, gain_w, gain_d = observer.load_observer_gains(MODEL, inertia, bandwidth)
            errors = np.array(
                [
                    [-MODEL.psi2 - gain_p, -MODEL.psi1, 0.0],
                    [h.displacement / inertia - gain_w, -h.damping / inertia, -1.0 / inertia],
                    [-gain_d, 0.0, 0.0],
                ]
            )  # d/dt of (P - P^, w - w^, d - d^) from servo_rates' equations, d constant
            poles = np.poly(errors)  # the characteristic polynomial's coefficients
            np.testing.assert_allclose(poles, np.poly([-bandwidth] * 3), rtol=1e-6)


@pytest.mark.slow
def test_the_load_observer_finds_a_torque_the_model_lacks_and_keeps_the_angle():
    """Torques the observer is not told of, its angle 0.3 s late. A 20 N m step: the late
    angle alone leaves the estimate 0.2 rad off for good (the paper's observer passes a
    load torque almost open-loop); the load observer at 100 rad/s on the prompt pressure
    finds it within 1 % 0.2 s after the step (a triple pole, slowed by the open orifice's
    slope) and the late angle then brings the estimate back. A 1.5 Hz sine: followed with
    the triple pole's gain (p/|p + jw|)^3."""
    delay, bandwidth, dt = 0.3, 100.0, 1e-4
    gain = observer.default_gain(delay)

    def step(t):
        return 20.0 * (t >= 1.0)

    def sine(t):
        return 10.0 * math.sin(2 * math.pi * 1.5 * t)

    blind, _ = run_observer(delay, gain, duration=4.0, offset=0.0, load=step)
    error, found = run_observer(delay, gain, duration=4.0, offset=0.0, load=step,
                                load_bandwidth=bandwidth)  # fmt: skip
    t = np.arange(found.size) * dt
    assert np.abs(found[(t > 1.0) & (t < 1.02)] - 20.0).max() > 10.0  # it is not told
    assert np.abs(found[t > 1.2] - 20.0).max() < 0.2
    assert blind[t > 3.9].min() > 0.1  # rad
    assert error[t > 3.9].max() < 1e-3
    _, found = run_observer(delay, gain, duration=3.0, offset=0.0, load=sine,
                            load_bandwidth=bandwidth)  # fmt: skip
    t = np.arange(found.size) * dt
    last = t > 2.0  # the last 1.5 periods
    w = 2 * math.pi * 1.5
    basis = np.column_stack([np.sin(w * t[last]), np.cos(w * t[last]), np.ones(last.sum())])
    sin_part, cos_part, _ = np.linalg.lstsq(basis, found[last], rcond=None)[0]
    assert math.hypot(sin_part, cos_part) / 10.0 == pytest.approx(
        (bandwidth / abs(complex(bandwidth, w))) ** 3, rel=0.02
    )


def test_pid_integral_does_not_wind_up_in_saturation():
    gains = PidGains(
        kp=100.0, ki=50.0, kd=0.0, velocity_feedforward=0.0, max_valve_current=1.0, timestep=0.01
    )
    integral = np.zeros(1)
    for _ in range(100):  # a large error saturates the valve
        assert pid_current(integral, 0.0, 0.0, 1.0, 0.0, gains) == 1.0
    assert integral[0] == 0.0
    # in the linear range it integrates the error
    assert pid_current(integral, 0.0, 0.0, 0.001, 0.0, gains) == pytest.approx(0.1)
    assert integral[0] == pytest.approx(0.001 * 0.01)
