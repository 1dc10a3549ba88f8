"""Scenarios: what to simulate, as a TOML file validated against a typed schema.

A scenario names the model, the plant, the sensors, the reference and the controller. Keys
that are left out take the defaults below; ``resolve`` fills the ones that depend on
others (the controller's nominal model defaults to the plant, the observer's delays to
the sensor's). ``exo show SCENARIO`` prints the fully resolved scenario.

Errors are :class:`ScenarioError` with one line that names the key and the allowed range.
"""

import copy
import pathlib
import tomllib
from typing import Annotated, Literal

import tomli_w
from pydantic import BaseModel, ConfigDict, Field, ValidationError, create_model, model_validator

from controllers.observer import default_gain
from exo.hydraulics import HydraulicParameters

BUILTIN_DIR = pathlib.Path(__file__).resolve().parent / "scenarios"


class ScenarioError(ValueError):
    """A scenario that cannot be used; the message is one line naming the key."""


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)


class SignalSettings(_Section):
    """A test signal: a hip reference (rad) or an open-loop valve current (V)."""

    kind: Literal["step", "sine", "chirp", "constant"] = Field(
        "step", description="signal shape: step (pre-filtered), sine, chirp or constant"
    )
    amplitude: float = Field(0.5, description="amplitude, rad (reference) or V (valve current)")
    frequency: float = Field(1.0, ge=0, le=1000, description="sine frequency, chirp start, Hz")
    frequency_end: float = Field(5.0, ge=0, le=1000, description="chirp end frequency, Hz")
    sweep_time: float = Field(0.0, ge=0, description="chirp sweep duration, s; 0 = the run")
    start: float = Field(0.0, ge=0, description="time the signal starts, s")
    bandwidth: float = Field(
        60.0, ge=0, le=1e4, description="step pre-filter bandwidth, rad/s; 0 = a raw step"
    )
    offset: float = Field(0.0, description="constant added, rad or V")


class ReferenceSettings(SignalSettings):
    """The hip reference: a test signal, the normative gait or a sit-to-stand-like task."""

    kind: Literal["step", "sine", "chirp", "constant", "gait", "sit-to-stand"] = Field(
        "step", description="step (pre-filtered), sine, chirp, constant, gait or sit-to-stand"
    )
    stride_time: float = Field(
        1.1, gt=0.3, le=20, description="gait stride time (sit-to-stand: cycle time), s"
    )
    amplitude_scale: float = Field(
        1.0, ge=0, le=2, description="scale of the gait's joint excursions about their means"
    )
    pelvic_tilt: float = Field(
        10.0, ge=-30, le=30, description="pelvic tilt removed from the gait's hip angle, deg"
    )
    ramp_time: float | None = Field(
        None, gt=0, description="ramp-in from rest into the gait, s; default one stride"
    )
    sit_angles: list[float] = Field(
        [80.0, 90.0, 10.0],
        min_length=3,
        max_length=3,
        description="sit-to-stand hip, knee, ankle angles when seated, deg",
    )


class NoiseSettings(_Section):
    """Standard deviations of the Gaussian measurement noise (0 = none)."""

    angle: float = Field(0.0, ge=0, description="hip angle noise, rad")
    velocity: float = Field(0.0, ge=0, description="hip velocity noise, rad/s")
    pressure: float = Field(0.0, ge=0, description="load pressure noise, Pa")


class SensorSettings(_Section):
    """The measurements the controller sees arrive ``delay`` seconds late."""

    delay: float = Field(0.5, ge=0, le=10, description="transport delay of the measurements, s")
    interp: Literal["zoh", "linear", "cubic"] = Field(
        "linear", description="interpolation of the delay buffer"
    )
    noise: NoiseSettings = NoiseSettings()


