"""Matplotlib figures of rollouts and sweeps, written as PNG (atomically)."""

import math
import textwrap

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from exo.sim import metrics  # noqa: E402
from exo.tools import files  # noqa: E402

DPI = 110
TITLE_CHARACTERS = 95  # per line of a 9-point title on an 8-inch figure


def _title(axis, text):
    """A 9-point title wrapped to fit the figure's width."""
    axis.set_title(textwrap.fill(text, TITLE_CHARACTERS), fontsize=9)


def _save(figure, path):
    figure.tight_layout()
    with files.atomic_path(path) as temporary:
        figure.savefig(temporary, dpi=DPI, format="png")
    plt.close(figure)


def plot_rollout(rollout, scenario, path, title=None):
    """Hip angle with reference, estimate and late measurement; tracking error; load
    pressure against the supply limits; valve current against its saturation. With several
    hips, each hip's angle, error, pressure and current; with ground reactions in the trace
    (the treadmill), a panel of the feet's vertical forces."""
    t = rollout.column("t")
    hydraulics = scenario.plant.hydraulics
    suffixes = metrics.hip_suffixes(rollout)
    forces = [name for name in rollout.columns if name.startswith("grf_") and "_x_" not in name]
    figure, axes = plt.subplots(4 + bool(forces), 1, figsize=(8, 9 + 2 * bool(forces)), sharex=True)
    angle, error, pressure, current = axes[:4]
    degrees = 180 / math.pi
    single = len(suffixes) == 1
    for k, suffix in enumerate(suffixes):
        side = suffix.strip("_")
        colour = f"C{k}"
        angle.plot(t, rollout.column("theta_ref" + suffix) * degrees, "--", color="k" if single
                   else colour, lw=1.2 if single else 0.9, alpha=1 if single else 0.6,
                   label="reference" if single else f"reference {side}")  # fmt: skip
        angle.plot(t, rollout.column("theta" + suffix) * degrees, color=colour, lw=1.5,
                   label="hip angle" if single else f"{side} hip")  # fmt: skip
        if single:
            angle.plot(t, rollout.column("theta_hat") * degrees, "C1", lw=1, label="estimate")
            angle.plot(t, rollout.column("theta_measured") * degrees, "C2:", lw=1,
                       label="measured (late)")  # fmt: skip
        label = None if single else side
        theta_error = rollout.column("theta" + suffix) - rollout.column("theta_ref" + suffix)
        error.plot(t, theta_error * degrees, "C3" if single else colour, lw=1, label=label)
        pressure.plot(t, rollout.column("pressure" + suffix) / 1e6, "C4" if single else colour,
                      lw=1, label=label)  # fmt: skip
        current.plot(t, rollout.column("valve_current" + suffix), "C5" if single else colour,
                     lw=1, label=label)  # fmt: skip
    angle.set_ylabel("angle (deg)")
    angle.legend(loc="upper right", fontsize=8, ncol=2)
    error.axvline(scenario.metrics.start, color="0.6", lw=0.8, ls=":")
    error.set_ylabel("error (deg)")
    for limit in (hydraulics.supply_pressure, hydraulics.min_pressure):
        pressure.axhline(limit / 1e6, color="0.4", lw=0.8, ls="--")
    pressure.set_ylabel("load pressure (MPa)")
    for limit in (hydraulics.max_valve_current, -hydraulics.max_valve_current):
        current.axhline(limit, color="0.4", lw=0.8, ls="--")
    current.set_ylabel("valve current (V)")
    if not single:
        for axis in (error, pressure, current):
            axis.legend(loc="upper right", fontsize=8, ncol=2)
    if forces:
        ground = axes[4]
        for k, name in enumerate(forces):
            ground.plot(t, rollout.column(name), f"C{k}", lw=1, label=name.split("_")[-1])
        ground.set_ylabel("vertical ground\nreaction (N)")
        ground.legend(loc="upper right", fontsize=8, ncol=2)
    axes[-1].set_xlabel("time (s)")
    _title(angle, title or scenario.description)
    for axis in axes:
        axis.grid(alpha=0.3)
    _save(figure, path)


