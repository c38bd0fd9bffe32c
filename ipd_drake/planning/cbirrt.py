"""Constrained bidirectional RRT (CBiRRT2) over callables, in numpy only.

CBiRRT2 (Berenson, Srinivasa, Ferguson, Kuffner, "Manipulation planning on constraint manifolds",
ICRA 2009; Berenson, Srinivasa, Kuffner, "Task Space Regions", IJRR 2011) grows one tree from the
start and one from the goal. Each iteration draws a target, lets one tree take constrained steps
toward it (step, then project onto the constraint manifold), then lets the other tree take
constrained steps toward the newest vertex; the trees swap roles every iteration. The planner is
done when the two trees meet within ``connection_tolerance``.

This module knows nothing of Drake, TSRs or constraints: the problem comes in as callables, so the
same code plans for a planar (x, y, theta) agent and a 7-DOF arm. :func:`constrained_extend` is
the stepping routine on its own; :mod:`ipd_drake.planning.smoothing` reuses it for shortcutting.

Determinism: every random draw comes from the ``rng`` passed in, so the same seed and the same
(deterministic) callables give a bitwise identical result, unless the run stops on
``max_time_s`` -- the wall-clock limit is the only non-deterministic stop (the optional stall
stops of :class:`CbirrtOptions` count iterations).
"""

import dataclasses
import logging
import math
import time
from collections.abc import Callable

import numpy as np

_logger = logging.getLogger(__name__)

# A random configuration, not necessarily on the manifold: sample_fn(rng) -> (nq,).
SampleFn = Callable[[np.random.Generator], np.ndarray]
# Vectorised distances from q (nq,) to each row of Q (M, nq): distance_fn(q, Q) -> (M,).
DistanceFn = Callable[[np.ndarray, np.ndarray], np.ndarray]
# At most `step` from q_from toward q_to: steer_fn(q_from, q_to, step) -> (nq,).
SteerFn = Callable[[np.ndarray, np.ndarray, float], np.ndarray]
# Projection onto the constraint manifold: project_fn(q) -> (nq,), or None when it fails.
ProjectFn = Callable[[np.ndarray], "np.ndarray | None"]
# Configuration validity (bounds, joint limits, collision): is_valid_fn(q) -> bool.
ValidFn = Callable[[np.ndarray], bool]
# Edge validity (collision along the edge): is_edge_valid_fn(q1, q2) -> bool.
EdgeValidFn = Callable[[np.ndarray, np.ndarray], bool]

# Why a constrained extension stopped (ExtendResult.stop_reason).
REACHED = "reached"
PROJECTION_FAILED = "projection_failed"
INVALID_CONFIGURATION = "invalid_configuration"
INVALID_EDGE = "invalid_edge"
NO_PROGRESS = "no_progress"
MAX_STEPS = "max_steps"
MAX_LENGTH = "max_length"
CONNECTION_EDGE_INVALID = "connection_edge_invalid"
EXTEND_STOP_REASONS = (REACHED, PROJECTION_FAILED, INVALID_CONFIGURATION, INVALID_EDGE,
                       NO_PROGRESS, MAX_STEPS, MAX_LENGTH, CONNECTION_EDGE_INVALID)

# Initial number of rows preallocated per tree; the arrays double when full.
_INITIAL_TREE_CAPACITY = 1024


