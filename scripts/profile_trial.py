#!/usr/bin/env python3
"""Where a trial's time goes: the compiled share (Drake + numpy/scipy C code) against Python.

Profiles the planning of trials of one domain (everything ``planning_time_s`` counts:
intersection points, segments, smoothing, densification; the scoring of the plan is left out)
with cProfile and splits the time spent *in* each function
(cProfile's ``tottime``) into

* **Drake**: pydrake's C++ (forward kinematics, collision queries, the Omega solver);
* **numpy/scipy C**: numpy's and scipy's compiled functions and methods (matmul, LAPACK, ufuncs);
* **other C builtins**: the interpreter's own C functions (``math``, ``list``, ``dict`` ...);
* **Python**: every Python-level function, numpy's Python wrappers included.

The compiled share is Drake + numpy/scipy C over the total (issue 17's target: >= 60 %);
"all C" adds the other builtins. cProfile charges its own per-call overhead to the profiled
code, and numpy work dispatched by an operator (``a @ b``, ``a + b``, indexing: no function
call for cProfile to see) to the Python function that runs it, so the Python share it reports
is an upper bound (a sampling profiler sees less).

    python scripts/profile_trial.py --domain pouring        # OO, the authors' participants 1-3
    python scripts/profile_trial.py --domain planar --trials 5 --baseline none   # this checkout
    python scripts/profile_trial.py --domain handover --sampling uniform
    python scripts/profile_trial.py --domain biased-sampling   # Domain I, 1000 points, 0 % bias
    python scripts/profile_trial.py --domain pouring --test    # smoke mode: one small trial

Each side runs in a subprocess of this script that imports ``ipd_drake`` from its own folder:
this checkout, and ``--baseline REV`` (52442c8 unless given) too (exported with ``git archive``
into a temporary folder, as ``bench_speed.py`` does), so the compiled share prints as today
against new in one run.
"""

from __future__ import annotations

import argparse
import cProfile
import json
import os
import pstats
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DOMAINS = ("planar", "pouring", "handover", "biased-sampling")
PARTICIPANTS = ("1", "2", "3")
TARGET_COMPILED_SHARE = 0.60
sys.path.insert(0, str(Path(__file__).resolve().parent))
# The same data folder and baseline export as the speed goals.
from bench_speed import DEFAULT_BASELINE, SHARED, export_revision  # noqa: E402


def make_run(domain: str, trials: int, sampling: str, test: bool):
    """A function that runs the domain's trials (built outside the profiled region)."""
    from ipd_drake.evaluation.trials import TrialKey

    participants = list(PARTICIPANTS[:1] if test else PARTICIPANTS)
    if domain in ("pouring", "planar", "handover"):
        if domain == "pouring":
            from ipd_drake.domains.pouring import experiment as ex

            data = SHARED / "domain3_pouring"
            config = (ex.PouringEvaluationConfig(demos=str(data), participants=participants)
                      if data.is_dir() else ex.PouringEvaluationConfig(synthetic_participants=1))
            by_participant = ex.load_pouring_participants(config)
            obstacles = ("no",) if test else ("yes", "no")
        elif domain == "planar":
            from ipd_drake.domains.planar import experiment as ex

            data = SHARED / "domain2_planar"
            config = (ex.PlanarEvaluationConfig(demos=str(data), participants=participants)
                      if data.is_dir() else ex.PlanarEvaluationConfig())
            by_participant = ex.load_planar_participants(config)
            obstacles = ("no",)
        else:
            from ipd_drake.domains.handover import experiment as ex

            config = ex.HandoverEvaluationConfig(seed=0)
            by_participant = ex.load_handover_participants(config)
            first = next(iter(by_participant))
            by_participant = {first: by_participant[first]}
            obstacles = ("no",)
            data = None
        if data is not None and data.is_dir():
            by_participant = {p: d for p, d in by_participant.items() if p in participants}
        task, _ = ex.build_task(config, by_participant)
        state = task.setup()
        # Planning only: the trial's scoring against the demonstrations (A2S, A2F) is left
        # out of the profile.
        ex.score_plan = lambda plan, *args, **kwargs: {
            "success": bool(plan.success), "planning_time_s": plan.planning_time_s,
            "failure_reason": plan.failure_reason}
        keys = [TrialKey(domain, p, sampling, "OO", o, t) for p in by_participant
                for o in obstacles for t in range(trials)]

        def run() -> str:
            rows = [task.run_trial(state, key) for key in keys]
            ok = sum(bool(r["success"]) for r in rows)
            return f"{len(rows)} OO trial(s), {sampling} sampling, {ok} succeeded"

        return run
    from ipd_drake.domains.biased_sampling import sampling_study as study

    data = SHARED / "domain1_biased_sampling" / "orientation"
    demos = study.load_domain1_demonstrations("orientation", data if data.is_dir() else None)
    points = 50 if test else 1000
    # What run_sampling_study builds before its clock starts, built here outside the profile.
    options = study.SamplingStudyOptions()
    kinematics = study.build_domain1_kinematics()
    checker = study.make_domain1_collision_checker()
    constraint = study.TsrConstraint(kinematics, study.task_tsr("orientation"),
                                     tolerance=(options.tolerance, options.tolerance))
    kde = study.ConfigurationKde(study.demonstration_configurations(demos),
                                 study.IdentityFeatureMap(), float(options.bandwidth))
    uniform = study.UniformJointSampler(kinematics.lower, kinematics.upper)

    def run() -> str:
        for r in range(trials):
            study.run_bias_level("orientation", study.BiasedSampler(kde, uniform, 0.0),
                                 constraint, kinematics, points=points,
                                 rng=study.level_rng(r, 0.0), options=options, checker=checker)
        return f"{trials} run(s) of {points} compliant orientation points at 0 % bias"

    return run


