"""Identify a rig's hydraulics and delay from its log (``exo identify``).

The log is the trace's own format (a run folder's trace.csv is one): a CSV with a header
row, ``#`` lines as comments, columns ``t`` (s), ``valve_current`` (V, held until the next
sample), ``theta_measured`` (rad) and, when logged, ``pressure_measured`` (Pa) and a
two-chamber rig's two transducers ``pressure_measured_1`` and ``_2`` (Pa). The
logged current is replayed open loop, from rest, through the scenario's plant (its MuJoCo
model, the hydraulic actuator's native callback, batched threaded rollouts with
``mujoco.rollout``; on the leg the wearer's knee and ankle follow the scenario's reference
as in the closed loop, and the run starts at rest where ``exo run`` starts), and the named
keys are fitted to every logged measurement by
``scipy.optimize.least_squares``: every plant key through the scenario itself (so any
``plant.hydraulics.*`` key, ``plant.inertia`` or ``plant.leg_mass_scale`` recompiles the
plant as ``exo run`` does), the delay by shifting the simulated measurements on the
physics step's grid with linear interpolation, so that it need not be a multiple of the
log's sample time. The delay is first found by a grid search (the residual of a fast
chirp is periodic in the delay), then fitted with the rest.

The 95 % intervals come from the Jacobian at the fit, each signal weighted by its own
residual variance: cov = (sum_c J_c^T J_c / s_c^2)^-1. A direction the log does not
excite (a singular value below SINGULAR of the largest) makes its keys unidentifiable:
no interval, a warning, and the scenario's own value kept in identified.toml, which also
sets the controller's beliefs to what was identified (and, from a log of both chambers, its
servo model to the two-chamber one), so that the controller knows the rig it drives.

Before the replay the log is checked against the scenario (``check_log``): a time in
milliseconds is converted and one starting later than 0 shifted, each with a notice; an
angle in degrees is refused; a log that does not start at rest is warned about (it is
replayed from rest). The rollouts run in chunks, so Ctrl-C stops them promptly.

In order: the log (``read_log``, ``check_log``), the keys (``parse_parameters``), the
replay (``Replay``), the fit (``Problem``, ``check_scale``, ``fit``), the uncertainty
(``covariance``, ``intervals``), and the report (``identify``'s summary, ``write``).
"""

import csv
import math
import pathlib
from typing import NamedTuple

import mujoco
import mujoco.rollout
import numpy as np
import scipy.optimize

from exo.core import dotted
from exo.physics.actuator import hydraulic_callback
from exo.sim import loop, plant, scenario, simulation
from exo.sim.references import leg_reference
from exo.tools import files, params

REQUIRED = ("t", "valve_current", "theta_measured")
PRESSURE = "pressure_measured"
CHAMBERS = ("pressure_measured_1", "pressure_measured_2")  # Pa, a two-chamber rig's transducers
VELOCITY = "omega"  # the joint's velocity, rad/s, where the log has it (a trace's column)
DEGREES = 180.0 / math.pi
MILLISECONDS = (300.0, 3000.0)  # the log's sample spacing over the scenario's: t in ms
MAX_REPLAY_STEPS = 2e6  # physics steps a replay may span
SMOOTHING = 0.01  # s: the angle's derivative over this span, against the logged velocity
SCALE_SPAN = 5.0  # the logged angle's spread DEGREES times the replay's, within this factor
AT_REST = 0.05  # of the angle's spread: more motion at the start, or further from the rest
START = 0.005  # s: the start of a log, where the rig is at rest
CHUNK = 2000  # physics steps a rollout runs between checks for Ctrl-C
MIN_SAMPLES = 50
KEYS = ("plant.inertia", "plant.leg_mass_scale", "sensor.delay")
PREFIXES = ("plant.hydraulics.",)
DELAY = "sensor.delay"
SINGULAR = 1e-7  # of the largest singular value: below it, a direction the log does not see
WIDE = 0.5  # a 95 % half-width above this share of the value: poorly identified
Z95 = 1.959963984540054
CACHE = 64  # rollouts the replay keeps
OUTPUTS = ("identification.json", "identified.toml", "identification.png")


class LogError(scenario.ScenarioError):
    """A log that cannot be used, in one line."""


