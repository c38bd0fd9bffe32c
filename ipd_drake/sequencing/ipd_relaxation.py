"""IPD-Relaxation sequencing (the paper's Algorithm 1) over any domain.

For a keyframe model with constraint-set sequence S_0 ... S_n, an intersection point is produced
for every transition keyframe (S_i, S_i+1) by the chosen method (KF, CO or OO), then one
constrained segment is planned per set S_i between consecutive points (start and goal at the
ends; :func:`~ipd_drake.planning.segment.plan_segment`: plan, smooth, densify), and the segments
are concatenated. A failure records which intersection or segment failed and why.

The domain enters only through the :class:`~ipd_drake.sequencing.problem.SmppProblem` protocol,
so the same code sequences the planar agent, the Sawyer and two Sawyers with a mobile base.
"""

from __future__ import annotations

import dataclasses
import logging
import time

import numpy as np

from ipd_drake.lfd.keyframes import KeyframeModel
from ipd_drake.omega.points import IntersectionMethod, IntersectionPoint, OmegaOptions
from ipd_drake.planning.cbirrt import CbirrtOptions, PlanResult
from ipd_drake.planning.segment import (
    SEGMENT_PLANNERS,
    SegmentPlanner,
    SmoothingOptions,
    make_segment_planner,
    plan_segment,
)
from ipd_drake.sequencing.problem import Segment, SmppProblem

_logger = logging.getLogger(__name__)

#: Sampling conditions inside segments.
SAMPLINGS = ("biased", "uniform")


@dataclasses.dataclass
class SequencingOptions:
    """Options of :func:`plan_ipd_relaxation`.

    The planner's step has no default: it belongs to the robot or the domain (e.g.
    :func:`ipd_drake.robots.sawyer.planner_defaults`).
    """

    # The segment planner's options (step, limits, tolerances); max_time_s is per segment.
    planner: CbirrtOptions
    # Intersection-point method: "OO" (Omega Optimization), "CO" or "KF".
    method: str = "OO"
    # Sampling inside segments: "biased" (keyframe segment distributions) or "uniform".
    sampling: str = "biased"
    # With biased sampling, the share of samples drawn uniformly instead (dimensionless).
    uniform_fraction: float = 0.1
    # Candidates tried per transition before the intersection counts as failed.
    max_candidates: int = 20
    # Omega Optimization options (CO uses them with keyframe_weight 0).
    omega: OmegaOptions = dataclasses.field(default_factory=OmegaOptions)
    # Shortcut smoothing and densification of every segment.
    smoothing: SmoothingOptions = dataclasses.field(default_factory=SmoothingOptions)
    # The segment planner: "cbirrt" (ours) or one of OMPL's ("ompl-projected", "ompl-atlas",
    # "ompl-tangent-bundle"; needs the optional ompl package).
    segment_planner: str = "cbirrt"

    def validate(self) -> None:
        """Raises ValueError naming the first invalid field."""
        IntersectionMethod.parse(self.method)
        if self.sampling not in SAMPLINGS:
            raise ValueError(f"unknown sampling '{self.sampling}'; choose 'biased' or 'uniform'")
        if not 0.0 <= self.uniform_fraction <= 1.0:
            raise ValueError(f"uniform_fraction must be in [0, 1], got {self.uniform_fraction}")
        if isinstance(self.max_candidates, bool) or int(self.max_candidates) != \
                self.max_candidates or self.max_candidates < 1:
            raise ValueError(f"max_candidates must be an integer >= 1, got "
                             f"{self.max_candidates!r}")
        if self.segment_planner not in SEGMENT_PLANNERS:
            raise ValueError(f"unknown segment planner {self.segment_planner!r}; choose one of "
                             f"{', '.join(SEGMENT_PLANNERS)}")
        self.planner.validate()
        self.smoothing.validate()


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


def _segment_sampler(segment: Segment, model: KeyframeModel, sampling: str,
                     uniform_fraction: float, q_from: np.ndarray):
    uniform = segment.callables.sample_fn
    if sampling == "uniform":
        sample = uniform
    elif sampling == "biased":
        distribution = model.segments[segment.index]

        def sample(rng: np.random.Generator) -> np.ndarray:
            if rng.random() < uniform_fraction:
                return uniform(rng)
            return distribution.sample(rng)
    else:
        raise ValueError(f"unknown sampling '{sampling}'; choose 'biased' or 'uniform'")
    if segment.moving is None:
        return sample
    fixed = ~np.asarray(segment.moving, dtype=bool)
    held = np.asarray(q_from, dtype=float)[fixed]

    def sample_moving(rng: np.random.Generator) -> np.ndarray:
        q = np.array(sample(rng), dtype=float)
        q[fixed] = held
        return q

    return sample_moving


