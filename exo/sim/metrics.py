"""Scores of a rollout: tracking error, effort, and whether it stayed bounded."""

import math

import numpy as np

from exo.sim import plant
from exo.sim.references import PERIODIC_KINDS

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


def hydraulic_energy(rollout, hydraulics, scored):
    """(the energy the servos draw from the supply, the positive mechanical work their
    torques deliver at the hips), J, over the ``scored`` rows, both by the trapezoid rule:
    the supply's power Ps*Q (:meth:`HydraulicParameters.supply_flow`) and max(0, tau*omega)."""
    t = rollout.column("t")[scored]
    if t.size < 2:
        return math.nan, math.nan
    supplied = delivered = 0.0
    chambers = rollout.layout.chambers or (None,) * len(rollout.layout.servos)
    for servo, chamber in zip(rollout.layout.servos, chambers, strict=True):
        velocity = rollout.column(servo.velocity)[scored]
        if chamber is None:
            across = rollout.column(servo.pressure)[scored]
        else:  # the two-chamber piston leaks P1 - P2 across
            across = rollout.column(chamber.pressure_1) - rollout.column(chamber.pressure_2)
            across = across[scored]
        flow = hydraulics.supply_flow(velocity, across)
        power = rollout.column(servo.torque)[scored] * velocity
        supplied += np.trapezoid(hydraulics.supply_pressure * flow, t)
        delivered += np.trapezoid(np.maximum(power, 0.0), t)
    return float(supplied), float(delivered)


def stride_rms_deg(t, error, stride_time, lag):
    """RMS of ``error`` (rad) over each whole stride of ``stride_time`` (s) that begins
    ``lag`` (s) after a multiple of it (a joint's own strides), in deg, from the first."""
    first = math.ceil(-lag / stride_time - 1e-9)
    last = math.floor((t[-1] - lag) / stride_time + 1e-9) - 1 if t.size else first - 1
    values = []
    for k in range(first, last + 1):
        rows = (t >= k * stride_time + lag) & (t < (k + 1) * stride_time + lag)
        values.append(math.degrees(math.sqrt(np.mean(error[rows] ** 2))))
    return values


def compute(rollout, scenario, the_domain=None):
    """The metrics dict written to metrics.json (SI units; null where undefined). With
    several servos the errors are of all servos together, and each servo's follow by the
    side of its leg; ``the_domain`` (the scenario's unless given) adds its own scores."""
    t = rollout.column("t")
    scored = t >= scenario.metrics.start
    servos = rollout.layout.servos

    def each(role):
        return np.stack([rollout.column(getattr(servo, role)) for servo in servos])

    errors = (each("angle") - each("reference"))[:, scored]
    rms = np.sqrt(np.mean(errors**2)) if errors.size else math.nan
    peak = np.max(np.abs(errors)) if errors.size else math.nan
    hydraulics = scenario.plant.hydraulics
    pressure = each("pressure")[:, scored]
    current = each("valve_current")[:, scored]
    span = hydraulics.supply_pressure - hydraulics.min_pressure
    at_pressure_limit = (pressure > hydraulics.supply_pressure - LIMIT_BAND * span) | (
        pressure < hydraulics.min_pressure + LIMIT_BAND * span
    )
    at_valve_limit = np.abs(current) > (1 - LIMIT_BAND) * hydraulics.max_valve_current
    samples = errors.shape[1]
    scored_time = t[scored][-1] - t[scored][0] if samples > 1 else math.nan
    variation = np.sum(np.abs(np.diff(current, axis=1))) / len(servos)
    supplied, delivered = hydraulic_energy(rollout, hydraulics, scored)
    result = {
        "rms_error_rad": _finite_or_none(rms),
        "max_error_rad": _finite_or_none(peak),
        "rms_error_deg": _finite_or_none(math.degrees(rms)),
        "max_error_deg": _finite_or_none(math.degrees(peak)),
        "max_abs_pressure_pa": _finite_or_none(np.max(np.abs(pressure)) if samples else math.nan),
        "max_abs_hip_torque_nm": _finite_or_none(
            np.max(np.abs(each("torque")[:, scored])) if samples else math.nan
        ),
        "max_abs_valve_current": _finite_or_none(np.max(np.abs(current)) if samples else math.nan),
        "pressure_limit_fraction": _finite_or_none(
            np.mean(at_pressure_limit) if samples else math.nan
        ),
        "valve_saturation_fraction": _finite_or_none(
            np.mean(at_valve_limit) if samples else math.nan
        ),
        "valve_total_variation_per_s": _finite_or_none(
            variation / scored_time if samples > 1 else math.nan
        ),
        "hydraulic_energy_j": _finite_or_none(supplied),
        "hip_positive_work_j": _finite_or_none(delivered),
        "servo_efficiency": _finite_or_none(delivered / supplied if supplied > 0 else math.nan),
    }
    if len(servos) > 1:
        for servo, error in zip(servos, errors, strict=True):
            servo_rms = np.sqrt(np.mean(error**2)) if samples else math.nan
            servo_peak = np.max(np.abs(error)) if samples else math.nan
            result[f"rms_error_deg{servo.key_suffix}"] = _finite_or_none(math.degrees(servo_rms))
            result[f"max_error_deg{servo.key_suffix}"] = _finite_or_none(math.degrees(servo_peak))
    the_domain = the_domain or plant.domain(scenario)
    if scenario.reference.kind in PERIODIC_KINDS:  # each stride's RMS error, deg, every servo's
        lags = plant.stride_lags(scenario, the_domain)
        whole = each("angle") - each("reference")
        for servo, error, lag in zip(servos, whole, lags, strict=True):
            suffix = servo.key_suffix if len(servos) > 1 else ""
            result[f"stride_rms_error_deg{suffix}"] = stride_rms_deg(
                t, error, scenario.reference.stride_time, lag
            )
    result.update(the_domain.scores(rollout, scenario, scored))
    result.update({
        "diverged": bool(rollout.diverged),
        "simulated_time_s": float(rollout.steps * scenario.timestep),
        "steps_per_second": _finite_or_none(rollout.steps_per_second),
        "realtime_factor": _finite_or_none(
            rollout.steps * scenario.timestep / rollout.wall_time if rollout.wall_time else math.nan
        ),
        "backend": rollout.backend,
        "message": rollout.message,
    })  # fmt: skip
    if scenario.reference.kind == "step":
        first = servos[0]
        result["settling_time_s"] = settling_time(
            t, rollout.column(first.angle), rollout.column(first.reference),
            scenario.reference.start, scenario.reference.amplitude,
        )  # fmt: skip
    return result
