"""Controllers of the hydraulic hip servo: sliding-mode control, the delayed-output observer,
a PID baseline and load models. They take numbers and return a valve current; they know
nothing of MuJoCo, so they can be tested and reused alone."""
