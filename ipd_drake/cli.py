"""The ``ipd-drake`` command line.

Subcommands (``ipd-drake <group> <command> ...``)::

    ipd-drake demos inspect PATH [PATH ...] --domain planar [--json]
    ipd-drake demo planar [--demos PATH] [--ip-method OO] [--sampling biased] [--out DIR]
    ipd-drake evaluate planar [--demos PATH] [--participants P ...] [--trials N]
        [--sampling biased uniform] [--ip-method KF CO OO] [--segment-time-limit S]
        [--seed S] [--out DIR] [--workers K | --scheduler tcp://HOST:PORT] [--resume]
        [--overwrite] [--trial-time-budget S]
    ipd-drake report DIR [--out DIR]
    ipd-drake evaluate biased-sampling --task orientation|glue [--demos PATH] [--points N]
        [--bias F ...] [--projection default|protocol] [--seed S] [--out DIR]

Adding a subcommand: in :func:`build_parser`, take the ``_SubParsersAction`` of its group from
the returned dict (``""`` is the top level, e.g. for ``report``; add a group such as ``demo`` or
``evaluate`` with :func:`add_group`), add a parser with :func:`add_command` and give it a function
``cmd_xxx(args) -> int`` (the exit code). The CLI prints; the library logs (INFO to stderr here,
DEBUG with ``--verbose``). Errors in input files print ``error: <message>`` to stderr and exit
with code 2.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from ipd_drake import __version__
from ipd_drake.demonstrations import DemonstrationFormatError

# Exit code for bad input (files, paths, unavailable domains), like argparse's usage errors.
EXIT_INPUT_ERROR = 2
# Errors reported as "error: <message>" without a traceback.
INPUT_ERRORS = (DemonstrationFormatError, FileNotFoundError, NotImplementedError,
                ValueError)

Command = Callable[[argparse.Namespace], int]


def add_group(subparsers: argparse._SubParsersAction, name: str, help: str
              ) -> argparse._SubParsersAction:
    """Adds a command group (e.g. ``demos``) and returns the action to add its commands to."""
    group = subparsers.add_parser(name, help=help, description=help)
    group.set_defaults(func=None, parser=group)
    return group.add_subparsers(title="commands", metavar="COMMAND")


def add_command(subparsers: argparse._SubParsersAction, name: str, func: Command, help: str
                ) -> argparse.ArgumentParser:
    """Adds a command that runs ``func(args) -> int``; returns its parser to add arguments to."""
    parser = subparsers.add_parser(name, help=help, description=help)
    parser.set_defaults(func=func, parser=parser)
    return parser


# --------------------------------------------------------------------------- demos inspect
def cmd_demos_inspect(args: argparse.Namespace) -> int:
    """``demos inspect``: per file rows, duration, rate, constraint sequence, adherence."""
    from ipd_drake.importers import discover_participants, load_demonstration_file
    from ipd_drake.inspection import format_inspection_table, get_domain, inspect_demonstration

    domain_obj = get_domain(args.domain)
    # Load everything first: a bad file anywhere fails the command before anything is printed.
    loaded = []
    for path in args.paths:
        for files in discover_participants(path).values():
            for file in files:
                loaded.append((file, load_demonstration_file(file, domain=args.domain)))
    results = [inspect_demonstration(demo, domain_obj, file=file,
                                     tolerance_scale=args.tolerance_scale)
               for file, demo in loaded]
    if args.domain in ("pouring", "biased-sampling"):
        from ipd_drake.inspection import forward_kinematics_errors

        for result, (_, demo) in zip(results, loaded, strict=True):
            result.update(forward_kinematics_errors(demo))
    if args.json:
        print(json.dumps(results, indent=2, allow_nan=False))
    else:
        print(format_inspection_table(results))
    return 0


# --------------------------------------------------------------------------- demo planar
def cmd_demo_planar(args: argparse.Namespace) -> int:
    """``demo planar``: synthetic (or given) demos -> keyframe model -> one IPD-Relaxation run."""
    import numpy as np

    from ipd_drake.domains.planar import PlanarDomain
    from ipd_drake.domains.planar_problem import PlanarProblem
    from ipd_drake.experiments import (
        PlanarEvaluationConfig,
        evaluate_plan,
        find_reference_demo,
        fit_planar_model,
        load_planar_participants,
        planar_planner_options,
    )
    from ipd_drake.keyframes import format_sequence
    from ipd_drake.plotting import plot_planar_run
    from ipd_drake.sequencing import plan_ipd_relaxation

    config = PlanarEvaluationConfig(demos=args.demos or "", seed=args.seed,
                                    synthetic_participants=1,
                                    synthetic_demos_per_participant=args.num_demos,
                                    synthetic_noise_level=args.noise_level,
                                    participants=[args.participant] if args.participant else [])
    by_participant = load_planar_participants(config)
    participant, demos = next(iter(by_participant.items()))
    domain = PlanarDomain()
    problem = PlanarProblem(domain)
    model = fit_planar_model(demos, domain)
    options = dataclasses.replace(planar_planner_options(), method=args.ip_method,
                                  sampling=args.sampling)
    plan = plan_ipd_relaxation(problem, model, options=options,
                               rng=np.random.default_rng(args.seed))
    row = evaluate_plan(plan, problem, find_reference_demo(by_participant))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    png = plot_planar_run(out / "planar_demo.png", domain=domain, demos=demos, model=model,
                          plan=plan, title=f"IPD-Relaxation ({args.ip_method}, {args.sampling}),"
                                           f" participant {participant}")
    source = args.demos or f"synthetic (noise level {args.noise_level}, seed {args.seed})"
    print(f"demonstrations: {len(demos)} from {source}, participant {participant}")
    print(f"constraint sequence: {format_sequence(model.constraint_sequence)}")
    for ip in plan.intersection_points:
        print(f"  intersection {ip.constraint_ids}: {ip.method} {ip.piece or '-'} at "
              f"x={ip.q[0]:.1f} px, y={ip.q[1]:.1f} px, theta={np.degrees(ip.q[2]):.1f} deg "
              f"(violation {ip.violation:.3g} x tolerance)")
    print(f"success: {row['success']}" + (f" ({row['failure_reason']})"
                                           if row['failure_reason'] else ""))
    if plan.success:
        print(f"path length: {row['path_length']:.0f} px (xy); "
              f"{row['path_length_paper']:.0f} (paper's x, y, theta-deg convention)")
        print(f"A2S: {row['a2s']:.0f}   A2F: {100 * row['a2f']:.1f} %")
    print(f"planning time: {row['planning_time_s']:.3f} s")
    print(f"figure: {png}")
    return 0 if row["success"] else 1


# --------------------------------------------------------------------------- evaluate
def add_evaluate_arguments(parser: argparse.ArgumentParser, defaults, *,
                           obstacles: bool = False) -> None:
    """The flags of an ``evaluate`` command; each left out keeps the --config / default value."""
    parser.add_argument("--config", metavar="FILE.yaml",
                        help="the evaluation as a YAML file (fields of ipd_drake.config); flags "
                             "given on the command line override it")
    parser.add_argument("--demos", metavar="PATH",
                        help="folder of participant subfolders (the subfolder name is the "
                             "participant) or of files, published formats or ours; default: "
                             "built-in synthetic demonstrations")
    parser.add_argument("--participants", nargs="+", metavar="P", help="default: all found")
    parser.add_argument("--trials", type=int,
                        help=f"per participant and condition ({defaults.trials})")
    if obstacles:
        parser.add_argument("--obstacle", nargs="+", choices=["yes", "no"],
                            help="obstacle conditions (both)")
    parser.add_argument("--sampling", nargs="+", choices=["biased", "uniform"],
                        help="sampling conditions (both)")
    parser.add_argument("--ip-method", nargs="+", choices=["KF", "CO", "OO"],
                        help="intersection-point methods (all three)")
    parser.add_argument("--segment-time-limit", type=_positive_float, metavar="S",
                        help="per-segment planning time limit in s (the paper's "
                             f"{defaults.segment_time_limit_s:g})")
    parser.add_argument("--seed", type=int, help=f"base seed ({defaults.seed})")
    parser.add_argument("--out", help=f"output folder ({defaults.out}): trials.db (the trial "
                                      "store), trials.csv, summaries, plots")


def add_batch_arguments(parser: argparse.ArgumentParser, *, default_budget_s: float) -> None:
    """The batch-engine flags every ``evaluate`` command shares (see :mod:`ipd_drake.batch`)."""
    g = parser.add_argument_group("batch engine")
    g.add_argument("--workers", type=int, default=None, metavar="K",
                   help="local worker processes (default: one per available CPU; 0 runs the "
                        "trials in this process, without crash isolation or time budget)")
    g.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="run the trials on this Dask scheduler's workers instead (needs "
                        "ipd_drake[dask]; start workers with --nthreads 1)")
    g.add_argument("--resume", action="store_true",
                   help="continue the batch stored in --out: skip its finished trials")
    g.add_argument("--overwrite", action="store_true",
                   help="discard a batch stored in --out and start again")
    g.add_argument("--trial-time-budget", type=_positive_float, default=default_budget_s,
                   metavar="S", help="wall-clock budget of one trial in s; a trial over it "
                                     f"is recorded as a timeout failure ({default_budget_s:g})")


def run_batch_command(args: argparse.Namespace, task, keys, *, desc: str):
    """Runs a batch for an ``evaluate`` command: store in ``args.out``, progress bar, report.

    Returns:
        ``(result, exit_code)``: the :class:`ipd_drake.batch.BatchResult` (None when
        interrupted) and 0, or 130 after Ctrl-C (finished trials are kept; ``--resume``).
    """
    from ipd_drake import batch
    from ipd_drake.report import write_report

    if args.scheduler and args.workers is not None:
        raise ValueError("--workers and --scheduler exclude each other")
    out = Path(args.out)
    try:
        with batch.TqdmProgress(desc) as progress:
            result = batch.evaluate(task, keys, out_dir=out, workers=args.workers,
                                    scheduler=args.scheduler, resume=args.resume,
                                    overwrite=args.overwrite,
                                    time_budget_s=args.trial_time_budget, progress=progress)
    except KeyboardInterrupt:
        print(f"interrupted: the finished trials are in {out / batch.STORE_FILE}; run the same "
              "command with --resume to continue", file=sys.stderr)
        return None, 130
    counts = ", ".join(f"{n} {k}" for k, n in result.counts.items() if n)
    print(f"{result.ran} trial(s) run, {result.skipped} already finished, {result.planned} "
          f"planned ({counts}) in {result.elapsed_s:.1f} s")
    files = write_report(out)
    print(f"wrote {result.trials_csv}, " + ", ".join(str(f) for f in files))
    return result, 0


# CLI flag -> config field of the evaluate commands.
_EVALUATE_FIELDS = {"demos": "demos", "participants": "participants", "trials": "trials",
                    "sampling": "samplings", "ip_method": "ip_methods", "obstacle": "obstacles",
                    "segment_time_limit": "segment_time_limit_s", "seed": "seed", "out": "out"}


def evaluation_config(args: argparse.Namespace, schema):
    """The evaluation config: ``--config FILE`` (YAML) if given, then every flag given on top."""
    from ipd_drake.config import load_config

    config = (load_config(schema, filename=args.config) if args.config else schema())
    for flag, field in _EVALUATE_FIELDS.items():
        value = getattr(args, flag, None)
        if value is not None and hasattr(config, field):
            if field == "ip_methods":
                value = [m.upper() for m in value]
            setattr(config, field, value)
    config.validate()
    args.out = config.out  # the batch engine writes there
    return config


def cmd_evaluate_planar(args: argparse.Namespace) -> int:
    """``evaluate planar``: the paper's Table II conditions, trials.csv, summaries and plots."""
    from ipd_drake.experiments import (
        PlanarBatchTask,
        PlanarEvaluationConfig,
        load_planar_participants,
        trial_keys,
    )

    config = evaluation_config(args, PlanarEvaluationConfig)
    by_participant = load_planar_participants(config)
    task = PlanarBatchTask.create(by_participant, base_seed=config.seed,
                                  segment_time_limit_s=config.segment_time_limit_s)
    keys = trial_keys(list(by_participant), samplings=config.samplings,
                      ip_methods=config.ip_methods, trials=config.trials)
    result, code = run_batch_command(args, task, keys, desc="planar trials")
    if result is not None:
        print((Path(config.out) / "summary.md").read_text(encoding="utf-8"))
    return code


