"""Adapters from Drake (a plant, a constraint, a collision checker) to the planner's callables.

This is the only module where Drake and :mod:`ipd_drake.planning` meet: the planners take plain
callables on numpy arrays (see :func:`ipd_drake.planning.cbirrt.cbirrt`), and
:func:`make_arm_primitives` builds them for an arm from

* a :class:`~ipd_drake.sawyer.SawyerKinematics` (joint order and joint limits),
* a :class:`~ipd_drake.constraints.ManifoldConstraint` over the same joints (e.g. a TSR
  constraint), projected onto with :func:`ipd_drake.constraints.project`, and
* a ``SceneGraphCollisionChecker`` (configuration and edge collision checks).

Every callable validates its input in Python before Drake sees it, because Drake answers some
misuse (a wrong-size or NaN vector) with ``SystemExit``, which ``except Exception`` does not
catch: a wrong shape raises ``ValueError``, a NaN/infinite or out-of-limits configuration is
simply invalid (``False``, or ``None`` from the projection).

Held objects. An object held by the robot (the cup of the pouring and wall scenes) is a model
welded to ``sawyer::right_hand`` by a directive (:func:`weld_directives`,
:func:`held_cup_directives`). Two facts, checked in ``tests/test_primitives.py``:

* MultibodyPlant filters collisions within a welded group, so the cup / ``right_hand`` /
  ``right_l6`` pairs are filtered automatically (no ``collision_filter_group`` needed), while the
  cup against ``right_l5`` and the rest of the arm is checked.
* ``SceneGraphCollisionChecker`` treats a body as part of the robot only when it belongs to one of
  its ``robot_model_instances``. A welded cup in its own model instance that is not listed moves
  with the arm but counts as *environment*, and environment-environment pairs are never checked:
  the cup could pass through the table unnoticed. Build the checker with the cup's instance too
  (``model_instance_names=("sawyer", "cup")``); :func:`make_arm_primitives` refuses a checker
  that leaves such a moving body out (see :func:`unchecked_moving_bodies`).

Adjacent links. Drake filters every parent/child pair joined by a joint and every pair within a
welded group (world-welded environment bodies count as welded to the robot base), nothing else:
``right_l0``/``right_l2`` and other near-adjacent pairs are checked (see
:func:`filtered_robot_pairs`).

The wall scene. ``models/scenes/sawyer_wall.dmd.yaml`` holds the problem "carry the cup upright
from one side of a wall to the other"; :data:`WALL_START_Q` and :data:`WALL_GOAL_Q` are its
endpoints (see their comments).
"""

from __future__ import annotations

import dataclasses
import logging
import math

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.tree import BodyIndex, ModelInstanceIndex
from pydrake.planning import SceneGraphCollisionChecker

from ipd_drake.constraints import ManifoldConstraint, ProjectionOptions, project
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

_logger = logging.getLogger(__name__)

# ----------------------------------------------------------------------------- held objects

#: The cup model: a cylinder, radius :data:`CUP_RADIUS`, height :data:`CUP_HEIGHT`, frame at
#: its centre with z along its axis (mouth toward +z).
CUP_URL = "package://ipd_drake_models/objects/cup.sdf"
#: Cup radius (m).
CUP_RADIUS = 0.04
#: Cup height (m).
CUP_HEIGHT = 0.12
#: Model instance name of the held cup in our scenes.
CUP_MODEL_INSTANCE = "cup"
#: The cup's body and frame name.
CUP_FRAME = "cup"
#: Pose X_EC of the cup frame C in the hand frame E (``right_hand``): a side grasp, the cup's
#: axis along the hand's +x (which points up in the pouring demonstrations, e.g. at
#: POURING_START_Q) and its centre 0.10 m out along the hand's +z (the approach axis, where a
#: gripper's fingers would hold it; no gripper is modelled).
CUP_IN_HAND = RigidTransform(RotationMatrix.MakeYRotation(math.pi / 2), [0.0, 0.0, 0.10])
#: The frame the held cup is welded to.
HAND_FRAME_SCOPED = "sawyer::right_hand"

# ----------------------------------------------------------------------------- wall scene

