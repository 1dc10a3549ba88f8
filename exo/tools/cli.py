"""The ``exo`` command line.

Exit codes: 0 success; 2 bad input or an output that cannot be written (one line on stderr
names the problem, nothing is written); 3 the run diverged (its files are written); 4
rendering failed (the other files are written); 130 interrupted by Ctrl-C (SIGINT) and 143
terminated (SIGTERM), finished work kept and no temporary file left.
"""

import argparse
import contextlib
import faulthandler
import math
import os
import pathlib
import signal
import sys
import warnings

from exo.sim import scenario
from exo.tools import files

EXIT_USAGE = 2
EXIT_DIVERGED = 3
EXIT_RENDERING = 4
EXIT_INTERRUPTED = 130
EXIT_TERMINATED = 143
RUN_OUTPUTS = (
    "scenario.toml", "trace.csv", "trace.csv-metadata.json", "metrics.json", "run.json",
    "plot.png", "video.mp4",
)  # fmt: skip


class RenderingFailed(RuntimeError):
    """Rendering failed after the run's other files were written."""


class Terminated(KeyboardInterrupt):
    """SIGTERM, handled as Ctrl-C is: what is finished is kept."""


AGAIN_AFTER = 0.1  # s: an unanswered Ctrl-C or SIGTERM is raised again this often
_unanswered = []  # the signal whose exception no handler of the command line has taken yet


def _interrupt(number, frame):
    """Ctrl-C (KeyboardInterrupt) or SIGTERM (:class:`Terminated`), raised again every
    :data:`AGAIN_AFTER` s (SIGALRM, :func:`_interrupt_again`) until the command line's
    handler takes it: C code can drop an exception raised inside it (Cython's and numba's
    module set-up, a ctypes callback), and the command would run on as if never stopped."""
    if not _unanswered:
        signal.setitimer(signal.ITIMER_REAL, AGAIN_AFTER, AGAIN_AFTER)
    _unanswered[:] = [number]
    raise Terminated() if number == signal.SIGTERM else KeyboardInterrupt()


def _interrupt_again(number, frame):
    if isinstance(sys.exception(), KeyboardInterrupt):
        _answered()  # being handled: the cleanup of an except block runs on undisturbed
    elif _unanswered:
        signal.raise_signal(_unanswered[0])  # through the handler in place (held or not)


def _answered():
    signal.setitimer(signal.ITIMER_REAL, 0)
    _unanswered.clear()


def _unraisable(unraisable):
    """An ignored exception is printed, but not a Ctrl-C or SIGTERM dropped where Python
    cannot raise it (a ctypes callback): :func:`_interrupt_again` raises it again."""
    if not isinstance(unraisable.exc_value, KeyboardInterrupt):
        sys.__unraisablehook__(unraisable)


def interrupted(error, kept):
    """Say what an interrupted command kept; returns its exit code."""
    _answered()
    print(f"exo: {'terminated' if isinstance(error, Terminated) else 'interrupted'}; {kept}",
          file=sys.stderr)  # fmt: skip
    return EXIT_TERMINATED if isinstance(error, Terminated) else EXIT_INTERRUPTED


def _set_argument(parser, help):
    """``--set KEY=VALUE``, repeatable, into ``args.assignments``."""
    parser.add_argument(
        "--set", dest="assignments", action="append", default=[], metavar="KEY=VALUE", help=help
    )


def _scenario_arguments(parser):
    """The scenario (positional) and ``--set``."""
    parser.add_argument(
        "scenario",
        help="a built-in scenario name (see 'exo scenarios'), a .toml file, or a run "
        "folder's scenario.toml",
    )
    _set_argument(
        parser, "override a scenario key, value in TOML syntax, SI units (e.g. sensor.delay=1.0 "
        "for a 1 s delay); repeatable; 'exo show SCENARIO' lists every key",
    )  # fmt: skip


VIDEO_DEFAULTS = {"fps": 30, "width": 640, "height": 480, "camera": "side"}


