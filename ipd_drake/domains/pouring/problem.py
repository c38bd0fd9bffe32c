"""The pouring task (paper Domain III) as an SMPP problem for IPD-Relaxation.

The Sawyer holds a cup in the pouring workcell (optionally with the narrow-gap obstacle). The
planning state is the seven arm joints (rad). Constraint sets are combinations of 1 upright,
2 centred over the receptacle and 3 height (:mod:`ipd_drake.domains.pouring.constraints`), with
their intended world-frame meaning. The start is the authors' start configuration; the goal
(an argument of the planner, not part of the problem) is the demonstrated pour pose
(:meth:`PouringProblem.goal_from_demonstrations`).
"""

import dataclasses
import logging
from collections.abc import Sequence

import numpy as np

from ipd_drake.domains.pouring.constraints import PouringConstraints, PouringConstraintsConfig
from ipd_drake.domains.pouring.scene import POURING_START_Q, ROBOT_MODEL_INSTANCES, scene_url
from ipd_drake.manifolds.constraints import ManifoldConstraint, Unconstrained
from ipd_drake.omega.points import IntersectionMethod, IntersectionPoint, OmegaOptions
from ipd_drake.omega.robot import RobotOmegaOptimizer
from ipd_drake.robots import sawyer
from ipd_drake.robots.primitives import PlannerPrimitives, make_primitives
from ipd_drake.robots.scenes import build_robot_diagram, make_collision_checker
from ipd_drake.sequencing.problem import SetProblem

_logger = logging.getLogger(__name__)

DOMAIN_NAME = "pouring"


@dataclasses.dataclass
class PouringProblemConfig:
    """The pouring problem: scene, constraint definitions, planner primitives."""

    # With the narrow-gap collision object (the paper's "collision object" condition).
    obstacle: bool = False
    # Constraint definitions; the planner-side preset with the strict tolerance by default.
    constraints: PouringConstraintsConfig = dataclasses.field(
        default_factory=PouringConstraintsConfig.planner_side)
    # The planner's extension step (rad, joint-space L2); the paper's q-step is 0.35.
    step_size_rad: float = 0.35
    # Edge collision-check resolution (rad).
    edge_step_size_rad: float = sawyer.EDGE_STEP_SIZE_RAD
    # Omega Optimization formulation: "hard" (constraints exact to tolerance) or "groove".
    omega_formulation: str = "hard"
    # Minimum signed distance (m) in the Omega program.
    omega_collision_bound_m: float = 0.01
    # Segments are planned on bands narrowed by this margin (rad for the tilt, m for centring
    # and height), so the straight edges between waypoints on a band's boundary stay within
    # the real band; intersection points and metrics use the real constraints.
    planning_margin: float = 0.005

    @property
    def scene_url(self) -> str:
        return scene_url(self.obstacle)


