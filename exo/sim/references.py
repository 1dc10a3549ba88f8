"""The reference of a scenario's servos, and the wearer's joints that go with it.

A reference is either a test signal (:mod:`exo.core.signals`: step, sine, chirp,
constant) for the servo's joint alone, or a periodic task of the whole leg
(:mod:`exo.physics.gait`: the normative gait, sit-to-stand), which also gives the joints
the wearer follows and the wearer's own hip moment. Each kind has its settings class with
only the keys it reads; a scenario's ``reference`` is their union tagged by ``kind``
(:data:`ReferenceSettings`).
"""

import functools
import operator
from typing import Annotated, Literal, NamedTuple

import numpy as np
from pydantic import Discriminator, Field, Tag, create_model

from exo.core.kernel import kernel
from exo.core.load import ANKLE, HIP, KNEE
from exo.core.settings import Settings
from exo.core.signals import CONSTANT, SIGNAL_KINDS, Signal, SignalSettings, evaluate, signal
from exo.physics import gait
from exo.physics.gait import GaitReference, leg_references

PERIODIC_KINDS = {"gait": gait.GAIT, "sit-to-stand": gait.SIT_TO_STAND}
REFERENCE_KINDS = (*SIGNAL_KINDS, *PERIODIC_KINDS)
NORMATIVE_STRIDE_TIME = 1.175  # s: 1/cadence, the normative data's 0.851 strides/s
NORMATIVE_PELVIC_TILT = 10.0  # deg: the data's anterior tilt, removed on the stand
IDLE_SIGNAL = Signal(CONSTANT, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)  # a periodic reference's

_SIGNAL_FIELDS = {
    "step": ("amplitude", "start", "bandwidth", "offset"),
    "sine": ("amplitude", "frequency", "start", "offset"),
    "chirp": ("amplitude", "frequency", "frequency_end", "sweep_time", "start", "offset"),
    "constant": ("offset",),
}
_SIGNAL_DESCRIPTIONS = {"amplitude": "amplitude, rad", "offset": "constant added, rad"}


def _signal_settings(kind):
    """The settings class of the hip reference that is the test signal ``kind``."""
    fields = {}
    for name in _SIGNAL_FIELDS[kind]:
        info = SignalSettings.model_fields[name]
        description = _SIGNAL_DESCRIPTIONS.get(name, info.description)
        fields[name] = (
            Annotated[info.annotation, *info.metadata] if info.metadata else info.annotation,
            Field(info.default, description=description),
        )
    return create_model(
        f"{kind.capitalize()}Settings",
        __base__=Settings,
        __doc__=f"The hip reference as a {kind} (:mod:`exo.core.signals`).",
        kind=(Literal[kind], Field(kind, description="the reference's kind")),
        **fields,
    )


StepSettings, SineSettings, ChirpSettings, ConstantSettings = (
    _signal_settings(kind) for kind in SIGNAL_KINDS
)


class GaitSettings(Settings):
    """The hip reference as the normative gait (the knee and ankle follow it)."""

    kind: Literal["gait"] = Field("gait", description="the reference's kind")
    stride_time: float = Field(
        NORMATIVE_STRIDE_TIME, gt=0.3, le=20,
        description="stride time, s; default the data's cadence",
    )  # fmt: skip
    amplitude_scale: float = Field(
        1.0, ge=0, le=2, description="scale of the gait's joint excursions about their means"
    )
    pelvic_tilt: float = Field(
        NORMATIVE_PELVIC_TILT, ge=-30, le=30,
        description="pelvic tilt removed from the gait's hip angle, deg",
    )  # fmt: skip
    ramp_time: float | None = Field(
        None, gt=0, description="ramp-in from rest into the gait, s; default one stride"
    )


class SitToStandSettings(Settings):
    """The hip reference as a sit-to-stand-like flexion of hip, knee and ankle and back."""

    kind: Literal["sit-to-stand"] = Field("sit-to-stand", description="the reference's kind")
    stride_time: float = Field(NORMATIVE_STRIDE_TIME, gt=0.3, le=20, description="cycle time, s")
    sit_angles: list[float] = Field(
        [80.0, 90.0, 10.0],
        min_length=3,
        max_length=3,
        description="hip, knee, ankle angles when seated, deg",
    )