def _video_arguments(parser, defaults="default"):
    """The video's frame rate, size, camera and overlay; ``defaults`` says where unset
    ones come from (None in args until :func:`_video_defaults` fills them)."""
    parser.add_argument("--fps", type=int, help=f"video frames per simulated second ({defaults} "
                        f"{VIDEO_DEFAULTS['fps']})")  # fmt: skip
    parser.add_argument("--width", type=int, help=f"video width, pixels, even ({defaults} "
                        f"{VIDEO_DEFAULTS['width']})")  # fmt: skip
    parser.add_argument("--height", type=int, help=f"video height, pixels, even ({defaults} "
                        f"{VIDEO_DEFAULTS['height']})")  # fmt: skip
    parser.add_argument("--camera", help=f"model camera to render from ({defaults} "
                        f"{VIDEO_DEFAULTS['camera']})")  # fmt: skip
    parser.add_argument(
        "--no-overlay", dest="overlay", action="store_false",
        help="no text overlay (time, delay, error, pressure)",
    )  # fmt: skip


def _video_defaults(args, kept=None):
    """Fill the unset video arguments from ``kept`` (a run's), then the defaults."""
    for name, default in VIDEO_DEFAULTS.items():
        if getattr(args, name) is None:
            setattr(args, name, (kept or {}).get(name, default))


def _check_video_arguments(args):
    if not 1 <= args.fps <= 240:
        raise scenario.ScenarioError(f"--fps must be within 1..240, got {args.fps}")
    for name in ("width", "height"):
        value = getattr(args, name)
        if not 16 <= value <= 4096 or value % 2:
            raise scenario.ScenarioError(f"--{name} must be even and within 16..4096, got {value}")


def _render(run_dir, path, args):
    from exo.tools import video

    try:
        frames = video.render_run_folder(
            run_dir, path, args.width, args.height, args.fps, args.camera, args.overlay
        )
    except (video.RenderingError, video.VideoWriteError) as failure:
        raise RenderingFailed(str(failure)) from None
    return frames


def _warn(the_scenario):
    for line in the_scenario.warnings:
        print(f"exo: warning: {line}", file=sys.stderr)


def command_run(args):
    """Run a scenario headless; write its run folder, and a video and a plot if asked."""
    _video_defaults(args)
    if args.video:
        _check_video_arguments(args)
    the_scenario = scenario.load(args.scenario, args.assignments)
    _warn(the_scenario)
    from exo.sim import plant, simulation
    from exo.tools import progress, runs

    if args.video:
        from exo.tools import video

        video.check_camera(plant.plant_model(the_scenario), args.camera)
    written = []
    if args.out is None:
        args.out = default_run_folder(args.scenario)
    with files.claim(args.out, args.force, RUN_OUTPUTS) as out:
        try:
            simulating = progress.Simulating(the_scenario)
            try:
                rollout = simulation.simulate(the_scenario, args.backend, simulating)
            finally:
                simulating.close()
            video_settings = {name: getattr(args, name) for name in VIDEO_DEFAULTS}
            scores = runs.write(out, the_scenario, rollout, video_settings if args.video else None)
            written += [
                "metrics.json", "trace.csv", "trace.csv-metadata.json", "scenario.toml", "run.json"
            ]  # fmt: skip
            if args.plot:
                from exo.tools import plots  # matplotlib takes most of a second to import

                try:
                    plots.plot_rollout(rollout, the_scenario, out / "plot.png")
                except OSError as error:  # a full disk: the run's files are kept
                    raise RenderingFailed(
                        f"cannot write '{out / 'plot.png'}' ({error.strerror}); kept "
                        f"{', '.join(written)} in {out}/"
                    ) from None
                written.append("plot.png")
            if args.video:
                frames = _render(out, out / "video.mp4", args)
                written.append(f"video.mp4 ({frames} frames)")
        except KeyboardInterrupt as error:
            kept = f"kept {', '.join(written)} in {out}/" if written else "nothing was written"
            return interrupted(error, kept)
    for line in rollout.warnings:
        print(f"exo: warning: {line}", file=sys.stderr)
    print(_run_report(args, the_scenario, rollout, scores, out, written))
    return EXIT_DIVERGED if rollout.diverged else 0