#: Sawyer + table + a wall splitting the table + the cup welded in the hand.
WALL_SCENE_URL = "package://ipd_drake_models/scenes/sawyer_wall.dmd.yaml"
#: The model instances the wall scene's collision checker must treat as the robot.
WALL_SCENE_ROBOT_INSTANCES = ("sawyer", CUP_MODEL_INSTANCE)
#: Cup centre positions (m, world) of the wall problem: the right and the left table-top
#: regions, 0.40 m either side of the wall, cup bottom 0.075 m above the table top.
WALL_START_CUP_POSITION = np.array([0.75, -0.40, -0.15])
WALL_GOAL_CUP_POSITION = np.array([0.75, 0.40, -0.15])
# The endpoints were found offline by Drake's InverseKinematics (SNOPT): cup frame at the
# position above, cup axis exactly vertical (AngleBetweenVectors(z_cup, z_W) = 0), from random
# seeds; the start is the collision-free solution, the goal the solution seeded with the start's
# j0 negated; among the 23 such pairs with >= 3 cm clearance, this one is among the shortest in
# joint space (0.96 rad, mostly j0) with every joint well inside its limits and a posture like
# the pouring demonstrations' (clearance 3.4 cm each). Cup tilt < 1e-5 rad at both. Their
# straight joint-space edge sweeps the arm through the wall, so the problem needs a real detour
# (over the wall or around its near end). Checked by tests/test_primitives.py.
#: Start of the wall problem (rad): cup upright in the right region (y < 0).
WALL_START_Q = np.array([-0.2870404277028432, 0.48543646767869025, -0.7282648536543789,
                         0.9819948713155413, 0.8296974650481704, -1.091644467611283,
                         -0.9702771945391642])
#: Goal of the wall problem (rad): cup upright in the left region (y > 0).
WALL_GOAL_Q = np.array([0.6629549512610696, 0.4647531416176082, -0.6988942208657887,
                        0.9802600422472927, 0.7336260894064537, -1.1243404191833979,
                        -0.9613718634782316])
WALL_START_Q.flags.writeable = False
WALL_GOAL_Q.flags.writeable = False


def weld_directives(*, name: str, file: str, parent: str, child: str,
                    X_PC: RigidTransform | None = None) -> str:
    """Model-directive YAML items that add a model and weld one of its frames to ``parent``.

    The text is a list of two items (``- add_model`` and ``- add_weld``) without the leading
    ``directives:`` key, to append to a scene's directives text.

    Args:
        name: the new model instance name.
        file: its model file (``package://...`` URL).
        parent: the scoped frame to weld to (e.g. ``sawyer::right_hand``).
        child: the new model's frame, unscoped (e.g. ``cup``).
        X_PC: pose of the child frame in the parent frame; identity when None.
    """
    X_PC = RigidTransform() if X_PC is None else X_PC
    p = X_PC.translation()
    rpy_deg = np.degrees(RollPitchYaw(X_PC.rotation()).vector())
    xyz = ", ".join(repr(float(v)) for v in p)
    rpy = ", ".join(repr(float(v)) for v in rpy_deg)
    return (f"- add_model:\n"
            f"    name: {name}\n"
            f"    file: {file}\n"
            f"- add_weld:\n"
            f"    parent: {parent}\n"
            f"    child: {name}::{child}\n"
            f"    X_PC:\n"
            f"      translation: [{xyz}]\n"
            f"      rotation: !Rpy {{ deg: [{rpy}] }}\n")


def held_cup_directives(*, X_EC: RigidTransform = CUP_IN_HAND, name: str = CUP_MODEL_INSTANCE,
                        hand_frame: str = HAND_FRAME_SCOPED) -> str:
    """Directive items that weld the cup model to the hand (see :func:`weld_directives`).

    Append them to a scene's directives (``scene_text + held_cup_directives()``) and build the
    checker with ``model_instance_names=("sawyer", name)`` so the cup is part of the robot.

    Args:
        X_EC: pose of the cup frame in the hand frame; :data:`CUP_IN_HAND` by default.
        name: the cup's model instance name.
        hand_frame: the scoped frame to weld to.
    """
    return weld_directives(name=name, file=CUP_URL, parent=hand_frame, child=CUP_FRAME,
                           X_PC=X_EC)


# ----------------------------------------------------------------------------- inspection


def unchecked_moving_bodies(checker: SceneGraphCollisionChecker) -> list[str]:
    """Names of bodies that move with the robot's joints but that the checker calls environment.

    Such a body (e.g. a held object in a model instance left out of ``robot_model_instances``)
    is never checked against the environment: an empty list is what a planner needs.
    """
    plant = checker.plant()
    robot_joints = []
    for m in range(plant.num_model_instances()):
        for index in plant.GetJointIndices(ModelInstanceIndex(m)):
            joint = plant.get_joint(index)
            if joint.num_positions() > 0 and checker.IsPartOfRobot(joint.child_body()):
                robot_joints.append(index)
    if not robot_joints:
        return []
    moving = plant.GetBodiesKinematicallyAffectedBy(robot_joints)
    return [plant.get_body(b).scoped_name().get_full() for b in moving
            if not checker.IsPartOfRobot(b)]


