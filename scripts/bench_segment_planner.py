#!/usr/bin/env python
"""Benchmark one constrained segment: our CBiRRT2 against OMPL's constrained RRTConnect.

The problem is the wall scene (``models/scenes/sawyer_wall.dmd.yaml``): the Sawyer holds a cup
and carries it from one side of a wall on the table to the other
(``ipd_drake.robots.wall_benchmark.WALL_START_Q`` -> ``WALL_GOAL_Q``), under one of two
constraint variants (``--variants``):

* ``upright``: the cup upright (the roll and pitch of the cup frame zero, codim 2; position
  and yaw free), over the wall or around its near end;
* ``upright-level``: upright and at the endpoints' height (the cup frame's world z at
  ``WALL_START_CUP_POSITION``'s, codim 3): the cup cannot go over the wall, only around its
  near end. The two are issue 17's "tool pointing down, and additionally at a fixed height"
  on this scene (the cup's axis held vertical as a tool's would be).

Planners, all built by :func:`ipd_drake.planning.segment.make_segment_planner` (what
``evaluate pouring --segment-planner`` uses) and given the same
:class:`~ipd_drake.planning.segment.SegmentCallables` from
:func:`ipd_drake.robots.primitives.make_primitives` (projection by
:func:`ipd_drake.manifolds.projection.project`, collision by one SceneGraphCollisionChecker
with the Sawyer's planning collision model, ``--collision-model``, spheres by default as in
the Sawyer domains):

* ``cbirrt``: our CBiRRT2 (:func:`ipd_drake.planning.cbirrt.cbirrt`) with the Sawyer's planner
  defaults (:func:`ipd_drake.robots.sawyer.planner_defaults`: step 0.35 rad, connection
  within 0.05 rad; ``--step-size``).
* ``ompl-projected``, ``ompl-atlas``, ``ompl-tangent-bundle``: OMPL 2.0.1's RRTConnect in its
  ``ProjectedStateSpace``, ``AtlasStateSpace`` and ``TangentBundleStateSpace``, through the
  package's adapter :class:`ipd_drake.planning.ompl_planners.OmplPlanner` (its constraint calls
  the very :class:`~ipd_drake.manifolds.pose.TsrConstraint` our planner projects onto, its
  validity check our joint limits and ``is_valid_fn``).
* ``<planner>-band`` (extras, not in the ratios; ``cbirrt-band`` runs by default): the same
  planner on the upright *band* of the task (tilt <= ``--band-deg``; the height, where the
  variant has one, still fixed); the OMPL adapters plan it through slack variables (see
  :mod:`ipd_drake.planning.ompl_planners`).

The comparison (the ratios) is on an equality: F(q) = (roll, pitch) of the cup frame (rad),
and for ``upright-level`` also z - z0 (m). OMPL accepts a state when ||F||_2 <= tol
(``--tolerance``: the adapter divides F by a row tolerance of tol and uses OMPL's tolerance 1);
our projection stops when every |F_i| <= tol/sqrt(codim), which implies ||F||_2 <= tol: every
vertex of either planner satisfies the same bound.

Resolutions: OMPL's geodesic step ``delta`` = our checker's ``edge_step_size`` (both 0.05 rad):
OMPL projects and collision-checks every delta along its edges; ours projects each
``--step-size`` vertex and collision-checks the straight edge between vertices every 0.05 rad
(so our planner's edges are on the manifold only at their ends; the post-processing densifies
them, and the script reports the worst |F| along the returned path's edges). RRTConnect's
range for ompl-projected is OMPL's own default, 0.2 x the extent of the joint box (2.9 rad; a
0.2 rad range did not finish in 3 s), unless ``--ompl-range`` is given; the atlas spaces use
their rho_s. OMPL's path is its geodesic interpolation (about delta apart, so its vertex count
is not comparable with ours), which the adapter checks with our callables. OMPL's paths are
not simplified; ours are post-processed as :func:`ipd_drake.planning.segment.plan_segment`
does it, with the Sawyer's smoothing defaults (shortcuts, elastic shortening, projected
densification to 0.05 rad; ``--smoothing-budget``), and the script prints our planning alone,
our post-processing, our total, and the ratios of each OMPL planner's time to ours with and
without post-processing (``--no-post-processing``: our planner alone), per variant, then one
table of the goals (issue 17: ours >= 10x faster than the best OMPL planner with
post-processing, post-processing <= planning, success at least as high).

Seeding and state: every planner takes ``numpy.random.default_rng(seed)``; the adapter seeds
OMPL's generator from it before each run, with fresh space/planner objects, and the callables
forget the collision verdicts they remember before each run (every run starts cold), so runs
are reproducible (``--test`` checks it). Only the wall-clock limit makes runs
non-deterministic. Runs are interleaved per seed (each planner's seed s, then seed s + 1), so a
change of the machine's load reaches every planner alike.

Usage::

    python scripts/bench_segment_planner.py            # 20 seeds, 10 s per run, both variants
    python scripts/bench_segment_planner.py --seeds 5 --time-limit 5 --variants upright
    python scripts/bench_segment_planner.py --planners ompl-atlas-band,cbirrt-band
    python scripts/bench_segment_planner.py --test     # smoke mode: 2 seeds, short limits

OMPL is an optional dependency (``pip install -e .[bench]``, i.e. ompl==2.0.1); without it
only our planner runs.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from ipd_drake.manifolds.pose import TsrConstraint
from ipd_drake.manifolds.projection import ProjectionOptions
from ipd_drake.manifolds.tsr import Tsr
from ipd_drake.planning.cbirrt import CbirrtOptions
from ipd_drake.planning.segment import (
    SEGMENT_PLANNERS,
    SegmentCallables,
    make_segment_planner,
    post_process,
)
from ipd_drake.planning.smoothing import path_length
from ipd_drake.robots import held_objects, primitives, sawyer, scenes
from ipd_drake.robots import wall_benchmark as wall_scene

OURS = "cbirrt"
OMPL_PLANNERS = tuple(name for name in SEGMENT_PLANNERS if name.startswith("ompl"))
BAND = "-band"
OURS_BAND = OURS + BAND
ALL_PLANNERS = SEGMENT_PLANNERS + tuple(name + BAND for name in SEGMENT_PLANNERS)
DEFAULT_PLANNERS = SEGMENT_PLANNERS + (OURS_BAND,)


@dataclasses.dataclass
class RunRecord:
    """One planning run (defaults are the pessimistic failure values)."""

    planner: str
    seed: int
    variant: str = "upright"
    success: bool = False
    # Wall-clock time of the planner call (s); the time limit on failure.
    time_s: float = math.inf
    # Ours only: wall-clock time of the post-processing (shortcuts, elastic shortening,
    # projected densification with the Sawyer's defaults) after a successful plan (s), and the
    # post-processed path's length (rad).
    post_time_s: float = 0.0
    planned_length: float = math.nan
    # Ours only: edges densification kept as they were (off the manifold; see
    # segment.PostProcessed).
    edges_kept: int = 0
    # Joint-space length of the path through its vertices (rad).
    path_length: float = math.nan
    num_vertices: int = 0
    # Worst ||F||_2 (rad) at the path's vertices, and along its straight edges sampled every
    # edge step (OMPL's vertices are its geodesic interpolation, about delta apart).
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

    # the band form, counted as values and Jacobians (what the OMPL adapter evaluates)
    band_lower = property(lambda self: self.inner.band_lower)
    band_upper = property(lambda self: self.inner.band_upper)
    band_tolerance = property(lambda self: self.inner.band_tolerance)

    def band_value(self, q):
        self.num_values += 1
        return self.inner.band_value(q)

    def band_jacobian(self, q):
        self.num_jacobians += 1
        return self.inner.band_jacobian(q)

    def reset(self):
        self.num_values = 0
        self.num_jacobians = 0


#: The constraint variants (see the module docstring): name -> the cup's height is fixed.
VARIANTS = {"upright": False, "upright-level": True}
#: The planner's collision models of the arm (as PouringProblemConfig.collision_model).
COLLISION_MODELS = ("spheres", "capsules")


@dataclasses.dataclass
class Variant:
    """One constraint variant's constraints and callables (shared by all planners)."""

    name: str
    constraint: CountingConstraint  # the equality (theta = 0) TSR
    band_constraint: CountingConstraint  # the band (theta = band) TSR
    # The same two with a row tolerance of --tolerance: OMPL's ||F / tol||_2 <= 1 is then
    # ||F||_2 <= tol, the bound our vertices meet.
    ompl_constraint: CountingConstraint
    ompl_band_constraint: CountingConstraint
    primitives: primitives.PlannerPrimitives
    band_primitives: primitives.PlannerPrimitives