class PouringProblem(SetProblem):
    """The pouring arm's SMPP: a :class:`~ipd_drake.sequencing.problem.SetProblem` over the
    seven joints."""

    nq = 7

    def __init__(self, config: PouringProblemConfig | None = None):
        self.config = config or PouringProblemConfig()
        c = self.config
        robot = build_robot_diagram(scene=c.scene_url)
        self.checker = make_collision_checker(
            robot, model_instance_names=ROBOT_MODEL_INSTANCES,
            edge_step_size=c.edge_step_size_rad)
        self.kinematics = sawyer.SawyerKinematics(self.checker.plant())
        self.constraints = PouringConstraints(self.kinematics, c.constraints)
        m = float(c.planning_margin)
        narrowed = dataclasses.replace(
            c.constraints, tilt_bound_rad=c.constraints.tilt_bound_rad - m,
            centring_bound_m=c.constraints.centring_bound_m - m,
            min_height_m=c.constraints.min_height_m + m)
        narrowed.validate()
        self.planning_constraints = PouringConstraints(self.kinematics, narrowed)
        self.omega = RobotOmegaOptimizer(
            kinematics=self.kinematics, constraint_for_set=self.constraints.constraint_for_set,
            scene=c.scene_url, checker=self.checker,
            collision_bound_m=c.omega_collision_bound_m, formulation=c.omega_formulation)
        self.lower = np.array(self.kinematics.lower, dtype=float)
        self.upper = np.array(self.kinematics.upper, dtype=float)
        self.start = np.array(POURING_START_Q, dtype=float)
        self._free = self._make_primitives(Unconstrained(self.nq))
        self._primitives: dict[int, PlannerPrimitives] = {}

    def _make_primitives(self, constraint: ManifoldConstraint) -> PlannerPrimitives:
        return make_primitives(self.checker, self.kinematics, constraint,
                               step_size=self.config.step_size_rad)

    def primitives_for(self, constraint: ManifoldConstraint) -> PlannerPrimitives:
        key = id(constraint)
        if key not in self._primitives:
            self._primitives[key] = self._make_primitives(constraint)
        return self._primitives[key]

    # ------------------------------------------------------------------ SetProblem
    def constraint_for_set(self, ids: Sequence[int]) -> ManifoldConstraint:
        return self.constraints.constraint_for_set(tuple(ids))

    def planning_constraint_for_set(self, ids: Sequence[int]) -> ManifoldConstraint:
        """The set's constraint with its bands narrowed by ``planning_margin`` (segments)."""
        return self.planning_constraints.constraint_for_set(tuple(ids))

    def sample_uniform(self, rng: np.random.Generator) -> np.ndarray:
        return rng.uniform(self.lower, self.upper)

    def distance(self, q: np.ndarray, Q: np.ndarray) -> np.ndarray:
        return self._free.distance_fn(q, Q)

    def steer(self, q_from: np.ndarray, q_to: np.ndarray, step: float) -> np.ndarray:
        return self._free.steer_fn(q_from, q_to, step)

    def project(self, q: np.ndarray, constraint: ManifoldConstraint) -> np.ndarray | None:
        if constraint.codim == 0:
            return q
        return self.primitives_for(constraint).project_fn(q)

    def is_valid(self, q: np.ndarray) -> bool:
        return self._free.is_valid_fn(q)

    def is_edge_valid(self, q1: np.ndarray, q2: np.ndarray) -> bool:
        return self._free.is_edge_valid_fn(q1, q2)

    def intersection_point(self, ids: Sequence[int], candidate: np.ndarray, *,
                           method: IntersectionMethod | str,
                           options: OmegaOptions) -> IntersectionPoint:
        return self.omega.intersection_point(ids, candidate, method=method, options=options)

    # ------------------------------------------------------------------ feature map
    def to_features(self, Q: np.ndarray) -> np.ndarray:
        """Keyframe features are the joint angles themselves (rad; KDE bandwidth in rad)."""
        return np.asarray(Q, dtype=float)

    def from_features(self, F: np.ndarray) -> np.ndarray:
        return np.clip(np.asarray(F, dtype=float), self.lower, self.upper)

    # ------------------------------------------------------------------ goal
    def goal_from_demonstrations(self, final_configurations: np.ndarray,
                                 final_set: Sequence[int]) -> np.ndarray:
        """The demonstrated pour pose, made valid on the final constraint set.

        Candidates are the mean final configuration, then each final configuration; each is
        projected onto the final set and, when that is not collision-free (a demonstrator's
        pose may touch the scene's boxes in our model), refined by the Omega program (nearest
        valid point on the set, with the minimum-distance constraint). The first valid one is
        the goal.
        """
        finals = np.atleast_2d(np.asarray(final_configurations, dtype=float))
        if finals.shape[1] != self.nq or not np.isfinite(finals).all():
            raise ValueError(f"final configurations must be finite (N, {self.nq}) joint "
                             f"angles; got shape {finals.shape}")
        final_set = tuple(final_set)
        constraint = self.constraint_for_set(final_set)
        for candidate in [finals.mean(axis=0), *finals]:
            q = np.clip(candidate, self.lower, self.upper)
            projected = self.project(q, constraint) if constraint.codim else q
            if projected is not None and self.is_valid(projected):
                return projected
            if constraint.codim:
                point = self.omega.intersection_point(final_set, q, method="OO",
                                                      options=OmegaOptions())
                if point.success and self.is_valid(point.q):
                    _logger.info(f"goal: the demonstrated pour pose collides; using the "
                                 f"nearest valid point on {final_set}")
                    return point.q
        raise ValueError(f"none of the demonstrations' final configurations can be made "
                         f"valid on the final constraint set {final_set}")
