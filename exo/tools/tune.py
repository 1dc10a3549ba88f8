"""Gain tuning with Optuna against realistic leg loading, on a local pool or a Dask cluster.

A trial sets the controller's keys of the search space and runs every condition (the
product of ``--condition`` grids, e.g. delays x leg masses) as one batch. Its value is the
mean over the conditions of

    RMS hip error (deg, strides after the first)
    + w_pressure * fraction of time P_L is at its limits
    + w_saturation * fraction of time the valve current saturates
    + w_chattering * total variation of the valve current (V/s)
    + w_diverged if the run diverged or failed

The study lives in ``DIR/study.journal`` (or a database URL), so an interrupted study
resumes without repeating finished trials and several drivers can share it. The defaults
are enqueued as the first trial, by name (a user attr), so a resume queues them again when
that trial was interrupted; trials are asked and told one after another, so a seed gives
the same study on a local pool and on Dask.

Outputs: ``best.toml`` (the base scenario with the best gains, for ``exo run``),
``trials.csv``, ``history.png``, ``comparison.png`` (default against tuned gains on the
tuning and the held-out conditions) and ``summary.json``.
"""

import dataclasses
import json
import math
import os
import pathlib
import socket
import sys
import time
from collections.abc import Mapping
from typing import NamedTuple

import tomli_w

from exo.core import dotted, held_signals
from exo.sim import batch, metrics, scenario, simulation
from exo.tools import files, params, sweep, tables
from exo.tools.progress import bar as progress_bar

DEFAULT_SPACE = {
    "controller.smc.lambda1": (400.0, 10000.0, True),
    "controller.smc.lambda2": (20.0, 300.0, True),
    "controller.smc.reaching_gain": (20.0, 1000.0, True),
    "controller.smc.switching_gain": (10.0, 2000.0, True),
    "controller.smc.boundary_layer": (0.2, 20.0, True),
    "controller.smc.pressure_drop_floor": (1e-6, 0.05, True),
    "controller.observer.gain_delay_product": (0.1, 1.2, False),
    "controller.observer.delay_ratio": (0.8, 1.2, False),
}
DEFAULT_CONDITIONS = ("sensor.delay=0.2,0.8,1.5", "plant.leg_mass_scale=0.8,1.2")
DEFAULT_HOLDOUT = ("sensor.delay=0.5,1.0", "plant.leg_mass_scale=0.9,1.1")
DEFAULT_WEIGHTS = {"pressure": 0.5, "saturation": 1.0, "chattering": 1e-4, "diverged": 100.0}


def default_range(key):
    """The default search space's Range of ``key``, or None when it has none."""
    return params.Range(key, *DEFAULT_SPACE[key]) if key in DEFAULT_SPACE else None


MAX_CORNERS = 64  # a larger space's corners are checked on a sample of this many
INNER_POINTS = 16  # inner points of the search space checked before the first trial


def search_space(texts, base_raw):
    """The Ranges of ``--param`` texts (a bare KEY of the default space takes its range; no
    texts: the default space), checked by :func:`check_space`."""
    tuned = scenario.validate(base_raw)
    space = params.parse_all(texts, default_range) or [
        params.Range(key, *bounds)
        for key, bounds in DEFAULT_SPACE.items()
        if scenario.applies(key, tuned)  # the observer's with the observer-SMC only
    ]
    check_space(space, base_raw)
    return space


def space_points(space, seed=0):
    """Points ({key: value}) to check a search space at: its corners (a seeded sample of
    MAX_CORNERS of them in a larger space), its centre and INNER_POINTS seeded inner points
    (drawn on each key's scale, log or linear)."""
    import itertools

    import numpy as np

    random = np.random.default_rng(seed)
    n = len(space)
    if 2**n <= MAX_CORNERS:
        corners = list(itertools.product((0, 1), repeat=n))
    else:
        corners = [tuple(row) for row in random.integers(0, 2, size=(MAX_CORNERS, n))]
    fractions = [*corners, (0.5,) * n, *random.uniform(0, 1, size=(INNER_POINTS, n))]

    def at(p, u):
        if p.log:
            return float(math.exp(math.log(p.low) + u * (math.log(p.high) - math.log(p.low))))
        return float(p.low + u * (p.high - p.low))

    return [{p.key: at(p, u) for p, u in zip(space, point, strict=True)} for point in fractions]


