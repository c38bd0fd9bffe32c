#!/usr/bin/env python3
"""The paper's pouring protocol: how long it takes, and what an early "cannot connect" stop does.

The protocol (issue 17) is ``ipd-drake evaluate pouring`` on the authors' participants 1-3, all
12 rows (obstacle x sampling x KF/CO/OO), 25 trials per row and participant (900 trials), 30 s
per segment as in the paper, with ``--workers 2``. This script runs it, or a stratified share
of it, through that very command (a subprocess, the batch engine and its worker processes
included) once per *setting*, and prints for each

* the wall-clock time of the run and, for a share, the time extrapolated to the 900 trials
  (share time x 900 / trials run: every row and participant is in the share equally);
* the CPU time of the trials by method and outcome (``planning_time_s`` of the rows), which
  shows what dominates;
* success per method and per row.

Settings are CBiRRT2's optional early stops (``--stops``), passed to the command as a
``--config`` file (``planner: {approach_stall_iterations: N}``; ``off`` is today's default),
so every setting plans the same trials with the same seeds; a stop that never fires leaves a
trial bit-identical. ``--baseline REV`` adds the same run of another revision (exported with
``git archive`` and run from there), for "today against this checkout".

    python scripts/bench_protocol.py                          # 1 trial per row and participant
    python scripts/bench_protocol.py --stops off approach:600 # the early stop on the same trials
    python scripts/bench_protocol.py --trials 25              # the whole protocol
    python scripts/bench_protocol.py --baseline 5c07b94       # today's code beside this checkout
    python scripts/bench_protocol.py --test                   # smoke mode: one KF trial
"""

from __future__ import annotations

import argparse
import collections
import csv
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PROTOCOL_TRIALS = 900  # 3 participants x 12 rows x 25 trials
TARGET_MIN = 15.0
sys.path.insert(0, str(Path(__file__).resolve().parent))
# The same data folder and baseline export as the speed goals.
from bench_speed import SHARED, export_revision  # noqa: E402

#: Early-stop settings: name -> the planner fields a --config file sets.
STOP_FIELDS = {"approach": "approach_stall_iterations", "one-tree": "one_tree_stall_iterations",
               "both-trees": "stall_iterations"}


def parse_stop(text: str) -> tuple[str, dict]:
    """``off`` or ``KIND:N`` (e.g. ``approach:600``) -> (label, planner fields)."""
    if text == "off":
        return text, {}
    kind, _, n = text.partition(":")
    if kind not in STOP_FIELDS or not n.isdigit() or int(n) < 1:
        raise argparse.ArgumentTypeError(
            f"--stops: {text!r} is not off or KIND:N with KIND in {sorted(STOP_FIELDS)}")
    return text, {STOP_FIELDS[kind]: int(n)}


