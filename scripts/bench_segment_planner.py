#!/usr/bin/env python
"""Benchmark one constrained segment: our CBiRRT2 against OMPL's constrained RRTConnect.

The problem is the wall scene (``models/scenes/sawyer_wall.dmd.yaml``): the Sawyer holds a cup
and carries it, upright, from one side of a wall on the table to the other
(``ipd_drake.robots.wall_scene.WALL_START_Q`` -> ``WALL_GOAL_Q``). Planners:

* ``cbirrt``: :func:`ipd_drake.planning.cbirrt.cbirrt` with the callables of
  :func:`ipd_drake.robots.primitives.make_primitives` (projection by
  :func:`ipd_drake.manifolds.constraints.project`, collision by the SceneGraphCollisionChecker).
* ``ompl-pj``: OMPL 2.0.1 ``ProjectedStateSpace`` + ``RRTConnect``.
* ``ompl-tb``: OMPL 2.0.1 ``TangentBundleStateSpace`` + ``RRTConnect`` (range = rho_s, as
  OMPL's ConstrainedPlanningCommon demo does for atlas-type spaces).
* ``cbirrt-band`` (extra, not in the ratios): ours with the upright *band* of the real task
  (tilt <= ``--band-deg``), which OMPL cannot express.

Same problem for all: OMPL gets an ``ob.Constraint`` subclass whose ``function``/``jacobian`` call
the very :class:`~ipd_drake.manifolds.pose.TsrConstraint` our planner projects onto, and a state
validity checker that calls our ``is_valid_fn`` (joint limits + CheckConfigCollisionFree).

Band -> equality. OMPL needs an equality constraint F(q) = 0 of fixed codimension (it builds
tangent spaces from the Jacobian's null space). Our upright TSR is a band (roll, pitch of the cup
frame within +-theta, yaw and position free); its residual is zero with a zero Jacobian inside
the band, which OMPL cannot use. For the comparison both planners therefore use the same TSR
with theta = 0: a codim-2 equality F(q) = (roll, pitch) of the cup frame (rad). OMPL accepts a
state when ||F||_2 <= tol (``--tolerance``); our projection stops when every |F_i| <= tol/sqrt(2),
which implies ||F||_2 <= tol: every vertex of either planner satisfies the same bound.

Resolutions: OMPL's geodesic step ``delta`` = our checker's ``edge_step_size`` (both 0.05 rad):
OMPL projects and collision-checks every delta along its edges; ours projects each
``--step-size`` vertex and collision-checks the straight edge between vertices every 0.05 rad
(so our edges are on the manifold only at their ends; the script reports the worst tilt along
them). RRTConnect's range for ompl-pj is OMPL's default (0.2 x the space's extent) unless
``--ompl-range`` is given. No path simplification for anyone.

Seeding: ours from ``numpy.random.default_rng(seed)``; OMPL through ``ompl.util.RNG.setSeed(seed)``
before each run, with fresh space/planner objects (OMPL logs "Random number generation already
started" when re-seeded in one process, yet the runs are reproducible: ``--test`` checks it).
Only the wall-clock limit makes runs non-deterministic.

Usage::

    python scripts/bench_segment_planner.py            # 20 seeds, 10 s per run
    python scripts/bench_segment_planner.py --seeds 5 --time-limit 5
    python scripts/bench_segment_planner.py --test     # smoke mode: 2 seeds, short limits

OMPL is an optional dependency (``pip install -e .[bench]``, i.e. ompl==2.0.1); without it
only our planner runs.
"""

from __future__ import annotations

import argparse
import dataclasses
import gc
import importlib.util
import math
import os
import statistics
import sys
import time

import numpy as np

from ipd_drake.manifolds.constraints import ProjectionOptions
from ipd_drake.manifolds.pose import TsrConstraint
from ipd_drake.manifolds.tsr import Tsr
from ipd_drake.planning.cbirrt import CbirrtOptions, cbirrt
from ipd_drake.planning.smoothing import path_length
from ipd_drake.robots import held_objects, primitives, sawyer, scenes, wall_scene

OURS = "cbirrt"
OURS_BAND = "cbirrt-band"
OMPL_PJ = "ompl-pj"
OMPL_TB = "ompl-tb"
ALL_PLANNERS = (OURS, OMPL_PJ, OMPL_TB, OURS_BAND)


