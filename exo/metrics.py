"""Scores of a rollout: tracking error, effort, and whether it stayed bounded."""

import math

import numpy as np

SETTLING_BAND = 0.02  # settled: within 2 % of the step amplitude
LIMIT_BAND = 0.02  # "at its limit": within 2 % of the pressure or valve range


def _finite_or_none(value):
    value = float(value)
    return value if math.isfinite(value) else None


def settling_time(t, theta, reference, step_start, amplitude):
    """Time from ``step_start`` after which |theta - final reference| stays within 2 % of
    the step, s; None if it never settles."""
    if amplitude == 0 or len(t) == 0:
        return None
    outside = np.abs(theta - reference[-1]) > SETTLING_BAND * abs(amplitude)
    after = t >= step_start
    if outside[-1]:
        return None
    last_outside = np.flatnonzero(outside & after)
    if last_outside.size == 0:
        return 0.0
    return float(t[last_outside[-1] + 1] - step_start)


def compute(rollout, scenario):
    """The metrics dict written to metrics.json (SI units; null where undefined)."""
    t = rollout.column("t")
    theta = rollout.column("theta")
    reference = rollout.column("theta_ref")
    scored = t >= scenario.metrics.start
    error = (theta - reference)[scored]
    rms = np.sqrt(np.mean(error**2)) if error.size else math.nan
    peak = np.max(np.abs(error)) if error.size else math.nan
    hydraulics = scenario.plant.hydraulics
    pressure = rollout.column("pressure")[scored]
    current = rollout.column("valve_current")[scored]
    span = hydraulics.supply_pressure - hydraulics.min_pressure
    at_pressure_limit = (pressure > hydraulics.supply_pressure - LIMIT_BAND * span) | (
        pressure < hydraulics.min_pressure + LIMIT_BAND * span
    )
    at_valve_limit = np.abs(current) > (1 - LIMIT_BAND) * hydraulics.max_valve_current
    scored_time = t[scored][-1] - t[scored][0] if error.size > 1 else math.nan
    result = {
        "rms_error_rad": _finite_or_none(rms),
        "max_error_rad": _finite_or_none(peak),
        "rms_error_deg": _finite_or_none(math.degrees(rms)),
        "max_error_deg": _finite_or_none(math.degrees(peak)),
        "max_abs_pressure_pa": _finite_or_none(np.max(np.abs(rollout.column("pressure")))),
        "max_abs_hip_torque_nm": _finite_or_none(np.max(np.abs(rollout.column("hip_torque")))),
        "max_abs_valve_current": _finite_or_none(np.max(np.abs(rollout.column("valve_current")))),
        "pressure_limit_fraction": _finite_or_none(
            np.mean(at_pressure_limit) if error.size else math.nan
        ),
        "valve_saturation_fraction": _finite_or_none(
            np.mean(at_valve_limit) if error.size else math.nan
        ),
        "valve_total_variation_per_s": _finite_or_none(
            np.sum(np.abs(np.diff(current))) / scored_time if error.size > 1 else math.nan
        ),
        "diverged": bool(rollout.diverged),
        "simulated_time_s": float(rollout.steps * scenario.timestep),
        "steps_per_second": _finite_or_none(rollout.steps_per_second),
        "realtime_factor": _finite_or_none(
            rollout.steps * scenario.timestep / rollout.wall_time if rollout.wall_time else math.nan
        ),
        "backend": rollout.backend,
        "message": rollout.message,
    }
    if scenario.reference.kind == "step":
        result["settling_time_s"] = settling_time(
            t, theta, reference, scenario.reference.start, scenario.reference.amplitude
        )
    return result