def cmd_evaluate_pouring(args: argparse.Namespace) -> int:
    """``evaluate pouring``: the paper's Table III conditions, trials.csv, summaries, plots."""
    from ipd_drake.experiments_pouring import (
        PouringBatchTask,
        PouringEvaluationConfig,
        load_pouring_participants,
        pouring_planner_options,
        pouring_trial_keys,
    )

    config = evaluation_config(args, PouringEvaluationConfig)
    by_participant = load_pouring_participants(config)
    task = PouringBatchTask(by_participant, pouring_planner_options(config.segment_time_limit_s),
                            base_seed=config.seed)
    keys = pouring_trial_keys(list(by_participant), obstacles=config.obstacles,
                              samplings=config.samplings, ip_methods=config.ip_methods,
                              trials=config.trials)
    result, code = run_batch_command(args, task, keys, desc="pouring trials")
    if result is not None:
        print((Path(config.out) / "summary.md").read_text(encoding="utf-8"))
    return code


# --------------------------------------------------------------------------- report
def cmd_report(args: argparse.Namespace) -> int:
    """``report DIR``: summary tables (paper layout, Markdown and CSV) and PNG plots."""
    from ipd_drake.report import write_report

    files = write_report(args.directory, out_dir=args.out)
    for f in files:
        print(f)
    return 0


