"""Cuffs that give (exo/sim/domains/cuffs.py): the strap's force against the relative motion
of the thigh and the exoskeleton's link measured in world coordinates, the parasitic force of
an offset hip axis against its closed form, the rigid leg against the trace the stand gave
before the leg was attached with a prefix, and the settings' validation."""

import math
import subprocess
import sys
import tomllib

import mujoco
import numpy as np
import pytest

from exo.sim import metrics, scenario, simulation
from exo.sim.domains import DOMAINS, cuffs, hip_exo

COMPLIANT = 'cuffs.kind="compliant"'
PREFIX = hip_exo.HIP.leg
# hip-gait (3 s, native) before the stand attached its leg: rows 250 and 999 of theta (rad),
# pressure (Pa), valve current (V) and the knee (rad)
RIGID_ROWS = {
    250: [0.40562458515870103, 717287.5346651813, -0.02238203161340758, 0.027050425704650025],
    999: [0.4029751291916123, -215349.70743974298, 0.13308560338179312, 0.8453822783838717],
}


def compiled(*assignments):
    the_scenario = scenario.load("hip-gait", list(assignments))
    return the_scenario, hip_exo.spec(the_scenario).compile()


def flexion(angle):
    """The rotation of a flexion by ``angle`` (rad) about the hip's axis (0, -1, 0)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])


def flexion_rate(angle):
    """d flexion / d angle."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[-s, 0.0, -c], [0.0, 0.0, 0.0], [c, 0.0, -s]])


def strain(model, data, on_thigh=False):
    """(across, along) of the cuff's centre (or, ``on_thigh``, of the thigh's point under it)
    relative to the cuff's rest point on the link, in the link's frame, m, from the bodies'
    world poses."""
    link, cuff = model.body(PREFIX + "exo_link").id, model.body(PREFIX + "exo_cuff").id
    point = data.xpos[cuff]
    if on_thigh:
        thigh = model.body(PREFIX + "thigh").id
        anchor = model.equality(PREFIX + "cuff").data[3:6]  # the thigh's point, its frame
        point = data.xpos[thigh] + data.xmat[thigh].reshape(3, 3) @ anchor
    rest = data.xpos[link] + data.xmat[link].reshape(3, 3) @ model.body_pos[cuff]
    relative = data.xmat[link].reshape(3, 3).T @ (point - rest)
    return relative[[0, 2]]


def gauge(model, data):
    """The cuff's logged force (across, along), N."""
    return np.array(
        [data.sensordata[model.sensor(f"{PREFIX}{s}_force").adr[0]] for s in cuffs.SLIDES]
    )


def test_rigid_cuffs_give_the_stands_trace_from_before():
    the_scenario = scenario.load("hip-gait", ["duration=1", 'cuffs.kind="rigid"'])
    rollout = simulation.simulate(the_scenario, backend="native")
    for row, expected in RIGID_ROWS.items():
        got = [rollout.column(c)[row] for c in ("theta", "pressure", "valve_current", "knee")]
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("name", ["hip-gait", "treadmill-walk"])
def test_compliant_cuffs_at_rest_are_the_rigid_leg_rebuilt(name):
    """Every body where the rigid leg has it, with the same mass and inertia."""
    rigid_scenario = scenario.load(name, [])
    the_domain = DOMAINS[rigid_scenario.domain]
    rigid = the_domain.spec(rigid_scenario).compile()
    strapped = the_domain.spec(scenario.load(name, [COMPLIANT])).compile()
    one, other = mujoco.MjData(rigid), mujoco.MjData(strapped)
    mujoco.mj_kinematics(rigid, one)
    mujoco.mj_kinematics(strapped, other)
    assert strapped.nbody == rigid.nbody
    for body in range(rigid.nbody):
        b = strapped.body(rigid.body(body).name).id
        np.testing.assert_allclose(one.xipos[body], other.xipos[b], atol=1e-15)
        np.testing.assert_allclose(one.xmat[body], other.xmat[b], atol=1e-15)
        assert rigid.body_mass[body] == strapped.body_mass[b]
        np.testing.assert_array_equal(rigid.body_inertia[body], strapped.body_inertia[b])


def test_compliant_cuffs_move_the_servo_to_the_exoskeleton_hinge():
    _, rigid = compiled()
    _, strapped = compiled(COMPLIANT)
    servo = cuffs.servo(hip_exo.HIP, scenario.load("hip-gait", [COMPLIANT]).cuffs)
    exo, hip = strapped.joint(servo.joint), strapped.joint(hip_exo.HIP.joint)
    assert strapped.actuator(servo.actuator).trnid[0] == exo.id
    assert strapped.sensor(servo.angle_sensor).objid[0] == exo.id
    assert strapped.dof_armature[exo.dofadr[0]] == rigid.dof_armature[hip.dofadr[0]]
    assert strapped.dof_damping[exo.dofadr[0]] == rigid.dof_damping[hip.dofadr[0]]
    assert strapped.dof_armature[hip.dofadr[0]] == strapped.dof_damping[hip.dofadr[0]] == 0.0