def _run_report(args, the_scenario, rollout, scores, out, written):
    """What ``exo run`` prints: the scenario, its scores and the files written."""
    rms, peak = scores["rms_error_deg"], scores["max_abs_pressure_pa"]
    if rms is None:
        start = the_scenario.metrics.start
        scored = f"n/a (nothing scored: the run ends before metrics.start = {start:g} s)"
    else:
        scored = f"{rms:.3f} deg"
    overrides = f" with {', '.join(args.assignments)}" if args.assignments else ""
    return (
        f"{args.scenario}{overrides}\n"
        f"  {rollout.message}: RMS hip error {scored}, "
        f"peak pressure {'n/a' if peak is None else f'{peak / 1e6:.2f} MPa'}, "
        f"{scores['steps_per_second']:,.0f} steps/s ({rollout.backend})\n"
        f"  wrote {out}/: {', '.join(written)}"
    )


def command_render(args):
    """Render the video of a saved run folder."""
    from exo.tools import runs

    run_dir = pathlib.Path(args.run)
    _video_defaults(args, runs.video_settings(run_dir))
    _check_video_arguments(args)
    path = pathlib.Path(args.out) if args.out else run_dir / "video.mp4"
    if path.is_dir() or path.suffix != ".mp4":
        raise scenario.ScenarioError(f"--out '{path}': the video must be a file ending in .mp4")
    from exo.sim import plant
    from exo.tools import video

    video.check_camera(plant.plant_model(runs.read(run_dir)[0]), args.camera)
    # held while the video is written into the run folder (no run --force meanwhile), by
    # this process or, in a fallback's fresh process, by the render that started it
    held = path.parent.resolve() == run_dir.resolve() and not os.environ.get(
        video.ONLY_THIS_BACKEND
    )
    try:
        with files.claim(run_dir, keep=True) if held else contextlib.nullcontext():
            frames = _render(run_dir, path, args)
    except KeyboardInterrupt as error:
        return interrupted(error, f"no video written to {path}")
    print(f"wrote {path} ({frames} frames, {args.width}x{args.height} at {args.fps} fps)")
    return 0


def command_view(args):
    """Show a scenario's closed loop live in MuJoCo's viewer."""
    if not 0.01 <= args.speed <= 100:
        raise scenario.ScenarioError(f"--speed must be within 0.01..100, got {args.speed}")
    the_scenario = scenario.load(args.scenario, args.assignments)
    _warn(the_scenario)
    from exo.tools import view

    try:
        rollout = view.view(the_scenario, args.backend, args.speed, args.exit_at_end)
    except view.NoDisplay as error:
        raise scenario.ScenarioError(str(error)) from None
    simulated = rollout.steps * the_scenario.timestep
    print(f"{args.scenario}: {rollout.message} at t = {simulated:.2f} s")
    return EXIT_DIVERGED if rollout.diverged else 0


def command_sweep(args):
    """Run a scenario over the product of grids of keys, on every core."""
    from exo.tools import sweep

    try:
        results = sweep.run(
            args.scenario, args.grid, args.assignments, args.out, workers=args.workers,
            force=args.force, keep_traces=args.traces, plot=args.plot, backend=args.backend,
            resume=args.resume,
        )  # fmt: skip
    except KeyboardInterrupt as error:
        table = pathlib.Path(args.out) / "results.csv"
        kept = len(table.read_text().splitlines()) - 1 if table.is_file() else 0
        return interrupted(error, f"{kept} finished runs kept in {table}; --resume runs the others")
    counts = {
        status: sum(r.status == status for r in results) for status in ("ok", "diverged", "failed")
    }
    print(
        f"{len(results)} runs: {counts['ok']} ok, {counts['diverged']} diverged, "
        f"{counts['failed']} failed; wrote {args.out}/results.csv"
    )
    return 0


