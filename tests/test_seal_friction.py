"""Seal (Coulomb) friction as MuJoCo's joint frictionloss: the rotor sticks until the load
pressure's torque exceeds F*R, at the pressure and time a locked-rotor ODE predicts."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from exo.sim import plant, scenario, simulation

FRICTION_N = 500.0  # at the piston
VOLTS = 0.05


def test_the_rotor_breaks_away_where_the_servo_torque_reaches_the_seal_friction():
    the_scenario = scenario.load(
        "paper-bench",
        [
            "controller.kind=open-loop", "controller.current.kind=constant",
            f"controller.current.offset={VOLTS}", f"plant.hydraulics.coulomb_friction={FRICTION_N}",
            "sensor.delay=0", "duration=0.2",
        ],
    )  # fmt: skip
    h = the_scenario.plant.hydraulics
    model = plant.plant_model(the_scenario)
    assert model.dof_frictionloss[0] == pytest.approx(FRICTION_N * h.radius)
    rollout = simulation.simulate(the_scenario)
    breakaway_pressure = FRICTION_N * h.radius / h.displacement

    def locked(t, x):  # docs/physics.md §1 with the rotor held still
        drop = max(h.supply_pressure - x[0], 0.0)
        return [h.gamma * (h.orifice_coefficient * h.valve_gain * VOLTS * math.sqrt(drop)
                           - h.leakage * x[0])]  # fmt: skip

    def reaches(t, x):
        return x[0] - breakaway_pressure

    reaches.terminal = True
    breakaway = solve_ivp(locked, (0, 1), [0.0], events=reaches, rtol=1e-10, atol=1e-3).t_events
    t_star = breakaway[0][0]
    t, theta, omega = rollout.column("t"), rollout.column("theta"), rollout.column("omega")
    assert t_star > 5e-3
    assert np.max(np.abs(theta[t < 0.8 * t_star])) < 1e-4  # stuck (a soft constraint: it creeps)
    assert np.max(np.abs(rollout.column("pressure")[t < 0.8 * t_star])) < breakaway_pressure
    assert omega[t > 1.5 * t_star][0] > 0.01  # sliding
    # sliding steadily, the servo's torque pays for the seal friction and the damping
    steady = t > 0.15
    np.testing.assert_allclose(
        rollout.column("hip_torque")[steady],
        FRICTION_N * h.radius + h.damping * omega[steady], rtol=2e-3,
    )  # fmt: skip
