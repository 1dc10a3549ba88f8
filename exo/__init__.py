"""A MuJoCo simulator of a hydraulic hip exoskeleton with a delay-compensating SMC.

Importing ``exo`` picks MuJoCo's offscreen OpenGL backend unless ``MUJOCO_GL`` is set:
EGL where its library exists (Mesa renders on the CPU), else OSMesa.
"""

import ctypes.util
import os

if "MUJOCO_GL" not in os.environ:
    if ctypes.util.find_library("EGL"):
        os.environ["MUJOCO_GL"] = "egl"
    elif ctypes.util.find_library("OSMesa"):
        os.environ["MUJOCO_GL"] = "osmesa"