def command_bench(args):
    """Measure steps per second against bare MuJoCo, and batch scaling."""
    import json

    from exo.tools import benchmark

    for name, value in (("--repeats", args.repeats), ("--steps", args.steps)):
        if value < 1:
            raise scenario.ScenarioError(f"{name} must be at least 1, got {value}")
    figures = benchmark.measure(
        args.repeats, args.steps, args.workers, name=args.scenario, assignments=args.assignments
    )
    print(json.dumps(figures, indent=2) if args.json else benchmark.report(figures))
    return 0


def _penalties(texts):
    """The objective's weights of ``--penalty NAME=WEIGHT`` texts, the others the defaults."""
    from exo.tools import tune

    weights = dict(tune.DEFAULT_WEIGHTS)
    for text in texts:
        name, _, value = text.partition("=")
        if name not in tune.DEFAULT_WEIGHTS:
            raise scenario.ScenarioError(
                f"--penalty {name}: unknown; choose from {', '.join(tune.DEFAULT_WEIGHTS)}"
            )
        try:
            weights[name] = float(value)
        except ValueError:
            raise scenario.ScenarioError(f"--penalty {name}: weight must be a number") from None
        if not (math.isfinite(weights[name]) and weights[name] >= 0):
            raise scenario.ScenarioError(
                f"--penalty {name}: weight must be a finite number >= 0, got {value}"
            )
    return weights


def command_tune(args):
    """Tune the controller's gains with Optuna over a set of conditions."""
    from exo.tools import tune

    weights = _penalties(args.penalty)
    if args.trials < 1:
        raise scenario.ScenarioError(f"--trials must be at least 1, got {args.trials}")
    if args.seed < 0:
        raise scenario.ScenarioError(f"--seed must be at least 0, got {args.seed}")
    study = tune.Study(
        scenario=args.scenario, trials=args.trials, out=args.out,
        assignments=tuple(args.assignments), params=tuple(args.param),
        conditions=tuple(args.condition) or tune.DEFAULT_CONDITIONS,
        holdout=tuple(args.holdout) or tune.DEFAULT_HOLDOUT, weights=weights,
        seed=args.seed, sampler=args.sampler, workers=args.workers, dask=args.dask,
        storage=args.storage, resume=args.resume, force=args.force,
    )  # fmt: skip
    try:
        summary = tune.run(study)
    except KeyboardInterrupt as error:
        return interrupted(error, f"the finished trials are kept; --resume continues the study in "
                           f"{args.out}")  # fmt: skip
    print(_tune_report(summary, args.out))
    return 0


def _tune_report(summary, out):
    """What ``exo tune`` prints: the best objective, default against tuned RMS, the files."""
    lines = [f"{summary['trials']} trials, best objective {summary['best_value']:.4g}"]
    for group in ("tuning", "holdout"):
        if group in summary:
            g = summary[group]
            lines.append(
                f"  {group} conditions: mean RMS {g['default_mean_rms_deg']:.3f} deg (default) -> "
                f"{g['tuned_mean_rms_deg']:.3f} deg (tuned), {100 * g['rms_reduction']:.0f} % lower"
            )
    lines.append(f"  wrote {out}/best.toml (exo run accepts it), trials.csv, history.png, "
                 "comparison.png, summary.json")  # fmt: skip
    return "\n".join(lines)


def command_identify(args):
    """Identify the named keys of a scenario's plant from a rig's log."""
    from exo.tools import identify

    raw = scenario.apply_assignments(scenario.load_raw(args.scenario), args.assignments)
    base = scenario.validate(raw)
    _warn(base)
    log, notices, assumed = identify.check_log(identify.read_log(args.data), base, args.data)
    for kind, lines in (("notice", notices), ("warning", assumed)):
        for line in lines:
            print(f"exo: {kind}: {line}", file=sys.stderr)
    with files.claim(args.out, args.force, identify.OUTPUTS) as out:
        try:
            summary, identified, fitted, warnings = identify.identify(raw, log, args.param)
            identify.write(out, identified, summary, log, fitted, pathlib.Path(args.data).name)
        except KeyboardInterrupt as error:
            return interrupted(error, "nothing was written")
    for line in warnings:
        print(f"exo: warning: {line}", file=sys.stderr)
    print(_identify_report(summary, args, out))
    return 0


