"""Gait tracking on the leg against the measurement delay: the project's headline table.

For the delays 0, 0.2, 0.5, 0.8, 1.0 and 1.5 s, runs ``hip-gait`` (five strides, the four
after the ramp-in scored) with the observer-SMC and the nominal leg's load model, the same
without it (the paper's fixed J), the uncompensated SMC, and the observer-SMC on a leg 20 %
heavier and 20 % lighter than the controller believes. Prints RMS and max hip error in
degrees, peak pressure and peak valve current as Markdown tables, and writes the table as CSV.

Usage: python scripts/leg_study.py [--out DIR] [--set KEY=VALUE ...]
"""

import argparse
import pathlib

from exo.sim import metrics, scenario, simulation
from exo.tools import tables

DELAYS = (0.0, 0.2, 0.5, 0.8, 1.0, 1.5)
CASES = {
    "observer-smc, load model": [],
    "observer-smc, fixed J (paper)": ["controller.load_model=none"],
    "smc on late measurements": ["controller.kind=smc"],
    "observer-smc, leg +20 %": ["plant.leg_mass_scale=1.2"],
    "observer-smc, leg -20 %": ["plant.leg_mass_scale=0.8"],
}
COLUMNS = (
    "case", "delay_s", "rms_error_deg", "max_error_deg", "max_abs_pressure_pa",
    "max_abs_valve_current", "diverged",
)  # fmt: skip


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/leg_study", help="folder for the CSV table")
    parser.add_argument("--set", dest="assignments", action="append", default=[])
    args = parser.parse_args()
    rows = []
    for case, assignments in CASES.items():
        for delay in DELAYS:
            the_scenario = scenario.load(
                "hip-gait", [*args.assignments, *assignments, f"sensor.delay={delay}"]
            )
            scores = metrics.compute(simulation.simulate(the_scenario), the_scenario)
            rows.append({"case": case, "delay_s": delay, **scores})

    def table(title, cell):
        print(f"\n{title}\n")
        cells = [[case, *(cell(r) for r in rows if r["case"] == case)] for case in CASES]
        print(tables.markdown(cells, ["delay (s)", *(f"{d:.1f}" for d in DELAYS)]))

    table("RMS / max hip error, deg (! diverged)", lambda r: (
        f"{r['rms_error_deg']:.3f} / {r['max_error_deg']:.2f}" + "!" * r["diverged"]))  # fmt: skip
    table("peak pressure (MPa) / peak valve current (V)", lambda r: (
        f"{r['max_abs_pressure_pa'] / 1e6:.2f} / {r['max_abs_valve_current']:.2f}"))  # fmt: skip

    out = pathlib.Path(args.out) / "leg_study.csv"
    tables.write_table(rows, COLUMNS, out)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
