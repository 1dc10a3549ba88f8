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
are enqueued as the first trial; trials are asked and told one after another, so a seed
gives the same study on a local pool and on Dask.

Outputs: ``best.toml`` (the base scenario with the best gains, for ``exo run``),
``trials.csv``, ``history.png``, ``comparison.png`` (default against tuned gains on the
tuning and the held-out conditions) and ``summary.json``.
"""

import csv
import dataclasses
import json
import math
import pathlib
import sys
import time

import tomli_w

from exo.sim import batch, metrics, scenario, simulation
from exo.tools import files, sweep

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


@dataclasses.dataclass(frozen=True)
class Parameter:
    """One dimension of the search space."""

    key: str
    low: float
    high: float
    log: bool


def parse_parameter(text):
    """A Parameter from 'KEY=LOW:HIGH' or 'KEY=LOW:HIGH:log'."""
    key, sep, bounds = text.partition("=")
    parts = bounds.split(":")
    if not sep or len(parts) not in (2, 3) or (len(parts) == 3 and parts[2] != "log"):
        raise scenario.ScenarioError(f"--param expects KEY=LOW:HIGH[:log], got '{text}'")
    try:
        low, high = float(parts[0]), float(parts[1])
    except ValueError:
        raise scenario.ScenarioError(
            f"--param {key}: bounds must be numbers, got '{bounds}'"
        ) from None
    if not (math.isfinite(low) and math.isfinite(high)):
        raise scenario.ScenarioError(f"--param {key}: bounds must be finite, got '{bounds}'")
    return Parameter(key.strip(), low, high, len(parts) == 3)


def search_space(texts, base_raw):
    """The Parameters of ``--param`` texts (the default space when none), checked: bounds
    ordered, log bounds positive, and every key a valid scenario key at both bounds."""
    tuned = scenario.validate(base_raw)
    space = [parse_parameter(t) for t in texts] or [
        Parameter(key, low, high, log)
        for key, (low, high, log) in DEFAULT_SPACE.items()
        if scenario.applies(key, tuned)  # the observer's with the observer-SMC only
    ]
    for parameter in space:
        if not parameter.low < parameter.high:
            raise scenario.ScenarioError(
                f"search space '{parameter.key}': lower bound {parameter.low:g} is not below "
                f"the upper bound {parameter.high:g}"
            )
        if parameter.log and parameter.low <= 0:
            raise scenario.ScenarioError(
                f"search space '{parameter.key}': a log range needs a positive lower bound"
            )
        for bound in (parameter.low, parameter.high):
            scenario.validate(scenario.apply_assignments(base_raw, [f"{parameter.key}={bound!r}"]))
    return space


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
    """The raw scenario dicts of every condition, and their labels."""
    combos = sweep.combinations([sweep.parse_grid(g) for g in grids])
    raws = [scenario.apply_assignments(base_raw, [*assignments, *combo]) for combo in combos]
    for raw in raws:
        scenario.validate(raw)
    return raws, [", ".join(combo) for combo in combos]


def evaluate(pool, raws, weights, params):
    """(trial value, per-condition metrics, failure) of a parameter set over the condition
    raws; the value is None and ``failure`` says why when a condition could not run."""
    trial_raws = [scenario.apply_assignments(raw, _assignments(params)) for raw in raws]
    outcomes = pool.map(trial_raws)
    scores = [outcome[0] for outcome in outcomes]
    failures = [outcome[1] for outcome in outcomes if outcome[1] is not None]
    if failures:
        return None, scores, failures[0]
    return sum(objective(s, weights) for s in scores) / len(scores), scores, None


def _assignments(params):
    return [f"{key}={value!r}" for key, value in params.items()]


def _default_params(base_raw, space):
    resolved = scenario.validate(base_raw)
    values = {p.key: float(sweep.value_of(resolved, p.key)) for p in space}
    inside = all(p.low <= values[p.key] <= p.high for p in space)
    return values if inside else None


def sampler(name, seed, completed):
    """The Optuna sampler that asks for the trial after ``completed`` finished ones: seeded
    from (seed, completed), so a resumed study asks what an uninterrupted one would."""
    import optuna

    trial_seed = seed * 1_000_003 + completed
    if name == "cmaes":
        return optuna.samplers.CmaEsSampler(seed=trial_seed, warn_independent_sampling=False)
    return optuna.samplers.TPESampler(seed=trial_seed, multivariate=True)


def _study(storage, name, signature, resume, force):
    """The study ``name`` in ``storage``: new, or (``resume``) the stored one, which must
    have been made with the same ``signature``; ``force`` deletes a stored one first."""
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
                    f"--resume: the stored study '{name}' was made with another {key}; use "
                    "another --out or --storage, or --force to start anew"
                )
    else:
        study.set_user_attr("signature", signature)
    for stale in study.get_trials(states=(optuna.trial.TrialState.RUNNING,)):
        study.tell(stale.number, state=optuna.trial.TrialState.FAIL)  # interrupted earlier
    return study


def _distributions(space):
    import optuna

    return {p.key: optuna.distributions.FloatDistribution(p.low, p.high, log=p.log) for p in space}


def _write_outputs(out, study, space, base_raw, assignments, labels, description):
    """best.toml and trials.csv from the study so far; returns the best trial."""
    import optuna

    out = pathlib.Path(out)
    complete = [t for t in study.get_trials() if t.state == optuna.trial.TrialState.COMPLETE]
    if not complete:
        return None
    best = min(complete, key=lambda t: t.value)
    raw = scenario.apply_assignments(base_raw, [*assignments, *_assignments(best.params)])
    raw["description"] = (
        f"{description} [tuned: exo tune, trial {best.number}, value {best.value:.4g}]"
    )
    scenario.validate(raw)
    files.write_text(out / "best.toml", tomli_w.dumps(raw))
    columns = [
        "trial",
        "state",
        "value",
        *[p.key for p in space],
        *[f"rms_deg[{label}]" for label in labels],
    ]
    with (
        files.atomic_path(out / "trials.csv") as temporary,
        open(temporary, "w", newline="") as handle,
    ):
        writer = csv.writer(handle)
        writer.writerow(columns)
        for t in study.get_trials():
            rms = t.user_attrs.get("rms_deg", [""] * len(labels))
            writer.writerow(
                [t.number, t.state.name, t.value, *[t.params.get(p.key) for p in space], *rms]
            )
    return best


TUNE_OUTPUTS = ("best.toml", "trials.csv", "history.png", "comparison.png", "summary.json",
                "study.journal*")  # fmt: skip


def run(name, trials, out, assignments=(), params=(), conditions=DEFAULT_CONDITIONS,
        holdout=DEFAULT_HOLDOUT, weights=None, workers=None, dask=None, seed=0,
        sampler="tpe", storage=None, resume=False, force=False, progress=True):  # fmt: skip
    """Tune; returns the summary dict. See the module docstring."""
    weights = {**DEFAULT_WEIGHTS, **(weights or {})}
    base_raw = scenario.load_raw(name)
    tuned_raw = scenario.apply_assignments(base_raw, list(assignments))
    tuned = scenario.validate(tuned_raw)
    if conditions is DEFAULT_CONDITIONS:  # the default grids that apply (the bench has no leg)
        conditions = [g for g in conditions if scenario.applies(g.partition("=")[0], tuned)]
    if holdout is DEFAULT_HOLDOUT:
        holdout = [g for g in holdout if scenario.applies(g.partition("=")[0], tuned)]
    space = search_space(params, tuned_raw)
    raws, labels = condition_raws(base_raw, assignments, conditions)
    holdout_raws, holdout_labels = (
        condition_raws(base_raw, assignments, holdout) if holdout else ([], [])
    )
    description = scenario.validate(base_raw).description
    signature = {
        "scenario": tuned_raw, "conditions": list(conditions), "search space": [
            [p.key, p.low, p.high, p.log] for p in space], "objective": weights,
        "sampler": sampler, "seed": seed,
    }  # fmt: skip
    pool = DaskPool(dask) if dask else LocalPool(workers)
    try:
        with files.claim(out, force, TUNE_OUTPUTS, keep=resume) as out:
            from optuna.storages import JournalStorage
            from optuna.storages.journal import JournalFileBackend

            journal = out / "study.journal"
            if resume and storage is None and not journal.is_file():
                raise scenario.ScenarioError(f"--resume: '{out}' holds no study to continue")
            url = storage or JournalStorage(JournalFileBackend(str(journal)))
            study = _study(url, f"exo-tune-{name}", signature, resume, force)
            return _optimise(
                study, pool, trials, out, space, raws, labels, holdout_raws, holdout_labels,
                weights, base_raw, assignments, description, seed, sampler, dask, progress,
            )  # fmt: skip
    finally:
        pool.close()


def _optimise(study, pool, trials, out, space, raws, labels, holdout_raws, holdout_labels,
              weights, base_raw, assignments, description, seed, sampler_name, dask,
              progress):  # fmt: skip
    import optuna

    complete = optuna.trial.TrialState.COMPLETE
    done = len(study.get_trials(states=(complete,)))
    defaults = _default_params(scenario.apply_assignments(base_raw, list(assignments)), space)
    if defaults is not None and not study.trials:
        study.enqueue_trial(defaults)
    bar = _progress_bar(trials, done) if progress else None
    distributions = _distributions(space)
    started = time.perf_counter()
    new = 0
    try:
        while done < trials:
            study.sampler = sampler(sampler_name, seed, done)
            trial = study.ask(distributions)
            value, scores, failure = evaluate(pool, raws, weights, trial.params)
            with files.together():  # the trial told and the outputs written
                if failure is not None:
                    study.tell(trial, state=optuna.trial.TrialState.FAIL)
                    print(f"exo: trial {trial.number} failed ({failure}); marked FAIL, not "
                          "given to the sampler", file=sys.stderr)  # fmt: skip
                    continue
                trial.set_user_attr(
                    "rms_deg", [None if s is None else s["rms_error_deg"] for s in scores]
                )
                study.tell(trial, value)
                done += 1
                new += 1
                _write_outputs(out, study, space, base_raw, assignments, labels, description)
            if bar is not None:
                bar.update(1)
                bar.set_postfix_str(f"best {study.best_value:.4g}")
    finally:
        if bar is not None:
            bar.close()
    elapsed = time.perf_counter() - started
    best = _write_outputs(out, study, space, base_raw, assignments, labels, description)
    if best is None:
        raise scenario.ScenarioError("no trial of the study completed: every one failed")
    from exo.tools import plots

    plots.plot_history([t.value for t in study.get_trials(states=(complete,))], out / "history.png")
    summary = _compare(
        pool, out, raws, labels, holdout_raws, holdout_labels, weights, best, defaults
    )
    summary.update(
        trials=done, new_trials=new, trials_per_second=new / elapsed if new else None,
        best_params=best.params, seed=seed, sampler=sampler_name,
        executor=f"dask {dask}" if dask else f"local, {pool.workers} workers",
        weights=weights,
    )  # fmt: skip
    files.write_json(out / "summary.json", summary)
    return summary


def _compare(pool, out, raws, labels, holdout_raws, holdout_labels, weights, best, defaults):
    """Default against tuned gains on the tuning and held-out conditions."""
    from exo.tools import plots

    result = {"best_value": best.value}
    groups = [("tuning", raws, labels), ("holdout", holdout_raws, holdout_labels)]
    bars = {}
    for group, group_raws, group_labels in groups:
        if not group_raws:
            continue
        tuned = evaluate(pool, group_raws, weights, best.params)[1]
        default = evaluate(pool, group_raws, weights, defaults or {})[1]
        tuned_rms = [_rms(s) for s in tuned]
        default_rms = [_rms(s) for s in default]
        result[group] = {
            "conditions": group_labels,
            "default_rms_deg": default_rms,
            "tuned_rms_deg": tuned_rms,
            "default_mean_rms_deg": _mean(default_rms),
            "tuned_mean_rms_deg": _mean(tuned_rms),
            "rms_reduction": 1 - _mean(tuned_rms) / _mean(default_rms)
            if _mean(default_rms)
            else None,
        }
        bars[group] = (group_labels, default_rms, tuned_rms)
    plots.plot_comparison(bars, pathlib.Path(out) / "comparison.png")
    return result


def _rms(scores):
    return (
        math.nan if scores is None or scores["rms_error_deg"] is None else scores["rms_error_deg"]
    )


def _mean(values):
    return sum(values) / len(values) if values else math.nan


def _progress_bar(total, done):
    from tqdm import tqdm

    return tqdm(total=total, initial=done, unit="trial", file=sys.stderr, dynamic_ncols=True)
