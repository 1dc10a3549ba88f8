"""Learning that never hurts: stride learning against none over 60 strides, each hip apart.

Runs ``hip-gait`` and ``treadmill-walk`` for sixty strides at 0.5, 1.0 and 1.5 s of delay,
with the wearer's own hip torque (0.3 of the normative moment, unknown to the controller)
and on a leg 20 % heavier than the controller believes, with and without
``controller.learning.kind = stride``. From the metrics' per-stride RMS error
(``stride_rms_error_deg``, each hip over its own strides) prints, as a Markdown table
(OUT/figures.md: the README's ``learning_safety.strides``), each hip's RMS error over
strides 21 to 30 and 51 to 60 without and with learning, and the largest ratio of a learnt
stride's error to the same stride's without learning from stride 3 on (the first learnt
from is the second; above 1, learning made that stride worse).

Usage: python scripts/learning_safety.py [--strides N] [--out DIR] [--set KEY=VALUE ...]
"""

import argparse

import numpy as np

from exo.sim import batch, scenario
from exo.tools import tables

DOMAINS = ("hip-gait", "treadmill-walk")
DELAYS = (0.5, 1.0, 1.5)
CASES = {
    "wearer's torque 0.3": ["wearer.hip_torque_fraction=0.3"],
    "leg 20 % heavier": ["plant.leg_mass_scale=1.2"],
}
WINDOWS = ((20, 30), (50, 60))  # strides (from 0, end exclusive) the table averages
FIRST_JUDGED = 2  # the first stride (from 0) a correction can have reached


def per_hip(metrics):
    """{hip: per-stride RMS error, deg} of a run's metrics."""
    keys = sorted(k for k in metrics if k.startswith("stride_rms_error_deg"))
    return {k.removeprefix("stride_rms_error_deg").lstrip("_") or "hip": metrics[k] for k in keys}


def window_rms(values, first, end):
    return float(np.sqrt(np.mean(np.square(values[first:end]))))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--strides", type=int, default=60, help="strides per run")
    parser.add_argument("--out", default="runs/learning_safety", help="folder for figures.md")
    parser.add_argument("--set", dest="assignments", action="append", default=[])
    args = parser.parse_args()
    keys = [(d, c, delay, kind) for d in DOMAINS for c in CASES for delay in DELAYS
            for kind in ("none", "stride")]  # fmt: skip
    scenarios = []
    for name, case, delay, kind in keys:
        stride = scenario.load(name, args.assignments).reference.stride_time
        scenarios.append(scenario.load(name, [
            *args.assignments, *CASES[case], f"sensor.delay={delay}",
            f"controller.learning.kind={kind}", f"duration={args.strides * stride}",
        ]))  # fmt: skip
    results = dict(zip(keys, batch.run_batch(scenarios), strict=True))
    windows = [w for w in WINDOWS if w[1] <= args.strides]
    lines, worst = [], 0.0
    for name in DOMAINS:
        for case in CASES:
            for delay in DELAYS:
                off, on = results[name, case, delay, "none"], results[name, case, delay, "stride"]
                if off.error or on.error or off.metrics["diverged"] or on.metrics["diverged"]:
                    lines.append([name, case, f"{delay:.1f}", "diverged", *[""] * len(windows), ""])
                    continue
                without, learnt = per_hip(off.metrics), per_hip(on.metrics)
                for hip in without:
                    a, b = np.array(without[hip]), np.array(learnt[hip])
                    ratio = float(np.max(b[FIRST_JUDGED:] / a[FIRST_JUDGED:]))
                    worst = max(worst, ratio)
                    cells = [f"{window_rms(a, *w):.3g} -> {window_rms(b, *w):.3g}"
                             for w in windows]  # fmt: skip
                    lines.append([name, case, f"{delay:.1f}", hip, *cells, f"{ratio:.3f}"])
    spans = [f"strides {w[0] + 1}-{w[1]}, deg" for w in windows]
    header = ["scenario", "case", "delay (s)", "hip", *spans, "worst stride ratio"]
    tables.write_figures(args.out, {"learning_safety.strides": tables.markdown(lines, header)})
    print(f"\nthe worst learnt stride against none: {worst:.3f}")


if __name__ == "__main__":
    main()
