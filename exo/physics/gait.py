"""Gait references: the normative walking data as smooth periodic trajectories.

The hip, knee and ankle angles and the hip moment of ``data/gait_normal_walking.csv``, and
the knee and ankle moments of ``data/gait_joint_moments.csv`` (Plug-in Gait normal data, 0-100 %
of the cycle) are fitted with Fourier series of :data:`HARMONICS` harmonics, so every
trajectory has analytic derivatives up to the third. The moments are the internal ones per kg
of body mass, each signed as its joint's angle (hip and knee flexion, ankle dorsiflexion
positive).

- Pelvic tilt: the data's hip angle is thigh relative to pelvis and includes about 10 deg
  of anterior pelvic tilt. On the test stand the pelvis is upright, so the hip reference
  subtracts ``pelvic_tilt`` (default 10 deg): the thigh then moves relative to the vertical
  as in walking, which is what gravity sees.
- Ramp-in: from rest at the cycle's first sample, each trajectory blends into the periodic
  gait over ``ramp_time`` (one stride by default) with a C3 smoothstep, so the first
  stride starts without a jump in any derivative.
- ``amplitude_scale`` scales the angles' excursions about their means.
- The sit-to-stand-like task flexes hip, knee and ankle to their ``sit_angles`` and back
  with C3 smoothsteps: stand 15 % of the cycle, flex 30 %, hold 15 %, extend 30 %, stand 10 %.
"""

import csv
import functools
import importlib.resources
import math
from typing import NamedTuple

import numpy as np

from exo.core.fourier import fourier, harmonic
from exo.core.kernel import kernel

DATA = importlib.resources.files("exo") / "data" / "gait_normal_walking.csv"
MOMENTS = importlib.resources.files("exo") / "data" / "gait_joint_moments.csv"
HARMONICS = 10  # every joint within 0.2 deg RMS of the data (max 0.6 deg, the knee)
HIP, KNEE, ANKLE, HIP_MOMENT, KNEE_MOMENT, ANKLE_MOMENT = range(6)
GAIT, SIT_TO_STAND = 0, 1
# m: the stature the per-kg joint moments, stiffnesses and dampings are taken at (normal.gcd
# does not give its subjects'; the project's reference subject): they scale with weight times
# length
MOMENT_HEIGHT = 1.75
SIT_PHASES = (0.15, 0.45, 0.6, 0.9)  # start flexing, seated, start extending, standing


class GaitReference(NamedTuple):
    """Periodic joint trajectories; angles in rad, the moments in N m/kg (as the angles)."""

    kind: int  # GAIT or SIT_TO_STAND
    coefficients: object  # float64[6, 2, HARMONICS + 1]: series, (cos, sin), harmonic
    stride_time: float  # s, the period (the sit-to-stand cycle time)
    ramp_time: float  # s
    amplitude_scale: float
    sit_angles: object  # float64[3]: hip, knee, ankle when seated, rad
    starts: object  # float64[6]: each series at t = 0 (unscaled), where the ramp starts


def _table(path):
    with path.open() as handle:
        rows = list(csv.DictReader(line for line in handle if not line.startswith("#")))
    return {key: np.array([float(row[key]) for row in rows]) for key in rows[0]}


@functools.cache
def normative():
    """{column: array} of the normative gait tables (2 % steps, 0 to 100 %): the angles,
    the hip moment and power, the knee and ankle moments."""
    return _table(DATA) | _table(MOMENTS)


def fit(values, harmonics=HARMONICS):
    """(cos, sin) Fourier coefficients of one cycle sampled at equal steps, last = first."""
    samples = np.asarray(values[:-1], dtype=float)
    phase = 2 * np.pi * np.arange(samples.size) / samples.size
    k = np.arange(harmonics + 1)
    basis = np.hstack([np.cos(np.outer(phase, k)), np.sin(np.outer(phase, k[1:]))])
    solution = np.linalg.lstsq(basis, samples, rcond=None)[0]
    return solution[: harmonics + 1], np.concatenate([[0.0], solution[harmonics + 1 :]])


