"""Throughput of the closed loop against bare MuJoCo, measured in one process.

On a scenario's plant (``hip-gait`` by default) at its timestep, medians over repeats:

    (a) bare mj_step through the closed loop's motion: every hydraulic actuator replaced by
        a plain motor fed the servo's recorded torque, the other actuators their recorded
        ctrl, no callbacks (the reference of the ratios)
    (b) the hydraulic actuator (native act_dyn) replaying the loop's recorded ctrl, valve
        currents included: the loop's motion to the last bit, without the controller
    (c) the full closed loop, Python path
    (d) the full closed loop, native path
    (e) the same with the two-chamber servo, against (a) and against
    (a') bare mj_step through (e)'s own motion on the two-chamber plant: its chamber
        gauges (two force-free actuators each, whose delayed sensors are the chamber
        transducers) fed their recorded ctrl, the hydraulic actuators plain motors as in (a)

and, for comparison with earlier releases, bare mj_step from rest with zero ctrl. (a), (a')
and (b) call mj_step from compiled code (:func:`exo.sim.native.replay_steps`); (c) to (e) are
``exo.sim.simulation`` runs with their set-up excluded. A reference from rest would time
another motion (a walker collapsing, its contacts not the loop's). Then the real-time
factor, batch throughput on one and on all cores (threads over the native loop, and
processes for comparison), the wall time of a 10 s ``exo run`` from a fresh process,
start-up included, and the start-up ratio: a 0.01 s ``exo run`` from a fresh process
against a fresh process that imports MuJoCo and loads the same model (the scenario's
resolved MJCF), medians of five of each, interleaved.
"""

import copy
import statistics
import subprocess
import sys
import tempfile
import time
from typing import NamedTuple

import mujoco
import numpy as np

from exo.physics.actuator import hydraulic_callback
from exo.sim import batch, loop, native, plant, scenario, simulation


def _median_rate(measure, repeats):
    return statistics.median(measure() for _ in range(repeats))


def _bare_model(the_scenario):
    """The scenario's plant with every hydraulic actuator replaced by a plain motor whose
    ctrl is its torque (N m), unlimited."""
    domain = plant.domain(the_scenario)
    spec = domain.spec(the_scenario)
    for servo in domain.parts(the_scenario).servos:
        motor = spec.actuator(servo.actuator)
        motor.dyntype = mujoco.mjtDyn.mjDYN_NONE
        motor.actdim = 0
        motor.actlimited = mujoco.mjtLimited.mjLIMITED_FALSE
        motor.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        motor.gainprm = [1.0] + [0.0] * 9
    return spec.compile()


class Recording(NamedTuple):
    """What the native closed loop did, step by step: what a replay needs."""

    start: mujoco.MjData  # the loop's data before the first step
    controls: np.ndarray  # [steps, nu]: ctrl as applied in each step
    torques: np.ndarray  # [steps, servos]: each hydraulic servo's torque in each step, N m
    valves: np.ndarray  # the servos' actuator (ctrl) indices
    positions: np.ndarray  # [steps, nq]: qpos after each step


def record(the_scenario, steps):
    """Run the native closed loop of ``the_scenario`` ``steps`` steps and keep its inputs."""
    closed = simulation.ClosedLoop(the_scenario, "native")
    model, data, cfg = closed.model, closed.data, closed.cfg
    start = copy.copy(data)
    controls = np.empty((steps, model.nu))
    positions = np.empty((steps, model.nq))
    activations = np.empty((steps, model.na))
    state = closed.state._replace(noise=closed.noise(steps))
    with hydraulic_callback(native.act_dyn()):
        done, _, _ = native.record_steps(
            model._address, data._address, data.qpos, data.qvel, data.act, data.ctrl,
            data.sensordata, data.time, 0, cfg, state, closed.log, 0, controls, positions,
            activations,
        )  # fmt: skip
    if done < steps:
        raise RuntimeError(f"the closed loop diverged at step {done}: nothing to replay")
    valves = cfg.layout.entries(loop.VALVE)
    pressures = activations[:, cfg.layout.entries(loop.PRESSURE_ACT)]
    torques = model.actuator_gainprm[valves, 0] * pressures  # the force, from the new P_L
    return Recording(start, controls, torques, valves, positions)


def replay_data(model, recording, bare):
    """The MjData and the ctrl per step that drive ``model`` through the recorded motion:
    the loop's own data and ctrl, or, ``bare``, the plain motors fed the servos' torques."""
    if not bare:
        return copy.copy(recording.start), recording.controls
    start, data = recording.start, mujoco.MjData(model)
    data.time, data.qpos[:], data.qvel[:] = start.time, start.qpos, start.qvel
    data.qacc_warmstart[:] = start.qacc_warmstart
    data.mocap_pos[:], data.mocap_quat[:] = start.mocap_pos, start.mocap_quat
    controls = recording.controls.copy()
    controls[:, recording.valves] = recording.torques
    return data, controls


