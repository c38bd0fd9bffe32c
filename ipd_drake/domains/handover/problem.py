"""The hand-over (paper Domain IV) as an SMPP problem: who holds the cup, who moves, per segment.

The planning state is the 16 coordinates of :mod:`ipd_drake.domains.handover.scene` (arm 1,
the base, arm 2). Constraints depend on the **phase of the task**, not on the set alone, so this
problem implements :class:`~ipd_drake.sequencing.problem.SmppProblem` itself:

* **Who holds the cup** is a function of the sequence prefix (:func:`holders_along`): arm 1
  from the start until a set containing 2 (transfer A) is left, then the tray until a set
  containing 3 (transfer B) is left, then arm 2. For the demonstrated sequence
  ``(1) -> (1,2) -> (1) -> (1,3) -> (1)`` the holders are arm 1, arm 1, tray, tray, arm 2.
* **Who moves** in a segment (:func:`moving_groups`), by holder and set:

  ========  ==================  ==============================  ==========================
  holder    set                 moving                          why
  ========  ==================  ==============================  ==========================
  arm 1     any                 arm 1, base                     the carry to region A and
                                                                the set-down; arm 2 waits
  tray      without 3           arm 1, base, arm 2              arm 1 retracts from the cup
                                                                (its wrist hangs 25 mm from
                                                                it), the base carries the
                                                                cup around the wall, arm 2
                                                                comes down to it
  tray      with 3              base, arm 2                     the grasp; arm 1 waits
  arm 2     any                 arm 2                           the lift to table 2; the
                                                                base and arm 1 wait
  ========  ==================  ==============================  ==========================

  The planner samples, steers and projects only the moving coordinates: samples get the fixed
  coordinates of the segment's start from the sequencer, and the projection is over a
  :class:`~ipd_drake.manifolds.constraints.MovingCoordinatesConstraint` (fixed columns of the
  Jacobian zeroed, so they stay bitwise unchanged).
* **Scenes.** Each holder has its scene variant (the cup welded to it), with its own
  ``SceneGraphCollisionChecker`` (robot: the three robots and the cup) and
  :class:`~ipd_drake.omega.robot.RobotOmegaOptimizer`; a segment is planned and checked in its
  holder's variant. A **transition point** ends one segment and starts the next, so it must be
  valid for both holders: at a hand-over (arm 1 -> tray, tray -> arm 2) its program and checks
  run in the transfer variant that holds both copies of the cup
  (:func:`~ipd_drake.domains.handover.scene.scene_text`), its constraint is the union of the
  two sets with "upright" on both holders, and the sequencer checks it in both segments'
  scenes. The program moves the coordinates that move in the segment the point ends (the others
  are the previous point's), over the residuals of both sets, with minimum-distance collision
  avoidance and the keyframe term (the program of :mod:`ipd_drake.omega.robot`).
* **Omega trust region.** The keyframe term keeps an OO point near its candidate, but when the
  candidate's neighbourhood is infeasible NLopt's SLSQP occasionally lands on another IK
  branch of an arm (a flipped wrist, 1.6-4 rad away in one joint), and two points of one
  transfer set in different branches cannot be joined on its thin manifold (the grasp stays in
  a 4 cm box): over 40 trials' points the deviation from the candidate was at most 0.4 rad
  except in three, and exactly those trials' segments failed. An OO point that moved more than
  ``omega_max_move`` (1 rad or m) is rejected and the next candidate is tried. CO, uninformed
  by definition, has no such bound.
* **Metric.** Joint-space L2 over the coordinates with the base's metres weighted by
  ``base_metric_weight`` (10 by default: 1 cm of the base counts as 0.1 rad of a joint; the
  fixed coordinates are equal within a segment, so it is the weighted L2 over the moving
  ones). With plain L2 (rad and m mixed, Drake's default distance) the arms' 6 rad ranges
  dominate the nearest-neighbour search and the trees explore the base's plane, where the
  narrow passage around the wall is, hardly at all: segment 2 (16 moving coordinates) with
  uniform sampling needed 1100-5400 CBiRRT2 iterations over 6 seeds at weight 1, 1100-4500 at
  2, 180-440 at 10 and 170-470 at 20 (``scripts/bench_handover.py`` times the whole trial).
  Path lengths in the trial rows are unweighted (rad and m).
"""