def coefficients(pelvic_tilt_deg=10.0, harmonics=HARMONICS):
    """float64[6, 2, harmonics + 1] for hip, knee, ankle (rad) and their moments (N m/kg)."""
    data = normative()
    columns = (
        np.radians(data["hip_deg"] - pelvic_tilt_deg),
        np.radians(data["knee_deg"]),
        np.radians(data["ankle_dorsi_deg"]),
        -data["hip_moment_Nm_per_kg"],  # the table is extensor positive
        -data["knee_moment_Nm_per_kg"],  # extensor positive
        -data["ankle_moment_Nm_per_kg"],  # plantarflexor positive
    )
    return np.array([fit(column, harmonics) for column in columns])


def scaled_mass(mass, height):
    """What a per-kg joint quantity taken at MOMENT_HEIGHT (a normative moment, a joint's
    quasi-stiffness or damping) is multiplied by for ``mass`` (kg) of a subject ``height``
    (m) tall: the mass times height / MOMENT_HEIGHT, as joint moments scale with body weight
    times leg length (Hof 1996, Gait & Posture 4, 222)."""
    return mass * height / MOMENT_HEIGHT


def series_starts(coefficients):
    """Every series' value at t = 0 (the sum of its cosine coefficients)."""
    return coefficients[:, 0, :].sum(axis=1)


@kernel
def smoothstep(x):
    """C3 smoothstep 35x^4 - 84x^5 + 70x^6 - 20x^7 on [0, 1] and its derivatives in x."""
    if x <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    if x >= 1.0:
        return 1.0, 0.0, 0.0, 0.0
    x2 = x * x
    x3 = x2 * x
    value = x2 * x2 * (35.0 - 84.0 * x + 70.0 * x2 - 20.0 * x3)
    first = x3 * (140.0 - 420.0 * x + 420.0 * x2 - 140.0 * x3)
    second = x2 * (420.0 - 1680.0 * x + 2100.0 * x2 - 840.0 * x3)
    third = x * (840.0 - 5040.0 * x + 8400.0 * x2 - 4200.0 * x3)
    return value, first, second, third


@kernel
def sit_to_stand(angle, cycle_time, t):
    """One joint's sit-to-stand trajectory to ``angle`` (rad) and back, and its derivatives."""
    phase = (t % cycle_time) / cycle_time
    rise = (SIT_PHASES[1] - SIT_PHASES[0]) * cycle_time
    fall = (SIT_PHASES[3] - SIT_PHASES[2]) * cycle_time
    if phase < SIT_PHASES[2]:
        s, s1, s2, s3 = smoothstep((phase - SIT_PHASES[0]) * cycle_time / rise)
        return (
            angle * s,
            angle * s1 / rise,
            angle * s2 / (rise * rise),
            angle * s3 / (rise * rise * rise),
        )
    s, s1, s2, s3 = smoothstep((phase - SIT_PHASES[2]) * cycle_time / fall)
    return (
        angle * (1.0 - s), -angle * s1 / fall, -angle * s2 / (fall * fall),
        -angle * s3 / (fall * fall * fall),
    )  # fmt: skip


@kernel
def fourier_leg(coefficients, omega, t):
    """:func:`exo.core.fourier.fourier` of the hip, knee and ankle series at once, sharing
    the harmonics' cosines and sines: (value and three derivatives) of each joint, then the
    values of the three moments."""
    c1 = math.cos(omega * t)
    s1 = math.sin(omega * t)
    c = 1.0
    s = 0.0
    hip = (coefficients[HIP, 0, 0], 0.0, 0.0, 0.0)
    knee = (coefficients[KNEE, 0, 0], 0.0, 0.0, 0.0)
    ankle = (coefficients[ANKLE, 0, 0], 0.0, 0.0, 0.0)
    hip_moment = coefficients[HIP_MOMENT, 0, 0]
    knee_moment = coefficients[KNEE_MOMENT, 0, 0]
    ankle_moment = coefficients[ANKLE_MOMENT, 0, 0]
    for k in range(1, coefficients.shape[2]):
        c, s = c * c1 - s * s1, s * c1 + c * s1
        w = k * omega
        hip = harmonic(coefficients, HIP, k, c, s, w, hip)
        knee = harmonic(coefficients, KNEE, k, c, s, w, knee)
        ankle = harmonic(coefficients, ANKLE, k, c, s, w, ankle)
        hip_moment += coefficients[HIP_MOMENT, 0, k] * c + coefficients[HIP_MOMENT, 1, k] * s
        knee_moment += coefficients[KNEE_MOMENT, 0, k] * c + coefficients[KNEE_MOMENT, 1, k] * s
        ankle_moment += coefficients[ANKLE_MOMENT, 0, k] * c + coefficients[ANKLE_MOMENT, 1, k] * s
    return hip, knee, ankle, (hip_moment, knee_moment, ankle_moment)