def _identify_report(summary, args, out):
    """What ``exo identify`` prints: each key's value and interval, the residual, the files."""
    lines = [f"{args.scenario}: identified from {args.data} ({summary['samples']} samples, "
             f"{summary['rollouts']} rollouts)"]  # fmt: skip
    for key, entry in summary["parameters"].items():
        if entry["identifiable"]:
            low, high = entry["ci95"]
            lines.append(f"  {key} = {entry['value']:.6g}  (95 %: {low:.6g} .. {high:.6g})")
        else:
            lines.append(f"  {key}: not identifiable from this log")
    rms = ", ".join(f"{name} {value:.3g}" for name, value in summary["residual_rms"].items())
    lines.append(f"  residual RMS: {rms}")
    if summary["beliefs"]:
        lines.append("  the controller believes them: " + ", ".join(summary["beliefs"]))
    lines.append(f"  wrote {out}/: identification.json, identified.toml (exo run and exo tune "
                 "accept it), identification.png")  # fmt: skip
    return "\n".join(lines)


def command_show(args):
    """Print the scenario as TOML, its derived keys as comments; optionally write its
    resolved plant model."""
    the_scenario = scenario.load(args.scenario, args.assignments)
    _warn(the_scenario)
    if args.model:
        _write_model(the_scenario, pathlib.Path(args.model))
    print(scenario.to_toml(the_scenario, comments=True), end="")
    return 0


def _write_model(the_scenario, path):
    """The scenario's plant as MJCF (.xml, for reading and viewing) or as MuJoCo's exact
    binary (.mjb)."""
    import mujoco

    from exo.sim import plant

    if path.suffix not in (".xml", ".mjb"):
        raise scenario.ScenarioError(f"--model '{path}': the file must end in .xml or .mjb")
    if path.suffix == ".xml":
        files.write_text(path, plant.domain(the_scenario).spec(the_scenario).to_xml())
    else:
        with files.atomic_path(path) as temporary:
            mujoco.mj_saveModel(plant.plant_model(the_scenario), str(temporary), None)


def command_scenarios(args):
    """List the built-in scenarios."""
    names = scenario.builtin_names()
    width = max(map(len, names))
    for name in names:
        print(f"{name:{width}s}  {scenario.load(name).description}")
    return 0


def _version():
    import importlib.metadata

    try:
        return importlib.metadata.version("hydraulic-exo")
    except importlib.metadata.PackageNotFoundError:
        return "unknown (not installed)"


def _out_argument(parser, help="output folder", required=True):
    """``--out DIR``, required unless the command has a default."""
    parser.add_argument("--out", required=required, metavar="DIR", help=help)


def default_run_folder(name, now=None):
    """``runs/NAME-YYYYmmdd-HHMMSS`` in the working folder: NAME is the scenario's (a run
    folder's scenario.toml is named by its folder)."""
    import datetime

    path = pathlib.PurePath(name)
    stem = path.parent.name if path.name == "scenario.toml" and path.parent.name else path.stem
    stamp = (now or datetime.datetime.now()).strftime("%Y%m%d-%H%M%S")
    return str(pathlib.Path("runs") / f"{stem or 'run'}-{stamp}")


def _force_argument(parser, help="overwrite a non-empty output folder"):
    """``--force``: replace what an earlier command left in ``--out``."""
    parser.add_argument("--force", action="store_true", help=help)


def _workers_argument(parser, what):
    """``--workers N``, the parallel ``what`` (default: the cores)."""
    parser.add_argument("--workers", type=int, default=None, help=f"{what} (default: cores)")


def _backend_argument(parser, default, help):
    """``--backend`` of the closed loop."""
    parser.add_argument(
        "--backend", choices=["auto", "native", "python"], default=default, help=help
    )