import contextlib
import dataclasses
import functools
import logging
import math
from collections.abc import Sequence

import numpy as np
from pydrake.geometry import Cylinder
from pydrake.multibody.tree import BodyIndex

from ipd_drake.checks import check_fields, check_number
from ipd_drake.domains.handover.constraints import (
    CONSTRAINT_IDS,
    DOMAIN_NAME,
    HandoverConstraints,
    HandoverConstraintsConfig,
)
from ipd_drake.domains.handover.scene import (
    ARM_1,
    ARM_2,
    BASE,
    CONFIGURATION_NAMES,
    COORDINATE_GROUPS,
    CUP_INSTANCE,
    HANDOVER_SCENE_URL,
    HOLDER_FRAMES,
    JOINTS,
    NEXT_CUP_INSTANCE,
    NQ,
    ROUTE,
    TRAY,
    X_HOLDER_CUP,
    checker_model_instances,
    group_mask,
    scene_text,
    variant_holders,
)
from ipd_drake.manifolds.constraints import ManifoldConstraint, MovingCoordinatesConstraint
from ipd_drake.manifolds.projection import ProjectionOptions, project
from ipd_drake.omega.points import IntersectionMethod, IntersectionPoint, OmegaOptions
from ipd_drake.omega.robot import RobotOmegaOptimizer
from ipd_drake.planning.segment import SegmentCallables
from ipd_drake.robots.held_objects import CUP_HEIGHT, CUP_RADIUS
from ipd_drake.robots.kinematics import FrameKinematics
from ipd_drake.robots.primitives import make_primitives
from ipd_drake.robots.scenes import build_robot_diagram, make_collision_checker
from ipd_drake.sequencing.problem import ConstraintSet, Segment, within_constraint
from ipd_drake.trajectories.validate import ValidationOptions

_logger = logging.getLogger(__name__)

#: The re-validation's collision resolution (ValidationOptions.collision_step).
VALIDATION_COLLISION_STEP = ValidationOptions().collision_step

#: The scene variants a plan of the demonstrated sequence uses: each holder, each hand-over.
VARIANTS = ((ARM_1,), (TRAY,), (ARM_2,), (ARM_1, TRAY), (TRAY, ARM_2))
#: The collision checkers' group of the cup at a plan's own hold (:meth:`HandoverProblem.
#: cup_held_as`).
HELD_CUP_GROUP = "cup_as_held"

__all__ = ["DOMAIN_NAME", "HandoverProblem", "HandoverProblemConfig", "bare_kinematics",
           "demonstration_rules", "holders_along", "moving_groups"]


@functools.cache
def _bare_scene() -> tuple:
    robot = build_robot_diagram(scene=HANDOVER_SCENE_URL)
    return robot, FrameKinematics(robot.plant(), JOINTS)


def bare_kinematics() -> FrameKinematics:
    """FrameKinematics over the 16 coordinates of the workcell without the cup, one per process
    (for checks and inspection, not for planning: share it within one thread only)."""
    return _bare_scene()[1]


def demonstration_rules():
    """What a hand-over demonstration must be: 16 coordinates within the position limits
    (+-0.1), constraint ids 1-3, at least one annotated tick."""
    from ipd_drake.lfd.validation import DemonstrationRules

    kinematics = bare_kinematics()
    return DemonstrationRules(domain=DOMAIN_NAME, nq=NQ, configuration_names=CONFIGURATION_NAMES,
                              constraint_ids=CONSTRAINT_IDS,
                              lower=tuple(float(v) for v in kinematics.lower),
                              upper=tuple(float(v) for v in kinematics.upper),
                              coordinate_groups=COORDINATE_GROUPS)


def holders_along(sequence: Sequence[Sequence[int]]) -> list[str]:
    """The cup's holder in each segment of ``sequence`` (see the module docstring)."""
    holder = ARM_1
    out = []
    for i, ids in enumerate(sequence):
        out.append(holder)
        if i + 1 < len(sequence):
            nxt = sequence[i + 1]
            if holder == ARM_1 and 2 in ids and 2 not in nxt:
                holder = TRAY
            elif holder == TRAY and 3 in ids and 3 not in nxt:
                holder = ARM_2
    return out


