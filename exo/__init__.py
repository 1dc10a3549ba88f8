"""A MuJoCo simulator of a hydraulic hip exoskeleton with a delay-compensating SMC.

Importing ``exo`` picks MuJoCo's offscreen OpenGL backend unless ``MUJOCO_GL`` is set:
EGL where its library exists (Mesa renders on the CPU), else OSMesa. A ``MUJOCO_GL`` that
MuJoCo would refuse (with a traceback at its import) is replaced by that choice, with a
one-line warning.
"""

import os
import signal
import sys


def _interrupted_early(number, frame):
    """Ctrl-C or SIGTERM before the command line has set up its own handling: one line,
    then out at once (nothing is written yet; a SystemExit raised here could land in an
    import's weakref callback, where Python prints it as an ignored exception)."""
    what = "interrupted" if number == signal.SIGINT else "terminated"
    print(f"exo: {what}; nothing was written", file=sys.stderr, flush=True)
    os._exit(130 if number == signal.SIGINT else 143)


# python -m exo is locating its module, or the installed `exo` command is starting: the
# imports take a second, and a Ctrl-C in them says one line, not a traceback
if sys.argv[:1] == ["-m"] or sys.argv[0].rsplit("/", 1)[-1] == "exo":
    signal.signal(signal.SIGINT, _interrupted_early)
    signal.signal(signal.SIGTERM, _interrupted_early)

import ctypes.util  # noqa: E402

MUJOCO_GL_VALUES = ("egl", "osmesa", "glx", "glfw", "disable", "disabled", "off", "false", "0",
                    "enable", "enabled", "on", "true", "1", "")  # fmt: skip


def offscreen_backend():
    if ctypes.util.find_library("EGL"):
        return "egl"
    return "osmesa" if ctypes.util.find_library("OSMesa") else None


_asked = os.environ.get("MUJOCO_GL")
if _asked is None or _asked.lower().strip() not in MUJOCO_GL_VALUES:
    _backend = offscreen_backend()
    if _asked is not None:
        print(f"exo: warning: MUJOCO_GL={_asked} is not one of egl, osmesa, glx, glfw or "
              f"disable; using {_backend or 'none'}", file=sys.stderr)  # fmt: skip
        os.environ.pop("MUJOCO_GL")
    if _backend:
        os.environ["MUJOCO_GL"] = _backend