@kernel
def ramp_terms(gait, t):
    """The ramp-in smoothstep at t and its time derivatives (1, 0, 0, 0 once ramped in)."""
    if t >= gait.ramp_time:
        return 1.0, 0.0, 0.0, 0.0
    ramp = gait.ramp_time
    s, s1, s2, s3 = smoothstep(t / ramp)
    return s, s1 / ramp, s2 / (ramp * ramp), s3 / (ramp * ramp * ramp)


@kernel
def shaped(gait, joint, series, ramp, start):
    """A joint's periodic series scaled about its mean and ramped in from ``start`` (its
    unscaled value where the leg starts) at rest; a moment unscaled, ramped in from nothing."""
    g, g1, g2, g3 = series
    if joint >= HIP_MOMENT:
        start = 0.0
    else:
        mean = gait.coefficients[joint, 0, 0]
        scale = gait.amplitude_scale
        g, g1, g2, g3 = mean + scale * (g - mean), scale * g1, scale * g2, scale * g3
        start = mean + scale * (start - mean)
    s, s1, s2, s3 = ramp
    if s == 1.0 and s1 == 0.0 and s2 == 0.0 and s3 == 0.0:
        return g, g1, g2, g3
    delta = g - start
    return (
        start + s * delta,
        s1 * delta + s * g1,
        s2 * delta + 2.0 * s1 * g1 + s * g2,
        s3 * delta + 3.0 * s2 * g1 + 3.0 * s1 * g2 + s * g3,
    )


@kernel
def joint_reference(gait, joint, t):
    """(q, q', q'', q''') of one series (HIP, KNEE, ANKLE or a moment) at time t (s)."""
    if gait.kind == SIT_TO_STAND:
        if joint >= HIP_MOMENT:
            return 0.0, 0.0, 0.0, 0.0
        return sit_to_stand(gait.sit_angles[joint], gait.stride_time, t)
    omega = 2.0 * math.pi / gait.stride_time
    series = fourier(gait.coefficients, joint, omega, t)
    return shaped(gait, joint, series, ramp_terms(gait, t), gait.starts[joint])


@kernel
def leg_gait(gait, t, lag, starts):
    """(pose, moments) at time t (s) of a leg whose gait runs ``lag`` s behind: the pose is
    the hip's, the knee's and the ankle's (q, q', q'', q''') ramped in from ``starts`` (its
    series at t = 0, unscaled), the moments the normative hip, knee and ankle moments
    (N m/kg, signed as their joints' angles) ramped in from nothing; every series is
    evaluated together."""
    if gait.kind == SIT_TO_STAND:
        pose = (
            joint_reference(gait, HIP, t - lag), joint_reference(gait, KNEE, t - lag),
            joint_reference(gait, ANKLE, t - lag),
        )  # fmt: skip
        return pose, (0.0, 0.0, 0.0)
    omega = 2.0 * math.pi / gait.stride_time
    hip, knee, ankle, moments = fourier_leg(gait.coefficients, omega, t - lag)
    ramp = ramp_terms(gait, t)
    pose = (
        shaped(gait, HIP, hip, ramp, starts[HIP]), shaped(gait, KNEE, knee, ramp, starts[KNEE]),
        shaped(gait, ANKLE, ankle, ramp, starts[ANKLE]),
    )  # fmt: skip
    return pose, (ramp[0] * moments[0], ramp[0] * moments[1], ramp[0] * moments[2])


@kernel
def leg_references(gait, t, lag, starts):
    """The pose of :func:`leg_gait`."""
    return leg_gait(gait, t, lag, starts)[0]


def series_at(coefficients, stride_time, t):
    """Every series' value at time t (s) of the periodic gait, unscaled."""
    omega = 2.0 * math.pi / stride_time
    series = range(coefficients.shape[0])
    return np.array([fourier(coefficients, joint, omega, t)[0] for joint in series])