def _hold_fixed(q: np.ndarray, segment: Segment, q_from: np.ndarray) -> np.ndarray:
    """q with the coordinates that do not move in ``segment`` taken from q_from."""
    if segment.moving is None:
        return q
    q = np.array(q, dtype=float)
    fixed = ~np.asarray(segment.moving, dtype=bool)
    q[fixed] = np.asarray(q_from, dtype=float)[fixed]
    return q


def plan_ipd_relaxation(problem: SmppProblem, model: KeyframeModel, goal: np.ndarray, *,
                        options: SequencingOptions,
                        planner: SegmentPlanner | None = None,
                        rng: np.random.Generator) -> SequencePlan:
    """Runs IPD-Relaxation: intersection points for every transition, then every segment.

    Args:
        problem: the domain (segments, intersection points, uniform sampling).
        model: the keyframe model fitted to the demonstrations.
        goal: (nq,) the final configuration (coordinates that do not move in the last
            segment are taken from the last intersection point).
        options: method, sampling, planner and optimisation options.
        planner: the segment planner; ``options.segment_planner`` built from
            ``options.planner`` when None.
        rng: the only source of randomness.

    Returns:
        A SequencePlan; on failure success=False and failure_reason names the failing part.
    """
    method = IntersectionMethod.parse(options.method)
    planner = planner or make_segment_planner(options.segment_planner, options.planner)
    omega = options.omega
    if method is IntersectionMethod.CO:
        omega = dataclasses.replace(omega, keyframe_weight=0.0)
    sequence = [tuple(s) for s in model.constraint_sequence]
    t0 = time.perf_counter()
    points: list[IntersectionPoint] = []
    segments = [problem.segment(sequence, i) for i in range(len(sequence))]

    def failed(reason: str, planned=()) -> SequencePlan:
        _logger.debug(f"IPD-Relaxation failed: {reason}")
        return SequencePlan(False, np.zeros((0, problem.nq)), np.zeros(0, dtype=int), sequence,
                            points, list(planned), time.perf_counter() - t0, reason)

    previous = np.asarray(problem.start, dtype=float)
    for transition in model.transitions:
        i = transition.index
        ids = tuple(transition.constraint_ids)
        before, after = segments[i], segments[i + 1]
        last = None
        for _ in range(options.max_candidates):
            if method is IntersectionMethod.CO:
                candidate = problem.sample_uniform(rng)
            else:
                candidate = np.asarray(transition.sample(rng), dtype=float)
            candidate = _hold_fixed(candidate, before, previous)
            ip = problem.transition_point(sequence, i, candidate, previous=previous,
                                          method=method, options=omega)
            last = ip
            if (ip.success and before.callables.is_valid_fn(ip.q)
                    and after.callables.is_valid_fn(ip.q)):
                break
        else:
            why = last.reason if last is not None and last.reason else "point not valid"
            return failed(f"intersection {transition.index} {ids}: no valid point after "
                          f"{options.max_candidates} candidates ({why})")
        points.append(ip)
        previous = ip.q

    goal = _hold_fixed(np.asarray(goal, dtype=float), segments[-1], previous)
    waypoints = [np.asarray(problem.start, dtype=float)] + [p.q for p in points] + [goal]
    planned: list[SegmentPlan] = []
    for segment in segments:
        index = segment.index
        q_from = waypoints[index]
        callables = dataclasses.replace(
            segment.callables, sample_fn=_segment_sampler(segment, model, options.sampling,
                                                          options.uniform_fraction, q_from))
        outcome = plan_segment(q_from, waypoints[index + 1], callables, planner=planner,
                               smoothing=options.smoothing, rng=rng)
        if not outcome.success:
            return failed(f"segment {index} {segment.constraint_set}: {outcome.result.reason}",
                          planned)
        planned.append(SegmentPlan(index, segment.constraint_set, outcome.path, outcome.result))

    parts, labels = [], []
    for k, seg in enumerate(planned):
        piece = seg.path if k == 0 else seg.path[1:]
        parts.append(piece)
        labels.append(np.full(len(piece), seg.index, dtype=int))
    return SequencePlan(True, np.vstack(parts), np.concatenate(labels), sequence, points,
                        planned, time.perf_counter() - t0)