@dataclasses.dataclass
class Problem:
    """Everything the planners share."""

    checker: object
    kinematics: sawyer.SawyerKinematics
    variants: dict[str, Variant]
    start: np.ndarray
    goal: np.ndarray
    args: argparse.Namespace


def upright_tsr(theta_rad: float, height_m: float | None = None) -> Tsr:
    """Cup frame upright within theta (roll and pitch of the cup frame C in W), yaw and
    position free, or with the cup frame's world z at height_m.

    T = W (X_WT identity), X_TE = X_CE (the hand in the cup frame), so the displaced frame E' is
    the cup frame and R_TE' = R_WC.
    """
    inf = math.inf
    z = [-inf, inf] if height_m is None else [height_m, height_m]
    bounds = ([[-inf, inf]] * 2 + [z] + [[-theta_rad, theta_rad]] * 2
              + [[-math.pi, math.pi]])
    name = f"upright<={theta_rad:g}" + ("" if height_m is None else f",z={height_m:g}")
    return Tsr(None, held_objects.CUP_IN_HAND.inverse(), bounds, name=name)


def build_problem(args) -> Problem:
    text = scenes.scene_directives_text(wall_scene.WALL_SCENE_URL)
    if args.collision_model == "spheres":
        text = sawyer.with_sphere_model(text)
    diagram = scenes.build_robot_diagram(scene_text=text)
    checker = scenes.make_collision_checker(
        diagram, model_instance_names=wall_scene.WALL_SCENE_ROBOT_INSTANCES,
        edge_step_size=args.edge_step)
    kinematics = sawyer.SawyerKinematics(checker.plant())
    start = np.array(wall_scene.WALL_START_Q)
    goal = np.array(wall_scene.WALL_GOAL_Q)
    options = ProjectionOptions(tolerance_scale=1.0, max_iterations=args.projection_iterations)
    band = math.radians(args.band_deg)
    variants = {}
    for name in args.variants:
        height = float(wall_scene.WALL_START_CUP_POSITION[2]) if VARIANTS[name] else None
        codim = 3 if VARIANTS[name] else 2
        row_tol = args.tolerance / math.sqrt(codim)

        def counted(theta, tol, height=height):
            return CountingConstraint(TsrConstraint(kinematics, upright_tsr(theta, height),
                                                    tolerance=(tol, tol)))

        equality, band_constraint = counted(0.0, row_tol), counted(band, row_tol)
        prims, band_prims = (primitives.make_primitives(
            checker, kinematics, c, step_size=args.step_size, edge_step_size=args.edge_step,
            projection_options=options) for c in (equality, band_constraint))
        for end, q in (("start", start), ("goal", goal)):
            if not prims.is_valid_fn(q):
                raise RuntimeError(f"the wall problem's {end} is invalid (collision / limits)")
            norm = float(np.linalg.norm(equality.inner.value(q)))
            if norm > args.tolerance:
                raise RuntimeError(f"the wall problem's {end} is off the {name} constraint by "
                                   f"{norm:.2e} > tolerance")
        variants[name] = Variant(name, equality, band_constraint,
                                 counted(0.0, args.tolerance), counted(band, args.tolerance),
                                 prims, band_prims)
    return Problem(checker, kinematics, variants, start, goal, args)


