"""The simulated worlds, one module each in the style of the dm_control suite.

A domain module builds its plant's MjSpec from its MJCF under ``models/`` (``spec``),
names the parts the loop drives and logs (``model_parts``), gives each leg's reference
(``reference``), places the plant at rest (``place``), the controller's load model of each
hip (``nominal_loads``) and the wearer's torque gain (``wearer_gain``), says which trace
columns pose which joints in a video (``POSED_JOINTS``) and moves what else a video shows
moving (``animate``), and names the scenario keys it reads that not every domain reads
(``SECTIONS``: a scenario refuses them on another domain). Optionally: the scenario
sections its plant reads beyond the physical ones (``PLANT_READS``, for the plant's cache
key), metrics of its own (``scores``) and the offsets of logged values that pose joints
(``pose_offsets``).
``DOMAINS`` is the one place the domains are listed; a scenario's ``domain`` key names one.
"""

from exo.sim.domains import bench, hip_exo, treadmill

DOMAINS = {domain.NAME: domain for domain in (bench, hip_exo, treadmill)}
