"""``scripts/swing_demand.py``: the swinging leg's hip moment by inverse dynamics."""

import subprocess
import sys

import numpy as np
import project_scripts

from exo.sim import scenario

SCRIPT = project_scripts.path("swing_demand")


def swing_demand():
    return project_scripts.load("swing_demand")


def test_the_inertial_moment_scales_as_the_stride_time_squared_and_gravity_does_not():
    """The same angles over a stride s times as long: every velocity 1/s, every acceleration
    1/s^2, so the inertial moment is 1/s^2 as large and the gravity moment the same."""
    module = swing_demand()
    quick, slow = (
        module.demand(scenario.load(module.SCENARIO, [f"reference.stride_time={t}"]))
        for t in (1.0, 1.3)
    )
    np.testing.assert_allclose(slow["inertial"], quick["inertial"] / 1.3**2, atol=1e-9)
    np.testing.assert_allclose(slow["gravity"], quick["gravity"], atol=1e-9)
    assert np.abs(quick["inertial"]).max() > 1.0  # N m/kg: the comparison is not of zeros
    np.testing.assert_allclose(slow["people"], quick["people"])


def test_a_bad_key_is_one_line_naming_it():
    result = subprocess.run(
        [sys.executable, str(SCRIPT), "--set", "subject.mass=-1"], capture_output=True, text=True
    )
    assert result.returncode == 2
    assert len(result.stderr.strip().splitlines()) == 1
    assert "subject.mass" in result.stderr