def check_space(space, base_raw):
    """Refuse a search space with a point that is not a valid scenario, in one line naming
    the key and the point, before any trial runs (a study whose sampler asks for such a
    point could never finish); a bound outside its key's range is named as such."""
    for p in space:
        for bound in (p.low, p.high):
            try:
                scenario.validate(scenario.apply_assignments(base_raw, [f"{p.key}={bound!r}"]))
            except scenario.ScenarioError as error:
                raise scenario.ScenarioError(
                    f"--param {p.key}={p.low:g}:{p.high:g}: the bound {bound:g} is outside the "
                    f"key's range ({error})"
                ) from None
    for point in space_points(space):
        try:
            scenario.validate(scenario.apply_assignments(base_raw, _assignments(point)))
        except scenario.ScenarioError as error:
            where = ", ".join(f"{key}={value:.6g}" for key, value in point.items())
            key = next((k for k in point if k in str(error)), next(iter(point)))
            raise scenario.ScenarioError(
                f"--param {key}: the search space holds invalid points, e.g. {where} ({error})"
            ) from None


@dataclasses.dataclass(frozen=True)
class Study:
    """A study as asked for: the scenario (a built-in name or a .toml) with ``--set``
    assignments, the ``--param`` texts of the search space (none: DEFAULT_SPACE), the
    condition grids every trial runs and the held-out ones, the objective's weights (any
    left out: DEFAULT_WEIGHTS), the trials in total, the sampler and its seed, local
    workers or a Dask scheduler's address, the Optuna storage URL (None: a journal file
    in ``out``), and the output folder."""

    scenario: str
    trials: int
    out: str | pathlib.Path
    assignments: tuple[str, ...] = ()
    params: tuple[str, ...] = ()
    conditions: tuple[str, ...] = DEFAULT_CONDITIONS
    holdout: tuple[str, ...] = DEFAULT_HOLDOUT
    weights: Mapping[str, float] = dataclasses.field(default_factory=dict)
    seed: int = 0
    sampler: str = "tpe"
    workers: int | None = None
    dask: str | None = None
    storage: str | None = None
    resume: bool = False
    force: bool = False
    progress: bool = True  # a progress bar on stderr (when it is a terminal)

    def __post_init__(self):
        object.__setattr__(self, "weights", {**DEFAULT_WEIGHTS, **self.weights})


class Conditions(NamedTuple):
    """Conditions to run: raw scenario dicts and their labels ('sensor.delay=0.2, ...')."""

    raws: list
    labels: list


@dataclasses.dataclass(frozen=True)
class Plan:
    """A Study resolved and checked: the scenario as loaded (``base_raw``), with its
    assignments (``tuned_raw``), the search space and the conditions."""

    base_raw: dict
    assignments: tuple[str, ...]
    tuned_raw: dict
    space: list
    tuning: Conditions
    holdout: Conditions
    description: str


def applicable(grids, defaults, tuned):
    """The condition grids as given, or of the default grids those whose key applies to the
    scenario ``tuned`` (the bench has no leg)."""
    if tuple(grids) != tuple(defaults):
        return list(grids)
    return [grid for grid in grids if scenario.applies(grid.partition("=")[0], tuned)]


def plan(study):
    """The Plan of ``study``; raises ScenarioError naming a bad key, bound or grid."""
    base_raw = scenario.load_raw(study.scenario)
    tuned_raw = scenario.apply_assignments(base_raw, list(study.assignments))
    tuned = scenario.validate(tuned_raw)
    space = search_space(study.params, tuned_raw)
    grids = applicable(study.conditions, DEFAULT_CONDITIONS, tuned)
    held_out = applicable(study.holdout, DEFAULT_HOLDOUT, tuned)
    tuning = condition_raws(base_raw, study.assignments, grids)
    holdout = (
        condition_raws(base_raw, study.assignments, held_out) if held_out else Conditions([], [])
    )
    description = scenario.validate(base_raw).description
    return Plan(base_raw, tuple(study.assignments), tuned_raw, space, tuning, holdout, description)


def objective(scores, weights):
    """One condition's contribution to the trial value (deg)."""
    if scores is None or scores["diverged"] or scores["rms_error_deg"] is None:
        return weights["diverged"]
    return (
        scores["rms_error_deg"]
        + weights["pressure"] * scores["pressure_limit_fraction"]
        + weights["saturation"] * scores["valve_saturation_fraction"]
        + weights["chattering"] * scores["valve_total_variation_per_s"]
    )


