"""The treadmill's gait-load metrics read back: the heel gauge against the compiled model's
kinematics replayed from the trace, and the metrics against the analysis of the trace.

The heel's velocity gauge (a ``framelinvel`` sensor on a site at the heel capsule's lowest
point) must be the time derivative of that site's position, which ``mj_kinematics`` gives
on the compiled model posed at each row's joint values (the video's poses).
"""

import math

import mujoco
import numpy as np
import pytest

from exo.sim import metrics, plant, scenario, simulation, walk_analysis
from exo.sim.domains import treadmill


@pytest.fixture(scope="module")
def short_walk():
    the_scenario = scenario.load("treadmill-walk", ["duration=3.3", "metrics.start=1.0"])
    return the_scenario, simulation.simulate(the_scenario)


def test_the_heel_gauge_is_the_derivative_of_the_heel_point_replayed(short_walk):
    the_scenario, rollout = short_walk
    model = plant.plant_model(the_scenario)
    data = mujoco.MjData(model)
    joints = rollout.layout.posed_joints()
    offsets = treadmill.pose_offsets(model)
    addresses = [model.joint(name).qposadr[0] for name in joints]
    t = rollout.column("t")
    values = np.stack([rollout.column(column) for column, _ in joints.values()], axis=1)
    for prefix, suffix in treadmill.SIDES:
        site = model.site(f"{prefix}heel_point").id
        position = np.empty(t.size)
        for row in range(t.size):
            for adr, name, value in zip(addresses, joints, values[row], strict=True):
                data.qpos[adr] = value - offsets.get(name, 0.0)
            mujoco.mj_kinematics(model, data)
            position[row] = data.site_xpos[site, 0]
        derivative = np.gradient(position, t)
        gauge = rollout.column(f"heel_velocity_x{suffix}")
        error = np.abs(derivative - gauge)[1:-1]
        scale = np.abs(gauge).max()
        assert scale > 1.0  # the swinging heel passes a metre per second
        assert np.median(error) < 0.01 * scale, suffix  # impacts aside, the derivative
        assert np.percentile(error, 95) < 0.05 * scale, suffix


def test_the_gait_load_metrics_are_the_analysis_of_the_scored_stances(short_walk):
    the_scenario, rollout = short_walk
    result = metrics.compute(rollout, the_scenario)
    loads = walk_analysis.stance_loads(
        walk_analysis.from_rollout(rollout), the_scenario.subject.mass,
        treadmill.belt_speed(the_scenario), start=the_scenario.metrics.start,
    )  # fmt: skip
    assert len(loads) >= 3
    assert result["peak_grf_bw"] == pytest.approx(max(load.peak for load in loads))
    assert result["first_hump_bw"] == pytest.approx(np.mean([load.first_hump for load in loads]))
    weight = the_scenario.subject.mass * walk_analysis.GRAVITY
    scored = rollout.column("t") >= the_scenario.metrics.start
    peak = max(rollout.column(f"grf{s}")[scored].max() for _, s in treadmill.SIDES)
    assert result["peak_grf_bw"] <= peak / weight + 1e-12  # a stance's peak is the trace's
    assert math.isfinite(result["heel_slip_m"]) and result["heel_slip_m"] >= 0
