"""Identify a rig's hydraulics and delay from its log (``exo identify``).

The log is the trace's own format (a run folder's trace.csv is one): a CSV with a header
row, ``#`` lines as comments, columns ``t`` (s), ``valve_current`` (V, held until the next
sample), ``theta_measured`` (rad) and, when logged, ``pressure_measured`` (Pa). The
logged current is replayed open loop, from rest, through the scenario's plant (its MuJoCo
model, the hydraulic actuator's native callback, batched threaded rollouts with
``mujoco.rollout``; on the leg the wearer's knee and ankle follow the scenario's reference
as in the closed loop, and the run starts at rest where ``exo run`` starts), and the named
keys are fitted to the logged measurements by
``scipy.optimize.least_squares``: every plant key through the scenario itself (so any
``plant.hydraulics.*`` key, ``plant.inertia`` or ``plant.leg_mass_scale`` recompiles the
plant as ``exo run`` does), the delay by shifting the simulated measurements on the
physics step's grid with linear interpolation, so that it need not be a multiple of the
log's sample time. The delay is first found by a grid search (the residual of a fast
chirp is periodic in the delay), then fitted with the rest.

The 95 % intervals come from the Jacobian at the fit, each signal weighted by its own
residual variance: cov = (sum_c J_c^T J_c / s_c^2)^-1. A direction the log does not
excite (a singular value below SINGULAR of the largest) makes its keys unidentifiable:
no interval, a warning, and the scenario's own value kept in identified.toml.
"""

import csv
import math
import pathlib
from typing import NamedTuple

import mujoco
import mujoco.rollout
import numpy as np
import scipy.optimize

from exo.physics.actuator import hydraulic_callback
from exo.physics.gait import KNEE
from exo.sim import loop, plant, scenario, simulation
from exo.sim.references import leg_reference
from exo.tools import files

REQUIRED = ("t", "valve_current", "theta_measured")
PRESSURE = "pressure_measured"
MIN_SAMPLES = 50
KEYS = ("plant.inertia", "plant.leg_mass_scale", "sensor.delay")
PREFIXES = ("plant.hydraulics.",)
DELAY = "sensor.delay"
SINGULAR = 1e-7  # of the largest singular value: below it, a direction the log does not see
WIDE = 0.5  # a 95 % half-width above this share of the value: poorly identified
Z95 = 1.959963984540054
OUTPUTS = ("identification.json", "identified.toml", "identification.png")


class LogError(scenario.ScenarioError):
    """A log that cannot be used, in one line."""


class Log(NamedTuple):
    """A rig's log, in SI units."""

    t: np.ndarray  # s, strictly increasing
    valve_current: np.ndarray  # V
    theta: np.ndarray  # rad, the late measured angle
    pressure: np.ndarray | None  # Pa, the late measured load pressure (None: not logged)


def read_log(path):
    """The Log in ``path``; raises LogError naming what is wrong."""
    path = pathlib.Path(path)
    try:
        with open(path, encoding="utf-8", newline="") as handle:
            rows = [row for row in csv.reader(line for line in handle if not line.startswith("#"))]
    except FileNotFoundError:
        raise LogError(f"--data '{path}' does not exist") from None
    except (OSError, UnicodeDecodeError) as error:
        raise LogError(f"--data '{path}' cannot be read ({error})") from None
    rows = [row for row in rows if row]
    if not rows:
        raise LogError(f"--data '{path}' is empty")
    header = [name.strip() for name in rows[0]]
    missing = [name for name in REQUIRED if name not in header]
    if missing:
        raise LogError(f"--data '{path}' lacks the column(s) {', '.join(missing)} "
                       f"(needs {', '.join(REQUIRED)}, optionally {PRESSURE})")  # fmt: skip
    wanted = [*REQUIRED, *([PRESSURE] if PRESSURE in header else [])]
    columns = {name: [] for name in wanted}
    for number, row in enumerate(rows[1:], start=2):
        for name in wanted:
            index = header.index(name)
            text = row[index] if index < len(row) else ""
            try:
                value = float(text)
            except ValueError:
                raise LogError(f"--data '{path}': {name} on data line {number} is not a number "
                               f"('{text}')") from None  # fmt: skip
            if not math.isfinite(value):
                raise LogError(f"--data '{path}': {name} on data line {number} is {text}")
            columns[name].append(value)
    t = np.array(columns["t"])
    if t.size < MIN_SAMPLES:
        raise LogError(f"--data '{path}' has {t.size} samples; at least {MIN_SAMPLES} are needed")
    if np.any(np.diff(t) <= 0):
        line = int(np.argmax(np.diff(t) <= 0)) + 3
        raise LogError(f"--data '{path}': t does not increase at data line {line}")
    return Log(
        t=t,
        valve_current=np.array(columns["valve_current"]),
        theta=np.array(columns["theta_measured"]),
        pressure=np.array(columns[PRESSURE]) if PRESSURE in columns else None,
    )


