"""What every ``ipd-drake`` command shares: the parser and its one-line errors, evaluate and
batch flags, the batch run, the record flags and command (the flag types and their bounds are
:mod:`ipd_drake.commands.flags`).

The commands (this package) and the domains' own commands (``ipd_drake/domains/<domain>/cli.py``)
are thin: parse, load the config, call one package function, print. They build their flags from
here so every command spells them the same way, with the defaults taken from the domain's config
(never copied). This module sits below the domains: it imports method layers only (never a
domain, nor the registry).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

from ipd_drake.commands.flags import (
    MAX_COUNT,
    MAX_ITERATIONS,
    MAX_WORKERS,
    at_most_values,
    count,
    float_in,
    fraction,
    int_in,
    port_number,
    positive_float,
    positive_int_at_most,
    seconds,
    seed_number,
)

# Exit codes: 2 for bad input (files, paths, flags, configs), like argparse's usage errors; 1
# for a planning failure; 130 after Ctrl-C.
EXIT_INPUT_ERROR = 2
EXIT_FAILURE = 1
EXIT_INTERRUPTED = 130

Command = Callable[[argparse.Namespace], int]


def say(*parts, sep: str = " ", end: str = "\n", flush: bool = False, file=None) -> None:
    """What a command shows the person at the terminal (standard output, or ``file``): the one
    place the commands and the domains' command modules write to it; the rest of the package
    logs."""
    stream = sys.stdout if file is None else file
    stream.write(sep.join(map(str, parts)) + end)
    if flush:
        stream.flush()


# --------------------------------------------------------------------------- parser building
class UsageError(Exception):
    """A command-line usage error (unknown flag, bad flag value), reported in one line."""


class ArgumentParser(argparse.ArgumentParser):
    """argparse's parser, whose usage errors are one ``error:`` line naming the command and
    the flag (instead of the usage text and a second line); ``--help`` shows the usage.

    A command's flags may be added when the command is used (``add_command(...,
    arguments=...)``): parsing or showing the help of that command adds them first, so the
    parser of the whole command line is built without loading any domain's modules.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._deferred: list[Callable[[argparse.ArgumentParser], None]] = []

    def defer_arguments(self, add: Callable[[argparse.ArgumentParser], None]) -> None:
        """Calls ``add(self)`` before this parser first parses or formats its help."""
        self._deferred.append(add)

    def _add_deferred(self) -> None:
        while self._deferred:
            self._deferred.pop(0)(self)

    def parse_known_args(self, args=None, namespace=None):  # noqa: D102
        self._add_deferred()
        return super().parse_known_args(args, namespace)

    def format_help(self) -> str:  # noqa: D102
        self._add_deferred()
        return super().format_help()

    def format_usage(self) -> str:  # noqa: D102
        self._add_deferred()
        return super().format_usage()

    def error(self, message: str):  # noqa: D102  (argparse's hook; must not return)
        raise UsageError(f"{self.prog}: {message} (see {self.prog} --help)")


def add_group(subparsers: argparse._SubParsersAction, name: str, help: str
              ) -> argparse._SubParsersAction:
    """Adds a command group (e.g. ``demos``) and returns the action to add its commands to."""
    group = subparsers.add_parser(name, help=help, description=help)
    group.set_defaults(func=None, parser=group)
    return group.add_subparsers(title="commands", metavar="COMMAND")


def add_command(subparsers: argparse._SubParsersAction, name: str, func: Command, help: str,
                *, arguments: Callable[[argparse.ArgumentParser], None] | None = None
                ) -> argparse.ArgumentParser:
    """Adds a command that runs ``func(args) -> int``; returns its parser to add arguments to.

    Args:
        arguments: adds the command's flags when the command is parsed or its help shown
            (needs an :class:`ArgumentParser`); for flags whose defaults come from a domain.
    """
    parser = subparsers.add_parser(name, help=help, description=help)
    parser.set_defaults(func=func, parser=parser)
    if arguments is not None:
        parser.defer_arguments(arguments)
    return parser


