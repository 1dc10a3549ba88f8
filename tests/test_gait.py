"""Gait references: the fit reproduces the normative data, derivatives are consistent,
the ramp-in starts at rest, and sit-to-stand reaches its angles."""

import math

import numpy as np
import pytest

from exo.physics import gait

TILT = 10.0
COEFFICIENTS = gait.coefficients(TILT)


def reference(kind=gait.GAIT, stride=1.1, ramp=1.1, scale=1.0, sit=(1.4, 1.57, 0.17)):
    return gait.GaitReference(
        kind, COEFFICIENTS, stride, ramp, scale, np.array(sit), gait.series_starts(COEFFICIENTS)
    )


@pytest.mark.parametrize(
    ("joint", "column", "offset"),
    [
        (gait.HIP, "hip_deg", -TILT),
        (gait.KNEE, "knee_deg", 0.0),
        (gait.ANKLE, "ankle_dorsi_deg", 0.0),
    ],
)
def test_fourier_fit_reproduces_the_normative_angles(joint, column, offset):
    data = gait.normative()
    steady = reference(ramp=1e-9, stride=1.0)
    fitted = [
        math.degrees(gait.joint_reference(steady, joint, p / 100)[0]) for p in data["percent_gait"]
    ]
    np.testing.assert_allclose(fitted, data[column] + offset, atol=1.0)


def test_hip_moment_is_flexion_positive():
    data = gait.normative()
    steady = reference(ramp=1e-9, stride=1.0)
    at_push_off = gait.joint_reference(steady, gait.HIP_MOMENT, 0.56)[0]
    assert at_push_off == pytest.approx(-data["hip_moment_Nm_per_kg"][28], abs=0.1)


@pytest.mark.parametrize("lag", [0.0, 0.55])
def test_a_legs_moments_follow_the_normative_data_and_ramp_in_from_nothing(lag):
    data = gait.normative()
    columns = ("hip_moment_Nm_per_kg", "knee_moment_Nm_per_kg", "ankle_moment_Nm_per_kg")
    steady = reference(ramp=1e-9, stride=1.0)
    for sample, percent in enumerate(data["percent_gait"]):
        t = 1.0 + percent / 100 + lag  # a stride in, past the ramp
        _, moments = gait.leg_gait(steady, t, lag, steady.starts)
        table = [-data[column][sample] for column in columns]  # the table is extensor positive
        np.testing.assert_allclose(moments, table, atol=0.1)
    ramping = reference(ramp=1.0, stride=1.0)
    assert gait.leg_gait(ramping, 0.0, lag, ramping.starts)[1] == (0.0, 0.0, 0.0)
    halfway = gait.smoothstep(0.5)[0]
    ramped = gait.leg_gait(ramping, 0.5, lag, ramping.starts)[1]
    full = gait.leg_gait(steady, 0.5, lag, steady.starts)[1]
    np.testing.assert_allclose(ramped, halfway * np.array(full), rtol=1e-12)


@pytest.mark.parametrize("joint", [gait.HIP, gait.KNEE, gait.ANKLE])
@pytest.mark.parametrize("order", [1, 2, 3])
def test_derivatives_through_ramp_and_gait_match_finite_differences(joint, order):
    ref = reference(scale=0.8)
    h = 1e-5
    for t in np.linspace(0.05, 3.0, 40):
        analytic = gait.joint_reference(ref, joint, t)[order]
        numeric = (
            gait.joint_reference(ref, joint, t + h)[order - 1]
            - gait.joint_reference(ref, joint, t - h)[order - 1]
        ) / (2 * h)
        assert analytic == pytest.approx(numeric, rel=1e-4, abs=1e-3 * 10**order)


def test_ramp_in_starts_at_rest_at_the_first_sample():
    ref = reference()
    start = gait.joint_reference(ref, gait.HIP, 0.0)
    assert start[0] == pytest.approx(math.radians(gait.normative()["hip_deg"][0] - TILT), abs=0.02)
    assert start[1:] == (0.0, 0.0, 0.0)
    # after the ramp the reference is periodic with the stride
    later = gait.joint_reference(ref, gait.HIP, 1.5)
    one_stride_on = gait.joint_reference(ref, gait.HIP, 2.6)
    assert later == pytest.approx(one_stride_on, rel=1e-9, abs=1e-9)


def test_amplitude_scale_shrinks_the_excursion_about_the_mean():
    full, half = reference(ramp=1e-9), reference(ramp=1e-9, scale=0.5)
    ts = np.linspace(0, 1.1, 200)
    span = np.ptp([gait.joint_reference(full, gait.HIP, t)[0] for t in ts])
    half_span = np.ptp([gait.joint_reference(half, gait.HIP, t)[0] for t in ts])
    assert half_span == pytest.approx(0.5 * span, rel=1e-9)


def test_sit_to_stand_reaches_its_angles_and_returns():
    ref = reference(kind=gait.SIT_TO_STAND, stride=6.0)
    assert gait.joint_reference(ref, gait.HIP, 0.0) == (0.0, 0.0, 0.0, 0.0)
    seated = gait.joint_reference(ref, gait.KNEE, 0.5 * 6.0)
    assert seated == pytest.approx((1.57, 0.0, 0.0, 0.0))
    assert gait.joint_reference(ref, gait.HIP, 5.9)[0] == pytest.approx(0.0)
    rising = [gait.joint_reference(ref, gait.HIP, t)[1] for t in np.linspace(0.9, 2.7, 50)]
    assert min(rising) >= 0.0


@pytest.mark.parametrize(
    ("joint", "column", "offset"),
    [
        (gait.HIP, "hip_deg", -TILT),
        (gait.KNEE, "knee_deg", 0.0),
        (gait.ANKLE, "ankle_dorsi_deg", 0.0),
    ],
)
def test_every_joint_stays_within_a_fifth_of_a_degree_rms_of_the_data(joint, column, offset):
    data = gait.normative()
    steady = reference(ramp=1e-9, stride=1.0)
    fitted = np.array(
        [
            math.degrees(gait.joint_reference(steady, joint, p / 100)[0])
            for p in data["percent_gait"]
        ]
    )
    residual = fitted - (data[column] + offset)
    assert np.sqrt(np.mean(residual**2)) <= 0.2
    assert np.max(np.abs(residual)) <= 0.6


def test_the_default_stride_is_the_datas_cadence():
    import re

    from exo.sim import references, scenario

    header = gait.DATA.read_text().split("percent_gait")[0]
    cadence = float(re.search(r"Cadence ([0-9.]+)", header).group(1))  # strides per second
    assert references.GaitSettings().stride_time == pytest.approx(1 / cadence, abs=1e-3)
    assert scenario.load("hip-gait").reference.stride_time == pytest.approx(1 / cadence, abs=1e-3)