#: Stages of a trial: (label, file names, function); cProfile's cumulative time of each (a
#: stage's own callees included, so the shares need not add up to 100 %). The projection moved
#: from constraints.py to projection.py: both names count, for a baseline revision.
STAGES = (("CBiRRT2 search", ("cbirrt.py",), "cbirrt"),
          ("shortcut smoothing", ("smoothing.py",), "shortcut_smooth"),
          ("densification", ("smoothing.py",), "densify_on_manifold"),
          ("intersection points (Omega)", ("robot.py",), "intersection_point"),
          ("intersection points (planar Omega)", ("omega.py",), "planar_intersection_point"),
          ("timing (Toppra)", ("toppra.py",), "time_segments"),
          ("re-validation", ("validate.py",), "validate_trajectory"),
          ("projections", ("projection.py", "constraints.py"), "project_unchecked"),
          ("projections (batched)", ("projection.py", "constraints.py"),
           "project_batch_unchecked"),
          ("collision queries (Drake)", ("~",), "CheckConfig"))


def stage_times(stats: pstats.Stats) -> list[tuple[str, float]]:
    """(label, cumulative seconds) of every stage of :data:`STAGES` the profile saw."""
    out = []
    for label, filenames, name in STAGES:
        seconds = sum(ct for (f, _, n), (_, _, _, ct, _) in stats.stats.items()
                      if (Path(f).name in filenames or f in filenames) and (
                          n == name or ("~" in filenames and name in n)))
        if seconds > 0:
            out.append((label, seconds))
    return out


def category(key: tuple[str, int, str]) -> str:
    """Drake, numpy/scipy C, other C builtins or Python, for a pstats function key."""
    filename, _, name = key
    if filename != "~":
        return "Python"
    if "pydrake" in name:
        return "Drake"
    if "numpy" in name or "scipy" in name or "_flapack" in name:
        return "numpy/scipy C"
    return "other C builtins"


def profile(domain: str, trials: int, sampling: str, test: bool, top: int,
            out: str | None) -> dict:
    """Profiles the trials in this process (whichever ipd_drake is on the path): the figures."""
    run = make_run(domain, trials, sampling, test)
    prof = cProfile.Profile()
    t0 = time.perf_counter()
    prof.enable()
    what = run()
    prof.disable()
    wall = time.perf_counter() - t0
    stats = pstats.Stats(prof)
    totals: dict[str, float] = {}
    for key, (_, _, tottime, _, _) in stats.stats.items():
        totals[category(key)] = totals.get(category(key), 0.0) + tottime
    rows = sorted(stats.stats.items(), key=lambda item: -item[1][2])[:top]
    functions = [(tottime, cumtime, calls, category((filename, line, name)),
                  name if filename == "~" else f"{Path(filename).name}:{line}({name})")
                 for (filename, line, name), (_, calls, tottime, cumtime, _) in rows]
    if out:
        stats.dump_stats(out)
    return {"what": what, "wall_s": wall, "totals": totals, "stages": stage_times(stats),
            "functions": functions}