REFERENCE_SETTINGS = {
    settings.model_fields["kind"].default: settings
    for settings in (StepSettings, SineSettings, ChirpSettings, ConstantSettings, GaitSettings,
                     SitToStandSettings)
}  # fmt: skip
DEFAULT_KIND = "step"
IDLE_GAIT = GaitSettings(ramp_time=NORMATIVE_STRIDE_TIME)  # a signal's: never evaluated
STANDING = (0.0, 0.0, 0.0)  # deg: the sit angles of a gait's or a signal's GaitReference


def _kind_of(value):
    """The ``kind`` of a reference section (a dict or settings); a section without one is a
    step."""
    if isinstance(value, dict):
        return value.get("kind", DEFAULT_KIND)
    return getattr(value, "kind", None)


ReferenceSettings = Annotated[
    functools.reduce(
        operator.or_,
        (Annotated[settings, Tag(kind)] for kind, settings in REFERENCE_SETTINGS.items()),
    ),
    Discriminator(_kind_of),
]
"""The hip reference: a tagged union on ``kind``; each kind has only its own keys."""


class Reference(NamedTuple):
    """A servo reference: ``gait``'s when ``periodic``, else ``signal``'s; each leg's gait
    runs its ``lags`` behind (both legs of a walker half a stride apart)."""

    periodic: bool
    signal: Signal  # rad
    gait: GaitReference  # hip, knee, ankle (rad) and the wearer's hip moment (N m/kg)
    lags: object  # float64[L]: s, each leg's
    starts: object  # float64[H, 4]: each leg's series at t = 0, unscaled, for the ramp-in


def gait_reference(settings):
    """The GaitReference of resolved reference settings: a gait's or a sit-to-stand's; a
    signal's is an idle gait, there for its type only (a sit-to-stand's series are too)."""
    periodic = settings.kind in PERIODIC_KINDS
    walking = settings if settings.kind == "gait" else IDLE_GAIT
    sit_angles = settings.sit_angles if settings.kind == "sit-to-stand" else STANDING
    coefficients = gait.coefficients(walking.pelvic_tilt)
    return GaitReference(
        kind=PERIODIC_KINDS[settings.kind] if periodic else gait.GAIT,
        coefficients=coefficients,
        stride_time=(settings if periodic else walking).stride_time,
        ramp_time=walking.ramp_time,
        amplitude_scale=walking.amplitude_scale,
        sit_angles=np.radians(np.array(sit_angles, dtype=float)),
        starts=gait.series_starts(coefficients),
    )


def reference(settings, lags=(0.0,), coefficients=None):
    """The Reference of resolved reference settings for legs ``lags`` s behind (one per
    servo); ``coefficients`` replace the normative gait's series (a domain's own gait)."""
    lags = np.array(lags, dtype=float)
    periodic = gait_reference(settings)
    if settings.kind in PERIODIC_KINDS:
        if coefficients is not None:
            periodic = periodic._replace(
                coefficients=coefficients, starts=gait.series_starts(coefficients)
            )
        starts = np.array(
            [gait.series_at(periodic.coefficients, settings.stride_time, -lag) for lag in lags]
        )
        return Reference(True, IDLE_SIGNAL, periodic, lags, starts)
    test_signal = signal(SignalSettings.model_validate(settings.model_dump()))
    return Reference(False, test_signal, periodic, lags, np.zeros((lags.size, 4)))


@kernel
def leg_reference(reference, leg, joint, t):
    """The (q, q', q'', q''') of the hip, the knee and the ankle (rad) of ``leg`` at t (s),
    whose servo drives ``joint`` (exo.core.load.HIP, KNEE or ANKLE): a signal drives that
    joint alone and leaves the others at rest."""
    if not reference.periodic:
        driven = evaluate(reference.signal, t)
        rest = (0.0, 0.0, 0.0, 0.0)
        return (
            driven if joint == HIP else rest, driven if joint == KNEE else rest,
            driven if joint == ANKLE else rest,
        )  # fmt: skip
    return leg_references(reference.gait, t, reference.lags[leg], reference.starts[leg])


def initial_pose(reference, leg, joint):
    """(hip, knee, ankle) of ``leg`` at t = 0, rad: the periodic task's first pose, or
    standing (a signal, a step at t = 0 included, starts from rest at zero)."""
    if not reference.periodic:
        return 0.0, 0.0, 0.0
    hip, knee, ankle = leg_reference(reference, leg, joint, 0.0)
    return hip[0], knee[0], ankle[0]