def edge_violation(path: np.ndarray, constraint, step: float) -> float:
    """Worst ||F|| along the straight edges of path (M, nq), sampled every `step` (rad)."""
    worst = 0.0
    for a, b in zip(path[:-1], path[1:], strict=True):
        n = max(1, math.ceil(float(np.linalg.norm(b - a)) / step))
        for t in np.linspace(0.0, 1.0, n + 1):
            worst = max(worst, float(np.linalg.norm(constraint.value(a + t * (b - a)))))
    return worst


def make_planner(name: str, args, ompl_default_range: float):
    """The segment planner ``name`` (no "-band" suffix) with the benchmark's settings."""
    if name == OURS:  # the Sawyer's planner defaults, bounded by the time limit only
        return make_segment_planner(name, dataclasses.replace(
            sawyer.planner_defaults(args.time_limit), step_size=args.step_size,
            max_iterations=10**9))
    planner = make_segment_planner(name, CbirrtOptions(
        step_size=args.step_size, max_time_s=args.time_limit, connection_tolerance=args.edge_step))
    planner.projection_iterations = args.projection_iterations
    planner.step_size = args.ompl_range if args.ompl_range > 0 else ompl_default_range
    if args.chart_radius > 0:
        planner.chart_radius = args.chart_radius
    return planner