@dataclasses.dataclass
class RunRecord:
    """One planning run (defaults are the pessimistic failure values)."""

    planner: str
    seed: int
    success: bool = False
    # Wall-clock time of the planner call (s); the time limit on failure.
    time_s: float = math.inf
    # Joint-space length of the path through its vertices (rad).
    path_length: float = math.nan
    num_vertices: int = 0
    # Worst ||F||_2 (rad) at the path's vertices, and along its edges (ours: straight edges
    # sampled every edge step; OMPL: its geodesic interpolation, path.interpolate()).
    max_vertex_violation: float = math.nan
    max_edge_violation: float = math.nan
    # Constraint value / Jacobian evaluations and validity checks during planning.
    num_values: int = 0
    num_jacobians: int = 0
    num_validity_checks: int = 0
    note: str = ""


class CountingConstraint:
    """A ManifoldConstraint proxy that counts value/jacobian calls (shared by all planners)."""

    def __init__(self, constraint):
        self.inner = constraint
        self.ambient_dim = constraint.ambient_dim
        self.codim = constraint.codim
        self.tolerance = constraint.tolerance
        self.num_values = 0
        self.num_jacobians = 0

    def value(self, q):
        self.num_values += 1
        return self.inner.value(q)

    def jacobian(self, q):
        self.num_jacobians += 1
        return self.inner.jacobian(q)

    def reset(self):
        self.num_values = 0
        self.num_jacobians = 0


@dataclasses.dataclass
class Problem:
    """Everything the planners share."""

    checker: object
    kinematics: sawyer.SawyerKinematics
    constraint: CountingConstraint  # the equality (theta = 0) upright TSR
    band_constraint: CountingConstraint  # the band (theta = band) upright TSR
    primitives: primitives.PlannerPrimitives
    band_primitives: primitives.PlannerPrimitives
    start: np.ndarray
    goal: np.ndarray
    args: argparse.Namespace


def upright_tsr(theta_rad: float) -> Tsr:
    """Cup frame upright within theta (roll and pitch of the cup frame C in W), yaw/position free.

    T = W (X_WT identity), X_TE = X_CE (the hand in the cup frame), so the displaced frame E' is
    the cup frame and R_TE' = R_WC.
    """
    inf = math.inf
    bounds = [[-inf, inf]] * 3 + [[-theta_rad, theta_rad]] * 2 + [[-math.pi, math.pi]]
    return Tsr(None, held_objects.CUP_IN_HAND.inverse(), bounds, name=f"upright<={theta_rad:g}")


def build_problem(args) -> Problem:
    diagram = scenes.build_robot_diagram(scene=wall_scene.WALL_SCENE_URL)
    checker = scenes.make_collision_checker(
        diagram, model_instance_names=wall_scene.WALL_SCENE_ROBOT_INSTANCES,
        edge_step_size=args.edge_step)
    kinematics = sawyer.SawyerKinematics(checker.plant())
    row_tol = args.tolerance / math.sqrt(2.0)
    equality = CountingConstraint(TsrConstraint(kinematics, upright_tsr(0.0),
                                                tolerance=(1e-3, row_tol)))
    band = CountingConstraint(TsrConstraint(kinematics, upright_tsr(math.radians(args.band_deg)),
                                            tolerance=(1e-3, row_tol)))
    options = ProjectionOptions(tolerance_scale=1.0, max_iterations=args.projection_iterations)
    prims = primitives.make_primitives(checker, kinematics, equality,
                                           step_size=args.step_size,
                                           edge_step_size=args.edge_step,
                                           projection_options=options)
    band_prims = primitives.make_primitives(checker, kinematics, band,
                                                step_size=args.step_size,
                                                edge_step_size=args.edge_step,
                                                projection_options=options)
    start = np.array(wall_scene.WALL_START_Q)
    goal = np.array(wall_scene.WALL_GOAL_Q)
    for name, q in (("start", start), ("goal", goal)):
        if not prims.is_valid_fn(q):
            raise RuntimeError(f"the wall problem's {name} is invalid (collision / limits)")
        norm = float(np.linalg.norm(equality.inner.value(q)))
        if norm > args.tolerance:
            raise RuntimeError(f"the wall problem's {name} tilts by {norm:.2e} rad > tolerance")
    return Problem(checker, kinematics, equality, band, prims, band_prims, start, goal, args)


