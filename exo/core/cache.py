"""What is worth keeping between processes: a folder of results keyed by their sources.

The native loop's machine code and the treadmill's gait fit are both kept under
:func:`root` (``$XDG_CACHE_HOME/hydraulic-exo``, else ``~/.cache/hydraulic-exo``), in
entries named by a digest of the package sources and data that compute them, of their
inputs and of the versions, so an edit or an upgrade never reads a stale one. An entry
that cannot be read is computed again; one that cannot be written is not kept.
"""

import hashlib
import importlib.resources
import os
import pathlib
import sys
import tempfile

import mujoco
import numpy as np


def root():
    """The project's cache folder (not created)."""
    base = os.environ.get("XDG_CACHE_HOME") or pathlib.Path.home() / ".cache"
    return pathlib.Path(base) / "hydraulic-exo"


def _files(resource):
    for item in sorted(resource.iterdir(), key=lambda r: r.name):
        if item.is_dir():
            if item.name != "__pycache__":
                yield from _files(item)
        elif not item.name.endswith(".pyc"):
            yield item


def digest(sources, *inputs):
    """A hex digest of every file under ``sources`` (package names or resource folders:
    code and data), of ``inputs`` and of the MuJoCo and Python versions."""
    hashed = hashlib.sha256()
    for source in sources:
        folder = importlib.resources.files(source) if isinstance(source, str) else source
        for item in _files(folder):
            hashed.update(item.name.encode())
            hashed.update(item.read_bytes())
    hashed.update(repr(inputs).encode())
    hashed.update(f"{mujoco.__version__} {sys.version}".encode())
    return hashed.hexdigest()[:16]


def arrays(name, key, compute):
    """The dict of numpy arrays that ``compute()`` returns, kept on disk as
    ``root()/name/key.npz``: read when there, else computed and written."""
    path = root() / name / f"{key}.npz"
    try:
        with np.load(path) as stored:
            return {field: stored[field] for field in stored.files}
    except (OSError, ValueError, EOFError):
        pass
    result = {field: np.asarray(value) for field, value in compute().items()}
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path.parent, suffix=".npz", delete=False) as file:
            np.savez(file, **result)
    except OSError:
        return result
    try:
        os.replace(file.name, path)  # whole or not at all, also with processes racing
    except OSError:
        pathlib.Path(file.name).unlink(missing_ok=True)
    return result