# Evaluate flags -> config fields ("planner.max_time_s": a nested field).
EVALUATE_FIELDS = {"demos": "demos", "participants": "participants", "trials": "trials",
                   "sampling": "samplings", "ip_method": "ip_methods", "obstacle": "obstacles",
                   "segment_time_limit": "planner.max_time_s", "seed": "seed",
                   "synthetic_seed": "synthetic_seed", "synthetic_noise": "synthetic_noise_level",
                   "trial_time_budget": "trial_time_budget_s", "out": "out",
                   "segment_planner": "segment_planner", "remedy": "remedy.enabled",
                   "remedy_budget": "remedy.time_budget_s",
                   "strict_intersection_points": "strict_intersection_points",
                   "synthetic_misleading": "synthetic_misleading_share",
                   "smoothing_budget": "smoothing.iterations",
                   "segment_stall": "planner.approach_stall_iterations",
                   "save_paths": "save_paths"}


def add_evaluate_arguments(parser: argparse.ArgumentParser, defaults, *,
                           obstacles: bool = False, segment_planners: bool = False) -> None:
    """The flags of an ``evaluate`` command; each left out keeps the --config / default value.

    Args:
        parser: the command's parser.
        defaults: the domain's default config (its values go into the help texts).
        obstacles: the domain has the obstacle condition.
        segment_planners: offer ``--segment-planner`` (domains with a Euclidean joint-space
            metric, where OMPL's planners apply).
    """
    from ipd_drake.evaluation.config import IP_METHODS, OBSTACLES
    from ipd_drake.sequencing.ipd_relaxation import SAMPLINGS

    parser.add_argument("--config", metavar="FILE.yaml",
                        help="the evaluation as a YAML file (the fields of the domain's "
                             "evaluation config); flags given on the command line override it")
    parser.add_argument("--dump-config", metavar="FILE.yaml",
                        help="write the config in use (file, then flags) to FILE.yaml and exit")
    parser.add_argument("--demos", metavar="PATH",
                        help="folder of participant subfolders (the subfolder name is the "
                             "participant) or of files, published formats or ours; default: "
                             "built-in synthetic demonstrations")
    parser.add_argument("--participants", nargs="+", metavar="P",
                        action=at_most_values(MAX_COUNT), help="default: all found")
    parser.add_argument("--trials", type=count,
                        help=f"per participant and condition ({defaults.trials}; at most "
                             f"{MAX_COUNT})")
    if obstacles:
        parser.add_argument("--obstacle", nargs="+", choices=OBSTACLES, action=at_most_values(),
                            help="obstacle conditions (both)")
    parser.add_argument("--sampling", nargs="+", choices=SAMPLINGS, action=at_most_values(),
                        help="sampling conditions (both)")
    parser.add_argument("--ip-method", nargs="+", choices=IP_METHODS, action=at_most_values(),
                        help="intersection-point methods (all three)")
    parser.add_argument("--segment-time-limit", type=seconds, metavar="S",
                        help="per-segment planning time limit in s (the paper's "
                             f"{defaults.planner.max_time_s:g})")
    parser.add_argument("--seed", type=seed_number, help=f"base seed ({defaults.seed})")
    if segment_planners:
        from ipd_drake.planning.segment import SEGMENT_PLANNERS

        parser.add_argument("--segment-planner", choices=SEGMENT_PLANNERS,
                            help=f"the planner of every segment ({defaults.segment_planner}; "
                                 "OMPL's need the optional ompl package)")
    add_synthetic_arguments(parser, defaults)
    add_method_arguments(parser, defaults)
    parser.add_argument("--out", help=f"output folder ({defaults.out}): trials.db (the trial "
                                      "store), trials.csv, summaries, plots")
    parser.add_argument("--save-paths", action="store_true", default=None,
                        help="also store each trial's planned path (a failed trial's partial "
                             "plan too) and timed trajectory in the trial store, for "
                             "'ipd-drake replay DIR'; does not change results, a --resume may "
                             "add or drop it")
    add_batch_arguments(parser, defaults)


def add_batch_arguments(parser: argparse.ArgumentParser, defaults) -> None:
    """The batch engine's flags: workers or a Dask scheduler, resume, overwrite, the trial
    budget."""
    g = parser.add_argument_group("batch engine")
    g.add_argument("--workers", type=int_in(0, MAX_WORKERS), default=None, metavar="K",
                   help="local worker processes (default: one per available CPU; 0 runs the "
                        "trials in this process, without crash isolation or time budget; at "
                        f"most {MAX_WORKERS})")
    g.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="run the trials on this Dask scheduler's workers instead (needs "
                        "ipd_drake[dask]; start workers with --nthreads 1)")
    g.add_argument("--scheduler-timeout", type=seconds, default=30.0, metavar="S",
                   help="how long to wait for the Dask scheduler to answer and for a worker "
                        "when it has none: at the start, or after every worker left, which "
                        "ends the batch with the trials in flight unrecorded (30)")
    g.add_argument("--resume", action="store_true",
                   help="continue the batch stored in --out: skip its finished trials")
    g.add_argument("--overwrite", action="store_true",
                   help="discard a batch stored in --out and start again")
    g.add_argument("--trial-time-budget", type=seconds, metavar="S",
                   help="wall-clock budget of one trial in s; a trial over it is recorded as a "
                        f"timeout failure ({defaults.trial_time_budget_s:g})")