def _plot_argument(parser, help):
    """``--plot``: also plot what ``help`` says."""
    parser.add_argument("--plot", action="store_true", help=help)


def _resume_argument(parser, help):
    """``--resume``: continue in the output folder."""
    parser.add_argument("--resume", action="store_true", help=help)


def add_run_parser(commands):
    """``exo run``."""
    run = commands.add_parser(
        "run", help="run a scenario headless and write a run folder",
        description="Run a scenario and write DIR/metrics.json, trace.csv (1 kHz, SI units), "
        "scenario.toml (resolved: 'exo run DIR/scenario.toml' repeats it) and run.json.",
    )  # fmt: skip
    _scenario_arguments(run)
    _out_argument(run, "output folder (default: runs/SCENARIO-YYYYmmdd-HHMMSS)", required=False)
    _force_argument(run)
    run.add_argument("--video", action="store_true", help="also render DIR/video.mp4")
    _plot_argument(run, "also plot DIR/plot.png (angle, error, pressure, valve current)")
    _backend_argument(
        run, None, "closed-loop implementation (default: the scenario's, auto = native if "
        "numba works and the run has 3000 steps or more)",
    )  # fmt: skip
    _video_arguments(run)
    run.set_defaults(handler=command_run)


def add_render_parser(commands):
    """``exo render``."""
    render = commands.add_parser(
        "render", help="render the video of a saved run folder",
        description="Render RUN/video.mp4 from a run folder's trace (offscreen, MUJOCO_GL).",
    )  # fmt: skip
    render.add_argument("run", metavar="RUN", help="a run folder written by 'exo run'")
    render.add_argument("--out", default=None, help="video file (default RUN/video.mp4)")
    _video_arguments(render, "default: the run's, else")
    render.set_defaults(handler=command_render)


def add_view_parser(commands):
    """``exo view``."""
    view = commands.add_parser(
        "view", help="watch a scenario's closed loop live in MuJoCo's viewer",
        description="Step a scenario's closed loop in real time in MuJoCo's passive viewer, "
        "with the reference ghost and the main signals; needs a display (headless: "
        "xvfb-run -a exo view SCENARIO). Writes nothing.",
    )  # fmt: skip
    _scenario_arguments(view)
    view.add_argument("--speed", type=float, default=1.0,
                      help="simulated seconds per wall-clock second (0.01..100)")  # fmt: skip
    view.add_argument(
        "--exit-at-end", action="store_true",
        help="close the window when the scenario ends (default: keep it open)",
    )  # fmt: skip
    _backend_argument(view, None, "closed-loop implementation (default: the scenario's)")
    view.set_defaults(handler=command_view)


def add_sweep_parser(commands):
    """``exo sweep``."""
    sweep = commands.add_parser(
        "sweep", help="run a scenario over grids of keys on every core",
        description="Run the product of the grids; write DIR/results.csv and DIR/runs/NNN/.",
    )  # fmt: skip
    _scenario_arguments(sweep)
    sweep.add_argument(
        "--grid", action="append", required=True, metavar="KEY=V1,V2,...",
        help="values of one key (TOML syntax, SI units), e.g. sensor.delay=0.2,0.5,1.0 (s); "
        "repeatable: the product is run",
    )  # fmt: skip
    _out_argument(sweep)
    _force_argument(sweep)
    _resume_argument(
        sweep, "continue the sweep in DIR: run only the runs results.csv does not hold yet"
    )
    _workers_argument(sweep, "parallel runs")
    sweep.add_argument("--traces", action="store_true", help="keep each run's trace.csv")
    _backend_argument(
        sweep, "auto", "auto/native: threads over the compiled loop; python: processes"
    )
    _plot_argument(sweep, "plot the error against the first grid key and the overlaid trajectories")
    sweep.set_defaults(handler=command_sweep)