@dataclasses.dataclass
class CbirrtOptions:
    """Options of :func:`cbirrt`. Distances are in the units of ``distance_fn``.

    There is no default step: it depends on the metric (the paper uses 10 px for the planar
    agent and 0.35 rad for an arm). Take the robot's or domain's defaults, e.g.
    :func:`ipd_drake.robots.sawyer.planner_defaults`.
    """

    # Largest distance of one extension step (configuration-metric units).
    step_size: float
    # Iterations (one target draw + one extension + one connection attempt each).
    max_iterations: int = 5000
    # Wall-clock limit (s); the only non-deterministic stop.
    max_time_s: float = 60.0
    # Two trees are connected when a vertex of one is within this distance of a vertex of the
    # other and the edge between them is valid (metric units). None means 0.5 * step_size: the
    # last, unprojected edge is then at most half a step, and a connection is still found as
    # soon as steering toward a vertex lands within half a step of it.
    connection_tolerance: float | None = None
    # Probability that an iteration's target is a random vertex of the other tree instead of a
    # fresh sample from sample_fn (a connection bias; dimensionless, in [0, 1]).
    random_vertex_fraction: float = 0.1
    # Before sampling, try one constrained extension straight from start to goal (no random
    # draw); when it arrives the path is that extension (0 iterations).
    try_direct_connection: bool = True
    # Cap on the steps of one constrained extension. 250 steps of 10 px cross the planar
    # world's diagonal (about 2060 px); for a 7-DOF arm at 0.35 rad it is never binding.
    max_extension_steps: int = 250
    # A step shorter than this fraction of step_size counts as no progress (dimensionless).
    min_step_fraction: float = 0.01
    # Optional early stop (0: off, the default): give up ("stalled") once neither tree has
    # grown for this many consecutive iterations (iterations; decided by counts, not time).
    # A segment whose two trees both stopped growing cannot connect by growing them further.
    stall_iterations: int = 0
    # Optional early stop (0: off, the default): give up ("stalled") once one tree has not
    # grown for this many consecutive iterations (a root that no step leaves, or a region the
    # other tree's steps never enter).
    one_tree_stall_iterations: int = 0
    # Optional early stop (0: off, the default): give up ("stalled") once the trees have not
    # come closer for this many consecutive iterations: the gap left by a connection attempt
    # (the distance from the newest vertex to what the other tree reached toward it) stayed
    # above ``approach_gain`` times its smallest value so far. Trees that keep growing but
    # stay apart (the segment's ends in different components of the free manifold) stop
    # here; growth-based stops do not see them.
    approach_stall_iterations: int = 0
    # The fraction of the smallest gap so far that a gap must undercut to count as coming
    # closer (dimensionless, in (0, 1]).
    approach_gain: float = 0.9

    def resolved_connection_tolerance(self) -> float:
        """connection_tolerance, with None resolved to 0.5 * step_size (metric units)."""
        if self.connection_tolerance is None:
            return 0.5 * self.step_size
        return float(self.connection_tolerance)

    def validate(self) -> None:
        """Raises ValueError when a field is out of range."""
        if not (math.isfinite(self.step_size) and self.step_size > 0):
            raise ValueError(f"step_size must be finite and > 0, got {self.step_size}")
        if self.max_iterations < 0:
            raise ValueError(f"max_iterations must be >= 0, got {self.max_iterations}")
        if not self.max_time_s >= 0:
            raise ValueError(f"max_time_s must be >= 0, got {self.max_time_s}")
        tol = self.resolved_connection_tolerance()
        if not (math.isfinite(tol) and tol >= 0):
            raise ValueError(f"connection_tolerance must be finite and >= 0, got {tol}")
        if not 0.0 <= self.random_vertex_fraction <= 1.0:
            raise ValueError(
                f"random_vertex_fraction must be in [0, 1], got {self.random_vertex_fraction}")
        if self.max_extension_steps < 1:
            raise ValueError(f"max_extension_steps must be >= 1, got {self.max_extension_steps}")
        if not 0.0 <= self.min_step_fraction < 1.0:
            raise ValueError(f"min_step_fraction must be in [0, 1), got {self.min_step_fraction}")
        if not 0.0 < self.approach_gain <= 1.0:
            raise ValueError(f"approach_gain must be in (0, 1], got {self.approach_gain}")
        for name in ("stall_iterations", "one_tree_stall_iterations",
                     "approach_stall_iterations"):
            value = getattr(self, name)
            if isinstance(value, bool) or int(value) != value or value < 0:
                raise ValueError(f"{name} must be an integer >= 0 (0: off), got {value!r}")


@dataclasses.dataclass
class SearchTree:
    """A finished search tree, for inspection and drawing."""

    # (N, nq) vertices; row 0 is the root (start or goal, never projected).
    vertices: np.ndarray
    # (N,) index of each vertex's parent; -1 for the root.
    parents: np.ndarray


