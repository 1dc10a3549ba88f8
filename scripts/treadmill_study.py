"""Walking on the treadmill against the measurement delay: the README's treadmill tables.

For the angle's delays 0, 0.5, 1.0 and 1.5 s, runs ``treadmill-walk`` (fourteen strides,
the last four scored; the pressure read promptly at the valve in every row) with the SMC fed
the measurements as they arrive, and with the observer-SMC: the paper's observer, with the
load observer, and with the load observer and stride learning (the scenario itself at
0.5 s), and on two-chamber servos with the controller that knows them
(``treadmill-walk-two-chamber``); the scenario's sliding surface in each. Prints, as
Markdown tables, each row's RMS / max hip error (both hips together), each hip's, and the
stance fractions; writes the table as CSV and the learning's RMS error stride by stride as
a figure. Then the belt's speed: the mean fore-aft ground reaction (what the trainer's
springs hold) and the errors of the SMC at delay 0 and of the scenario's controller at
0.5 s, about the domain's default (the stance foot's speed) and at the zero-force belt.

Usage: python scripts/treadmill_study.py [--out DIR] [--figure PNG] [--set KEY=VALUE ...]
"""

import argparse
import pathlib

import numpy as np

from exo.sim import batch, scenario
from exo.sim.domains import treadmill
from exo.tools import plots, tables

DELAYS = (0.0, 0.5, 1.0, 1.5)
NO_LEARNING = "controller.learning.kind=none"
PAPER = "observer-smc, the paper's observer"
LOAD = "observer-smc, load observer"
LEARNING = "observer-smc, load observer, stride learning"
TWO_CHAMBER = "two-chamber servo and observer, load observer, stride learning"
CASES = {
    "smc on the measurements": ["controller.kind=smc"],
    PAPER: ["controller.observer.load_bandwidth=0", NO_LEARNING],
    LOAD: [NO_LEARNING],
    LEARNING: [],
    TWO_CHAMBER: [
        "plant.hydraulics.servo_model=two-chamber",
        "controller.observer.load_bandwidth=300",
    ],  # treadmill-walk-two-chamber's
}
SPEED_STEPS = (-0.04, -0.02, 0.02, 0.04)  # m/s about the domain's default belt
COLUMNS = (
    "case", "delay_s", "rms_error_deg", "max_error_deg", "rms_error_deg_left",
    "rms_error_deg_right", "stance_fraction_left", "stance_fraction_right", "peak_grf_n",
    "weight_carried_ratio", "mean_fore_aft_grf_n", "max_abs_hip_torque_nm", "diverged",
)  # fmt: skip


def stride_rms(rollout, stride):
    """RMS hip error of both hips per whole stride, deg."""
    t = rollout.column("t")
    error = np.degrees(
        np.concatenate(
            [
                rollout.column(f"theta{s}") - rollout.column(f"theta_ref{s}")
                for s in ("_left", "_right")
            ]
        )  # fmt: skip
    )
    t = np.concatenate([t, t])
    count = int(round(t.max() / stride))
    return [
        float(np.sqrt(np.mean(error[(t >= k * stride) & (t < (k + 1) * stride)] ** 2)))
        for k in range(count)
    ]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/treadmill_study", help="folder for the CSV table")
    parser.add_argument("--figure", help="the learning's PNG (default OUT/learning_strides.png)")
    parser.add_argument("--set", dest="assignments", action="append", default=[])
    args = parser.parse_args()
    figure_path = args.figure or str(pathlib.Path(args.out) / "learning_strides.png")
    pathlib.Path(figure_path).parent.mkdir(parents=True, exist_ok=True)
    keys = [(case, delay) for case in CASES for delay in DELAYS]
    scenarios = [
        scenario.load("treadmill-walk", [*args.assignments, *CASES[case], f"sensor.delay={delay}"])
        for case, delay in keys
    ]
    results = batch.run_batch(scenarios, keep_rollouts=True)
    rows, strides = [], {}
    stride = scenarios[0].reference.stride_time
    for (case, delay), result in zip(keys, results, strict=True):
        if result.error:
            raise SystemExit(f"{case}, delay {delay} s: {result.error}")
        rows.append({"case": case, "delay_s": delay, **result.metrics})
        if case in (LOAD, LEARNING) and delay > 0:
            label = f"{'learning' if case == LEARNING else 'no learning'}, delay {delay} s"
            values = stride_rms(result.rollout, stride)
            strides[label] = (list(range(1, len(values) + 1)), values)

    def table(cell):
        cells = [[case, *(cell(r) for r in rows if r["case"] == case)] for case in CASES]
        return tables.markdown(cells, ["delay (s)", *(f"{d:g}" for d in DELAYS)])

    def pair(a, b, digits=3):
        return f"{tables.sig(a, digits)} / {tables.sig(b, digits)}"

    figures = {
        # RMS / max hip error, deg (! diverged)
        "treadmill_study.delays": table(lambda r: (
            pair(r["rms_error_deg"], r["max_error_deg"]) + "!" * r["diverged"])),
        "treadmill_study.sides": table(lambda r: (  # RMS left / right, deg
            pair(r["rms_error_deg_left"], r["rms_error_deg_right"]))),
        "treadmill_study.stance": table(lambda r: (  # stance fraction left / right
            pair(r["stance_fraction_left"], r["stance_fraction_right"], 2))),
    }  # fmt: skip

    out = pathlib.Path(args.out) / "treadmill_study.csv"
    tables.write_table(rows, COLUMNS, out)
    print(f"wrote {out}")
    plots.plot_error_vs(
        strides, figure_path, "treadmill-walk, load observer: RMS error per stride",
        x_label="stride",
        y_label="RMS hip error (deg)",
    )  # fmt: skip
    print(f"wrote {figure_path}")

    walk = scenario.load("treadmill-walk", args.assignments)
    matched = treadmill.stance_speed(walk)
    balanced = treadmill.zero_force_speed(walk)
    speeds = sorted(round(matched + step, 4) for step in (0.0, *SPEED_STEPS))
    speeds.append(round(balanced, 4))
    conditions = {"smc, delay 0": [*CASES["smc on the measurements"], "sensor.delay=0"],
                  "the scenario's (observer-smc, 0.5 s)": []}  # fmt: skip
    belt = [
        scenario.load("treadmill-walk", [*args.assignments, *settings, f"treadmill.speed={v}"])
        for settings in conditions.values()
        for v in speeds
    ]
    outcomes = iter(batch.run_batch(belt))
    lines = []
    for name in conditions:
        measured = [next(outcomes).metrics for _ in speeds]
        forces = (tables.fixed(m["mean_fore_aft_grf_n"]) for m in measured)
        lines.append([f"mean fore-aft GRF, N: {name}", *forces])
        lines.append([f"RMS deg: {name}", *(tables.sig(m["rms_error_deg"]) for m in measured)])
    names = {round(matched, 4): " (stance, default)", round(balanced, 4): " (zero-force)"}
    header = ["belt (m/s)", *(f"{v:.4g}" + names.get(v, "") for v in speeds)]
    figures["treadmill_study.belt"] = tables.markdown(lines, header)
    tables.write_figures(args.out, figures)


if __name__ == "__main__":
    main()
