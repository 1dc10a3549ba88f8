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
