"""The scenario schema: a key acts only where it applies, one name per meaning.

Each refusal is checked against the code that would read the key: a key the schema
refuses for a domain, a controller kind, a reference kind or the controllers' servo model
is shown to change nothing there (the compiled plant, the controller's gains, the
reference's values, the servo coefficients), and one it accepts to change something. The
README's key table is the schema's, both ways.
"""

import pathlib
import subprocess
import sys
import tomllib

import numpy as np
import pytest

from exo.controllers import registry
from exo.core import dotted
from exo.core.load import HIP
from exo.core.signals import SIGNAL_KINDS, SignalSettings, evaluate, signal
from exo.physics import gait
from exo.physics.hydraulics import HydraulicParameters
from exo.sim import plant, references, scenario
from exo.sim.domains import DOMAINS
from exo.tools import tables

README = pathlib.Path(__file__).resolve().parent.parent / "README.md"


def exo(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "exo", *args], capture_output=True, text=True, cwd=cwd
    )


@pytest.mark.parametrize(
    ("name", "setting", "line"),
    [
        ("hip-gait", "treadmill.speed=1.0",
         "scenario key 'treadmill.speed' applies to domain treadmill only (this scenario's "
         "domain is hip-exo)"),
        ("paper-bench", "subject.height=1.8",
         "scenario key 'subject.height' applies to domain hip-exo or treadmill only (this "
         "scenario's domain is paper-bench)"),
        ("hip-gait", "wearer.body_weight_support=0.5",
         "scenario key 'wearer.body_weight_support' applies to domain treadmill only (this "
         "scenario's domain is hip-exo)"),
        ("hip-gait", "plant.inertia=0.1",
         "scenario key 'plant.inertia' applies to domain paper-bench only (this scenario's "
         "domain is hip-exo)"),
        ("paper-bench", "controller.load_model=none",
         "scenario key 'controller.load_model' applies to domain hip-exo or treadmill only "
         "(this scenario's domain is paper-bench)"),
        ("paper-bench", "controller.pid.kp=3.0",
         "scenario key 'controller.pid.kp' applies to controller.kind pid only (this "
         "scenario's controller.kind is observer-smc)"),
        ("hip-gait", "plant.hydraulics.relief_pressure=6e6",
         "scenario key 'plant.hydraulics.relief_pressure' applies to "
         "plant.hydraulics.servo_model two-chamber only (this scenario's is load-pressure)"),
        ("hip-gait", "controller.nominal.hydraulics.tank_pressure=1e5",
         "scenario key 'controller.nominal.hydraulics.tank_pressure' applies to "
         "controller.nominal.hydraulics.servo_model two-chamber only (this scenario's is "
         "load-pressure)"),
        ("hip-gait-two-chamber", "controller.nominal.hydraulics.laminar_pressure=1e5",
         "scenario key 'controller.nominal.hydraulics.laminar_pressure' applies to "
         "controller.nominal.hydraulics.servo_model two-chamber only (this scenario's is "
         "load-pressure)"),
        ("hip-gait", "reference.frequency=2.0",
         "scenario key 'reference.frequency' applies to reference.kind sine or chirp only "
         "(this scenario's reference.kind is gait)"),
        ("paper-bench", "reference.kind=walk",
         "scenario key 'reference.kind': must be step, sine, chirp, constant, gait or "
         "sit-to-stand (got 'walk')"),
    ],
)  # fmt: skip
def test_a_key_that_does_not_apply_exits_2_with_one_line(tmp_path, name, setting, line):
    out = tmp_path / "run"
    result = exo("run", name, "--set", setting, "--out", str(out))
    assert result.returncode == 2
    assert result.stderr.strip() == f"exo: error: {line}"
    assert "Traceback" not in result.stderr and not out.exists()


def test_the_controllers_believe_the_two_chamber_servo_only_where_the_plant_is(tmp_path):
    setting = "controller.nominal.hydraulics.servo_model=two-chamber"
    result = exo("run", "hip-gait", "--set", setting, "--out", str(tmp_path / "run"))
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "'controller.nominal.hydraulics.servo_model'" in lines[0]
    assert "two-chamber" in lines[0] and "load-pressure" in lines[0]


def _perturbed(hydraulics, name):
    value = getattr(hydraulics, name)
    if isinstance(value, str):
        other = "load-pressure" if value == "two-chamber" else "two-chamber"
        return {"servo_model": other}
    return {name: value * 1.1 if value else 1e5}


@pytest.mark.parametrize("servo_model", ["load-pressure", "two-chamber"])
def test_the_believed_hydraulics_are_exactly_what_the_servo_model_reads(servo_model):
    base = HydraulicParameters(supply_pressure=8e6, servo_model=servo_model)
    reads = scenario.SERVO_MODEL_READS
    if servo_model == "two-chamber":
        reads += scenario.TWO_CHAMBER_KEYS
    for name in HydraulicParameters.model_fields:
        changed = base.model_copy(update=_perturbed(base, name)).servo_coefficients()
        assert (changed != base.servo_coefficients()) == (name in reads), name
    believed = set(scenario.NominalHydraulics.model_fields)
    assert believed == {*scenario.SERVO_MODEL_READS, *scenario.TWO_CHAMBER_KEYS}


