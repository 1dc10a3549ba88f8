"""Gait loads of a walking rollout, as a gait lab measures them (``docs/physics.md`` §14).

From a trace's columns alone (no MuJoCo): each foot's stance phases where its vertical
ground reaction exceeds :data:`CONTACT_FORCE` (a force plate's contact threshold) for at
least :data:`SHORTEST_STANCE` (a shorter contact is a touch of the swinging foot); per
stance the vertical reaction's first hump, mid-stance valley and second hump, the loading
rate at the trace's own rate, the fore-aft braking and propulsive peaks, the heel's speed
over the belt at strike and its slip, and the hip moment's peak; per stride the stance,
double-support and flight fractions and the hip's power and work. Forces are in body
weights (BW: the wearer's mass times g, not the weight the harness leaves to the feet),
the hip's moment, power and work per kg of body mass, as the normative data are
(:func:`normative_hip`).

Column names: ``t`` (s), ``grf{side}`` (vertical, N, up), ``grf_x{side}`` (fore-aft, N,
forward +), ``hip_torque{side}`` and ``wearer_torque{side}`` (N m, flexion +),
``omega{side}`` (rad/s) and ``heel_velocity_x{side}`` (the heel's fore-aft velocity in
the world, m/s), for the sides ``_left`` and ``_right``; a column that is missing leaves
the figures that need it None.
"""

import math
from typing import NamedTuple

import numpy as np

from exo.physics import gait

SIDES = ("_left", "_right")
CONTACT_FORCE = 20.0  # N: a foot is in stance above it (a force plate's contact threshold)
GRAVITY = 9.81  # m/s^2
FIRST_HALF = 0.5  # of stance: the first hump lies before it, the second after
EARLY_STANCE = (0.05, 0.40)  # of stance: where a walking foot must not unload
RISE = (0.2, 0.8)  # of the first hump: the loading rate's 20-80 % rise
NORMATIVE_STANCE = 0.655  # of the stride: the normative data's stance (its FootOff, 65.5 %)
HEEL_AT_REST = 0.05  # m/s over the belt: the heel has stopped sliding
SHORTEST_SWING = 0.1  # s: a foot off the belt for less is bouncing within one stance
SHORTEST_STANCE = 0.1  # s: a contact shorter is a swinging foot's touch, not a stance


class Stance(NamedTuple):
    """One foot's stance phase: rows ``strike`` to ``off`` (exclusive) above the threshold."""

    strike: int
    off: int


class StanceLoads(NamedTuple):
    """What a force plate and a heel marker give for one stance; forces in BW."""

    side: str  # "_left" or "_right"
    strike_time: float  # s
    duration: float  # s
    first_hump: float  # BW, the largest vertical reaction in the first half of stance
    valley: float  # BW, the least between the two humps
    second_hump: float  # BW, the largest in the second half
    peak: float  # BW, the largest over the stance
    first_hump_phase: float  # of stance
    second_hump_phase: float  # of stance
    loading_rate: float  # BW/s, the steepest rise from strike to the first hump
    loading_rate_20_80: float  # BW/s, the mean rise from 20 to 80 % of the first hump
    early_stance_min: float  # BW, the least from 5 to 40 % of stance
    braking_peak: float  # BW, the most negative fore-aft reaction (None without the column)
    propulsive_peak: float  # BW, the most positive one
    heel_speed: float  # m/s, the heel's fore-aft speed over the belt at strike
    heel_slip: float  # m, how far the heel slides over the belt after strike (:func:`heel_slip`)
    hip_moment_peak: float  # N m/kg, the largest |hip moment| in stance


class Stride(NamedTuple):
    """One foot's stride, strike to its next strike."""

    side: str
    start_time: float  # s
    duration: float  # s
    stance_fraction: float
    double_support_fraction: float  # both feet above the contact threshold
    flight_fraction: float  # neither foot above it
    hip_work: float  # J/kg, the net work of the hip's moment over the stride
    hip_positive_work: float  # J/kg, of its positive power only
    hip_peak_power: float  # W/kg, the largest |power|


