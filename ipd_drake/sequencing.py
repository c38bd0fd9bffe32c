"""IPD-Relaxation sequencing (the paper's Algorithm 1) over any domain.

For a keyframe model with constraint-set sequence S_0 ... S_n, an intersection point is produced
for every transition keyframe (S_i, S_i+1) by the chosen method (KF, CO or OO), then one
constrained segment is planned per set S_i between consecutive points (start and goal at the
ends), and the segments are concatenated. A failure records which intersection or segment
failed and why.

The domain enters only through the :class:`SmppProblem` protocol, so the same code sequences the
planar agent and (later) the Sawyer.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from collections.abc import Sequence
from typing import Protocol

import numpy as np

from ipd_drake.constraints import ManifoldConstraint
from ipd_drake.intersection import IntersectionMethod, IntersectionPoint, OmegaOptions
from ipd_drake.keyframes import KeyframeModel
from ipd_drake.planning.cbirrt import CbirrtOptions, PlanResult, cbirrt
from ipd_drake.planning.smoothing import densify_on_manifold, shortcut_smooth

_logger = logging.getLogger(__name__)


class SmppProblem(Protocol):
    """What sequencing needs from a domain (see ipd_drake.domains.planar_problem).

    Optionally a domain also has ``planning_constraint_for_set(ids)``: the constraint segments
    are planned on (e.g. inequality bands narrowed by a margin, as the pouring problem does);
    without it segments are planned on ``constraint_for_set(ids)``.
    """

    nq: int
    start: np.ndarray
    goal: np.ndarray

    def constraint_for_set(self, ids: Sequence[int]) -> ManifoldConstraint: ...

    def sample_uniform(self, rng: np.random.Generator) -> np.ndarray: ...

    def distance(self, q: np.ndarray, Q: np.ndarray) -> np.ndarray: ...

    def steer(self, q_from: np.ndarray, q_to: np.ndarray, step: float) -> np.ndarray: ...

    def project(self, q: np.ndarray, constraint: ManifoldConstraint) -> np.ndarray | None: ...

    def is_valid(self, q: np.ndarray) -> bool: ...

    def is_edge_valid(self, q1: np.ndarray, q2: np.ndarray) -> bool: ...

    def intersection_point(self, ids: Sequence[int], candidate: np.ndarray, *,
                           method: IntersectionMethod,
                           options: OmegaOptions) -> IntersectionPoint: ...


@dataclasses.dataclass
class SequencingOptions:
    """Options of :func:`plan_ipd_relaxation`."""

    # Intersection-point method: "OO" (Omega Optimization), "CO" or "KF".
    method: str = "OO"
    # Sampling inside segments: "biased" (keyframe segment distributions) or "uniform".
    sampling: str = "biased"
    # With biased sampling, the share of samples drawn uniformly instead (dimensionless).
    uniform_fraction: float = 0.1
    # Candidates tried per transition before the intersection counts as failed.
    max_candidates: int = 20
    # The segment planner's options (step, limits, tolerances); max_time_s is per segment.
    planner: CbirrtOptions = dataclasses.field(default_factory=CbirrtOptions)
    # Omega Optimization options (CO uses them with keyframe_weight 0).
    omega: OmegaOptions = dataclasses.field(default_factory=OmegaOptions)
    # Shortcut-smoothing budget per segment: iterations and seconds (0 disables smoothing).
    smoothing_iterations: int = 40
    smoothing_time_s: float = 0.05
    # After smoothing, insert projected points so waypoints are at most this far apart
    # (configuration-metric units); None keeps the planner's waypoints only.
    densify_step: float | None = None


@dataclasses.dataclass
class SegmentPlan:
    """One planned segment on one constraint set."""

    # Position of the set in the model's sequence.
    index: int
    # The constraint ids active on the segment.
    constraint_set: tuple[int, ...]
    # (M, nq) waypoints from the segment's start point to its end point.
    path: np.ndarray
    # The planner's result (before smoothing).
    result: PlanResult


@dataclasses.dataclass
class SequencePlan:
    """The outcome of IPD-Relaxation on one problem."""

    # True when every intersection point and every segment was found.
    success: bool
    # (M, nq) concatenated trajectory (empty on failure).
    path: np.ndarray
    # (M,) index of the segment (constraint set) each waypoint belongs to.
    segment_of_waypoint: np.ndarray
    # The constraint-set sequence that was planned.
    constraint_sequence: list[tuple[int, ...]]
    # The intersection points (start and goal excluded), one per transition.
    intersection_points: list[IntersectionPoint]
    # The segments planned (all of them on success).
    segments: list[SegmentPlan]
    # All planning work, optimisation and smoothing included (s).
    planning_time_s: float
    # "" on success; otherwise which intersection / segment failed and why.
    failure_reason: str = ""


def _segment_sampler(problem: SmppProblem, model: KeyframeModel, index: int, sampling: str,
                     uniform_fraction: float):
    if sampling == "uniform":
        return problem.sample_uniform
    if sampling != "biased":
        raise ValueError(f"unknown sampling '{sampling}'; choose 'biased' or 'uniform'")
    distribution = model.segments[index]

    def sample(rng: np.random.Generator) -> np.ndarray:
        if rng.random() < uniform_fraction:
            return problem.sample_uniform(rng)
        return distribution.sample(rng)

    return sample


def plan_segment(problem: SmppProblem, q_start: np.ndarray, q_goal: np.ndarray,
                 constraint: ManifoldConstraint, *, sample_fn, options: SequencingOptions,
                 rng: np.random.Generator) -> tuple[PlanResult, np.ndarray]:
    """Plans one constrained segment with CBiRRT2, then shortcut-smooths it."""

    def project_fn(q):
        return problem.project(q, constraint)

    result = cbirrt(q_start, q_goal, sample_fn=sample_fn, distance_fn=problem.distance,
                    steer_fn=problem.steer, project_fn=project_fn, is_valid_fn=problem.is_valid,
                    is_edge_valid_fn=problem.is_edge_valid, options=options.planner, rng=rng)
    path = result.path
    if result.success and options.smoothing_iterations > 0 and len(path) > 2:
        smoothed = shortcut_smooth(
            path, distance_fn=problem.distance, steer_fn=problem.steer, project_fn=project_fn,
            is_valid_fn=problem.is_valid, is_edge_valid_fn=problem.is_edge_valid,
            step_size=options.planner.step_size,
            connection_tolerance=options.planner.connection_tolerance,
            max_iterations=options.smoothing_iterations, max_time_s=options.smoothing_time_s,
            rng=rng)
        path = smoothed.path
    if result.success and options.densify_step is not None:
        path = densify_on_manifold(path, distance_fn=problem.distance, steer_fn=problem.steer,
                                   project_fn=project_fn, is_edge_valid_fn=problem.is_edge_valid,
                                   is_valid_fn=problem.is_valid,
                                   max_step=options.densify_step).path
    return result, path


def plan_ipd_relaxation(problem: SmppProblem, model: KeyframeModel, *,
                        options: SequencingOptions | None = None,
                        rng: np.random.Generator) -> SequencePlan:
    """Runs IPD-Relaxation: intersection points for every transition, then every segment.

    Args:
        problem: the domain (constraints, sampling, planner primitives, intersection points).
        model: the keyframe model fitted to the demonstrations.
        options: method, sampling, planner and optimisation options.
        rng: the only source of randomness.

    Returns:
        A SequencePlan; on failure success=False and failure_reason names the failing part.
    """
    options = options or SequencingOptions()
    method = IntersectionMethod.parse(options.method)
    omega = options.omega
    if method is IntersectionMethod.CO:
        omega = dataclasses.replace(omega, keyframe_weight=0.0)
    sequence = [tuple(s) for s in model.constraint_sequence]
    t0 = time.perf_counter()
    points: list[IntersectionPoint] = []

    def failed(reason: str, segments=()) -> SequencePlan:
        _logger.debug(f"IPD-Relaxation failed: {reason}")
        return SequencePlan(False, np.zeros((0, problem.nq)), np.zeros(0, dtype=int), sequence,
                            points, list(segments), time.perf_counter() - t0, reason)

    for transition in model.transitions:
        ids = tuple(transition.constraint_ids)
        last = None
        for _ in range(options.max_candidates):
            if method is IntersectionMethod.CO:
                candidate = problem.sample_uniform(rng)
            else:
                candidate = np.asarray(transition.sample(rng), dtype=float)
            ip = problem.intersection_point(ids, candidate, method=method, options=omega)
            last = ip
            if ip.success and problem.is_valid(ip.q):
                break
        else:
            why = last.reason if last is not None and last.reason else "point not valid"
            return failed(f"intersection {transition.index} {ids}: no valid point after "
                          f"{options.max_candidates} candidates ({why})")
        points.append(ip)

    waypoints = [np.asarray(problem.start, dtype=float)] + [p.q for p in points] + [
        np.asarray(problem.goal, dtype=float)]
    segments: list[SegmentPlan] = []
    # A domain may plan segments on a slightly narrowed constraint (margins inside inequality
    # bands); metrics and intersection points use constraint_for_set.
    planning_constraint = getattr(problem, "planning_constraint_for_set",
                                  problem.constraint_for_set)
    for index, constraint_set in enumerate(sequence):
        constraint = planning_constraint(constraint_set)
        sample_fn = _segment_sampler(problem, model, index, options.sampling,
                                     options.uniform_fraction)
        result, path = plan_segment(problem, waypoints[index], waypoints[index + 1], constraint,
                                    sample_fn=sample_fn, options=options, rng=rng)
        if not result.success:
            return failed(f"segment {index} {constraint_set}: {result.reason}", segments)
        segments.append(SegmentPlan(index, constraint_set, path, result))

    parts, labels = [], []
    for k, seg in enumerate(segments):
        piece = seg.path if k == 0 else seg.path[1:]
        parts.append(piece)
        labels.append(np.full(len(piece), seg.index, dtype=int))
    return SequencePlan(True, np.vstack(parts), np.concatenate(labels), sequence, points,
                        segments, time.perf_counter() - t0)
