#!/usr/bin/env python3
"""Issue 17's speed goals, today (a baseline revision) against this checkout, in one run.

Every goal is measured by a worker subprocess of this script per side: the baseline revision is
exported with ``git archive REV`` into a temporary folder and imported from there (its own
``PYTHONPATH``), this checkout from the repository that holds this script. The two sides of a
goal run one after the other, alternating which goes first per repeat, on the same trials
(same seeds), so the machine's load affects both alike. Figures are medians per trial of the
wall-clock time the trial rows record (``planning_time_s``: intersection points, segments,
smoothing, densification) and of the worker's CPU time per trial, which a loaded machine
inflates less.

Goals (issue 17; targets are wall-clock medians on this 2-core machine):

* ``pouring``: OO, biased sampling, both obstacle conditions, the authors' participants 1-3
  (``../shared/data/domain3_pouring``; the synthetic participants when missing), <= 0.1 s;
* ``planar``: OO, biased sampling, the authors' participants 1-3 (synthetic when missing),
  <= 0.01 s;
* ``orientation``: Domain I, 1000 compliant points at 0 % bias, <= 0.3 s per run;
* ``handover-biased`` / ``handover-uniform``: OO on the synthetic participant, <= 1 s / <= 2 s
  (4 x ``--trials`` trials: its one cell).

    python scripts/bench_speed.py                        # baseline 52442c8, 2 trials per cell
    python scripts/bench_speed.py --trials 5 --goals pouring planar
    python scripts/bench_speed.py --baseline none        # this checkout only
    python scripts/bench_speed.py --test                 # smoke mode: one small trial per goal
                                                         # (no hand-over with uniform sampling)
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
#: The authors' data: ``../shared/data`` beside the repository (or beside the folder holding
#: it, for a git worktree one level down); ``--data`` overrides it.
SHARED = next((p for p in (REPO.parent / "shared" / "data", REPO.parents[1] / "shared" / "data")
               if p.is_dir()), REPO.parent / "shared" / "data")
DEFAULT_BASELINE = "52442c8"
GOALS = ("pouring", "planar", "orientation", "handover-biased", "handover-uniform")
#: Target median per trial (s) of each goal.
TARGETS = {"pouring": 0.1, "planar": 0.01, "orientation": 0.3, "handover-biased": 1.0,
           "handover-uniform": 2.0}
PARTICIPANTS = ("1", "2", "3")
#: The hand-over has one participant and one condition: its goals run this many times --trials
#: (8 at the default 2, against the planar goal's 6 and the pouring goal's 12): one or two long
#: CBiRRT2 searches moved a median of 2 trials by 2x.
HANDOVER_CELL_FACTOR = 4


# ----------------------------------------------------------------------------- the worker
def _trial_times(task, keys) -> list[dict]:
    state = task.setup()
    out = []
    for key in keys:
        c0 = time.process_time()
        row = task.run_trial(state, key)
        out.append({"wall_s": float(row["planning_time_s"]),
                    "cpu_s": time.process_time() - c0, "success": bool(row["success"]),
                    "trial": f"{key.participant}/{key.obstacle}/{key.sampling}/{key.trial}"})
        print(f"{out[-1]['trial']}: {out[-1]['wall_s']:.3f} s", file=sys.stderr, flush=True)
    return out


def _worker(goal: str, trials: int, test: bool, shared: Path) -> list[dict]:
    """Runs one goal's trials in this process (imports whichever ipd_drake is on the path)."""
    from ipd_drake.evaluation.trials import TrialKey

    if goal == "pouring":
        from ipd_drake.domains.pouring.experiment import (
            PouringEvaluationConfig,
            build_task,
            load_pouring_participants,
        )

        data = shared / "domain3_pouring"
        participants = list(PARTICIPANTS[:1] if test else PARTICIPANTS)
        config = (PouringEvaluationConfig(demos=str(data), participants=participants)
                  if data.is_dir() else PouringEvaluationConfig(synthetic_participants=1))
        by_participant = load_pouring_participants(config)
        if data.is_dir():
            by_participant = {p: d for p, d in by_participant.items() if p in participants}
        task, _ = build_task(config, by_participant)
        obstacles = ("no",) if test else ("yes", "no")
        keys = [TrialKey("pouring", p, "biased", "OO", o, t) for p in by_participant
                for o in obstacles for t in range(trials)]
        return _trial_times(task, keys)
    if goal == "planar":
        from ipd_drake.domains.planar.experiment import (
            PlanarEvaluationConfig,
            build_task,
            load_planar_participants,
        )

        data = shared / "domain2_planar"
        participants = list(PARTICIPANTS[:1] if test else PARTICIPANTS)
        config = (PlanarEvaluationConfig(demos=str(data), participants=participants)
                  if data.is_dir() else PlanarEvaluationConfig())
        by_participant = load_planar_participants(config)
        if data.is_dir():
            by_participant = {p: d for p, d in by_participant.items() if p in participants}
        task, _ = build_task(config, by_participant)
        keys = [TrialKey("planar", p, "biased", "OO", "no", t) for p in by_participant
                for t in range(trials)]
        return _trial_times(task, keys)
    if goal == "orientation":
        try:  # the module's name since the house's second pass; the baseline has the old one
            from ipd_drake.domains.biased_sampling.sampling_study import (
                load_domain1_demonstrations,
                run_sampling_study,
            )
        except ModuleNotFoundError:
            from ipd_drake.domains.biased_sampling.study import (
                load_domain1_demonstrations,
                run_sampling_study,
            )

        data = shared / "domain1_biased_sampling" / "orientation"
        demos = load_domain1_demonstrations("orientation", data if data.is_dir() else None)
        out = []
        for r in range(trials):
            c0 = time.process_time()
            table = run_sampling_study("orientation", demos, points=20 if test else 1000,
                                       bias_fractions=(0.0,), seed=r)
            row = table.iloc[0]
            out.append({"wall_s": float(row["seconds"]), "cpu_s": time.process_time() - c0,
                        "success": not bool(row["capped"]), "trial": f"seed {r}"})
        return out
    if goal.startswith("handover-"):
        from ipd_drake.domains.handover.experiment import (
            HandoverEvaluationConfig,
            build_task,
            load_handover_participants,
        )

        sampling = goal.split("-", 1)[1]
        config = HandoverEvaluationConfig(seed=0)
        by_participant = load_handover_participants(config)
        participant = next(iter(by_participant))
        task, _ = build_task(config, {participant: by_participant[participant]})
        keys = [TrialKey("handover", participant, sampling, "OO", "no", t)
                for t in range(trials if test else HANDOVER_CELL_FACTOR * trials)]
        return _trial_times(task, keys)
    raise ValueError(f"unknown goal {goal!r}")