def add_method_arguments(parser: argparse.ArgumentParser, defaults) -> None:
    """``--remedy``, ``--remedy-budget`` and ``--strict-intersection-points``: the options of
    IPD-Relaxation beyond the paper's protocol (off by default); ``--smoothing-budget``."""
    parser.add_argument("--smoothing-budget", type=int_in(0, MAX_ITERATIONS), metavar="S",
                        help="post-processing budget: shortcut attempts per segment, longest "
                             "detours first, before elastic shortening and densification; "
                             "counted, so results do not depend on the machine's load (0 "
                             f"keeps the planner's path; {defaults.smoothing.iterations})")
    parser.add_argument("--segment-stall", type=int_in(0, MAX_ITERATIONS), metavar="N",
                        help="give up a CBiRRT2 plan once its two trees have not come closer "
                             "for N iterations: segments whose ends the free manifold does not "
                             "connect fail sooner, a few feasible ones fail too (0 = off, the "
                             "paper's protocol; "
                             f"{getattr(defaults.planner, 'approach_stall_iterations', 0)})")
    parser.add_argument("--remedy", action="store_true", default=None,
                        help="retry a failed segment from a redrawn intersection point, other "
                             "keyframe modes first (off: the paper's protocol)")
    parser.add_argument("--remedy-budget", type=seconds, metavar="S",
                        help="wall-clock budget of one plan with its retries in s "
                             f"({defaults.remedy.time_budget_s:g})")
    parser.add_argument("--strict-intersection-points", action="store_true", default=None,
                        help="the paper's reading: an intersection point off a segment's "
                             "manifold fails the segment (off: CBiRRT2 steps onto it)")


def add_synthetic_arguments(parser: argparse.ArgumentParser, defaults) -> None:
    """``--synthetic-seed``, ``--synthetic-noise`` and ``--synthetic-misleading``: vary the
    built-in demonstrators."""
    from ipd_drake.evaluation.config import MAX_SYNTHETIC_NOISE

    parser.add_argument("--synthetic-seed", type=seed_number, metavar="S",
                        help="seed of the synthetic demonstrators (default: the base seed)")
    parser.add_argument("--synthetic-noise", type=float_in(0.0, MAX_SYNTHETIC_NOISE),
                        metavar="L",
                        help="noise level of the synthetic demonstrators, a multiplier of "
                             f"every human-like imperfection ({defaults.synthetic_noise_level:g};"
                             f" at most {MAX_SYNTHETIC_NOISE:g};"
                             " 0 = an ideal demonstrator)")
    parser.add_argument("--synthetic-misleading", type=fraction, metavar="SHARE",
                        help="share of each synthetic participant's demonstrations that take "
                             "the intersection dooming a later segment "
                             f"({defaults.synthetic_misleading_share:g})")


def add_demo_arguments(parser: argparse.ArgumentParser, defaults, *, out: str,
                       out_help: str) -> None:
    """The flags every ``demo`` command shares: the demonstrations, the condition, the seed.

    Args:
        parser: the command's parser.
        defaults: the domain's default evaluation config (its values go into the help texts).
        out, out_help: the default output folder and what goes there.
    """
    from ipd_drake.evaluation.config import IP_METHODS
    from ipd_drake.sequencing.ipd_relaxation import SAMPLINGS

    parser.add_argument("--demos", metavar="PATH", help="real demonstrations instead of "
                        "synthetic ones (a file, a folder, or a folder of participant folders)")
    parser.add_argument("--participant", help="which participant of --demos (default: the "
                        "first)")
    from ipd_drake.evaluation.config import MAX_SYNTHETIC

    parser.add_argument("--num-demos", type=positive_int_at_most(MAX_SYNTHETIC),
                        default=defaults.synthetic_demos_per_participant,
                        help="synthetic demonstrations "
                             f"({defaults.synthetic_demos_per_participant})")
    add_synthetic_arguments(parser, defaults)
    parser.add_argument("--ip-method", default="OO", choices=IP_METHODS,
                        help="intersection-point method (OO)")
    parser.add_argument("--sampling", default="biased", choices=SAMPLINGS)
    add_method_arguments(parser, defaults)
    parser.add_argument("--seed", type=seed_number, default=0)
    parser.add_argument("--out", default=out, help=f"output folder for {out_help}")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace an existing output file that ipd-drake did not write")
    parser.add_argument("--trajectory-out", metavar="FILE",
                        help="write the timed trajectory (times, positions, velocities, joint "
                             "names per robot; the format of ipd_drake.trajectories.format, "
                             "gzip-compressed when FILE ends in .gz)")


