"""Adapters from Drake (a plant, a constraint, a collision checker) to the planner's callables.

The planners take plain callables on numpy arrays (see :func:`ipd_drake.planning.cbirrt.cbirrt`);
:func:`make_primitives` builds them for any robot of a plant (one arm, or two arms and a mobile
base) from

* a :class:`~ipd_drake.robots.kinematics.FrameKinematics` (the planning coordinates, in order,
  and their position limits),
* a :class:`~ipd_drake.manifolds.constraints.ManifoldConstraint` over the same coordinates,
  projected onto with :func:`ipd_drake.manifolds.projection.project`, and
* a ``SceneGraphCollisionChecker`` (configuration and edge collision checks).

Every callable validates its input in Python before Drake sees it, because Drake answers some
misuse (a wrong-size or NaN vector) with ``SystemExit``, which ``except Exception`` does not
catch: a wrong shape raises ``ValueError``, a NaN/infinite or out-of-limits configuration is
simply invalid (``False``, or ``None`` from the projection).

Known configurations. The callables of one :func:`make_primitives` remember the collision
verdict of every configuration they have checked (by the bytes of q; the checker is
deterministic, so this is exact): ``is_valid_fn`` answers a known q without the checker, and
``is_edge_valid_fn`` leaves out the ends it knows are collision-free, checking the other points
of Drake's own edge discretisation (``CheckEdgeCollisionFree``'s: q2, q1 + k / n (q2 - q1) for
k = 0 .. n - 1, with n = ceil(distance / edge_step), by the checker's own distance): the
unknown ends one by one, then the interior points 16 per ``CheckConfigsCollisionFree`` call,
interpolated in numpy as Drake's default interpolation does (``(1 - r) q1 + r q2``, bit for
bit; Drake's own call for a plant with quaternion positions). The verdict is Drake's (an edge
is free when all its points are; the order only decides how soon a colliding edge stops). A
planner's step (``is_valid_fn(q_s)``, then ``is_edge_valid_fn(q, q_s)`` from a vertex q checked
before) then checks each configuration once instead of three times. With
``edge_metric="max"`` n = ceil(max_j |q2_j - q1_j| / edge_step) instead (the re-validation's
rule: no coordinate moves more than edge_step between two checked points). ``are_valid_fn``
checks many configurations at once (the re-validation of a timed trajectory): the known ones
from memory, the others in one ``CheckConfigsCollisionFree`` call on the calling thread.

Known edges. The callables also remember the verdict of every edge they have checked (by the
bytes of its ends, in order, and its step): a post-processing checks again edges the planner
or an earlier pass checked (densification checks every edge of a path whose pieces the
smoothing checked). Both memories are exact (the checker is deterministic) and emptied
together (``is_valid_fn.forget``).

Adjacent links. Drake filters every parent/child pair joined by a joint and every pair within a
welded group (world-welded environment bodies count as welded to the robot base), nothing else:
``right_l0``/``right_l2`` and other near-adjacent pairs are checked (see
:func:`~ipd_drake.robots.scenes.filtered_robot_pairs`).
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Callable

import numpy as np
from pydrake.common import Parallelism
from pydrake.planning import SceneGraphCollisionChecker

from ipd_drake.manifolds.constraints import ManifoldConstraint, clip_ufunc
from ipd_drake.manifolds.projection import ProjectionOptions, project_unchecked
from ipd_drake.planning.cbirrt import (
    DistanceFn,
    EdgeValidFn,
    ProjectFn,
    SampleFn,
    SteerFn,
    ValidFn,
    euclidean_distance,
    euclidean_steer,
)
from ipd_drake.robots.scenes import checked_collision_query, unchecked_moving_bodies

_logger = logging.getLogger(__name__)

# Collision verdicts a PlannerPrimitives remembers before it starts over (configurations).
_KNOWN_CAPACITY = 20_000
# Batched checks run on the calling thread (the batch engine runs trials in processes).
_ONE_THREAD = Parallelism(1)
#: PlannerPrimitives' edge resolutions (make_primitives' edge_metric).
EDGE_METRICS = ("checker", "max")
# Interior points of an edge checked per call into Drake (a colliding edge stops after the
# batch that holds its first colliding point).
_EDGE_BATCH = 16


@dataclasses.dataclass
class PrimitiveCounters:
    """How often the callables of an :class:`ArmPrimitives` ran (for benchmarks)."""

    # is_valid_fn calls, and how many of them reached the collision checker (not known yet).
    config_checks: int = 0
    config_collision_checks: int = 0
    # is_edge_valid_fn calls, and how many reached the collision checker.
    edge_checks: int = 0
    edge_collision_checks: int = 0
    # Configurations checked one at a time (is_valid_fn, and the points of the edges with a
    # known end); edges with no known end go to Drake's CheckEdgeCollisionFree whole.
    checked_configurations: int = 0
    # project_fn calls and their failures (None returned).
    projections: int = 0
    projection_failures: int = 0

    def reset(self) -> None:
        for field in dataclasses.fields(self):
            setattr(self, field.name, 0)


@dataclasses.dataclass
class PlannerPrimitives:
    """The planner's callables for a robot (see :func:`ipd_drake.planning.cbirrt.cbirrt`).

    All take and return planning configurations, shape (nq,) in ``kinematics.joint_names``
    order (rad for revolute, m for prismatic joints); ``distance_fn`` also takes (M, nq) rows.
    Build with :func:`make_primitives`.
    """

    # sample_fn(rng) -> (nq,): uniform within the joint limits, drawn from rng only.
    sample_fn: SampleFn
    # distance_fn(q, Q) -> (M,): joint-space Euclidean distance (rad) from q to each row of Q.
    distance_fn: DistanceFn
    # steer_fn(q_from, q_to, step) -> (nq,): at most step (rad, L2) along the straight line.
    steer_fn: SteerFn
    # project_fn(q) -> (nq,) | None: onto the constraint within the joint limits; None on failure.
    project_fn: ProjectFn
    # is_valid_fn(q) -> bool: within joint limits and collision-free.
    is_valid_fn: ValidFn
    # is_edge_valid_fn(q1, q2) -> bool: both ends within limits, straight edge collision-free.
    is_edge_valid_fn: EdgeValidFn
    # (nq,) joint limits used (rad).
    lower: np.ndarray
    upper: np.ndarray
    # The constraint projected onto.
    constraint: ManifoldConstraint
    # The projection options used (max_travel resolved).
    projection_options: ProjectionOptions
    # Edge interpolation step of the checker (rad).
    edge_step_size: float
    # Call counters.
    counters: PrimitiveCounters
    # are_valid_fn(Q) -> (M,) bool: is_valid_fn of every row of Q (M, nq), the collision checks
    # of the unknown rows in one call to Drake (CheckConfigsCollisionFree, one thread).
    are_valid_fn: Callable[[np.ndarray], np.ndarray] | None = None
    # search_edge_valid_fn(q1, q2) -> bool: is_edge_valid_fn at make_primitives'
    # search_edge_step_size (the planner's search); None when none was given.
    search_edge_valid_fn: EdgeValidFn | None = None

    def planner_kwargs(self, *, with_sample_fn: bool = True) -> dict:
        """The callables as keyword arguments of ``cbirrt`` (all six), or of
        ``shortcut_smooth`` (``with_sample_fn=False``: it takes no sample_fn)."""
        kwargs = dict(distance_fn=self.distance_fn, steer_fn=self.steer_fn,
                      project_fn=self.project_fn, is_valid_fn=self.is_valid_fn,
                      is_edge_valid_fn=self.is_edge_valid_fn)
        if with_sample_fn:
            kwargs["sample_fn"] = self.sample_fn
        return kwargs


def _position_indices(checker: SceneGraphCollisionChecker, joints) -> np.ndarray:
    """Indices in the checker plant's position vector of (instance, joint) pairs."""
    plant = checker.plant()
    indices = []
    for instance_name, name in joints:
        if not plant.HasModelInstanceNamed(instance_name):
            raise ValueError(f"the checker's plant has no model instance {instance_name!r}")
        instance = plant.GetModelInstanceByName(instance_name)
        if not plant.HasJointNamed(name, instance):
            raise ValueError(f"the checker's plant has no joint {name!r} in {instance_name!r}")
        joint = plant.GetJointByName(name, instance)
        if joint.num_positions() != 1:
            raise ValueError(f"joint {name!r} is not a 1-DoF joint")
        indices.append(joint.position_start())
    return np.array(indices, dtype=int)


