"""Omega Optimization on implicit manifolds: intersection points for the Sawyer pouring domain.

The arm counterpart of :func:`ipd_drake.intersection.planar_intersection_point` (the paper's
appendix "Omega Optimization in Domain III"). A candidate q_kf (7 joint angles, rad) drawn from
the transition keyframe's distribution is refined by a Drake ``MathematicalProgram`` over the
seven joints into a point of the intersection of two neighbouring constraint sets that is inside
the joint limits and collision-free. Same three methods as the planar domain
(:class:`~ipd_drake.intersection.IntersectionMethod`):

* **OO**: the program below, with the keyframe term.
* **CO**: the same program without the keyframe term, started from an uninformed candidate
  (draw it with :meth:`ArmOmegaOptimizer.uniform_candidate`: uniform in the joint limits).
* **KF**: the raw candidate, unchanged (no optimisation); ``success`` then only says that it is
  a usable planner root (inside the joint limits and collision-free), not that it is on the set.

Two formulations (``formulation=``):

``"hard"`` (default)::

    min_q   w_kf * K(q, q_kf) + mu * |q - q_0|^2
    s.t.    every residual row of the set within epsilon_scale * its tolerance
            q_lower <= q <= q_upper                        (joint limits)
            signed distance of every checked pair >= collision_bound_m

  with q_0 the initial guess (the candidate clipped into the limits), mu a tiny proximal weight
  (``OmegaOptions.proximal_weight``) that pins the arm's redundancy and breaks ties the way a
  local solver started at q_0 would, and K the keyframe term (``keyframe_space=``):

  * ``"joint"`` (default): |q - q_kf|^2 (rad^2), a C++ ``QuadraticCost``. The keyframe
    distribution lives in joint space (a KDE over the 7 joint angles), the planner's metric
    and the paper's path length are joint-space, and the candidate fixes the elbow, which a pose
    does not: the closest point of the set in joint space is the natural "stay near the
    demonstration" point, and it is the cheapest term to evaluate.
  * ``"task"``: the paper's choice of distances, as Drake's C++ ``PositionCost`` and
    ``OrientationCost`` on ``right_hand``: |p_WE(q) - p_WE(q_kf)|^2 (m^2) + 2 (1 - cos theta)
    (~theta^2, rad^2) with theta the angle between R_WE(q) and R_WE(q_kf).
  * ``"both"``: the sum.

  CO sets w_kf = 0. ``OmegaOptions.intersection_weight`` is not used (membership is hard).

``"groove"``: the authors' soft program (PANOC in their Rust code; here the selected solver)::

    min_q   w1 GL(|r_pos(q)|; c1) + w2 GL(|r_ang(q)|; c2)
          + w3 GL(|p_WE(q) - p_WE(q_kf)|; c3) + w4 GL(theta(q, q_kf); c4) + mu |q - q_0|^2
    s.t.    joint limits; minimum distance >= collision_bound_m
    GL(x; c) = -exp(-x^2 / (2 c^2)) + f x^2

  with r_pos the set's position residual rows (m), r_ang its angle rows (rad) and the paper's
  (w, c) = (5, 0.3), (5, 0.5), (1, 0.1), (1, 0.1), f = 10 (:class:`GrooveParameters`; the
  intersection terms are scaled by ``OmegaOptions.intersection_weight`` and the keyframe terms
  by ``OmegaOptions.keyframe_weight``, both 1 by default). CO drops the keyframe terms. The
  gradient is hand-written (GL is smooth in x^2, so no norm singularities); the authors used
  finite differences. Their collision-free test came after the optimisation; we also keep the
  minimum-distance constraint in the program (``collision_bound_m=None`` removes it from both
  formulations). A soft program leaves residuals of the order of centimetres: judge it with
  the paper's acceptance, ``acceptance_tolerance=PAPER_ACCEPTANCE`` (0.075 m or rad per row).

**Set constraints, two back ends** (``constraint_backend=``). ``"python"``: the set's analytic
residual :meth:`~ipd_drake.domains.pouring.PouringConstraints.constraint_for_set` as one Drake
constraint with its hand-written Jacobian (:func:`~ipd_drake.optimization.with_gradient`),
bounds |r_i| <= epsilon_scale * tol_i. ``"auto"`` (default): each constraint that has an exact
Drake equivalent is expressed with it, the others with the Python residual:

* upright, ``upright_model="cone"``: tilt(q) <= bound + eps * tol is exactly
  ``AngleBetweenVectorsConstraint(world z, cup axis a_E in right_hand, 0, bound + eps * tol)``
  (PouringConstraints defines the tilt as that angle);
* centred, ``centring_shape="box"``, and height: the TSR residuals are the distances of world
  x, y, z of right_hand's origin past their bands, so |r| <= eps * tol is exactly a
  ``PositionConstraint`` on p_WE with the bands widened by eps * tol (one constraint for both).

The "rpy_box" upright model and the "disc" centring shape stay in Python. The equivalence is
checked in ``tests/test_omega_arm.py`` (same residuals at random configurations), the speed in
``scripts/bench_omega_solvers.py``: on the 45 transition ticks of the real demonstrations, OO
with NLopt took a median 0.9 ms with "auto" against 6.4 ms with "python" (same 45/45
successes). The C++ constraints avoid a Python call per evaluation and are smooth, where the
clipped residual's gradient jumps at the band edge and vanishes inside it. (NLopt in Drake 1.51
returns NaN for a constraint row with both bounds infinite, so the free rows of the
PositionConstraint get +-100 m instead.)

**Collision constraint.** ``MinimumDistanceLowerBoundConstraint`` on a plant context of a
RobotDiagram of our own built from the scene (the collision checker owns its diagram): every
geometry pair that MultibodyPlant does not filter, i.e. arm and cup against the environment
and the arm's and cup's non-adjacent self pairs; the cup/right_hand/right_l6 pairs (one welded
group) and environment pairs (all welded to the world) are filtered by the plant. Pairs farther
than ``collision_bound_m + influence_distance_offset_m`` do not enter.

**Acceptance** (``success``): the returned point is inside the joint limits, collision-free by
a ``SceneGraphCollisionChecker`` (robot = "sawyer" and "cup") and within the acceptance
tolerance of the set: every |r_i| <= tol_i, the constraints' own tolerance (strict:
:data:`~ipd_drake.domains.pouring.STRICT_TOLERANCE` with the default config) unless
``acceptance_tolerance`` gives an absolute bound (m / rad) per row. The solver's own status
does not decide, these independent checks do; it is named in ``reason`` when the point is
rejected. NLopt's SLSQP occasionally ends in a NaN solution with the minimum-distance
constraint (seen from far starts, i.e. CO); the program is then re-solved in two stages,
without that constraint from q_0 and with it from the first stage's point (and if that is NaN
again, the first stage's point goes to the checks).

Not thread-safe (shared plant contexts and pose caches): one optimizer per thread or process.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from collections.abc import Iterable, Sequence

import numpy as np
from pydrake.math import RotationMatrix
from pydrake.multibody.inverse_kinematics import (
    AngleBetweenVectorsConstraint,
    MinimumDistanceLowerBoundConstraint,
    OrientationCost,
    PositionConstraint,
    PositionCost,
)
from pydrake.solvers import MathematicalProgram

from ipd_drake import sawyer
from ipd_drake.constraints import normalized_violation
from ipd_drake.domains.pouring import (
    HorizontalDiscResidual,
    PouringConstraints,
    TiltConeResidual,
)
from ipd_drake.intersection import IntersectionMethod, IntersectionPoint, OmegaOptions
from ipd_drake.optimization import SOLVER_NAMES, make_solver, with_gradient
from ipd_drake.primitives import config_collision_free
from ipd_drake.tsr_constraint import TsrResidual

_logger = logging.getLogger(__name__)

#: Program formulations.
FORMULATIONS = ("hard", "groove")
#: Where the hard formulation measures the distance to the keyframe candidate.
KEYFRAME_SPACES = ("joint", "task", "both")
#: How the set constraints enter the program.
CONSTRAINT_BACKENDS = ("auto", "python")
#: The authors' acceptance of an optimised point: within this of the intersection (m / rad).
PAPER_ACCEPTANCE = 0.075
#: Default lower bound of the signed distance in the program (m).
DEFAULT_COLLISION_BOUND_M = 0.01
#: Default influence-distance offset of the minimum-distance constraint (m).
DEFAULT_INFLUENCE_OFFSET_M = 0.05
#: The pouring scene without the optional obstacle.
POURING_SCENE_URL = "package://ipd_drake_models/scenes/pouring.dmd.yaml"
#: The pouring scene with the narrow-gap obstacle.
POURING_OBSTACLE_SCENE_URL = "package://ipd_drake_models/scenes/pouring_obstacle.dmd.yaml"
#: Model instances that move with the arm in the pouring scenes (the cup is welded to the hand).
ROBOT_MODEL_INSTANCES = ("sawyer", "cup")
# A returned q may leave the joint limits by this much (rad) and is then clipped; farther is a
# failure. NLopt and IPOPT keep bounds exactly, SNOPT to its feasibility tolerance.
_LIMITS_SLACK_RAD = 1e-6
# Bound (m) standing in for "unbounded" on a free row of the PositionConstraint (the arm reaches
# ~1.3 m).
_FREE_POSITION_M = 100.0


@dataclasses.dataclass
class GrooveParameters:
    """Weights and widths of the groove-loss terms (defaults: the authors' values).

    GL(x; c) = -exp(-x^2 / (2 c^2)) + f x^2; each term is weight * GL(distance; c).
    """

    # TSR position error |r_pos| (m): weight and width c.
    tsr_position_weight: float = 5.0
    tsr_position_c: float = 0.3
    # TSR orientation error |r_ang| (rad).
    tsr_orientation_weight: float = 5.0
    tsr_orientation_c: float = 0.5
    # Distance of right_hand's origin to the candidate's (m).
    keyframe_position_weight: float = 1.0
    keyframe_position_c: float = 0.1
    # Rotation angle between right_hand's orientation and the candidate's (rad).
    keyframe_orientation_weight: float = 1.0
    keyframe_orientation_c: float = 0.1
    # Weight f of the quadratic part (per unit squared).
    f: float = 10.0


def groove_loss(x_squared: float, c: float, f: float) -> tuple[float, float]:
    """GL as a function of s = x^2, and dGL/ds: (-exp(-s / (2 c^2)) + f s, e / (2 c^2) + f)."""
    e = math.exp(-x_squared / (2.0 * c * c))
    return -e + f * x_squared, e / (2.0 * c * c) + f


def available_solvers() -> list[str]:
    """The names of :data:`~ipd_drake.optimization.SOLVER_NAMES` usable in this Drake build."""
    from ipd_drake.optimization import SolverConfig
    names = []
    for name in SOLVER_NAMES:
        try:
            make_solver(SolverConfig(name=name))
        except RuntimeError:
            continue
        names.append(name)
    return names


def _row_is_position(residual) -> list[bool]:
    """Per residual row: True for a position row (m), False for an angle row (rad)."""
    if isinstance(residual, TsrResidual):
        return [i < 3 for i in residual.rows]
    if isinstance(residual, TiltConeResidual):
        return [False]
    if isinstance(residual, HorizontalDiscResidual):
        return [True]
    raise TypeError(f"cannot tell position from angle rows of {residual!r}")


@dataclasses.dataclass
class _SetProgramParts:
    """The cached, candidate-independent pieces of one constraint set's program."""

    # Drake constraint objects over the 7 joints (exact equivalents of some residuals).
    native: list
    # (evaluator, lower, upper) of the residuals kept in Python.
    python: list
    # Names of the residual ids handled natively / in Python (for logs and tests).
    native_ids: tuple[int, ...]
    python_ids: tuple[int, ...]


class ArmOmegaOptimizer:
    """Omega Optimization (OO), its CO control and the KF baseline for the pouring arm.

    See the module docstring for the programs. Build once per scene and constraint model, then
    call :meth:`intersection_point` per candidate (a few milliseconds with NLopt).

    Attributes:
        constraints: the pouring constraints (their kinematics give the joint limits).
        lower, upper: (7,) joint limits (rad).
        checker: the SceneGraphCollisionChecker of the final collision check.
        collision_bound_m: signed-distance lower bound in the program (None: no constraint).
    """

    def __init__(self, scene_url: str, constraints: PouringConstraints, *,
                 collision_bound_m: float | None = DEFAULT_COLLISION_BOUND_M,
                 influence_distance_offset_m: float = DEFAULT_INFLUENCE_OFFSET_M,
                 formulation: str = "hard", keyframe_space: str = "joint",
                 acceptance_tolerance: float | None = None,
                 groove: GrooveParameters | None = None, constraint_backend: str = "auto",
                 robot_model_instances: Sequence[str] = ROBOT_MODEL_INSTANCES,
                 checker=None):
        """Builds the program's plant, its minimum-distance constraint and the checker.

        Args:
            scene_url: the scene directives (``package://`` URL or path), e.g.
                :data:`POURING_SCENE_URL`; all bodies but the arm must be welded.
            constraints: the pouring constraints; their kinematics must describe the same arm
                (same right_hand pose as the scene's at every q; checked at one q).
            collision_bound_m: minimum signed distance (m) of every checked pair in the
                program; None leaves collision to the final check only.
            influence_distance_offset_m: pairs farther than bound + this (m) are ignored by
                the minimum-distance constraint (Drake's ``influence_distance_offset``).
            formulation: default formulation, "hard" or "groove" (per call overridable).
            keyframe_space: keyframe term of the hard formulation: "joint", "task", "both".
            acceptance_tolerance: absolute bound (m / rad) on every residual row for success;
                None = each row's own tolerance (strict with the default constraints).
            groove: groove-loss parameters; the paper's when None.
            constraint_backend: "auto" (Drake's C++ constraints where exactly equivalent) or
                "python" (the analytic residual for every constraint).
            robot_model_instances: model instances of the robot for the collision checker
                (those absent from the scene are skipped; "sawyer" must be present).
            checker: an existing SceneGraphCollisionChecker of the same scene to reuse for the
                final check (built from ``scene_url`` when None).

        Raises:
            ValueError: a bad option, a plant with other positions than the 7 arm joints,
                or kinematics that disagree with the scene.
        """
        _check_choice("formulation", formulation, FORMULATIONS)
        _check_choice("keyframe_space", keyframe_space, KEYFRAME_SPACES)
        _check_choice("constraint_backend", constraint_backend, CONSTRAINT_BACKENDS)
        if collision_bound_m is not None and not math.isfinite(collision_bound_m):
            raise ValueError(f"collision_bound_m must be finite or None, got {collision_bound_m!r}")
        if not (math.isfinite(influence_distance_offset_m) and influence_distance_offset_m > 0):
            raise ValueError("influence_distance_offset_m must be positive, "
                             f"got {influence_distance_offset_m!r}")
        if acceptance_tolerance is not None and not (acceptance_tolerance > 0):
            raise ValueError(f"acceptance_tolerance must be positive or None, "
                             f"got {acceptance_tolerance!r}")
        self.constraints = constraints
        self.kinematics = constraints.kinematics
        self.lower = np.array(self.kinematics.lower, dtype=float)
        self.upper = np.array(self.kinematics.upper, dtype=float)
        self.formulation = formulation
        self.keyframe_space = keyframe_space
        self.acceptance_tolerance = acceptance_tolerance
        self.groove = groove or GrooveParameters()
        self.constraint_backend = constraint_backend
        self.collision_bound_m = None if collision_bound_m is None else float(collision_bound_m)
        self.scene_url = str(scene_url)

        # The program's own diagram: plant context for the C++ constraints and costs.
        self._diagram = sawyer.build_robot_diagram(scene=scene_url)
        self._plant = self._diagram.plant()
        self._diagram_context = self._diagram.CreateDefaultContext()
        self._plant_context = self._plant.GetMyMutableContextFromRoot(self._diagram_context)
        self._check_plant_layout()
        instance = self._plant.GetModelInstanceByName(sawyer.DEFAULT_MODEL_INSTANCE)
        self._frame_W = self._plant.world_frame()
        self._frame_E = self._plant.GetFrameByName(sawyer.END_EFFECTOR_FRAME, instance)
        self._check_kinematics_agree()
        self._min_distance = None
        if self.collision_bound_m is not None:
            self._min_distance = MinimumDistanceLowerBoundConstraint(
                self._plant, self.collision_bound_m, self._plant_context, None,
                float(influence_distance_offset_m))

        if checker is None:
            checker_diagram = sawyer.build_robot_diagram(scene=scene_url)
            plant = checker_diagram.plant()
            names = tuple(n for n in robot_model_instances if plant.HasModelInstanceNamed(n))
            if sawyer.DEFAULT_MODEL_INSTANCE not in names:
                raise ValueError(f"scene {scene_url!r} has no model instance "
                                 f"{sawyer.DEFAULT_MODEL_INSTANCE!r}")
            checker = sawyer.make_collision_checker(checker_diagram, model_instance_names=names)
        self.checker = checker
        self._parts: dict[tuple[tuple[int, ...], float], _SetProgramParts] = {}
        self._row_kinds: dict[tuple[int, ...], tuple[np.ndarray, np.ndarray]] = {}

    # ------------------------------------------------------------------ construction checks
    def _check_plant_layout(self) -> None:
        plant = self._plant
        if plant.num_positions() != 7:
            raise ValueError(f"the scene's plant has {plant.num_positions()} positions; the "
                             "program needs exactly the 7 arm joints (weld every other body)")
        instance = plant.GetModelInstanceByName(sawyer.DEFAULT_MODEL_INSTANCE)
        for i, name in enumerate(self.kinematics.joint_names):
            if plant.GetJointByName(name, instance).position_start() != i:
                raise ValueError(f"joint {name!r} is not position {i} of the scene's plant")

    def _check_kinematics_agree(self) -> None:
        q = np.clip(sawyer.POURING_START_Q, self.lower, self.upper)
        self._plant.SetPositions(self._plant_context, q)
        X_scene = self._plant.CalcRelativeTransform(self._plant_context, self._frame_W,
                                                    self._frame_E).GetAsMatrix4()
        X_constraints = self.kinematics.X_WE(q).GetAsMatrix4()
        if not np.allclose(X_scene, X_constraints, atol=1e-9):
            raise ValueError("the constraints' kinematics and the scene disagree on the pose of "
                             f"{sawyer.END_EFFECTOR_FRAME}")

    # ------------------------------------------------------------------ program pieces
    def set_parts(self, ids: Iterable[int], epsilon_scale: float) -> _SetProgramParts:
        """The set constraints of ``ids`` for the hard formulation (cached per ids and eps)."""
        ids = self._ids(ids)
        key = (ids, float(epsilon_scale))
        if key in self._parts:
            return self._parts[key]
        c = self.constraints.config
        eps_pos = epsilon_scale * c.position_tolerance_m
        eps_ang = epsilon_scale * c.angle_tolerance_rad
        native, python, native_ids, python_ids = [], [], [], []
        use_native = self.constraint_backend == "auto"
        if 1 in ids and use_native and c.upright_model == "cone":
            native.append(AngleBetweenVectorsConstraint(
                self._plant, self._frame_W, np.array([0.0, 0.0, 1.0]), self._frame_E,
                np.asarray(self.constraints.cup_axis_E, dtype=float), 0.0,
                c.tilt_bound_rad + eps_ang, self._plant_context))
            native_ids.append(1)
        # Free rows get a bound far outside the arm's reach: NLopt (Drake 1.51) returns NaN for a
        # constraint row whose bounds are both infinite.
        lo = np.full(3, -_FREE_POSITION_M)
        hi = np.full(3, _FREE_POSITION_M)
        positional = False
        if 2 in ids and use_native and c.centring_shape == "box":
            centre = np.asarray(c.receptacle_xy_m, dtype=float)
            lo[:2] = centre - c.centring_bound_m - eps_pos
            hi[:2] = centre + c.centring_bound_m + eps_pos
            positional = True
            native_ids.append(2)
        if 3 in ids and use_native:
            lo[2] = c.min_height_m - eps_pos
            positional = True
            native_ids.append(3)
        if positional:
            native.append(PositionConstraint(self._plant, self._frame_W, lo, hi, self._frame_E,
                                             np.zeros(3), self._plant_context))
        rest = tuple(i for i in ids if i not in native_ids)
        if rest:
            constraint = self.constraints.constraint_for_set(rest)
            bound = epsilon_scale * np.asarray(constraint.tolerance, dtype=float)
            python.append((with_gradient(constraint.value_and_jacobian), -bound, bound))
            python_ids.extend(rest)
        parts = _SetProgramParts(native, python, tuple(sorted(native_ids)), tuple(python_ids))
        self._parts[key] = parts
        return parts

    def _kinds(self, ids: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
        """Index arrays of the position rows and angle rows of the set's stacked residual."""
        if ids not in self._row_kinds:
            flags = [f for i in ids for f in _row_is_position(self.constraints.residuals[i])]
            flags = np.array(flags, dtype=bool)
            self._row_kinds[ids] = (np.flatnonzero(flags), np.flatnonzero(~flags))
        return self._row_kinds[ids]

    def _ids(self, ids: Iterable[int]) -> tuple[int, ...]:
        try:
            ids = tuple(sorted(set(int(i) for i in ids)))
        except (TypeError, ValueError):
            raise ValueError(f"constraint ids must be integers, got {ids!r}") from None
        self.constraints.label(ids)  # raises ValueError for an unknown id
        return ids

    def groove_objective(self, ids: Iterable[int], keyframe: np.ndarray | None,
                         options: OmegaOptions | None = None):
        """The groove-loss objective of the set: fn(q (7,)) -> (value (1,), gradient (1, 7)).

        ``keyframe=None`` drops the keyframe terms (CO). The proximal term is not included.
        """
        ids = self._ids(ids)
        options = options or OmegaOptions()
        g = self.groove
        kin = self.kinematics
        full = self.constraints.constraint_for_set(ids)
        pos_rows, ang_rows = self._kinds(ids)
        w_int = options.intersection_weight
        w_pos, w_ang = w_int * g.tsr_position_weight, w_int * g.tsr_orientation_weight
        terms_kf = keyframe is not None and options.keyframe_weight > 0
        if terms_kf:
            X_kf = kin.X_WE(kin.validate(keyframe))
            p_kf = X_kf.translation().copy()
            R_kf_T = X_kf.rotation().matrix().T.copy()
            w_kp = options.keyframe_weight * g.keyframe_position_weight
            w_kr = options.keyframe_weight * g.keyframe_orientation_weight
        f = g.f

        def fn(q):
            value = 0.0
            grad = np.zeros(7)
            if full.codim:
                r, J = full.value_and_jacobian(q)
                for rows, w, c in ((pos_rows, w_pos, g.tsr_position_c),
                                   (ang_rows, w_ang, g.tsr_orientation_c)):
                    if len(rows) and w:
                        rr = r[rows]
                        gl, dgl = groove_loss(float(rr @ rr), c, f)
                        value += w * gl
                        grad += (2.0 * w * dgl) * (rr @ J[rows])
            if terms_kf:
                X, Jv = kin.pose_and_jacobian(q)
                dp = X.translation() - p_kf
                gl, dgl = groove_loss(float(dp @ dp), g.keyframe_position_c, f)
                value += w_kp * gl
                grad += (2.0 * w_kp * dgl) * (dp @ Jv[3:])
                # Rotation vector phi (in W) of R_WE R_kf^T: d(theta^2)/dt = 2 phi . w_WE.
                angle_axis = RotationMatrix(X.rotation().matrix() @ R_kf_T).ToAngleAxis()
                phi = angle_axis.angle() * angle_axis.axis()
                gl, dgl = groove_loss(float(phi @ phi), g.keyframe_orientation_c, f)
                value += w_kr * gl
                grad += (2.0 * w_kr * dgl) * (phi @ Jv[:3])
            return np.array([value]), grad[None, :]

        return fn

    def build_program(self, ids: Iterable[int], candidate: np.ndarray, *,
                      method: IntersectionMethod | str = IntersectionMethod.OO,
                      options: OmegaOptions | None = None, formulation: str | None = None,
                      collision: bool = True):
        """The Omega program of ``ids`` for a candidate: (prog, q variables, initial guess).

        Exposed for inspection and tests; :meth:`intersection_point` builds and solves it.
        ``collision=False`` leaves the minimum-distance constraint out.
        """
        method = IntersectionMethod.parse(method)
        options = options or OmegaOptions()
        formulation = formulation or self.formulation
        _check_choice("formulation", formulation, FORMULATIONS)
        ids = self._ids(ids)
        candidate = self.kinematics.validate(candidate)
        q0 = np.clip(candidate, self.lower, self.upper)
        keyframe = candidate if method is IntersectionMethod.OO else None
        prog = MathematicalProgram()
        q = prog.NewContinuousVariables(7, "q")
        prog.AddBoundingBoxConstraint(self.lower, self.upper, q)
        if collision and self._min_distance is not None:
            prog.AddConstraint(self._min_distance, q)
        if formulation == "hard":
            parts = self.set_parts(ids, options.epsilon_scale)
            for constraint in parts.native:
                prog.AddConstraint(constraint, q)
            for evaluator, lo, hi in parts.python:
                prog.AddConstraint(evaluator, lo, hi, q, description="set residual")
            if keyframe is not None and options.keyframe_weight > 0:
                w = float(options.keyframe_weight)
                if self.keyframe_space in ("joint", "both"):
                    prog.AddQuadraticErrorCost(w, keyframe, q)
                if self.keyframe_space in ("task", "both"):
                    X_kf = self.kinematics.X_WE(keyframe)
                    prog.AddCost(PositionCost(self._plant, self._frame_W, X_kf.translation(),
                                              self._frame_E, np.zeros(3), w * np.eye(3),
                                              self._plant_context), q)
                    prog.AddCost(OrientationCost(self._plant, self._frame_W, X_kf.rotation(),
                                                 self._frame_E, RotationMatrix(), 2.0 * w,
                                                 self._plant_context), q)
        else:
            prog.AddCost(with_gradient(self.groove_objective(ids, keyframe, options), scalar=True),
                         q, description="groove loss")
        if options.proximal_weight > 0:
            prog.AddQuadraticErrorCost(float(options.proximal_weight), q0, q)
        return prog, q, q0

    # ------------------------------------------------------------------ public API
    def collision_candidate_pairs(self) -> set[tuple[str, str]]:
        """Body-name pairs ("instance::body", sorted) whose distance the program constrains.

        The pairs SceneGraph reports as collision candidates after the plant's filters, i.e.
        what ``MinimumDistanceLowerBoundConstraint`` measures (when within its influence).
        """
        scene_graph = self._diagram.scene_graph()
        inspector = scene_graph.model_inspector()
        pairs = set()
        for a, b in inspector.GetCollisionCandidates():
            names = []
            for geometry in (a, b):
                body = self._plant.GetBodyFromFrameId(inspector.GetFrameId(geometry))
                instance = self._plant.GetModelInstanceName(body.model_instance())
                names.append(f"{instance}::{body.name()}")
            pairs.add(tuple(sorted(names)))
        return pairs

    def uniform_candidate(self, rng: np.random.Generator) -> np.ndarray:
        """An uninformed candidate for CO: uniform in the joint limits, (7,) rad."""
        return rng.uniform(self.lower, self.upper)

    def within_acceptance(self, ids: Iterable[int], q: np.ndarray) -> bool:
        """True when every residual row of the set at q is within the acceptance tolerance."""
        full = self.constraints.constraint_for_set(self._ids(ids))
        if full.codim == 0:
            return True
        r = np.abs(full.value(self.kinematics.validate(q)))
        bound = (full.tolerance if self.acceptance_tolerance is None
                 else self.acceptance_tolerance)
        return bool(np.all(r <= bound))

    def is_valid(self, q: np.ndarray) -> bool:
        """Inside the joint limits and collision-free (the checker ignores limits)."""
        q = self.kinematics.validate(q)
        return bool(self.kinematics.within_limits(q)
                    and config_collision_free(self.checker, q))

    def intersection_point(self, ids: Iterable[int], candidate: np.ndarray, *,
                           method: IntersectionMethod | str,
                           options: OmegaOptions | None = None,
                           formulation: str | None = None) -> IntersectionPoint:
        """Turns a candidate into an intersection point of the set ``ids``.

        Args:
            ids: the union of the two neighbouring constraint sets, e.g. (1, 3).
            candidate: (7,) rad: the keyframe sample (KF, OO) or an uninformed sample (CO).
            method: "KF", "CO" or "OO".
            options: weights, epsilon_scale (hard formulation), proximal weight and solver;
                ``OmegaOptions()`` when None.
            formulation: "hard" or "groove"; the optimizer's default when None.

        Returns:
            An IntersectionPoint: ``q`` the optimised point (the candidate for KF, and on a
            failure), ``violation`` max_i |r_i| / tol_i at q, ``cost`` the program's optimal
            cost, ``solve_time_s`` the time from building the program to the final checks,
            and on failure a ``reason`` (solver status, residual, limits or collision).

        Raises:
            ValueError: unknown method, formulation, solver name or constraint id; a
                candidate that is not 7 finite numbers.
            RuntimeError: the selected solver is not available in this Drake build.
        """
        method = IntersectionMethod.parse(method)
        options = options or OmegaOptions()
        formulation = formulation or self.formulation
        _check_choice("formulation", formulation, FORMULATIONS)
        if str(options.solver.name).lower() not in SOLVER_NAMES:
            raise ValueError(f"unknown solver '{options.solver.name}'; choose one of "
                             f"{', '.join(SOLVER_NAMES)}")
        ids = self._ids(ids)
        candidate = self.kinematics.validate(candidate).copy()
        full = self.constraints.constraint_for_set(ids)
        t0 = time.perf_counter()
        if method is IntersectionMethod.KF:
            in_limits = self.kinematics.within_limits(candidate)
            free = config_collision_free(self.checker, candidate)
            reason = "" if in_limits and free else (
                "outside the joint limits" if not in_limits else "in collision")
            return IntersectionPoint(in_limits and free, candidate.copy(), method.value, ids,
                                     candidate, violation=normalized_violation(full, candidate),
                                     solve_time_s=time.perf_counter() - t0, reason=reason)
        solver, solver_options = make_solver(options.solver)
        prog, q, q0 = self.build_program(ids, candidate, method=method, options=options,
                                         formulation=formulation)
        try:
            result = solver.Solve(prog, q0, solver_options)
        except RuntimeError as e:
            # FCL's GJK/EPA can fail numerically in near-contact (RobotLocomotion/drake#21673)
            # inside the minimum-distance constraint: this candidate fails, the caller goes on.
            if "Error with configuration" not in str(e):
                raise
            return IntersectionPoint(False, candidate.copy(), method.value, ids, candidate,
                                     violation=normalized_violation(full, candidate),
                                     solve_time_s=time.perf_counter() - t0,
                                     reason="collision query failed numerically (FCL)")
        x = np.asarray(result.GetSolution(q), dtype=float)
        if not np.isfinite(x).all() and self._min_distance is not None:
            # NLopt's SLSQP sometimes ends in NaN with the minimum-distance constraint (from far
            # starts, CO mostly). Recover in two stages: without that constraint from q0, then
            # with it from the first stage's point.
            _logger.debug(f"{method.value} {formulation} {ids}: non-finite solution, retrying")
            prog1, q1, _ = self.build_program(ids, candidate, method=method, options=options,
                                              formulation=formulation, collision=False)
            first = solver.Solve(prog1, q0, solver_options)
            x1 = np.asarray(first.GetSolution(q1), dtype=float)
            if np.isfinite(x1).all():
                x1 = np.clip(x1, self.lower, self.upper)
                second = solver.Solve(prog, x1, solver_options)
                x2 = np.asarray(second.GetSolution(q), dtype=float)
                # Still NaN: keep the first stage's point (the final checks judge it).
                result, x = (second, x2) if np.isfinite(x2).all() else (first, x1)
        status = str(result.get_solution_result()).replace("SolutionResult.", "")
        cost = float(result.get_optimal_cost())
        reason = ""
        if not np.isfinite(x).all():
            x, reason = candidate.copy(), f"solver {status}: non-finite solution"
        elif (np.any(x < self.lower - _LIMITS_SLACK_RAD)
              or np.any(x > self.upper + _LIMITS_SLACK_RAD)):
            reason = f"solver {status}: outside the joint limits"
        else:
            x = np.clip(x, self.lower, self.upper)
        violation = normalized_violation(full, x) if np.isfinite(x).all() else math.inf
        if not reason and not self.within_acceptance(ids, x):
            reason = (f"solver {status}: not within the acceptance tolerance of {ids} "
                      f"(max |r_i| / tol_i = {violation:.3g})")
        if not reason and not config_collision_free(self.checker, x):
            reason = f"solver {status}: in collision"
        elapsed = time.perf_counter() - t0
        if reason:
            _logger.debug(f"{method.value} {formulation} {ids}: {reason}")
        return IntersectionPoint(not reason, x, method.value, ids, candidate, cost=cost,
                                 violation=violation, solve_time_s=elapsed, reason=reason)


def near_intersection_candidates(
        optimizer: ArmOmegaOptimizer, ids_sequence: Sequence[Sequence[int]], count: int,
        rng: np.random.Generator, *, noise_rad: float = 0.1, max_attempts: int = 200,
) -> list[tuple[tuple[int, ...], np.ndarray, np.ndarray]]:
    """Synthetic keyframe-like candidates: perturbed projections of random configurations.

    For each set (cycling through ``ids_sequence``), a configuration uniform in the joint limits
    is projected onto the set (damped least squares inside the limits, the constraints'
    tolerance); a collision-free projection q_on is perturbed by N(0, noise_rad^2) per joint
    and clipped into the limits to give the candidate. Used where the real demonstrations are
    absent (benchmark) and in tests.

    Args:
        optimizer: supplies the constraints, limits and collision checker.
        ids_sequence: the sets, e.g. ``[(1,), (1, 3), (1, 2, 3), (1, 2)]``.
        count: number of candidates.
        rng: the random source.
        noise_rad: standard deviation of the perturbation per joint (rad).
        max_attempts: projections tried per candidate before giving up on it.

    Returns:
        Up to ``count`` tuples (ids, candidate (7,), the on-set configuration (7,)).
    """
    from ipd_drake.constraints import ProjectionOptions, project

    out = []
    projection = ProjectionOptions(max_iterations=100, tolerance_scale=0.5)
    for k in range(count):
        ids = optimizer._ids(ids_sequence[k % len(ids_sequence)])
        constraint = optimizer.constraints.constraint_for_set(ids)
        for _ in range(max_attempts):
            q0 = optimizer.uniform_candidate(rng)
            result = project(q0, constraint, options=projection, lower=optimizer.lower,
                             upper=optimizer.upper)
            if result.success and optimizer.is_valid(result.q):
                noise = rng.normal(0.0, noise_rad, size=7)
                candidate = np.clip(result.q + noise, optimizer.lower, optimizer.upper)
                out.append((ids, candidate, result.q.copy()))
                break
    return out


def _check_choice(name: str, value: str, choices: Sequence[str]) -> None:
    if value not in choices:
        raise ValueError(f"unknown {name} {value!r}; choose one of {', '.join(choices)}")
