"""Matplotlib figures of rollouts and sweeps, written as PNG (atomically)."""

import math
import textwrap

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from exo.tools import files  # noqa: E402

DPI = 110
TITLE_CHARACTERS = 95  # per line of a 9-point title on an 8-inch figure


def _title(axis, text):
    """A 9-point title wrapped to fit the figure's width."""
    axis.set_title(textwrap.fill(text, TITLE_CHARACTERS), fontsize=9)


def _legend(axis, **options):
    """A legend beside the axes, right of the data, so it never covers a curve."""
    axis.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, fontsize=8,
                **options)  # fmt: skip


def _save(figure, path):
    figure.tight_layout()
    with files.atomic_path(path) as temporary:
        figure.savefig(temporary, dpi=DPI, format="png", bbox_inches="tight")
    plt.close(figure)


def plot_rollout(rollout, scenario, path, title=None):
    """The servo's joint angle with reference, estimate and late measurement; tracking
    error; load pressure against the supply limits; valve current against its saturation.
    With several servos, each one's angle, error, pressure and current; then a panel per
    kind of plotted gauge in the domain's trace layout (the treadmill's vertical ground
    reactions)."""
    t = rollout.column("t")
    hydraulics = scenario.plant.hydraulics
    servos = rollout.layout.servos
    panels = rollout.layout.panels()
    figure, axes = plt.subplots(4 + len(panels), 1, figsize=(8, 9 + 2 * len(panels)),
                                sharex=True)  # fmt: skip
    angle, error, pressure, current = axes[:4]
    degrees = 180 / math.pi
    single = len(servos) == 1
    for k, servo in enumerate(servos):
        side = servo.side
        colour = f"C{k}"
        angle.plot(t, rollout.column(servo.reference) * degrees, "--", color="k" if single
                   else colour, lw=1.2 if single else 0.9, alpha=1 if single else 0.6,
                   label="reference" if single else f"reference {side}")  # fmt: skip
        angle.plot(t, rollout.column(servo.angle) * degrees, color=colour, lw=1.5,
                   label=f"{servo.name} angle" if single else servo.label)  # fmt: skip
        if single:
            angle.plot(t, rollout.column(servo.estimate) * degrees, "C1", lw=1, label="estimate")
            angle.plot(t, rollout.column(servo.measured) * degrees, "C2:", lw=1,
                       label="measured (late)")  # fmt: skip
        label = None if single else side
        theta_error = rollout.column(servo.angle) - rollout.column(servo.reference)
        error.plot(t, theta_error * degrees, "C3" if single else colour, lw=1, label=label)
        pressure.plot(t, rollout.column(servo.pressure) / 1e6, "C4" if single else colour,
                      lw=1, label=label)  # fmt: skip
        current.plot(t, rollout.column(servo.valve_current), "C5" if single else colour,
                     lw=1, label=label)  # fmt: skip
    angle.set_ylabel("angle (deg)")
    _legend(angle)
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
            _legend(axis)
    for axis, (panel, gauges) in zip(axes[4:], panels.items(), strict=True):
        for k, gauge in enumerate(gauges):
            axis.plot(t, rollout.column(gauge.column), f"C{k}", lw=1, label=gauge.label)
        axis.set_ylabel(f"{panel.title} ({gauges[0].unit})")
        _legend(axis)
    axes[-1].set_xlabel("time (s)")
    _title(angle, title or scenario.description)
    for axis in axes:
        axis.grid(alpha=0.3)
    _save(figure, path)


def plot_overlay(labelled_rollouts, path, title, role="angle", error=False):
    """Overlaid trajectories of one of a servo's columns (``role``, a
    :class:`exo.sim.domains.trace.ServoTrace` field) or of the tracking error, in degrees;
    of the first servo where there are several (the left hip on the treadmill)."""
    figure, axis = plt.subplots(figsize=(8, 4))
    degrees = 180 / math.pi
    reference_drawn = False
    for label, rollout in labelled_rollouts:
        servo = rollout.layout.servos[0]
        t = rollout.column("t")
        values = rollout.column(getattr(servo, role))
        if error:
            values = values - rollout.column(servo.reference)
        elif not reference_drawn:
            axis.plot(t, rollout.column(servo.reference) * degrees, "k--", lw=1.2,
                      label="reference")  # fmt: skip
            reference_drawn = True
        axis.plot(t, values * degrees, lw=1, label=label)
    axis.set_xlabel("time (s)")
    axis.set_ylabel(("tracking error" if error else f"{servo.name} angle") + " (deg)")
    _title(axis, title)
    axis.grid(alpha=0.3)
    _legend(axis)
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
    rows = max(len(labels) for labels, _, _ in groups.values())
    figure, axes = plt.subplots(len(groups), 1, figsize=(8, 1.2 + 0.45 * rows * len(groups)),
                                squeeze=False)  # fmt: skip
    for axis, (name, (labels, default, tuned)) in zip(axes[:, 0], groups.items(), strict=True):
        positions = range(len(labels))
        axis.barh([p - 0.2 for p in positions], default, 0.4, label="default gains")
        axis.barh([p + 0.2 for p in positions], tuned, 0.4, label="tuned gains")
        axis.set_yticks(list(positions))
        axis.set_yticklabels(labels, fontsize=8)  # horizontal bars: the labels never overlap
        axis.invert_yaxis()
        axis.set_xlabel("RMS hip error (deg)")
        axis.set_title(f"{name} conditions", fontsize=9)
        axis.grid(alpha=0.3, axis="x")
        _legend(axis)
    _save(figure, path)


def plot_identification(log, fitted, path, source):
    """The logged late angle (and pressures) against the identified plant's, and the
    angle's error; ``fitted``: {column: the identified plant's late measurement}."""
    from exo.tools.identify import CHAMBERS, PRESSURE

    pressures = [name for name in (PRESSURE, *CHAMBERS) if name in fitted and name in log.signals()]
    rows = 2 + len(pressures)
    figure, axes = plt.subplots(rows, 1, figsize=(8, 2.3 * rows + 0.6), sharex=True)
    degrees = 180.0 / math.pi
    logged = log.signals()
    axes[0].plot(log.t, log.theta * degrees, "C7", lw=0.8, label="logged")
    axes[0].plot(log.t, fitted["theta_measured"] * degrees, "C0--", lw=1, label="identified plant")
    axes[0].set_ylabel("late angle (deg)")
    axes[0].legend(fontsize=8, loc="upper right")
    _title(axes[0], f"{source}: logged against the identified plant, replaying the logged current")
    labels = {
        PRESSURE: "late P_L (MPa)",
        CHAMBERS[0]: "late P1 (MPa)",
        CHAMBERS[1]: "late P2 (MPa)",
    }
    for axis, name in zip(axes[1:], pressures, strict=False):
        axis.plot(log.t, logged[name] / 1e6, "C7", lw=0.8, label="logged")
        axis.plot(log.t, fitted[name] / 1e6, "C3--", lw=1, label="identified plant")
        axis.set_ylabel(labels[name])
        axis.legend(fontsize=8, loc="upper right")
    axes[-1].plot(log.t, (fitted["theta_measured"] - log.theta) * degrees, "C0", lw=0.8)
    axes[-1].set_ylabel("angle residual (deg)")
    axes[-1].set_xlabel("t (s)")
    for axis in axes:
        axis.grid(alpha=0.3)
    _save(figure, path)
