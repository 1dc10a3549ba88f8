"""The servo converged at the scenario's 1e-4 s step: both hydraulic models on the bench
against their ODEs integrated independently to a tight tolerance (docs/physics.md §1, §7),
the locked rotor at full valve opening, and the implicit step's own equation."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import root

from exo.core.chambers import chamber_pressures
from exo.physics import actuator
from exo.physics.hydraulics import (
    HydraulicParameters,
    load_pressure_step,
    pressure_rate,
    valve_flow,
)
from exo.sim import metrics, scenario, simulation


def bench(amplitude, frequency, *assignments):
    return scenario.load(
        "paper-bench",
        [
            "controller.kind=open-loop",
            "controller.current.kind=sine",
            f"controller.current.amplitude={amplitude}",
            f"controller.current.frequency={frequency}",
            "duration=2.0",
            "sensor.delay=0",
            *assignments,
        ],
    )


def current(amplitude, frequency):
    return lambda t: amplitude * math.sin(2 * math.pi * frequency * t)


def stroke_state(h, u, stroke):
    """(x_v, dx_v/dt) of docs/physics.md §1: Kv*u, or the first-order spool."""
    if h.spool_time_constant > 0:
        return stroke, (h.valve_gain * u - stroke) / h.spool_time_constant
    return h.valve_gain * u, 0.0


def load_pressure_ode(h, inertia, u_of_t):
    """theta, omega, P_L, x_v of the paper's model, written out again here."""

    def rates(t, x):
        theta, omega, pressure, stroke = x
        stroke, stroke_rate = stroke_state(h, u_of_t(t), stroke)
        drop = max(h.supply_pressure - math.copysign(1.0, stroke) * pressure, 0.0)
        flow = h.discharge_coefficient * h.area_gradient * stroke * math.sqrt(drop / h.density)
        torque = h.area_1 * h.radius * pressure - h.viscous_friction * h.radius**2 * omega
        pressure_rate = h.gamma * (flow - h.area_1 * h.radius * omega - h.leakage * pressure)
        return [omega, torque / inertia, pressure_rate, stroke_rate]

    return rates


def two_chamber_ode(h, inertia, u_of_t):
    """theta, omega, P1, P2, x_v of the two-chamber model (docs/physics.md §7)."""
    p_cr = h.laminar_pressure

    def g(dp):
        return math.sqrt(2 / h.density) * dp / (dp * dp + p_cr * p_cr) ** 0.25

    def rates(t, x):
        theta, omega, p1, p2, stroke = x
        stroke, stroke_rate = stroke_state(h, u_of_t(t), stroke)
        opening = h.discharge_coefficient * h.area_gradient * stroke
        if stroke >= 0:
            q1, q2 = opening * g(h.supply_pressure - p1), opening * g(p2 - h.tank_pressure)
        else:
            q1, q2 = opening * g(p1 - h.tank_pressure), opening * g(h.supply_pressure - p2)
        v1 = h.volume_1 + h.area_1 * h.radius * theta
        v2 = h.volume_2 - h.area_2 * h.radius * theta
        leak = h.leakage * (p1 - p2)
        p1_rate = h.bulk_modulus / v1 * (q1 - h.area_1 * h.radius * omega - leak)
        p2_rate = h.bulk_modulus / v2 * (-q2 + h.area_2 * h.radius * omega + leak)
        torque = (
            h.radius * (h.area_1 * p1 - h.area_2 * p2) - h.viscous_friction * h.radius**2 * omega
        )
        return [omega, torque / inertia, p1_rate, p2_rate, stroke_rate]

    return rates


def tight(rates, x0, t):
    solution = solve_ivp(
        rates, (0.0, t[-1]), x0, t_eval=t, method="LSODA", rtol=1e-10,
        atol=1e-12 * np.maximum(np.abs(x0), 1.0), max_step=1e-4,
    )  # fmt: skip
    assert solution.success, solution.message
    return solution.y


@pytest.mark.slow
@pytest.mark.parametrize("spool_time_constant", [0.0, 0.004])
def test_ten_volt_sine_matches_a_tight_ode(spool_time_constant):
    the_scenario = bench(10.0, 2.0, f"plant.hydraulics.spool_time_constant={spool_time_constant}")
    h = the_scenario.plant.hydraulics
    rollout = simulation.simulate(the_scenario, backend="python")
    t = rollout.column("t")
    expected = tight(load_pressure_ode(h, the_scenario.plant.inertia, current(10.0, 2.0)),
                     [0.0, 0.0, 0.0, 0.0], t)  # fmt: skip
    theta = rollout.column("theta")
    assert np.max(np.abs(theta - expected[0])) < 0.01 * np.max(np.abs(expected[0]))
    assert np.max(np.abs(rollout.column("pressure") - expected[2])) < 0.02 * h.supply_pressure
    assert np.max(np.abs(expected[0])) > 3.0  # rad: the valve was driven hard, both ways


