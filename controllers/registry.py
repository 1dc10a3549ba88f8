"""The controllers by kind: the one place their names are listed.

``CONTROLLERS`` maps ``controller.kind`` to a :class:`exo.controllers.base.Controller`; the
scenario schema takes its kinds and settings sections from here. :func:`step` runs one
controller step, chosen by the type of its gains: in Python by a dictionary, in the
compiled loop by specialisation on that type (:mod:`exo.sim.native`).
"""

from exo.controllers import observer_smc, open_loop, pid, smc

CONTROLLERS = {
    controller.name: controller
    for controller in (
        observer_smc.CONTROLLER,
        smc.CONTROLLER,
        pid.CONTROLLER,
        open_loop.CONTROLLER,
    )
}
STEPS = {controller.gains_type: controller.step for controller in CONTROLLERS.values()}
STATES = {controller.gains_type: controller.new_state for controller in CONTROLLERS.values()}


def sections():
    """{name: default} of every controller settings section; a section shared by several
    controllers must be the same."""
    merged = {}
    for controller in CONTROLLERS.values():
        for name, default in controller.sections.items():
            if name in merged and type(merged[name]) is not type(default):
                raise TypeError(f"controller section '{name}' is defined twice, differently")
            merged.setdefault(name, default)
    return merged


def step(gains, state, t, measured, reference, pose):
    """One step of the controller whose gains these are; see :mod:`exo.controllers.base`."""
    return STEPS[type(gains)](gains, state, t, measured, reference, pose)