def trajectory_out(args: argparse.Namespace) -> Path | None:
    """``--trajectory-out``'s file, its folder checked (created) before planning; None without
    the flag.

    Raises:
        ValueError: the folder cannot be created or written, or FILE is a folder (names the
            flag).
    """
    from ipd_drake.atomic import output_folder

    text = getattr(args, "trajectory_out", None)
    if text is None:
        return None
    path = Path(text)
    if not path.name or path.is_dir():
        raise ValueError(f"--trajectory-out {text}: give a file name, not a folder")
    output_folder(path.parent if str(path.parent) else ".", flag="--trajectory-out")
    from ipd_drake.outputs import check_output

    check_output(path, inputs=[getattr(args, "demos", None) or ""],
                 overwrite=getattr(args, "overwrite", False), flag="--trajectory-out")
    return path


def say_trajectory(execution, path: Path | None) -> None:
    """Prints a demo's timed trajectory (duration, peak speed, timing, re-validation) and
    writes it to ``path`` (``--trajectory-out``) when the plan was timed."""
    if execution is None or execution.trajectory is None:
        if path is not None:
            say(f"trajectory: none to write to {path} (the plan failed)")
        return
    traj, check = execution.trajectory, execution.validation
    timing = ", ".join(f"{t}" for t in traj.timing)
    say(f"timed trajectory: {traj.duration_s:.2f} s for {', '.join(r.name for r in traj.robots)}"
        f"; peak speed {100 * check.peak_speed_share:.0f} % of its limit; segments: {timing}")
    say("re-validation at the control rate: " + ("passed" if check.success else check.reason))
    if path is not None:
        from ipd_drake.trajectories.format import save_trajectory

        say(f"trajectory: {save_trajectory(path, traj)}")


def demo_config(args: argparse.Namespace, schema):
    """The config of a ``demo`` command: one participant (the first of ``--demos``, or one
    synthetic demonstrator seeded by ``--synthetic-seed`` or else ``--seed``).

    Raises:
        ConfigError: a value is invalid (names the field).
    """
    config = schema()
    config.demos = args.demos or ""
    config.synthetic_participants = 1
    config.synthetic_demos_per_participant = args.num_demos
    config.participants = [args.participant] if args.participant else []
    if args.synthetic_seed is not None:
        config.synthetic_seed = args.synthetic_seed
    else:
        config.seed = args.seed
    for flag in ("synthetic_noise", "synthetic_misleading", "remedy", "remedy_budget",
                 "strict_intersection_points", "smoothing_budget", "segment_stall"):
        value = getattr(args, flag, None)
        if value is not None:
            _set_field(config, EVALUATE_FIELDS[flag], value)
    config.validate()
    return config


def _set_field(config, dotted: str, value) -> None:
    *parents, name = dotted.split(".")
    target = config
    for p in parents:
        target = getattr(target, p)
    setattr(target, name, value)


def evaluation_config(args: argparse.Namespace, schema):
    """The evaluation config: ``--config FILE`` (YAML) if given, then every flag given on top.

    With ``--dump-config FILE`` the config in use is written there (the caller exits).

    Raises:
        ConfigError: the file or a flag's value is invalid (names the file or field).
    """
    from ipd_drake.evaluation.config import ConfigError, load_config

    config = load_config(schema, filename=args.config) if args.config else schema()
    given = {}  # config field -> the flag that set it
    for flag, field in EVALUATE_FIELDS.items():
        value = getattr(args, flag, None)
        if value is not None:
            _set_field(config, field, value)
            given[field] = "--" + flag.replace("_", "-")
    try:
        config.validate()
    except ConfigError as e:  # name the flag (or the file) the bad value came from
        message = str(e)
        field = message.split(" ", 1)[0].rstrip(":")
        if field in given:
            rest = message[len(field):]
            raise ConfigError(given[field] + (rest if rest.startswith(":") else f":{rest}")
                              ) from None
        if args.config:
            raise ConfigError(f"{args.config}: {message}") from None
        raise
    return config


