"""Walking on the treadmill against the measurement delay: the README's treadmill table.

For the delays 0, 0.5, 1.0 and 1.5 s, runs ``treadmill-walk`` (eight strides, the five
after the first three scored) with its own controller (the SMC, fed the measurements as
they arrive: at delay 0 the scenario itself), and with the observer-SMC with and without the
load model (the scenario's sliding surface in each). Prints each row's RMS / max hip error
(both hips together), the stance fractions, the peak vertical ground reaction and the mean
one against the weight the harness leaves to the feet, and writes the table as CSV.

Usage: python scripts/treadmill_study.py [--out DIR] [--set KEY=VALUE ...]
"""

import argparse
import csv
import pathlib

from exo import batch, files, scenario

DELAYS = (0.0, 0.5, 1.0, 1.5)
CASES = {
    "smc on the measurements": [],
    "observer-smc, load model": ["controller.kind=observer-smc"],
    "observer-smc, fixed J": ["controller.kind=observer-smc", "controller.load_model=none"],
}
COLUMNS = (
    "case", "delay_s", "rms_error_deg", "max_error_deg", "stance_fraction_left",
    "stance_fraction_right", "peak_grf_n", "weight_carried_ratio", "max_abs_hip_torque_nm",
    "diverged",
)  # fmt: skip


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/treadmill_study", help="folder for the CSV table")
    parser.add_argument("--set", dest="assignments", action="append", default=[])
    args = parser.parse_args()
    keys = [(case, delay) for case in CASES for delay in DELAYS]
    scenarios = [
        scenario.load("treadmill-walk", [*args.assignments, *CASES[case], f"sensor.delay={delay}"])
        for case, delay in keys
    ]
    results = batch.run_batch(scenarios)
    rows = []
    for (case, delay), result in zip(keys, results, strict=True):
        if result.error:
            raise SystemExit(f"{case}, delay {delay} s: {result.error}")
        rows.append({"case": case, "delay_s": delay, **result.metrics})

    def table(title, cell):
        print(f"{'':28s} " + " ".join(f"{d:>14.1f}" for d in DELAYS) + f"   ({title})")
        for case in CASES:
            cells = [cell(r) for r in rows if r["case"] == case]
            print(f"{case:28s} " + " ".join(f"{c:>14s}" for c in cells))

    table("RMS / max hip error, deg", lambda r: (
        f"{r['rms_error_deg']:.3g} / {r['max_error_deg']:.3g}" + "!" * r["diverged"]))  # fmt: skip
    table("stance fraction left / right", lambda r: (
        f"{r['stance_fraction_left']:.2f} / {r['stance_fraction_right']:.2f}"))  # fmt: skip
    table("peak GRF N / mean GRF per carried weight", lambda r: (
        f"{r['peak_grf_n']:.0f} / {r['weight_carried_ratio']:.3f}"))  # fmt: skip

    out = pathlib.Path(args.out) / "treadmill_study.csv"
    with files.atomic_path(out) as temporary, open(temporary, "w") as handle:
        writer = csv.DictWriter(handle, COLUMNS, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
