"""A run folder: everything needed to read a result and to reproduce it.

scenario.toml   the scenario, every key explicit but the derived ones (``exo run
                DIR/scenario.toml`` repeats it; with ``--set`` it derives them again)
trace.csv       the logged columns, SI units
trace.csv-metadata.json
                each column's name, meaning and unit (a W3C CSV on the Web sidecar)
metrics.json    the scores (:mod:`exo.sim.metrics`)
run.json        seed, backend, package versions, the command line, the derived keys
"""

import importlib.metadata
import json
import pathlib
import platform
import sys

import numpy as np

from exo.sim import metrics, plant, scenario, simulation
from exo.tools import files

PACKAGES = ("hydraulic-exo", "mujoco", "numpy", "numba", "dm-control", "pydantic")


def versions():
    """{package: version} of the packages a result depends on (from the imported modules
    where a run has imported them: reading an installed package's metadata costs 10 ms)."""
    import mujoco
    import pydantic

    found = {"python": platform.python_version()}
    imported = {"mujoco": mujoco.__version__, "numpy": np.__version__, "pydantic": pydantic.VERSION}
    for name in PACKAGES:
        try:
            found[name] = imported.get(name) or importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            found[name] = None
    return found


def write(directory, the_scenario, rollout, video=None):
    """Write a run folder, all its files or none; returns the metrics dict. ``video``: the
    size, frame rate and camera its video is rendered with (run.json keeps them, so that
    ``exo render`` renders it alike)."""
    directory = pathlib.Path(directory)
    scores = metrics.compute(rollout, the_scenario)
    with files.together():  # all five files, or none
        files.write_text(directory / "scenario.toml", scenario.to_toml(the_scenario, comments=True))
        files.write_csv(directory / "trace.csv", rollout.columns, rollout.trace)
        files.write_json(directory / "trace.csv-metadata.json", trace_metadata(rollout))
        files.write_json(directory / "metrics.json", scores)
        files.write_json(
            directory / "run.json",
            {
                "seed": the_scenario.seed,
                "backend": rollout.backend,
                "versions": versions(),
                "command": sys.argv,
                "derived": the_scenario.derived,
                "warnings": [*the_scenario.warnings, *rollout.warnings],
                **({"video": video} if video else {}),
            },
        )
    return scores


def trace_metadata(rollout):
    """The CSV on the Web (CSVW) description of trace.csv: each column's name, meaning
    and unit, from the domain's trace layout."""
    layout = rollout.layout
    return {
        "@context": ["http://www.w3.org/ns/csvw", {"unit": "http://schema.org/unitText"}],
        "url": "trace.csv",
        "tableSchema": {
            "columns": [
                {
                    "name": name,
                    "titles": name,
                    "dc:description": label,
                    "datatype": "double",
                    "unit": unit,
                }  # fmt: skip
                for name, unit, label in zip(
                    layout.columns, layout.units, layout.labels, strict=True
                )  # fmt: skip
            ]
        },
    }


def read(directory):
    """(scenario, trace rows, column names) of a saved run folder; refused with one line: a
    trace that is missing, empty, not numbers, without its servos' angles and references
    (what a video poses), with one of those not finite or a time that does not increase,
    or cut short (fewer rows than the scenario's duration logs, unless metrics.json says
    the run diverged; a diverged run's trace is kept up to its first non-finite row)."""
    directory = pathlib.Path(directory)
    path = directory / "trace.csv"
    if not path.is_file():
        raise scenario.ScenarioError(f"'{directory}' is not a run folder (no trace.csv)")
    the_scenario = scenario.load(str(directory / "scenario.toml"))
    columns, trace = read_csv(path)
    layout = plant.domain(the_scenario).trace(the_scenario)
    needed = ["t", *(name for servo in layout.servos for name in (servo.angle, servo.reference))]
    missing = [name for name in needed if name not in columns]
    if missing:
        raise scenario.ScenarioError(f"trace '{path}' has no column '{missing[0]}'")
    posed = trace[:, [columns.index(name) for name in needed]]
    finite = np.all(np.isfinite(posed), axis=1)
    diverged = _diverged(directory)
    if not finite.all():
        row = int(np.argmin(finite))
        if not diverged or row == 0:
            name = needed[int(np.argmin(np.isfinite(posed[row])))]
            raise scenario.ScenarioError(f"trace '{path}': {name} is not a number in row {row + 1}")
        trace = trace[:row]  # a diverged run: posed up to where it still was finite
    steps = np.diff(trace[:, columns.index("t")])
    if np.any(steps <= 0):
        row = int(np.argmax(steps <= 0)) + 2
        raise scenario.ScenarioError(f"trace '{path}': t does not increase at row {row}")
    steps_run = int(round(the_scenario.duration / the_scenario.timestep))
    expected = steps_run // simulation.log_every(the_scenario)
    if len(trace) < expected and not diverged:
        raise scenario.ScenarioError(
            f"trace '{path}' is cut short: {len(trace)} rows of the {expected} its scenario's "
            f"duration x log_rate logs (and metrics.json does not say the run diverged)"
        )
    return the_scenario, trace, columns


def _diverged(directory):
    """Whether the run folder's metrics.json says the run diverged."""
    try:
        return json.loads((directory / "metrics.json").read_text()).get("diverged") is True
    except (OSError, ValueError, AttributeError):
        return False


def video_settings(directory):
    """The video settings a run folder's run.json keeps ({} without any)."""
    try:
        return json.loads((pathlib.Path(directory) / "run.json").read_text()).get("video", {})
    except (OSError, ValueError, AttributeError):
        return {}


def read_csv(path):
    """(column names, float rows) of a CSV with a header row; lines starting with # are
    comments. Raises ScenarioError with one line when it is not such a table."""
    try:
        with open(path, encoding="utf-8") as handle:
            lines = [line for line in handle if line.strip() and not line.startswith("#")]
    except (OSError, UnicodeDecodeError) as error:
        raise scenario.ScenarioError(f"'{path}' cannot be read as text ({error})") from None
    if len(lines) < 2:
        raise scenario.ScenarioError(f"'{path}' holds no rows (a header and at least one row)")
    columns = tuple(name.strip() for name in lines[0].split(","))
    try:
        rows = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    except ValueError:
        raise scenario.ScenarioError(f"'{path}' holds a value that is not a number") from None
    if rows.ndim != 2 or rows.shape[1] != len(columns):
        raise scenario.ScenarioError(
            f"'{path}' has rows whose length differs from its {len(columns)} columns"
        )
    return columns, rows