def replay_steps_per_second(model, recording, bare):
    """(steps per second, the largest |qpos| deviation from the recorded loop's) of
    mj_step through the recorded motion (:func:`replay_data`)."""
    data, controls = replay_data(model, recording, bare)
    start = time.perf_counter()
    native.replay_steps(model, data, controls)
    rate = controls.shape[0] / (time.perf_counter() - start)
    return rate, float(np.abs(data.qpos - recording.positions[-1]).max())


def c_steps_per_second(model, steps):
    """Steps per second of mj_step(m, d, steps) from rest."""
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, 100)
    start = time.perf_counter()
    mujoco.mj_step(model, data, steps)
    return steps / (time.perf_counter() - start)


def loop_steps_per_second(the_scenario, backend):
    rollout = simulation.simulate(the_scenario, backend=backend)
    return rollout.steps / rollout.wall_time


def batch_steps_per_second(the_scenario, rollouts, workers, processes=False):
    """Aggregate steps per second of ``rollouts`` independent runs on ``workers``."""
    steps = rollouts * round(the_scenario.duration / the_scenario.timestep)
    scenarios = [the_scenario.model_copy(update={"seed": seed}) for seed in range(rollouts)]
    start = time.perf_counter()
    results = batch.run_batch(scenarios, workers=workers, processes=processes)
    failed = [r.error for r in results if r.error]
    if failed:
        raise RuntimeError(failed[0])
    return steps / (time.perf_counter() - start)


def rollout_wall_time(name="hip-gait", assignments=(), duration=10.0):
    """Wall time of ``exo run NAME --set duration=...`` in a fresh process, s."""
    settings = [arg for assignment in assignments for arg in ("--set", assignment)]
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "exo", "run", name, *settings, "--set",
             f"duration={duration}", "--out", f"{folder}/run"],
            check=True, capture_output=True,
        )  # fmt: skip
        return time.perf_counter() - start


def _process_wall_time(arguments):
    start = time.perf_counter()
    subprocess.run([sys.executable, *arguments], check=True, capture_output=True)
    return time.perf_counter() - start


def startup_wall_times(name="hip-gait", assignments=(), repeats=5):
    """(exo run of 0.01 s, import mujoco and load the model) wall times from fresh
    processes, s: medians of ``repeats`` of each, interleaved."""
    settings = [arg for assignment in assignments for arg in ("--set", assignment)]
    the_scenario = scenario.load(name, list(assignments))
    runs, loads = [], []
    with tempfile.TemporaryDirectory() as folder:
        model_file = f"{folder}/model.xml"
        with open(model_file, "w") as file:
            file.write(plant.domain(the_scenario).spec(the_scenario).to_xml())
        load = f"import mujoco; mujoco.MjModel.from_xml_path({model_file!r})"
        for repeat in range(repeats):
            run = ["-m", "exo", "run", name, *settings, "--set", "duration=0.01"]
            runs.append(_process_wall_time([*run, "--out", f"{folder}/run{repeat}"]))
            loads.append(_process_wall_time(["-c", load]))
    return statistics.median(runs), statistics.median(loads)