def dump_config_if_asked(args: argparse.Namespace, config) -> bool:
    """Writes the config to ``--dump-config`` when given; True when it did (exit then)."""
    if not getattr(args, "dump_config", None):
        return False
    from ipd_drake.evaluation.config import dump_config

    path = dump_config(config, args.dump_config)
    say(f"wrote {path}")
    return True


def run_evaluate_command(args: argparse.Namespace, schema, *, load_participants, build_task,
                         domain: str, report_spec, desc: str) -> int:
    """An ``evaluate DOMAIN`` command: the config (file, then flags), the demonstrations, the
    batch in ``config.out``, the report (printed).

    Args:
        args: the parsed flags (of :func:`add_evaluate_arguments`).
        schema: the domain's evaluation config type.
        load_participants: config -> {participant: demonstrations}.
        build_task: (config, demonstrations by participant) -> (batch task, trial keys).
        domain, report_spec: the report section of the domain's rows.
        desc: the progress bar's label.
    """
    from ipd_drake.atomic import output_folder

    config = evaluation_config(args, schema)
    if dump_config_if_asked(args, config):
        return 0
    out = output_folder(config.out, flag="--out")
    task, keys = build_task(config, load_participants(config))
    result, code = run_batch_command(args, config, task, keys, desc=desc,
                                     report_specs={domain: report_spec})
    if result is not None:
        say((out / "summary.md").read_text(encoding="utf-8"))
    return code


def finish_replay(args: argparse.Namespace, meshcat, *, success: bool, show, html) -> None:
    """The end of a Sawyer ``demo``: the successful run drawn by ``show()`` and written as the
    static page ``html``; with ``--meshcat`` the live page is served until Ctrl-C."""
    from ipd_drake.viz.meshcat import export_static_html, serve_until_interrupted

    if success:
        show()
        say(f"replay: {export_static_html(meshcat, html)} (opens in a browser without a "
              "server)")
    if args.meshcat:
        say(f"Meshcat: {meshcat.web_url()} (localhost only); Ctrl-C to stop", flush=True)
        serve_until_interrupted(meshcat)


def run_batch_command(args: argparse.Namespace, config, task, keys, *, desc: str,
                      report_specs: dict | None = None, report: bool = True):
    """Runs a batch for an ``evaluate`` command: store in ``config.out``, progress bar, report
    (the paper's layout; ``report=False`` leaves it to the caller).

    Returns:
        ``(result, exit_code)``: the :class:`ipd_drake.evaluation.batch.BatchResult` (None when
        interrupted) and 0, or 130 after Ctrl-C (finished trials are kept; ``--resume``).
    """
    from ipd_drake.evaluation import batch
    from ipd_drake.evaluation.report import write_report

    if args.scheduler and args.workers is not None:
        raise ValueError("--workers and --scheduler exclude each other")
    out = Path(config.out)
    from ipd_drake.evaluation.report import check_report_folder

    check_report_folder(out, overwrite=args.overwrite, flag="--out", with_trials_csv=True)
    try:
        with batch.TqdmProgress(desc) as progress:
            result = batch.evaluate(task, keys, out_dir=out, workers=args.workers,
                                    scheduler=args.scheduler, resume=args.resume,
                                    overwrite=args.overwrite,
                                    time_budget_s=config.trial_time_budget_s,
                                    progress=progress,
                                    scheduler_timeout_s=args.scheduler_timeout)
    except KeyboardInterrupt:
        say(f"interrupted: the finished trials are in {out / batch.STORE_FILE}; run the same "
              "command with --resume to continue", file=sys.stderr)
        return None, EXIT_INTERRUPTED
    counts = ", ".join(f"{n} {k}" for k, n in result.counts.items() if n)
    say(f"{result.ran} trial(s) run, {result.skipped} already finished, {result.planned} "
          f"planned ({counts}) in {result.elapsed_s:.1f} s")
    files = write_report(out, specs=report_specs) if report else []
    say(f"wrote {result.trials_csv}" + "".join(f", {f}" for f in files))
    return result, 0