def run_planner(problem: Problem, variant: str, name: str, seed: int
                ) -> tuple[RunRecord, np.ndarray]:
    """One run of planner ``name`` (a SEGMENT_PLANNERS name, optionally with "-band") on the
    constraint variant ``variant``, from cold callables (no remembered collision verdicts)."""
    args = problem.args
    v = problem.variants[variant]
    band = name.endswith(BAND)
    base = name[:-len(BAND)] if band else name
    prims = v.band_primitives if band else v.primitives
    if base == OURS:
        constraint = v.band_constraint if band else v.constraint
    else:
        constraint = v.ompl_band_constraint if band else v.ompl_constraint
    record = RunRecord(name, seed, variant, time_s=args.time_limit)
    constraint.reset()
    prims.is_valid_fn.forget()
    prims.counters.reset()
    num_checks = [0]

    def is_valid(q):
        num_checks[0] += 1
        return prims.is_valid_fn(q)

    callables = SegmentCallables(
        sample_fn=prims.sample_fn, distance_fn=prims.distance_fn, steer_fn=prims.steer_fn,
        project_fn=prims.project_fn, is_valid_fn=prims.is_valid_fn if base == OURS else is_valid,
        is_edge_valid_fn=prims.is_edge_valid_fn, constraint=constraint, lower=prims.lower,
        upper=prims.upper)
    planner = make_planner(base, args, 0.2 * float(np.linalg.norm(prims.upper - prims.lower)))
    result = planner.plan(problem.start, problem.goal, callables,
                          rng=np.random.default_rng(seed))
    record.num_values = constraint.num_values
    record.num_jacobians = constraint.num_jacobians
    record.num_validity_checks = (prims.counters.config_checks if base == OURS
                                  else num_checks[0])
    if base != OURS:
        record.note = f"range {planner.step_size:.3f}" if planner.space == "projected" else ""
    if not result.success:
        record.note = (record.note + "; " if record.note else "") + result.reason
        return record, np.empty((0, problem.start.size))
    path = result.path
    record.success = True
    record.time_s = result.planning_time_s
    if base == OURS and not args.no_post_processing:
        # what plan_segment does after planning: the robot's smoothing defaults
        record.planned_length = path_length(path, prims.distance_fn)
        t0 = time.perf_counter()
        post = post_process(path, callables, planner=planner,
                            smoothing=sawyer.smoothing_defaults(args.smoothing_budget),
                            rng=np.random.default_rng([seed, 1]))
        record.post_time_s = time.perf_counter() - t0
        path = post.path
        record.edges_kept = post.num_edges_kept
        if post.num_edges_kept:
            record.note += (f"{post.num_edges_kept} edge(s) kept off the manifold "
                            "(plan_segment would plan again)")
    record.path_length = path_length(path, prims.distance_fn)
    record.num_vertices = path.shape[0]
    # the violation of the constraint planned on (the band's past the band), in rad
    inner = constraint.inner
    record.max_vertex_violation = max(float(np.linalg.norm(inner.value(q))) for q in path)
    record.max_edge_violation = edge_violation(path, inner, args.edge_step)
    if not (np.array_equal(path[0], problem.start) and np.array_equal(path[-1], problem.goal)):
        record.note += "; endpoints moved"
    if not all(prims.is_edge_valid_fn(a, b) for a, b in zip(path[:-1], path[1:], strict=True)):
        record.note = "BUG: an edge is in collision"
    return record, path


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
            median_post=_median([r.post_time_s for r in ok]),
            median_total_all=_median([r.time_s + r.post_time_s if r.success else time_limit
                                      for r in rs]),
            planned_length=_median([r.planned_length for r in ok]),
            length=_median([r.path_length for r in ok]),
            vertices=_median([r.num_vertices for r in ok]),
            vertex_violation=max((r.max_vertex_violation for r in ok), default=math.nan),
            edge_violation=max((r.max_edge_violation for r in ok), default=math.nan),
            kept=sum(r.edges_kept > 0 for r in ok),
            values=_median([r.num_values for r in rs]),
            checks=_median([r.num_validity_checks for r in rs]))
    return rows


