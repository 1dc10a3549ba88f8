"""Throughput of the closed loop against bare MuJoCo, measured in one process.

On a scenario's plant (``hip-gait`` by default) at its timestep, medians over repeats:

    (a) bare mj_step, every hydraulic actuator replaced by a plain motor, no callbacks
    (b) the hydraulic actuator (native act_dyn) with zero valve current
    (c) the full closed loop, Python path
    (d) the full closed loop, native path
    (e) the same with the two-chamber servo

(a) and (b) step in C (``mj_step(m, d, n)``); (c) to (e) are ``exo.sim.simulation`` runs
with their set-up excluded. Then the real-time factor, batch throughput on one and on all
cores (threads over the native loop, and processes for comparison), and the wall time of a
10 s ``exo run`` from a fresh process, start-up included.
"""

import statistics
import subprocess
import sys
import tempfile
import time

import mujoco

from exo.physics.actuator import hydraulic_callback
from exo.sim import batch, native, plant, scenario, simulation


def _median_rate(measure, repeats):
    return statistics.median(measure() for _ in range(repeats))


def _bare_model(the_scenario):
    """The scenario's plant with every hydraulic actuator replaced by a plain motor."""
    domain = plant.domain(the_scenario)
    spec = domain.spec(the_scenario)
    for servo in domain.parts(the_scenario).servos:
        motor = spec.actuator(servo.actuator)
        motor.dyntype = mujoco.mjtDyn.mjDYN_NONE
        motor.actdim = 0
        motor.actlimited = mujoco.mjtLimited.mjLIMITED_FALSE
        motor.gainprm = [1.0] + [0.0] * 9
    return spec.compile()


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
    rates = {key: [] for key in ("bare", "hydraulic", "python", "native", "two_chamber")}
    for repeat in range(repeats):
        rates["bare"].append(c_steps_per_second(bare_model, steps))
        with hydraulic_callback(native.act_dyn()):
            rates["hydraulic"].append(c_steps_per_second(hydraulic_model, steps))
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
    return {
        "scenario": name,
        "set": list(assignments),
        "timestep_s": dt,
        "steps_per_measure": steps,
        "repeats": repeats,
        "bare_steps_per_s": bare,
        "hydraulic_steps_per_s": median["hydraulic"],
        "python_steps_per_s": median["python"],
        "native_steps_per_s": median["native"],
        "two_chamber_steps_per_s": median["two_chamber"],
        "hydraulic_ratio": median["hydraulic"] / bare,
        "python_ratio": median["python"] / bare,
        "native_ratio": median["native"] / bare,
        "two_chamber_ratio": median["two_chamber"] / bare,
        "realtime_factor": median["native"] * dt,
        "batch_workers": workers,
        "batch_rollouts": rollouts,
        "batch_duration_s": batch_run.duration,
        "batch_steps_per_s_1": one,
        "batch_steps_per_s_all": every,
        "batch_scaling": every / one,
        "batch_processes_steps_per_s_all": processes,
        "rollout_10s_wall_s": rollout_wall_time(name, assignments),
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
            rate("(a) bare mj_step, plain motor, no callbacks", bare, ratio=False),
            rate("(b) hydraulic actuator, zero current (native)", f["hydraulic_steps_per_s"]),
            rate("(c) closed loop, Python path", f["python_steps_per_s"]),
            rate("(d) closed loop, native path", f["native_steps_per_s"]),
            rate("(e) closed loop, native, two-chamber servo", f["two_chamber_steps_per_s"]),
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
        ]
    )
