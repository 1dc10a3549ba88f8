"""What the native path promises besides speed: buffers sized from the delay, no
allocation per step, batches that reset every rollout, and a Python fallback."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from exo.sim import batch, native, scenario, simulation

needs_numba = pytest.mark.skipif(not native.available(), reason="numba unavailable")


def test_delay_buffers_are_sized_from_the_delay():
    loop = simulation.ClosedLoop(scenario.load("hip-gait", ["sensor.delay=1.5", "duration=0.01"]))
    samples = loop.model.sensor_history[:, 0]
    assert list(samples) == [15002, 15002, 15002]  # 1.5 s at 10 kHz, and two to spare
    assert loop.state.controllers[0].history.size == 15002
    short = simulation.ClosedLoop(scenario.load("hip-gait", ["sensor.delay=0.2", "duration=0.01"]))
    assert list(short.model.sensor_history[:, 0]) == [2002, 2002, 2002]
    none = simulation.ClosedLoop(scenario.load("hip-gait", ["sensor.delay=0", "duration=0.01"]))
    assert list(none.model.sensor_history[:, 0]) == [0, 0, 0]


@pytest.mark.slow
@needs_numba
@pytest.mark.parametrize("learning", ["none", "stride"])
def test_the_compiled_loop_allocates_nothing_per_step(learning):
    settings = ["duration=0.5", f"controller.learning.kind={learning}",
                "controller.learning.start=0", "reference.stride_time=0.31",
                "reference.ramp_time=0.01", "sensor.delay=0.01"]  # learnt at 0.32 s  # fmt: skip
    code = (
        "from numba.core.runtime import rtsys\n"
        "from exo.sim import scenario, simulation\n"
        f"loop = simulation.ClosedLoop(scenario.load('hip-gait', {settings!r}), 'native')\n"
        "loop.run()\n"
        "counts = []\n"
        "for steps in (1000, 5000):  # one call into the loop each\n"
        "    loop.reset(); loop.steps = steps\n"
        "    before = rtsys.get_allocation_stats().alloc\n"
        "    loop.run()\n"
        "    counts.append(rtsys.get_allocation_stats().alloc - before)\n"
        "print(*counts)\n"
    )
    environment = dict(os.environ, NUMBA_NRT_STATS="1")
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=environment
    )
    assert result.returncode == 0, result.stderr
    short, long = (int(n) for n in result.stdout.split())
    assert long == short  # five times the steps (and a stride learnt), not one allocation more


@needs_numba
def test_a_threaded_batch_resets_every_rollout():
    the_scenario = scenario.load("hip-gait", ["duration=1.2", "sensor.noise.angle=1e-4"])
    alone = simulation.simulate(the_scenario).trace
    results = batch.run_batch([the_scenario] * 4, workers=2, keep_rollouts=True)
    assert batch.uses_threads()
    for result in results:
        np.testing.assert_array_equal(result.rollout.trace, alone)


def fresh_python(code):
    """``code`` run in a fresh interpreter, which must succeed; the CompletedProcess."""
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    return result


@pytest.mark.slow
def test_without_numba_the_python_path_runs_and_says_so_once():
    code = (
        "import sys; sys.modules['numba'] = None\n"
        "from exo.sim import scenario, simulation\n"
        "s = scenario.load('paper-bench', ['duration=0.35'])  # long enough to want native\n"
        "a = simulation.simulate(s); b = simulation.simulate(s)\n"
        "print(a.backend, b.backend)\n"
    )
    result = fresh_python(code)
    assert result.stdout.split() == ["python", "python"]
    assert result.stderr.count("native path unavailable") == 1


@pytest.mark.slow
@needs_numba
def test_auto_runs_a_short_run_in_python_without_importing_numba_and_a_long_one_native():
    code = (
        "import sys\n"
        "from exo.sim import scenario, simulation\n"
        "short = simulation.simulate(scenario.load('hip-gait', ['duration=0.01']))\n"
        "print(short.backend, 'numba' in sys.modules)\n"
        "long = simulation.ClosedLoop(scenario.load('hip-gait', ['duration=0.3']))\n"
        "print(long.backend, 'numba' in sys.modules)\n"
    )
    assert fresh_python(code).stdout.split() == ["python", "False", "native", "True"]
    assert simulation.NATIVE_MIN_STEPS == 3000  # 0.3 s at 0.1 ms is the first native run


@pytest.mark.slow
@needs_numba
def test_bench_json_has_the_promised_figures():
    result = subprocess.run(
        [sys.executable, "-m", "exo", "bench", "--json", "--repeats", "1", "--steps", "5000",
         "--workers", "1"],
        capture_output=True, text=True,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    figures = json.loads(result.stdout)
    for key in ("bare_steps_per_s", "python_steps_per_s", "native_steps_per_s", "native_ratio",
                "bare_two_chamber_steps_per_s", "two_chamber_own_ratio",
                "realtime_factor", "batch_scaling", "startup_ratio"):  # fmt: skip
        assert figures[key] > 0
    assert figures["native_ratio"] == pytest.approx(
        figures["native_steps_per_s"] / figures["bare_steps_per_s"]
    )
    assert figures["two_chamber_own_ratio"] == pytest.approx(
        figures["two_chamber_steps_per_s"] / figures["bare_two_chamber_steps_per_s"]
    )


@needs_numba
def test_borrowed_arrays_are_the_originals_without_their_reference_counts():
    import numba

    from exo.sim.native import _borrowed

    @numba.njit
    def scale_borrowed(nested, factor):
        inner, (angles, counts) = _borrowed(nested)
        for k in range(angles.size):
            angles[k] *= factor
            counts[k] += 1
        inner[1, 0] = angles.sum()
        return inner.sum()

    inner = np.arange(6.0).reshape(3, 2)
    angles, counts = np.array([1.0, -2.0, 3.0]), np.zeros(3, dtype=np.int64)
    for _ in range(1000):  # a borrowed array freed by the compiled code would crash here
        total = scale_borrowed((inner, (angles, counts)), 0.5)
    assert counts.tolist() == [1000, 1000, 1000]  # written through to the caller's arrays
    np.testing.assert_array_equal(angles, np.array([1.0, -2.0, 3.0]) * 0.5**1000)
    assert inner[1, 0] == angles.sum()
    assert total == inner.sum()


@needs_numba
@pytest.mark.parametrize("name", ["hip-gait", "treadmill-walk"])
def test_the_bench_reference_replays_the_closed_loops_motion_to_the_last_bit(name):
    from exo.physics.actuator import hydraulic_callback
    from exo.sim import plant
    from exo.tools import benchmark

    run = scenario.load(name, ["duration=0.05"])
    recording = benchmark.record(run, 500)
    loop = simulation.ClosedLoop(run, "native")
    loop.advance(500)
    np.testing.assert_array_equal(recording.positions[-1], loop.data.qpos)
    bare = benchmark._bare_model(run)
    assert bare.na == plant.plant_model(run).na - recording.torques.shape[1]  # no servo states
    _, deviation = benchmark.replay_steps_per_second(bare, recording, bare=True)
    assert deviation == 0.0  # plain motors fed the servos' torques move exactly as the loop
    with hydraulic_callback(native.act_dyn()):
        _, deviation = benchmark.replay_steps_per_second(
            plant.plant_model(run), recording, bare=False
        )
    assert deviation == 0.0


GUARDED_SCAN = """
import ctypes, mmap, sys
import numpy as np
from exo.sim import native
page = mmap.PAGESIZE
region = mmap.mmap(-1, 2 * page)
start = ctypes.addressof(ctypes.c_char.from_buffer(region))
libc = ctypes.CDLL(None, use_errno=True)
libc.mprotect.argtypes = (ctypes.c_void_p, ctypes.c_size_t, ctypes.c_int)
assert libc.mprotect(start + page, page, 0) == 0  # the page after the struct: PROT_NONE
struct = start + page - 64  # a 64-byte struct ending where the mapping's readable part ends
words = np.frombuffer(region, np.uint64, count=8, offset=page - 64)
words[6] = 0xDEADBEEF  # its pointer field, 48 bytes in
print(native._pointer_offset(struct, 0xDEADBEEF))
"""


@pytest.mark.skipif(sys.platform == "win32", reason="mprotect")
def test_the_struct_scan_never_reads_past_the_structs_last_page():
    """The pointer scan behind the native path's struct offsets, on a struct that ends
    where readable memory ends (a guard page after it): it finds the field and reads no
    byte of the guard page (in a process of its own: a read past the struct kills it)."""
    result = subprocess.run(
        [sys.executable, "-c", GUARDED_SCAN], capture_output=True, text=True, check=False
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "48"
