"""Stride-periodic learning against iterative learning control's closed form (on a
synthetic loop and on the test stand), its judgement (a change that does not help is
undone), on the treadmill against the issue's target, and its contracts: a fallback where
the reference is not periodic, and a reset that forgets what was learnt."""

import numpy as np
import pytest

from exo.controllers import learning
from exo.sim import batch, scenario, simulation

STRIDE = 1.175  # s, hip-gait's


def synthetic_loop(plant_sign, strides=14, delay=0.25, offset=0.3, gain=0.5, forgetting=0.2):
    """Learning on a loop whose angle is the reference plus a constant error e0 = 0.01 rad
    plus ``plant_sign`` times the correction (P = -plant_sign: -1, the loop the observer-SMC
    makes, lowers the angle by the correction; +1 raises it, so that every change hurts),
    measured ``delay`` s late. Returns (the RMS error of each whole stride of the joint's own
    strides in rad, the gains, the final state)."""
    period, h, e0 = 1.0, 1e-3, 0.01
    settings = learning.LearningSettings(
        kind="stride", gain=gain, forgetting=forgetting, harmonics=4, start=0.0
    )
    gains = learning.learning_gains(settings, period, delay, h, offset)
    state = learning.new_state(gains)
    steps = int(round(strides * period / h))
    t = np.arange(steps) * h
    reference = np.sin(2 * np.pi * t / period)
    angle = np.empty(steps)
    lag = gains.lag
    for n in range(steps):
        v = learning.correction(gains, state, t[n])[0]
        angle[n] = reference[n] + e0 + plant_sign * v
        late = angle[n - lag] if n >= lag else reference[0] + e0
        learning.learn(gains, state, t[n], late, reference[n])
    error = angle - reference
    whole = [(t >= k + offset) & (t < k + 1 + offset) for k in range(strides - 1)]
    return np.array([np.sqrt(np.mean(error[rows] ** 2)) for rows in whole]), gains, state


def test_updates_learnt_from_their_own_strides_reach_the_closed_form_at_any_delay():
    """P = 1 and a constant error (harmonic 0, which the phase filter passes whole):
    v_(j+1) = (1 - f)(v_j + gamma (e0 - v_j)) leaves e0 f / (1 - (1 - f)(1 - gamma)), each
    update helping, so none is undone; at a delay shorter and one longer than the stride."""
    for delay in (0.25, 1.4):
        rms, gains, state = synthetic_loop(-1.0, strides=24, delay=delay)
        predicted = 0.01 * 0.2 / (1 - 0.8 * 0.5)
        assert rms[-1] == pytest.approx(predicted, rel=0.01), delay
        assert np.all(np.diff(rms) <= 1e-12), delay  # no stride worse than the one before
        assert state[learning.GAIN] == gains.gain  # never halved: no change was undone


def test_a_change_that_does_not_help_is_undone_and_the_gain_halved():
    """On a loop where the correction raises the angle (every change hurts), each change is
    tried for one stride, judged worse and eased back: the strides between the trials keep
    the error learning started from, and the gain halves at each undo."""
    rms, gains, state = synthetic_loop(+1.0, strides=20)
    assert rms[0] == pytest.approx(0.01, rel=1e-9)
    assert state[learning.GAIN] < gains.gain / 8  # undone at least four times
    assert rms.min() == pytest.approx(0.01, rel=1e-6)  # what it started from, never below
    assert rms[-1] < 0.01 * (1 + 2 * state[learning.GAIN])  # the trials shrink with the gain
    kept = learning.blocks(gains, state)[learning.KEPT]
    assert np.abs(kept).max() < 1e-12  # the kept correction is still none


def stride_rms(rollout, stride):
    """RMS hip error per whole stride, deg."""
    t = rollout.column("t")
    error = np.degrees(rollout.column("theta") - rollout.column("theta_ref"))
    count = int(round(t[-1] / stride))
    return np.array(
        [np.sqrt(np.mean(error[(t >= k * stride) & (t < (k + 1) * stride)] ** 2)) for k in
         range(count)]
    )  # fmt: skip


