"""The closed valve on the leg: trapped oil holds it, leakage lets it sink."""

import math

import mujoco
import numpy as np
import pytest

from exo.sim import scenario, simulation
from exo.sim.domains import hip_exo

THIRTY_DEGREES = math.radians(30.0)


def released(leakage, duration=6.0):
    """The leg released from 30 deg of flexion with zero pressure and the valve closed."""
    the_scenario = scenario.load(
        "hip-gait",
        [
            "controller.kind=open-loop",
            "controller.current.kind=constant",
            "controller.current.offset=0.0",
            "reference.kind=constant",
            f"plant.initial_angle={THIRTY_DEGREES}",
            f"plant.hydraulics.leakage={leakage}",
            f"duration={duration}",
            "sensor.delay=0",
        ],
    )
    loop = simulation.ClosedLoop(the_scenario, backend="python")
    loop.reset(pressure=0.0)
    return the_scenario, loop, loop.run()


def gravity_torque(model, qpos):
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_forward(model, data)
    return data.qfrc_bias[model.joint(hip_exo.HIP.joint).dofadr[0]]


@pytest.mark.slow
def test_trapped_oil_holds_the_leg_against_gravity():
    the_scenario, loop, rollout = released(leakage=0.0)
    theta = rollout.column("theta")
    assert theta.min() < THIRTY_DEGREES - 1e-4  # it dropped before the oil took the load
    settled = rollout.column("t") > 4.0
    assert np.ptp(theta[settled]) < 1e-5  # the hydraulic oscillation has died out
    torque = rollout.column("pressure")[-1] * the_scenario.plant.hydraulics.displacement
    assert torque == pytest.approx(gravity_torque(loop.model, loop.data.qpos), rel=0.01)


@pytest.mark.slow
def test_with_leakage_the_leg_sinks_at_ct_pl_over_displacement():
    the_scenario, _, rollout = released(leakage=8e-13)
    hydraulics = the_scenario.plant.hydraulics
    late = rollout.column("t") > 3.0
    omega = rollout.column("omega")[late]
    predicted = -hydraulics.leakage * rollout.column("pressure")[late] / hydraulics.displacement
    assert omega.max() < 0  # sinking all the while
    np.testing.assert_allclose(omega, predicted, rtol=0.05)
