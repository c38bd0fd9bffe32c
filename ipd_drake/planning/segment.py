"""One constrained segment: plan it, shortcut-smooth it, densify it (numpy only).

A **segment planner** (the :class:`SegmentPlanner` protocol) connects a start to a goal on one
constraint manifold given the planner's callables (:class:`SegmentCallables`); our CBiRRT2
(:class:`CbirrtPlanner`) is one, OMPL's constrained planners
(:mod:`ipd_drake.planning.ompl_planners`, optional) are others. :func:`plan_segment` is the
whole per-segment pipeline IPD-Relaxation runs: plan, then constraint-preserving shortcut
smoothing and elastic shortening
(:func:`~ipd_drake.planning.smoothing.shortcut_smooth`), then projected densification
(:func:`~ipd_drake.planning.smoothing.densify_on_manifold`), so a user planning one segment from
this layer gets the same path the sequencer would.
"""

import dataclasses
from typing import Protocol, runtime_checkable

import numpy as np

from ipd_drake.planning.cbirrt import (
    CbirrtOptions,
    DistanceFn,
    EdgeValidFn,
    PlanResult,
    ProjectFn,
    SampleFn,
    SteerFn,
    ValidFn,
    cbirrt,
)
from ipd_drake.planning.smoothing import (
    DensifyResult,
    densify_on_manifold,
    path_length,
    shortcut_smooth,
)


@dataclasses.dataclass
class SegmentCallables:
    """The planner's callables for one segment (signatures as for :func:`~.cbirrt.cbirrt`)."""

    # sample_fn(rng) -> (nq,): a target configuration, drawn from rng only.
    sample_fn: SampleFn
    # distance_fn(q, Q) -> (M,): the metric, vectorised over the rows of Q.
    distance_fn: DistanceFn
    # steer_fn(q_from, q_to, step) -> (nq,): at most step toward q_to.
    steer_fn: SteerFn
    # project_fn(q) -> (nq,) | None: onto the segment's manifold.
    project_fn: ProjectFn
    # is_valid_fn(q) -> bool: bounds, limits, collision.
    is_valid_fn: ValidFn
    # is_edge_valid_fn(q1, q2) -> bool: collision along the straight edge.
    is_edge_valid_fn: EdgeValidFn
    # The segment's manifold (anything with codim, tolerance, value(q), jacobian(q)) and the
    # (nq,) configuration bounds, for planners that need them (OMPL's); None when unknown.
    constraint: object | None = None
    lower: np.ndarray | None = None
    upper: np.ndarray | None = None
    # within_fn(q) -> bool: q satisfies the segment's own constraint, the one its executed
    # motion is checked against (planning may project onto a narrowed one); densification
    # keeps such a point of a checked edge where its projection is in collision. None: never.
    within_fn: ValidFn | None = None
    # search_edge_valid_fn(q1, q2) -> bool: a coarser edge check for the planner's search
    # (CBiRRT2's steps and connections), when is_edge_valid_fn is fine enough for execution
    # but costly; the post-processing (shortcuts, densification) uses is_edge_valid_fn, and
    # densification then checks every edge of the final path with it, so what leaves
    # plan_segment is checked at the fine resolution. None: is_edge_valid_fn everywhere.
    search_edge_valid_fn: EdgeValidFn | None = None

    def without_sampler(self) -> dict:
        """The five callables smoothing and densification take, as keyword arguments."""
        return dict(distance_fn=self.distance_fn, steer_fn=self.steer_fn,
                    project_fn=self.project_fn, is_valid_fn=self.is_valid_fn,
                    is_edge_valid_fn=self.is_edge_valid_fn)


