"""The paper's delay study on its bench: the observer makes the delay harmless, the
uncompensated SMC fails at every delay, and the printed gains do not move the plant."""

import numpy as np
import pytest

from exo.sim import metrics, scenario, simulation

DELAYS = (0.2, 0.5, 0.8, 1.0, 1.5)
SINE = ["reference.kind=sine", "reference.amplitude=0.35", "reference.frequency=1.0"]


def scores(*assignments):
    the_scenario = scenario.load("paper-bench", [*SINE, *assignments])
    rollout = simulation.simulate(the_scenario)
    return rollout, metrics.compute(rollout, the_scenario)


@pytest.fixture(scope="module")
def true_state_rms():
    _, result = scores("controller.kind=smc", "sensor.delay=0")
    assert not result["diverged"]
    assert result["rms_error_rad"] < 1e-3  # the corrected SMC tracks the sine
    return result["rms_error_rad"]


@pytest.mark.parametrize("delay", DELAYS)
def test_observer_smc_tracks_within_twice_the_true_state_error(delay, true_state_rms):
    _, result = scores("controller.kind=observer-smc", f"sensor.delay={delay}")
    assert not result["diverged"]
    assert result["rms_error_rad"] <= 2 * true_state_rms


@pytest.mark.parametrize("delay", DELAYS)
def test_uncompensated_smc_oscillates_or_diverges(delay, true_state_rms):
    rollout, result = scores("controller.kind=smc", f"sensor.delay={delay}")
    late = rollout.column("t") >= rollout.column("t")[-1] - 2.0
    error = np.abs(rollout.column("theta") - rollout.column("theta_ref"))[late]
    assert result["diverged"] or (
        error.max() > 0.1 and result["rms_error_rad"] > 100 * true_state_rms
    )


def test_paper_literal_gains_leave_the_step_unmoved():
    the_scenario = scenario.load("paper-literal")
    rollout = simulation.simulate(the_scenario)
    assert the_scenario.reference.amplitude == 0.5
    assert not rollout.diverged
    assert np.max(np.abs(rollout.column("theta"))) < 1e-3
    assert np.max(np.abs(rollout.column("theta_ref"))) == 0.5


def test_corrected_gains_settle_the_step_in_about_0_15_s():
    the_scenario = scenario.load(
        "paper-bench", ["reference.kind=step", "reference.amplitude=0.5", "sensor.delay=1.0"]
    )
    result = metrics.compute(simulation.simulate(the_scenario), the_scenario)
    assert 0.1 < result["settling_time_s"] < 0.2
