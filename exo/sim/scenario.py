"""Scenarios: what to simulate, as a TOML file validated against a typed schema.

A scenario names the domain (``model``), the plant, the sensors, the reference and the
controller. Keys that are left out take the defaults below; keys that default from others
(the controller's nominal model from the plant, the observer's delays and gain from the
sensor's delay, the scoring start from the reference) are *derived* when the scenario is
loaded. A saved scenario (``to_toml``) leaves the derived keys out, so that loading it with
an override derives them again from the overridden keys; ``exo show SCENARIO`` prints the
scenario with its derived values as comments.

Errors are :class:`ScenarioError` with one line that names the key and the allowed range.
"""

import copy
import importlib.resources
import json
import math
import pathlib
import tomllib
from typing import Annotated, Literal

import tomli_w
from pydantic import (
    Field,
    PrivateAttr,
    ValidationError,
    create_model,
    model_validator,
)  # fmt: skip

from exo.controllers import registry
from exo.core.settings import Settings
from exo.physics.hydraulics import HydraulicParameters
from exo.sim.domains import DOMAINS
from exo.sim.references import PERIODIC_KINDS, ReferenceSettings

BUILTIN_DIR = importlib.resources.files("exo") / "scenarios"
MAX_TRACE_ROWS = 1e7  # about 1.3 GB of a single hip's trace in memory


class ScenarioError(ValueError):
    """A scenario that cannot be used; the message is one line naming the key."""


_Section = Settings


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
    body_weight_support: float = Field(
        0.3, ge=0, le=1,
        description="treadmill: the harness's upward pull, x the wearer's body weight",
    )  # fmt: skip


class TreadmillSettings(_Section):
    """The treadmill domain's belt and harness."""

    speed: float | None = Field(
        None, ge=0, le=5,
        description="belt speed, m/s; default: matched to the stance foot's (no sliding)",
    )  # fmt: skip
    harness_stiffness: float = Field(
        0.0, ge=0, le=1e5, description="harness cable stiffness, N/m; 0 = an ideal unloading"
    )
    harness_damping: float = Field(0.0, ge=0, le=1e4, description="harness cable damping, N s/m")