def print_summary(rows: dict, args, variant: str) -> dict | None:
    """Prints one variant's table and ratios; returns its goal figures (None without ours)."""
    print()
    print(f"variant {variant}:")
    print(f"{'planner':<20} {'success':>9} {'median s':>9} {'med ok s':>9} {'length':>7} "
          f"{'verts':>6} {'max |F| vert':>12} {'max |F| edge':>12} {'F evals':>8} "
          f"{'checks':>7}")
    for name, r in rows.items():
        print(f"{name:<20} {r['successes']:>4}/{r['n']:<4} {r['median_all']:>9.3f} "
              f"{r['median_ok']:>9.3f} {r['length']:>7.2f} {r['vertices']:>6.0f} "
              f"{r['vertex_violation']:>12.1e} {r['edge_violation']:>12.1e} "
              f"{r['values']:>8.0f} {r['checks']:>7.0f}")
    print("(median s: failures count as the time limit; med ok s: successful runs only; "
          "|F| = the residual norm (cup tilt in rad, height in m), for cbirrt-band past its "
          "band; F evals, checks: medians per run)")
    for name in (OURS, OURS_BAND):
        if name in rows and not args.no_post_processing:
            r = rows[name]
            share = r["median_post"] / r["median_ok"]
            print(f"{name}: planning only {r['median_ok']:.4f} s, post-processing "
                  f"{r['median_post']:.4f} s (post / planning {share:.2f}),"
                  f" total {r['median_ok'] + r['median_post']:.4f} s (medians of successful runs); "
                  f"length {r['planned_length']:.2f} -> {r['length']:.2f} rad "
                  f"(budget S = {args.smoothing_budget}); {r['kept']} of "
                  f"{r['successes']} paths kept an edge off the manifold")
    if OURS not in rows:
        return None
    ours = rows[OURS]
    others = {o: rows[o] for o in OMPL_PLANNERS if o in rows}
    for other, theirs in others.items():
        print(f"{other}: median {theirs['median_all']:.4f} s, success "
              f"{theirs['successes']}/{theirs['n']} (its path not post-processed)")
    for label, key in (("planning only", "median_all"), ("incl. post-processing",
                                                         "median_total_all")):
        for other, theirs in others.items():
            ratio = theirs["median_all"] / ours[key]
            print(f"ratio {other} / {OURS} ({label}): {ratio:.1f}x "
                  f"({theirs['median_all']:.4f} s / {ours[key]:.4f} s), success "
                  f"{ours['successes']}/{ours['n']} vs {theirs['successes']}/{theirs['n']}")
    goal = dict(variant=variant, plan=ours["median_all"], post=ours["median_post"],
                total=ours["median_total_all"], success=f"{ours['successes']}/{ours['n']}",
                others={o: f"{t['successes']}/{t['n']}" for o, t in others.items()},
                post_ok=ours["median_post"] <= ours["median_ok"],
                success_ok=all(ours["successes"] >= t["successes"] for t in others.values()))
    if others:
        best = min(others, key=lambda o: others[o]["median_all"])
        # at the time limit the best OMPL planner failed most runs: its true median (and so
        # the ratio) is at least that
        goal.update(best=best, best_s=others[best]["median_all"],
                    at_limit=others[best]["median_all"] >= args.time_limit,
                    ratio_plan=others[best]["median_all"] / ours["median_all"],
                    ratio_total=others[best]["median_all"] / ours["median_total_all"])
        bound = ">= " if goal["at_limit"] else ""
        print(f"goal: ours incl. post-processing >= 10x faster than the best OMPL planner "
              f"({best}): {bound}{goal['ratio_total']:.1f}x, "
              f"{'met' if goal['ratio_total'] >= 10 else 'NOT met'}; post-processing <= "
              f"planning: {'met' if goal['post_ok'] else 'NOT met'}; success >= every OMPL "
              f"planner's: {'met' if goal['success_ok'] else 'NOT met'}")
    return goal


