#!/usr/bin/env python3
"""Omega Optimization on the pouring arm: solvers x formulations on the same candidate points.

Candidates come from the real demonstrations' constraint transitions when
``../shared/data/domain3_pouring`` is present (per transition A -> B: the set A | B and the
configuration of the tick on the side whose active set is A | B), otherwise from perturbed
projections of random configurations (:func:`ipd_drake.omega.robot.near_intersection_candidates`).
Every configuration (solver x formulation x constraint back end) solves the same points: OO from
the candidates, and with ``--methods OO CO`` also CO from uniform candidates (one seeded draw per
point, shared by all configurations). Printed per configuration: success rate under its
acceptance (strict for "hard", the paper's 0.075 for "groove"), strict success rate, median /
mean / max time per point, and time ratios to the default (nlopt, hard, auto) of the same method.

    python scripts/bench_omega_solvers.py                 # all available solvers, 45 real points
    python scripts/bench_omega_solvers.py --points 20 --methods OO CO --per-point
    python scripts/bench_omega_solvers.py --synthetic --scene pouring_obstacle
    python scripts/bench_omega_solvers.py --test          # smoke mode, a few seconds
"""

from __future__ import annotations

import argparse
import logging
import os
import time
from pathlib import Path

import numpy as np

from ipd_drake.domains.pouring.constraints import PouringConstraints, PouringConstraintsConfig
from ipd_drake.domains.pouring.scene import (
    POURING_OBSTACLE_SCENE_URL,
    POURING_SCENE_URL,
    ROBOT_MODEL_INSTANCES,
)
from ipd_drake.lfd.importers.sawyer import load_sawyer_published
from ipd_drake.omega.points import OmegaOptions
from ipd_drake.omega.robot import (
    PAPER_ACCEPTANCE,
    RobotOmegaOptimizer,
    available_solvers,
    near_intersection_candidates,
)
from ipd_drake.omega.solvers import SOLVER_NAMES, SolverConfig
from ipd_drake.robots import sawyer
from ipd_drake.robots.scenes import build_robot_diagram

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "domain3_pouring"
SCENES = {"pouring": POURING_SCENE_URL, "pouring_obstacle": POURING_OBSTACLE_SCENE_URL}
#: The demonstrated intersections of participants 1-3, for the synthetic source.
SYNTHETIC_SETS = [(1,), (1, 3), (1, 2, 3), (1, 2)]
DEFAULT = ("nlopt", "hard", "auto")