def contacts(t, force, threshold=CONTACT_FORCE, shortest_swing=SHORTEST_SWING):
    """Every complete contact of one foot's vertical reaction (N) at times ``t`` (s): runs
    of rows above ``threshold`` that neither start at the first row nor reach the last, a
    run that follows the previous one within ``shortest_swing`` (s) joined to it (a foot
    that bounces off the belt after strike: :class:`StanceLoads` shows the gap as
    ``early_stance_min``)."""
    contact = np.asarray(force) > threshold
    edges = np.diff(contact.astype(np.int8))
    strikes = np.flatnonzero(edges == 1) + 1
    offs = np.flatnonzero(edges == -1) + 1
    runs = []
    for strike in strikes:
        later = offs[offs > strike]
        if not later.size:  # the trace ends in this stance: the one it continues is cut short
            if runs and t[strike] - t[runs[-1].off] < shortest_swing:
                runs.pop()
            break
        if runs and t[strike] - t[runs[-1].off] < shortest_swing:
            runs[-1] = Stance(runs[-1].strike, int(later[0]))
        else:
            runs.append(Stance(int(strike), int(later[0])))
    return runs


def stances(t, force, threshold=CONTACT_FORCE, shortest_swing=SHORTEST_SWING):
    """The complete stance phases of one foot (:func:`contacts` lasting at least
    :data:`SHORTEST_STANCE`); the shorter ones are :func:`touches`."""
    runs = contacts(t, force, threshold, shortest_swing)
    return [run for run in runs if t[run.off] - t[run.strike] >= SHORTEST_STANCE]


def touches(t, force, threshold=CONTACT_FORCE, shortest_swing=SHORTEST_SWING):
    """The :func:`contacts` shorter than :data:`SHORTEST_STANCE`: a swinging foot that
    touches the belt (a scuff), which a gait lab does not count as a stance."""
    runs = contacts(t, force, threshold, shortest_swing)
    return [run for run in runs if t[run.off] - t[run.strike] < SHORTEST_STANCE]


def humps(force):
    """(first hump, valley, second hump, first's index, second's index) of one stance's
    vertical reaction: the largest value in each half and the least between them."""
    force = np.asarray(force)
    half = max(1, int(round(FIRST_HALF * force.size)))
    first = int(np.argmax(force[:half]))
    second = half + int(np.argmax(force[half:])) if force.size > half else first
    valley = float(np.min(force[first : second + 1]))
    return float(force[first]), valley, float(force[second]), first, second


def loading_rates(t, force, strike, first_hump):
    """(steepest slope, 20-80 % mean slope) of the vertical reaction from the row before
    ``strike`` to the first hump's row ``first_hump`` (absolute indices), in force units
    per second at the trace's own rate."""
    start = max(strike - 1, 0)
    segment_t, segment_f = t[start : first_hump + 1], force[start : first_hump + 1]
    if segment_t.size < 2:
        return math.nan, math.nan
    steepest = float(np.max(np.diff(segment_f) / np.diff(segment_t)))
    peak = force[first_hump]
    low, high = (_first_crossing(segment_t, segment_f, level * peak) for level in RISE)
    spread = RISE[1] - RISE[0]
    rise = spread * peak / (high - low) if high > low else math.nan
    return steepest, float(rise)


def _first_crossing(t, values, level):
    """The time ``values`` first reach ``level``, linearly interpolated between rows."""
    above = np.flatnonzero(values >= level)
    if above.size == 0:
        return math.nan
    i = int(above[0])
    if i == 0:
        return float(t[0])
    fraction = (level - values[i - 1]) / (values[i] - values[i - 1])
    return float(t[i - 1] + fraction * (t[i] - t[i - 1]))


