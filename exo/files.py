"""Writing results so that an interrupted run never leaves a half-written file.

Every file is written under a temporary name in its destination folder and renamed into
place, which is atomic on POSIX file systems.
"""

import contextlib
import json
import os
import pathlib
import tempfile

import numpy as np

_UMASK = os.umask(0)
os.umask(_UMASK)


class OutputExistsError(FileExistsError):
    """The output folder holds results and overwriting was not asked for."""


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path beside ``path``; it replaces ``path`` only on success."""
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(
        prefix=f".{path.stem}.", suffix=f".part{path.suffix}", dir=path.parent
    )
    os.close(handle)
    try:
        yield pathlib.Path(temporary)
        os.chmod(temporary, 0o666 & ~_UMASK)  # mkstemp makes it private; results are not
        os.replace(temporary, path)
    finally:
        if os.path.exists(temporary):
            os.unlink(temporary)


def write_text(path, text):
    """Write ``text`` to ``path`` atomically."""
    with atomic_path(path) as temporary:
        temporary.write_text(text)


def write_json(path, payload):
    """Write ``payload`` as indented JSON, atomically."""
    write_text(path, json.dumps(payload, indent=2) + "\n")


def write_csv(path, columns, rows):
    """Write a header line and the float rows, atomically."""
    with atomic_path(path) as temporary:
        np.savetxt(
            temporary, rows, delimiter=",", header=",".join(columns), comments="", fmt="%.10g"
        )


def check_output(directory, force):
    """Refuse an output folder that already holds files unless ``force``; creates nothing."""
    directory = pathlib.Path(directory)
    if directory.exists() and not directory.is_dir():
        raise OutputExistsError(f"output path '{directory}' exists and is not a folder")
    if directory.is_dir() and any(directory.iterdir()) and not force:
        raise OutputExistsError(
            f"output folder '{directory}' already holds files; pass --force to overwrite"
        )
    return directory