@dataclasses.dataclass
class PlanResult:
    """Outcome of :func:`cbirrt`."""

    # True when the trees connected.
    success: bool
    # (M, nq) path; path[0] is start and path[-1] is goal bitwise on success; (0, nq) on failure.
    # Every edge is at most step_size except the connecting edge (at most connection_tolerance)
    # and edges out of off-manifold roots (the step plus the root's distance to the manifold).
    path: np.ndarray
    # "" on success, else "start invalid", "goal invalid", "max_iterations", "timeout" or
    # "stalled" (the optional early stops of CbirrtOptions).
    reason: str
    # Iterations run (0 for the trivial start-goal connection and for invalid roots).
    num_iterations: int
    # Wall-clock time of the call (s).
    planning_time_s: float
    # Vertex counts of the (start tree, goal tree).
    tree_sizes: tuple[int, int]
    # Extensions (both trees) that stopped because project_fn returned None.
    num_projection_failures: int = 0
    # How often each ExtendResult.stop_reason ended an extension (both trees).
    extension_stop_counts: dict[str, int] = dataclasses.field(default_factory=dict)
    # The (start tree, goal tree) as grown; None when no tree was grown.
    trees: tuple[SearchTree, SearchTree] | None = None
    # Longest runs of consecutive iterations in which the (start, goal) tree did not grow,
    # and in which neither grew (iterations; what the optional early stops look at).
    longest_stalls: tuple[int, int, int] = (0, 0, 0)
    # Longest run of consecutive iterations in which the trees did not come closer (see
    # CbirrtOptions.approach_stall_iterations; iterations).
    longest_approach_stall: int = 0


@dataclasses.dataclass
class ExtendResult:
    """Outcome of :func:`constrained_extend`."""

    # (K, nq) accepted configurations in stepping order (q_from excluded); each is projected,
    # valid, and joined to its predecessor by a valid edge.
    configurations: np.ndarray
    # (K,) distance of each accepted step (the first from q_from), by distance_fn.
    step_lengths: np.ndarray
    # True when the last configuration (q_from when K = 0) is within connection_tolerance of the
    # target and the edge between them is valid (not checked when they are bitwise equal).
    reached: bool
    # Distance from the last configuration (q_from when K = 0) to the target (metric units).
    gap: float
    # One of EXTEND_STOP_REASONS.
    stop_reason: str


def constrained_extend(q_from: np.ndarray, q_target: np.ndarray, *,
                       distance_fn: DistanceFn, steer_fn: SteerFn, project_fn: ProjectFn,
                       is_valid_fn: ValidFn, is_edge_valid_fn: EdgeValidFn,
                       step_size: float, connection_tolerance: float, max_steps: int,
                       min_step: float = 0.0, max_length: float = math.inf,
                       distance_from_start: float | None = None) -> ExtendResult:
    """Steps from q_from toward q_target on the manifold (CBiRRT2's ConstrainedExtend).

    Each step is ``q_s = project_fn(steer_fn(q, q_target, step_size))``. Stepping stops when the
    projection fails, ``q_s`` is invalid, the edge (q, q_s) is invalid, there is no progress
    (q_s not strictly closer to the target than q, or at most ``min_step`` from q), the piece
    would be at least ``max_length`` long, ``max_steps`` steps were taken, or the target is
    reached: within ``connection_tolerance``, with the remaining edge valid. q_from itself is
    never projected, so it may lie off the manifold (a relaxed root). The callables are those
    of :func:`cbirrt`; the metric is assumed symmetric.

    Args:
        q_from: (nq,) where to step from (not modified, not included in the result).
        q_target: (nq,) where to step toward.
        distance_fn, steer_fn, project_fn, is_valid_fn, is_edge_valid_fn: see :func:`cbirrt`.
        step_size: largest step (metric units).
        connection_tolerance: reach radius around q_target (metric units).
        max_steps: cap on the number of steps.
        min_step: steps of at most this length count as no progress (metric units).
        max_length: stop (MAX_LENGTH) once the accepted steps plus the remaining distance to
            the target reach this length (metric units); used by shortcutting to give up on
            pieces that cannot be shorter than what they replace.
        distance_from_start: distance_fn(q_from, q_target) when the caller has it already.

    Returns:
        An ExtendResult.
    """
    nq = q_from.shape[0]
    # Row 0: the target; row 1: the previous configuration. One distance_fn call per step.
    pair = np.empty((2, nq))
    pair[0] = q_target
    if distance_from_start is None:
        d_prev = float(distance_fn(q_from, pair[:1])[0])
    else:
        d_prev = float(distance_from_start)
    configurations: list[np.ndarray] = []
    step_lengths: list[float] = []
    q = q_from
    length = 0.0
    reached = False
    reason = MAX_STEPS
    if d_prev <= connection_tolerance:
        reached = np.array_equal(q, q_target) or bool(is_edge_valid_fn(q, q_target))
        reason = REACHED if reached else CONNECTION_EDGE_INVALID
    else:
        for _ in range(max_steps):
            q_s = project_fn(steer_fn(q, q_target, step_size))
            if q_s is None:
                reason = PROJECTION_FAILED
                break
            q_s = np.array(q_s, dtype=float)  # own copy: callables may return views or buffers
            pair[1] = q
            d = distance_fn(q_s, pair)
            d_target = float(d[0])
            d_step = float(d[1])
            # Written so that NaN distances also count as no progress.
            if not (d_target < d_prev and d_step > min_step):
                reason = NO_PROGRESS
                break
            if length + d_step + d_target >= max_length:
                reason = MAX_LENGTH
                break
            if not is_valid_fn(q_s):
                reason = INVALID_CONFIGURATION
                break
            if not is_edge_valid_fn(q, q_s):
                reason = INVALID_EDGE
                break
            configurations.append(q_s)
            step_lengths.append(d_step)
            length += d_step
            q = q_s
            d_prev = d_target
            if d_target <= connection_tolerance:
                reached = np.array_equal(q, q_target) or bool(is_edge_valid_fn(q, q_target))
                reason = REACHED if reached else CONNECTION_EDGE_INVALID
                break
    if configurations:
        configurations_array = np.array(configurations)
    else:
        configurations_array = np.empty((0, nq))
    return ExtendResult(configurations_array, np.array(step_lengths, dtype=float), reached,
                        d_prev, reason)