@runtime_checkable
class SegmentPlanner(Protocol):
    """Plans one constrained segment from callables; failure is ``success=False``.

    Attributes:
        name: a short identifier ("cbirrt", "ompl-projected", ...).
        step_size: the extension step in the metric's units (used by smoothing too).
        connection_tolerance: the reach radius in the metric's units (used by smoothing too).
    """

    name: str
    step_size: float
    connection_tolerance: float

    def plan(self, start: np.ndarray, goal: np.ndarray, callables: SegmentCallables, *,
             rng: np.random.Generator) -> PlanResult:
        """A path from start to goal (bitwise at the ends on success), or a failure."""
        ...


@dataclasses.dataclass
class CbirrtPlanner:
    """Our CBiRRT2 (:func:`~ipd_drake.planning.cbirrt.cbirrt`) as a :class:`SegmentPlanner`."""

    options: CbirrtOptions
    name: str = "cbirrt"

    @property
    def step_size(self) -> float:
        return float(self.options.step_size)

    @property
    def connection_tolerance(self) -> float:
        return self.options.resolved_connection_tolerance()

    def plan(self, start: np.ndarray, goal: np.ndarray, callables: SegmentCallables, *,
             rng: np.random.Generator) -> PlanResult:
        return cbirrt(start, goal, sample_fn=callables.sample_fn,
                      distance_fn=callables.distance_fn, steer_fn=callables.steer_fn,
                      project_fn=callables.project_fn, is_valid_fn=callables.is_valid_fn,
                      is_edge_valid_fn=(callables.search_edge_valid_fn
                                        or callables.is_edge_valid_fn),
                      options=self.options, rng=rng)


#: Segment planners by name: ours, and OMPL's (optional) in three constrained state spaces.
SEGMENT_PLANNERS = ("cbirrt", "ompl-projected", "ompl-atlas", "ompl-tangent-bundle")


def make_segment_planner(name: str, options: CbirrtOptions) -> SegmentPlanner:
    """The segment planner ``name`` with the step, time limit and tolerance of ``options``.

    OMPL's planners take ``options.step_size`` as RRTConnect's range (the projected space; the
    atlas spaces use their chart radius), the connection tolerance as their geodesic step
    ``delta`` and ``options.max_time_s`` as their time limit. They need the callables'
    ``constraint``, ``lower`` and ``upper``; bands reach OMPL as described in
    :mod:`ipd_drake.planning.ompl_planners` (the residual for the projected space, slack
    variables for the atlas spaces), and the joint limits are enforced by the adapter's
    validity check.

    Raises:
        ValueError: unknown name, or an OMPL planner without the ``ompl`` package.
    """
    if name == "cbirrt":
        return CbirrtPlanner(options)
    if name not in SEGMENT_PLANNERS:
        raise ValueError(f"unknown segment planner {name!r}; choose one of "
                         f"{', '.join(SEGMENT_PLANNERS)}")
    from ipd_drake.planning.ompl_planners import SPACES, OmplPlanner, ompl_available

    if not ompl_available():
        raise ValueError(f"segment planner {name!r} needs OMPL: pip install 'ompl==2.0.1' "
                         "(the [bench] extra)")
    return OmplPlanner(space=SPACES[name], step_size=float(options.step_size),
                       connection_tolerance=options.resolved_connection_tolerance(),
                       max_time_s=float(options.max_time_s),
                       delta=options.resolved_connection_tolerance())