def moving_groups(holder: str, ids: Sequence[int]) -> tuple[str, ...]:
    """The robots that move in a segment of set ``ids`` while ``holder`` holds the cup."""
    if holder == ARM_1:
        return (ARM_1, BASE)
    if holder == TRAY:
        return (BASE, ARM_2) if 3 in ids else (ARM_1, BASE, ARM_2)
    if holder == ARM_2:
        return (ARM_2,)
    raise ValueError(f"unknown cup holder {holder!r}")


@dataclasses.dataclass
class HandoverProblemConfig:
    """The hand-over problem: constraint definitions, planner primitives, Omega program."""

    # Constraint definitions (strict tolerance by default).
    constraints: HandoverConstraintsConfig = dataclasses.field(
        default_factory=HandoverConstraintsConfig)
    # The planner's extension step (mixed metric: rad and weighted m); sets the projection's
    # travel limit (2 steps). The segment planner's own step is SequencingOptions.planner.
    step_size: float = 0.35
    # Edge collision-check resolution (rad and m, spaced by edge_metric): the
    # re-validation's collision_step, as in pouring, so that an edge the planner accepts is one
    # the timed trajectory's check accepts.
    edge_step_size: float = VALIDATION_COLLISION_STEP
    # The search's coarser edge resolution (rad and m, spaced by edge_metric; None: the
    # search checks at edge_step_size too), as pouring's search_edge_step_size_rad: CBiRRT2's
    # steps and connections are checked this coarsely, and densification checks every edge
    # of the path that leaves the planner at edge_step_size.
    search_edge_step_size: float | None = 0.05
    # How edges are cut into checked points by edge_step_size: "max" (no coordinate moves
    # more than that between two checks, the re-validation's own rule, fewer points) or
    # "checker" (Drake's L2 over the 16 coordinates).
    edge_metric: str = "max"
    # Weight of the base's coordinates in the planner's metric (per m; 1 = plain L2; see the
    # module docstring for why 10).
    base_metric_weight: float = 10.0
    # Minimum signed distance (m) in the Omega program. 5 mm: the Sawyer's conservative
    # capsules keep l0/l2 and l4/l6 only 5-20 mm apart in many natural postures.
    omega_collision_bound_m: float = 0.005
    # Segments are planned on bands narrowed by this margin (rad for tilts, m for boxes and
    # regions), so straight edges between waypoints on a band's boundary stay inside the real
    # band; intersection points and metrics use the real constraints.
    planning_margin: float = 0.002
    # An OO point whose moving coordinates moved farther than this from its keyframe candidate
    # (largest |q_i - q_kf,i|, rad or m) is rejected and the next candidate tried: see the
    # module docstring ("Omega trust region"). inf disables it.
    omega_max_move: float = 1.0
    # Clearance (m) the planner keeps between each robot (with the cup its holder holds) and
    # the scene and between two robots (the collision checkers' padding; within one robot no
    # padding: the Sawyer's capsules keep l0/l2 and l4/l6 only 5-20 mm apart). The timed
    # trajectory is a curve through the waypoints, checked at other points than the
    # planner's edges: without a margin it grazed the T-wall with the base or the cup spot
    # with arm 2's wrist by 0.1-7 mm in 9 of 20 OO trials. Below the Omega program's minimum
    # distance (omega_collision_bound_m), so intersection points keep it. The re-validation
    # checks the true geometry (:meth:`HandoverProblem.true_geometry`).
    collision_padding_m: float = 0.003

    def validate(self) -> None:
        """Raises ValueError naming the first invalid field."""
        self.constraints.validate()
        check_fields(self, positive=("step_size", "edge_step_size", "base_metric_weight"))
        if self.search_edge_step_size is not None:
            check_number("search_edge_step_size", self.search_edge_step_size, lowest=0.0,
                         strict_low=True)
        check_number("collision_padding_m", self.collision_padding_m, lowest=0.0)
        check_number("omega_max_move", self.omega_max_move, lowest=0.0, strict_low=True,
                     finite=False)  # inf disables the trust region
        # The transfer box is 12 mm high.
        check_number("planning_margin", self.planning_margin, lowest=0.0, highest=0.005,
                     strict_high=True)
        if self.omega_collision_bound_m is not None:
            check_number("omega_collision_bound_m", self.omega_collision_bound_m)