def filtered_robot_pairs(checker: SceneGraphCollisionChecker) -> set[tuple[str, str]]:
    """Pairs of bodies (at least one of the robot) whose collisions the checker ignores.

    Each pair is (name_a, name_b) of unscoped body names with body index a < b, from
    ``GetFilteredCollisionMatrix`` (entry 1 = filtered; environment-environment pairs, entry -1,
    are never checked and are left out).
    """
    plant = checker.plant()
    matrix = checker.GetFilteredCollisionMatrix()
    pairs = set()
    n = matrix.shape[0]
    for a in range(n):
        for b in range(a + 1, n):
            if matrix[a, b] == 1:
                pairs.add((plant.get_body(BodyIndex(a)).name(),
                           plant.get_body(BodyIndex(b)).name()))
    return pairs


# ----------------------------------------------------------------------------- primitives


@dataclasses.dataclass
class PrimitiveCounters:
    """How often the callables of an :class:`ArmPrimitives` ran (for benchmarks)."""

    # is_valid_fn calls, and how many of them reached the collision checker.
    config_checks: int = 0
    config_collision_checks: int = 0
    # is_edge_valid_fn calls, and how many reached the collision checker.
    edge_checks: int = 0
    edge_collision_checks: int = 0
    # project_fn calls and their failures (None returned).
    projections: int = 0
    projection_failures: int = 0

    def reset(self) -> None:
        for field in dataclasses.fields(self):
            setattr(self, field.name, 0)


@dataclasses.dataclass
class ArmPrimitives:
    """The planner's callables for an arm (see :func:`ipd_drake.planning.cbirrt.cbirrt`).

    All take and return configurations of the arm joints, shape (nq,) in
    ``kinematics.joint_names`` order (rad); ``distance_fn`` also takes (M, nq) rows. Build with
    :func:`make_arm_primitives`.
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

    def planner_kwargs(self, *, with_sample_fn: bool = True) -> dict:
        """The callables as keyword arguments of ``cbirrt`` (all six), or of
        ``shortcut_smooth`` (``with_sample_fn=False``: it takes no sample_fn)."""
        kwargs = dict(distance_fn=self.distance_fn, steer_fn=self.steer_fn,
                      project_fn=self.project_fn, is_valid_fn=self.is_valid_fn,
                      is_edge_valid_fn=self.is_edge_valid_fn)
        if with_sample_fn:
            kwargs["sample_fn"] = self.sample_fn
        return kwargs


def config_collision_free(checker: SceneGraphCollisionChecker, q: np.ndarray) -> bool:
    """checker.CheckConfigCollisionFree(q), with FCL's numerical failures counted as collision."""
    return _checked(checker.CheckConfigCollisionFree, q)


def _checked(check, *configurations) -> bool:
    """A collision check that counts FCL's numerical GJK/EPA failures as "in collision".

    FCL (inside Drake) can throw "Error with configuration ... validateNearestFeatureOf
    PolytopeBeingEdge(): The origin is outside of the polytope by 6e-16" for capsules in
    near-contact (a known bug, RobotLocomotion/drake#21673). Such a configuration is touching to
    within 1e-15 m, so treating it as invalid is the conservative answer.
    """
    try:
        return bool(check(*configurations))
    except RuntimeError as e:
        if "Error with configuration" not in str(e):
            raise
        _logger.debug(f"collision check failed numerically (counted as collision): {e}")
        return False


def _arm_position_indices(checker: SceneGraphCollisionChecker, joint_names, model_instance):
    plant = checker.plant()
    if not plant.HasModelInstanceNamed(model_instance):
        raise ValueError(f"the checker's plant has no model instance {model_instance!r}")
    instance = plant.GetModelInstanceByName(model_instance)
    indices = []
    for name in joint_names:
        if not plant.HasJointNamed(name, instance):
            raise ValueError(f"the checker's plant has no joint {name!r} in {model_instance!r}")
        joint = plant.GetJointByName(name, instance)
        if joint.num_positions() != 1:
            raise ValueError(f"joint {name!r} is not a 1-DoF joint")
        indices.append(joint.position_start())
    return np.array(indices, dtype=int)