@pytest.mark.parametrize("kind", sorted(SIGNAL_KINDS))
def test_a_signal_reference_has_exactly_the_keys_that_move_it(kind):
    """Each SignalSettings field changes the signal's values iff the kind's class has it."""
    chosen = references.REFERENCE_SETTINGS[kind]
    base = SignalSettings(kind=kind, amplitude=0.4, frequency=1.5, frequency_end=4.0,
                          sweep_time=2.0, start=0.2, bandwidth=30.0, offset=0.1)  # fmt: skip
    times = np.linspace(0.0, 3.0, 301)

    def values(settings):
        return np.array([evaluate(signal(settings), t) for t in times])

    for name in SignalSettings.model_fields:
        if name == "kind":
            continue
        moved = values(base.model_copy(update={name: getattr(base, name) * 1.5 + 0.3}))
        assert (not np.array_equal(moved, values(base))) == (name in chosen.model_fields), name


def test_a_sit_to_stand_ignores_the_gait_keys_it_lacks():
    settings = references.SitToStandSettings(stride_time=3.0)
    reference = references.reference(settings)
    other = reference._replace(
        gait=reference.gait._replace(
            amplitude_scale=0.5, ramp_time=2.5, coefficients=gait.coefficients(-5.0)
        )
    )
    for t in np.linspace(0.0, 6.0, 61):
        assert references.leg_reference(other, 0, HIP, t) == references.leg_reference(
            reference, 0, HIP, t
        )
    assert set(references.SitToStandSettings.model_fields) == {"kind", "stride_time", "sit_angles"}


PERTURBATIONS = {
    "plant.inertia": 0.1, "controller.nominal.inertia": 0.1, "subject.height": 1.9,
    "subject.mass": 80.0, "subject.table": "deleva", "wearer.hip_torque_fraction": 0.3,
    "wearer.knee_stiffness": 5e3, "wearer.ankle_stiffness": 1e3,
    "wearer.body_weight_support": 0.5, "plant.leg_mass_scale": 1.2, "plant.exo.link_mass": 2.0,
    "controller.load_model": "none", "controller.nominal.leg_mass_scale": 1.2,
    "controller.nominal.exo.link_mass": 2.0, "treadmill.speed": 1.0,
    "treadmill.harness_stiffness": 100.0, "treadmill.harness_damping": 10.0,
}  # fmt: skip
BASES = {"paper-bench": "paper-bench", "hip-exo": "hip-gait", "treadmill": "treadmill-walk"}


def _what_the_domain_builds(the_scenario):
    domain = plant.domain(the_scenario)
    return (
        domain.spec(the_scenario).to_xml(),
        repr(domain.nominal_loads(the_scenario)),
        repr(domain.parts(the_scenario)),  # the wearer's torques' gains with them
    )


@pytest.mark.slow
@pytest.mark.parametrize("domain", sorted(DOMAINS))
def test_a_domains_sections_are_the_keys_that_change_what_it_builds(domain):
    """Every domain-owned key changes the domain's plant, nominal load, parts or wearer
    gain iff the domain's ``sections`` name it (set through the schema alone, unrefused)."""
    raw = scenario.load_raw(BASES[domain])
    base = _what_the_domain_builds(scenario.Scenario.model_validate(raw))
    for key, value in PERTURBATIONS.items():
        changed = scenario.apply_assignments(raw, [f"{key}={value}"])
        built = _what_the_domain_builds(scenario.Scenario.model_validate(changed))
        sections = DOMAINS[domain].sections
        owned = any(key == entry or key.startswith(f"{entry}.") for entry in sections)
        assert (built != base) == owned, key


def test_a_controllers_sections_are_the_ones_that_change_its_gains():
    changes = {"smc": "lambda1=900.0", "observer": "gain_delay_product=0.5",
               "learning": "kind=stride", "pid": "kp=9.0", "current": "amplitude=0.9"}  # fmt: skip
    assert set(changes) == set(registry.sections())
    for kind, controller in registry.CONTROLLERS.items():
        raw = scenario.apply_assignments(scenario.load_raw("hip-gait"), [f"controller.kind={kind}"])
        base = scenario.Scenario.model_validate(raw)
        gains = controller.gains(base.controller, plant.nominal(base)[0])
        for section, change in changes.items():
            moved = scenario.Scenario.model_validate(
                scenario.apply_assignments(raw, [f"controller.{section}.{change}"])
            )
            other = controller.gains(moved.controller, plant.nominal(moved)[0])
            assert (repr(other) != repr(gains)) == (section in controller.sections), (kind, section)