def run_protocol(root: Path, out: Path, *, trials: int, workers: int, fields: dict,
                 data: Path, test: bool, extra: tuple[str, ...] = ()
                 ) -> tuple[float, float, list[dict]]:
    """One ``evaluate pouring`` run of the code under ``root``; (wall s, CPU s of the command
    and its worker processes, trial rows)."""
    out.mkdir(parents=True)
    config = out / "config.yaml"
    lines = ["planner:"] + [f"  {k}: {v}" for k, v in fields.items()] if fields else []
    config.write_text("\n".join(lines) + "\n" if lines else "{}\n")
    command = [sys.executable, "-m", "ipd_drake.cli", "evaluate", "pouring", "--trials",
               str(trials), "--workers", str(workers), "--out", str(out / "run"),
               "--segment-time-limit", "30", "--config", str(config)]
    if data.is_dir():
        command += ["--demos", str(data), "--participants", "1", "2", "3"]
    if test:
        command += ["--obstacle", "no", "--sampling", "biased", "--participants", "1",
                    "--ip-method", "KF"]
    command += list(extra)
    env = dict(os.environ, PYTHONPATH=str(root), IPD_DRAKE_MODELS_DIR=str(root / "models"))
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run(command, env=env, cwd=str(root), capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if done.returncode != 0:
        raise RuntimeError(f"evaluate under {root} failed:\n{done.stderr[-3000:]}")
    with open(out / "run" / "trials.csv", newline="") as f:
        return wall, cpu, list(csv.DictReader(f))


#: The calibration run: the fixed work of a run (worker start-up, the keyframe models' fits,
#: the report) and three cheap trials (KF, no obstacle, biased, one per participant).
CALIBRATION = ("--ip-method", "KF", "--obstacle", "no", "--sampling", "biased")


def summarize(label: str, wall: float, cpu_s: float, rows: list[dict], workers: int,
              fixed_cpu_s: float) -> list[str]:
    """The printed block of one setting."""
    n = len(rows)
    ok = lambda r: r["success"] in ("True", "true", "1")  # noqa: E731
    cpu = collections.defaultdict(float)
    count = collections.Counter()
    for r in rows:
        outcome = "success" if ok(r) else "failure"
        cpu[(r["ip_method"], outcome)] += float(r["planning_time_s"])
        count[(r["ip_method"], outcome)] += 1
    total = sum(cpu.values())
    # The run's fixed part (worker start-up, the keyframe models' fits, the report) does not
    # grow with the trials: only the trials' share is scaled to the protocol.
    fixed = max(wall - total / max(workers, 1), 0.0)
    full = (fixed + total / max(workers, 1) * PROTOCOL_TRIALS / n) / 60.0
    out = [f"{label}: {n} trials in {wall:.0f} s wall ({fixed:.0f} s of it fixed) -> "
           f"{full:.1f} min for the {PROTOCOL_TRIALS}-trial protocol "
           f"(target {TARGET_MIN:g} min)",
           f"    CPU {cpu_s:.0f} s (the command and its workers; {fixed_cpu_s:.0f} s fixed, "
           f"from the calibration run) -> "
           f"{cpu_full(cpu_s, fixed_cpu_s, n, workers):.1f} min on {workers} otherwise idle "
           f"cores"]
    for key in sorted(cpu):
        out.append(f"    {key[0]} {key[1]:8s} {count[key]:4d} trials, "
                   f"{cpu[key]:7.1f} s planning ({100 * cpu[key] / max(total, 1e-9):4.1f} %)")
    rows_by = collections.defaultdict(list)
    for r in rows:
        rows_by[(r["obstacle"], r["sampling"], r["ip_method"])].append(ok(r))
    out.append("    success per row: " + ", ".join(
        f"{o}/{s}/{m} {sum(v)}/{len(v)}" for (o, s, m), v in sorted(rows_by.items())))
    return out


def cpu_full(cpu_s: float, fixed_cpu_s: float, n: int, workers: int) -> float:
    """Minutes of the whole protocol on ``workers`` otherwise idle cores, from a share's CPU:
    the fixed part once, the trials' part scaled to the protocol's trials."""
    fixed = min(fixed_cpu_s, cpu_s)
    return (fixed + (cpu_s - fixed) * PROTOCOL_TRIALS / n) / max(workers, 1) / 60.0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=1,
                        help="trials per row and participant (1; 25 = the whole protocol)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--stops", nargs="+", type=parse_stop, default=[parse_stop("off")],
                        help="early-stop settings: off, approach:N, one-tree:N, both-trees:N")
    parser.add_argument("--baseline", help="also run this revision (with the first setting)")
    parser.add_argument("--data", type=Path, default=SHARED / "domain3_pouring")
    parser.add_argument("--keep", type=Path, help="keep the runs' folders here")
    parser.add_argument("--test", action="store_true", help="smoke mode")
    args = parser.parse_args()
    if not 1 <= args.trials <= 25:
        parser.error("--trials: must be in [1, 25]")
    trials = 1 if args.test else args.trials
    where = Path(tempfile.mkdtemp(prefix="bench_protocol_"))
    runs = [(label, REPO, fields) for label, fields in args.stops]
    try:
        if args.baseline:
            runs.insert(0, (f"{args.baseline} ({args.stops[0][0]})",
                            export_revision(args.baseline, where), args.stops[0][1]))
        print(f"pouring protocol share: {trials} trial(s) per row and participant, "
              f"--workers {args.workers}, data {args.data if args.data.is_dir() else 'synthetic'}")
        fixed_cpu = 0.0  # smoke mode: no calibration run
        if not args.test:
            _, fixed_cpu, calibration = run_protocol(
                REPO, where / "calibration", trials=1, workers=args.workers, fields={},
                data=args.data, test=False, extra=CALIBRATION)
            fixed_cpu -= sum(float(r["planning_time_s"]) for r in calibration)
            print(f"calibration: {len(calibration)} cheap trial(s); fixed CPU of a run "
                  f"{fixed_cpu:.1f} s", flush=True)
        for i, (label, root, fields) in enumerate(runs):
            wall, cpu, rows = run_protocol(root, where / f"run_{i}", trials=trials,
                                           workers=args.workers, fields=fields,
                                           data=args.data, test=args.test)
            print("\n".join(summarize(label, wall, cpu, rows, args.workers, fixed_cpu)),
                  flush=True)
        if args.keep:
            shutil.copytree(where, args.keep, dirs_exist_ok=True)
    finally:
        shutil.rmtree(where, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
