"""The MuJoCo bench against the servo ODE integrated independently, and the actuator binding."""

import math

import mujoco
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from exo.physics.actuator import hydraulic_callback
from exo.sim import plant, scenario, simulation

AMPLITUDE_V = 0.5
FREQUENCY_HZ = 2.0


def open_loop(*assignments):
    return scenario.load(
        "paper-bench",
        [
            "controller.kind=open-loop",
            "controller.current.kind=sine",
            f"controller.current.amplitude={AMPLITUDE_V}",
            f"controller.current.frequency={FREQUENCY_HZ}",
            "duration=2.0",
            "sensor.delay=0",
            *assignments,
        ],
    )


def servo_ode(hydraulics, inertia):
    """docs/physics.md §1, written out again here: the oracle for the MuJoCo bench."""
    h = hydraulics
    tau = h.spool_time_constant

    def rates(t, x):
        theta, omega, pressure, stroke = x
        current = AMPLITUDE_V * math.sin(2 * math.pi * FREQUENCY_HZ * t)
        if tau > 0:
            stroke_rate = (h.valve_gain * current - stroke) / tau
        else:
            stroke, stroke_rate = h.valve_gain * current, 0.0
        drop = h.supply_pressure - math.copysign(1.0, stroke) * pressure
        flow = (
            h.discharge_coefficient
            * h.area_gradient
            * stroke
            * math.sqrt(max(drop, 0.0) / h.density)
        )
        torque = h.area_1 * h.radius * pressure - h.viscous_friction * h.radius**2 * omega
        pressure_rate = h.gamma * (flow - h.area_1 * h.radius * omega - h.leakage * pressure)
        return [omega, torque / inertia, pressure_rate, stroke_rate]

    return rates


@pytest.mark.slow
@pytest.mark.parametrize("spool_time_constant", [0.0, 0.004])
def test_open_loop_sine_matches_the_servo_ode(spool_time_constant):
    the_scenario = open_loop(f"plant.hydraulics.spool_time_constant={spool_time_constant}")
    rollout = simulation.simulate(the_scenario, backend="python")
    t = rollout.column("t")
    solution = solve_ivp(
        servo_ode(the_scenario.plant.hydraulics, the_scenario.plant.inertia),
        (0.0, t[-1]),
        [0.0, 0.0, 0.0, 0.0],
        t_eval=t,
        method="LSODA",
        rtol=1e-9,
        atol=[1e-12, 1e-10, 1e-3, 1e-14],
        max_step=2e-4,
    )
    for name, row in (("theta", 0), ("omega", 1), ("pressure", 2)):
        expected = solution.y[row]
        peak = np.max(np.abs(expected))
        assert peak > 0
        assert np.max(np.abs(rollout.column(name) - expected)) < 0.01 * peak, name


def test_linearised_bench_has_its_hydraulic_mode_at_86_hz():
    the_scenario = open_loop()
    model = plant.plant_model(the_scenario)
    data = mujoco.MjData(model)
    nx = 2 * model.nv + model.na
    a = np.zeros((nx, nx))
    with hydraulic_callback():
        mujoco.mjd_transitionFD(model, data, 1e-6, True, a, None, None, None)
    continuous = np.log(np.linalg.eigvals(a).astype(complex)) / model.opt.timestep
    mode = continuous[np.abs(continuous.imag) > 1.0][0]
    # the bench rings at sqrt(phi2*psi1) = 542 rad/s
    assert abs(mode.imag) / (2 * math.pi) == pytest.approx(86.0, rel=0.01)
    # closed form of the 3x3 servo matrix: |lambda|^2 = phi2*psi1 + phi1*psi2
    h = the_scenario.plant.hydraulics
    inertia = the_scenario.plant.inertia
    expected = math.sqrt(h.phi2(inertia) * h.psi1 + h.phi1(inertia) * h.psi2)
    assert abs(mode) == pytest.approx(expected, rel=1e-3)
    assert -mode.real / abs(mode) == pytest.approx(0.11, abs=0.01)


@pytest.mark.slow
def test_load_pressure_stays_within_its_physical_bounds():
    # full valve opening against a rotor held still by a huge inertia drives P_L to supply
    the_scenario = open_loop(
        "controller.current.kind=constant", "controller.current.offset=10.0", "plant.inertia=1e6"
    )
    rollout = simulation.simulate(the_scenario, backend="python")
    pressure = rollout.column("pressure")
    hydraulics = the_scenario.plant.hydraulics
    assert pressure.max() <= hydraulics.supply_pressure * (1 + 1e-12)
    assert pressure.max() > 0.99 * hydraulics.supply_pressure
    the_scenario = open_loop(
        "controller.current.kind=constant", "controller.current.offset=-10.0", "plant.inertia=1e6"
    )
    pressure = simulation.simulate(the_scenario, backend="python").column("pressure")
    assert pressure.min() >= hydraulics.min_pressure * (1 + 1e-12)
    assert np.isfinite(pressure).all()


@pytest.mark.slow
@pytest.mark.parametrize("delay", [0.0, 0.25, 0.5])
def test_native_sensor_delay_returns_the_angle_delay_seconds_late(delay):
    the_scenario = open_loop(f"sensor.delay={delay}")
    rollout = simulation.simulate(the_scenario, backend="python")
    lag_rows = round(delay * the_scenario.log_rate)
    theta = rollout.column("theta")
    measured = rollout.column("theta_measured")
    np.testing.assert_allclose(measured[lag_rows:], theta[: len(theta) - lag_rows], atol=1e-12)
    # before the delay has passed, the sensor reports the initial state
    np.testing.assert_allclose(measured[:lag_rows], 0.0, atol=1e-12)


@pytest.mark.slow
def test_two_models_in_one_process_do_not_interfere():
    strong = open_loop()
    weak = open_loop("plant.hydraulics.supply_pressure=2.5e6")
    alone = [simulation.simulate(s, backend="python").trace for s in (strong, weak)]
    loops = [simulation.ClosedLoop(s, backend="python") for s in (strong, weak)]
    # interleave the two rollouts chunk by chunk in one process
    for loop in loops:
        loop.steps = 1000
    while any(loop.step < round(2.0 / 1e-4) for loop in loops):
        for loop in loops:
            loop.steps = min(loop.step + 1000, round(2.0 / 1e-4))
            result = loop.run()
    traces = [loop.log[: loop.row] for loop in loops]
    np.testing.assert_array_equal(traces[0], alone[0])
    np.testing.assert_array_equal(traces[1], alone[1])
    assert result is not None
    assert not np.allclose(alone[0][:, 7], alone[1][:, 7])


def test_a_failed_run_leaves_no_callback_behind():
    with pytest.raises(RuntimeError, match="boom"):
        with hydraulic_callback():
            assert mujoco.get_mjcb_act_dyn() is not None
            raise RuntimeError("boom")
    assert mujoco.get_mjcb_act_dyn() is None