def add_bench_parser(commands):
    """``exo bench``."""
    bench = commands.add_parser(
        "bench", help="steps per second of the closed loop against bare MuJoCo",
        description="Measure, in one process on a scenario's plant: bare mj_step, the hydraulic "
        "actuator, the Python and native closed loops with either servo model (steps/s and "
        "ratios), the real-time factor, batch throughput on 1 and all cores, and a 10 s "
        "rollout's wall time (s).",
    )  # fmt: skip
    bench.add_argument(
        "--scenario", default="hip-gait", help="the scenario to measure on (default hip-gait)"
    )
    _set_argument(bench, "override a scenario key (repeatable)")
    bench.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    bench.add_argument("--repeats", type=int, default=5, help="repeats per figure (median taken)")
    bench.add_argument("--steps", type=int, default=100_000, help="physics steps per measurement")
    _workers_argument(bench, "batch workers")
    bench.set_defaults(handler=command_bench)


def add_tune_parser(commands):
    """``exo tune``."""
    tune = commands.add_parser(
        "tune", help="tune the controller's gains with Optuna over conditions",
        description="Tune the gains against the mean, over the conditions, of the RMS hip error "
        "(deg) plus penalties for pressure limits, valve saturation and chattering. Each trial's "
        "conditions run as one batch on all cores, or on a Dask cluster with --dask.",
    )  # fmt: skip
    _scenario_arguments(tune)
    tune.add_argument("--trials", type=int, required=True, help="trials in the study (in total)")
    _out_argument(tune, "output folder (holds the study)")
    tune.add_argument(
        "--param", action="append", default=[], metavar="KEY=LOW:HIGH[:log]",
        help="a dimension of the search space in the key's units (repeatable; default: SMC "
        "lambda1, lambda2, reaching and switching gains, boundary layer, observer L1*D and "
        "delay ratio)",
    )  # fmt: skip
    tune.add_argument(
        "--condition", action="append", default=[], metavar="KEY=V1,V2,...",
        help="a grid of the conditions every trial runs (product; default "
        "sensor.delay=0.2,0.8,1.5 s x plant.leg_mass_scale=0.8,1.2)",
    )  # fmt: skip
    tune.add_argument(
        "--holdout", action="append", default=[], metavar="KEY=V1,V2,...",
        help="held-out conditions to confirm on (default sensor.delay=0.5,1.0 s x "
        "plant.leg_mass_scale=0.9,1.1)",
    )  # fmt: skip
    tune.add_argument(
        "--penalty", action="append", default=[], metavar="NAME=WEIGHT",
        help="objective weights: pressure, saturation (deg per unit time fraction), chattering "
        "(deg per V/s), diverged (deg)",
    )  # fmt: skip
    tune.add_argument("--sampler", choices=["tpe", "cmaes"], default="tpe", help="Optuna sampler")
    tune.add_argument("--seed", type=int, default=0, help="sampler seed")
    _workers_argument(tune, "local workers")
    tune.add_argument(
        "--dask", default=None, metavar="ADDRESS", help="Dask scheduler, e.g. tcp://HOST:8786"
    )
    tune.add_argument(
        "--storage", default=None,
        help="Optuna storage URL (default: a journal file DIR/study.journal)",
    )  # fmt: skip
    _resume_argument(tune, "continue the study in DIR")
    _force_argument(tune, "start afresh in a non-empty DIR")
    tune.set_defaults(handler=command_tune)


def add_identify_parser(commands):
    """``exo identify``."""
    identify = commands.add_parser(
        "identify", help="identify a rig's hydraulics and delay from its log",
        description="Replay a log's valve current open loop through the scenario's plant and "
        "fit the named keys to its late angle (and pressure): a CSV with columns t (s), "
        "valve_current (V), theta_measured (rad) and optionally pressure_measured (Pa), '#' "
        "lines as comments (a run folder's trace.csv is one). Writes DIR/identification.json "
        "(values and 95 % intervals), DIR/identified.toml and DIR/identification.png.",
    )  # fmt: skip
    _scenario_arguments(identify)
    identify.add_argument("--data", required=True, metavar="LOG.csv", help="the rig's log")
    identify.add_argument(
        "--param", action="append", default=[], metavar="KEY[=LOW:HIGH]",
        help="a key to identify: plant.hydraulics.*, plant.inertia, plant.leg_mass_scale or "
        "sensor.delay, with bounds in its units (default: a third to three times the "
        "scenario's value; the delay 0 to 0.2 s); repeatable",
    )  # fmt: skip
    _out_argument(identify)
    _force_argument(identify, "replace an earlier result in DIR")
    identify.set_defaults(handler=command_identify)


