"""Reproduce the source paper's delay study on its fixed-inertia bench.

For the delays 0.2, 0.5, 0.8, 1.0 and 1.5 s, runs the paper's proposal (``observer-smc``)
and the uncompensated SMC on the late measurements (``smc``), on a 0.5 rad step and on a
0.35 rad, 1 Hz sine; the true-state SMC (delay 0) is the baseline, and a mismatched plant
(J doubled, bulk modulus -30 %) shows the observer's robustness. Prints the table (as
Markdown) and writes it as CSV with the figures that correspond to the paper's Figs. 2 to 7:

    fig2_step_observer.png        step responses, observer-SMC, every delay
    fig3_step_uncompensated.png   step responses, SMC on the late measurements
    fig4_sine_observer.png        sine tracking, observer-SMC
    fig5_sine_uncompensated.png   sine tracking, SMC on the late measurements
    fig6_sine_error.png           sine tracking error, observer-SMC, exact and mismatched plant
    fig7_error_vs_delay.png       sine RMS error against delay, every controller

Usage: python scripts/reproduce_paper.py [--out DIR]
"""

import argparse
import pathlib

from exo.sim import metrics, scenario, simulation
from exo.tools import plots, tables

DELAYS = (0.2, 0.5, 0.8, 1.0, 1.5)
REFERENCES = {
    "step": ["reference.kind=step", "reference.amplitude=0.5", "duration=3.0"],
    "sine": ["reference.kind=sine", "reference.amplitude=0.35", "reference.frequency=1.0"],
}
MISMATCH = [
    "plant.inertia=0.12",
    "plant.hydraulics.bulk_modulus=5.215e8",
    "controller.nominal.inertia=0.06",
    "controller.nominal.hydraulics.bulk_modulus=7.45e8",
]
CASES = {
    "observer-smc": ["controller.kind=observer-smc"],
    "smc (uncompensated)": ["controller.kind=smc"],
    "observer-smc, J x2, beta -30%": ["controller.kind=observer-smc", *MISMATCH],
}
COLUMNS = (
    "reference",
    "controller",
    "delay_s",
    "rms_error_rad",
    "max_error_rad",
    "settling_time_s",
    "max_abs_valve_current",
    "max_abs_pressure_pa",
    "diverged",
)


def run(reference, case, delay):
    the_scenario = scenario.load(
        "paper-bench", [*REFERENCES[reference], *CASES[case], f"sensor.delay={delay}"]
    )
    rollout = simulation.simulate(the_scenario)
    return rollout, metrics.compute(rollout, the_scenario)


def fmt(value):
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    return f"{value:.3g}"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/paper", help="folder for the table and figures")
    out = pathlib.Path(parser.parse_args().out)

    rows, rollouts = [], {}
    for reference in REFERENCES:
        baseline, scores = run(reference, "smc (uncompensated)", 0.0)
        rollouts[reference, "true-state smc", 0.0] = baseline
        rows.append(
            {"reference": reference, "controller": "true-state smc", "delay_s": 0.0, **scores}
        )
        for case in CASES:
            for delay in DELAYS:
                rollout, scores = run(reference, case, delay)
                rollouts[reference, case, delay] = rollout
                rows.append(
                    {"reference": reference, "controller": case, "delay_s": delay, **scores}
                )

    cells = [
        [row["reference"], row["controller"], *(fmt(row.get(name)) for name in COLUMNS[2:])]
        for row in rows
    ]
    print(tables.markdown(cells, list(COLUMNS)))
    tables.write_table(rows, COLUMNS, out / "paper_study.csv")

    def labelled(reference, case):
        return [(f"delay {d} s", rollouts[reference, case, d]) for d in DELAYS]

    plots.plot_overlay(
        labelled("step", "observer-smc"), out / "fig2_step_observer.png",
        "0.5 rad step, observer-SMC: the same response at every delay",
    )  # fmt: skip
    plots.plot_overlay(
        labelled("step", "smc (uncompensated)"), out / "fig3_step_uncompensated.png",
        "0.5 rad step, SMC on the late measurements: unstable at every delay",
    )  # fmt: skip
    plots.plot_overlay(
        labelled("sine", "observer-smc"), out / "fig4_sine_observer.png",
        "0.35 rad, 1 Hz sine, observer-SMC",
    )  # fmt: skip
    plots.plot_overlay(
        labelled("sine", "smc (uncompensated)"), out / "fig5_sine_uncompensated.png",
        "0.35 rad, 1 Hz sine, SMC on the late measurements",
    )  # fmt: skip
    plots.plot_overlay(
        [("exact model, delay 0.5 s", rollouts["sine", "observer-smc", 0.5])]
        + labelled("sine", "observer-smc, J x2, beta -30%"),
        out / "fig6_sine_error.png",
        "sine tracking error, observer-SMC (mismatched plant: J x2, beta -30%)",
        error=True,
    )
    sine = [r for r in rows if r["reference"] == "sine"]
    series = {
        case: ([r["delay_s"] for r in sine if r["controller"] == case],
               [r["rms_error_rad"] for r in sine if r["controller"] == case])
        for case in CASES
    }  # fmt: skip
    baseline = next(r["rms_error_rad"] for r in sine if r["controller"] == "true-state smc")
    series["true-state smc (delay 0)"] = (list(DELAYS), [baseline] * len(DELAYS))
    plots.plot_error_vs(
        series, out / "fig7_error_vs_delay.png", "RMS error against delay, 0.35 rad 1 Hz sine"
    )
    print(f"wrote {out}/paper_study.csv and fig2..fig7 PNGs")


if __name__ == "__main__":
    main()