def run_conditions(raws):
    """Simulate scenario dicts one after another (on a Dask worker); for each, (metrics,
    None), or (None, why it failed)."""
    results = []
    for raw in raws:
        try:
            the_scenario = scenario.validate(raw)
            scores = metrics.compute(simulation.simulate(the_scenario), the_scenario)
            results.append((scores, None))
        except Exception as failure:  # noqa: BLE001 - reported, the trial is marked FAIL
            results.append((None, batch.one_line(failure)))
    return results


class LocalPool:
    """Conditions as one batch on this machine's cores."""

    def __init__(self, workers=None):
        self.workers = batch.worker_count(workers)

    def map(self, raws):
        """(metrics, None) or (None, why it failed) per condition."""
        results = batch.run_batch([scenario.validate(raw) for raw in raws], workers=self.workers)
        return [(r.metrics, r.error) for r in results]

    def close(self):
        pass


class DaskPool:
    """Conditions as Dask tasks on a distributed cluster, through Dask's own client: one
    task per worker, each running its share of the conditions."""

    def __init__(self, address, timeout_s=20):
        from distributed import Client

        try:
            self.client = Client(address, timeout=timeout_s)
        except (OSError, TimeoutError, ValueError) as error:
            reason = str(error).splitlines()[0] if str(error) else type(error).__name__
            raise scenario.ScenarioError(
                f"--dask: no Dask scheduler answers at '{address}' ({reason})"
            ) from None

    def map(self, raws):
        """(metrics, None) or (None, why it failed) per condition; a task that fails (a
        lost worker) fails its share of the conditions."""
        workers = max(1, len(self.client.scheduler_info(n_workers=-1)["workers"]))
        shares = [list(range(k, len(raws), workers)) for k in range(min(workers, len(raws)))]
        futures = [
            self.client.submit(run_conditions, [raws[i] for i in share], pure=False)
            for share in shares
        ]
        results = [None] * len(raws)
        for share, future in zip(shares, futures, strict=True):
            try:
                outcomes = future.result()
            except Exception as failure:  # noqa: BLE001 - a lost worker or task
                outcomes = [(None, f"Dask task failed: {batch.one_line(failure)}")] * len(share)
            for index, outcome in zip(share, outcomes, strict=True):
                results[index] = outcome
        return results

    def close(self):
        self.client.close()


def condition_raws(base_raw, assignments, grids):
    """The Conditions of the product of ``grids`` on the scenario with ``assignments``."""
    combos = sweep.combinations([sweep.parse_grid(g) for g in grids])
    raws = [scenario.apply_assignments(base_raw, [*assignments, *combo]) for combo in combos]
    for raw in raws:
        scenario.validate(raw)
    return Conditions(raws, [", ".join(combo) for combo in combos])


def evaluate(pool, raws, weights, point):
    """(trial value, per-condition metrics, failure) of the parameter set ``point`` ({key:
    value}) over the condition raws; the value is None and ``failure`` says why when a
    condition could not run."""
    trial_raws = [scenario.apply_assignments(raw, _assignments(point)) for raw in raws]
    outcomes = pool.map(trial_raws)
    scores = [outcome[0] for outcome in outcomes]
    failures = [outcome[1] for outcome in outcomes if outcome[1] is not None]
    if failures:
        return None, scores, failures[0]
    return sum(objective(s, weights) for s in scores) / len(scores), scores, None


def _assignments(point):
    return [f"{key}={value!r}" for key, value in point.items()]


def _default_params(raw, space):
    """The scenario's own values of the space's keys, or None when one is outside its range."""
    tree = scenario.validate(raw).model_dump()
    values = {p.key: float(dotted.lookup(tree, p.key)) for p in space}
    inside = all(p.low <= values[p.key] <= p.high for p in space)
    return values if inside else None


def sampler(name, seed, completed):
    """The Optuna sampler that asks for the trial after ``completed`` finished ones: seeded
    from (seed, completed), so a resumed study asks what an uninterrupted one would."""
    import optuna

    trial_seed = (seed * 1_000_003 + completed) % 2**32  # numpy's seeds are 32-bit
    if name == "cmaes":
        return optuna.samplers.CmaEsSampler(seed=trial_seed, warn_independent_sampling=False)
    return optuna.samplers.TPESampler(seed=trial_seed, multivariate=True)