@pytest.mark.parametrize("seed", range(3))
def test_the_cuff_force_is_the_strap_on_the_thigh_link_motion(seed):
    settings = ("cuffs.stiffness=4500", "cuffs.damping=320", "cuffs.axis_offset_forward=0.02")
    _, model = compiled(COMPLIANT, *settings)
    data = mujoco.MjData(model)
    rng = np.random.default_rng(seed)
    data.qpos[:] = rng.uniform(-0.02, 0.02, model.nq) + [0.3, 0.1, 0.05, 0.25, 0.0, 0.0]
    data.qvel[:] = rng.uniform(-0.5, 0.5, model.nv)
    mujoco.mj_forward(model, data)
    h = 1e-7
    ahead, behind = mujoco.MjData(model), mujoco.MjData(model)
    for copy, sign in ((ahead, 1.0), (behind, -1.0)):
        copy.qpos[:] = data.qpos
        mujoco.mj_integratePos(model, copy.qpos, data.qvel, sign * h)
        mujoco.mj_kinematics(model, copy)
    rate = (strain(model, ahead) - strain(model, behind)) / (2 * h)
    stiffness, damping = 4500.0, 320.0
    expected = -stiffness * strain(model, data) - damping * rate
    np.testing.assert_allclose(gauge(model, data), expected, rtol=1e-6, atol=1e-6)


@pytest.mark.slow
def test_an_offset_hip_axis_strains_the_cuff_as_its_geometry_says():
    """Both hinges turned together through a slow flexion, the cuff free on its straps:
    the thigh's point moves off the link's by (I - R^T) o in the link's frame, o the
    exoskeleton axis' offset, so the strap pulls with -k (I - R^T) o - c d/dt[...]."""
    forward, up, k, c = 0.03, -0.02, 3000.0, 500.0
    _, model = compiled(
        COMPLIANT, f"cuffs.axis_offset_forward={forward}", f"cuffs.axis_offset_up={up}"
    )
    model.opt.gravity[:] = 0.0
    data = mujoco.MjData(model)
    hinges = [model.joint(j).qposadr[0] for j in (hip_exo.HIP.joint, PREFIX + cuffs.EXO_HIP)]
    dofs = [model.joint(j).dofadr[0] for j in (hip_exo.HIP.joint, PREFIX + cuffs.EXO_HIP)]
    offset = np.array([forward, 0.0, up])
    amplitude, frequency = 0.6, 0.5  # rad, Hz
    errors, peak = [], 0.0
    for step in range(int(2.0 / model.opt.timestep)):
        t = step * model.opt.timestep
        data.qpos[hinges] = amplitude * math.sin(2 * math.pi * frequency * t)
        data.qvel[dofs] = (
            amplitude * 2 * math.pi * frequency * math.cos(2 * math.pi * frequency * t)
        )
        mujoco.mj_step(model, data)
        if t > 1.0:  # the straps settled from the start
            mujoco.mj_forward(model, data)
            angle, speed = data.qpos[hinges[1]], data.qvel[dofs[1]]
            stretch = (np.eye(3) - flexion(angle).T) @ offset
            rate = -speed * flexion_rate(angle).T @ offset
            expected = -k * stretch[[0, 2]] - c * rate[[0, 2]]
            errors.append(gauge(model, data) - expected)
            np.testing.assert_allclose(strain(model, data, on_thigh=True), stretch[[0, 2]],
                                       atol=1e-4)  # fmt: skip
            peak = max(peak, np.abs(expected).max())
    assert peak > 20.0  # N: the offset strains the cuff
    assert np.abs(errors).max() < 0.01 * peak


def test_a_compliant_walk_logs_and_scores_each_cuff():
    assignments = [COMPLIANT, "duration=1.5", "metrics.start=0.5"]
    the_scenario = scenario.load("hip-gait", assignments)
    rollout = simulation.simulate(the_scenario)
    result = metrics.compute(rollout, the_scenario)
    scored = rollout.column("t") >= 0.5
    for column in cuffs.COLUMNS:
        force = rollout.column(column)[scored]
        assert result[f"peak_{column}_n"] == pytest.approx(np.abs(force).max())
        assert result[f"rms_{column}_n"] == pytest.approx(np.sqrt(np.mean(force**2)))
    posed = rollout.layout.posed_joints()
    assert posed[hip_exo.HIP.joint] == (cuffs.THIGH_ANGLE,) * 2  # the video poses the thigh
    assert PREFIX + cuffs.EXO_HIP in posed and not result["diverged"]
    rigid = scenario.load("hip-gait", ["duration=0.2"])
    assert not [key for key in metrics.compute(simulation.simulate(rigid), rigid) if "cuff" in key]


@pytest.mark.parametrize(
    ("assignment", "words"),
    [
        ("cuffs.stiffness=10", ("cuffs.stiffness", "100")),
        ("cuffs.damping=-1", ("cuffs.damping", "0")),
        ("cuffs.axis_offset_up=0.5", ("cuffs.axis_offset_up", "0.1")),
        ('cuffs.kind="soft"', ("cuffs.kind", "rigid", "compliant")),
    ],
)
def test_bad_cuff_settings_are_one_line_naming_the_key_and_range(assignment, words):
    with pytest.raises(scenario.ScenarioError) as error:
        scenario.load("hip-gait", [assignment])
    message = str(error.value)
    assert "\n" not in message and all(word in message for word in words)


def test_strap_keys_are_refused_on_rigid_cuffs():
    with pytest.raises(scenario.ScenarioError, match="applies to cuffs.kind compliant only"):
        scenario.load("hip-gait", ["cuffs.stiffness=5000"])
    saved = scenario.to_toml(scenario.load("hip-gait", [COMPLIANT, "cuffs.damping=80"]))
    assert scenario.validate(tomllib.loads(saved)).cuffs.damping == 80


def test_the_bench_refuses_cuffs_and_the_command_line_exits_with_one_line():
    with pytest.raises(scenario.ScenarioError, match="cuffs.kind"):
        scenario.load("paper-bench", [COMPLIANT])
    run = subprocess.run(
        [sys.executable, "-m", "exo", "show", "hip-gait", "--set", "cuffs.stiffness=1e7"],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert run.returncode != 0 and "Traceback" not in run.stderr
    assert "cuffs.stiffness" in run.stderr and len(run.stderr.strip().splitlines()) == 1
