"""The MJCF files under models/: each compiles on its own, without a warning; the composed
models have every part their domains name; the one leg is the same on the stand and on both
sides of the treadmill; the actuators' user data is sized by the code."""

import pathlib
import warnings

import mujoco
import numpy as np
import pytest

from exo.physics import actuator, gait, leg
from exo.sim import scenario
from exo.sim.domains import DOMAINS, hip_exo, parts, treadmill

MODELS = pathlib.Path(parts.model_path("paper_bench.xml")).parent
FRAGMENTS = {}  # file under models/ -> why it does not compile alone: none today
FILES = sorted(str(path.relative_to(MODELS)) for path in MODELS.rglob("*.xml"))
SCENARIOS = {"paper-bench": "paper-bench", "hip-exo": "hip-gait", "treadmill": "treadmill-walk"}
LEG_BODIES = ("thigh", "exo_link", "exo_cuff", "shank", "foot")
LEG_JOINTS = ("hip", "knee", "ankle")
LEG_GEOMS = ("thigh", "exo_link", "exo_cuff", "shank", "foot")


def compiled(spec):
    """The compiled model of a spec; a compiler warning fails the test."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return spec.compile()


def damping_ratio(model, name):
    """A position servo's damping over the critical 2*sqrt(kp*I) about its joint, I the
    joint's reflected inertia 1/(M^-1)_jj standing (MuJoCo's dampratio)."""
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    inertia = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, inertia)
    servo = model.actuator(name)
    dof = model.jnt_dofadr[servo.trnid[0]]
    reflected = 1.0 / np.linalg.inv(inertia)[dof, dof]
    return -servo.biasprm[2] / (2.0 * np.sqrt(servo.gainprm[0] * reflected))


def built(name, *assignments):
    """(scenario, compiled plant) of a built-in scenario, the wearer's hip torque on, so that
    every part its domain can name is in its Parts."""
    the_scenario = scenario.load(name, assignments)
    return the_scenario, compiled(DOMAINS[the_scenario.domain].spec(the_scenario))


def test_the_models_are_the_files_the_domains_and_the_leg_load():
    loaded = {domain.model_file for domain in DOMAINS.values()} | {parts.LEG}
    assert loaded <= set(FILES)
    assert set(FRAGMENTS) <= set(FILES)


@pytest.mark.parametrize("relative", [f for f in FILES if f not in FRAGMENTS])
def test_every_file_compiles_on_its_own(relative):
    model = compiled(mujoco.MjSpec.from_file(str(MODELS / relative)))
    assert model.nuser_actuator == 0  # the files carry no copy of actuator.NUSER
    if model.nq:
        assert model.nkey and model.key("home").qpos.shape == (model.nq,)


@pytest.mark.parametrize("domain_name", sorted(DOMAINS))
def test_the_composed_models_have_every_part_their_domains_name(domain_name):
    domain = DOMAINS[domain_name]
    wearer = () if domain_name == "paper-bench" else ("wearer.hip_torque_fraction=0.1",)
    the_scenario, model = built(SCENARIOS[domain_name], *wearer)  # the bench has no wearer
    the_parts = domain.parts(the_scenario)
    assert the_parts.wearers or domain_name == "paper-bench"
    for servo in the_parts.servos:
        model.actuator(servo.actuator), model.joint(servo.joint)  # a KeyError names the part
        for sensor in (servo.angle_sensor, servo.velocity_sensor, servo.torque_sensor):
            model.sensor(sensor)
    for joint in the_parts.wearer_joints:
        model.actuator(joint.actuator), model.joint(joint.joint)
    moved = {gait.HIP_MOMENT: "hip", gait.KNEE_MOMENT: "knee", gait.ANKLE_MOMENT: "ankle"}
    for wearer in the_parts.wearers:  # each on its moment's joint of its servo's leg
        leg = the_parts.servos[wearer.servo].leg
        assert (
            model.actuator(wearer.actuator).trnid[0] == model.joint(leg + moved[wearer.moment]).id
        )
    for gauge in the_parts.gauges:
        assert gauge.component < model.sensor(gauge.sensor).dim[0]
    for joint in domain.trace(the_scenario).posed_joints():
        model.joint(joint)
    assert model.nuser_actuator == actuator.NUSER
    assert set(model.key(i).name for i in range(model.nkey)) <= {"home", "heel_strike", "seated"}


def test_the_treadmill_has_both_legs_with_their_soles_on_the_belt():
    _, model = built("treadmill-walk")
    belt = model.geom("belt")
    for prefix, _ in treadmill.SIDES:
        for name in LEG_BODIES:
            model.body(prefix + name)
        for name in ("heel", "toe"):
            sole = model.geom(prefix + name)
            assert sole.bodyid[0] == model.body(prefix + "foot").id
            assert sole.contype[0] & belt.conaffinity[0]  # they collide with the belt
        grf = model.sensor(prefix + "grf")
        assert grf.type[0] == mujoco.mjtSensor.mjSENS_CONTACT and grf.dim[0] == 3
        assert (grf.objid[0], grf.refid[0]) == (belt.id, model.body(prefix + "foot").id)
    assert model.body("pelvis").parentid[0] == 0 and model.joint("pelvis").type[0] == 2
    model.actuator("harness"), model.sensor("pelvis_height")
    # only the soles collide, and only with the belt
    colliding = {model.geom(g).name for g in range(model.ngeom) if model.geom_contype[g]}
    assert colliding == {p + s for p, _ in treadmill.SIDES for s in parts.SOLES}


def test_the_stand_holds_the_leg_without_soles():
    _, model = built("hip-gait")
    prefix = hip_exo.HIP.leg
    assert model.body(prefix + "thigh").parentid[0] == model.body("pelvis").id
    assert model.body("pelvis").parentid[0] == 0 and model.body_dofnum[model.body("pelvis").id] == 0
    names = {model.geom(g).name for g in range(model.ngeom)}
    assert not names & {prefix + sole for sole in parts.SOLES}
    assert not model.geom_contype.any() and not model.geom_conaffinity.any()  # nothing collides


@pytest.mark.parametrize("height", [1.75, 1.9])
def test_the_stand_and_both_treadmill_legs_are_the_same_leg(height):
    """The leg of one scenario on the stand and on each side of the treadmill: the same masses,
    inertias, centres of mass, segment lengths, joint axes and ranges, servos and hydraulics."""
    the_scenario = scenario.load(  # the stand's wearer: the stiff servos
        "treadmill-walk", [f"subject.height={height}", "wearer.joints=servo"]
    )
    stand = compiled(hip_exo.spec(the_scenario))
    walker = compiled(treadmill.spec(the_scenario))
    own = hip_exo.HIP.leg  # the prefix of the stand's leg's names
    for prefix, _ in treadmill.SIDES:
        for name in LEG_BODIES:
            one, other = stand.body(own + name), walker.body(prefix + name)
            np.testing.assert_array_equal(one.mass, other.mass)
            np.testing.assert_array_equal(one.inertia, other.inertia)
            np.testing.assert_array_equal(one.ipos, other.ipos)
            np.testing.assert_array_equal(one.iquat, other.iquat)
            if name == "exo_link":  # mirrored on the left leg
                mirror = [1.0, -1.0 if prefix == "left_" else 1.0, 1.0]
                np.testing.assert_array_equal(one.pos * mirror, other.pos)
            elif name != "thigh":  # the thigh: at the hip, either side of the pelvis
                np.testing.assert_array_equal(one.pos, other.pos)
        for name in LEG_JOINTS:
            one, other = stand.joint(own + name), walker.joint(prefix + name)
            np.testing.assert_array_equal(one.axis, other.axis)
            np.testing.assert_array_equal(one.range, other.range)
            for field in ("dof_armature", "dof_damping", "dof_frictionloss"):
                np.testing.assert_array_equal(
                    getattr(stand, field)[one.dofadr], getattr(walker, field)[other.dofadr]
                )
        for name in LEG_GEOMS:
            np.testing.assert_array_equal(
                stand.geom(own + name).size, walker.geom(prefix + name).size
            )
        for name in ("hip", "knee", "ankle", "wearer_hip"):
            one, other = stand.actuator(own + name), walker.actuator(prefix + name)
            np.testing.assert_array_equal(one.gainprm, other.gainprm)
            np.testing.assert_array_equal(one.biasprm[:2], other.biasprm[:2])
            np.testing.assert_array_equal(
                stand.actuator_user[one.id], walker.actuator_user[other.id]
            )
            np.testing.assert_array_equal(one.ctrlrange, other.ctrlrange)
    ankles = ((stand, own, 1.0), (walker, "left_", 3.0), (walker, "right_", 3.0))
    for model, prefix, ankle in ankles:
        assert damping_ratio(model, prefix + "knee") == pytest.approx(1.0, rel=1e-9)
        assert damping_ratio(model, prefix + "ankle") == pytest.approx(ankle, rel=1e-9)
    for prefix, _ in treadmill.SIDES:
        np.testing.assert_allclose(
            leg.leg_model(walker, prefix), leg.leg_model(stand, own), rtol=1e-12
        )


def test_the_left_and_right_exoskeleton_links_are_outside_their_thighs_in_two_colours():
    _, model = built("treadmill-walk")
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    for prefix, sign in (("left_", 1.0), ("right_", -1.0)):
        thigh = data.xpos[model.body(prefix + "thigh").id]
        link = data.xpos[model.body(prefix + "exo_link").id]
        assert sign * thigh[1] > 0 and sign * (link[1] - thigh[1]) > 0
        housing = data.geom_xpos[model.geom(prefix + "exo_housing").id]
        assert link[1] == pytest.approx(housing[1], abs=0.02)
    assert not np.array_equal(model.mat("left_exo").rgba, model.mat("right_exo").rgba)


def test_every_spec_a_domain_loads_is_sized_for_the_hydraulic_user_data():
    for domain in DOMAINS.values():
        model = compiled(parts.load_spec(domain.model_file, 1e-4))
        assert model.nuser_actuator == actuator.NUSER