def print_goals(goals: list[dict], args) -> None:
    """One line per variant: issue 17's segment-planner goal, measured side by side."""
    goals = [g for g in goals if g and "best" in g]
    if not goals or args.no_post_processing:
        return
    print()
    print("issue 17 goal (medians; ours: failures count as the time limit; best OMPL: the "
          "fastest OMPL planner of the run):")
    print(f"{'variant':<14} {'ours plan s':>11} {'post s':>8} {'total s':>8} "
          f"{'best OMPL':<20} {'its s':>7} {'ratio plan':>10} {'ratio total':>11} "
          f"{'post<=plan':>10}  success ours / OMPL")
    for g in goals:
        success = ", ".join(f"{o} {v}" for o, v in g["others"].items())
        bound = ">=" if g["at_limit"] else ""
        print(f"{g['variant']:<14} {g['plan']:>11.4f} {g['post']:>8.4f} {g['total']:>8.4f} "
              f"{g['best']:<20} {g['best_s']:>7.3f} {bound:>3}{g['ratio_plan']:>6.1f}x "
              f"{bound:>3}{g['ratio_total']:>7.1f}x {'yes' if g['post_ok'] else 'no':>10}  "
              f"{g['success']} / {success}")
    if any(g["at_limit"] for g in goals):
        print("(>=: the best OMPL planner's median is the time limit, it failed most runs; "
              "the ratio is at least that)")
    met = all(g["ratio_total"] >= 10 and g["post_ok"] and g["success_ok"] for g in goals)
    print(f"goal (>= 10x incl. post-processing, post <= planning, success >= OMPL's, every "
          f"variant): {'met' if met else 'NOT met'}")


def run_baseline(args) -> int:
    """Runs ``args.baseline``'s own benchmark (its script, its package) and prints its output."""
    here = Path(__file__).resolve().parent
    sys.path.insert(0, str(here))
    from bench_speed import export_revision  # the same export as the speed goals

    tmp = Path(tempfile.mkdtemp(prefix="bench_segment_"))
    try:
        root = export_revision(args.baseline, tmp)
        command = [sys.executable, str(root / "scripts" / "bench_segment_planner.py"),
                   "--seeds", str(args.seeds), "--first-seed", str(args.first_seed),
                   "--time-limit", str(args.time_limit), "--planners", args.planners]
        env = dict(os.environ, PYTHONPATH=str(root), IPD_DRAKE_MODELS_DIR=str(root / "models"))
        print(f"== today: revision {args.baseline}, its own script and package (exported with "
              f"git archive), its own defaults, the same seeds, planners and limit", flush=True)
        done = subprocess.run(command, env=env, cwd=str(root), capture_output=True, text=True)
        print(done.stdout.rstrip())
        if done.returncode != 0:
            print(f"error: --baseline {args.baseline}: its benchmark failed:\n"
                  f"{done.stderr[-2000:]}", file=sys.stderr)
            return 2
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(f"\n== new: {here.parent}", flush=True)
    return 0


def parse_args(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=20, help="runs per planner (seeds 0..N-1, "
                        "offset by --first-seed)")
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--time-limit", type=float, default=10.0, help="per run (s)")
    parser.add_argument("--planners", default=",".join(DEFAULT_PLANNERS),
                        help=f"comma-separated subset of {','.join(ALL_PLANNERS)}")
    parser.add_argument("--variants", default=",".join(VARIANTS),
                        help=f"comma-separated constraint variants, of {','.join(VARIANTS)}")
    parser.add_argument("--collision-model", default="spheres", choices=COLLISION_MODELS,
                        help="the arm's collision model in the planners' checker: spheres (the "
                        "Sawyer domains' planning model) or capsules (the true geometry)")
    default_step = sawyer.planner_defaults().step_size
    parser.add_argument("--step-size", type=float, default=default_step,
                        help=f"our CBiRRT2 extension step (rad; {default_step:g}, the Sawyer's "
                        "planner default)")
    parser.add_argument("--edge-step", type=float, default=0.05,
                        help="collision-check resolution = OMPL's delta (rad)")
    parser.add_argument("--tolerance", type=float, default=1e-3,
                        help="bound on ||F||_2 (the cup's roll and pitch, rad, and height, m), "
                        "both planners")
    parser.add_argument("--band-deg", type=float, default=15.0,
                        help="tilt band of the extra cbirrt-band run (deg)")
    parser.add_argument("--projection-iterations", type=int, default=50,
                        help="max projection iterations, both planners")
    parser.add_argument("--ompl-range", type=float, default=0.0,
                        help="RRTConnect range for ompl-projected (rad); 0 = OMPL's default "
                        "(0.2 x the joint box's extent)")
    parser.add_argument("--chart-radius", type=float, default=0.0,
                        help="chart radius rho of the atlas spaces (rad); 0 = OMPL's default")
    parser.add_argument("--smoothing-budget", type=int, default=sawyer.SMOOTHING_BUDGET,
                        metavar="S", help="our post-processing budget: shortcut attempts "
                        f"({sawyer.SMOOTHING_BUDGET}, the Sawyer's default)")
    parser.add_argument("--no-post-processing", action="store_true",
                        help="time our planner alone (as OMPL's: no simplification)")
    parser.add_argument("--test", action="store_true",
                        help="smoke mode: 2 seeds, 3 s limit, plus a determinism check")
    parser.add_argument("--verbose", action="store_true", help="print every run")
    parser.add_argument("--baseline", metavar="REV",
                        help="first run this git revision's own copy of this script and package "
                        "(exported with git archive) on the same seeds, planners and limit: "
                        "'today' beside this checkout; a revision without --variants plans "
                        "its one variant (upright)")
    args = parser.parse_args(argv)
    args.variants = [v.strip() for v in args.variants.split(",") if v.strip()]
    unknown = sorted(set(args.variants) - set(VARIANTS))
    if unknown or not args.variants:
        parser.exit(2, f"error: --variants: unknown {unknown or 'none given'}; choose from "
                    f"{', '.join(VARIANTS)}\n")
    if args.test:
        args.seeds = min(args.seeds, 2)
        args.time_limit = min(args.time_limit, 3.0)
    return args