@pytest.mark.slow
@pytest.mark.parametrize("forgetting", [0.2, 0.5])
def test_a_periodic_torque_the_model_lacks_is_learnt_as_the_closed_form_predicts(forgetting):
    """The wearer's own hip torque (0.3 of the normative moment, unknown to the controller)
    leaves a periodic error. With P = 1, v_(k+1) = (1 - f)(v_k + gamma e_k) leaves
    e/e_0 = f / (1 - (1 - f)(1 - gamma)) of it: 1/3 at f = 0.2 and 2/3 at f = 0.5 (gamma
    0.5), reached within ten strides at 0.5 s of delay."""
    gain = 0.5
    runs = [
        scenario.load("hip-gait", ["duration=11.75", "wearer.hip_torque_fraction=0.3",
                                   f"controller.learning.kind={kind}",
                                   f"controller.learning.gain={gain}",
                                   f"controller.learning.forgetting={forgetting}"])
        for kind in ("none", "stride")
    ]  # fmt: skip
    without, learnt = (
        stride_rms(result.rollout, STRIDE) for result in batch.run_batch(runs, keep_rollouts=True)
    )
    assert without[-2:].min() > 2.0  # deg: the torque's error, steady without learning
    predicted = forgetting / (1 - (1 - forgetting) * (1 - gain))
    ratio = learnt[-2:].mean() / without[-2:].mean()
    print(f"f = {forgetting}: error left {ratio:.3f}, predicted {predicted:.3f}")
    assert ratio == pytest.approx(predicted, abs=0.04)
    assert learnt[1] == pytest.approx(without[1], rel=1e-9)  # nothing learnt from the ramp-in


@pytest.mark.slow
@pytest.mark.parametrize("delay", [0.5, 1.5])
def test_on_the_treadmill_both_hips_track_within_a_degree_and_no_worse(delay):
    """treadmill-walk under the observer-SMC at 0.5 and 1.5 s of delay, the last four of
    fourteen strides scored: with learning each hip within 1 deg RMS, and no worse than
    without."""
    runs = [
        scenario.load("treadmill-walk", ["controller.kind=observer-smc", f"sensor.delay={delay}",
                                         f"controller.learning.kind={kind}"])
        for kind in ("none", "stride")
    ]  # fmt: skip
    without, learnt = (result.metrics for result in batch.run_batch(runs))
    for side in ("left", "right"):
        key = f"rms_error_deg_{side}"
        print(f"delay {delay} s, {side}: {without[key]:.3f} -> {learnt[key]:.3f} deg")
        assert learnt[key] <= 1.0
        assert learnt[key] <= without[key]


def test_a_reference_that_is_not_periodic_falls_back_to_none_with_a_notice():
    plain = ["duration=0.3", "reference.kind=step"]
    learning = scenario.load("paper-bench", [*plain, "controller.learning.kind=stride"])
    plain = scenario.load("paper-bench", plain)
    assert [line for line in learning.warnings if "not periodic" in line] == [
        "controller.learning.kind = stride: the reference (step) is not periodic; learning "
        "falls back to none"
    ]
    np.testing.assert_array_equal(simulation.simulate(learning).trace,
                                  simulation.simulate(plain).trace)  # fmt: skip


def test_only_the_observer_smc_learns_and_says_so():
    # a learning setting under another controller changes nothing: refused, naming who learns
    with pytest.raises(scenario.ScenarioError, match="applies to controller.kind observer-smc"):
        scenario.load("hip-gait", ["controller.kind=smc", "controller.learning.kind=stride"])


def test_reset_forgets_what_was_learnt():
    the_scenario = scenario.load(
        "hip-gait", ["duration=4.0", "sensor.delay=0.2", "wearer.hip_torque_fraction=0.3",
                     "controller.learning.kind=stride"]
    )  # fmt: skip
    loop = simulation.ClosedLoop(the_scenario)
    first = loop.run()

    def learnt():
        gains, state = loop.cfg.controllers[0].learning, loop.state.controllers[0].learning
        coefficients = learning.blocks(gains, state)  # the correction and its change in hand
        return coefficients[[learning.LEARNT, learning.CHANGE]]

    assert np.any(learnt() != 0.0)
    loop.reset()
    assert not np.any(learnt() != 0.0)
    second = loop.run()
    np.testing.assert_array_equal(first.trace, second.trace)
