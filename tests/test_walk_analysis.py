"""The gait-load analysis against synthetic walks whose answers are known in closed form.

The vertical reaction is A*sin(pi*s) + B*sin(3*pi*s) over stance s in [0, 1]: its humps lie
where cos(pi*s)^2 = (9B - A)/(12B), its valley at s = 1/2 is A - B, its steepest rise
pi*(A + 3B)/T at strike. Stances are placed on a stride with known stance, double-support
and flight fractions; the heel's velocity over the belt decays exponentially, so its slip
is v0*tau*(1 - exp(-t_rest/tau)), t_rest where it falls to the rest speed.
"""

import math

import numpy as np
import pytest
import scipy.optimize

from exo.sim import walk_analysis

RATE = 10_000.0  # Hz: the synthetic trace's rows
MASS = 70.0  # kg
WEIGHT = MASS * walk_analysis.GRAVITY
A, B = 1.0, 0.3  # BW: the double hump's sine coefficients
STRIDE = 1.1  # s
STANCE = 0.66  # s
BELT = 1.2  # m/s
TOUCH = 1e-6  # N: a contact threshold at which the stance is the double hump's whole support


def double_hump(s):
    return (A * np.sin(np.pi * s) + B * np.sin(3 * np.pi * s)) * WEIGHT


def walk(strides=4, stance=STANCE, lag=0.5 * STRIDE, heel=None, torque=None):
    """Columns of a walk: both feet's double humps, the right ``lag`` s behind the left."""
    t = np.arange(0.0, strides * STRIDE + 0.5, 1.0 / RATE)
    columns = {"t": t}
    for side, delay in (("_left", 0.1), ("_right", 0.1 + lag)):
        phase = np.mod(t - delay, STRIDE)
        on = (phase < stance) & (t >= delay)
        columns[f"grf{side}"] = np.where(on, double_hump(phase / stance), 0.0)
        columns[f"grf_x{side}"] = np.where(on, -0.2 * WEIGHT * np.sin(2 * np.pi * phase / stance),
                                           0.0)  # fmt: skip
        if heel is not None:
            columns[f"heel_velocity_x{side}"] = np.where(on, heel(phase), 0.0) - BELT
        if torque is not None:
            columns[f"hip_torque{side}"] = torque(phase)
            columns[f"omega{side}"] = np.full_like(t, 2.0)
    return columns


def test_a_force_plate_threshold_cuts_the_stance_where_the_curve_crosses_it():
    crossing = scipy.optimize.brentq(lambda s: double_hump(s) - walk_analysis.CONTACT_FORCE,
                                     0.0, 0.2)  # fmt: skip
    for load in walk_analysis.stance_loads(walk(), MASS):
        assert load.duration == pytest.approx(STANCE * (1 - 2 * crossing), abs=2.0 / RATE)


def test_the_humps_and_the_valley_are_the_closed_forms():
    c = math.sqrt((9 * B - A) / (12 * B))
    x = math.acos(c)
    hump = A * math.sin(x) + B * math.sin(3 * x)
    loads = walk_analysis.stance_loads(walk(), MASS, threshold=TOUCH)
    assert len(loads) == 8  # four strides, two feet
    for load in loads:
        assert load.first_hump == pytest.approx(hump, rel=1e-6)
        assert load.second_hump == pytest.approx(hump, rel=1e-6)
        assert load.valley == pytest.approx(A - B, rel=1e-6)
        assert load.first_hump_phase == pytest.approx(x / math.pi, abs=2e-3)
        assert load.second_hump_phase == pytest.approx(1 - x / math.pi, abs=2e-3)
        assert load.duration == pytest.approx(STANCE, abs=2.0 / RATE)
        assert load.braking_peak == pytest.approx(-0.2, rel=1e-6)
        assert load.propulsive_peak == pytest.approx(0.2, rel=1e-6)
        # the steepest rise is at strike: pi*(A + 3B)/T BW/s
        assert load.loading_rate == pytest.approx(math.pi * (A + 3 * B) / STANCE, rel=2e-3)
        assert load.early_stance_min == pytest.approx(
            A * math.sin(0.05 * math.pi) + B * math.sin(0.15 * math.pi), rel=5e-3
        )


def test_a_known_ramp_gives_its_slope_as_both_loading_rates():
    slope = 12.0  # BW/s
    t = np.arange(0.0, 2.0, 1.0 / RATE)
    rising = np.clip(slope * (t - 0.2), 0.0, 0.9)  # to 0.9 BW in 75 ms, then held
    force = np.where(t < 1.0, rising, 0.0) * WEIGHT
    columns = {"t": t, "grf_left": force, "grf_right": np.zeros_like(t)}
    (load,) = walk_analysis.stance_loads(columns, MASS)
    assert load.first_hump == pytest.approx(0.9)
    assert load.loading_rate == pytest.approx(slope, rel=1e-6)
    assert load.loading_rate_20_80 == pytest.approx(slope, rel=1e-6)