def edge_violation(path: np.ndarray, constraint, step: float) -> float:
    """Worst ||F|| along the straight edges of path (M, nq), sampled every `step` (rad)."""
    worst = 0.0
    for a, b in zip(path[:-1], path[1:], strict=True):
        n = max(1, math.ceil(float(np.linalg.norm(b - a)) / step))
        for t in np.linspace(0.0, 1.0, n + 1):
            worst = max(worst, float(np.linalg.norm(constraint.value(a + t * (b - a)))))
    return worst


def run_cbirrt(problem: Problem, seed: int, *, band: bool = False) -> RunRecord:
    args = problem.args
    prims = problem.band_primitives if band else problem.primitives
    constraint = problem.band_constraint if band else problem.constraint
    record = RunRecord(OURS_BAND if band else OURS, seed, time_s=args.time_limit)
    constraint.reset()
    prims.counters.reset()
    options = CbirrtOptions(step_size=args.step_size, max_iterations=10**9,
                            max_time_s=args.time_limit)
    result = cbirrt(problem.start, problem.goal, **prims.planner_kwargs(), options=options,
                    rng=np.random.default_rng(seed))
    record.num_values = constraint.num_values
    record.num_jacobians = constraint.num_jacobians
    record.num_validity_checks = prims.counters.config_checks
    if not result.success:
        record.note = result.reason
        return record
    path = result.path
    record.success = True
    record.time_s = result.planning_time_s
    record.path_length = path_length(path, prims.distance_fn)
    record.num_vertices = path.shape[0]
    inner = constraint.inner
    record.max_vertex_violation = max(float(np.linalg.norm(inner.value(q))) for q in path)
    record.max_edge_violation = edge_violation(path, inner, args.edge_step)
    if not all(prims.is_edge_valid_fn(a, b) for a, b in zip(path[:-1], path[1:], strict=True)):
        record.note = "BUG: an edge is in collision"
    return record