class _Tree:
    """A tree in preallocated, doubling numpy arrays (vectorised nearest-neighbour queries)."""

    def __init__(self, root: np.ndarray):
        self.vertices = np.empty((_INITIAL_TREE_CAPACITY, root.shape[0]))
        self.parents = np.empty(_INITIAL_TREE_CAPACITY, dtype=np.intp)
        self.vertices[0] = root
        self.parents[0] = -1
        self.size = 1

    def nearest(self, q: np.ndarray, distance_fn: DistanceFn) -> tuple[int, float]:
        d = distance_fn(q, self.vertices[:self.size])
        i = int(np.argmin(d))
        return i, float(d[i])

    def add_chain(self, i_parent: int, configurations: np.ndarray) -> int:
        """Appends configurations as a chain hanging from i_parent; returns the last index."""
        k = configurations.shape[0]
        n = self.size
        if n + k > self.vertices.shape[0]:
            capacity = max(2 * self.vertices.shape[0], n + k)
            vertices = np.empty((capacity, self.vertices.shape[1]))
            vertices[:n] = self.vertices[:n]
            parents = np.empty(capacity, dtype=np.intp)
            parents[:n] = self.parents[:n]
            self.vertices, self.parents = vertices, parents
        self.vertices[n:n + k] = configurations
        self.parents[n] = i_parent
        self.parents[n + 1:n + k] = np.arange(n, n + k - 1)
        self.size = n + k
        return n + k - 1

    def path_from_root(self, i: int) -> np.ndarray:
        """(L, nq) vertices from the root to vertex i."""
        indices = []
        while i >= 0:
            indices.append(i)
            i = int(self.parents[i])
        return self.vertices[indices[::-1]]

    def snapshot(self) -> SearchTree:
        return SearchTree(self.vertices[:self.size].copy(), self.parents[:self.size].copy())


def _as_configuration(q, name: str) -> np.ndarray:
    try:
        q = np.array(q, dtype=float)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{name} must be a numeric (nq,) array: {e}") from e
    if q.ndim != 1 or q.shape[0] == 0:
        raise ValueError(f"{name} must have shape (nq,) with nq >= 1, got shape {q.shape}")
    if not np.all(np.isfinite(q)):
        raise ValueError(f"{name} must be finite, got {q}")
    return q


