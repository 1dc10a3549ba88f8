"""The project's scripts/ as modules, for the tests that call their functions."""

import importlib.util
import pathlib

FOLDER = pathlib.Path(__file__).resolve().parent.parent / "scripts"


def path(name):
    """scripts/<name>.py."""
    return FOLDER / f"{name}.py"


def load(name):
    """scripts/<name>.py imported as a module named ``name``."""
    spec = importlib.util.spec_from_file_location(name, path(name))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