@dataclasses.dataclass
class SmoothingOptions:
    """What :func:`plan_segment` does to a planned path.

    The budget is counted, never timed: the same seed gives the same path on any machine and
    at any load. A robot's defaults live with the robot (e.g.
    :func:`ipd_drake.robots.sawyer.smoothing_defaults`).
    """

    # Shortcut attempts per segment, longest detours first (``--smoothing-budget``; 0 disables
    # shortcuts and shortening). Attempts stop earlier when no untried pair of waypoints could
    # shorten the path.
    iterations: int = 100
    # Passes of projected elastic shortening after the shortcuts (0: none); the first pass that
    # gains nothing is the last.
    shortening_passes: int = 10
    # Wall-clock safety net of the shortcuts per segment (s); never reached by the defaults (a
    # budget that is hit makes the result depend on the machine's load).
    time_s: float = 30.0
    # After smoothing, insert projected points so waypoints are at most this far apart
    # (metric units); None keeps the smoothed waypoints only. plan_segment without
    # ``smoothing=`` densifies to the planner's connection tolerance.
    densify_step: float | None = None
    # A densified path with an edge densification had to keep as it was (its chord leaves the
    # manifold and its projection onto it is not collision-free: the motion between those
    # waypoints is in collision or off the constraint) is replaced by the planner's own path
    # densified, then smoothed again from there (that result when it keeps no edge, else the
    # densified path as it is), and when the densified plan keeps an edge too, the segment
    # fails (IPD-Relaxation retries it). False keeps such edges (the path then fails the
    # timed trajectory's re-validation). An edge out of or into a root off the segment's
    # constraint (a KF intersection point, with ``within_fn``) does not count: it is the step
    # onto the manifold that the planner takes from such a root and that the re-validation
    # does not hold to the constraint, and no replan can bring the root onto the manifold.
    fail_on_kept_edges: bool = True
    # With fail_on_kept_edges, the segment is planned again (the next draws of the same rng)
    # up to this many times before it fails (count).
    kept_edge_replans: int = 3
    # A planned path longer than detour_ratio x the start-goal distance plus detour_slack
    # planner steps took a detour that shortcuts rarely undo (around an obstacle, the other
    # way): the segment is planned again (the next draws of the same rng; CBiRRT2 with at most
    # 4 x the first plan's iterations) up to this many times while the shortest plan so far is
    # that long, and the shortest plan is post-processed. Decided on the planner's paths
    # alone, so whatever the budget S (count; 0: one plan).
    detour_replans: int = 0
    # A detour's replan (CBiRRT2) gives up once one of its trees has not grown for this many
    # iterations (CbirrtOptions.one_tree_stall_iterations): a replan from a root no step
    # leaves (a KF point next to the obstacle) otherwise runs to its iteration limit, and a
    # failed replan is dropped anyway (iterations; 0: off).
    detour_replan_stall: int = 0
    # The detour threshold: a ratio of the start-goal distance, and a slack in planner steps.
    detour_ratio: float = 3.0
    detour_slack: float = 6.0
    # A plan that fails (its iterations or time used up) is started again with the next draws
    # of the same rng up to this many times before the segment fails: a randomized planner
    # that exhausts its budget on a feasible segment often connects with other draws (count;
    # 0: the planner's failure is the segment's).
    failure_replans: int = 0

    def validate(self) -> None:
        """Raises ValueError naming the first invalid field."""
        for name in ("iterations", "shortening_passes", "kept_edge_replans",
                     "detour_replans", "failure_replans", "detour_replan_stall"):
            value = getattr(self, name)
            if isinstance(value, bool) or int(value) != value or value < 0:
                raise ValueError(f"smoothing {name} must be an integer >= 0, got {value!r}")
        for name in ("detour_ratio", "detour_slack"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and 0 <= value < float("inf")):
                raise ValueError(f"smoothing {name} must be a number >= 0, got {value!r}")
        if not self.time_s >= 0:
            raise ValueError(f"smoothing time_s must be >= 0, got {self.time_s!r}")
        if self.densify_step is not None and not (0 < self.densify_step < float("inf")):
            raise ValueError(f"densify_step must be a positive number or None, got "
                             f"{self.densify_step!r}")


def default_smoothing(planner: SegmentPlanner) -> SmoothingOptions:
    """What :func:`plan_segment` does without ``smoothing=``: the default counted budget, then
    projected densification to the planner's connection tolerance (its resolution)."""
    return SmoothingOptions(densify_step=planner.connection_tolerance)


@dataclasses.dataclass
class SegmentResult:
    """Outcome of :func:`plan_segment`."""

    # The planner's result (before smoothing).
    result: PlanResult
    # (M, nq) the final path (smoothed, densified); (0, nq) on failure.
    path: np.ndarray

    @property
    def success(self) -> bool:
        return bool(self.result.success)