def demo_transition_points(folder: Path) -> list[tuple[tuple[int, ...], np.ndarray, str]]:
    """(ids, candidate, label) per constraint transition of every pouring demonstration."""
    points = []
    for path in sorted(folder.glob("participant_*/raw_demo_*.json")):
        demo = load_sawyer_published(path, domain="pouring")
        active = demo.active_constraints
        for i in range(1, len(active)):
            before, after = set(active[i - 1]), set(active[i])
            if before == after or not (before | after):
                continue
            ids = tuple(sorted(before | after))
            tick = i - 1 if before == set(ids) and after != set(ids) else i
            points.append((ids, np.array(demo.configurations[tick], dtype=float),
                           f"{path.parent.name}/{path.stem[9:17]}@{tick}"))
    return points


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=0, help="at most N points (0: all)")
    parser.add_argument("--solvers", nargs="+", default=list(SOLVER_NAMES))
    parser.add_argument("--formulations", nargs="+", default=["hard", "groove"])
    parser.add_argument("--backends", nargs="+", default=["auto", "python"],
                        help="set-constraint back ends of the hard formulation")
    parser.add_argument("--methods", nargs="+", default=["OO"], choices=["OO", "CO"])
    parser.add_argument("--scene", default="pouring", choices=sorted(SCENES))
    parser.add_argument("--synthetic", action="store_true", help="ignore the real demos")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--per-point", action="store_true",
                        help="also print every point's time for the default configuration")
    parser.add_argument("--test", action="store_true", help="smoke mode: 3 points")
    args = parser.parse_args()
    logging.getLogger("drake").setLevel(logging.ERROR)  # IPOPT's iteration-limit warnings
    rng = np.random.default_rng(args.seed)
    load_start = os.getloadavg()

    diagram = build_robot_diagram(scene_text=sawyer.SAWYER_ALONE_DIRECTIVES)
    constraints = PouringConstraints(sawyer.SawyerKinematics(diagram.plant()),
                                     PouringConstraintsConfig.planner_side())
    def optimizer(**kwargs) -> RobotOmegaOptimizer:
        return RobotOmegaOptimizer(kinematics=constraints.kinematics,
                                   constraint_for_set=constraints.constraint_for_set,
                                   scene=SCENES[args.scene],
                                   robot_model_instances=ROBOT_MODEL_INSTANCES, **kwargs)

    base = optimizer()
    if args.synthetic or not SHARED.is_dir():
        count = 3 if args.test else (args.points or 40)
        points = [(ids, q, f"synthetic {k}") for k, (ids, q, _) in enumerate(
            near_intersection_candidates(base, SYNTHETIC_SETS, count, rng))]
        source = "synthetic: projections of uniform configurations + N(0, 0.1 rad)"
    else:
        points = demo_transition_points(SHARED)
        source = f"{SHARED} (transition ticks)"
    if args.test:
        points = points[:3]
    elif args.points:
        points = points[:args.points]
    uniform = [base.uniform_candidate(rng) for _ in points]

    available = available_solvers()
    solvers = [s for s in args.solvers if s in available]
    skipped = [s for s in args.solvers if s not in available]
    configs = [(s, f, b) for f in args.formulations for b in
               (args.backends if f == "hard" else ["auto"]) for s in solvers]
    if DEFAULT in configs:
        configs.remove(DEFAULT)
        configs.insert(0, DEFAULT)
    optimizers = {}
    for _, formulation, backend in configs:
        if (formulation, backend) not in optimizers:
            optimizers[formulation, backend] = optimizer(
                formulation=formulation, constraint_backend=backend, checker=base.checker,
                acceptance_tolerance=PAPER_ACCEPTANCE if formulation == "groove" else None)
    print(f"points: {len(points)} from {source}; scene {args.scene}; constraints planner-side "
          f"(tilt 0.12 rad, centring +-0.02 m, strict tolerance 1e-3)")
    if skipped:
        print(f"solvers not available here (skipped): {', '.join(skipped)}")
    print(f"load average at start: {load_start[0]:.2f} {load_start[1]:.2f} {load_start[2]:.2f} "
          f"(2 cores shared)")

    rows = {}
    t_all = time.perf_counter()
    for method in args.methods:
        for solver, formulation, backend in configs:
            opt = optimizers[formulation, backend]
            options = OmegaOptions(solver=SolverConfig(name=solver))
            times, ok, strict, detail = [], 0, 0, []
            for (ids, candidate, label), q_uniform in zip(points, uniform, strict=True):
                start = candidate if method == "OO" else q_uniform
                p = opt.intersection_point(ids, start, method=method, options=options)
                times.append(p.solve_time_s)
                ok += p.success
                strict_ok = bool(np.isfinite(p.violation) and p.violation <= 1.0
                                 and opt.is_valid(p.q))
                strict += strict_ok
                detail.append((label, ids, p.solve_time_s, p.success, p.violation, p.reason))
            rows[method, solver, formulation, backend] = (np.array(times), ok, strict, detail)

    print()
    print(f"{'method':6} {'solver':6} {'formul.':7} {'backend':7} {'n':>3} {'succ %':>6} "
          f"{'strict %':>8} {'median ms':>9} {'mean ms':>8} {'max ms':>8} "
          f"{'med/def':>7} {'mean/def':>8}")
    for (method, solver, formulation, backend), (t, ok, strict, _) in rows.items():
        ref = rows.get((method, *DEFAULT))
        ratio_med = np.median(t) / np.median(ref[0]) if ref is not None else float("nan")
        ratio_mean = np.mean(t) / np.mean(ref[0]) if ref is not None else float("nan")
        n = len(t)
        print(f"{method:6} {solver:6} {formulation:7} {backend:7} {n:3d} {100 * ok / n:6.1f} "
              f"{100 * strict / n:8.1f} {1e3 * np.median(t):9.2f} {1e3 * np.mean(t):8.2f} "
              f"{1e3 * np.max(t):8.1f} {ratio_med:7.2f} {ratio_mean:8.2f}")
    print("succ %: acceptance of the formulation (hard: every residual within the strict "
          f"tolerance; groove: within {PAPER_ACCEPTANCE} m / rad), inside the joint limits, "
          "collision-free; strict %: the strict test for every row. Ratios: time / the default "
          "(nlopt, hard, auto) of the same method.")
    for method in args.methods:
        ref = rows.get((method, *DEFAULT))
        if ref is not None:
            print(f"{method} default: 5 intersection points per trial ~ "
                  f"{5 * np.mean(ref[0]):.3f} s (mean) of the 5 s trial budget")
    if args.per_point:
        for method in args.methods:
            ref = rows.get((method, *DEFAULT))
            if ref is None:
                continue
            print(f"\nper point, {method} nlopt hard auto:")
            for label, ids, t, success, violation, reason in ref[3]:
                print(f"  {label:40} {str(ids):10} {1e3 * t:7.2f} ms "
                      f"{'ok  ' if success else 'FAIL'} viol {violation:8.3g} {reason[:60]}")
    load_end = os.getloadavg()
    print(f"\nwall time {time.perf_counter() - t_all:.1f} s; load average at end: "
          f"{load_end[0]:.2f} {load_end[1]:.2f} {load_end[2]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