class Log(NamedTuple):
    """A rig's log, in SI units."""

    t: np.ndarray  # s, strictly increasing
    valve_current: np.ndarray  # V
    theta: np.ndarray  # rad, the late measured angle
    pressure: np.ndarray | None  # Pa, the late measured load pressure (None: not logged)
    velocity: np.ndarray | None = None  # rad/s, the joint's velocity where logged (units check)
    chambers: tuple | None = None  # Pa, the late chamber pressures (P1, P2) where logged

    def signals(self):
        """{column: logged values} of the measurements the fit compares."""
        found = {"theta_measured": self.theta}
        if self.pressure is not None:
            found[PRESSURE] = self.pressure
        if self.chambers is not None:
            found |= dict(zip(CHAMBERS, self.chambers, strict=True))
        return found


def read_log(path):
    """The Log in ``path``; raises LogError naming what is wrong (by the file's own line
    numbers, comments counted)."""
    path = pathlib.Path(path)
    try:
        with open(path, encoding="utf-8", newline="") as handle:
            numbered = [
                (number, row)
                for number, line in enumerate(handle, start=1)
                if not line.startswith("#")
                for row in csv.reader([line])
                if row
            ]
    except FileNotFoundError:
        raise LogError(f"--data '{path}' does not exist") from None
    except (OSError, UnicodeDecodeError) as error:
        raise LogError(f"--data '{path}' cannot be read ({error})") from None
    if not numbered:
        raise LogError(f"--data '{path}' is empty")
    header = [name.strip() for name in numbered[0][1]]
    missing = [name for name in REQUIRED if name not in header]
    if missing:
        raise LogError(f"--data '{path}' lacks the column(s) {', '.join(missing)} "
                       f"(needs {', '.join(REQUIRED)}, optionally {PRESSURE} and "
                       f"{' and '.join(CHAMBERS)})")  # fmt: skip
    chambers = [name for name in CHAMBERS if name in header]
    if len(chambers) == 1:
        raise LogError(f"--data '{path}' has {chambers[0]} without "
                       f"{next(n for n in CHAMBERS if n != chambers[0])}: log both chambers "
                       "or neither")  # fmt: skip
    wanted = [*REQUIRED, *(name for name in (PRESSURE, VELOCITY, *CHAMBERS) if name in header)]
    columns = {name: [] for name in wanted}
    for number, row in numbered[1:]:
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
        line = numbered[int(np.argmax(np.diff(t) <= 0)) + 2][0]
        raise LogError(f"--data '{path}': t does not increase at data line {line}")
    return Log(
        t=t,
        valve_current=np.array(columns["valve_current"]),
        theta=np.array(columns["theta_measured"]),
        pressure=np.array(columns[PRESSURE]) if PRESSURE in columns else None,
        velocity=np.array(columns[VELOCITY]) if VELOCITY in columns else None,
        chambers=tuple(np.array(columns[name]) for name in CHAMBERS) if chambers else None,
    )