def heel_slip(t, relative_velocity, strike, end):
    """(the heel's speed over the belt at ``strike`` in m/s, how far it slides over the
    belt in m): the velocity relative to the belt integrated (trapezoid rule) from strike
    until the heel comes to rest on the belt (its speed first below :data:`HEEL_AT_REST`),
    at the latest at row ``end``, as a heel marker over a force plate measures slip."""
    speed = float(relative_velocity[strike])
    segment_v = relative_velocity[strike : end + 1]
    rest = np.flatnonzero(np.abs(segment_v) < HEEL_AT_REST)
    stop = int(rest[0]) if rest.size else segment_v.size - 1
    segment_t, segment_v = t[strike : strike + stop + 1], segment_v[: stop + 1]
    if segment_t.size < 2:
        return speed, 0.0
    travel = np.sum(0.5 * (segment_v[1:] + segment_v[:-1]) * np.diff(segment_t))
    return speed, float(abs(travel))


def _column(columns, name):
    value = columns.get(name)
    return None if value is None else np.asarray(value, dtype=float)


def hip_moment(columns, side):
    """The hip's moment (N m, flexion +): the servo's torque and the wearer's, if any."""
    torque = _column(columns, f"hip_torque{side}")
    if torque is None:
        return None
    wearer = _column(columns, f"wearer_torque{side}")
    return torque if wearer is None else torque + wearer


def stance_loads(columns, body_mass, belt_speed=0.0, start=0.0, threshold=CONTACT_FORCE):
    """The :class:`StanceLoads` of every complete stance of both feet whose strike lies at
    or after ``start`` (s); ``body_mass`` in kg, ``belt_speed`` in m/s (the belt's surface
    moves backwards at it)."""
    t = _column(columns, "t")
    weight = body_mass * GRAVITY
    found = []
    for side in SIDES:
        vertical = _column(columns, f"grf{side}")
        fore_aft = _column(columns, f"grf_x{side}")
        heel = _column(columns, f"heel_velocity_x{side}")
        moment = hip_moment(columns, side)
        for stance in stances(t, vertical, threshold):
            if t[stance.strike] < start:
                continue
            rows = slice(stance.strike, stance.off)
            force = vertical[rows]
            first, valley, second, i1, i2 = humps(force)
            steepest, rise = loading_rates(t, vertical, stance.strike, stance.strike + i1)
            phase = np.arange(force.size) / force.size
            early = force[(phase >= EARLY_STANCE[0]) & (phase <= EARLY_STANCE[1])]
            braking = propulsive = speed = slip = moment_peak = None
            if fore_aft is not None:
                braking = float(fore_aft[rows].min() / weight)
                propulsive = float(fore_aft[rows].max() / weight)
            if heel is not None:
                middle = stance.strike + force.size // 2
                speed, slip = heel_slip(t, heel + belt_speed, stance.strike, middle)
            if moment is not None:
                moment_peak = float(np.abs(moment[rows]).max() / body_mass)
            found.append(StanceLoads(
                side, float(t[stance.strike]), float(t[stance.off] - t[stance.strike]),
                first / weight, valley / weight, second / weight, float(force.max()) / weight,
                i1 / force.size, i2 / force.size, steepest / weight, rise / weight,
                float(early.min()) / weight if early.size else math.nan, braking, propulsive,
                speed, slip, moment_peak,
            ))  # fmt: skip
    return found


def strides(columns, body_mass, start=0.0, threshold=CONTACT_FORCE):
    """The :class:`Stride` of each foot from every strike at or after ``start`` (s) to its
    next strike; the double-support and flight fractions over the same rows."""
    t = _column(columns, "t")
    contact = np.stack([_column(columns, f"grf{side}") > threshold for side in SIDES])
    both = contact.all(axis=0)
    neither = ~contact.any(axis=0)
    found = []
    for side in SIDES:
        moment = hip_moment(columns, side)
        omega = _column(columns, f"omega{side}")
        power = None if moment is None or omega is None else moment * omega / body_mass
        phases = stances(t, _column(columns, f"grf{side}"), threshold)
        for this, following in zip(phases, phases[1:], strict=False):
            if t[this.strike] < start:
                continue
            rows = slice(this.strike, following.strike)
            duration = float(t[following.strike] - t[this.strike])
            work = positive = peak = None
            if power is not None:
                p, dt = power[rows], np.diff(t[this.strike : following.strike + 1])
                work = float(np.sum(p * dt))
                positive = float(np.sum(np.maximum(p, 0.0) * dt))
                peak = float(np.abs(p).max())
            found.append(Stride(
                side, float(t[this.strike]), duration,
                float(t[this.off] - t[this.strike]) / duration, float(np.mean(both[rows])),
                float(np.mean(neither[rows])), work, positive, peak,
            ))  # fmt: skip
    return found