@pytest.mark.slow
@pytest.mark.parametrize("spool_time_constant", [0.0, 0.004])
def test_two_chamber_sine_matches_its_ode(spool_time_constant):
    # from 0.9 rad: the retraction is faster, the rotor drifts back and the chambers stay full
    the_scenario = bench(
        2.0, 2.0, "plant.hydraulics.servo_model=two-chamber", "plant.initial_angle=0.9",
        f"plant.hydraulics.spool_time_constant={spool_time_constant}",
    )  # fmt: skip
    h = the_scenario.plant.hydraulics
    rollout = simulation.simulate(the_scenario, backend="python")
    t = rollout.column("t")
    p1, p2 = h.null_pressures(0.0)
    expected = tight(two_chamber_ode(h, the_scenario.plant.inertia, current(2.0, 2.0)),
                     [0.9, 0.0, p1, p2, 0.0], t)  # fmt: skip
    excursion = np.max(np.abs(expected[0] - 0.9))
    assert np.max(np.abs(rollout.column("theta") - expected[0])) < 0.02 * excursion
    for column, row in (("pressure_1", 2), ("pressure_2", 3)):
        assert np.max(np.abs(rollout.column(column) - expected[row])) < 0.02 * h.supply_pressure
    load = rollout.column("pressure_1") - h.eta * rollout.column("pressure_2")
    np.testing.assert_allclose(rollout.column("pressure"), load, atol=1e-6 * h.supply_pressure)


