"""Throughput of the closed loop against bare MuJoCo, measured in one process.

On the ``hip-gait`` leg at its timestep, medians over repeats:

    (a) bare mj_step, the hydraulic actuator replaced by a plain motor, no callbacks
    (b) the hydraulic actuator (native act_dyn) with zero valve current
    (c) the full closed loop, Python path
    (d) the full closed loop, native path

(a) and (b) step in C (``mj_step(m, d, n)``); (c) and (d) are ``exo.simulation`` runs
with their set-up excluded. Then the real-time factor of hip-gait, batch throughput on one
and on all cores (threads over the native loop, and processes for comparison), and the
wall time of a 10 s ``exo run hip-gait`` from a fresh process, start-up included.
"""

import statistics
import subprocess
import sys
import tempfile
import time

import mujoco

from exo import batch, native, plant, scenario, simulation
from exo.actuator import hydraulic_callback


def _median_rate(measure, repeats):
    return statistics.median(measure() for _ in range(repeats))


def _bare_model(the_scenario):
    """The scenario's plant with every hydraulic actuator replaced by a plain motor."""
    domain = plant.domain(the_scenario)
    spec = domain.spec(the_scenario)
    for hip in domain.model_parts(the_scenario).hips:
        motor = spec.actuator(hip.actuator)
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


def rollout_wall_time(duration=10.0):
    """Wall time of ``exo run hip-gait --set duration=...`` in a fresh process, s."""
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "exo", "run", "hip-gait", "--set", f"duration={duration}",
             "--out", f"{folder}/run"],
            check=True, capture_output=True,
        )  # fmt: skip
        return time.perf_counter() - start


def measure(repeats=5, steps=100_000, workers=None, rollouts=None):
    """The benchmark's figures as a dict."""
    if not native.available():
        raise RuntimeError(f"the native path is unavailable: {native.UNAVAILABLE_REASON}")
    workers = batch.worker_count(workers)
    rollouts = rollouts or 4 * workers
    dt = scenario.load("hip-gait").timestep
    gait = scenario.load("hip-gait", [f"duration={steps * dt}"])
    python_gait = scenario.load("hip-gait", [f"duration={min(steps, 20_000) * dt}"])
    bare_model = _bare_model(gait)
    hydraulic_model = plant.plant_model(gait)
    simulation.simulate(scenario.load("hip-gait", ["duration=0.01"]))  # warm the caches

    bare = _median_rate(lambda: c_steps_per_second(bare_model, steps), repeats)
    with hydraulic_callback(native.act_dyn()):
        hydraulic = _median_rate(lambda: c_steps_per_second(hydraulic_model, steps), repeats)
    python = _median_rate(
        lambda: loop_steps_per_second(python_gait, "python"), max(1, repeats // 2)
    )
    compiled = _median_rate(lambda: loop_steps_per_second(gait, "native"), repeats)
    batch_gait = scenario.load("hip-gait", ["duration=2.2"])
    one = _median_rate(lambda: batch_steps_per_second(batch_gait, rollouts, 1), 3)
    every = _median_rate(lambda: batch_steps_per_second(batch_gait, rollouts, workers), 3)
    processes = _median_rate(
        lambda: batch_steps_per_second(batch_gait, rollouts, workers, processes=True), 3
    )
    return {
        "timestep_s": dt,
        "steps_per_measure": steps,
        "repeats": repeats,
        "bare_steps_per_s": bare,
        "hydraulic_steps_per_s": hydraulic,
        "python_steps_per_s": python,
        "native_steps_per_s": compiled,
        "hydraulic_ratio": hydraulic / bare,
        "python_ratio": python / bare,
        "native_ratio": compiled / bare,
        "realtime_factor": compiled * dt,
        "batch_workers": workers,
        "batch_rollouts": rollouts,
        "batch_steps_per_s_1": one,
        "batch_steps_per_s_all": every,
        "batch_scaling": every / one,
        "batch_processes_steps_per_s_all": processes,
        "rollout_10s_wall_s": rollout_wall_time(),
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
            f"hip-gait leg, dt {f['timestep_s']:g} s, controller every step; medians of "
            f"{f['repeats']} x {f['steps_per_measure']:,} steps",
            rate("(a) bare mj_step, plain motor, no callbacks", bare, ratio=False),
            rate("(b) hydraulic actuator, zero current (native)", f["hydraulic_steps_per_s"]),
            rate("(c) closed loop, Python path", f["python_steps_per_s"]),
            rate("(d) closed loop, native path", f["native_steps_per_s"]),
            f"  {'real-time factor of hip-gait (native)':48s} {f['realtime_factor']:12.1f} x",
            f"  batch of {f['batch_rollouts']} hip-gait rollouts (2.2 s each):",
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
            f"  {'10 s exo run hip-gait, start-up included':48s} {f['rollout_10s_wall_s']:12.2f} s",
        ]
    )