@pytest.mark.parametrize(("stance", "lag", "double", "flight"), [
    (0.66, 0.55, 2 * (0.66 - 0.55) / STRIDE, 0.0),  # walking: two double supports a stride
    (0.44, 0.55, 0.0, 2 * (0.55 - 0.44) / STRIDE),  # running: two flights a stride
])  # fmt: skip
def test_stance_double_support_and_flight_fractions(stance, lag, double, flight):
    found = walk_analysis.strides(walk(stance=stance, lag=lag), MASS, start=0.5, threshold=TOUCH)
    assert len(found) == 5  # from 0.5 s, each stance with a next strike
    for stride in found:
        assert stride.duration == pytest.approx(STRIDE, abs=1.0 / RATE)
        assert stride.stance_fraction == pytest.approx(stance / STRIDE, abs=2e-3)
        assert stride.double_support_fraction == pytest.approx(double, abs=2e-3)
        assert stride.flight_fraction == pytest.approx(flight, abs=2e-3)


def test_a_bounce_after_strike_stays_one_stance_and_shows_as_unloading():
    columns = walk()
    t, force = columns["t"], columns["grf_left"]
    phase = np.mod(t - 0.1, STRIDE)
    columns["grf_left"] = np.where((phase > 0.02) & (phase < 0.06), 0.0, force)  # 40 ms off
    loads = walk_analysis.stance_loads(columns, MASS, threshold=TOUCH)
    loads = [load for load in loads if load.side == "_left"]
    assert len(loads) == 4
    assert all(load.duration == pytest.approx(STANCE, abs=2.0 / RATE) for load in loads)
    assert all(load.early_stance_min == 0.0 for load in loads)


def test_a_swinging_foot_touching_the_belt_is_a_touch_not_a_stance():
    """A 4 ms, 30 N scuff 0.13 s before each left strike (beyond the bounce's join) leaves
    the stances, their humps and the strides as without it, and is counted as a touch."""
    plain = walk()
    columns = walk()
    t = columns["t"]
    phase = np.mod(t - 0.1, STRIDE)
    scuff = (phase > STRIDE - 0.13) & (phase < STRIDE - 0.126)
    columns["grf_left"] = np.where(scuff, 30.0, columns["grf_left"])
    assert len(walk_analysis.touches(t, columns["grf_left"])) == 4
    assert walk_analysis.stances(t, columns["grf_left"]) == walk_analysis.stances(
        t, plain["grf_left"]
    )
    with_scuffs = walk_analysis.summary(columns, MASS, start=0.5)
    without = walk_analysis.summary(plain, MASS, start=0.5)
    assert with_scuffs["touches"] == 4 and without["touches"] == 0
    foot_strides = 2 * (t[-1] - 0.5) / STRIDE  # both feet's strides from the start
    assert with_scuffs["touches_per_stride"] == pytest.approx(4 / foot_strides)
    for name in ("first_hump", "valley", "stance_fraction", "loading_rate"):
        assert with_scuffs[name] == pytest.approx(without[name], rel=1e-9)


def test_the_heel_slip_is_the_integral_of_its_speed_over_the_belt():
    v0, tau = 0.3, 0.05  # m/s, s
    columns = walk(heel=lambda phase: v0 * np.exp(-phase / tau))
    rest = tau * math.log(v0 / walk_analysis.HEEL_AT_REST)
    expected = v0 * tau * (1 - math.exp(-rest / tau))
    for load in walk_analysis.stance_loads(columns, MASS, belt_speed=BELT, threshold=TOUCH):
        assert load.heel_speed == pytest.approx(v0, rel=3e-3)  # within a row of strike
        assert load.heel_slip == pytest.approx(expected, rel=5e-3)


def test_the_hip_power_and_work_per_stride():
    """A torque of 10 + 5*cos(2*pi*phase/T) N m at 2 rad/s: 20*T J of work per stride,
    all of it positive, 30 W at its peak."""
    torque = lambda phase: 10.0 + 5.0 * np.cos(2 * np.pi * phase / STRIDE)  # noqa: E731
    for stride in walk_analysis.strides(walk(torque=torque), MASS, threshold=TOUCH):
        assert stride.hip_work == pytest.approx(20.0 * STRIDE / MASS, rel=1e-3)
        assert stride.hip_positive_work == pytest.approx(stride.hip_work)
        assert stride.hip_peak_power == pytest.approx(30.0 / MASS, rel=1e-6)
    loads = walk_analysis.stance_loads(walk(torque=torque), MASS, threshold=TOUCH)
    assert all(load.hip_moment_peak == pytest.approx(15.0 / MASS) for load in loads)


def test_the_summary_averages_each_side_and_both():
    result = walk_analysis.summary(walk(), MASS, start=0.5)
    assert result["stances"] == 7  # the left's first strike (0.1 s) lies before the start
    assert result["valley"] == pytest.approx(A - B, rel=1e-6)
    assert result["valley_left"] == pytest.approx(A - B, rel=1e-6)
    assert result["heel_slip"] is None  # no heel gauge in these columns
    assert result["peak_max"] == pytest.approx(result["peak"])


def test_the_normative_hip_is_the_shipped_table():
    normative = walk_analysis.normative_hip(1.1)
    assert normative["hip_moment_peak"] == pytest.approx(1.193)  # 56 % of the stride
    assert normative["hip_peak_power"] == pytest.approx(1.389)
    assert walk_analysis.normative_hip(2.2)["hip_work"] == pytest.approx(2 * normative["hip_work"])


def test_a_stance_resampled_to_percent_of_stance():
    curve = walk_analysis.normalised_stance(double_hump(np.linspace(0, 1, 337)))
    assert curve.size == 101
    expected = double_hump(np.linspace(0, 1, 101))
    np.testing.assert_allclose(curve, expected, rtol=0, atol=2e-3 * WEIGHT)