@pytest.mark.parametrize("model", ["load-pressure", "two-chamber"])
@pytest.mark.parametrize("volts", [10.0, -10.0])
def test_a_locked_rotor_at_full_opening_settles_within_the_supply(model, volts):
    the_scenario = bench(
        0.0, 0.0, "controller.current.kind=constant", f"controller.current.offset={volts}",
        "plant.inertia=1e6", f"plant.hydraulics.servo_model={model}", "duration=0.2",
    )  # fmt: skip
    h = the_scenario.plant.hydraulics
    rollout = simulation.simulate(the_scenario, backend="python")
    pressure = rollout.column("pressure")
    second_half = pressure[len(pressure) // 2 :]
    assert np.ptp(second_half) < 1e3  # Pa: settled, not alternating step to step
    if model == "load-pressure":  # the valve's flow balances the leakage just short of Ps
        assert np.max(np.abs(pressure)) <= h.supply_pressure * (1 + 1e-12)
        balance = h.supply_pressure - (h.leakage * h.supply_pressure / (
            h.orifice_coefficient * h.valve_gain * abs(volts))) ** 2  # fmt: skip
        assert abs(second_half[-1]) == pytest.approx(balance, abs=1.0)
    else:  # each chamber within [tank, supply]: one filled, the other emptied
        for column in ("pressure_1", "pressure_2"):
            chamber = rollout.column(column)
            assert np.ptp(chamber[len(chamber) // 2 :]) < 1e3
            assert chamber.min() >= h.tank_pressure and chamber.max() <= h.supply_pressure


def test_the_step_solves_its_implicit_equation_and_never_passes_the_flow_stop():
    h = HydraulicParameters()
    rng = np.random.default_rng(0)
    dt = 1e-4
    for _ in range(2000):
        pressure = rng.uniform(h.min_pressure, h.supply_pressure)
        velocity = rng.normal(0.0, 20.0)
        stroke = h.valve_gain * rng.uniform(-10.0, 10.0)
        new = load_pressure_step(
            pressure, velocity, stroke, dt, h.gamma, h.orifice_coefficient, h.supply_pressure,
            h.displacement, h.leakage,
        )  # fmt: skip
        # P_new = P + dt*gamma*(Q_L(P_new) - Omega1*R*omega - Ct*P): the flow implicit
        flow = valve_flow(stroke, new, h.supply_pressure, h.orifice_coefficient)
        rate = pressure_rate(flow, velocity, pressure, h.gamma, h.displacement, h.leakage)
        assert new - pressure == pytest.approx(dt * rate, abs=1e-6 * h.supply_pressure)
        # the valve alone (motion not compressing the chamber it fills) stops at s*Ps
        if pressure * math.copysign(1.0, stroke) < h.supply_pressure and velocity * stroke >= 0:
            assert math.copysign(1.0, stroke) * new <= h.supply_pressure


def test_the_chamber_step_is_the_fully_implicit_root_of_both_chambers():
    # (P1, P2) after a step solve P_new = P + dt*rates(P_new) of docs/physics.md §7 for both
    # chambers at once (the leakage between them implicit too), found here by scipy's root
    h = HydraulicParameters(servo_model="two-chamber")
    rng = np.random.default_rng(1)
    dt = 1e-4
    checked = 0
    for _ in range(500):
        p1, p2 = rng.uniform(0.0, h.supply_pressure, 2)
        theta, omega = rng.uniform(-0.5, 0.5), rng.uniform(-3.0, 3.0)
        stroke = h.valve_gain * rng.uniform(-h.max_valve_current, h.max_valve_current)
        new = chamber_pressures(
            p1, p2, theta, omega, stroke, dt, h.bulk_modulus, h.chamber_orifice_coefficient,
            h.supply_pressure, h.tank_pressure, h.volume_1, h.volume_2,
            h.area_1 * h.radius, h.area_2 * h.radius, h.leakage, h.laminar_pressure,
            h.supply_pressure,
        )  # fmt: skip

        rates = two_chamber_ode(h, 1.0, lambda t, u=stroke / h.valve_gain: u)  # x_v = Kv*u

        def residual(x, p1=p1, p2=p2, theta=theta, omega=omega, rates=rates):
            _, _, rate_1, rate_2, _ = rates(0.0, [theta, omega, x[0], x[1], 0.0])
            return [(x[0] - p1 - dt * rate_1) / 1e5, (x[1] - p2 - dt * rate_2) / 1e5]

        solution = root(residual, [p1, p2], method="hybr", options={"xtol": 1e-12})
        assert np.abs(solution.fun).max() < 1e-12, solution.message  # of 1e5 Pa
        if not all(0.0 < x < h.supply_pressure for x in solution.x):
            continue  # cavitation or relief: the step clips the root
        checked += 1
        # Newton stops on a predicted 1 Pa; splitting the leakage was up to 2 kPa off
        assert new == pytest.approx(tuple(solution.x), rel=0, abs=10.0)  # Pa
    assert checked > 400


def substepped_act_dyn(substeps):
    """A Python act_dyn that integrates the load pressure with ``substeps`` implicit steps
    of dt/substeps each, the hip velocity held: the hydraulics converged within the step."""

    def act_dyn(m, d, i):
        low, high = m.actuator_ctrlrange[i]
        stroke = m.actuator_user[i, actuator.VALVE_GAIN] * min(max(d.ctrl[i], low), high)
        prm = m.actuator_user[i]
        dt = prm[actuator.TIMESTEP]
        adr = m.actuator_actadr[i]
        pressure = d.act[adr]
        for _ in range(substeps):
            pressure = load_pressure_step(
                pressure, d.actuator_velocity[i], stroke, dt / substeps, prm[actuator.GAMMA],
                prm[actuator.ORIFICE], prm[actuator.SUPPLY], prm[actuator.DISPLACEMENT],
                prm[actuator.LEAKAGE],
            )  # fmt: skip
        d.act_dot[adr] = (pressure - d.act[adr]) / dt
        return d.act_dot[adr]

    return act_dyn


def gait_rms(assignments, backend=None):
    the_scenario = scenario.load("hip-gait", ["duration=3.525", *assignments])  # 3 strides
    rollout = simulation.simulate(the_scenario, backend=backend)
    return metrics.compute(rollout, the_scenario)["rms_error_deg"]


@pytest.mark.slow
@pytest.mark.parametrize("leg", ["plant.leg_mass_scale=1.0", "plant.leg_mass_scale=0.8"])
def test_gait_errors_agree_with_a_plant_whose_hydraulics_are_substepped(leg, monkeypatch):
    project = gait_rms([leg])
    monkeypatch.setattr(actuator, "python_act_dyn", substepped_act_dyn(1))
    assert gait_rms([leg], "python") == pytest.approx(project, rel=1e-9)  # the same step
    monkeypatch.setattr(actuator, "python_act_dyn", substepped_act_dyn(20))
    assert project == pytest.approx(gait_rms([leg], "python"), rel=0.03)


@pytest.mark.slow
@pytest.mark.parametrize("leg", [1.0, 1.2, 0.8])
def test_true_state_gait_errors_agree_with_a_ten_times_finer_plant(leg):
    """With the controller still at 10 kHz, the plant at 1e-5 s: the multibody converged."""
    case = [f"plant.leg_mass_scale={leg}", "controller.kind=smc", "sensor.delay=0"]
    fine = gait_rms([*case, "timestep=1e-5", "controller.control_period=1e-4"])
    assert gait_rms(case) == pytest.approx(fine, rel=0.03)