def make_arm_primitives(checker: SceneGraphCollisionChecker, kinematics,
                        constraint: ManifoldConstraint, *, step_size: float,
                        edge_step_size: float | None = None,
                        projection_options: ProjectionOptions | None = None,
                        max_projection_travel: float | None = None,
                        joint_limit_margin: float = 0.0,
                        model_instance: str = "sawyer") -> ArmPrimitives:
    """Builds the planner's callables for an arm on a constraint manifold, among obstacles.

    Args:
        checker: the collision checker of the scene. Its plant holds the arm joints of
            ``kinematics`` (by name, in ``model_instance``); other positions of that plant (if
            any) stay at their default values. Every body that moves with the arm must be part of
            the checker's robot (see :func:`unchecked_moving_bodies`).
        kinematics: a :class:`~ipd_drake.sawyer.SawyerKinematics` (or anything with
            ``joint_names``, ``lower``, ``upper``, ``num_joints``); gives the joint order and
            limits. The constraint evaluates its own kinematics.
        constraint: the manifold over the same joints (``ambient_dim == kinematics.num_joints``).
        step_size: the planner's extension step (rad, L2); sets the default projection travel
            limit.
        edge_step_size: edge interpolation step (rad) set on the checker
            (``checker.set_edge_step_size``, which changes it for every user of the checker);
            None keeps the checker's own.
        projection_options: options of :func:`ipd_drake.constraints.project`; the default
            ``ProjectionOptions()`` when None.
        max_projection_travel: reject a projection that moves farther than this from its input
            (rad, L2; CBiRRT2 rejects far projections, which would give long, off-manifold
            edges). Used when ``projection_options.max_travel`` is infinite; None means
            ``2 * step_size``; ``math.inf`` disables it.
        joint_limit_margin: shrink the joint limits by this much on each side (rad).
        model_instance: the arm's model instance name in the checker's plant.

    Returns:
        An :class:`ArmPrimitives`.

    Raises:
        ValueError: sizes disagree, a name is missing, a step is not positive, or a body that
            moves with the arm is not part of the checker's robot.
    """
    if not (math.isfinite(step_size) and step_size > 0):
        raise ValueError(f"step_size must be a positive number, got {step_size!r}")
    nq = int(kinematics.num_joints)
    if constraint.ambient_dim != nq:
        raise ValueError(f"the constraint is over {constraint.ambient_dim} coordinates, the arm "
                         f"has {nq} joints")
    if edge_step_size is not None:
        if not (math.isfinite(edge_step_size) and edge_step_size > 0):
            raise ValueError(f"edge_step_size must be a positive number, got {edge_step_size!r}")
        checker.set_edge_step_size(float(edge_step_size))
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
    position_indices = _arm_position_indices(checker, kinematics.joint_names, model_instance)
    whole = (plant.num_positions() == nq and np.array_equal(position_indices, np.arange(nq)))
    # The plant's other positions (if any) stay at their defaults.
    q_full = None if whole else plant.GetPositions(plant.CreateDefaultContext()).copy()
    counters = PrimitiveCounters()
    ones = np.ones(nq)
    config_free = checker.CheckConfigCollisionFree
    edge_free = checker.CheckEdgeCollisionFree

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

    def is_valid_fn(q) -> bool:
        q = as_q(q, "q")
        counters.config_checks += 1
        if not usable(q):
            return False
        counters.config_collision_checks += 1
        return _checked(config_free, full(q))

    def is_edge_valid_fn(q1, q2) -> bool:
        q1 = as_q(q1, "q1")
        q2 = as_q(q2, "q2")
        counters.edge_checks += 1
        # The joint-limit box is convex: a straight edge between ends within it stays within.
        if not (usable(q1) and usable(q2)):
            return False
        counters.edge_collision_checks += 1
        return _checked(edge_free, full(q1), full(q2))

    def project_fn(q):
        q = as_q(q, "q")
        counters.projections += 1
        if not math.isfinite(q.dot(ones)) and not np.isfinite(q).all():
            counters.projection_failures += 1
            return None
        result = project(np.clip(q, lower, upper), constraint, options=options, lower=lower,
                         upper=upper)
        if not result.success or not math.isfinite(result.q.dot(ones)):
            counters.projection_failures += 1
            return None
        return result.q

    def sample_fn(rng: np.random.Generator) -> np.ndarray:
        return rng.uniform(lower, upper)

    return ArmPrimitives(sample_fn=sample_fn, distance_fn=euclidean_distance,
                         steer_fn=euclidean_steer, project_fn=project_fn,
                         is_valid_fn=is_valid_fn, is_edge_valid_fn=is_edge_valid_fn,
                         lower=lower, upper=upper, constraint=constraint,
                         projection_options=options,
                         edge_step_size=float(checker.edge_step_size()), counters=counters)
