"""The simulated worlds, one :class:`exo.sim.domains.base.Domain` each, in the style of the
dm_control suite.

A domain builds its plant's MjSpec from its MJCF under ``models/``, names the parts the loop
drives and logs and so its trace layout (:mod:`exo.sim.domains.trace`), gives each leg's
reference, places the plant at rest, and gives the controller's load model of each driven
joint and the wearer's torque gain; optionally its own metrics, what else a video shows
moving and the offsets of logged values that pose joints (:mod:`exo.sim.domains.base` has
the defaults). ``DOMAINS`` is the one place the domains are listed; a scenario's ``model``
key names one.
"""

from exo.sim.domains import bench, hip_exo, treadmill

DOMAINS = {domain.name: domain for domain in (bench.DOMAIN, hip_exo.DOMAIN, treadmill.DOMAIN)}