# --------------------------------------------------------------------------- record
def add_record_arguments(parser: argparse.ArgumentParser, *, default_rate_hz: float) -> None:
    """The flags of a ``record`` command (``--out`` ``--participant`` ``--rate`` ...)."""
    parser.add_argument("--out", required=True, metavar="DIR",
                        help="folder for the demonstrations (DIR/<domain>-001.json, ...; with "
                             "--participant: DIR/participant_NAME/...)")
    parser.add_argument("--participant", default="", metavar="NAME",
                        help="the demonstrator: stored in the files, names their folder")
    parser.add_argument("--rate", type=positive_float, default=None, metavar="HZ",
                        help=f"samples per second while recording ({default_rate_hz:g})")
    parser.add_argument("--takes", type=count, default=1, metavar="N",
                        help="record N takes in a row, each ended by Save or Discard (1)")
    parser.add_argument("--port", type=port_number, default=None,
                        help="Meshcat's port (default: the first free one from 7000; 0: any "
                             "free port)")


def run_record_command(args: argparse.Namespace, *, make_driver: Callable[[], object], rules,
                       inspection_domain: Callable[[], object]) -> int:
    """Runs ``ipd-drake record <domain>``: serves Meshcat on localhost, records, prints, exits.

    Prints the URL and the keys, then one line per saved take with its constraint-set sequence
    and the share of each segment that kept its constraints (as ``demos inspect``). **Ends the
    process** (``os._exit``) once done: Meshcat's destructor blocks, holding the GIL, for up to
    ~11 s after a page load, and the files are already on disk. Bad flags raise ValueError
    before anything is served.
    """
    import logging
    import os
    import signal

    from ipd_drake.atomic import output_folder
    from ipd_drake.lfd.importers import load_demonstration_file
    from ipd_drake.lfd.inspection import inspect_demonstration
    from ipd_drake.recording import files
    from ipd_drake.recording.session import RecorderOptions, RecorderSession
    from ipd_drake.viz.meshcat import make_meshcat

    options = RecorderOptions(rate_hz=args.rate or 0.0, takes=args.takes,
                              participant=args.participant)
    options.validate()
    folder = files.prepare_recording_folder(output_folder(args.out, flag="--out"),
                                            args.participant)
    driver = make_driver()
    try:
        meshcat = make_meshcat(args.port, show_stats_plot=False)
    except RuntimeError as e:
        raise ValueError(f"--port {args.port}: cannot serve Meshcat there ({e})") from None
    session = RecorderSession(meshcat, driver, out_dir=folder, rules=rules, options=options)
    say(f"Meshcat: {meshcat.web_url()} (localhost only). Open it in a browser and click "
          "'Open Controls' (top right) to see the buttons.")
    say(f"recording {driver.domain} at {session.rate_hz:g} Hz into {folder}; keys:")
    for b in session.bindings:
        key = b.keycode.replace("Key", "").replace("Digit", "").replace("Arrow", "arrow ")
        say(f"  {key or '-':<10} {b.label}")
    say("Ctrl-C quits (the take in progress is not saved).", flush=True)

    def terminate(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, terminate)
    result = session.run()
    domain_obj = inspection_domain()
    for take in result.takes:
        if take.path is None:
            say(f"take discarded ({take.samples} samples): nothing written")
            continue
        info = inspect_demonstration(load_demonstration_file(take.path, domain=driver.domain),
                                     domain_obj)
        kept = " | ".join(f"({','.join(map(str, s['constraints']))}) "
                          f"{100 * s['satisfied_share']:.0f}%" for s in info["segments"])
        say(f"saved {take.path}: {info['rows']} samples, {info['duration_s']:.1f} s, "
              f"{take.refused_steps} refused step(s); kept: {kept}")
    if result.reason == "interrupted":
        say("interrupted: the take in progress was not saved", file=sys.stderr)
    elif result.reason == "timeout":
        say("stopped after the time limit: the take in progress was not saved",
              file=sys.stderr)
    code = EXIT_INTERRUPTED if result.reason == "interrupted" else 0
    # Skip Meshcat's destructor (see the docstring): flush and end the process here.
    sys.stdout.flush()
    sys.stderr.flush()
    logging.shutdown()
    os._exit(code)