# ----------------------------------------------------------------------------- the runner
def export_revision(rev: str, where: Path) -> Path:
    """``git archive rev`` of this repository, unpacked into ``where``; returns the folder."""
    folder = where / f"rev_{rev}"
    folder.mkdir(parents=True)
    done = subprocess.run(["git", "-C", str(REPO), "archive", rev], capture_output=True)
    if done.returncode != 0:
        reason = (done.stderr.decode(errors="replace").strip().splitlines() or ["git failed"])
        print(f"error: --baseline {rev}: not a revision of {REPO} ({reason[-1]})",
              file=sys.stderr)
        raise SystemExit(2)
    archive = done.stdout
    subprocess.run(["tar", "-x", "-C", str(folder)], input=archive, check=True)
    return folder


def run_side(root: Path, goal: str, trials: int, test: bool, shared: Path) -> list[dict]:
    """One goal in a subprocess that imports ipd_drake from ``root``."""
    env = dict(os.environ, PYTHONPATH=str(root), IPD_DRAKE_MODELS_DIR=str(root / "models"))
    command = [sys.executable, str(Path(__file__).resolve()), "--worker", goal,
               "--trials", str(trials), "--data", str(shared)] + (["--test"] if test else [])
    done = subprocess.run(command, env=env, cwd=str(root), capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{goal} worker under {root} failed:\n{done.stderr[-3000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def median(values: list[float]) -> float:
    v = sorted(values)
    n = len(v)
    return float("nan") if n == 0 else (v[n // 2] if n % 2 else 0.5 * (v[n // 2 - 1] + v[n // 2]))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", default=None,
                        help=f"git revision of 'today' ({DEFAULT_BASELINE}; 'none' to skip; "
                             "--test skips it unless given)")
    parser.add_argument("--trials", type=int, default=2,
                        help="trials per cell (participant x obstacle, or runs of Domain I; "
                             f"the hand-over's one cell: {HANDOVER_CELL_FACTOR} x this)")
    parser.add_argument("--goals", nargs="+", default=list(GOALS), choices=GOALS)
    parser.add_argument("--repeats", type=int, default=1,
                        help="times each side runs each goal (alternating which goes first)")
    parser.add_argument("--json", help="also write the per-trial figures to this file")
    parser.add_argument("--data", type=Path, default=SHARED,
                        help="the authors' data folder (domain1_..., domain2_..., "
                             "domain3_...); synthetic participants where a domain is missing")
    parser.add_argument("--test", action="store_true", help="smoke mode")
    parser.add_argument("--worker", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        print(json.dumps(_worker(args.worker, args.trials, args.test, args.data)))
        return 0
    baseline = args.baseline or ("none" if args.test else DEFAULT_BASELINE)
    trials = 1 if args.test else args.trials
    goals = [g for g in args.goals if not (args.test and g == "handover-uniform")]
    tmp = Path(tempfile.mkdtemp(prefix="bench_speed_"))
    try:
        sides = {"new": REPO}
        if baseline != "none":
            sides = {"today": export_revision(baseline, tmp), "new": REPO}
        print(f"today = revision {baseline} exported with git archive into a temporary folder "
              f"and run from it (its own PYTHONPATH); new = {REPO}" if baseline != "none"
              else f"new = {REPO} only (no baseline)")
        print(f"data: {args.data if args.data.is_dir() else 'synthetic (no data folder)'}")
        print(f"{trials} trial(s) per cell, {args.repeats} repeat(s); load average "
              + ", ".join(f"{v:.1f}" for v in os.getloadavg()) + f" on {os.cpu_count()} CPUs")
        results: dict[str, dict[str, list[dict]]] = {}
        for goal in goals:
            results[goal] = {name: [] for name in sides}
            for r in range(args.repeats):
                order = list(sides) if r % 2 == 0 else list(sides)[::-1]
                for name in order:
                    results[goal][name] += run_side(sides[name], goal, trials, args.test,
                                                    args.data)
        print()
        print(f"{'goal':17} {'target s':>8} {'side':>5} {'trials':>6} {'success %':>9} "
              f"{'median s':>9} {'median cpu s':>12} {'mean s':>8}")
        for goal, by_side in results.items():
            for name, rows in by_side.items():
                wall = [r["wall_s"] for r in rows]
                cpu = [r["cpu_s"] for r in rows]
                ok = 100.0 * sum(r["success"] for r in rows) / max(len(rows), 1)
                print(f"{goal:17} {TARGETS[goal]:8.3g} {name:>5} {len(rows):6d} {ok:9.1f} "
                      f"{median(wall):9.4f} {median(cpu):12.4f} "
                      f"{sum(wall) / max(len(wall), 1):8.4f}")
        print()
        for goal, by_side in results.items():
            new = median([r["wall_s"] for r in by_side["new"]])
            line = (f"{goal:17} new median {new:.4f} s: target <= {TARGETS[goal]:g} s "
                    f"{'met' if new <= TARGETS[goal] else 'NOT met'}")
            if "today" in by_side:
                today = median([r["wall_s"] for r in by_side["today"]])
                today_cpu = median([r["cpu_s"] for r in by_side["today"]])
                new_cpu = median([r["cpu_s"] for r in by_side["new"]])
                line += (f"; today / new = {today / new:.2f}x wall, "
                         f"{today_cpu / new_cpu:.2f}x cpu")
            print(line)
        print("load average at the end: " + ", ".join(f"{v:.1f}" for v in os.getloadavg()))
        if args.json:
            Path(args.json).write_text(json.dumps(results, indent=1))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