def plot_overlay(labelled_rollouts, path, title, column="theta", error=False):
    """Overlaid trajectories of one column (or of the tracking error) in degrees; of the
    first hip where there are several (the left on the treadmill)."""
    figure, axis = plt.subplots(figsize=(8, 4))
    degrees = 180 / math.pi
    reference_drawn = False
    for label, rollout in labelled_rollouts:
        suffix = metrics.hip_suffixes(rollout)[0]
        t = rollout.column("t")
        values = rollout.column(column + suffix)
        if error:
            values = values - rollout.column("theta_ref" + suffix)
        elif not reference_drawn:
            axis.plot(t, rollout.column("theta_ref" + suffix) * degrees, "k--", lw=1.2,
                      label="reference")  # fmt: skip
            reference_drawn = True
        axis.plot(t, values * degrees, lw=1, label=label)
    axis.set_xlabel("time (s)")
    axis.set_ylabel(("tracking error" if error else "hip angle") + " (deg)")
    _title(axis, title)
    axis.grid(alpha=0.3)
    axis.legend(fontsize=8, loc="upper right")
    _save(figure, path)


def plot_error_vs(series, path, title, x_label="delay (s)", y_label="RMS error (rad)"):
    """Error against a swept value (the paper's Fig. 7): ``series`` maps a label to
    (x values, y values); a log scale when the values span decades."""
    figure, axis = plt.subplots(figsize=(6, 4))
    positive = []
    for label, (x, y) in series.items():
        axis.plot(x, y, "o-", label=label)
        positive += [v for v in y if v is not None and v > 0]
    if positive and max(positive) / min(positive) > 100:
        axis.set_yscale("log")
    axis.set_xlabel(x_label)
    axis.set_ylabel(y_label)
    _title(axis, title)
    axis.grid(alpha=0.3, which="both")
    axis.legend(fontsize=8)
    _save(figure, path)


def plot_history(values, path):
    """Trial values in order, with the best so far (an optimisation history)."""
    figure, axis = plt.subplots(figsize=(7, 4))
    best = [min(values[: k + 1]) for k in range(len(values))]
    axis.plot(range(len(values)), values, "o", ms=4, alpha=0.6, label="trial")
    axis.plot(range(len(values)), best, "C3-", lw=1.5, label="best so far")
    if values and max(values) / max(min(values), 1e-12) > 30:
        axis.set_yscale("log")
    axis.set_xlabel("trial")
    axis.set_ylabel("objective (deg)")
    axis.set_title("optimisation history", fontsize=9)
    axis.grid(alpha=0.3, which="both")
    axis.legend(fontsize=8)
    _save(figure, path)


def plot_comparison(groups, path):
    """Bars of the RMS error with the default and the tuned gains, per condition; ``groups``
    maps a group name to (condition labels, default values, tuned values)."""
    figure, axes = plt.subplots(1, len(groups), figsize=(5 * len(groups), 4.5), squeeze=False)
    for axis, (name, (labels, default, tuned)) in zip(axes[0], groups.items(), strict=True):
        positions = range(len(labels))
        axis.bar([p - 0.2 for p in positions], default, 0.4, label="default gains")
        axis.bar([p + 0.2 for p in positions], tuned, 0.4, label="tuned gains")
        axis.set_xticks(list(positions))
        axis.set_xticklabels([label.replace(", ", "\n") for label in labels], fontsize=6)
        axis.set_ylabel("RMS hip error (deg)")
        axis.set_title(f"{name} conditions", fontsize=9)
        axis.grid(alpha=0.3, axis="y")
        axis.legend(fontsize=8)
    _save(figure, path)


def plot_identification(log, fitted, path, source):
    """The logged late angle (and pressure) against the identified plant's, and the error."""
    theta, pressure = fitted
    rows = 3 if log.pressure is not None else 2
    figure, axes = plt.subplots(rows, 1, figsize=(8, 2.3 * rows + 0.6), sharex=True)
    degrees = 180.0 / math.pi
    axes[0].plot(log.t, log.theta * degrees, "C7", lw=0.8, label="logged")
    axes[0].plot(log.t, theta * degrees, "C0--", lw=1, label="identified plant")
    axes[0].set_ylabel("late angle (deg)")
    axes[0].legend(fontsize=8, loc="upper right")
    _title(axes[0], f"{source}: logged against the identified plant, replaying the logged current")
    if log.pressure is not None:
        axes[1].plot(log.t, log.pressure / 1e6, "C7", lw=0.8, label="logged")
        axes[1].plot(log.t, pressure / 1e6, "C3--", lw=1, label="identified plant")
        axes[1].set_ylabel("late P_L (MPa)")
        axes[1].legend(fontsize=8, loc="upper right")
    axes[-1].plot(log.t, (theta - log.theta) * degrees, "C0", lw=0.8)
    axes[-1].set_ylabel("angle residual (deg)")
    axes[-1].set_xlabel("t (s)")
    for axis in axes:
        axis.grid(alpha=0.3)
    _save(figure, path)
