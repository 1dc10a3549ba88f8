"""Shared fixtures: rendering and numba settings for headless test runs."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