def _check_storage(url):
    """Refuse an Optuna storage URL that cannot be opened, in one line."""
    import optuna

    try:
        optuna.storages.get_storage(url)
    except Exception as error:  # noqa: BLE001 - any dialect, driver or connection failure
        reason = (str(error).strip().splitlines() or [type(error).__name__])[0]
        raise scenario.ScenarioError(f"--storage '{url}' cannot be opened: {reason}") from None


def _study(storage, name, signature, resume, force, shared):
    """The study ``name`` in ``storage``: new, or (``resume``) the stored one, which must
    have been made with the same ``signature``; ``force`` deletes a stored one first. Its
    trials left RUNNING are marked FAIL as interrupted, but where the storage is ``shared``
    (other drivers may be running on it) only those whose driver is known to be gone."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    stored = name in optuna.study.get_all_study_names(storage)
    if stored and force:
        optuna.delete_study(study_name=name, storage=storage)
        stored = False
    if stored and not resume:
        raise scenario.ScenarioError(
            f"the storage already holds the study '{name}': pass --resume to continue it or "
            "--force to start anew"
        )
    if resume and not stored:
        raise scenario.ScenarioError(f"--resume: no study '{name}' to continue")
    study = optuna.create_study(
        study_name=name, storage=storage, direction="minimize", load_if_exists=True
    )
    signature = json.loads(json.dumps(signature))
    if stored:
        made_with = study.user_attrs.get("signature", {})
        for key, value in signature.items():
            if made_with.get(key) != value:
                raise scenario.ScenarioError(
                    f"--resume: the stored study '{name}' was made with a different {key}; use "
                    "another --out or --storage, or --force to start anew"
                )
    else:
        study.set_user_attr("signature", signature)
    for stale in study.get_trials(states=(optuna.trial.TrialState.RUNNING,)):
        if shared and _driver_alive(stale.user_attrs.get(DRIVER)):
            continue  # another driver's trial in progress
        study._storage.set_trial_user_attr(stale._trial_id, INTERRUPTED, True)
        study.tell(stale.number, state=optuna.trial.TrialState.FAIL)  # interrupted earlier
    return study


def _distributions(space):
    import optuna

    return {p.key: optuna.distributions.FloatDistribution(p.low, p.high, log=p.log) for p in space}


def _write_outputs(out, trials, the_plan):
    """best.toml and trials.csv from the Optuna study's ``trials`` so far; returns the best
    trial (None before the first completes)."""
    import optuna

    out = pathlib.Path(out)
    complete = [t for t in trials if t.state == optuna.trial.TrialState.COMPLETE]
    if not complete:
        return None
    best = min(complete, key=lambda t: t.value)
    raw = scenario.apply_assignments(
        the_plan.base_raw, [*the_plan.assignments, *_assignments(best.params)]
    )
    raw["description"] = (
        f"{the_plan.description} [tuned: exo tune, trial {best.number}, value {best.value:.4g}]"
    )
    scenario.validate(raw)
    files.write_text(out / "best.toml", tomli_w.dumps(raw))
    keys = [p.key for p in the_plan.space]
    rms_columns = [f"rms_deg[{label}]" for label in the_plan.tuning.labels]
    rows = []
    for t in trials:
        rms = t.user_attrs.get("rms_deg", [""] * len(rms_columns))
        rows.append(
            {"trial": t.number, "state": t.state.name, "value": t.value}
            | {key: t.params.get(key) for key in keys}
            | dict(zip(rms_columns, rms, strict=True))
        )
    tables.write_table(rows, ["trial", "state", "value", *keys, *rms_columns], out / "trials.csv")
    return best


TUNE_OUTPUTS = ("best.toml", "trials.csv", "history.png", "comparison.png", "summary.json",
                "study.journal*")  # fmt: skip


def run(study):
    """Run the Study ``study``; returns the summary dict. See the module docstring."""
    the_plan = plan(study)
    if study.storage is not None:
        _check_storage(study.storage)
    signature = {
        "scenario": the_plan.tuned_raw, "conditions": list(study.conditions), "search space": [
            [p.key, p.low, p.high, p.log] for p in the_plan.space], "objective": study.weights,
        "sampler": study.sampler, "seed": study.seed,
    }  # fmt: skip
    pool = DaskPool(study.dask) if study.dask else LocalPool(study.workers)
    try:
        with files.claim(
            study.out, study.force, TUNE_OUTPUTS, keep=study.resume, resumable=True
        ) as out:
            from optuna.storages import JournalStorage

            journal = out / "study.journal"
            if study.resume and study.storage is None and not journal.is_file():
                raise scenario.ScenarioError(f"--resume: '{out}' holds no study to continue")
            if study.storage is None and journal.is_file():
                mend_journal(journal)
                # the claim excludes every other driver: a lock left is a killed one's
                pathlib.Path(f"{journal}.lock").unlink(missing_ok=True)
            url = study.storage or JournalStorage(_journal_backend(journal))
            stored = _study(url, f"exo-tune-{study.scenario}", signature, study.resume,
                            study.force, shared=study.storage is not None)  # fmt: skip
            return _optimise(study, the_plan, stored, pool, out)
    finally:
        pool.close()


def _journal_backend(journal):
    """Optuna's journal file backend, each append made whole: SIGINT and SIGTERM are held
    back while its lock file is held and a record written, so Ctrl-C leaves neither a
    stale lock (which a resume would wait out) nor a torn record."""
    from optuna.storages.journal import JournalFileBackend

    class Journal(JournalFileBackend):
        def append_logs(self, logs):
            with held_signals.held():
                super().append_logs(logs)

    return Journal(str(journal))


def mend_journal(journal):
    """Check a study journal (one JSON record a line) before Optuna reads it: a torn last
    record (a write cut short by a full disk or a kill) is cut away with a one-line notice,
    so a resume appends after the last whole record; anything else unreadable is refused."""
    data = journal.read_bytes()
    lines = data.split(b"\n")  # the last item: what follows the last newline ("" if none)
    whole = 0
    for number, line in enumerate(lines, start=1):
        last = number == len(lines)
        if last and not line:
            return
        try:
            record = json.loads(line.decode("utf-8"))
            readable = isinstance(record, dict) and not last
        except (UnicodeDecodeError, json.JSONDecodeError):
            readable = False
        if readable:
            whole += len(line) + 1
            continue
        torn = number >= len(lines) - 1 and whole > 0 and line.startswith(b"{")
        if not torn:
            raise scenario.ScenarioError(
                f"--resume: '{journal}' is not a readable study journal (record {number}); "
                "use another --out, or --force to start anew"
            )
        with open(journal, "r+b") as handle:
            handle.truncate(whole)
        print(f"exo: notice: '{journal}': dropped its torn last record ({len(data) - whole} "
              "bytes, a write cut short); resuming from the records before it",
              file=sys.stderr)  # fmt: skip
        return


DEFAULTS_TRIAL = "defaults"  # the user attr naming the trial of the scenario's own values
DRIVER = "driver"  # the user attr of the host and process id that asked for a trial


def _this_driver():
    return {"host": socket.gethostname(), "pid": os.getpid()}


def _driver_alive(driver):
    """Whether the driver a trial's DRIVER attr names may still be running: true unless it
    ran on this host and its process is gone (one on another host cannot be checked, nor
    a trial asked for a moment ago, its driver not yet recorded)."""
    if not isinstance(driver, dict) or driver.get("host") != socket.gethostname():
        return True
    try:
        os.kill(int(driver["pid"]), 0)
    except ProcessLookupError:
        return False
    except (OSError, KeyError, TypeError, ValueError):
        return True
    return True


INTERRUPTED = "interrupted"  # the user attr of a trial a killed or interrupted driver left


def _queue_defaults(stored, defaults):
    """Queue the trial of the scenario's own values unless the study holds it already (or a
    genuine failure of it): by name, so a trial 0 interrupted before it finished is run
    again on resume."""
    import optuna

    for t in stored.get_trials(deepcopy=False):
        if t.user_attrs.get(DEFAULTS_TRIAL) and not (
            t.state == optuna.trial.TrialState.FAIL and t.user_attrs.get(INTERRUPTED)
        ):
            return
    stored.enqueue_trial(defaults, user_attrs={DEFAULTS_TRIAL: True})


def _optimise(study, the_plan, stored, pool, out):
    """Run the trials the Optuna study ``stored`` still lacks, then compare the best
    against the defaults; writes every output and returns the summary."""
    import optuna

    complete = optuna.trial.TrialState.COMPLETE
    defaults = _default_params(the_plan.tuned_raw, the_plan.space)
    if defaults is not None:
        _queue_defaults(stored, defaults)
    started = time.perf_counter()
    done, new = _ask_and_tell(study, the_plan, stored, pool, out)
    elapsed = time.perf_counter() - started
    best = _write_outputs(out, stored.get_trials(), the_plan)
    if best is None:
        raise scenario.ScenarioError("no trial of the study completed: every one failed")
    from exo.tools import plots

    values = [t.value for t in stored.get_trials(states=(complete,))]
    plots.plot_history(values, out / "history.png")
    summary, bars = _compare(pool, the_plan, study.weights, best, defaults)
    plots.plot_comparison(bars, out / "comparison.png")
    summary.update(
        trials=done, new_trials=new, trials_per_second=new / elapsed if new else None,
        best_params=best.params, seed=study.seed, sampler=study.sampler,
        executor=f"dask {study.dask}" if study.dask else f"local, {pool.workers} workers",
        weights=study.weights,
    )  # fmt: skip
    files.write_json(out / "summary.json", summary)
    return summary


def _ask_and_tell(study, the_plan, stored, pool, out):
    """Ask, evaluate and tell trials one after another until ``study.trials`` completed,
    the outputs rewritten after each; returns (trials completed, of them new)."""
    import optuna

    def completed():  # by every driver of the study
        return len(stored.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,)))

    done = completed()
    new = 0
    bar = progress_bar(study.trials, done, unit="trial") if study.progress else None
    distributions = _distributions(the_plan.space)
    try:
        while done < study.trials:
            stored.sampler = sampler(study.sampler, study.seed, done)
            trial = stored.ask(distributions)
            trial.set_user_attr(DRIVER, _this_driver())
            value, scores, failure = evaluate(
                pool, the_plan.tuning.raws, study.weights, trial.params
            )
            try:
                with files.together():  # the trial told and the outputs written
                    if failure is not None:
                        stored.tell(trial, state=optuna.trial.TrialState.FAIL)
                        print(f"exo: trial {trial.number} failed ({failure}); marked FAIL, not "
                              "given to the sampler", file=sys.stderr)  # fmt: skip
                        continue
                    trial.set_user_attr(
                        "rms_deg", [None if s is None else s["rms_error_deg"] for s in scores]
                    )
                    stored.tell(trial, value)
                    new += 1
                    _write_outputs(out, stored.get_trials(), the_plan)
            except optuna.exceptions.UpdateFinishedTrialError:
                print(f"exo: notice: trial {trial.number} was closed by another driver of the "
                      "study meanwhile; its result is dropped", file=sys.stderr)  # fmt: skip
            finally:
                done = completed()
            if bar is not None and done > bar.n:
                bar.update(min(done, study.trials) - bar.n)
                bar.set_postfix_str(f"best {stored.best_value:.4g}")
    finally:
        if bar is not None:
            bar.close()
    return done, new


def _compare(pool, the_plan, weights, best, defaults):
    """Default against tuned gains on the tuning and held-out conditions: (summary dict,
    the bars of the comparison plot)."""
    result = {"best_value": best.value}
    bars = {}
    for group, conditions in (("tuning", the_plan.tuning), ("holdout", the_plan.holdout)):
        if not conditions.raws:
            continue
        tuned = evaluate(pool, conditions.raws, weights, best.params)[1]
        default = evaluate(pool, conditions.raws, weights, defaults or {})[1]
        tuned_rms = [_rms(s) for s in tuned]
        default_rms = [_rms(s) for s in default]
        result[group] = {
            "conditions": conditions.labels,
            "default_rms_deg": default_rms,
            "tuned_rms_deg": tuned_rms,
            "default_mean_rms_deg": _mean(default_rms),
            "tuned_mean_rms_deg": _mean(tuned_rms),
            "rms_reduction": 1 - _mean(tuned_rms) / _mean(default_rms)
            if _mean(default_rms)
            else None,
        }
        bars[group] = (conditions.labels, default_rms, tuned_rms)
    return result, bars


def _rms(scores):
    return (
        math.nan if scores is None or scores["rms_error_deg"] is None else scores["rms_error_deg"]
    )


def _mean(values):
    return sum(values) / len(values) if values else math.nan