def check_log(log, base, source):
    """(the log as identify replays it, notices of what it changed, warnings of what it
    assumed), checked against the resolved scenario ``base``: its time base (milliseconds, told by
    the sample spacing against the scenario's log rate, are converted to seconds; a log
    that starts later than t = 0 is shifted to start there; a span longer than
    MAX_REPLAY_STEPS physics steps is refused), its units (an angle beyond the joint's
    range, or a logged velocity DEGREES times the angle's derivative or 1/DEGREES of it, is
    refused as degrees) and its start (one not at rest is replayed from rest all the
    same, with a warning that says so)."""
    notices, warnings = [], []
    if log.chambers is not None and base.plant.hydraulics.servo_model != "two-chamber":
        raise LogError(f"--data '{source}' logs {' and '.join(CHAMBERS)}, but the scenario's "
                       f"plant has no chambers (plant.hydraulics.servo_model = "
                       f"{base.plant.hydraulics.servo_model}); set it to two-chamber")  # fmt: skip
    spacing = float(np.median(np.diff(log.t)))
    if MILLISECONDS[0] <= spacing * base.log_rate <= MILLISECONDS[1]:
        notices.append(
            f"'{source}': t looks like milliseconds (samples {spacing:g} apart, the scenario "
            f"logs every {1 / base.log_rate:g} s); converted to seconds"
        )
        log = log._replace(t=log.t / 1000.0)
        spacing /= 1000.0
    if abs(log.t[0]) > 2 * spacing:
        notices.append(f"'{source}': t starts at {log.t[0]:g} s; shifted to start at 0 (the "
                       "replay starts at t = 0)")  # fmt: skip
        log = log._replace(t=log.t - log.t[0])
    steps = log.t[-1] / base.timestep
    if steps > MAX_REPLAY_STEPS:
        raise LogError(f"--data '{source}' spans {log.t[-1]:g} s, {steps:.3g} physics steps at "
                       f"timestep = {base.timestep:g} s (at most {MAX_REPLAY_STEPS:.0e}); cut the "
                       "log or check that t is in seconds")  # fmt: skip
    model = plant.plant_model(base)
    cfg = simulation.loop_config(base, model)
    data = mujoco.MjData(model)
    angles, _ = simulation.initial_state(model, data, base, cfg)
    joint = cfg.layout.index[loop.SERVO_JOINT, 0]
    if model.jnt_limited[joint]:
        low, high = model.jnt_range[joint]
    else:
        low, high = -base.metrics.divergence_angle, base.metrics.divergence_angle
    margin = 0.05 * (high - low)
    if log.theta.min() < low - margin or log.theta.max() > high + margin:
        raise LogError(f"--data '{source}': theta_measured reaches {log.theta.min():g} .. "
                       f"{log.theta.max():g}, beyond the joint's range {low:g} .. {high:g} rad: "
                       "it looks like degrees; log it in rad")  # fmt: skip
    if log.velocity is not None:
        window = max(1, int(round(SMOOTHING / spacing)))
        slope = (log.theta[window:] - log.theta[:-window]) / (log.t[window:] - log.t[:-window])
        ratio = _rms(log.velocity) / max(_rms(slope), 1e-300)
        for factor, which in ((DEGREES, f"{VELOCITY} looks like degrees per second"),
                              (1 / DEGREES, "theta_measured looks like degrees")):  # fmt: skip
            if factor / 1.5 < ratio < factor * 1.5:
                raise LogError(f"--data '{source}': {VELOCITY} is {ratio:.3g} times the angle's "
                               f"derivative: {which}; log rad and rad/s")  # fmt: skip
    start = log.theta[: max(3, int(np.searchsorted(log.t, log.t[0] + START, side="right")))]
    spread = max(float(np.ptp(log.theta)), 1e-12)
    rest = float(angles[0])
    if np.ptp(start) > AT_REST * spread or abs(start[0] - rest) > AT_REST * spread:
        warnings.append(f"'{source}' does not start at rest (theta_measured {start[0]:g} .. "
                       f"{start[-1]:g} rad over its first {log.t[start.size - 1] - log.t[0]:g} s); "
                       f"identify assumed the rig at rest at {rest:g} rad at t = 0, as exo run "
                       "starts: the fit, the delay most, may be wrong")  # fmt: skip
    return log, notices, warnings


def _rms(values):
    return float(np.sqrt(np.mean(np.square(values))))


class Parameter(NamedTuple):
    """A key to identify, its bounds and its scale (for the optimiser and the intervals)."""

    key: str
    low: float
    high: float
    start: float
    scale: float


def scenario_value(tree, key):
    """The number at the identifiable ``key`` of ``tree``, a resolved scenario's dict."""
    if key not in KEYS and not key.startswith(PREFIXES):
        raise LogError(f"--param {key}: not identifiable; choose plant.hydraulics.*, "
                       f"{', '.join(KEYS)}")  # fmt: skip
    try:
        value = dotted.lookup(tree, key)
    except dotted.DottedKeyError:
        raise LogError(f"--param {key}: no such scenario key") from None
    if isinstance(value, bool) or not isinstance(value, float | int):
        raise LogError(f"--param {key}: not a number (it is {value!r})")
    return float(value)


def default_range(key, value):
    """A bare KEY's range: the delay 0 to 0.2 s, any other key a third to three times its
    scenario ``value``."""
    if key == DELAY:
        return params.Range(key, 0.0, 0.2)
    return params.Range(key, value / 3.0, value * 3.0)