class SmcSettings(_Section):
    """Sliding-mode gains; lambda1 = wc^2, lambda2 = 2*wc put a double pole at -wc."""

    lambda1: float = Field(1600.0, ge=0, description="surface position gain, 1/s^2")
    lambda2: float = Field(80.0, ge=0, description="surface velocity gain, 1/s")
    reaching_gain: float = Field(150.0, ge=0, description="linear reaching gain ks, 1/s")
    switching_gain: float = Field(200.0, ge=0, description="switching gain K, rad/s^3")
    boundary_layer: float = Field(2.0, ge=0, description="boundary layer Phi, rad/s^2")
    switching: Literal["saturation", "sign"] = Field(
        "saturation", description="switching function sat(S/Phi) or sgn(S)"
    )
    pressure_drop_floor: float = Field(
        1e-6,
        gt=0,
        le=1,
        description="least valve pressure drop the current is computed for, x supply pressure "
        "(u = u0/sqrt(max(floor, Ps - sgn(u0) P_L))); about 0.02 calms the valve at the limit",
    )


class ObserverSettings(_Section):
    """Delayed-output observer; gains and delays default from the sensor delay."""

    gain: list[float] = Field(
        [], max_length=3,
        description="[L1 1/s, L2 1/s^2, L3 Pa/(rad s)]; [] = [gain_delay_product/D, 0, 0]",
    )  # fmt: skip
    delays: list[Annotated[float, Field(ge=0, le=10)]] = Field(
        [], max_length=2,
        description="[D1, D2] the estimate is compared at, s; [] = delay_ratio x sensor delay",
    )  # fmt: skip
    gain_delay_product: float = Field(
        0.37, gt=0, lt=1.5708, description="L1*D when gain = [] (stable below pi/2; 1/e is best)"
    )
    delay_ratio: float = Field(
        1.0, ge=0, le=3, description="the delay the observer assumes, x the sensor delay"
    )


class PidSettings(_Section):
    """PID baseline on the delayed angle, with velocity feedforward."""

    kp: float = Field(5.0, ge=0, description="proportional gain, V/rad")
    ki: float = Field(0.0, ge=0, description="integral gain, V/(rad s)")
    kd: float = Field(0.0, ge=0, description="derivative gain, V s/rad")
    velocity_feedforward: float = Field(
        0.156, ge=0, description="reference velocity feedforward, V s/rad"
    )


class SubjectSettings(_Section):
    """The wearer whose leg the anthropometric tables scale."""

    height: float = Field(1.75, ge=1.2, le=2.2, description="stature, m")
    mass: float = Field(75.0, ge=30, le=160, description="body mass, kg")
    table: Literal["winter", "deleva"] = Field(
        "winter", description="anthropometric table: winter (Dempster) or deleva"
    )


class ExoSettings(_Section):
    """The exoskeleton's moving parts on the thigh."""

    link_mass: float = Field(1.5, ge=0, le=10, description="thigh link, kg")
    cuff_mass: float = Field(0.5, ge=0, le=5, description="thigh cuff, kg")
    rotor_inertia: float = Field(
        0.005, ge=0, le=0.5, description="actuator rotor on the hip axis, kg m^2"
    )


class WearerSettings(_Section):
    """What the wearer does: knee and ankle follow the gait; an optional own hip torque."""

    hip_torque_fraction: float = Field(
        0.0, ge=0, le=2, description="the wearer's hip torque as a fraction of the normative moment"
    )
    knee_stiffness: float = Field(1e4, gt=0, le=1e6, description="knee servo stiffness, N m/rad")
    ankle_stiffness: float = Field(2e3, gt=0, le=1e6, description="ankle servo stiffness, N m/rad")


def _believed(settings, what):
    """A section with the fields of ``settings``, each optional: unset means the plant's."""
    return create_model(
        f"Nominal{settings.__name__}",
        __base__=_Section,
        __doc__=f"What the controller believes of the {what}; unset keys equal the plant's.",
        **{
            name: (
                Annotated[float | None, *info.metadata],
                Field(None, description=info.description),
            )
            for name, info in settings.model_fields.items()
        },
    )


NominalHydraulics = _believed(HydraulicParameters, "hydraulics")
NominalExo = _believed(ExoSettings, "exoskeleton")


