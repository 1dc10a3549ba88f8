"""A run folder: everything needed to read a result and to reproduce it.

scenario.toml   the fully resolved scenario (``exo run DIR/scenario.toml`` repeats it)
trace.csv       the logged columns, SI units
metrics.json    the scores (:mod:`exo.metrics`)
run.json        seed, backend, package versions, the command line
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
    files.write_text(directory / "scenario.toml", scenario.to_toml(the_scenario))
    files.write_csv(directory / "trace.csv", rollout.columns, rollout.trace)
    files.write_json(directory / "metrics.json", scores)
    files.write_json(
        directory / "run.json",
        {
            "seed": the_scenario.seed,
            "backend": rollout.backend,
            "versions": versions(),
            "command": sys.argv,
        },
    )
    return scores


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