def main(argv=None) -> int:
    args = parse_args(argv)
    planners = [p.strip() for p in args.planners.split(",") if p.strip()]
    unknown = set(planners) - set(ALL_PLANNERS)
    if unknown:
        print(f"error: --planners: unknown {sorted(unknown)}; choose from "
              f"{', '.join(ALL_PLANNERS)}", file=sys.stderr)
        return 2
    if args.baseline:
        status = run_baseline(args)
        if status:
            return status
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
    codims = ", ".join(f"{name} codim {v.constraint.codim}"
                       for name, v in problem.variants.items())
    print(f"wall problem built in {time.perf_counter() - t_build:.2f} s ({args.collision_model}); "
          f"equality constraints: {codims}, tolerance ||F|| <= {args.tolerance:g}; "
          f"{args.seeds} seeds x {planners}, limit {args.time_limit:g} s per run, interleaved "
          f"per seed")
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    status = 0
    goals = []
    for variant in problem.variants:
        records, paths = [], {}
        for seed in seeds:
            for name in planners:
                record, paths[name, seed] = run_planner(problem, variant, name, seed)
                records.append(record)
                if args.verbose or args.test:
                    print(f"  {variant:<14} {record.planner:<20} seed {seed:>3}: "
                          f"{'ok  ' if record.success else 'FAIL'} {record.time_s:7.3f} s "
                          f"+ post {record.post_time_s:6.3f} s, {record.num_vertices:4d} "
                          f"vertices, |F| vert {record.max_vertex_violation:.1e} edge "
                          f"{record.max_edge_violation:.1e}, {record.num_values} F evals, "
                          f"{record.num_validity_checks} checks {record.note}")
        rows = summarize(records, planners, args.time_limit)
        goals.append(print_summary(rows, args, variant))
        if any(r.note.startswith("BUG") for r in records):
            print(f"ERROR: a returned path has a colliding edge ({variant})", file=sys.stderr)
            status = 1
        if args.test:
            # Determinism: the same seed twice gives the same path (bit for bit).
            for name in [p for p in planners if p in (OURS, "ompl-projected", "ompl-atlas")]:
                again = run_planner(problem, variant, name, args.first_seed)[1]
                first = paths[name, args.first_seed]
                same = first.size > 0 and np.array_equal(first, again)
                verdict = ("no path either time (the time limit)" if not (first.size
                                                                         or again.size)
                           else "same path" if same else "DIFFERENT")
                print(f"determinism {variant} {name} seed {args.first_seed}: {verdict} "
                      f"({len(first)} vs {len(again)} vertices)")
                if not same and first.size and again.size:
                    status = 1
    print_goals(goals, args)
    load = os.getloadavg()
    print(f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} at end")
    sys.stdout.flush()
    return status


if __name__ == "__main__":
    sys.exit(main())