@pytest.mark.slow
def test_old_key_names_load_with_a_notice_and_mean_the_same(tmp_path):
    old = tmp_path / "old.toml"
    old.write_text(
        'model = "hip-exo"\nduration = 1.3\n[plant.hydraulics]\nmodel = "two-chamber"\n'
        '[controller]\nperiod = 2e-4\n[controller.nominal.hydraulics]\nmodel = "load-pressure"\n'
        '[reference]\nkind = "gait"\n'
    )
    new = tmp_path / "new.toml"
    new.write_text(
        'domain = "hip-exo"\nduration = 1.3\n[plant.hydraulics]\nservo_model = "two-chamber"\n'
        "[controller]\ncontrol_period = 2e-4\n[controller.nominal.hydraulics]\n"
        'servo_model = "load-pressure"\n[reference]\nkind = "gait"\n'
    )
    loaded, renamed = scenario.load(str(old)), scenario.load(str(new))
    assert loaded.model_dump() == renamed.model_dump() and loaded.derived == renamed.derived
    assert renamed.warnings == []
    assert loaded.warnings == [
        "scenario key 'model' is now 'domain'",
        "scenario key 'plant.hydraulics.model' is now 'plant.hydraulics.servo_model'",
        "scenario key 'controller.nominal.hydraulics.model' is now "
        "'controller.nominal.hydraulics.servo_model'",
        "scenario key 'controller.period' is now 'controller.control_period'",
    ]
    assert loaded.domain == "hip-exo" and loaded.controller.control_period == 2e-4
    assert scenario.load(str(old), ["domain=paper-bench"]).domain == "paper-bench"  # the new wins
    result = exo("run", str(old), "--out", str(tmp_path / "run"))
    assert result.returncode == 0, result.stderr
    assert "exo: warning: scenario key 'model' is now 'domain'" in result.stderr.splitlines()
    saved = (tmp_path / "run" / "scenario.toml").read_text().splitlines()
    assert 'servo_model = "two-chamber"' in saved and "control_period = 0.0002" in saved
    assert not [line for line in saved if line.startswith(("model ", "period "))]


def test_choosing_another_kind_drops_the_keys_of_the_former():
    pid = scenario.load("paper-bench", ["controller.kind=pid"])  # its file sets controller.smc
    assert "controller.smc" not in scenario.to_toml(pid)
    step = scenario.load("hip-gait", ["reference.kind=step"])  # its file sets stride_time
    assert step.reference == references.StepSettings()
    bench = scenario.load("hip-gait", ["domain=paper-bench"])  # its file sets subject, load model
    assert "subject" not in scenario.to_raw(bench)
    with pytest.raises(scenario.ScenarioError, match="'controller.smc.lambda1' applies to"):
        scenario.load("paper-bench", ["controller.kind=pid", "controller.smc.lambda1=5.0"])
    for switched in (pid, step, bench):  # what a run folder saves loads again, the same
        again = scenario.validate(tomllib.loads(scenario.to_toml(switched)))
        assert again.model_dump() == switched.model_dump()


def test_an_old_name_given_with_set_replaces_the_new_one():
    moved = scenario.load("paper-bench", ["model=hip-exo"])
    assert moved.domain == "hip-exo"
    assert moved.warnings == ["scenario key 'model' is now 'domain'"]


@pytest.mark.parametrize("name", scenario.builtin_names())
def test_a_saved_builtin_scenario_loads_again_equal_with_only_keys_that_apply(name):
    the_scenario = scenario.load(name)
    saved = tomllib.loads(scenario.to_toml(the_scenario, comments=True))
    again = scenario.validate(saved)
    assert again == the_scenario and again.derived == the_scenario.derived
    for key in dotted.flatten(saved):
        assert scenario.applies(key, the_scenario), key
    resolved = scenario.validate(scenario.to_raw(the_scenario, derived=True))  # as batches do
    assert resolved.model_dump() == the_scenario.model_dump()


def _readme_table():
    """The README's key table (its figure block ``key_table.keys``), newline-terminated."""
    return tables.read_figures(README.read_text(encoding="utf-8"))["key_table.keys"] + "\n"


def test_the_readme_key_table_is_the_schemas():
    assert _readme_table() == scenario.key_table(), "run python scripts/key_table.py"


def test_the_readme_key_table_has_every_schema_key_and_no_other():
    rows = [line.split(" | ") for line in _readme_table().splitlines()[2:]]
    table = {row[0].strip("| `") for row in rows}
    schema = dotted.flatten(scenario.Scenario().model_dump())
    schema = {key for key in schema if not key.startswith("reference.")} | {
        f"reference.{name}" for model in references.REFERENCE_SETTINGS.values()
        for name in model.model_fields
    }  # fmt: skip
    assert table == schema
    for key in (
        "backend",
        "controller.smc.pressure_drop_floor",
        "reference.sweep_time",
        "controller.observer.gain_delay_product",
        "controller.observer.delay_ratio",
    ):
        assert key in table  # fmt: skip
    defaults = {row[0].strip("| `"): row[1] for row in rows}
    assert defaults["timestep"] == "0.0001" and defaults["sensor.delay"] == "0.5"
    assert defaults["controller.current.kind"] == '"sine"'  # the section's own default