def _believed(settings, what):
    """A section with the fields of ``settings``, each optional: unset means the plant's."""
    return create_model(
        f"Nominal{settings.__name__}",
        __base__=_Section,
        __doc__=f"What the controller believes of the {what}; unset keys equal the plant's.",
        **{
            name: (
                Annotated[info.annotation | None, *info.metadata]
                if info.metadata
                else info.annotation | None,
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


ControllerSettings = create_model(
    "ControllerSettings",
    __base__=_Section,
    __doc__="Which controller computes the valve current, and its settings.",
    kind=(
        Literal[tuple(registry.CONTROLLERS)],
        Field(
            "observer-smc",
            description="; ".join(
                f"{name}: {controller.description}"
                for name, controller in registry.CONTROLLERS.items()
            ),
        ),
    ),
    period=(
        float | None,
        Field(
            None,
            gt=0,
            le=0.01,
            description="control period, s: a whole number of timesteps; default the timestep",
        ),  # fmt: skip
    ),
    load_model=(
        Literal["leg", "none"],
        Field(
            "leg",
            description="leg: the nominal leg's inertia and gravity; none: the paper's fixed J",
        ),
    ),
    nominal=(NominalSettings, NominalSettings()),
    **{
        name: (type(default), Field(default, description=type(default).__doc__))
        for name, default in registry.sections().items()
    },
)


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
    model: Literal[tuple(DOMAINS)] = Field(
        "paper-bench",
        description="; ".join(f"{name}: {domain.DESCRIPTION}" for name, domain in DOMAINS.items()),
    )
    duration: float = Field(5.0, gt=0, le=3600, description="simulated time, s")
    # at 1e-6 s a 10 s delay needs 1e7 history samples, within MuJoCo's 2^24
    timestep: float = Field(1e-4, ge=1e-6, le=1e-3, description="physics step, s")
    log_rate: float = Field(1000.0, gt=0, le=1e5, description="trace rows per second, Hz")
    seed: int = Field(0, ge=0, description="seed of the measurement noise")
    backend: Literal["auto", "native", "python"] = Field(
        "auto", description="auto: native when numba works, else python"
    )
    subject: SubjectSettings = SubjectSettings()
    wearer: WearerSettings = WearerSettings()
    plant: PlantSettings = PlantSettings()
    sensor: SensorSettings = SensorSettings()
    treadmill: TreadmillSettings = TreadmillSettings()
    reference: ReferenceSettings = ReferenceSettings()
    controller: ControllerSettings = ControllerSettings()
    metrics: MetricsSettings = MetricsSettings()
    _derived: dict = PrivateAttr(default_factory=dict)
    _warnings: list = PrivateAttr(default_factory=list)

    @model_validator(mode="after")
    def _resolve(self):
        """Derive the keys that default from others; :attr:`derived` lists them."""
        derived = self._derived

        def fill(section, path, name, value):
            setattr(section, name, value)
            derived[f"{path}.{name}"] = value

        if self.controller.period is None:
            fill(self.controller, "controller", "period", self.timestep)
        steps = self.controller.period / self.timestep
        if abs(steps - round(steps)) > 1e-6 * steps or round(steps) < 1:
            raise ValueError(
                f"controller.period = {self.controller.period} s must be a whole number of "
                f"timesteps ({self.timestep} s)"
            )
        nominal = self.controller.nominal
        for name in ("inertia", "leg_mass_scale"):
            if getattr(nominal, name) is None:
                fill(nominal, "controller.nominal", name, getattr(self.plant, name))
        for part in ("hydraulics", "exo"):
            believed, plant = getattr(nominal, part), getattr(self.plant, part)
            for name, value in plant.model_dump().items():
                if getattr(believed, name) is None:
                    fill(believed, f"controller.nominal.{part}", name, value)
        _believable(nominal.hydraulics, self.plant.hydraulics)
        reference = self.reference
        if reference.ramp_time is None:
            fill(reference, "reference", "ramp_time", reference.stride_time)
        if self.metrics.start is None:  # the strides after the first, or after 1 s
            if reference.kind == "gait":
                start = max(reference.ramp_time, reference.stride_time)
            elif reference.kind == "sit-to-stand":
                start = reference.stride_time
            else:
                start = 1.0
            fill(self.metrics, "metrics", "start", start)
        for name in registry.sections():
            section = getattr(self.controller, name)
            if hasattr(section, "derive"):
                for key in section.derive(self.sensor.delay, self._warnings.append):
                    derived[f"controller.{name}.{key}"] = getattr(section, key)
        learning = self.controller.learning
        if learning.start is None:
            periodic = reference.kind in PERIODIC_KINDS
            fill(learning, "controller.learning", "start", reference.ramp_time if periodic else 0.0)
        if self.controller.learning.kind != "none":
            if self.controller.kind != "observer-smc":
                self._warnings.append(
                    f"controller.learning.kind = {self.controller.learning.kind}: only "
                    f"observer-smc learns; {self.controller.kind} runs without learning"
                )
            elif reference.kind not in PERIODIC_KINDS:
                self._warnings.append(
                    f"controller.learning.kind = {self.controller.learning.kind}: the "
                    f"reference ({reference.kind}) is not periodic; learning falls back to none"
                )
        for path, signal in (
            ("reference", reference),
            ("controller.current", self.controller.current),
        ):
            if signal.sweep_time == 0:
                fill(signal, path, "sweep_time", self.duration)
        return self

    @property
    def derived(self):
        """{dotted key: value} of the keys derived from others when loading."""
        return dict(self._derived)

    @property
    def warnings(self):
        """Lines about settings that run but probably not as meant."""
        return list(self._warnings)

    @model_validator(mode="after")
    def _feasible(self):
        """Refuse what the run could not do as asked (after the derived keys)."""
        step_rate = 1.0 / self.timestep
        if self.log_rate > step_rate * (1 + 1e-9):
            raise ValueError(
                f"log_rate = {self.log_rate:g} Hz is above the step rate 1/timestep = "
                f"{step_rate:g} Hz"
            )
        every = step_rate / self.log_rate
        if abs(every - round(every)) > 1e-6 * every:
            low, high = step_rate / math.ceil(every), step_rate / math.floor(every)
            raise ValueError(
                f"log_rate = {self.log_rate:g} Hz must divide the step rate {step_rate:g} Hz "
                f"(e.g. {low:g} or {high:g} Hz)"
            )
        rows = self.duration * self.log_rate
        if rows > MAX_TRACE_ROWS:
            raise ValueError(
                f"duration x log_rate = {rows:.3g} trace rows, more than {MAX_TRACE_ROWS:.0e}: "
                "lower log_rate or duration"
            )
        return self

    def nominal_hydraulics(self):
        """The hydraulics the controller believes in."""
        return HydraulicParameters(**self.controller.nominal.hydraulics.model_dump())


def _believable(believed, plant):
    """Refuse a belief in a servo part the plant lacks: chamber pressures (the controller
    would read transducers that are not there) or seal friction."""
    if believed.model == "two-chamber" and plant.model != "two-chamber":
        raise ValueError(
            "controller.nominal.hydraulics.model = 'two-chamber' needs plant.hydraulics.model "
            "= 'two-chamber': a load-pressure plant has no chamber pressures to measure"
        )
    if believed.coulomb_friction > 0 and plant.coulomb_friction == 0:
        raise ValueError(
            f"controller.nominal.hydraulics.coulomb_friction = {believed.coulomb_friction:g} N "
            "needs a plant with seal friction (plant.hydraulics.coulomb_friction > 0)"
        )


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
    if path.is_dir():
        raise ScenarioError(f"scenario '{path}' is a folder, not a .toml file")
    if not path.suffix:
        path = BUILTIN_DIR / f"{name_or_path}.toml"
        if not path.is_file():
            known = ", ".join(builtin_names())
            raise ScenarioError(
                f"unknown scenario '{name_or_path}' (built-in: {known}; or a .toml file)"
            )
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ScenarioError(f"scenario file '{path}' does not exist") from None
    except UnicodeDecodeError:
        raise ScenarioError(f"scenario file '{path}' is not UTF-8 text") from None
    except OSError as error:
        raise ScenarioError(f"scenario file '{path}' cannot be read ({error.strerror})") from None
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


def _without(tree, dotted):
    """``tree`` with the dotted key removed, and sections left empty by it."""
    head, _, rest = dotted.partition(".")
    if head not in tree:
        return
    if rest:
        _without(tree[head], rest)
        if not tree[head]:
            del tree[head]
    else:
        del tree[head]


def to_toml(scenario, comments=False):
    """The scenario as TOML text: every key explicit but the derived ones, which loading
    derives again; with ``comments``, their values follow as comment lines."""
    tree = scenario.model_dump(mode="json", exclude_none=True)
    for key in scenario.derived:
        _without(tree, key)
    text = tomli_w.dumps(tree)
    if comments and scenario.derived:
        text += "\n# Derived from the keys above when the scenario is loaded:\n"
        text += "".join(f"#   {line}\n" for line in _derived_lines(scenario))
    return text


def _derived_lines(scenario):
    """'key = value' of each derived key; a believed section copied whole from the plant's
    is one line."""
    derived = scenario.derived
    lines, copied = [], set()
    for part in ("hydraulics", "exo"):
        names = type(getattr(scenario.plant, part)).model_fields
        keys = [f"controller.nominal.{part}.{name}" for name in names]
        if all(key in derived for key in keys):
            lines.append(f"controller.nominal.{part}.* = plant.{part}.*")
            copied.update(keys)
    lines += [f"{key} = {json.dumps(value)}" for key, value in derived.items() if key not in copied]
    return lines