def parse_parameters(texts, base):
    """The Parameters of ``--param`` texts (``KEY=LOW:HIGH`` or KEY, see ``default_range``)
    for the resolved scenario ``base``."""
    if not texts:
        raise LogError("exo identify needs at least one --param KEY[=LOW:HIGH]")
    tree = base.model_dump()
    found = []
    for key, low, high, log in params.parse_all(
        texts, lambda key: default_range(key, scenario_value(tree, key))
    ):
        value = scenario_value(tree, key)
        if log:
            raise LogError(f"--param {key}: exo identify fits on a linear scale; drop ':log'")
        # from the scenario's value, unless it is on a bound (a frictionless plant's 0) or
        # outside: then from the middle, where each key's finite differences see it
        start = value if low < value < high else 0.5 * (low + high)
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
        if cfg.layout.servos != 1:
            raise LogError(f"exo identify needs a one-hip domain; {base.domain} has "
                           f"{cfg.layout.servos}")  # fmt: skip
        self.steps = int(math.floor(log.t[-1] / self.timestep + 1e-9)) + 1
        self.grid = np.arange(self.steps) * self.timestep
        held = np.searchsorted(log.t, self.grid, side="right") - 1
        self.current = np.where(held >= 0, log.valve_current[np.maximum(held, 0)], 0.0)
        self.layout = cfg.layout
        self.act_start = mujoco.mj_stateSize(  # the activations' place in a rollout's state
            model,
            mujoco.mjtState.mjSTATE_TIME
            | mujoco.mjtState.mjSTATE_QPOS
            | mujoco.mjtState.mjSTATE_QVEL,
        )
        self.controls = self._wearer_controls(cfg.reference, model.nu)
        self.cache = {}  # the last CACHE rollouts, by their plant keys' values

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
                pose = leg_reference(reference, 0, layout.index[loop.SERVO_JOINT, 0], t)
                for joint in range(layout.wearer_joints):
                    target = loop.wearer_joint_target(pose, layout, joint)
                    controls[k, layout.index[loop.JOINT_CTRL, joint]] = target
        return controls

    def simulate(self, points):
        """{column: its signal on the physics grid} for each parameter point: the angle
        (rad) and the load pressure (Pa) as the loop reads them and, on a two-chamber plant,
        the chamber pressures P1 and P2 (Pa) from the actuator's states."""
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
        states, controls = np.array(states), np.array(controls)
        first_states = states
        parts, paths = [], []
        with hydraulic_callback(callback):  # sensor row k: the readings at k*dt
            for first in range(0, self.steps, CHUNK):  # Python sees Ctrl-C between chunks
                nstep = min(CHUNK, self.steps - first)
                ends, part = mujoco.rollout.rollout(
                    models, datas, states, controls[:, first : first + nstep], nstep=nstep
                )
                states = ends[:, -1]  # whole physics state: the chunks run as one rollout
                parts.append(part)
                paths.append(ends[:, :, self.act_start : self.act_start + model.na])
        sensordata = np.concatenate(parts, axis=1)
        index = self.layout.index
        angle = sensordata[:, :, index[loop.ANGLE_SENSOR, 0]]
        torque = sensordata[:, :, index[loop.TORQUE_SENSOR, 0]]  # as the loop measures it
        signals = {
            "theta_measured": angle,
            PRESSURE: torque / self.layout.value[loop.DISPLACEMENT, 0],
        }
        if self.layout.chambers:  # row k: the activations at k*dt, the step's start
            first = first_states[:, None, self.act_start : self.act_start + model.na]
            act = np.concatenate([first, *paths], axis=1)[:, : self.steps]
            chamber_2 = act[:, :, index[loop.CHAMBER_ACT, 0]]
            load = act[:, :, index[loop.PRESSURE_ACT, 0]]
            signals |= dict(
                zip(CHAMBERS, (load + self.layout.chamber_eta * chamber_2, chamber_2), strict=True)
            )
        return [{name: values[i] for name, values in signals.items()} for i in range(len(points))]

    def run(self, points):
        """``simulate``, each point's rollout kept for the next asks (the fit asks again for
        the points it has differentiated around)."""
        keys = [tuple(sorted((k, v) for k, v in point.items() if k != DELAY)) for point in points]
        todo = [point for point, key in zip(points, keys, strict=True) if key not in self.cache]
        if todo:
            for point, signals in zip(todo, self.simulate(todo), strict=True):
                key = tuple(sorted((k, v) for k, v in point.items() if k != DELAY))
                self.cache[key] = signals
        if len(self.cache) > CACHE:
            for key in list(self.cache)[: len(self.cache) - CACHE]:
                del self.cache[key]
        return [self.cache[key] for key in keys]

    def measured(self, signals, delay):
        """{column: the simulated late measurement at the log's times}: each signal
        ``delay`` s late, linearly interpolated on the physics grid, at rest before t = 0."""
        late = self.log.t - delay
        return {
            name: np.interp(late, self.grid, values, left=values[0])
            for name, values in signals.items()
        }


