"""Compiled models of a scenario's plant and of what its controller believes, cached.

A compiled plant depends on every setting but the controller's, the reference's, the
scoring's and the run's own (duration, log rate, seed, backend, description), less the
sections a domain's plant reads (its ``plant_reads``: the treadmill's belt is matched to the
gait): the cache key is the domain and all the others, so a new plant section can never
reuse a stale model. The controller's nominal load is keyed the same way, with the
controller's beliefs added. Each function takes the scenario's domain, or ``the_domain``
(a :class:`exo.sim.domains.base.Domain` not listed in DOMAINS).
"""

import functools
import json

from exo.controllers.base import Nominal
from exo.sim.domains import DOMAINS
from exo.sim.references import PERIODIC_KINDS
from exo.sim.scenario import Scenario

CONTROL_SIDE = {"description", "duration", "log_rate", "seed", "backend", "reference",
                "controller", "metrics"}  # fmt: skip


def domain(scenario):
    """The Domain of a scenario."""
    return DOMAINS[scenario.domain]


def _physics(scenario, the_domain):
    return scenario.model_dump(mode="json", exclude=CONTROL_SIDE - set(the_domain.plant_reads))


@functools.lru_cache(maxsize=32)
def _compiled_plant(the_domain, key):
    return the_domain.spec(Scenario.model_validate_json(key)).compile()


def plant_model(scenario, the_domain=None):
    """The compiled MjModel of the scenario's plant, its sensors delayed.

    Compiled models are cached and shared (MuJoCo only reads them while stepping): a batch
    of rollouts on one plant compiles it once. Do not modify the returned model; copy it.
    """
    the_domain = the_domain or domain(scenario)
    return _compiled_plant(the_domain, json.dumps(_physics(scenario, the_domain), sort_keys=True))


@functools.lru_cache(maxsize=32)
def _nominal_loads(the_domain, key):
    return the_domain.nominal_loads(Scenario.model_validate_json(key))


def nominal(scenario, the_domain=None):
    """The Nominal model of each servo's controller: believed servo and load, timing."""
    the_domain = the_domain or domain(scenario)
    tree = _physics(scenario, the_domain)
    tree["controller"] = scenario.controller.model_dump(
        mode="json", include={"nominal", "load_model"}
    )
    loads = _nominal_loads(the_domain, json.dumps(tree, sort_keys=True))
    servo = scenario.nominal_hydraulics().servo_coefficients()
    periodic = scenario.reference.kind in PERIODIC_KINDS
    lags = stride_lags(scenario, the_domain)
    return tuple(
        Nominal(
            servo=servo,
            load=load,
            control_period=scenario.controller.control_period,
            delay=scenario.sensor.delay,
            stride_time=scenario.reference.stride_time if periodic else 0.0,
            stride_lag=lag,
            pressure_delay=scenario.sensor.pressure_delay,
        )  # fmt: skip
        for load, lag in zip(loads, lags, strict=True)
    )


def stride_lags(scenario, the_domain=None):
    """Each servo's gait behind the reference's, s (a walker's right leg half a stride)."""
    the_domain = the_domain or domain(scenario)
    return tuple(float(lag) for lag in the_domain.reference(scenario).lags)