def report(domain: str, side: str, figures: dict) -> float:
    """Prints one side's profile; returns its compiled share."""
    totals = figures["totals"]
    total = sum(totals.values())
    print(f"{side}: {domain}: {figures['what']}; {figures['wall_s']:.2f} s under the profiler")
    for name in ("Drake", "numpy/scipy C", "other C builtins", "Python"):
        seconds = totals.get(name, 0.0)
        print(f"  {name:17} {seconds:8.3f} s  {100 * seconds / total:5.1f} %")
    compiled = (totals.get("Drake", 0.0) + totals.get("numpy/scipy C", 0.0)) / total
    all_c = compiled + totals.get("other C builtins", 0.0) / total
    print(f"compiled share (Drake + numpy/scipy C): {100 * compiled:.1f} %  (all C: "
          f"{100 * all_c:.1f} %); target >= {100 * TARGET_COMPILED_SHARE:.0f} %: "
          f"{'met' if compiled >= TARGET_COMPILED_SHARE else 'NOT met'}")
    print("stages (cumulative, nested stages included in their callers):")
    for label, seconds in figures["stages"]:
        print(f"  {label:35} {seconds:8.3f} s  {100 * seconds / total:5.1f} %")
    print(f"top {len(figures['functions'])} functions by own time:")
    for tottime, cumtime, calls, kind, where in figures["functions"]:
        print(f"  {tottime:8.3f} s own {cumtime:8.3f} s cum {calls:8d} calls  [{kind}] {where}")
    print()
    return compiled


def run_side(root: Path, args: argparse.Namespace) -> dict:
    """One side's profile in a subprocess that imports ipd_drake from ``root``."""
    env = dict(os.environ, PYTHONPATH=str(root), IPD_DRAKE_MODELS_DIR=str(root / "models"))
    command = [sys.executable, str(Path(__file__).resolve()), "--worker", "--domain",
               args.domain, "--trials", str(args.trials), "--sampling", args.sampling,
               "--top", str(args.top)] + (["--test"] if args.test else [])
    if args.out and root == REPO:
        command += ["--out", str(Path(args.out).resolve())]
    done = subprocess.run(command, env=env, cwd=str(root), capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"profile under {root} failed:\n{done.stderr[-3000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--domain", default="pouring", choices=DOMAINS)
    parser.add_argument("--trials", type=int, default=1,
                        help="trials per participant and obstacle condition (runs for "
                             "biased-sampling)")
    parser.add_argument("--sampling", default="biased", choices=["biased", "uniform"])
    parser.add_argument("--top", type=int, default=15, help="functions listed by own time")
    parser.add_argument("--baseline", default=None,
                        help=f"git revision of 'today' ({DEFAULT_BASELINE}, bench_speed's; "
                             "'none' profiles this checkout only, as --test does unless given)")
    parser.add_argument("--out", help="also write this checkout's cProfile stats to this file")
    parser.add_argument("--test", action="store_true", help="smoke mode")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.test:
        args.trials = 1
    if args.worker:
        print(json.dumps(profile(args.domain, args.trials, args.sampling, args.test, args.top,
                                 args.out)))
        return 0
    baseline = args.baseline or ("none" if args.test else DEFAULT_BASELINE)
    tmp = Path(tempfile.mkdtemp(prefix="profile_trial_"))
    try:
        sides = {"new": REPO}
        if baseline != "none":
            sides = {f"today ({baseline})": export_revision(baseline, tmp),
                     "new": REPO}
        shares = {side: report(args.domain, side, run_side(root, args))
                  for side, root in sides.items()}
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    if len(shares) > 1:
        print("compiled share, today -> new: "
              + " -> ".join(f"{100 * v:.1f} %" for v in shares.values()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