def normative_hip(stride_time):
    """The shipped normative data's hip (``exo/data/gait_normal_walking.csv``) at a stride
    of ``stride_time`` (s): {"hip_moment_peak": the largest |moment| in stance, N m/kg;
    "hip_peak_power": W/kg; "hip_work", "hip_positive_work": per stride, J/kg}."""
    data = gait.normative()
    phase = data["percent_gait"] / 100.0
    moment, power = data["hip_moment_Nm_per_kg"], data["hip_power_W_per_kg"]
    stance = phase <= NORMATIVE_STANCE
    return {
        "hip_moment_peak": float(np.abs(moment[stance]).max()),
        "hip_peak_power": float(np.abs(power).max()),
        "hip_work": float(np.trapezoid(power, phase) * stride_time),
        "hip_positive_work": float(np.trapezoid(np.maximum(power, 0.0), phase) * stride_time),
    }


def _mean(values):
    values = [v for v in values if v is not None and math.isfinite(v)]
    return float(np.mean(values)) if values else None


def summary(columns, body_mass, belt_speed=0.0, start=0.0, threshold=CONTACT_FORCE):
    """{name: value}: the means over the complete stances and strides from ``start`` (s)
    of every :class:`StanceLoads` and :class:`Stride` figure, for each side (``name_left``,
    ``name_right``) and both together (``name``); ``peak`` and ``loading_rate`` also as
    the largest of any stance (``peak_max``, ``loading_rate_max``) and ``early_stance_min``
    as the least (``early_stance_min_min``); ``touches``, how many contacts of either foot
    were too short to be a stance, and ``touches_per_stride`` per foot's stride
    (over the rows from ``start``). None where no stance or column gives it."""
    loads = stance_loads(columns, body_mass, belt_speed, start, threshold)
    cycles = strides(columns, body_mass, start, threshold)
    result = {}
    for records, fields in ((loads, StanceLoads._fields[3:]), (cycles, Stride._fields[3:])):
        for name in fields:
            result[name] = _mean(getattr(r, name) for r in records)
            for side in SIDES:
                result[f"{name}{side}"] = _mean(getattr(r, name) for r in records if r.side == side)
    extremes = (("peak", max), ("loading_rate", max), ("early_stance_min", min))
    for name, pick in extremes:
        values = [getattr(r, name) for r in loads if math.isfinite(getattr(r, name))]
        result[f"{name}_{pick.__name__}"] = float(pick(values)) if values else None
    result["stances"] = len(loads)
    result["strides"] = len(cycles)
    t = _column(columns, "t")
    result["touches"] = sum(
        int(t[touch.strike] >= start)
        for side in SIDES
        for touch in touches(t, _column(columns, f"grf{side}"), threshold)
    )
    foot_strides = 2 * (t[-1] - start) / np.mean([c.duration for c in cycles]) if cycles else 0
    result["touches_per_stride"] = result["touches"] / foot_strides if cycles else None
    return result


def normalised_stance(force, points=101):
    """One stance's vertical reaction resampled at ``points`` equal steps of stance, 0 to
    100 % (linear interpolation): for curves of stances of different lengths."""
    force = np.asarray(force, dtype=float)
    return np.interp(np.linspace(0.0, 1.0, points), np.linspace(0.0, 1.0, force.size), force)


def from_rollout(rollout):
    """{column: values} of a Rollout's trace."""
    return dict(zip(rollout.columns, rollout.trace.T, strict=True))
