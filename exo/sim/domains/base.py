"""What a domain is, in the style of dm_control's ``suite.base.Task``.

A :class:`Domain` builds its plant's MjSpec (``spec``), names the parts the loop drives and
logs (``parts``), and so its trace layout (``trace``), and gives each leg's reference, the
controller's load model of each driven joint and the wearer's torque gain. The base
holds what the domains share; a domain overrides what it does differently: where it places
the plant at rest, what else a video shows moving, scores of its own, the offsets of
logged values that pose joints.
"""

from exo.core.load import LEG, NONE, LoadModel, joint_load
from exo.physics import leg
from exo.sim import references
from exo.sim.domains import trace

REST_POSE = ((0.0, 0.0, 0.0, 0.0),) * 3  # the leg standing still: hip, knee, ankle


def nominal_load(model, servo, load_model):
    """The controller's load model of a Servo's joint read from a compiled nominal model:
    its leg (``load_model = "leg"``), or ("none") the paper's fixed inertia, the leg's
    standing, and no load."""
    dof = model.joint(servo.joint).dofadr[0]
    nominal_leg = leg.leg_model(model, servo.leg)._replace(armature=float(model.dof_armature[dof]))
    load = LoadModel(kind=LEG, leg=nominal_leg, inertia=0.0, joint=servo.driven)
    if load_model == "leg":
        return load
    standing = joint_load(load, 0.0, 0.0, REST_POSE)[0]
    return load._replace(kind=NONE, inertia=standing)


class Domain:
    """A simulated world; a scenario's ``model`` names one (:data:`exo.sim.domains.DOMAINS`)."""

    name = ""
    description = ""  # one line
    model_file = ""  # its MJCF, relative to models/
    sections = ()  # the scenario keys it reads that not every domain reads (refused elsewhere)
    plant_reads = ()  # scenario sections its plant reads beyond the physical ones (cache key)

    def parts(self, scenario):
        """The :class:`exo.sim.domains.parts.Parts` the loop drives and logs."""
        raise NotImplementedError

    def spec(self, scenario):
        """MjSpec of the scenario's plant, its controller's sensors delayed."""
        raise NotImplementedError

    def nominal_model(self, scenario):
        """The compiled model of the plant the controller believes."""
        raise NotImplementedError

    def trace(self, scenario):
        """The :class:`exo.sim.domains.trace.TraceLayout` of the scenario's trace."""
        two_chamber = scenario.plant.hydraulics.servo_model == "two-chamber"
        return trace.layout(self.parts(scenario), two_chamber)

    def reference(self, scenario):
        """The scenario's reference, for one leg."""
        return references.reference(scenario.reference)

    def nominal_loads(self, scenario):
        """The controller's load model of each servo's joint (:func:`nominal_load`)."""
        model = self.nominal_model(scenario)
        load_model = scenario.controller.load_model
        return tuple(nominal_load(model, s, load_model) for s in self.parts(scenario).servos)

    def fallen(self, model, data):
        """Why the plant has fallen (one line), or None; by default it cannot fall."""
        return None

    def place(self, model, data):
        """Place the plant at rest; by default it hangs where its joints put it."""

    def animate(self, model, data, t):
        """Move what a video shows moving besides the joints; by default nothing."""

    def scores(self, rollout, scenario, scored):
        """Metrics of its own over the ``scored`` rows; by default none."""
        return {}

    def pose_offsets(self, model):
        """{joint: the offset of its logged value} of joints a video poses from values that
        are not their qpos; by default none."""
        return {}