def add_show_parser(commands):
    """``exo show``."""
    show = commands.add_parser(
        "show", help="print the fully resolved scenario as TOML",
        description="Print the scenario with every key explicit; the keys derived from others "
        "follow as comments (a saved scenario derives them again when loaded).",
    )  # fmt: skip
    _scenario_arguments(show)
    show.add_argument(
        "--model", metavar="FILE",
        help="also write the resolved plant model: FILE.xml (MJCF, to read or view; MuJoCo "
        "rounds some values) or FILE.mjb (exact)",
    )  # fmt: skip
    show.set_defaults(handler=command_show)


def add_scenarios_parser(commands):
    """``exo scenarios``."""
    listing = commands.add_parser("scenarios", help="list the built-in scenarios")
    listing.set_defaults(handler=command_scenarios)


SUBCOMMANDS = (
    add_run_parser, add_render_parser, add_view_parser, add_sweep_parser, add_bench_parser,
    add_tune_parser, add_identify_parser, add_show_parser, add_scenarios_parser,
)  # fmt: skip


def build_parser():
    """The ``exo`` parser with every subcommand."""
    parser = argparse.ArgumentParser(
        prog="exo",
        description="Simulate a hydraulic hip exoskeleton in MuJoCo: a sliding-mode "
        "controller on a delay-compensating observer drives the valve current of a rotary "
        "servo that carries a walking leg. SI units throughout (s, rad, Pa, V).",
        epilog="Quick start: exo run hip-gait --video --plot --out runs/gait",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for add_parser in SUBCOMMANDS:
        add_parser(commands)
    return parser


def catch_interrupts():
    """Ctrl-C and SIGTERM raised (again, until taken) as KeyboardInterrupt and Terminated."""
    for number in (signal.SIGINT, signal.SIGTERM):
        signal.signal(number, _interrupt)
    signal.signal(signal.SIGALRM, _interrupt_again)
    sys.unraisablehook = _unraisable


def _one_line_warning(message, category, filename, lineno, file=None, line=None):
    """A Python warning (a library's, or the treadmill's belt search) as the CLI's line."""
    print(f"exo: warning: {message}", file=sys.stderr)


def main(argv=None):
    warnings.showwarning = _one_line_warning
    with contextlib.suppress(AttributeError, OSError, ValueError):  # a stderr with no file
        faulthandler.enable()  # a crash in native code (MuJoCo, the GL driver, the compiled
        # loop) prints each thread's Python stack to stderr instead of nothing
    catch_interrupts()
    try:
        args = build_parser().parse_args(argv)
    except KeyboardInterrupt as error:
        return interrupted(error, "nothing was written")
    try:
        from exo.sim import simulation

        simulation.quiet_mujoco_warnings()  # into each run's warnings, not MUJOCO_LOG.TXT
        if getattr(args, "out", None) is not None and not args.out.strip():
            raise scenario.ScenarioError(f"--out '{args.out}': name the output")
        return args.handler(args)
    except (scenario.ScenarioError, files.OutputExistsError) as error:
        print(f"exo: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    except OSError as error:  # a full disk or a vanished folder while writing
        where = f" '{error.filename}'" if error.filename else ""
        print(f"exo: error: cannot write{where}: {error.strerror or error}", file=sys.stderr)
        return EXIT_USAGE
    except RenderingFailed as error:
        print(f"exo: error: rendering failed: {error}", file=sys.stderr)
        return EXIT_RENDERING
    except KeyboardInterrupt as error:
        return interrupted(error, "finished work is kept")