# -------------------------------------------------------------------- evaluate biased-sampling
def _fraction(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"must be in [0, 1], got {text!r}")
    return value


def cmd_evaluate_biased_sampling(args: argparse.Namespace) -> int:
    """``evaluate biased-sampling``: the paper's Domain I (Fig. 6), sampling.csv and .png."""
    from tqdm import tqdm

    from ipd_drake import sampling_study as study

    overrides = {"check_collisions": not args.no_collision_checks,
                 "time_limit_s": args.time_limit}
    if args.candidate_check is not None:
        overrides["candidate_check"] = args.candidate_check
    if args.tolerance is not None:
        overrides["tolerance"] = args.tolerance
    if args.max_iterations is not None:
        overrides["max_iterations"] = args.max_iterations
    options = study.SamplingStudyOptions.from_preset(args.projection, **overrides)
    options.validate()
    if args.points < 1:
        raise ValueError(f"--points must be >= 1, got {args.points}")
    task = study.normalize_task(args.task)
    demos = study.load_domain1_demonstrations(task, args.demos, seed=args.seed)
    source = args.demos or f"synthetic (seed {args.seed})"
    short_source = Path(args.demos).name if args.demos else source
    if args.repeats < 1:
        raise ValueError(f"--repeats must be >= 1, got {args.repeats}")
    with tqdm(total=args.points * len(args.bias) * args.repeats,
              desc=f"{task} compliant points",
              unit="pt") as bar:
        table = study.run_sampling_study(task, demos, points=args.points,
                                         bias_fractions=args.bias, seed=args.seed,
                                         repeats=args.repeats, options=options,
                                         progress=bar.update)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    csv = study.write_table_atomically(table, out / "sampling.csv")
    published = None
    if args.demos and Path(args.demos).is_dir() \
            and (Path(args.demos) / "published_results.json").is_file():
        published = {task: study.load_published_results(Path(args.demos)
                                                        / "published_results.json")}
    png = study.plot_sampling_study(
        table, out / "sampling.png", published=published,
        title=f"Domain I, {task}: {args.points} compliant points; demonstrations: "
              f"{short_source}")
    print(f"demonstrations: {len(demos)} from {source}; projection {args.projection}: "
          f"tolerance {options.tolerance:g}, at most {options.max_iterations} iterations, "
          f"damping {options.damping:g}, step {options.step_fraction:g} x, <= "
          f"{options.max_step_rad:g} rad, travel <= {options.max_travel_rad:g} rad; collision "
          f"checks " + (f"on (candidates checked first: {options.candidate_check})"
                        if options.check_collisions else "off"))
    print(study.format_table(table))
    ratios = study.speedup_ratios(table)
    for f in (0.2, 1.0):
        match = [r for g, r in ratios.items() if abs(g - f) < 1e-9]
        if match:
            print(f"speed-up 0 % -> {100 * f:.0f} % bias: {match[0]:.2f}x")
    print(f"wrote {csv}, {png}")
    return 0


