"""Walking on the treadmill against the measurement delay: the README's treadmill tables.

For the delays 0, 0.5, 1.0 and 1.5 s, runs ``treadmill-walk`` (fourteen strides, the last
four scored) with its own controller (the SMC, fed the measurements as they arrive: at
delay 0 the scenario itself), and with the observer-SMC with and without the load model
and with stride learning (the scenario's sliding surface in each). Prints, as Markdown
tables, each row's RMS / max hip error (both hips together), the stance fractions, the
peak vertical ground reaction and the mean one against the weight the harness leaves to
the feet; writes the table as CSV and the learning's RMS error stride by stride as a
figure. Then the belt's speed: the mean fore-aft ground reaction (what the trainer's guide
holds) and the errors of the SMC at delay 0 and of the observer-SMC at 0.5 s, from 1.28
m/s to past the kinematic match.

Usage: python scripts/treadmill_study.py [--out DIR] [--figure PNG] [--set KEY=VALUE ...]
"""

import argparse
import pathlib

import numpy as np

from exo.sim import batch, scenario
from exo.sim.domains import treadmill
from exo.tools import plots, tables

DELAYS = (0.0, 0.5, 1.0, 1.5)
OBSERVER = ["controller.kind=observer-smc"]
LEARNING = "observer-smc, stride learning"
CASES = {
    "smc on the measurements": [],
    "observer-smc, load model": OBSERVER,
    "observer-smc, fixed J": [*OBSERVER, "controller.load_model=none"],
    LEARNING: [*OBSERVER, "controller.learning.kind=stride"],
}
SPEEDS = (1.28, 1.30, 1.32, 1.36)  # m/s, with the kinematic match added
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
    parser.add_argument("--figure", default="docs/learning_strides.png", help="the learning's PNG")
    parser.add_argument("--set", dest="assignments", action="append", default=[])
    args = parser.parse_args()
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
        if case in ("observer-smc, load model", LEARNING) and delay > 0:
            label = f"{'learning' if case == LEARNING else 'no learning'}, delay {delay} s"
            values = stride_rms(result.rollout, stride)
            strides[label] = (list(range(1, len(values) + 1)), values)

    def table(title, cell):
        print(f"\n{title}\n")
        cells = [[case, *(cell(r) for r in rows if r["case"] == case)] for case in CASES]
        print(tables.markdown(cells, ["delay (s)", *(f"{d:.1f}" for d in DELAYS)]))

    table("RMS / max hip error, deg (! diverged)", lambda r: (
        f"{r['rms_error_deg']:.3g} / {r['max_error_deg']:.3g}" + "!" * r["diverged"]))  # fmt: skip
    table("RMS left / right, deg", lambda r: (
        f"{r['rms_error_deg_left']:.3g} / {r['rms_error_deg_right']:.3g}"))  # fmt: skip
    table("stance fraction left / right", lambda r: (
        f"{r['stance_fraction_left']:.2f} / {r['stance_fraction_right']:.2f}"))  # fmt: skip
    table("peak GRF N / mean GRF per carried weight", lambda r: (
        f"{r['peak_grf_n']:.0f} / {r['weight_carried_ratio']:.3f}"))  # fmt: skip

    out = pathlib.Path(args.out) / "treadmill_study.csv"
    tables.write_table(rows, COLUMNS, out)
    print(f"wrote {out}")
    plots.plot_error_vs(
        strides, args.figure, "treadmill-walk, observer-SMC: RMS error of both hips per stride",
        x_label="stride",
        y_label="RMS hip error (deg)",
    )  # fmt: skip
    print(f"wrote {args.figure}")

    raw = scenario.load_raw("treadmill-walk")
    del raw["treadmill"]["speed"]
    matched = treadmill.belt_speed(scenario.validate(raw))
    speeds = sorted({*SPEEDS, round(matched, 4)})
    conditions = {"smc, delay 0": [], "observer-smc, delay 0.5 s": [*OBSERVER, "sensor.delay=0.5"]}
    belt = [
        scenario.load("treadmill-walk", [*args.assignments, *settings, f"treadmill.speed={v}"])
        for settings in conditions.values()
        for v in speeds
    ]
    outcomes = iter(batch.run_batch(belt))
    print(f"\nbelt speed (m/s; the kinematic match: {matched:.4f})\n")
    lines = []
    for name in conditions:
        measured = [next(outcomes).metrics for _ in speeds]
        if name.startswith("smc"):
            lines.append(
                ["mean fore-aft GRF, N", *(f"{m['mean_fore_aft_grf_n']:.1f}" for m in measured)]
            )
        lines.append([f"RMS deg: {name}", *(f"{m['rms_error_deg']:.3g}" for m in measured)])
    print(tables.markdown(lines, ["belt speed (m/s)", *(f"{v:.4g}" for v in speeds)]))


if __name__ == "__main__":
    main()