class NominalSettings(_Section):
    """The controller's nominal model; unset keys equal the plant's (mismatch studies)."""

    inertia: float | None = Field(None, gt=0, description="bench rotor inertia J, kg m^2")
    leg_mass_scale: float | None = Field(
        None, gt=0, le=3, description="the leg's segment masses the controller believes, x table"
    )
    exo: NominalExo = NominalExo()
    hydraulics: NominalHydraulics = NominalHydraulics()


class ControllerSettings(_Section):
    """Which controller computes the valve current, and its settings."""

    kind: Literal["observer-smc", "smc", "pid", "open-loop"] = Field(
        "observer-smc",
        description="observer-smc (SMC on the observer's states), smc (on the late "
        "measurements), pid, open-loop (a valve current signal)",
    )
    smc: SmcSettings = SmcSettings()
    observer: ObserverSettings = ObserverSettings()
    pid: PidSettings = PidSettings()
    current: SignalSettings = Field(
        SignalSettings(kind="sine", amplitude=0.5, frequency=2.0),
        description="open-loop valve current signal, V",
    )
    load_model: Literal["leg", "none"] = Field(
        "leg",
        description="leg: the nominal leg's inertia and gravity; none: the paper's fixed J",
    )
    nominal: NominalSettings = NominalSettings()


class PlantSettings(_Section):
    """The simulated plant."""

    inertia: float = Field(0.06, gt=0, description="bench rotor inertia J, kg m^2")
    leg_mass_scale: float = Field(
        1.0, gt=0, le=3, description="the real leg's segment masses, x the table's"
    )
    initial_angle: float | None = Field(
        None,
        ge=-3.15,
        le=3.15,
        description="hip angle at rest at t = 0, rad; default: the gait's first sample, or 0",
    )
    exo: ExoSettings = ExoSettings()
    hydraulics: HydraulicParameters = HydraulicParameters()


class MetricsSettings(_Section):
    """How the run is scored."""

    start: float | None = Field(
        None,
        ge=0,
        description="errors are scored from this time on, s; default 1 s, "
        "or the strides after the first",
    )
    divergence_angle: float = Field(
        6.3, gt=0, description="|theta| beyond this stops the run as diverged, rad"
    )


class Scenario(_Section):
    """A complete scenario; see the module docstring."""

    description: str = Field("", description="one line saying what the scenario shows")
    model: Literal["paper-bench", "hip-exo"] = Field(
        "paper-bench", description="paper-bench (fixed J, no gravity) or hip-exo (the leg)"
    )
    duration: float = Field(5.0, gt=0, le=3600, description="simulated time, s")
    timestep: float = Field(1e-4, gt=0, le=1e-3, description="physics and control step, s")
    log_rate: float = Field(1000.0, gt=0, le=1e5, description="trace rows per second, Hz")
    seed: int = Field(0, ge=0, description="seed of the measurement noise")
    backend: Literal["auto", "native", "python"] = Field(
        "auto", description="auto: native when numba works, else python"
    )
    subject: SubjectSettings = SubjectSettings()
    wearer: WearerSettings = WearerSettings()
    plant: PlantSettings = PlantSettings()
    sensor: SensorSettings = SensorSettings()
    reference: ReferenceSettings = ReferenceSettings()
    controller: ControllerSettings = ControllerSettings()
    metrics: MetricsSettings = MetricsSettings()

    @model_validator(mode="after")
    def _resolve(self):
        """Fill the settings that default from others, so the scenario is explicit."""
        nominal = self.controller.nominal
        if nominal.inertia is None:
            nominal.inertia = self.plant.inertia
        if nominal.leg_mass_scale is None:
            nominal.leg_mass_scale = self.plant.leg_mass_scale
        for section, plant in (
            (nominal.hydraulics, self.plant.hydraulics),
            (nominal.exo, self.plant.exo),
        ):
            for name, value in plant.model_dump().items():
                if getattr(section, name) is None:
                    setattr(section, name, value)
        reference = self.reference
        if reference.ramp_time is None:
            reference.ramp_time = reference.stride_time
        if self.metrics.start is None:  # the strides after the first, or after 1 s
            if reference.kind == "gait":
                self.metrics.start = max(reference.ramp_time, reference.stride_time)
            elif reference.kind == "sit-to-stand":
                self.metrics.start = reference.stride_time
            else:
                self.metrics.start = 1.0
        observer = self.controller.observer
        if not observer.delays:
            observer.delays = [observer.delay_ratio * self.sensor.delay] * 2
        elif len(observer.delays) == 1:
            observer.delays = observer.delays * 2
        if not observer.gain:
            delay = 0.5 * sum(observer.delays)
            observer.gain = [default_gain(delay, observer.gain_delay_product), 0.0, 0.0]
        elif len(observer.gain) != 3:
            raise ValueError("controller.observer.gain needs 3 values [L1, L2, L3]")
        for signal in (self.reference, self.controller.current):
            if signal.sweep_time == 0:
                signal.sweep_time = self.duration
        return self

    def nominal_hydraulics(self):
        """The hydraulics the controller believes in."""
        return HydraulicParameters(**self.controller.nominal.hydraulics.model_dump())