class Problem:
    """The least-squares problem in scaled coordinates: key i = start_i + scale_i * x_i,
    its residual each signal's misfit over its spread in the log (so unit-free)."""

    def __init__(self, parameters, replay, delay):
        self.parameters = parameters
        self.replay = replay
        self.log = replay.log
        self.scenario_delay = delay  # s, used where the delay is not fitted
        self.delay_index = next((i for i, p in enumerate(parameters) if p.key == DELAY), None)
        self.plant_indices = [i for i, p in enumerate(parameters) if p.key != DELAY]
        self.logged = self.log.signals()
        self.scales = {  # each signal's spread in the log: the residual's unit
            name: max(float(np.std(values)), 1e-9 if name == "theta_measured" else 1.0)
            for name, values in self.logged.items()
        }
        self.lower = np.array([(p.low - p.start) / p.scale for p in parameters])
        self.upper = np.array([(p.high - p.start) / p.scale for p in parameters])

    def values(self, x):
        """{key: value} at ``x``."""
        return {p.key: p.start + p.scale * x[i] for i, p in enumerate(self.parameters)}

    def delay(self, x):
        """The delay at ``x``, s."""
        if self.delay_index is None:
            return self.scenario_delay
        p = self.parameters[self.delay_index]
        return p.start + p.scale * x[self.delay_index]

    def channels(self):
        """The slices of the residual that are each logged signal's (the angle's first)."""
        n = self.log.t.size
        return [slice(i * n, (i + 1) * n) for i in range(len(self.logged))]

    def misfit(self, signals, delay):
        """The weighted residual of the simulated ``signals`` seen ``delay`` s late."""
        seen = self.replay.measured(signals, delay)
        return np.concatenate([
            (seen[name] - logged) / self.scales[name] for name, logged in self.logged.items()
        ])  # fmt: skip

    def residual(self, x):
        """The weighted residual at ``x``."""
        (signals,) = self.replay.run([self.values(x)])
        return self.misfit(signals, self.delay(x))

    def jacobian(self, x):
        """d residual / dx by forward differences of 1e-4 (backward at an upper bound): the
        plant keys' columns from one batch of rollouts, the delay's by shifting."""
        steps = np.where(x + 1e-4 <= self.upper, 1e-4, -1e-4)
        points = [self.values(x)]
        for i in self.plant_indices:
            moved = x.copy()
            moved[i] += steps[i]
            points.append(self.values(moved))
        runs = self.replay.run(points)
        base_residual = self.misfit(runs[0], self.delay(x))
        columns = np.zeros((base_residual.size, len(self.parameters)))
        for column, i in enumerate(self.plant_indices, start=1):
            columns[:, i] = (self.misfit(runs[column], self.delay(x)) - base_residual) / steps[i]
        if self.delay_index is not None:
            i = self.delay_index
            moved = x.copy()
            moved[i] += steps[i]
            columns[:, i] = (self.misfit(runs[0], self.delay(moved)) - base_residual) / steps[i]
        return columns

    def start(self):
        """The first x: every key at its start, the delay (when fitted) the best of a grid
        over its bounds at half the finer of the physics step and the log's sample time."""
        x0 = np.zeros(len(self.parameters))
        if self.delay_index is not None:
            p = self.parameters[self.delay_index]
            (signals,) = self.replay.run([self.values(x0)])
            step = min(self.replay.timestep, float(np.min(np.diff(self.log.t)))) / 2
            grid = np.arange(p.low, p.high + step / 2, step)
            costs = [np.sum(self.misfit(signals, d) ** 2) for d in grid]
            x0[self.delay_index] = (grid[int(np.argmin(costs))] - p.start) / p.scale
        return np.clip(x0, self.lower, self.upper)


def check_scale(problem):
    """Refuse a logged angle whose spread is about DEGREES times what the scenario's plant
    replays from the same current: it is in degrees (the plant's keys, within a few times
    their scenario's values, cannot make up that factor)."""
    (signals,) = problem.replay.run([problem.values(np.zeros(len(problem.parameters)))])
    angle = signals["theta_measured"]
    ratio = float(np.ptp(problem.log.theta)) / max(float(np.ptp(angle)), 1e-300)
    if DEGREES / SCALE_SPAN < ratio < DEGREES * SCALE_SPAN:
        raise LogError(
            f"theta_measured spans {ratio:.3g} times the angle the scenario's plant replays "
            "from the logged current: it looks like degrees; log the angle in rad"
        )


