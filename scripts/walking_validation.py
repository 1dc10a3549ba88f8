"""Walking loads against people's: the README's and docs/physics.md §14's validation table.

Runs ``treadmill-walk`` at 0, 30 and 50 % body-weight support (in parallel, one rollout per
core), analyses the scored strides as a gait lab would (:mod:`exo.sim.walk_analysis`: each
foot's vertical reaction's humps and valley, the loading rate at the trace's own rate, the
fore-aft peaks, stance, double support and flight, the heel's slip at strike, the hip's
moment, power and work) and prints them as a Markdown table against normal walking
(Winter), body-weight-supported walking (Barela et al. 2015), heel slip (McGorry et al.
2008) and the shipped normative hip data, with the peak and RMS of every cuff force the
trace has (its columns starting with "cuff"). Writes the table (Markdown and CSV) to ``--out``
and a figure of the vertical ground reaction over the normalised stance against the
published humps and valley to ``--figure``.

Usage: python scripts/walking_validation.py [--out DIR] [--figure PNG] [--set KEY=VALUE ...]
"""

import argparse
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from exo.sim import batch, scenario, walk_analysis  # noqa: E402
from exo.sim.domains import treadmill  # noqa: E402
from exo.tools import files, tables  # noqa: E402

SUPPORTS = (0.0, 0.3, 0.5)  # of the body weight, carried by the harness
# Barela et al. 2015 (Braz J Phys Ther 19(1):28-37, doi:10.1590/bjpt-rbf.2014.0058), Table 1:
# healthy young adults walking overground with 0, 15 and 30 % body-weight support, the mean
# of both legs, % BW -> BW; their weight acceptance rate, BW/s
BARELA = {
    0.0: {"first_hump": 1.04, "valley": 0.755, "second_hump": 0.94, "loading_rate_20_80": 5.9},
    0.15: {"first_hump": 0.865, "valley": 0.67, "second_hump": 0.76, "loading_rate_20_80": 5.9},
    0.3: {"first_hump": 0.74, "valley": 0.60, "second_hump": 0.665},
}
HUMP_PHASES = {"first_hump": 0.25, "valley": 0.5, "second_hump": 0.75}  # of stance, for the plot
# (figure, in words, unit, scale to the unit, decimals, normal walking: Winter; the shipped
# normative data (``normative:`` its key in walk_analysis.normative_hip); McGorry et al. 2008)
ROWS = (
    ("first_hump", "vertical reaction, first hump", "BW", 1, 2, "1.1 to 1.2"),
    ("valley", "vertical reaction, mid-stance valley", "BW", 1, 2, "0.7 to 0.8"),
    ("second_hump", "vertical reaction, second hump", "BW", 1, 2, "1.1 to 1.2"),
    ("peak_max", "vertical reaction, largest of any stance", "BW", 1, 2, "1.1 to 1.2"),
    ("early_stance_min_min", "least load, 5 to 40 % of stance", "BW", 1, 2, "0.7 to 0.8"),
    ("loading_rate", "loading rate, steepest (strike to first hump)", "BW/s", 1, 0, "about 10"),
    ("loading_rate_20_80", "loading rate, 20 to 80 % of the first hump", "BW/s", 1, 1,
     "about 10"),
    ("braking_peak", "braking peak (fore-aft)", "BW", 1, 2, "-0.15 to -0.2"),
    ("propulsive_peak", "propulsive peak (fore-aft)", "BW", 1, 2, "0.15 to 0.2"),
    ("stance_fraction", "stance", "% of stride", 100, 1, "about 60 (normative data: 65.5)"),
    ("double_support_fraction", "double support", "% of stride", 100, 1,
     "about 20 to 24 (normative data: 31)"),
    ("flight_fraction", "flight (both feet off)", "% of stride", 100, 1, "0"),
    ("touches_per_stride", "a swinging foot's touches of the belt (under 0.1 s)", "per stride",
     1, 2, "0"),
    ("heel_speed", "heel over the belt at strike", "m/s", 1, 2, "near 0"),
    ("heel_slip", "heel slip after strike", "mm", 1000, 1, "2 to 13 (McGorry)"),
    ("hip_moment_peak", "stance hip moment, peak", "N m/kg", 1, 2, "normative:hip_moment_peak"),
    ("hip_peak_power", "hip power, peak", "W/kg", 1, 2, "normative:hip_peak_power"),
    ("hip_work", "hip work per stride, net", "J/kg", 1, 3, "normative:hip_work"),
    ("hip_positive_work", "hip work per stride, positive", "J/kg", 1, 3,
     "normative:hip_positive_work"),
)  # fmt: skip
METRICS = (  # from metrics.json, per support: (key, in words, unit, scale, decimals)
    ("rms_error_deg", "hip tracking error, RMS", "deg", 1, 3),
    ("max_abs_hip_torque_nm", "hip torque, peak (the servo's)", "N m", 1, 0),
    ("max_abs_pressure_pa", "load pressure, peak", "MPa", 1e-6, 2),
    ("hydraulic_energy_per_stride_j", "hydraulic energy per stride, both servos", "J", 1, 0),
    ("servo_efficiency", "servo efficiency (positive hip work / hydraulic energy)", "%", 100, 1),
)