def plan_segment(start: np.ndarray, goal: np.ndarray, callables: SegmentCallables, *,
                 planner: SegmentPlanner, smoothing: SmoothingOptions | None = None,
                 rng: np.random.Generator) -> SegmentResult:
    """Plans one segment, then shortcut-smooths, shortens and densifies it.

    The post-processing draws from its own generator, seeded by one draw from ``rng`` after
    planning: whatever the smoothing budget, ``rng`` advances by the same amount, so the
    planner's paths (of this and every later segment) do not depend on the budget, except
    when an edge is kept off the manifold (``SmoothingOptions.fail_on_kept_edges``): whether
    the smoothed path keeps one, and so whether the segment is planned again, can depend on
    it.

    Args:
        start, goal: (nq,) the segment's ends (kept bitwise).
        callables: the planner's callables on the segment's manifold.
        planner: e.g. ``CbirrtPlanner(options)``.
        smoothing: what to do after planning; :func:`default_smoothing` when None.
        rng: the only source of randomness (planner, then the post-processing's seed).

    Returns:
        A SegmentResult; its ``path`` is the planner's on failure (empty).
    """
    smoothing = smoothing or default_smoothing(planner)
    plans = 1 + (smoothing.kept_edge_replans if smoothing.fail_on_kept_edges else 0)
    for _ in range(plans):
        result = _plan_without_detour(start, goal, callables, planner=planner,
                                      smoothing=smoothing, rng=rng)
        if not result.success:
            return SegmentResult(result, result.path)
        smoothing_rng = np.random.default_rng(int(rng.integers(2**63)))
        path, kept = _post_process(result.path, callables, planner=planner,
                                   smoothing=smoothing, rng=smoothing_rng)
        if not (kept and smoothing.fail_on_kept_edges):
            return SegmentResult(result, path)
        if smoothing.iterations > 0:  # the planner's own path, densified
            dense = _densify(result.path, callables, smoothing.densify_step)
            if not counted_kept_edges(dense, result.path, callables):
                # ... and smoothed once more from there (its waypoints are all on the
                # manifold, so the shortcuts start from other pairs); kept only when that
                # keeps no edge either, else the densified plan as it is.
                again, kept = _post_process(dense.path, callables, planner=planner,
                                            smoothing=smoothing, rng=smoothing_rng)
                return SegmentResult(result, dense.path if kept else again)
    reason = f"densification kept an edge off the manifold ({plans} plan(s) of the segment)"
    return SegmentResult(dataclasses.replace(result, success=False, reason=reason),
                         np.zeros((0, len(start))))


#: A detour's replan gets this many times the first plan's iterations, and at least
#: _MIN_REPLAN_ITERATIONS (a first plan may connect in a few).
_REPLAN_ITERATIONS_RATIO = 4
_MIN_REPLAN_ITERATIONS = 500


def _plan_without_detour(start: np.ndarray, goal: np.ndarray, callables: SegmentCallables, *,
                         planner: SegmentPlanner, smoothing: SmoothingOptions,
                         rng: np.random.Generator) -> PlanResult:
    """The planner's result (started again up to ``smoothing.failure_replans`` times while
    it fails), or with ``smoothing.detour_replans`` the shortest of up to that many more
    plans, planned while the shortest so far is a detour (see SmoothingOptions). A detour's
    replan that fails is not used."""
    result = planner.plan(start, goal, callables, rng=rng)
    for _ in range(smoothing.failure_replans):
        if result.success:
            break
        result = planner.plan(start, goal, callables, rng=rng)
    if not result.success or smoothing.detour_replans == 0:
        return result
    chord = float(callables.distance_fn(start, goal[None, :])[0])
    longest = smoothing.detour_ratio * chord + smoothing.detour_slack * planner.step_size
    best, best_length = result, path_length(result.path, callables.distance_fn)
    if isinstance(planner, CbirrtPlanner):  # a replan costs a few times the first plan
        planner = dataclasses.replace(planner, options=dataclasses.replace(
            planner.options, max_iterations=min(planner.options.max_iterations, max(
                _REPLAN_ITERATIONS_RATIO * result.num_iterations, _MIN_REPLAN_ITERATIONS)),
            one_tree_stall_iterations=(smoothing.detour_replan_stall
                                       or planner.options.one_tree_stall_iterations)))
    for _ in range(smoothing.detour_replans):
        if not best_length > longest:
            break
        again = planner.plan(start, goal, callables, rng=rng)
        if again.success:
            length = path_length(again.path, callables.distance_fn)
            if length < best_length:
                best, best_length = again, length
    return best