class Parameter(NamedTuple):
    """A key to identify, its bounds and its scale (for the optimiser and the intervals)."""

    key: str
    low: float
    high: float
    start: float
    scale: float


def parse_parameters(texts, base):
    """The Parameters of ``--param KEY[=LOW:HIGH]`` texts for the resolved scenario ``base``:
    default bounds a third to three times the scenario's value (a delay: 0 to 0.2 s)."""
    if not texts:
        raise LogError("exo identify needs at least one --param KEY[=LOW:HIGH]")
    found = []
    tree = base.model_dump()
    for text in texts:
        key, sep, bounds = text.partition("=")
        key = key.strip()
        if key not in KEYS and not key.startswith(PREFIXES):
            raise LogError(f"--param {key}: not identifiable; choose plant.hydraulics.*, "
                           f"{', '.join(KEYS)}")  # fmt: skip
        node = tree
        for part in key.split("."):
            if not isinstance(node, dict) or part not in node:
                raise LogError(f"--param {key}: no such scenario key")
            node = node[part]
        if isinstance(node, bool) or not isinstance(node, float | int):
            raise LogError(f"--param {key}: not a number (it is {node!r})")
        value = float(node)
        if sep:
            try:
                low, high = (float(v) for v in bounds.split(":"))
            except ValueError:
                raise LogError(f"--param {key}: bounds must be LOW:HIGH numbers, got "
                               f"'{bounds}'") from None  # fmt: skip
            if not (math.isfinite(low) and math.isfinite(high) and low < high):
                raise LogError(f"--param {key}: bounds must be finite with LOW < HIGH, "
                               f"got '{bounds}'")  # fmt: skip
        elif key == DELAY:
            low, high = 0.0, 0.2
        else:
            low, high = value / 3.0, value * 3.0
        if key in (p.key for p in found):
            raise LogError(f"--param {key}: named twice")
        start = value if low <= value <= high else 0.5 * (low + high)
        scale = max(abs(start), 1e-3 * (high - low)) if key != DELAY else high - low
        found.append(Parameter(key, low, high, start, scale))
    return found


