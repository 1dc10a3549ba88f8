"""The ``exo`` command line."""

import argparse
import sys

from exo import files, runs, scenario

EXIT_USAGE = 2
EXIT_DIVERGED = 3


def _add_scenario_arguments(parser):
    parser.add_argument(
        "scenario", help="a built-in scenario name (see 'exo scenarios') or a .toml file"
    )
    parser.add_argument(
        "--set",
        dest="assignments",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario key, value in TOML syntax (e.g. sensor.delay=1.0, in s)",
    )


def command_run(args):
    """Run a scenario headless and write its run folder."""
    from exo import simulation

    the_scenario = scenario.load(args.scenario, args.assignments)
    out = files.check_output(args.out, args.force)
    rollout = simulation.simulate(the_scenario, backend=args.backend)
    scores = runs.write(out, the_scenario, rollout)
    rms = scores["rms_error_rad"]
    print(
        f"{args.scenario}: {rollout.message}; rms error "
        f"{'n/a' if rms is None else f'{rms:.3g} rad'}, "
        f"{scores['steps_per_second']:.0f} steps/s ({rollout.backend}); wrote {out}"
    )
    return EXIT_DIVERGED if rollout.diverged else 0


def command_show(args):
    """Print the fully resolved scenario as TOML."""
    print(scenario.to_toml(scenario.load(args.scenario, args.assignments)), end="")
    return 0


def command_scenarios(args):
    """List the built-in scenarios."""
    for name in scenario.builtin_names():
        print(f"{name:20s} {scenario.load(name).description}")
    return 0


def build_parser():
    parser = argparse.ArgumentParser(
        prog="exo",
        description="Simulate a hydraulic hip exoskeleton in MuJoCo: a delayed-observer "
        "sliding-mode controller drives the valve current of a rotary servo.",
    )
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    run = commands.add_parser("run", help="run a scenario headless and write a run folder")
    _add_scenario_arguments(run)
    run.add_argument("--out", required=True, help="output folder for the run's files")
    run.add_argument("--force", action="store_true", help="overwrite a non-empty output folder")
    run.add_argument(
        "--backend",
        choices=["auto", "native", "python"],
        default=None,
        help="closed-loop implementation (default: the scenario's, auto)",
    )
    run.set_defaults(handler=command_run)

    show = commands.add_parser("show", help="print the fully resolved scenario as TOML")
    _add_scenario_arguments(show)
    show.set_defaults(handler=command_show)

    listing = commands.add_parser("scenarios", help="list the built-in scenarios")
    listing.set_defaults(handler=command_scenarios)
    return parser


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        return args.handler(args)
    except (scenario.ScenarioError, files.OutputExistsError) as error:
        print(f"exo: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("exo: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
