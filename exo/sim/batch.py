"""Many independent rollouts on every core.

With the native path each rollout runs in a thread of its own: the compiled loop releases
the GIL and MuJoCo's act_dyn callback is a C function, so threads scale with the cores and
share one process (no start-up per worker). Without numba, rollouts run in processes. A
rollout that fails or diverges is recorded as such and does not stop the others; every
rollout builds its own model, data and controller state, so nothing carries over.
"""

import concurrent.futures
import dataclasses
import os
import signal
import threading

from exo.sim import metrics, native, simulation
from exo.sim import scenario as scenario_module


class Cancelled(Exception):
    """The batch was asked to stop."""


@dataclasses.dataclass
class RunResult:
    """What became of one rollout of a batch."""

    index: int
    scenario: object  # the Scenario, or None when it did not validate
    metrics: dict | None
    rollout: object  # the Rollout when kept, else None
    error: str | None  # why it failed

    @property
    def status(self):
        if self.error is not None:
            return "failed"
        return "diverged" if self.metrics["diverged"] else "ok"


def one_line(failure, limit=300):
    """An exception as one line of at most ``limit`` characters."""
    text = " ".join(f"{type(failure).__name__}: {failure}".split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def worker_count(requested=None):
    """Workers to use: ``requested`` (at least 1), or every core this process may run on."""
    if requested is not None:
        if int(requested) < 1:
            raise scenario_module.ScenarioError(f"--workers must be at least 1, got {requested}")
        return int(requested)
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def run_one(the_scenario, backend, keep_rollout, stop=None):
    """Simulate one scenario; returns (metrics, rollout or None)."""

    def progress(_steps):
        if stop is not None and stop.is_set():
            raise Cancelled()

    rollout = simulation.simulate(the_scenario, backend=backend, progress=progress)
    return metrics.compute(rollout, the_scenario), (rollout if keep_rollout else None)


def _run_in_process(raw, backend, keep_rollout):
    return run_one(scenario_module.validate(raw), backend, keep_rollout)


def _ignore_interrupts():
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C


def uses_threads(backend="auto"):
    """True when the batch runs in threads (native path), False for processes."""
    return backend != "python" and native.available()


def run_batch(scenarios, workers=None, backend="auto", keep_rollouts=False, on_result=None,
              processes=False):  # fmt: skip
    """Run every scenario (a Scenario, an Exception saying why it is invalid, or None to
    skip it); in processes when ``processes`` or when the native path is unavailable, else
    in threads.

    ``on_result(result)`` is called in the calling thread as each one finishes. Returns the
    RunResults in order of the input. On KeyboardInterrupt the rollouts under way stop,
    the finished ones are kept, and the interrupt is raised again.
    """
    results = [None] * len(scenarios)
    threads = uses_threads(backend) and not processes
    stop = threading.Event()
    if threads:
        executor = concurrent.futures.ThreadPoolExecutor(worker_count(workers))
    else:
        executor = concurrent.futures.ProcessPoolExecutor(
            worker_count(workers), initializer=_ignore_interrupts
        )
    pending = {}
    for index, item in enumerate(scenarios):
        if item is None:
            continue
        if isinstance(item, Exception):
            results[index] = RunResult(index, None, None, None, str(item))
            if on_result is not None:
                on_result(results[index])
            continue
        if threads:
            future = executor.submit(run_one, item, "native", keep_rollouts, stop)
        else:
            future = executor.submit(
                _run_in_process, scenario_module.to_raw(item, derived=True), backend,
                keep_rollouts,
            )  # fmt: skip
        pending[future] = (index, item)
    try:
        for future in concurrent.futures.as_completed(pending):
            index, item = pending[future]
            try:
                scores, rollout = future.result()
                results[index] = RunResult(index, item, scores, rollout, None)
            except Exception as failure:  # noqa: BLE001 - recorded, the batch goes on
                results[index] = RunResult(index, item, None, None, one_line(failure))
            if on_result is not None:
                on_result(results[index])
    except KeyboardInterrupt:
        stop.set()
        executor.shutdown(wait=True, cancel_futures=True)
        raise
    executor.shutdown(wait=True)
    return results