class Replay:
    """The logged valve current replayed open loop through the scenario's plant."""

    def __init__(self, raw, log):
        self.raw = scenario.apply_assignments(raw, [f"{DELAY}=0", "sensor.noise.angle=0",
                                                    "sensor.noise.velocity=0",
                                                    "sensor.noise.pressure=0"])  # fmt: skip
        self.log = log
        base = self.scenario({})
        self.timestep = base.timestep
        model = plant.plant_model(base)
        cfg = simulation.loop_config(base, model)
        if cfg.layout.hips != 1:
            raise LogError(f"exo identify needs a one-hip domain; {base.domain} has "
                           f"{cfg.layout.hips}")  # fmt: skip
        self.steps = int(math.floor(log.t[-1] / self.timestep + 1e-9)) + 1
        self.grid = np.arange(self.steps) * self.timestep
        held = np.searchsorted(log.t, self.grid, side="right") - 1
        self.current = np.where(held >= 0, log.valve_current[np.maximum(held, 0)], 0.0)
        self.layout = cfg.layout
        self.controls = self._wearer_controls(cfg.reference, model.nu)

    def scenario(self, values):
        """The resolved scenario with ``values`` ({key: value}) set."""
        assignments = [f"{key}={float(value)!r}" for key, value in values.items() if key != DELAY]
        return scenario.validate(scenario.apply_assignments(self.raw, assignments))

    def _wearer_controls(self, reference, actuators):
        """nstep x nu: the wearer's servos on their reference pose, as the closed loop
        drives them (the valve's column is set per rollout)."""
        layout = self.layout
        controls = np.zeros((self.steps, actuators))
        if reference.periodic:
            for k, t in enumerate(self.grid):
                _, pose = leg_reference(reference, 0, t)
                for servo in range(layout.servos):
                    offset = 0 if layout.index[loop.SERVO_JOINT, servo] == KNEE else 3
                    lead = layout.value[loop.SERVO_LEAD, servo]
                    target = pose[offset] + lead * pose[offset + 1]
                    controls[k, layout.index[loop.SERVO_CTRL, servo]] = target
        return controls

    def simulate(self, points):
        """(angle rad, load pressure Pa) on the physics grid for each parameter point."""
        models, states, controls = [], [], []
        for values in points:
            the_scenario = self.scenario(values)
            model = plant.plant_model(the_scenario)
            data = mujoco.MjData(model)
            cfg = simulation.loop_config(the_scenario, model)
            simulation.initial_state(model, data, the_scenario, cfg)
            state = np.zeros(mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS))
            mujoco.mj_getState(model, data, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
            models.append(model)
            states.append(state)
            limit = cfg.layout.value[loop.VALVE_LIMIT, 0]  # the plant's valve, as in the loop
            control = self.controls.copy()
            control[:, self.layout.index[loop.VALVE, 0]] = np.clip(self.current, -limit, limit)
            controls.append(control)
        from exo.sim import native

        callback = native.act_dyn() if native.available() else None
        threads = min(len(models), 2)
        datas = [mujoco.MjData(models[0]) for _ in range(threads)]
        with hydraulic_callback(callback):  # sensor row k: the readings at k*dt
            _, sensordata = mujoco.rollout.rollout(
                models, datas, np.array(states), np.array(controls), nstep=self.steps
            )
        angle = sensordata[:, :, self.layout.index[loop.ANGLE_SENSOR, 0]]
        torque = sensordata[:, :, self.layout.index[loop.TORQUE_SENSOR, 0]]  # as the loop measures
        return angle, torque / self.layout.value[loop.DISPLACEMENT, 0]

    def measured(self, angle, pressure, delay):
        """The simulated late measurements at the log's times: each signal ``delay`` s late,
        linearly interpolated on the physics grid, at rest before t = 0."""
        late = self.log.t - delay
        return (
            np.interp(late, self.grid, angle, left=angle[0]),
            np.interp(late, self.grid, pressure, left=pressure[0]),
        )


def _weights(log):
    """Each signal's residual scale: its spread in the log (the fit is then unit-free)."""
    theta = max(float(np.std(log.theta)), 1e-9)
    pressure = max(float(np.std(log.pressure)), 1.0) if log.pressure is not None else None
    return theta, pressure


def identify(raw, log, texts):
    """Fit the keys of ``--param`` texts to the log; returns (result dict, identified raw
    scenario dict, the simulated measurements at the fit, warnings)."""
    base = scenario.validate(raw)
    parameters = parse_parameters(texts, base)
    replay = Replay(raw, log)
    delay_index = next((i for i, p in enumerate(parameters) if p.key == DELAY), None)
    theta_scale, pressure_scale = _weights(log)
    plant_parameters = [i for i, p in enumerate(parameters) if p.key != DELAY]

    def values_of(x):
        return {p.key: p.start + p.scale * x[i] for i, p in enumerate(parameters)}

    def delay_of(x):
        if delay_index is None:
            return base.sensor.delay
        p = parameters[delay_index]
        return p.start + p.scale * x[delay_index]

    def residuals_of(angle, pressure, delay):
        theta, p = replay.measured(angle, pressure, delay)
        parts = [(theta - log.theta) / theta_scale]
        if log.pressure is not None:
            parts.append((p - log.pressure) / pressure_scale)
        return np.concatenate(parts)

    cache = {}

    def simulate(points):
        keys = [tuple(sorted((k, v) for k, v in point.items() if k != DELAY)) for point in points]
        todo = [point for point, key in zip(points, keys, strict=True) if key not in cache]
        if todo:
            angles, pressures = replay.simulate(todo)
            for point, angle, pressure in zip(todo, angles, pressures, strict=True):
                key = tuple(sorted((k, v) for k, v in point.items() if k != DELAY))
                cache[key] = (angle, pressure)
        if len(cache) > 64:
            for key in list(cache)[: len(cache) - 64]:
                del cache[key]
        return [cache[key] for key in keys]

    x0 = np.zeros(len(parameters))
    if delay_index is not None:  # the delay first, by a grid over its bounds
        p = parameters[delay_index]
        ((angle, pressure),) = simulate([values_of(x0)])
        step = min(replay.timestep, float(np.min(np.diff(log.t)))) / 2
        grid = np.arange(p.low, p.high + step / 2, step)
        costs = [np.sum(residuals_of(angle, pressure, d) ** 2) for d in grid]
        x0[delay_index] = (grid[int(np.argmin(costs))] - p.start) / p.scale
    lower = np.array([(p.low - p.start) / p.scale for p in parameters])
    upper = np.array([(p.high - p.start) / p.scale for p in parameters])
    x0 = np.clip(x0, lower, upper)

    def fun(x):
        ((angle, pressure),) = simulate([values_of(x)])
        return residuals_of(angle, pressure, delay_of(x))

    def jac(x):
        steps = np.where(x + 1e-4 <= upper, 1e-4, -1e-4)
        points = [values_of(x)]
        for i in plant_parameters:
            moved = x.copy()
            moved[i] += steps[i]
            points.append(values_of(moved))
        runs = simulate(points)
        base_residual = residuals_of(*runs[0], delay_of(x))
        columns = np.zeros((base_residual.size, len(parameters)))
        for column, i in enumerate(plant_parameters, start=1):
            columns[:, i] = (residuals_of(*runs[column], delay_of(x)) - base_residual) / steps[i]
        if delay_index is not None:
            i = delay_index
            moved = x.copy()
            moved[i] += steps[i]
            columns[:, i] = (residuals_of(*runs[0], delay_of(moved)) - base_residual) / steps[i]
        return columns

    fit = scipy.optimize.least_squares(
        fun, x0, jac=jac, bounds=(lower, upper), x_scale="jac", max_nfev=60, xtol=1e-10,
        ftol=1e-12, gtol=1e-10,
    )  # fmt: skip
    x = fit.x
    values = values_of(x)
    ((angle, pressure),) = simulate([values])
    theta_fit, pressure_fit = replay.measured(angle, pressure, delay_of(x))
    jacobian = jac(x)
    n = log.t.size
    channels = [slice(0, n)] + ([slice(n, 2 * n)] if log.pressure is not None else [])
    residual = fun(x)
    information = np.zeros((len(parameters), len(parameters)))
    for channel in channels:
        variance = max(float(np.mean(residual[channel] ** 2)), 1e-300)
        information += jacobian[channel].T @ jacobian[channel] / variance
    eigenvalues, vectors = np.linalg.eigh(information)
    blind = eigenvalues < SINGULAR * max(eigenvalues.max(), 1e-300)
    unseen = set()
    for column in np.where(blind)[0]:
        unseen |= {i for i in range(len(parameters)) if abs(vectors[i, column]) > 0.1}
    seen = [i for i in range(len(parameters)) if i not in unseen]
    covariance = np.full((len(parameters), len(parameters)), np.inf)
    if seen:
        covariance[np.ix_(seen, seen)] = np.linalg.inv(information[np.ix_(seen, seen)])
    warnings, result, identified = [], {}, {}
    for i, p in enumerate(parameters):
        if i in unseen:
            warnings.append(
                f"{p.key}: the log cannot identify it (it trades off against "
                "another key or is not excited); the scenario's value is kept"
            )
            result[p.key] = {"value": None, "ci95": [None, None], "identifiable": False}
            continue
        value = values[p.key]
        half = Z95 * p.scale * math.sqrt(max(covariance[i, i], 0.0))
        if half > WIDE * max(abs(value), 1e-300):
            warnings.append(f"{p.key}: poorly identified, 95 % interval +-{half:.3g} around "
                            f"{value:.6g}")  # fmt: skip
        if not (p.low < value < p.high):
            warnings.append(f"{p.key}: the fit ended at a bound ({value:.6g}); widen "
                            f"--param {p.key}=LOW:HIGH")  # fmt: skip
        result[p.key] = {"value": value, "ci95": [value - half, value + half],
                         "identifiable": True}  # fmt: skip
        identified[p.key] = value
    rms = {"theta_measured": float(np.sqrt(np.mean((theta_fit - log.theta) ** 2)))}
    if log.pressure is not None:
        rms[PRESSURE] = float(np.sqrt(np.mean((pressure_fit - log.pressure) ** 2)))
    summary = {
        "parameters": result,
        "residual_rms": rms,
        "samples": int(n),
        "rollouts": int(fit.nfev + (fit.njev or 0) * (1 + len(plant_parameters))),
        "optimizer": {
            "status": fit.message,
            "evaluations": int(fit.nfev),
            "jacobians": int(fit.njev or 0),
        },
    }
    new_raw = scenario.apply_assignments(raw, [f"{k}={float(v)!r}" for k, v in identified.items()])
    return summary, new_raw, (theta_fit, pressure_fit), warnings


def write(out, the_raw, summary, log, fitted, source):
    """identification.json, identified.toml and identification.png, all or none."""
    from exo.tools import plots

    out = pathlib.Path(out)
    identified = scenario.validate(the_raw)
    note = f"identified from {source}"
    identified.description = (
        f"{identified.description} ({note})" if identified.description else note
    )
    with files.together():
        files.write_json(out / "identification.json", summary)
        files.write_text(out / "identified.toml", scenario.to_toml(identified, comments=True))
        plots.plot_identification(log, fitted, out / "identification.png", source)