@dataclasses.dataclass
class PostProcessed:
    """Outcome of :func:`post_process`."""

    # (M', nq) the post-processed path (ends kept bitwise).
    path: np.ndarray
    # Edges densification kept as they were (off the manifold: their projected pieces were
    # not collision-free); plan_segment plans such a segment again
    # (SmoothingOptions.fail_on_kept_edges).
    num_edges_kept: int


def post_process(path: np.ndarray, callables: SegmentCallables, *, planner: SegmentPlanner,
                 smoothing: SmoothingOptions, rng: np.random.Generator) -> PostProcessed:
    """A planned path shortcut-smoothed, shortened and densified as ``smoothing`` says (what
    :func:`plan_segment` does to one plan).

    Args:
        path: (M, nq) a successful plan's path (ends kept bitwise).
        callables: the segment's callables.
        planner: the planner that made it (its step and connection tolerance).
        smoothing: the budget and the densification step.
        rng: the source of the shortcuts' draws.

    Returns:
        A PostProcessed.
    """
    return PostProcessed(*_post_process(path, callables, planner=planner, smoothing=smoothing,
                                        rng=rng))


def _post_process(path: np.ndarray, callables: SegmentCallables, *, planner: SegmentPlanner,
                  smoothing: SmoothingOptions, rng: np.random.Generator
                  ) -> tuple[np.ndarray, int]:
    """:func:`post_process` and the number of edges densification kept as they were."""
    kwargs = callables.without_sampler()
    if smoothing.iterations > 0 and len(path) > 2:
        path = shortcut_smooth(
            path, **kwargs, step_size=planner.step_size,
            connection_tolerance=planner.connection_tolerance,
            max_iterations=smoothing.iterations, max_time_s=smoothing.time_s,
            shortening_passes=smoothing.shortening_passes, rng=rng).path
    if smoothing.densify_step is None:
        return path, 0
    dense = _densify(path, callables, smoothing.densify_step)
    return dense.path, counted_kept_edges(dense, path, callables)


def counted_kept_edges(dense: DensifyResult, path: np.ndarray,
                       callables: SegmentCallables) -> int:
    """The edges densification kept that fail a segment (see
    ``SmoothingOptions.fail_on_kept_edges``): all but the first and last when their root
    (``path[0]``, ``path[-1]``) is off the segment's constraint (``callables.within_fn``)."""
    if not dense.num_edges_kept or callables.within_fn is None:
        return dense.num_edges_kept
    exempt = set()
    if not callables.within_fn(path[0]):
        exempt.add(0)
    if not callables.within_fn(path[-1]):
        exempt.add(len(path) - 2)
    return sum(1 for i in dense.kept_edges if i not in exempt)


def _densify(path: np.ndarray, callables: SegmentCallables, step: float):
    return densify_on_manifold(path, distance_fn=callables.distance_fn,
                               steer_fn=callables.steer_fn, project_fn=callables.project_fn,
                               is_edge_valid_fn=callables.is_edge_valid_fn,
                               is_valid_fn=callables.is_valid_fn,
                               within_fn=callables.within_fn, max_step=step,
                               check_every_edge=callables.search_edge_valid_fn is not None)