def _cell(value, scale, decimals, diverged=False):
    if value is None:
        return "n/a"
    return f"{value * scale:.{decimals}f}" + (" (diverged)" if diverged else "")


def _barela(name):
    values = [f"{BARELA[s][name]:g}" for s in sorted(BARELA) if name in BARELA[s]]
    return " / ".join(values) if values else ""


def cuff_forces(columns, start):
    """{"<column> peak", "<column> RMS": N} of every trace column whose name starts with
    "cuff" (the exoskeleton's cuff interaction forces, where the trace has them), over the
    rows from ``start`` (s)."""
    scored = columns["t"] >= start
    found = {}
    for name in (n for n in columns if n.startswith("cuff")):
        values = columns[name][scored]
        found[f"{name} peak"] = float(np.abs(values).max())
        found[f"{name} RMS"] = float(np.sqrt(np.mean(values**2)))
    return found


def stance_curves(columns, body_mass, start):
    """Every scored stance's vertical reaction (BW) at 0 to 100 % of stance, both feet."""
    t = columns["t"]
    curves = []
    for side in walk_analysis.SIDES:
        force = columns[f"grf{side}"]
        for stance in walk_analysis.stances(t, force, treadmill.STANCE_FORCE):
            if t[stance.strike] >= start:
                segment = force[stance.strike : stance.off] / (body_mass * walk_analysis.GRAVITY)
                curves.append(walk_analysis.normalised_stance(segment))
    return np.array(curves)