# --------------------------------------------------------------------------- demo pouring
def cmd_demo_pouring(args: argparse.Namespace) -> int:
    """``demo pouring``: demos -> keyframe model -> one IPD-Relaxation plan -> Meshcat replay."""
    import time

    import numpy as np

    from ipd_drake.domains.pouring_problem import PouringProblem, PouringProblemConfig
    from ipd_drake.experiments_pouring import (
        PouringEvaluationConfig,
        evaluate_pouring_plan,
        find_pouring_reference,
        fit_pouring_model,
        load_pouring_participants,
        pouring_goal,
        pouring_planner_options,
    )
    from ipd_drake.keyframes import format_sequence
    from ipd_drake.sequencing import plan_ipd_relaxation
    from ipd_drake.visualization import export_static_html, make_meshcat, show_pouring_result

    config = PouringEvaluationConfig(demos=args.demos or "", seed=args.seed,
                                     synthetic_participants=1,
                                     synthetic_demos_per_participant=args.num_demos,
                                     participants=[args.participant] if args.participant else [])
    by_participant = load_pouring_participants(config)
    participant, demos = next(iter(by_participant.items()))
    problem = PouringProblem(PouringProblemConfig(obstacle=args.obstacle))
    model = fit_pouring_model(demos, problem)
    problem.goal = pouring_goal(problem, demos, model)
    options = dataclasses.replace(pouring_planner_options(), method=args.ip_method,
                                  sampling=args.sampling)
    plan = plan_ipd_relaxation(problem, model, options=options,
                               rng=np.random.default_rng(args.seed))
    row = evaluate_pouring_plan(plan, problem, find_pouring_reference(by_participant, problem))
    source = args.demos or f"synthetic (seed {args.seed})"
    print(f"demonstrations: {len(demos)} from {source}, participant {participant}")
    print(f"scene: {problem.config.scene_url}")
    print(f"constraint sequence: {format_sequence(model.constraint_sequence)}")
    for ip in plan.intersection_points:
        print(f"  intersection {ip.constraint_ids}: {ip.method}, violation "
              f"{ip.violation:.3g} x tolerance, {1e3 * ip.solve_time_s:.1f} ms")
    print(f"success: {row['success']}" + (f" ({row['failure_reason']})"
                                           if row["failure_reason"] else ""))
    if plan.success:
        print(f"path length: {row['path_length']:.2f} rad (joint space), "
              f"{row['path_length_task_m']:.2f} m (right_hand)")
        print(f"A2S: {row['a2s']:.1f}   A2F: {100 * row['a2f']:.2f} % (strict tolerance)")
    print(f"planning time: {row['planning_time_s']:.2f} s")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    meshcat = make_meshcat()
    if plan.success:
        c = problem.config.constraints
        keyframes = np.vstack([t.samples for t in model.transitions])
        show_pouring_result(meshcat, scene=problem.config.scene_url, path=plan.path,
                            kinematics=problem.kinematics, receptacle_xy=c.receptacle_xy_m,
                            centring_half_width_m=c.centring_bound_m,
                            min_height_m=c.min_height_m, keyframe_q=keyframes,
                            intersection_q=np.array([p.q for p in plan.intersection_points]))
        html = export_static_html(meshcat, out / "pouring_replay.html")
        print(f"replay: {html} (opens in a browser without a server)")
    if args.meshcat:
        print(f"Meshcat: {meshcat.web_url()} (localhost only); Ctrl-C to stop")
        try:
            while True:
                time.sleep(1.0)
        except KeyboardInterrupt:
            pass
    return 0 if row["success"] else 1


