"""The compiled closed loop against the Python reference: the same trace."""

import numpy as np
import pytest

from exo.sim import native, scenario, simulation

pytestmark = pytest.mark.skipif(not native.available(), reason="numba unavailable")


def assert_same_trace(the_scenario):
    python = simulation.simulate(the_scenario, backend="python")
    compiled = simulation.simulate(the_scenario, backend="native")
    assert compiled.backend == "native" and python.backend == "python"
    assert python.trace.shape == compiled.trace.shape
    scale = np.maximum(np.max(np.abs(python.trace), axis=0), 1e-300)
    worst = np.max(np.abs(compiled.trace - python.trace) / scale)
    assert worst <= 1e-9


@pytest.mark.parametrize(
    "assignments",
    [
        ["controller.kind=observer-smc", "sensor.delay=0.5"],
        ["controller.kind=smc", "sensor.delay=0.2"],
        ["controller.kind=pid", "sensor.delay=0.05", "sensor.noise.angle=1e-3", "seed=7"],
        ["controller.kind=open-loop", "plant.hydraulics.spool_time_constant=0.003"],
    ],
)
def test_native_bench_matches_python(assignments):
    assert_same_trace(scenario.load("paper-bench", ["duration=1.0", *assignments]))


@pytest.mark.parametrize(
    "assignments",
    [
        ["sensor.delay=0.5"],
        ["sensor.delay=1.0", "controller.load_model=none", "wearer.hip_torque_fraction=0.3"],
        ["reference.kind=sit-to-stand", "reference.stride_time=2.0", "plant.leg_mass_scale=1.2"],
        [
            "reference.stride_time=0.4",
            "sensor.delay=0.1",
            "wearer.hip_torque_fraction=0.3",
            "controller.learning.kind=stride",
        ],  # two updates learnt and ramped in
    ],
)
@pytest.mark.slow
def test_native_leg_matches_python(assignments):
    assert_same_trace(scenario.load("hip-gait", ["duration=1.5", *assignments]))