def fit(problem):
    """scipy.optimize.least_squares on ``problem`` from its start; the OptimizeResult."""
    return scipy.optimize.least_squares(
        problem.residual, problem.start(), jac=problem.jacobian,
        bounds=(problem.lower, problem.upper), x_scale="jac", max_nfev=60, xtol=1e-10,
        ftol=1e-12, gtol=1e-10,
    )  # fmt: skip


def covariance(jacobian, residual, channels):
    """(covariance of x, indices the log cannot identify): the information matrix
    sum_c J_c^T J_c / s_c^2 over the residual's channels, its directions below SINGULAR of
    the largest eigenvalue unseen (every key with a share above 0.1 in one), the rest
    inverted; an unseen key's row and column are infinite."""
    size = jacobian.shape[1]
    information = np.zeros((size, size))
    for channel in channels:
        variance = max(float(np.mean(residual[channel] ** 2)), 1e-300)
        information += jacobian[channel].T @ jacobian[channel] / variance
    eigenvalues, vectors = np.linalg.eigh(information)
    blind = eigenvalues < SINGULAR * max(eigenvalues.max(), 1e-300)
    unseen = set()
    for column in np.where(blind)[0]:
        unseen |= {i for i in range(size) if abs(vectors[i, column]) > 0.1}
    seen = [i for i in range(size) if i not in unseen]
    result = np.full((size, size), np.inf)
    if seen:
        result[np.ix_(seen, seen)] = np.linalg.inv(information[np.ix_(seen, seen)])
    return result, unseen


def intervals(parameters, values, covariance, unseen):
    """({key: value, 95 % interval, identifiable}, {key: identified value}, warnings): no
    value for an unseen key, a warning for one poorly identified (half-width above WIDE of
    the value) or ended at a bound."""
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
    return result, identified, warnings


def identify(raw, log, texts):
    """Fit the keys of ``--param`` texts to the log; returns (result dict, identified raw
    scenario dict, the simulated measurements at the fit, warnings)."""
    base = scenario.validate(raw)
    problem = Problem(parse_parameters(texts, base), Replay(raw, log), base.sensor.delay)
    check_scale(problem)
    solution = fit(problem)
    x = solution.x
    values = problem.values(x)
    (signals,) = problem.replay.run([values])
    fitted = problem.replay.measured(signals, problem.delay(x))
    spread, unseen = covariance(problem.jacobian(x), problem.residual(x), problem.channels())
    result, identified, warnings = intervals(problem.parameters, values, spread, unseen)
    summary = {
        "parameters": result,
        "residual_rms": residual_rms(log, fitted),
        "samples": int(log.t.size),
        "rollouts": int(solution.nfev + (solution.njev or 0) * (1 + len(problem.plant_indices))),
        "optimizer": {
            "status": solution.message,
            "evaluations": int(solution.nfev),
            "jacobians": int(solution.njev or 0),
        },
    }
    assignments = [f"{k}={float(v)!r}" for k, v in identified.items()]
    summary["beliefs"] = beliefs(identified, log)
    new_raw = scenario.apply_assignments(raw, [*assignments, *summary["beliefs"]])
    return summary, new_raw, fitted, warnings


def beliefs(identified, log):
    """The controller's beliefs in what was identified, as assignments: each identified
    plant key the controller models, and, from a log of both chambers, the two-chamber
    servo model (the controller then reads the two transducers)."""
    reads = scenario.SERVO_MODEL_READS
    found = []
    if log.chambers is not None:
        found.append("controller.nominal.hydraulics.servo_model=two-chamber")
        reads += scenario.TWO_CHAMBER_KEYS
    for key, value in identified.items():
        name = key.removeprefix("plant.")
        if name in ("inertia", "leg_mass_scale") or (
            key.startswith("plant.hydraulics.") and name.split(".", 1)[1] in reads
        ):
            found.append(f"controller.nominal.{name}={float(value)!r}")
    return found


def residual_rms(log, fitted):
    """{signal: RMS of logged minus simulated at the fit}, in the signal's units."""
    return {
        name: float(np.sqrt(np.mean((fitted[name] - logged) ** 2)))
        for name, logged in log.signals().items()
    }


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