class HandoverVariant:
    """One scene variant (the cup on one holder, or on the two of a hand-over): its checker,
    kinematics, constraints and Omega program."""

    def __init__(self, holders, config: HandoverProblemConfig):
        self.holders = variant_holders(holders)
        self.scene_text = scene_text(self.holders)
        robot = build_robot_diagram(scene_text=self.scene_text)
        self.checker = make_collision_checker(
            robot, model_instance_names=checker_model_instances(self.holders),
            edge_step_size=config.edge_step_size)
        self.plant = self.checker.plant()
        self.padding = _clearance_padding(self.checker, self.holders, config.collision_padding_m)
        self.checker.SetPaddingMatrix(self.padding)
        self.kinematics = FrameKinematics(self.plant, JOINTS)
        self.constraints = HandoverConstraints(self.kinematics, config.constraints)
        narrowed = config.constraints.narrowed(config.planning_margin)
        self.planning_constraints = HandoverConstraints(self.kinematics, narrowed)
        holders_now = self.holders
        self.omega = RobotOmegaOptimizer(
            kinematics=self.kinematics, scene_text=self.scene_text, checker=self.checker,
            constraint_for_set=lambda ids: self.constraints.constraint(ids, holders_now),
            collision_bound_m=config.omega_collision_bound_m)

    def cup_pose(self, q: np.ndarray, *, instance: str = "cup"):
        """The world pose X_WC of the variant's cup ``instance`` at q (16,)."""
        return self.kinematics.frame_pose(f"{instance}::cup", q)


def _clearance_padding(checker, holders, padding_m: float) -> np.ndarray:
    """The checker's padding matrix with ``padding_m`` between every robot body and the
    environment and between bodies of two different robots (a cup counts as its holder's:
    the tray's as the base's), none within one robot."""
    plant = checker.plant()
    owner = {CUP_INSTANCE if k == 0 else NEXT_CUP_INSTANCE: (BASE if h == TRAY else h)
             for k, h in enumerate(holders)}
    n = plant.num_bodies()
    group = []
    for i in range(n):
        body = plant.get_body(BodyIndex(i))
        name = plant.GetModelInstanceName(body.model_instance())
        group.append(owner.get(name, name) if checker.IsPartOfRobot(body) else None)
    matrix = np.array(checker.GetPaddingMatrix(), dtype=float)
    for i in range(n):
        for j in range(n):
            if i != j and (group[i] is not None or group[j] is not None) and group[i] != group[j]:
                matrix[i, j] = padding_m
    return matrix


def _weighted_metric(weights: np.ndarray):
    w = np.asarray(weights, dtype=float)

    def distance_fn(q: np.ndarray, Q: np.ndarray) -> np.ndarray:
        diff = (Q - q) * w
        return np.sqrt(np.einsum("ij,ij->i", diff, diff))

    def steer_fn(q_from: np.ndarray, q_to: np.ndarray, step: float) -> np.ndarray:
        diff = q_to - q_from
        d = math.sqrt(float(((diff * w) ** 2).sum()))
        if d <= step:
            return q_to
        return q_from + (step / d) * diff

    return distance_fn, steer_fn