def run_ompl(problem: Problem, kind: str, seed: int) -> RunRecord:
    """One OMPL run; kind is OMPL_PJ or OMPL_TB."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    args = problem.args
    record = RunRecord(kind, seed, time_s=args.time_limit)
    constraint = problem.constraint
    nq = problem.kinematics.num_joints
    is_valid_fn = problem.primitives.is_valid_fn

    class DrakeConstraint(ob.Constraint):
        """Our TsrConstraint as an OMPL equality constraint F(q) = 0."""

        def __init__(self):
            super().__init__(nq, constraint.codim, args.tolerance)

        def function(self, x, out):
            out[:] = constraint.value(x)

        def jacobian(self, x, out):
            out[:, :] = constraint.jacobian(x)

    num_checks = [0]

    def state_validity(state) -> bool:
        num_checks[0] += 1
        return is_valid_fn(np.array([state[i] for i in range(nq)]))

    ou.setLogLevel(ou.LOG_NONE)  # silences the "already started" message of re-seeding
    ou.RNG.setSeed(seed + 1)  # OMPL treats seed 0 as "pick one at random"
    ou.setLogLevel(ou.LOG_WARN)
    ompl_constraint = DrakeConstraint()
    ompl_constraint.setMaxIterations(args.projection_iterations)
    ambient = ob.RealVectorStateSpace(nq)
    bounds = ob.RealVectorBounds(nq)
    for i in range(nq):
        bounds.setLow(i, float(problem.primitives.lower[i]))
        bounds.setHigh(i, float(problem.primitives.upper[i]))
    ambient.setBounds(bounds)
    if kind == OMPL_PJ:
        space = ob.ProjectedStateSpace(ambient, ompl_constraint)
        space_info = ob.ConstrainedSpaceInformation(space)
    else:
        space = ob.TangentBundleStateSpace(ambient, ompl_constraint)
        space_info = ob.TangentBundleSpaceInformation(space)
    space.setDelta(args.edge_step)
    space.setup()
    setup = og.SimpleSetup(space_info)
    setup.setStateValidityChecker(state_validity)
    start, goal = space.allocState(), space.allocState()
    start.copy(problem.start.tolist())
    goal.copy(problem.goal.tolist())
    if kind == OMPL_TB:
        space.anchorChart(start)
        space.anchorChart(goal)
    setup.setStartAndGoalStates(start, goal)
    planner = og.RRTConnect(space_info)
    if kind == OMPL_TB:
        planner.setRange(space.getRho_s())
    elif args.ompl_range > 0:
        planner.setRange(args.ompl_range)
    setup.setPlanner(planner)
    setup.setup()
    constraint.reset()
    t0 = time.perf_counter()
    setup.solve(args.time_limit)
    elapsed = time.perf_counter() - t0
    record.num_values = constraint.num_values
    record.num_jacobians = constraint.num_jacobians
    record.num_validity_checks = num_checks[0]
    record.note = f"range {planner.getRange():.3f}"
    if setup.haveExactSolutionPath():
        solution = setup.getSolutionPath()
        path = np.array([[solution.getState(k)[i] for i in range(nq)]
                         for k in range(solution.getStateCount())])
        record.success = True
        record.time_s = elapsed
        record.num_vertices = path.shape[0]
        record.path_length = path_length(path, problem.primitives.distance_fn)
        inner = constraint.inner
        record.max_vertex_violation = max(float(np.linalg.norm(inner.value(q))) for q in path)
        solution.interpolate()
        dense = [[solution.getState(k)[i] for i in range(nq)]
                 for k in range(solution.getStateCount())]
        record.max_edge_violation = max(float(np.linalg.norm(inner.value(np.array(q))))
                                        for q in dense)
        if not (np.array_equal(path[0], problem.start) and np.array_equal(path[-1], problem.goal)):
            record.note += "; endpoints moved"
        del solution
    # Break the Python <-> C++ reference cycles before the next run.
    del setup, planner, space_info, space, ambient, ompl_constraint, start, goal
    gc.collect()
    return record


def _median(values):
    return statistics.median(values) if values else math.nan


def summarize(records: list[RunRecord], planners, time_limit: float) -> dict:
    rows = {}
    for name in planners:
        rs = [r for r in records if r.planner == name]
        if not rs:
            continue
        ok = [r for r in rs if r.success]
        rows[name] = dict(
            n=len(rs), successes=len(ok),
            median_all=_median([r.time_s if r.success else time_limit for r in rs]),
            median_ok=_median([r.time_s for r in ok]),
            length=_median([r.path_length for r in ok]),
            vertices=_median([r.num_vertices for r in ok]),
            vertex_violation=max((r.max_vertex_violation for r in ok), default=math.nan),
            edge_violation=max((r.max_edge_violation for r in ok), default=math.nan),
            values=_median([r.num_values for r in rs]),
            checks=_median([r.num_validity_checks for r in rs]))
    return rows


def print_summary(rows: dict, args) -> None:
    print()
    print(f"{'planner':<12} {'success':>9} {'median s':>9} {'med ok s':>9} {'length':>7} "
          f"{'verts':>6} {'max |F| vert':>12} {'max |F| edge':>12} {'F evals':>8} "
          f"{'checks':>7}")
    for name, r in rows.items():
        print(f"{name:<12} {r['successes']:>4}/{r['n']:<4} {r['median_all']:>9.3f} "
              f"{r['median_ok']:>9.3f} {r['length']:>7.2f} {r['vertices']:>6.0f} "
              f"{r['vertex_violation']:>12.1e} {r['edge_violation']:>12.1e} "
              f"{r['values']:>8.0f} {r['checks']:>7.0f}")
    print("(median s: failures count as the time limit; med ok s: successful runs only; "
          "|F| = cup tilt (roll, pitch) norm in rad, for cbirrt-band the tilt past its band; "
          "F evals, checks: medians per run)")
    if OURS in rows:
        for other in (OMPL_PJ, OMPL_TB):
            if other in rows:
                ours, theirs = rows[OURS], rows[other]
                ratio = ours["median_all"] / theirs["median_all"]
                print(f"ratio {OURS}/{other}: median time {ratio:.3f} "
                      f"({ours['median_all']:.3f} s / {theirs['median_all']:.3f} s), "
                      f"success {ours['successes']}/{ours['n']} vs "
                      f"{theirs['successes']}/{theirs['n']}")


def parse_args(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=20, help="runs per planner (seeds 0..N-1, "
                        "offset by --first-seed)")
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--time-limit", type=float, default=10.0, help="per run (s)")
    parser.add_argument("--planners", default=",".join(ALL_PLANNERS),
                        help=f"comma-separated subset of {','.join(ALL_PLANNERS)}")
    parser.add_argument("--step-size", type=float, default=0.2,
                        help="our CBiRRT2 extension step (rad)")
    parser.add_argument("--edge-step", type=float, default=0.05,
                        help="collision-check resolution = OMPL's delta (rad)")
    parser.add_argument("--tolerance", type=float, default=1e-3,
                        help="bound on ||(roll, pitch)||_2 of the cup (rad), both planners")
    parser.add_argument("--band-deg", type=float, default=15.0,
                        help="tilt band of the extra cbirrt-band run (deg)")
    parser.add_argument("--projection-iterations", type=int, default=50,
                        help="max projection iterations, both planners")
    parser.add_argument("--ompl-range", type=float, default=0.0,
                        help="RRTConnect range for ompl-pj (rad); 0 = OMPL's default")
    parser.add_argument("--test", action="store_true",
                        help="smoke mode: 2 seeds, 3 s limit, plus a determinism check")
    parser.add_argument("--verbose", action="store_true", help="print every run")
    args = parser.parse_args(argv)
    if args.test:
        args.seeds = min(args.seeds, 2)
        args.time_limit = min(args.time_limit, 3.0)
    return args


def main(argv=None) -> int:
    args = parse_args(argv)
    planners = [p.strip() for p in args.planners.split(",") if p.strip()]
    unknown = set(planners) - set(ALL_PLANNERS)
    if unknown:
        print(f"unknown planners: {sorted(unknown)}", file=sys.stderr)
        return 2
    have_ompl = importlib.util.find_spec("ompl") is not None
    if not have_ompl and any(p.startswith("ompl") for p in planners):
        print("OMPL is not installed (pip install 'ompl==2.0.1', or the [bench] extra): "
              "running our planner only", file=sys.stderr)
        planners = [p for p in planners if not p.startswith("ompl")]
    if have_ompl:
        import ompl

        version = getattr(ompl, "__version__", None)
        if version is None:
            from importlib.metadata import version as dist_version

            version = dist_version("ompl")
        print(f"OMPL {version}")
    load = os.getloadavg()
    print(f"machine: {os.cpu_count()} cores, load average {load[0]:.2f} {load[1]:.2f} "
          f"{load[2]:.2f} at start")
    t_build = time.perf_counter()
    problem = build_problem(args)
    print(f"wall problem built in {time.perf_counter() - t_build:.2f} s; equality constraint "
          f"codim {problem.constraint.codim}, tolerance ||F|| <= {args.tolerance:g} rad; "
          f"{args.seeds} seeds x {planners}, limit {args.time_limit:g} s per run")
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    records = []
    for name in planners:
        for seed in seeds:
            if name == OURS:
                record = run_cbirrt(problem, seed)
            elif name == OURS_BAND:
                record = run_cbirrt(problem, seed, band=True)
            else:
                record = run_ompl(problem, name, seed)
            records.append(record)
            if args.verbose or args.test:
                print(f"  {record.planner:<12} seed {seed:>3}: "
                      f"{'ok  ' if record.success else 'FAIL'} {record.time_s:7.3f} s, "
                      f"{record.num_vertices:4d} vertices, |F| vert "
                      f"{record.max_vertex_violation:.1e} edge {record.max_edge_violation:.1e}, "
                      f"{record.num_values} F evals, {record.num_validity_checks} checks "
                      f"{record.note}")
    rows = summarize(records, planners, args.time_limit)
    print_summary(rows, args)
    status = 0
    if any(r.note.startswith("BUG") for r in records):
        print("ERROR: a returned path has a colliding edge", file=sys.stderr)
        status = 1
    if args.test:
        # Determinism: the same seed twice gives the same run (same constraint evaluations).
        again = [run_cbirrt(problem, args.first_seed)]
        first = [r for r in records if r.planner == OURS and r.seed == args.first_seed]
        if have_ompl and OMPL_PJ in planners:
            again.append(run_ompl(problem, OMPL_PJ, args.first_seed))
            first += [r for r in records if r.planner == OMPL_PJ and r.seed == args.first_seed]
        for a, b in zip(first, again, strict=False):
            same = (a.success and b.success and a.num_values == b.num_values
                    and a.num_vertices == b.num_vertices)
            print(f"determinism {a.planner} seed {a.seed}: "
                  f"{'same run' if same else 'DIFFERENT'} ({a.num_values} vs {b.num_values} "
                  f"F evals)")
            if not same and a.success and b.success:
                status = 1
    load = os.getloadavg()
    print(f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} at end")
    sys.stdout.flush()
    return status


if __name__ == "__main__":
    sys.exit(main())
