"""The one ``--param`` grammar of exo tune and exo identify, and its one set of errors."""

import pytest

from exo.sim import scenario
from exo.tools import identify, params, tune
from exo.tools.params import Range


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("plant.inertia=0.02:0.2", Range("plant.inertia", 0.02, 0.2, False)),
        (" controller.smc.lambda1 = 400:6400:log", Range("controller.smc.lambda1", 400, 6400, 1)),
        ("sensor.delay=-1e-3:2.5e-1", Range("sensor.delay", -0.001, 0.25, False)),
    ],
)
def test_ranges_read_as_written(text, expected):
    assert params.parse(text) == expected


def test_a_bare_key_takes_its_default_range_or_is_refused():
    assert params.parse("k", lambda key: Range(key, 1.0, 2.0)) == Range("k", 1.0, 2.0)
    with pytest.raises(scenario.ScenarioError, match="--param k: no default range"):
        params.parse("k")
    with pytest.raises(scenario.ScenarioError, match="--param k: no default range"):
        params.parse("k", lambda key: None)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("=1:2", "--param expects KEY=LOW:HIGH[:log], got '=1:2'"),
        ("k=1", "--param k: expects KEY=LOW:HIGH[:log], got '1'"),
        ("k=1:2:3:4", "--param k: expects KEY=LOW:HIGH[:log], got '1:2:3:4'"),
        ("k=1:2:lin", "--param k: expects KEY=LOW:HIGH[:log], got '1:2:lin'"),
        ("k=a:2", "--param k: bounds must be numbers, got 'a:2'"),
        ("k=2:1", "--param k: bounds must be finite with LOW < HIGH, got '2:1'"),
        ("k=1:1", "--param k: bounds must be finite with LOW < HIGH, got '1:1'"),
        ("k=1:inf", "--param k: bounds must be finite with LOW < HIGH, got '1:inf'"),
        ("k=nan:1", "--param k: bounds must be finite with LOW < HIGH, got 'nan:1'"),
        ("k=0:1:log", "--param k: a log range needs LOW > 0, got '0:1:log'"),
    ],
)
def test_bad_ranges_are_one_line_errors_naming_the_key(text, message):
    with pytest.raises(scenario.ScenarioError) as error:
        params.parse(text)
    assert str(error.value) == message


def test_a_key_named_twice_is_refused():
    with pytest.raises(scenario.ScenarioError, match="--param k: named twice"):
        params.parse_all(["k=1:2", "j=1:2", "k=3:4"])


def test_tune_and_identify_share_the_grammar_and_its_errors():
    raw = scenario.load_raw("paper-bench")
    base = scenario.validate(raw)
    for text in ("plant.inertia=2:1", "plant.inertia=x:1", "plant.inertia=1", "=1:2"):
        with pytest.raises(scenario.ScenarioError) as in_tune:
            tune.search_space([text], raw)
        with pytest.raises(scenario.ScenarioError) as in_identify:
            identify.parse_parameters([text], base)
        assert str(in_tune.value) == str(in_identify.value) == str(_error(text))


def _error(text):
    with pytest.raises(scenario.ScenarioError) as error:
        params.parse(text)
    return error.value


def test_each_tool_gives_a_bare_key_its_own_default_range():
    raw = scenario.load_raw("paper-bench")
    base = scenario.validate(raw)
    (gain,) = tune.search_space(["controller.smc.lambda1"], raw)
    assert (gain.low, gain.high, gain.log) == tune.DEFAULT_SPACE["controller.smc.lambda1"]
    inertia, delay = identify.parse_parameters(["plant.inertia", "sensor.delay"], base)
    assert (inertia.low, inertia.high) == (base.plant.inertia / 3, base.plant.inertia * 3)
    assert (delay.low, delay.high) == (0.0, 0.2)
    with pytest.raises(scenario.ScenarioError, match="controller.smc.lambda2x: no default range"):
        tune.search_space(["controller.smc.lambda1", "controller.smc.lambda2x"], raw)