def figure(curves, path, title):
    """The mean vertical reaction over the normalised stance per support, with the
    published humps and valley (Barela et al. 2015 at their phases of a typical stance)
    and Winter's normal-walking ranges."""
    fig, axis = plt.subplots(figsize=(8, 4.5))
    phase = np.linspace(0, 100, 101)
    colours = dict(zip(SUPPORTS, ("tab:blue", "tab:orange", "tab:green"), strict=True))
    for support, stance in curves.items():
        if stance.size:
            axis.plot(
                phase,
                stance.mean(axis=0),
                color=colours[support],
                label=f"treadmill-walk, {support:.0%} support ({len(stance)} stances)",
            )
    for support, values in BARELA.items():
        axis.plot(
            [100 * HUMP_PHASES[k] for k in HUMP_PHASES],
            [values[k] for k in HUMP_PHASES],
            "o--",
            color=colours.get(support, "tab:gray"),
            alpha=0.6,
            markersize=5,
            label=f"Barela et al. 2015, {support:.0%} support (overground)",
        )
    axis.fill_between([15, 35], 1.1, 1.2, color="k", alpha=0.12, label="Winter, normal walking")
    axis.fill_between([40, 60], 0.7, 0.8, color="k", alpha=0.12)
    axis.fill_between([65, 85], 1.1, 1.2, color="k", alpha=0.12)
    axis.set_xlabel("stance (%)")
    axis.set_ylabel("vertical ground reaction (BW)")
    axis.set_title(title, fontsize=9)
    axis.legend(fontsize=7)
    axis.grid(alpha=0.3)
    fig.tight_layout()
    with files.atomic_path(path) as temporary:
        fig.savefig(temporary, dpi=110, format="png")
    plt.close(fig)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/walking_validation", help="folder for the table")
    parser.add_argument("--figure", help="the figure's PNG (default OUT/walking_grf.png)")
    parser.add_argument("--set", dest="assignments", action="append", default=[])
    parser.add_argument("--workers", type=int, default=None, help="rollouts at once")
    args = parser.parse_args()
    scenarios = [
        scenario.load("treadmill-walk", [*args.assignments, f"wearer.body_weight_support={s}"])
        for s in SUPPORTS
    ]
    results = batch.run_batch(scenarios, workers=args.workers, keep_rollouts=True)
    loads, scores, curves = {}, {}, {}
    for support, the_scenario, result in zip(SUPPORTS, scenarios, results, strict=True):
        if result.error:
            raise SystemExit(f"{support:.0%} support: {result.error}")
        columns = walk_analysis.from_rollout(result.rollout)
        start = the_scenario.metrics.start
        mass = the_scenario.subject.mass
        loads[support] = walk_analysis.summary(
            columns, mass, treadmill.belt_speed(the_scenario), start, treadmill.STANCE_FORCE
        )
        scores[support] = {**result.metrics, **cuff_forces(columns, start)}
        curves[support] = stance_curves(columns, mass, start)
    stride = scenarios[0].reference.stride_time
    normative = walk_analysis.normative_hip(stride)
    labels = [f"{s:.0%} support" for s in SUPPORTS]
    header = ["", "unit", *labels, "people", "Barela et al. 2015, 0 / 15 / 30 %"]
    lines, csv_rows = [], []
    for name, words, unit, scale, decimals, people in ROWS:
        if people.startswith("normative:"):
            people = f"{normative[people.partition(':')[2]] * scale:.{decimals}f} (normative)"
        cells = [_cell(loads[s][name], scale, decimals, scores[s]["diverged"]) for s in SUPPORTS]
        lines.append([words, unit, *cells, people, _barela(name)])
        csv_rows.append({"figure": name, "unit": unit, **dict(zip(labels, cells, strict=True))})
    for key, words, unit, scale, decimals in METRICS:
        cells = [_cell(scores[s][key], scale, decimals) for s in SUPPORTS]
        lines.append([words, unit, *cells, "", ""])
        csv_rows.append({"figure": key, "unit": unit, **dict(zip(labels, cells, strict=True))})
    for key in sorted({key for s in SUPPORTS for key in scores[s] if key.startswith("cuff")}):
        cells = [_cell(scores[s].get(key), 1, 0) for s in SUPPORTS]
        lines.append([key.replace("_", " "), "N", *cells, "", ""])
        csv_rows.append({"figure": key, "unit": "N", **dict(zip(labels, cells, strict=True))})
    out = pathlib.Path(args.out)
    tables.write_figures(out, {"walking_validation.loads": tables.markdown(lines, header)})
    tables.write_table(csv_rows, ["figure", "unit", *labels], out / "walking_validation.csv")
    picture = args.figure or str(out / "walking_grf.png")
    figure(curves, picture, f"treadmill-walk: vertical ground reaction per stance, mean of "
           f"the scored stances of both feet (stride {stride:g} s)")  # fmt: skip
    print(f"wrote {out}/walking_validation.csv and {picture}")


if __name__ == "__main__":
    main()