def cbirrt(start: np.ndarray, goal: np.ndarray, *, sample_fn: SampleFn, distance_fn: DistanceFn,
           steer_fn: SteerFn, project_fn: ProjectFn, is_valid_fn: ValidFn,
           is_edge_valid_fn: EdgeValidFn, options: CbirrtOptions,
           rng: np.random.Generator) -> PlanResult:
    """Plans from start to goal on one constraint manifold with CBiRRT2.

    The start and goal are the roots of the two trees. They are never projected and appear
    bitwise unchanged at the ends of the path, so they may lie slightly off the manifold
    (relaxed intersection points); every other vertex is a projection. Each tree grows from its
    root by steer + project, so the first edge out of an off-manifold root also spans the root's
    distance to the manifold (it can then exceed step_size). If start and goal are
    within the connection tolerance and the edge between them is valid, the path is
    [start, goal] with no iteration.

    Args:
        start: (nq,) first configuration.
        goal: (nq,) last configuration.
        sample_fn: ``sample_fn(rng) -> (nq,)``, a random configuration (need not be on the
            manifold); must draw only from ``rng``.
        distance_fn: ``distance_fn(q, Q) -> (M,)``, distances from q (nq,) to each row of Q
            (M, nq); a symmetric metric.
        steer_fn: ``steer_fn(q_from, q_to, step) -> (nq,)``, a configuration at most ``step``
            from q_from toward q_to (handling angle wrapping and the like); q_to itself when it
            is within ``step``.
        project_fn: ``project_fn(q) -> (nq,) | None``, q projected onto the manifold (the
            identity when unconstrained), None when projection fails.
        is_valid_fn: ``is_valid_fn(q) -> bool``, bounds / joint limits / collision.
        is_edge_valid_fn: ``is_edge_valid_fn(q1, q2) -> bool``, collision along the edge.
        options: planner options (the step depends on the metric: no default).
        rng: the source of every random draw.

    Returns:
        A PlanResult. A failure is ``success=False`` with ``reason`` "start invalid",
        "goal invalid", "max_iterations" or "timeout", never an exception.

    Raises:
        ValueError: start or goal is not a finite (nq,) array, their shapes differ, or an
            option is out of range.
        TypeError: rng is not a numpy Generator.
    """
    t0 = time.perf_counter()
    options.validate()
    start = _as_configuration(start, "start")
    goal = _as_configuration(goal, "goal")
    if start.shape != goal.shape:
        raise ValueError(f"start and goal must have the same shape, got {start.shape} and "
                         f"{goal.shape}")
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    nq = start.shape[0]
    tolerance = options.resolved_connection_tolerance()
    step_size = float(options.step_size)
    min_step = options.min_step_fraction * step_size

    longest = [0, 0, 0, 0]  # longest stalls: start tree, goal tree, both; approach

    def failure(reason: str, iterations: int = 0, trees=None, counts=None) -> PlanResult:
        sizes = (trees[0].size, trees[1].size) if trees else (0, 0)
        counts = counts or {}
        _logger.debug(f"cbirrt failed ({reason}) after {iterations} iterations, trees {sizes}, "
                      f"longest stalls {tuple(longest)}")
        return PlanResult(False, np.empty((0, nq)), reason, iterations,
                          time.perf_counter() - t0, sizes,
                          counts.get(PROJECTION_FAILED, 0), counts,
                          (trees[0].snapshot(), trees[1].snapshot()) if trees else None,
                          tuple(longest[:3]), longest[3])

    if not is_valid_fn(start):
        return failure("start invalid")
    if not is_valid_fn(goal):
        return failure("goal invalid")
    d_start_goal = float(distance_fn(start, goal[None, :])[0])
    if d_start_goal <= tolerance and is_edge_valid_fn(start, goal):
        return PlanResult(True, np.array([start, goal]), "", 0, time.perf_counter() - t0, (1, 1))

    extend_kwargs = dict(distance_fn=distance_fn, steer_fn=steer_fn, project_fn=project_fn,
                         is_valid_fn=is_valid_fn, is_edge_valid_fn=is_edge_valid_fn,
                         step_size=step_size, connection_tolerance=tolerance,
                         max_steps=options.max_extension_steps, min_step=min_step)
    counts = dict.fromkeys(EXTEND_STOP_REASONS, 0)
    if options.try_direct_connection:
        direct = constrained_extend(start, goal, distance_from_start=d_start_goal,
                                    **extend_kwargs)
        counts[direct.stop_reason] += 1
        if direct.reached:
            path = np.vstack([start[None, :], direct.configurations, goal[None, :]])
            if path.shape[0] > 2 and np.array_equal(path[-2], goal):
                path = np.delete(path, -2, axis=0)
            path[0] = start
            path[-1] = goal
            return PlanResult(True, path, "", 0, time.perf_counter() - t0,
                              (direct.configurations.shape[0] + 1, 1), 0, counts)
    trees = (_Tree(start), _Tree(goal))
    a = 0  # index in `trees` of the tree that extends toward this iteration's target
    connection = None  # (index in trees[a], index in trees[1 - a]) once connected
    iteration = 0
    reason = "max_iterations"
    stall_both = int(options.stall_iterations)
    stall_one = int(options.one_tree_stall_iterations)
    stall_approach = int(options.approach_stall_iterations)
    approach_gain = float(options.approach_gain)
    # The iteration each tree (and either) last grew in; the trees last came closer in.
    last_growth = [0, 0, 0, 0]
    best_gap = math.inf
    while iteration < options.max_iterations:
        if time.perf_counter() - t0 > options.max_time_s:
            reason = "timeout"
            break
        for k in range(4):
            longest[k] = max(longest[k], iteration - last_growth[k])
        if (stall_both and iteration - last_growth[2] >= stall_both) or (
                stall_one and iteration - min(last_growth[0], last_growth[1]) >= stall_one) or (
                stall_approach and iteration - last_growth[3] >= stall_approach):
            reason = "stalled"
            break
        iteration += 1
        tree_a, tree_b = trees[a], trees[1 - a]
        if rng.random() < options.random_vertex_fraction:
            i_target = int(rng.integers(tree_b.size))
            target = tree_b.vertices[i_target].copy()
        else:
            i_target = -1
            target = np.asarray(sample_fn(rng), dtype=float)
        i_near, d_near = tree_a.nearest(target, distance_fn)
        extension = constrained_extend(tree_a.vertices[i_near], target,
                                       distance_from_start=d_near, **extend_kwargs)
        counts[extension.stop_reason] += 1
        grew = extension.configurations.shape[0] > 0
        i_new = tree_a.add_chain(i_near, extension.configurations) if grew else i_near
        if grew:
            last_growth[a] = last_growth[2] = iteration
        if extension.reached and i_target >= 0:
            connection = (i_new, i_target)
            break
        if grew:
            q_new = tree_a.vertices[i_new].copy()
            j_near, d_near = tree_b.nearest(q_new, distance_fn)
            connect = constrained_extend(tree_b.vertices[j_near], q_new,
                                         distance_from_start=d_near, **extend_kwargs)
            counts[connect.stop_reason] += 1
            if connect.configurations.shape[0] > 0:
                j_new = tree_b.add_chain(j_near, connect.configurations)
                last_growth[1 - a] = last_growth[2] = iteration
            else:
                j_new = j_near
            if connect.reached:
                connection = (i_new, j_new)
                break
            gap = float(distance_fn(q_new, tree_b.vertices[j_new][None, :])[0])
            if gap < approach_gain * best_gap:
                best_gap = gap
                last_growth[3] = iteration
        a = 1 - a
    for k in range(4):
        longest[k] = max(longest[k], iteration - last_growth[k])

    if connection is None:
        return failure(reason, iteration, trees, counts)
    i_start, i_goal = connection if a == 0 else connection[::-1]
    from_start = trees[0].path_from_root(i_start)
    to_goal = trees[1].path_from_root(i_goal)[::-1]
    if np.array_equal(from_start[-1], to_goal[0]):  # e.g. project_fn(goal) == goal
        if from_start.shape[0] > 1:
            from_start = from_start[:-1]
        elif to_goal.shape[0] > 1:
            to_goal = to_goal[1:]
    path = np.concatenate([from_start, to_goal])
    path[0] = start
    path[-1] = goal
    sizes = (trees[0].size, trees[1].size)
    elapsed = time.perf_counter() - t0
    _logger.debug(f"cbirrt connected after {iteration} iterations in {elapsed * 1e3:.2f} ms: "
                  f"{path.shape[0]} waypoints, trees {sizes}, extension stops {counts}")
    return PlanResult(True, path, "", iteration, elapsed, sizes, counts[PROJECTION_FAILED],
                      counts, (trees[0].snapshot(), trees[1].snapshot()), tuple(longest[:3]),
                      longest[3])


def euclidean_distance(q: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """(M,) Euclidean distances from q (nq,) to each row of Q (M, nq); a distance_fn."""
    diff = Q - q
    return np.sqrt(np.einsum("ij,ij->i", diff, diff))


def euclidean_steer(q_from: np.ndarray, q_to: np.ndarray, step: float) -> np.ndarray:
    """At most step from q_from along the straight line to q_to (q_to when within); a steer_fn."""
    diff = q_to - q_from
    d = math.sqrt(float(diff @ diff))
    if d <= step:
        return q_to
    return q_from + (step / d) * diff