def make_primitives(checker: SceneGraphCollisionChecker, kinematics,
                    constraint: ManifoldConstraint, *, step_size: float,
                    edge_step_size: float | None = None,
                    projection_options: ProjectionOptions | None = None,
                    max_projection_travel: float | None = None,
                    joint_limit_margin: float = 0.0,
                    edge_metric: str = "checker",
                    search_edge_step_size: float | None = None) -> PlannerPrimitives:
    """Builds the planner's callables for a robot on a constraint manifold, among obstacles.

    Args:
        checker: the collision checker of the scene. Its plant holds the arm joints of
            ``kinematics`` (by model instance and joint name); other positions of that plant (if
            any) stay at their default values. Every body that moves with the arm must be part of
            the checker's robot (see :func:`unchecked_moving_bodies`).
        kinematics: a :class:`~ipd_drake.robots.kinematics.FrameKinematics` (or anything with
            ``joints``, ``lower``, ``upper``, ``num_joints``); gives the coordinates' order and
            limits. The constraint evaluates its own kinematics.
        constraint: the manifold over the same joints (``ambient_dim == kinematics.num_joints``).
        step_size: the planner's extension step (rad, L2); sets the default projection travel
            limit.
        edge_step_size: edge interpolation step (rad) set on the checker
            (``checker.set_edge_step_size``, which changes it for every user of the checker);
            None keeps the checker's own.
        projection_options: options of :func:`ipd_drake.manifolds.projection.project`; the default
            ``ProjectionOptions()`` when None.
        max_projection_travel: reject a projection that moves farther than this from its input
            (rad, L2; CBiRRT2 rejects far projections, which would give long, off-manifold
            edges). Used when ``projection_options.max_travel`` is infinite; None means
            ``2 * step_size``; ``math.inf`` disables it.
        joint_limit_margin: shrink the joint limits by this much on each side (rad).
        edge_metric: how finely edges are checked: "checker" (Drake's edge check: n =
            ceil(distance / edge_step) points by the checker's distance, the joint-space L2
            norm by default) or "max" (n = ceil(max_j |q2_j - q1_j| / edge_step): no
            coordinate moves more than edge_step between two checked points, the
            re-validation's rule for its collision_step, with fewer points than L2 needs).
        search_edge_step_size: a coarser edge step (metric units, spaced by edge_metric)
            for the planner's search (``search_edge_valid_fn``), whose edges the
            post-processing checks again at ``edge_step_size`` (see
            :class:`~ipd_drake.planning.segment.SegmentCallables`); None: no such check.

    Returns:
        An :class:`ArmPrimitives`.

    Raises:
        ValueError: sizes disagree, a name is missing, a step is not positive, or a body that
            moves with the arm is not part of the checker's robot.
    """
    if not (math.isfinite(step_size) and step_size > 0):
        raise ValueError(f"step_size must be a positive number, got {step_size!r}")
    if edge_metric not in EDGE_METRICS:
        raise ValueError(f"edge_metric must be one of {', '.join(EDGE_METRICS)}, got "
                         f"{edge_metric!r}")
    by_max = edge_metric == "max"
    nq = int(kinematics.num_joints)
    if constraint.ambient_dim != nq:
        raise ValueError(f"the constraint is over {constraint.ambient_dim} coordinates, the arm "
                         f"has {nq} joints")
    if edge_step_size is not None:
        if not (math.isfinite(edge_step_size) and edge_step_size > 0):
            raise ValueError(f"edge_step_size must be a positive number, got {edge_step_size!r}")
        checker.set_edge_step_size(float(edge_step_size))
    if search_edge_step_size is not None and not (math.isfinite(search_edge_step_size)
                                                  and search_edge_step_size > 0):
        raise ValueError(f"search_edge_step_size must be a positive number, got "
                         f"{search_edge_step_size!r}")
    search_step = None if search_edge_step_size is None else float(search_edge_step_size)
    unchecked = unchecked_moving_bodies(checker)
    if unchecked:
        raise ValueError(f"bodies {unchecked} move with the robot but the collision checker "
                         "treats them as environment (never checked against the scene); add "
                         "their model instances to the checker's robot_model_instances")
    lower = np.array(kinematics.lower, dtype=float) + joint_limit_margin
    upper = np.array(kinematics.upper, dtype=float) - joint_limit_margin
    if lower.shape != (nq,) or upper.shape != (nq,) or not np.all(lower <= upper):
        raise ValueError(f"bad joint limits (margin {joint_limit_margin}): {lower}, {upper}")
    lower.flags.writeable = False
    upper.flags.writeable = False

    options = dataclasses.replace(projection_options or ProjectionOptions())
    if not options.max_travel < math.inf:
        options.max_travel = (2.0 * step_size if max_projection_travel is None
                              else float(max_projection_travel))

    plant = checker.plant()
    position_indices = _position_indices(checker, kinematics.joints)
    whole = (plant.num_positions() == nq and np.array_equal(position_indices, np.arange(nq)))
    # The plant's other positions (if any) stay at their defaults.
    q_full = None if whole else plant.GetPositions(plant.CreateDefaultContext()).copy()
    counters = PrimitiveCounters()
    ones = np.ones(nq)
    config_free = checker.CheckConfigCollisionFree
    configs_free = checker.CheckConfigsCollisionFree
    edge_free = checker.CheckEdgeCollisionFree
    configuration_distance = checker.ComputeConfigurationDistance
    interpolate = checker.InterpolateBetweenConfigurations
    edge_step_size = checker.edge_step_size
    # Drake's default interpolation is linear unless the plant has quaternion positions
    # (floating bodies: more positions than velocities), which it interpolates by slerp.
    linear_interpolation = plant.num_positions() == plant.num_velocities()
    # Collision verdicts of the configurations checked so far, by the bytes of q (see the
    # module: known configurations); emptied when full.
    known: dict[bytes, bool] = {}
    # Verdicts of the edges checked so far, by the bytes of their ends and the step they were
    # checked at: a post-processing re-checks edges the planner or an earlier pass checked.
    known_edges: dict[tuple, bool] = {}

    def as_q(q, name: str) -> np.ndarray:
        # Shape errors are programming errors: raise. (Drake would abort through SystemExit.)
        try:
            q = np.asarray(q, dtype=float)
        except (TypeError, ValueError) as e:
            raise ValueError(f"{name} must be {nq} numbers: {e}") from None
        if q.shape != (nq,):
            raise ValueError(f"{name} must have shape ({nq},), got {q.shape}")
        return q

    def usable(q: np.ndarray) -> bool:
        # Finite (a dot product is NaN/inf when an entry is; confirm element-wise only then)
        # and within the joint limits (NaN compares False, so check finiteness first).
        if not math.isfinite(q.dot(ones)) and not np.isfinite(q).all():
            return False
        return bool((q >= lower).all() and (q <= upper).all())

    def full(q: np.ndarray) -> np.ndarray:
        if q_full is None:
            return q
        out = q_full.copy()
        out[position_indices] = q
        return out

    def remember(key: bytes, free: bool) -> None:
        if len(known) >= _KNOWN_CAPACITY:
            known.clear()
        known[key] = free

    def point_free(q_full: np.ndarray) -> bool:
        counters.checked_configurations += 1
        return checked_collision_query(config_free, q_full)

    def is_valid_fn(q) -> bool:
        q = as_q(q, "q")
        counters.config_checks += 1
        if not usable(q):
            return False
        key = q.tobytes()
        free = known.get(key)
        if free is None:
            counters.config_collision_checks += 1
            free = point_free(full(q))
            remember(key, free)
        return free

    def is_edge_valid_fn(q1, q2) -> bool:
        return edge_valid(as_q(q1, "q1"), as_q(q2, "q2"), None)

    def search_edge_valid_fn(q1, q2) -> bool:
        return edge_valid(as_q(q1, "q1"), as_q(q2, "q2"), search_step)

    def remember_edge(key: tuple, free: bool) -> None:
        if len(known_edges) >= _KNOWN_CAPACITY:
            known_edges.clear()
        known_edges[key] = free

    def edge_valid(q1: np.ndarray, q2: np.ndarray, step: float | None) -> bool:
        # step None: the checker's edge step (Drake's own edge check where it applies).
        counters.edge_checks += 1
        # The joint-limit box is convex: a straight edge between ends within it stays within.
        if not (usable(q1) and usable(q2)):
            return False
        key1, key2 = q1.tobytes(), q2.tobytes()
        free1, free2 = known.get(key1), known.get(key2)
        if free1 is False or free2 is False:
            return False  # Drake's edge check checks both ends
        # the step the edge is checked at (the checker's may change: set_edge_step_size)
        edge_key = (key1, key2, edge_step_size() if step is None else step)
        free = known_edges.get(edge_key)
        if free is not None:
            return free
        free = edge_verdict(q1, q2, key1, key2, free1, free2, step)
        remember_edge(edge_key, free)
        return free

    def edge_verdict(q1: np.ndarray, q2: np.ndarray, key1: bytes, key2: bytes, free1, free2,
                     step: float | None) -> bool:
        counters.edge_collision_checks += 1
        q1_full, q2_full = full(q1), full(q2)
        if free1 is None and free2 is None and not by_max and step is None:
            free = checked_collision_query(edge_free, q1_full, q2_full)
            if free:
                remember(key1, True)
                remember(key2, True)
            return free
        # Drake's CheckEdgeCollisionFree, leaving out the end(s) known to be free.
        if free2 is None:
            free2 = point_free(q2_full)
            remember(key2, free2)
            if not free2:
                return False
        if free1 is None:
            free1 = point_free(q1_full)  # Drake's step 0
            remember(key1, free1)
            if not free1:
                return False
        distance = (float(np.abs(q2 - q1).max()) if by_max
                    else configuration_distance(q1_full, q2_full))
        num_steps = int(max(1.0, math.ceil(distance / (edge_step_size() if step is None
                                                       else step))))
        return interior_free(q1_full, q2_full, num_steps)

    def interior_free(q1_full: np.ndarray, q2_full: np.ndarray, num_steps: int) -> bool:
        # q1 + k / n (q2 - q1) for k = 1 .. n - 1 as Drake interpolates them ((1 - r) q1 +
        # r q2, bit for bit), checked in batches of _EDGE_BATCH (one call into Drake each).
        for first in range(1, num_steps, _EDGE_BATCH):
            ratios = np.arange(first, min(first + _EDGE_BATCH, num_steps)) / num_steps
            if linear_interpolation:
                configurations = list((1.0 - ratios)[:, None] * q1_full
                                      + ratios[:, None] * q2_full)
            else:
                configurations = [interpolate(q1_full, q2_full, r) for r in ratios.tolist()]
            if not all(batch_free(configurations)):
                return False
        return True

    def batch_free(configurations: list) -> list:
        counters.checked_configurations += len(configurations)
        try:
            return configs_free(configurations, _ONE_THREAD)
        except RuntimeError as e:  # FCL's numerical failure somewhere: one at a time
            if "Error with configuration" not in str(e):
                raise
            return [checked_collision_query(config_free, c) for c in configurations]

    def project_fn(q):
        q = as_q(q, "q")
        counters.projections += 1
        if not math.isfinite(q.dot(ones)) and not np.isfinite(q).all():
            counters.projection_failures += 1
            return None
        # q is a finite (nq,) float array here: the projection need not check it again.
        result = project_unchecked(clip_ufunc(q, lower, upper), constraint, options=options,
                                   lower=lower, upper=upper)
        if not result.success or not math.isfinite(result.q.dot(ones)):
            counters.projection_failures += 1
            return None
        return result.q

    def are_valid_fn(Q) -> np.ndarray:
        Q = np.asarray(Q, dtype=float)
        if Q.ndim != 2 or Q.shape[1] != nq:
            raise ValueError(f"Q must have shape (M, {nq}), got {Q.shape}")
        counters.config_checks += len(Q)
        free = np.isfinite(Q).all(axis=1)
        free[free] = ((Q[free] >= lower) & (Q[free] <= upper)).all(axis=1)
        unknown = []
        for m in np.flatnonzero(free):
            verdict = known.get(Q[m].tobytes())
            if verdict is None:
                unknown.append(m)
            else:
                free[m] = verdict
        if unknown:
            counters.config_collision_checks += len(unknown)
            free[unknown] = np.asarray(batch_free([full(Q[m]) for m in unknown]), dtype=bool)
        return free

    def sample_fn(rng: np.random.Generator) -> np.ndarray:
        return rng.uniform(lower, upper)

    is_valid_fn.batch = are_valid_fn  # found by the re-validation (trajectories.executable)
    # Forgets the known configurations and edges: for a caller that changes the checker's
    # geometry (padding, added shapes), after which the remembered verdicts are not the
    # checker's.
    def forget() -> None:
        known.clear()
        known_edges.clear()

    is_valid_fn.forget = forget
    return PlannerPrimitives(sample_fn=sample_fn, distance_fn=euclidean_distance,
                         steer_fn=euclidean_steer, project_fn=project_fn,
                         is_valid_fn=is_valid_fn, is_edge_valid_fn=is_edge_valid_fn,
                         lower=lower, upper=upper, constraint=constraint,
                         projection_options=options,
                         edge_step_size=float(checker.edge_step_size()), counters=counters,
                         are_valid_fn=are_valid_fn,
                         search_edge_valid_fn=(None if search_step is None
                                               else search_edge_valid_fn))