def _format_error(error):
    """One line naming the key, the problem and the field's unit or range."""
    first = error.errors()[0]
    key = ".".join(str(part) for part in first["loc"])
    if not key:
        return first["msg"].removeprefix("Value error, ")
    if first["type"] == "extra_forbidden":
        return f"unknown scenario key '{key}'"
    got = repr(first["input"])
    got = got if len(got) <= 60 else got[:57] + "..."
    return f"scenario key '{key}': {first['msg']} (got {got}){_describe(key)}"


def _describe(key):
    """'; <description>' of a scenario key, or ''."""
    section = Scenario
    info = None
    for part in key.split("."):
        fields = getattr(section, "model_fields", {})
        if part not in fields:
            return ""
        info = fields[part]
        section = info.annotation
    return f"; {info.description}" if info is not None and info.description else ""


def validate(raw):
    """A Scenario from a nested dict, resolved; raises ScenarioError."""
    try:
        scenario = Scenario.model_validate(raw)
    except ValidationError as error:
        raise ScenarioError(_format_error(error)) from None
    return scenario


def builtin_names():
    """Names of the built-in scenarios."""
    return sorted(path.stem for path in BUILTIN_DIR.glob("*.toml"))


def load_raw(name_or_path):
    """The raw dict of a built-in scenario name or a TOML file path."""
    path = pathlib.Path(name_or_path)
    if not path.suffix:
        path = BUILTIN_DIR / f"{name_or_path}.toml"
        if not path.is_file():
            known = ", ".join(builtin_names())
            raise ScenarioError(
                f"unknown scenario '{name_or_path}' (built-in: {known}; or a .toml file)"
            )
    try:
        return tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ScenarioError(f"scenario file '{path}' does not exist") from None
    except tomllib.TOMLDecodeError as error:
        raise ScenarioError(f"scenario file '{path}' is not valid TOML: {error}") from None


def parse_assignment(assignment):
    """('a.b.c', value) from 'a.b.c=VALUE' with VALUE in TOML syntax (bare words are strings)."""
    key, sep, text = assignment.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ScenarioError(f"--set expects KEY=VALUE, got '{assignment}'")
    try:
        value = tomllib.loads(f"value = {text.strip()}")["value"]
    except tomllib.TOMLDecodeError:
        value = text.strip()
    return key, value


def apply_assignments(raw, assignments):
    """A copy of ``raw`` with each 'KEY=VALUE' set."""
    raw = copy.deepcopy(raw)
    for assignment in assignments:
        key, value = parse_assignment(assignment)
        node = raw
        parts = key.split(".")
        for depth, part in enumerate(parts[:-1]):
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                raise ScenarioError(
                    f"scenario key '{'.'.join(parts[: depth + 1])}' is not a section"
                )
            node = child
        node[parts[-1]] = value
    return raw


def load(name_or_path, assignments=()):
    """The resolved Scenario of a built-in name or file, with --set assignments applied."""
    return validate(apply_assignments(load_raw(name_or_path), assignments))


def to_toml(scenario):
    """The fully resolved scenario as TOML text."""
    return tomli_w.dumps(scenario.model_dump(mode="json", exclude_none=True))