# --------------------------------------------------------------------------- parser
def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a positive finite number, got {text!r}")
    return value


def build_parser() -> tuple[argparse.ArgumentParser, dict[str, argparse._SubParsersAction]]:
    """The argument parser and its subcommand actions by group ("" = top level, "demos")."""
    from ipd_drake.inspection import DOMAIN_NAMES

    parser = argparse.ArgumentParser(
        prog="ipd-drake",
        description="IPD-Relaxation: sequential manifold planning from human demonstrations.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="log DEBUG messages")
    parser.set_defaults(func=None, parser=parser)
    top = parser.add_subparsers(title="command groups", metavar="GROUP")
    subparsers = {"": top}

    demos = add_group(top, "demos", "work with demonstration files")
    subparsers["demos"] = demos
    inspect = add_command(
        demos, "inspect", cmd_demos_inspect,
        "summarise demonstrations: rows, duration, rate, constraint-set sequence and the share "
        "of each segment's points that satisfy its constraints")
    inspect.add_argument(
        "paths", nargs="+", metavar="PATH",
        help="a demonstration file (.json, .json.gz), a folder of them, or a folder of "
             "participant_* folders")
    inspect.add_argument("--domain", required=True, choices=DOMAIN_NAMES,
                         help="the demonstrations' domain (selects the published format)")
    inspect.add_argument(
        "--tolerance-scale", type=_positive_float, default=1.0, metavar="S",
        help="count a point as satisfying its constraints within S times their tolerance "
             "(default 1: the domain's tolerance, 5 px / 5 deg for planar)")
    inspect.add_argument("--json", action="store_true",
                         help="print a JSON list with one object per file instead of a table")
    demo = add_group(top, "demo", "run one IPD-Relaxation plan on a domain and plot it")
    subparsers["demo"] = demo
    p = add_command(demo, "planar", cmd_demo_planar,
                    "the planar domain (paper Domain II) on built-in synthetic demonstrations")
    p.add_argument("--demos", metavar="PATH", help="real demonstrations instead of synthetic "
                   "ones (a file, a folder, or a folder of participant folders)")
    p.add_argument("--participant", help="which participant of --demos (default: the first)")
    p.add_argument("--num-demos", type=int, default=3, help="synthetic demonstrations (3)")
    p.add_argument("--noise-level", type=float, default=1.0,
                   help="synthetic demonstrator noise multiplier (1.0)")
    p.add_argument("--ip-method", default="OO", choices=["KF", "CO", "OO"],
                   help="intersection-point method (OO)")
    p.add_argument("--sampling", default="biased", choices=["biased", "uniform"])
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="out/demo_planar", help="output folder for the PNG")

    p = add_command(demo, "pouring", cmd_demo_pouring,
                    "the pouring task (paper Domain III): plan, print, write a static Meshcat "
                    "replay")
    p.add_argument("--demos", metavar="PATH", help="real demonstrations (a folder of "
                   "participant folders or of files) instead of synthetic ones")
    p.add_argument("--participant", help="which participant of --demos (default: the first)")
    p.add_argument("--num-demos", type=int, default=3, help="synthetic demonstrations (3)")
    p.add_argument("--obstacle", action="store_true", help="add the narrow-gap obstacle")
    p.add_argument("--ip-method", default="OO", choices=["KF", "CO", "OO"])
    p.add_argument("--sampling", default="biased", choices=["biased", "uniform"])
    p.add_argument("--meshcat", action="store_true",
                   help="also serve the scene live on localhost until Ctrl-C")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="out/demo_pouring", help="output folder for the replay")

    evaluate = add_group(top, "evaluate", "batch evaluations laid out like the paper's tables")
    subparsers["evaluate"] = evaluate
    from ipd_drake.config import PlanarEvaluationConfig, PouringEvaluationConfig

    e = add_command(evaluate, "planar", cmd_evaluate_planar,
                    "the planar domain: trials.csv, summary.csv, summary.md (Table II layout)")
    add_evaluate_arguments(e, PlanarEvaluationConfig())
    add_batch_arguments(e, default_budget_s=600.0)
    e = add_command(evaluate, "pouring", cmd_evaluate_pouring,
                    "the pouring task: trials.csv, summary.csv, summary.md (Table III layout)")
    add_evaluate_arguments(e, PouringEvaluationConfig(), obstacles=True)
    add_batch_arguments(e, default_budget_s=900.0)

    r = add_command(top, "report", cmd_report,
                    "summary tables in the paper's layout (Markdown, CSV) and PNG plots of a "
                    "batch's output folder, beside the paper's numbers where published")
    r.add_argument("directory", metavar="DIR",
                   help="an evaluate command's --out folder (trials.db or trials.csv)")
    r.add_argument("--out", metavar="DIR", help="write the report here (default: DIR)")
    b = add_command(subparsers["evaluate"], "biased-sampling", cmd_evaluate_biased_sampling,
                    "the paper's Domain I: seconds to N compliant points vs the fraction of "
                    "candidates drawn from a KDE of demonstrations (sampling.csv, sampling.png)")
    b.add_argument("--task", required=True, choices=["orientation", "glue"])
    b.add_argument("--demos", metavar="PATH", help="Domain I demonstrations (a file, a folder, "
                   "or a folder of subject_* folders); default: built-in synthetic ones")
    b.add_argument("--points", type=int, default=1000, help="compliant points per level (1000)")
    b.add_argument("--bias", type=_fraction, nargs="+", default=[0.0, 0.2, 0.5, 1.0],
                   metavar="F", help="fractions of candidates from the KDE (0 0.2 0.5 1)")
    b.add_argument("--projection", choices=["default", "protocol", "paper"],
                   default="default",
                   help="default: tolerance 1e-3, 100 iterations; protocol: the paper's 0.1 "
                        "and 500; paper: the authors' sampler (protocol + their damping, "
                        "0.25 fractional steps, rejection at joint limits, every candidate "
                        "collision-checked first)")
    b.add_argument("--tolerance", type=_positive_float, default=None, metavar="TOL",
                   help="override the preset's tolerance per TSR row (m / rad)")
    b.add_argument("--max-iterations", type=int, default=None, metavar="N",
                   help="override the preset's projection iteration limit")
    b.add_argument("--no-collision-checks", action="store_true",
                   help="count converged projections without checking collisions (by default "
                        "points must be collision-free: self, head, pedestal and ground)")
    b.add_argument("--candidate-check", choices=["none", "uniform", "all"], default=None,
                   help="candidates collision-checked before projection (default: the "
                        "preset's; default preset: uniform, paper: all)")
    b.add_argument("--time-limit", type=_positive_float, default=1000.0, metavar="S",
                   help="stop a level after S seconds (the paper's cap: 1000)")
    b.add_argument("--repeats", type=int, default=3, metavar="R",
                   help="runs per level, interleaved; the table reports the median seconds (3)")
    b.add_argument("--seed", type=int, default=0)
    b.add_argument("--out", default="out/evaluate_biased_sampling")
    return parser, subparsers


def configure_logging(verbose: bool = False) -> None:
    """INFO (DEBUG when ``verbose``) to stderr; leaves existing handlers (e.g. pytest's) alone."""
    level = logging.DEBUG if verbose else logging.INFO
    logging.basicConfig(level=level, stream=sys.stderr,
                        format="%(levelname)s %(name)s: %(message)s")
    logging.getLogger("ipd_drake").setLevel(level)


def main(argv: Sequence[str] | None = None) -> int:
    """Runs the command line; returns the exit code."""
    parser, _ = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # --help, --version, usage errors: keep argparse's code
        return e.code if isinstance(e.code, int) else (0 if e.code is None else EXIT_INPUT_ERROR)
    configure_logging(args.verbose)
    if args.func is None:
        args.parser.print_help(sys.stderr)
        return EXIT_INPUT_ERROR
    try:
        return int(args.func(args))
    except INPUT_ERRORS as e:
        print(f"error: {e}", file=sys.stderr)
        return EXIT_INPUT_ERROR
    except BrokenPipeError:
        # The reader went away (e.g. "| head"): silence the flush at exit.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 1


if __name__ == "__main__":
    sys.exit(main())
