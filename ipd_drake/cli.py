"""The ``ipd-drake`` command line.

Subcommands (``ipd-drake <group> <command> ...``)::

    ipd-drake demos inspect PATH [PATH ...] --domain planar [--json]
    ipd-drake demo planar [--demos PATH] [--ip-method OO] [--sampling biased] [--out DIR]
    ipd-drake evaluate planar [--demos PATH] [--participants P ...] [--trials N]
        [--sampling biased uniform] [--ip-method KF CO OO] [--segment-time-limit S]
        [--seed S] [--out DIR]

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
    if args.json:
        print(json.dumps(results, indent=2, allow_nan=False))
    else:
        print(format_inspection_table(results))
    return 0


# --------------------------------------------------------------------------- demo planar
def cmd_demo_planar(args: argparse.Namespace) -> int:
    """``demo planar``: synthetic (or given) demos -> keyframe model -> one IPD-Relaxation run."""
    import numpy as np

    from ipd_drake.experiments import (
        PlanarEvaluationConfig,
        evaluate_plan,
        find_reference_demo,
        fit_planar_model,
        load_planar_participants,
        planar_planner_options,
    )
    from ipd_drake.domains.planar import PlanarDomain
    from ipd_drake.domains.planar_problem import PlanarProblem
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


# --------------------------------------------------------------------------- evaluate planar
def cmd_evaluate_planar(args: argparse.Namespace) -> int:
    """``evaluate planar``: the paper's Table II conditions, trials.csv and summaries."""
    from tqdm import tqdm

    from ipd_drake import metrics
    from ipd_drake.experiments import (
        PlanarEvaluationConfig,
        load_planar_participants,
        run_planar_batch,
        write_table_atomically,
        write_text_atomically,
    )

    config = PlanarEvaluationConfig(
        demos=args.demos or "", participants=args.participants or [], trials=args.trials,
        samplings=args.sampling, ip_methods=[m.upper() for m in args.ip_method],
        segment_time_limit_s=args.segment_time_limit, seed=args.seed, out=args.out)
    config.validate()
    by_participant = load_planar_participants(config)
    total = (len(by_participant) * len(config.samplings) * len(config.ip_methods)
             * config.trials)
    counts = {"ok": 0, "failed": 0}
    with tqdm(total=total, desc="planar trials", unit="trial") as bar:
        def progress(row):
            counts["ok" if row["success"] else "failed"] += 1
            bar.set_postfix(counts)
            bar.update(1)
        trials = run_planar_batch(by_participant, samplings=config.samplings,
                                  ip_methods=config.ip_methods, trials=config.trials,
                                  base_seed=config.seed,
                                  segment_time_limit_s=config.segment_time_limit_s,
                                  progress=progress)
    out = Path(config.out)
    out.mkdir(parents=True, exist_ok=True)
    write_table_atomically(trials, out / "trials.csv")
    summary = metrics.summarize(trials)
    write_table_atomically(summary, out / "summary.csv")
    _, markdown = metrics.format_paper_table(summary)
    write_text_atomically(
        "# Planar domain (paper Table II layout)\n\n"
        f"Demonstrations: {config.demos or 'built-in synthetic'}; participants: "
        f"{', '.join(by_participant)}; {config.trials} trials per participant and condition; "
        f"seed {config.seed}. Path length in px (xy); metrics over successful trials.\n\n"
        + markdown + "\n", out / "summary.md")
    print(markdown)
    print(f"wrote {out / 'trials.csv'}, {out / 'summary.csv'}, {out / 'summary.md'}")
    return 0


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

    evaluate = add_group(top, "evaluate", "batch evaluations laid out like the paper's tables")
    subparsers["evaluate"] = evaluate
    e = add_command(evaluate, "planar", cmd_evaluate_planar,
                    "the planar domain: trials.csv, summary.csv, summary.md (Table II layout)")
    e.add_argument("--demos", metavar="PATH", help="folder of participant subfolders (the "
                   "subfolder name is the participant) or of files; default: synthetic")
    e.add_argument("--participants", nargs="+", metavar="P")
    e.add_argument("--trials", type=int, default=20, help="per participant and condition (20)")
    e.add_argument("--sampling", nargs="+", default=["biased", "uniform"],
                   choices=["biased", "uniform"])
    e.add_argument("--ip-method", nargs="+", default=["KF", "CO", "OO"],
                   choices=["KF", "CO", "OO"])
    e.add_argument("--segment-time-limit", type=_positive_float, default=60.0, metavar="S",
                   help="per-segment planning time limit in s (the paper's 60)")
    e.add_argument("--seed", type=int, default=0)
    e.add_argument("--out", default="out/evaluate_planar")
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
