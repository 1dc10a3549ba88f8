"""Writing results so that nothing is lost or left half-written.

- Every file is written under a temporary hidden name (``.NAME.XXXX.exo-part.EXT``) in
  its destination folder and renamed into place, which is atomic on POSIX file systems; a
  failed write (a full disk) removes its temporary file. The writing process holds an
  advisory ``flock`` on its temporary file while it exists, the record that it is in use.
- An output folder is claimed for one process (:func:`claim`, an advisory ``flock`` on the
  folder, released by the kernel even when the process is killed), so two runs never write
  into one folder; once the claim is accepted, it removes the temporary files a killed
  process left below the folder: those with the project's marker that no process holds,
  never a user's file nor one a running process is writing. A sweep's claim holds the
  folders below its own too (a lock file, :data:`CHILDREN`, that each claim looks for above).
- :func:`together` writes a group of files that belong together (a run folder, a sweep's
  row and its run) as one, SIGINT and SIGTERM held back meanwhile
  (:func:`exo.core.held_signals.held`).
"""

import contextlib
import contextvars
import fcntl
import json
import os
import pathlib
import shutil
import tempfile

import numpy as np

from exo.core import held_signals

_UMASK = os.umask(0)
os.umask(_UMASK)
MARKER = ".exo-part"  # in the name of every temporary file of atomic_path
LEFTOVERS = f".*{MARKER}*"
CHILDREN = f".claim{MARKER}"  # locked in a folder whose claim holds its children too


class OutputExistsError(FileExistsError):
    """The output folder cannot be used: it holds results, is in use, or is not writable."""


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path beside ``path``; it replaces ``path`` only on success (or,
    inside :func:`together`, when the whole group has been written)."""
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(
        prefix=f".{path.stem}.", suffix=f"{MARKER}{path.suffix}", dir=path.parent
    )
    fcntl.flock(handle, fcntl.LOCK_EX)  # in use: no claim removes it while this process lives
    handed_over = False
    try:
        yield pathlib.Path(temporary)
        os.chmod(temporary, 0o666 & ~_UMASK)  # mkstemp makes it private; results are not
        group = _GROUP.get()
        if group is None:
            os.replace(temporary, path)
        else:
            group.append((temporary, path, handle))
            handed_over = True
    except OSError as error:  # named by the file meant, not by its temporary one
        raise OSError(error.errno, error.strerror or str(error), str(path)) from None
    finally:
        if not handed_over:
            if os.path.exists(temporary):
                os.unlink(temporary)
            os.close(handle)


_GROUP = contextvars.ContextVar("group", default=None)


@contextlib.contextmanager
def together():
    """Write the files of the block as one: each goes to its temporary file as it is
    written, and all are renamed into place only once every one is (SIGINT and SIGTERM
    held meanwhile); if any write fails, none appears."""
    renames = []
    token = _GROUP.set(renames)
    try:
        with held_signals.held():
            yield
            for temporary, path, _ in renames:
                os.replace(temporary, path)
    finally:
        _GROUP.reset(token)
        for temporary, _, handle in renames:
            if os.path.exists(temporary):
                os.unlink(temporary)
            os.close(handle)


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


def _remove(path):
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    else:
        path.unlink()


def _abandoned(path):
    """Whether ``path`` is a temporary file of :func:`atomic_path` whose writer is gone:
    it has the marker and no process holds its lock."""
    if not path.is_file() or path.is_symlink() or MARKER not in path.name:
        return False
    try:
        handle = os.open(path, os.O_RDONLY)
    except OSError:
        return False
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return False  # a running process is writing it
    finally:
        os.close(handle)
    return True


@contextlib.contextmanager
def claim(directory, force=False, outputs=(), keep=False, resumable=False, children=False):
    """Hold an output folder for this process while the block runs; yields its Path.

    Refused, with an OutputExistsError naming the folder: a path that is not a folder or
    cannot be written, a folder another process holds or that lies below one held with
    ``children`` (a running sweep's ``runs/011``), and one that already holds files
    unless ``force`` (then the names or globs in ``outputs``, an earlier run's results,
    are removed first) or ``keep`` (a resumed sweep or study continues in it). Once the
    claim is accepted, the temporary files a killed process left below the folder are
    removed (only :func:`atomic_path`'s, see :func:`_abandoned`). A folder the claim
    created and that is still empty at the end is removed again.
    """
    directory = pathlib.Path(directory)
    for above in directory.resolve().parents:
        if (above / CHILDREN).is_file() and not _abandoned(above / CHILDREN):
            raise OutputExistsError(
                f"output folder '{directory}' lies in '{above}', which a running exo sweep "
                "holds with every folder below it; choose an --out outside it"
            )
    if directory.exists() and not directory.is_dir():
        raise OutputExistsError(f"output path '{directory}' exists and is not a folder")
    created = not directory.exists()
    try:
        directory.mkdir(parents=True, exist_ok=True)
        handle = os.open(directory, os.O_RDONLY)
    except OSError as error:
        raise OutputExistsError(
            f"output folder '{directory}' cannot be created ({error.strerror})"
        ) from None
    try:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise OutputExistsError(
                f"output folder '{directory}' is in use by another exo process"
            ) from None
        _check_writable(directory)
        held = [entry for entry in directory.iterdir() if not _abandoned(entry)]
        if not created and held and not keep:
            if not force:
                resume = "--resume to continue what it holds, or " if resumable else ""
                raise OutputExistsError(
                    f"output folder '{directory}' already holds files; pass {resume}--force to "
                    "overwrite them"
                )
            for pattern in outputs:
                for stale in directory.glob(pattern):
                    _remove(stale)
        for leftover in directory.rglob(LEFTOVERS):
            if _abandoned(leftover):
                leftover.unlink()
        try:
            with _holding_children(directory) if children else contextlib.nullcontext():
                yield directory
        finally:
            if created and directory.is_dir() and not any(directory.iterdir()):
                directory.rmdir()
    finally:
        os.close(handle)


@contextlib.contextmanager
def _holding_children(directory):
    """The lock file that tells a claim below ``directory`` that it is held (removed at the
    end; a killed process's is abandoned, then removed as any temporary file is)."""
    path = directory / CHILDREN
    handle = os.open(path, os.O_CREAT | os.O_RDWR, 0o666 & ~_UMASK)
    try:
        fcntl.flock(handle, fcntl.LOCK_EX)
        yield
    finally:
        path.unlink(missing_ok=True)
        os.close(handle)


def _check_writable(directory):
    try:
        handle, probe = tempfile.mkstemp(prefix=".exo.", suffix=MARKER, dir=directory)
        os.close(handle)
        os.unlink(probe)
    except OSError as error:
        raise OutputExistsError(
            f"output folder '{directory}' cannot be written ({error.strerror})"
        ) from None