def measure(repeats=5, steps=100_000, workers=None, rollouts=None, name="hip-gait",
            assignments=()):  # fmt: skip
    """The benchmark's figures as a dict, on scenario ``name`` (with ``--set`` assignments).

    The single-thread rates are measured interleaved, one of each per repeat, so that the
    machine's load drifts alike over all of them; their medians and ratios are reported.
    """
    if not native.available():
        raise RuntimeError(f"the native path is unavailable: {native.UNAVAILABLE_REASON}")
    workers = batch.worker_count(workers)
    rollouts = rollouts or 4 * workers
    base = scenario.load(name, list(assignments))
    dt = base.timestep

    def variant(*more):
        return scenario.load(name, [*assignments, *more])

    run = variant(f"duration={steps * dt}")
    two_chamber = variant(f"duration={steps * dt}", "plant.hydraulics.servo_model=two-chamber")
    python_run = variant(f"duration={min(steps, 20_000) * dt}")
    bare_model = _bare_model(run)
    hydraulic_model = plant.plant_model(run)
    for servo in ("load-pressure", "two-chamber"):  # compile (or load) the loops untimed
        simulation.simulate(variant("duration=0.01", f"plant.hydraulics.servo_model={servo}"))
    recording = record(run, steps)
    bare_two_chamber_model = _bare_model(two_chamber)
    two_chamber_recording = record(two_chamber, steps)
    keys = ("bare", "bare_rest", "bare_two_chamber", "hydraulic", "python", "native",
            "two_chamber")  # fmt: skip
    rates = {key: [] for key in keys}
    for repeat in range(repeats):
        rate, bare_deviation = replay_steps_per_second(bare_model, recording, bare=True)
        rates["bare"].append(rate)
        rates["bare_rest"].append(c_steps_per_second(bare_model, steps))
        rate, _ = replay_steps_per_second(bare_two_chamber_model, two_chamber_recording, True)
        rates["bare_two_chamber"].append(rate)
        with hydraulic_callback(native.act_dyn()):
            rate, hydraulic_deviation = replay_steps_per_second(
                hydraulic_model, recording, bare=False
            )
            rates["hydraulic"].append(rate)
        if repeat < max(1, repeats // 2):
            rates["python"].append(loop_steps_per_second(python_run, "python"))
        rates["native"].append(loop_steps_per_second(run, "native"))
        rates["two_chamber"].append(loop_steps_per_second(two_chamber, "native"))
    median = {key: statistics.median(values) for key, values in rates.items()}
    bare = median["bare"]
    batch_run = variant(f"duration={min(base.duration, 2.2)}")
    one = _median_rate(lambda: batch_steps_per_second(batch_run, rollouts, 1), 3)
    every = _median_rate(lambda: batch_steps_per_second(batch_run, rollouts, workers), 3)
    processes = _median_rate(
        lambda: batch_steps_per_second(batch_run, rollouts, workers, processes=True), 3
    )
    startup = startup_wall_times(name, assignments)
    return {
        "scenario": name,
        "set": list(assignments),
        "timestep_s": dt,
        "steps_per_measure": steps,
        "repeats": repeats,
        "reference": "bare mj_step replaying the native closed loop's motion (plain motors "
        "fed the servos' recorded torques, the other actuators their recorded ctrl)",
        "bare_steps_per_s": bare,
        "bare_rest_steps_per_s": median["bare_rest"],
        "bare_two_chamber_steps_per_s": median["bare_two_chamber"],
        "bare_replay_final_qpos_deviation": bare_deviation,
        "hydraulic_replay_final_qpos_deviation": hydraulic_deviation,
        "hydraulic_steps_per_s": median["hydraulic"],
        "python_steps_per_s": median["python"],
        "native_steps_per_s": median["native"],
        "two_chamber_steps_per_s": median["two_chamber"],
        "bare_rest_ratio": median["bare_rest"] / bare,
        "hydraulic_ratio": median["hydraulic"] / bare,
        "python_ratio": median["python"] / bare,
        "native_ratio": median["native"] / bare,
        "two_chamber_ratio": median["two_chamber"] / bare,
        "two_chamber_own_ratio": median["two_chamber"] / median["bare_two_chamber"],
        "realtime_factor": median["native"] * dt,
        "batch_workers": workers,
        "batch_rollouts": rollouts,
        "batch_duration_s": batch_run.duration,
        "batch_steps_per_s_1": one,
        "batch_steps_per_s_all": every,
        "batch_scaling": every / one,
        "batch_processes_steps_per_s_all": processes,
        "rollout_10s_wall_s": rollout_wall_time(name, assignments),
        "startup_run_wall_s": startup[0],
        "startup_load_wall_s": startup[1],
        "startup_ratio": startup[0] / startup[1],
    }


def report(figures):
    """The figures as a table of text."""
    f = figures
    bare = f["bare_steps_per_s"]

    def rate(label, value, ratio=True):
        tail = f"   {value / bare:5.2f} of (a)" if ratio else ""
        return f"  {label:48s} {value:12,.0f} steps/s{tail}"

    return "\n".join(
        [
            f"{f['scenario']}, dt {f['timestep_s']:g} s, controller every step; medians of "
            f"{f['repeats']} x {f['steps_per_measure']:,} steps, interleaved",
            "  reference (a): mj_step replaying the closed loop's recorded motion, its final "
            f"qpos within {f['bare_replay_final_qpos_deviation']:.1e} of the loop's ((b): "
            f"{f['hydraulic_replay_final_qpos_deviation']:.1e})",
            rate("(a) bare mj_step, plain motors fed the loop's torques", bare, ratio=False),
            rate("(b) hydraulic actuator replaying the loop's ctrl", f["hydraulic_steps_per_s"]),
            rate("(c) closed loop, Python path", f["python_steps_per_s"]),
            rate("(d) closed loop, native path", f["native_steps_per_s"]),
            rate(
                "(a') bare mj_step, two-chamber plant, (e)'s motion",
                f["bare_two_chamber_steps_per_s"],
            ),
            rate("(e) closed loop, native, two-chamber servo", f["two_chamber_steps_per_s"])
            + f"   {f['two_chamber_own_ratio']:5.2f} of (a')",
            rate("    bare mj_step from rest, zero ctrl", f["bare_rest_steps_per_s"]),
            f"  {'real-time factor (native)':48s} {f['realtime_factor']:12.1f} x",
            f"  batch of {f['batch_rollouts']} rollouts ({f['batch_duration_s']:g} s each):",
            rate("    1 worker (threads)", f["batch_steps_per_s_1"], ratio=False),
            rate(
                f"    {f['batch_workers']} workers (threads)",
                f["batch_steps_per_s_all"],
                ratio=False,
            )
            + f"   scaling {f['batch_scaling']:.2f}x",
            rate(
                f"    {f['batch_workers']} workers (processes)",
                f["batch_processes_steps_per_s_all"],
                ratio=False,
            ),  # fmt: skip
            f"  {'10 s exo run, start-up included':48s} {f['rollout_10s_wall_s']:12.2f} s",
            f"  {'start-up: 0.01 s exo run':48s} {f['startup_run_wall_s']:12.2f} s   "
            f"{f['startup_ratio']:5.2f} of import mujoco + load the model "
            f"({f['startup_load_wall_s']:.2f} s)",
        ]
    )