class HandoverProblem:
    """The hand-over's SMPP (:class:`~ipd_drake.sequencing.problem.SmppProblem`), see module.

    Attributes:
        config: the problem's configuration.
        start: (16,) the start configuration (:data:`~ipd_drake.domains.handover.scene.ROUTE`).
        lower, upper: (16,) position limits.
    """

    nq = NQ

    def __init__(self, config: HandoverProblemConfig | None = None):
        self.config = config or HandoverProblemConfig()
        self.config.validate()
        self._variants: dict[tuple[str, ...], HandoverVariant] = {}
        for holders in VARIANTS:  # built up front: planning times then hold planning only
            self.variant(holders)
        first = self.variant((ARM_1,))
        self.lower = np.array(first.kinematics.lower, dtype=float)
        self.upper = np.array(first.kinematics.upper, dtype=float)
        self.start = np.array(ROUTE["start"], dtype=float)
        weights = np.ones(NQ)
        weights[group_mask(BASE)] = self.config.base_metric_weight
        self.metric_weights = weights
        self._distance_fn, self._steer_fn = _weighted_metric(weights)
        self._segments: dict[tuple, Segment] = {}

    # ------------------------------------------------------------------ scene variants
    def variant(self, holders) -> HandoverVariant:
        """The scene variant of ``holders`` (built on first use)."""
        key = variant_holders(holders)
        if key not in self._variants:
            self._variants[key] = HandoverVariant(key, self.config)
        return self._variants[key]

    def holders(self, sequence: Sequence[Sequence[int]]) -> list[str]:
        return holders_along(sequence)

    def moving(self, sequence: Sequence[Sequence[int]], index: int) -> np.ndarray:
        """(16,) bool: the coordinates that move in segment ``index``."""
        holder = self.holders(sequence)[index]
        return group_mask(*moving_groups(holder, sequence[index]))

    def transition_holders(self, sequence, index: int) -> tuple[str, ...]:
        """The holder(s) at the point between segments ``index`` and ``index + 1``."""
        holders = self.holders(sequence)
        a, b = holders[index], holders[index + 1]
        return (a,) if a == b else (a, b)

    # ------------------------------------------------------------------ SmppProblem
    def segment(self, sequence: Sequence[ConstraintSet], index: int) -> Segment:
        sequence = [tuple(s) for s in sequence]
        ids = tuple(sequence[index])
        holder = self.holders(sequence)[index]
        moving = self.moving(sequence, index)
        key = (holder, ids, moving.tobytes())
        if key not in self._segments:
            v = self.variant((holder,))
            constraint = v.constraints.constraint(ids, (holder,))
            planning = v.planning_constraints.constraint(ids, (holder,))
            restricted = MovingCoordinatesConstraint(planning, moving)
            primitives = make_primitives(v.checker, v.kinematics, restricted,
                                         step_size=self.config.step_size,
                                         edge_metric=self.config.edge_metric,
                                         search_edge_step_size=self.config.search_edge_step_size)
            callables = SegmentCallables(
                sample_fn=primitives.sample_fn, distance_fn=self._distance_fn,
                steer_fn=self._steer_fn, project_fn=primitives.project_fn,
                is_valid_fn=primitives.is_valid_fn,
                is_edge_valid_fn=primitives.is_edge_valid_fn,
                search_edge_valid_fn=primitives.search_edge_valid_fn, constraint=restricted,
                lower=primitives.lower, upper=primitives.upper,
                within_fn=within_constraint(constraint))
            self._segments[key] = Segment(index, ids, constraint, planning, callables, moving)
        return dataclasses.replace(self._segments[key], index=index)

    def transition_point(self, sequence: Sequence[ConstraintSet], index: int,
                         candidate: np.ndarray, *, previous: np.ndarray,
                         method: IntersectionMethod | str,
                         options: OmegaOptions) -> IntersectionPoint:
        sequence = [tuple(s) for s in sequence]
        holders = self.transition_holders(sequence, index)
        ids = tuple(sorted(set(sequence[index]) | set(sequence[index + 1])))
        v = self.variant(holders)
        moving = self.moving(sequence, index)
        constraint = v.constraints.constraint(ids, holders)
        start = candidate
        if len(holders) == 2 and IntersectionMethod.parse(method) is IntersectionMethod.OO:
            start = self._on_coincidence(candidate, constraint, moving)
        point = v.omega.intersection_point(ids, start, method=method, options=options,
                                           constraint=constraint, moving=moving)
        if start is not candidate:
            point = dataclasses.replace(point, candidate=np.asarray(candidate, dtype=float))
        if point.success and IntersectionMethod.parse(method) is IntersectionMethod.OO:
            moved = float(np.abs(point.q - point.candidate)[moving].max())
            if moved > self.config.omega_max_move:
                point = dataclasses.replace(
                    point, success=False,
                    reason=f"moved {moved:.2f} from the keyframe candidate (more than "
                           f"omega_max_move = {self.config.omega_max_move:g})")
        return point

    def _on_coincidence(self, candidate: np.ndarray, constraint: ManifoldConstraint,
                        moving: np.ndarray) -> np.ndarray:
        """A hand-over's OO candidate projected onto its set over the moving coordinates
        (the candidate itself when that fails): the Omega program then starts on the grasp
        coincidence's five equality rows, which SLSQP from the keyframe candidate itself often
        did not reach within its iterations (7 of 12 random candidates near the route's
        hand-overs, against 0 of 16 from the projected ones)."""
        result = project(np.clip(candidate, self.lower, self.upper),
                         MovingCoordinatesConstraint(constraint, moving),
                         options=ProjectionOptions(max_iterations=100), lower=self.lower,
                         upper=self.upper)
        return result.q if result.success else candidate

    def sample_uniform(self, rng: np.random.Generator) -> np.ndarray:
        return rng.uniform(self.lower, self.upper)

    # ------------------------------------------------------------------ helpers
    def constraint_for_segment(self, sequence: Sequence[ConstraintSet],
                               index: int) -> ManifoldConstraint:
        """Segment ``index``'s constraint (its holder's), e.g. for A2F and inspection."""
        sequence = [tuple(s) for s in sequence]
        holder = self.holders(sequence)[index]
        return self.variant((holder,)).constraints.constraint(sequence[index], (holder,))

    def is_valid(self, q: np.ndarray, holders) -> bool:
        """Inside the limits and collision-free with the cup on ``holders``."""
        return self.variant(holders).omega.is_valid(q)

    def cup_pose(self, q: np.ndarray, holder: str, holds: dict | None = None):
        """X_WC of the cup held by ``holder`` at q: at the holder's nominal hold, or at
        ``holds[holder]`` (:meth:`cup_holds`)."""
        if holds is None:
            return self.variant((holder,)).cup_pose(q)
        return self.holder_frame_pose(holder, q).multiply(holds[holder])

    def holder_frame_pose(self, holder: str, q: np.ndarray):
        """X_WH of the frame ``holder`` holds the cup by (a hand, or the tray's cup spot)."""
        return self.variant((holder,)).kinematics.frame_pose(HOLDER_FRAMES[holder], q)

    def cup_holds(self, sequence: Sequence[ConstraintSet],
                  points: Sequence[np.ndarray]) -> dict:
        """Per holder of a plan, the pose X_HC of the cup in its holder frame H.

        The first holder holds the cup at its nominal grasp; each next holder takes it **where
        it is** at the hand-over point (``points[i]``, the point between segments i and i+1):
        X_HC = X_WH(q)^-1 X_WC(q), the previous holder's cup pose. So the cup does not move in
        the world when its holder changes. A hand-over point of the OO program puts it on the
        new holder's nominal hold (the grasp coincidence,
        :mod:`~ipd_drake.domains.handover.constraints`), so these holds are the nominal ones
        to its tolerance (CO's too); a KF point (not on the sets) or a problem with the
        coincidence off may leave it anywhere in the 4 cm transfer box.
        """
        holders = self.holders(sequence)
        holds = {holders[0]: X_HOLDER_CUP[holders[0]]}
        for i, q in enumerate(points[:len(holders) - 1]):
            before, after = holders[i], holders[i + 1]
            if before != after and after not in holds:
                X_WC = self.cup_pose(q, before, holds)
                holds[after] = self.holder_frame_pose(after, q).inverse().multiply(X_WC)
        return holds

    @contextlib.contextmanager
    def true_geometry(self):
        """Within the block, every variant's collision checker has no padding (what a timed
        trajectory is re-validated with: the real geometry, not the planner's clearance)."""
        try:
            for v in self._variants.values():
                v.checker.SetPaddingMatrix(np.zeros_like(v.padding))
            self._geometry_changed()
            yield
        finally:
            for v in self._variants.values():
                v.checker.SetPaddingMatrix(v.padding)
            self._geometry_changed()

    def _geometry_changed(self) -> None:
        """The checkers' geometry changed: the segments' callables forget the verdicts they
        remember (:mod:`ipd_drake.robots.primitives`, known configurations), so that neither a
        re-validation reuses the planner's verdicts nor a later plan the re-validation's."""
        for segment in self._segments.values():
            segment.callables.is_valid_fn.forget()

    @contextlib.contextmanager
    def cup_held_as(self, holds: dict):
        """Within the block, each holder's collision checker also has the cup at
        ``holds[holder]`` (a cylinder added to the holder's body, group
        :data:`HELD_CUP_GROUP`): segments' validity callables then check the cup where a plan
        holds it, beside the variant's nominal copy (both must clear the scene)."""
        added = []
        try:
            for holder, X_HC in holds.items():
                if X_HC.IsNearlyEqualTo(X_HOLDER_CUP[holder], 1e-12):
                    continue
                v = self.variant((holder,))
                instance, name = HOLDER_FRAMES[holder].split("::")
                frame = v.plant.GetFrameByName(name, v.plant.GetModelInstanceByName(instance))
                X_BC = frame.GetFixedPoseInBodyFrame().multiply(X_HC)
                v.checker.AddCollisionShapeToBody(HELD_CUP_GROUP, frame.body(),
                                                  Cylinder(CUP_RADIUS, CUP_HEIGHT), X_BC)
                added.append(v)
            self._geometry_changed()
            yield
        finally:
            for v in added:
                v.checker.RemoveAllAddedCollisionShapes(HELD_CUP_GROUP)
            self._geometry_changed()

    # ------------------------------------------------------------------ feature map
    def to_features(self, Q: np.ndarray) -> np.ndarray:
        """Keyframe features are the coordinates themselves (rad and m; KDE bandwidth in
        those units: 0.15 rad per joint, 0.15 m for the base)."""
        return np.asarray(Q, dtype=float)

    def from_features(self, F: np.ndarray) -> np.ndarray:
        return np.clip(np.asarray(F, dtype=float), self.lower, self.upper)

    # ------------------------------------------------------------------ goal
    def goal_from_demonstrations(self, final_configurations: np.ndarray,
                                 sequence: Sequence[ConstraintSet]) -> np.ndarray:
        """The demonstrated final configuration, made valid on the last set.

        Candidates are the mean final configuration, then each final configuration; each is
        projected onto the last set over the coordinates that move in the last segment
        (:class:`~ipd_drake.manifolds.constraints.MovingCoordinatesConstraint`) and, when not
        collision-free with the last holder, refined by the Omega program. The first valid one
        is the goal. The sequencer replaces its fixed coordinates by the last intersection
        point's, so only its moving part (arm 2 for the demonstrated sequence) matters.
        """
        finals = np.atleast_2d(np.asarray(final_configurations, dtype=float))
        if finals.shape[1] != NQ or not np.isfinite(finals).all():
            raise ValueError(f"final configurations must be finite (N, {NQ}); got shape "
                             f"{finals.shape}")
        sequence = [tuple(s) for s in sequence]
        last = len(sequence) - 1
        holder = self.holders(sequence)[last]
        moving = self.moving(sequence, last)
        v = self.variant((holder,))
        constraint = v.constraints.constraint(sequence[last], (holder,))
        restricted = MovingCoordinatesConstraint(constraint, moving)
        options = ProjectionOptions(max_iterations=100)
        for candidate in [finals.mean(axis=0), *finals]:
            q = np.clip(candidate, self.lower, self.upper)
            result = project(q, restricted, options=options, lower=self.lower, upper=self.upper)
            if result.success and v.omega.is_valid(result.q):
                return result.q
            if constraint.codim:
                point = v.omega.intersection_point(sequence[last], q, method="OO",
                                                   options=OmegaOptions(), constraint=constraint,
                                                   moving=moving)
                if point.success:
                    _logger.info("goal: the demonstrated final configuration is not valid; "
                                 "using the nearest valid point on the last set")
                    return point.q
        raise ValueError(f"none of the demonstrations' final configurations can be made valid "
                         f"on the last constraint set {sequence[last]}")
