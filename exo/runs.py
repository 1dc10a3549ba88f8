"""A run folder: everything needed to read a result and to reproduce it.

scenario.toml   the scenario, every key explicit but the derived ones (``exo run
                DIR/scenario.toml`` repeats it; with ``--set`` it derives them again)
trace.csv       the logged columns, SI units
trace.csv-metadata.json
                each column's name, meaning and unit (a W3C CSV on the Web sidecar)
metrics.json    the scores (:mod:`exo.metrics`)
run.json        seed, backend, package versions, the command line, the derived keys
"""

import importlib.metadata
import pathlib
import platform
import sys

import numpy as np

from exo import files, metrics, scenario

PACKAGES = ("hydraulic-exo", "mujoco", "numpy", "numba", "dm-control", "pydantic")


def versions():
    """{package: version} of the packages a result depends on."""
    found = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            found[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            found[name] = None
    return found


def write(directory, the_scenario, rollout):
    """Write a run folder; returns the metrics dict."""
    directory = pathlib.Path(directory)
    scores = metrics.compute(rollout, the_scenario)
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
        },
    )
    return scores


def trace_metadata(rollout):
    """The CSV on the Web (CSVW) description of trace.csv: column names and units."""
    return {
        "@context": ["http://www.w3.org/ns/csvw", {"unit": "http://schema.org/unitText"}],
        "url": "trace.csv",
        "tableSchema": {
            "columns": [
                {"name": name, "titles": name, "datatype": "double", "unit": unit}
                for name, unit in zip(rollout.columns, rollout.units, strict=True)
            ]
        },
    }


def read(directory):
    """(scenario, trace rows, column names) of a saved run folder."""
    directory = pathlib.Path(directory)
    if not (directory / "trace.csv").is_file():
        raise scenario.ScenarioError(f"'{directory}' is not a run folder (no trace.csv)")
    the_scenario = scenario.load(str(directory / "scenario.toml"))
    with open(directory / "trace.csv") as handle:
        columns = tuple(handle.readline().strip().split(","))
    trace = np.atleast_2d(np.loadtxt(directory / "trace.csv", delimiter=",", skiprows=1))
    return the_scenario, trace, columns
