"""Omega Optimization on implicit manifolds, for any robots of one plant.

The implicit-manifold counterpart of the planar program (the paper's appendix "Omega
Optimization in Domain III", used by Domain IV "for each manipulator"). A candidate q_kf (the
planning coordinates: seven joint angles of an arm, or two arms and a mobile base) drawn from
the transition keyframe's distribution is refined by a Drake ``MathematicalProgram`` over the
plant's positions into a point of the intersection of two neighbouring constraint sets that is
inside the position limits and collision-free. The set's constraint comes in as residual rows
(:mod:`ipd_drake.manifolds.pose`): a :class:`~ipd_drake.manifolds.pose.FrameConstraint` or a
stack of them, of any frames, absolute or relative; nothing here knows a domain. Same three
methods as the planar domain (:class:`~ipd_drake.omega.points.IntersectionMethod`):

* **OO**: the program below, with the keyframe term.
* **CO**: the same program without the keyframe term, started from an uninformed candidate
  (draw it with :meth:`RobotOmegaOptimizer.uniform_candidate`: uniform in the limits).
* **KF**: the raw candidate, unchanged (no optimisation); ``success`` then only says that it is
  a usable planner root (inside the limits and collision-free), not that it is on the set.

Coordinates that do not move (``moving=`` mask: e.g. the arm that waits while the other arm and
the base act) are fixed at the candidate's values by equal bounds.

Two formulations (``formulation=``):

``"hard"`` (default)::

    min_q   w_kf * K(q, q_kf) + mu * |q - q_0|^2
    s.t.    every residual row of the set within epsilon_scale * its tolerance
            q_lower <= q <= q_upper                        (position limits)
            signed distance of every checked pair >= collision_bound_m

  with q_0 the initial guess (the candidate clipped into the limits), mu a tiny proximal weight
  (``OmegaOptions.proximal_weight``) that pins a redundant robot and breaks ties the way a
  local solver started at q_0 would, and K the keyframe term (``keyframe_space=``):

  * ``"joint"`` (default): |q - q_kf|^2, a C++ ``QuadraticCost``. The keyframe distribution
    lives in configuration space (a KDE over the joint positions), the planner's metric and the
    paper's path length are joint-space, and the candidate fixes an arm's elbow, which a pose
    does not: the closest point of the set in joint space is the natural "stay near the
    demonstration" point, and it is the cheapest term to evaluate.
  * ``"task"``: the paper's choice of distances, as Drake's C++ ``PositionCost`` and
    ``OrientationCost`` on a task frame (an arm's ``right_hand``): |p_WE(q) - p_WE(q_kf)|^2
    (m^2) + 2 (1 - cos theta) (~theta^2, rad^2) with theta the angle between R_WE(q) and
    R_WE(q_kf).
  * ``"both"``: the sum.

  CO sets w_kf = 0. ``OmegaOptions.intersection_weight`` is not used (membership is hard).

``"groove"``: the authors' soft program (PANOC in their Rust code; here the selected solver)::

    min_q   w1 GL(|r_pos(q)|; c1) + w2 GL(|r_ang(q)|; c2)
          + w3 GL(|p_WE(q) - p_WE(q_kf)|; c3) + w4 GL(theta(q, q_kf); c4) + mu |q - q_0|^2
    s.t.    position limits; minimum distance >= collision_bound_m
    GL(x; c) = -exp(-x^2 / (2 c^2)) + f x^2

  with r_pos the set's position residual rows (m), r_ang its angle rows (rad), E the task frame
  and the paper's (w, c) = (5, 0.3), (5, 0.5), (1, 0.1), (1, 0.1), f = 10
  (:class:`GrooveParameters`; the intersection terms are scaled by
  ``OmegaOptions.intersection_weight`` and the keyframe terms by ``OmegaOptions.keyframe_weight``,
  both 1 by default). CO drops the keyframe terms. The gradient is hand-written (GL is smooth in
  x^2, so no norm singularities); the authors used finite differences. Their collision-free test
  came after the optimisation; we also keep the minimum-distance constraint in the program
  (``collision_bound_m=None`` removes it from both formulations). A soft program leaves
  residuals of the order of centimetres: judge it with the paper's acceptance,
  ``acceptance_tolerance=PAPER_ACCEPTANCE`` (0.075 m or rad per row).

**Set constraints, two back ends** (``constraint_backend=``). ``"python"``: the set's analytic
residual as one Drake constraint with its hand-written Jacobian
(:func:`~ipd_drake.omega.solvers.with_gradient`), bounds |r_i| <= epsilon_scale * tol_i.
``"auto"`` (default): each residual with an exact Drake equivalent is expressed with it, the
others stay in Python:

* a :class:`~ipd_drake.manifolds.pose.TiltConeResidual` of frame F measured in A:
  tilt(q) <= bound + eps * tol is exactly ``AngleBetweenVectorsConstraint(z of A, the axis a_F
  in F, 0, bound + eps * tol)`` (the residual defines the tilt as that angle);
* a :class:`~ipd_drake.manifolds.pose.TsrResidual` with only translation rows bounded and a TSR
  frame T unrotated in A: the rows are the distances of the point E' (F's origin moved by the
  TSR's end-effector offset) along A's axes past their bands, so |r| <= eps * tol is exactly a
  ``PositionConstraint`` on p_AE' with the bands widened by eps * tol; the boxes of one (F, A,
  point) are merged into one constraint.

Everything else (an RPY-box orientation, a disc) stays in Python. The equivalence is checked in
``tests/omega/test_robot.py`` (same residuals at random configurations). The C++ constraints
avoid a Python call per evaluation and are smooth, where the clipped residual's gradient jumps
at the band edge and vanishes inside it. (NLopt in Drake 1.51 returns NaN for a constraint row
with both bounds infinite, so the free rows of a PositionConstraint get +-100 m instead.)

**Collision constraint.** ``MinimumDistanceLowerBoundConstraint`` on a plant context of a
RobotDiagram of our own built from the scene (the collision checker owns its diagram): every
geometry pair that MultibodyPlant does not filter, i.e. robot and held object against the
environment and the robots' non-adjacent pairs among themselves; pairs within one welded group
and environment pairs (all welded to the world) are filtered by the plant. Pairs farther than
``collision_bound_m + influence_distance_offset_m`` do not enter.

**Acceptance** (``success``): the returned point is inside the limits, collision-free by the
``SceneGraphCollisionChecker`` and within the acceptance tolerance of the set: every
|r_i| <= tol_i, the constraints' own tolerance, unless ``acceptance_tolerance`` gives an
absolute bound (m / rad) per row. The solver's own status does not decide, these independent
checks do; it is named in ``reason`` when the point is rejected. NLopt's SLSQP occasionally ends
in a NaN solution with the minimum-distance constraint (seen from far starts, i.e. CO); the
program is then re-solved in two stages, without that constraint from q_0 and with it from the
first stage's point (and if that is NaN again, the first stage's point goes to the checks).

Not thread-safe (shared plant contexts and pose caches): one optimizer per thread or process.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from collections.abc import Callable, Iterable, Sequence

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

from ipd_drake.manifolds.constraints import (
    ManifoldConstraint,
    StackedConstraint,
    Unconstrained,
    normalized_violation,
)
from ipd_drake.manifolds.pose import (
    ANGLE_ROW,
    POSITION_ROW,
    FrameConstraint,
    TiltConeResidual,
    TsrResidual,
)
from ipd_drake.omega.points import IntersectionMethod, IntersectionPoint, OmegaOptions
from ipd_drake.omega.solvers import SOLVER_NAMES, SolverConfig, make_solver, with_gradient
from ipd_drake.robots.scenes import build_robot_diagram, config_collision_free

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
# A returned q may leave the position limits by this much and is then clipped; farther is a
# failure. NLopt and IPOPT keep bounds exactly, SNOPT to its feasibility tolerance.
_LIMITS_SLACK = 1e-6
# Bound (m) standing in for "unbounded" on a free row of a PositionConstraint (our scenes are a
# few metres across).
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
    # Distance of the task frame's origin to the candidate's (m).
    keyframe_position_weight: float = 1.0
    keyframe_position_c: float = 0.1
    # Rotation angle between the task frame's orientation and the candidate's (rad).
    keyframe_orientation_weight: float = 1.0
    keyframe_orientation_c: float = 0.1
    # Weight f of the quadratic part (per unit squared).
    f: float = 10.0


def groove_loss(x_squared: float, c: float, f: float) -> tuple[float, float]:
    """GL as a function of s = x^2, and dGL/ds: (-exp(-s / (2 c^2)) + f s, e / (2 c^2) + f)."""
    e = math.exp(-x_squared / (2.0 * c * c))
    return -e + f * x_squared, e / (2.0 * c * c) + f


def available_solvers() -> list[str]:
    """The names of :data:`~ipd_drake.omega.solvers.SOLVER_NAMES` usable in this Drake build."""
    names = []
    for name in SOLVER_NAMES:
        try:
            make_solver(SolverConfig(name=name))
        except RuntimeError:
            continue
        names.append(name)
    return names


def frame_constraints(constraint: ManifoldConstraint) -> list[FrameConstraint] | None:
    """The FrameConstraints a set constraint is made of; None when it is not made of them."""
    if isinstance(constraint, Unconstrained):
        return []
    if isinstance(constraint, FrameConstraint):
        return [constraint]
    if isinstance(constraint, StackedConstraint):
        out = []
        for member in constraint.constraints:
            parts = frame_constraints(member)
            if parts is None:
                return None
            out += parts
        return out
    return None


def row_kinds(constraint: ManifoldConstraint) -> tuple[str, ...]:
    """(codim,) "position" / "angle" per row of a set constraint made of FrameConstraints."""
    parts = frame_constraints(constraint)
    if parts is None:
        raise TypeError(f"cannot tell position from angle rows of {constraint!r}")
    return tuple(k for part in parts for k in part.row_kinds)


@dataclasses.dataclass
class SetProgramParts:
    """The cached, candidate-independent pieces of one constraint set's program."""

    # Drake constraint objects over the plant's positions (exact equivalents of residuals).
    native: list
    # (evaluator, lower, upper) of the residuals kept in Python.
    python: list
    # Descriptions ("frame: residual") of the residuals handled natively / in Python.
    native_rows: tuple[str, ...]
    python_rows: tuple[str, ...]
    # The constraint the parts were built for (kept alive: the cache is keyed by its id).
    constraint: ManifoldConstraint


def _describe(part: FrameConstraint, residual) -> str:
    where = "" if part.measured_in is None else f" in {part.measured_in.name()}"
    return f"{part.frame.name()}{where}: {type(residual).__name__}"


def _position_point(residual: TsrResidual) -> np.ndarray | None:
    """p_FE' (the TSR's end-effector offset point in F) when the residual is a position box
    along unrotated T axes, else None."""
    tsr = residual.tsr
    if tsr.bounded[3:].any():
        return None
    if not np.array_equal(tsr.X_WT.rotation().matrix(), np.eye(3)):
        return None
    return tsr.X_TE.inverse().translation()


class RobotOmegaOptimizer:
    """Omega Optimization (OO), its CO control and the KF baseline for robots of one plant.

    See the module docstring for the programs. Build once per scene and constraint model, then
    call :meth:`intersection_point` per candidate.

    Attributes:
        kinematics: the planning coordinates and their limits (the constraints' kinematics).
        lower, upper: (nq,) position limits.
        checker: the SceneGraphCollisionChecker of the final collision check.
        collision_bound_m: signed-distance lower bound in the program (None: no constraint).
    """

    def __init__(self, *, kinematics, constraint_for_set: Callable[[tuple[int, ...]],
                                                                   ManifoldConstraint],
                 scene: str | None = None, scene_text: str | None = None,
                 checker=None, robot_model_instances: Sequence[str] = (),
                 task_frame=None,
                 collision_bound_m: float | None = DEFAULT_COLLISION_BOUND_M,
                 influence_distance_offset_m: float = DEFAULT_INFLUENCE_OFFSET_M,
                 formulation: str = "hard", keyframe_space: str = "joint",
                 acceptance_tolerance: float | None = None,
                 groove: GrooveParameters | None = None, constraint_backend: str = "auto"):
        """Builds the program's plant, its minimum-distance constraint and the checker.

        Args:
            kinematics: a :class:`~ipd_drake.robots.kinematics.FrameKinematics` of the same
                robots; the scene's plant must have exactly its coordinates, in order, as
                positions (weld every other body).
            constraint_for_set: ids -> the set's constraint (FrameConstraints over the
                kinematics' coordinates, or any ManifoldConstraint, then kept in Python).
            scene, scene_text: the scene directives (``package://`` URL or path, or YAML text).
            checker: a SceneGraphCollisionChecker of the same scene for the final check; built
                from the scene with ``robot_model_instances`` when None.
            robot_model_instances: the checker's robot instances when it is built here (those
                absent from the scene are skipped).
            task_frame: the frame of the task-space keyframe terms (``keyframe_space`` "task"
                or "both", and the groove formulation); the kinematics' ``frame_E`` when None.
            collision_bound_m: minimum signed distance (m) of every checked pair in the
                program; None leaves collision to the final check only.
            influence_distance_offset_m: pairs farther than bound + this (m) are ignored by
                the minimum-distance constraint (Drake's ``influence_distance_offset``).
            formulation: default formulation, "hard" or "groove" (per call overridable).
            keyframe_space: keyframe term of the hard formulation: "joint", "task", "both".
            acceptance_tolerance: absolute bound (m / rad) on every residual row for success;
                None = each row's own tolerance.
            groove: groove-loss parameters; the paper's when None.
            constraint_backend: "auto" (Drake's C++ constraints where exactly equivalent) or
                "python" (the analytic residual for every constraint).

        Raises:
            ValueError: a bad option, a plant whose positions are not the kinematics'
                coordinates, or kinematics that disagree with the scene.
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
        self.kinematics = kinematics
        self.constraint_for_set = constraint_for_set
        self.lower = np.array(kinematics.lower, dtype=float)
        self.upper = np.array(kinematics.upper, dtype=float)
        self.nq = int(kinematics.num_joints)
        self.formulation = formulation
        self.keyframe_space = keyframe_space
        self.acceptance_tolerance = acceptance_tolerance
        self.groove = groove or GrooveParameters()
        self.constraint_backend = constraint_backend
        self.collision_bound_m = None if collision_bound_m is None else float(collision_bound_m)
        self.scene = scene
        self.scene_text = scene_text

        # The program's own diagram: plant context for the C++ constraints and costs.
        self._diagram = build_robot_diagram(scene=scene, scene_text=scene_text)
        self._plant = self._diagram.plant()
        self._diagram_context = self._diagram.CreateDefaultContext()
        self._plant_context = self._plant.GetMyMutableContextFromRoot(self._diagram_context)
        self._check_plant_layout()
        self._frame_W = self._plant.world_frame()
        if task_frame is None:
            task_frame = getattr(kinematics, "frame_E", None)
        self._task_frame_kin = task_frame
        self._task_frame = None if task_frame is None else self._program_frame(task_frame)
        self._check_kinematics_agree()
        self._min_distance = None
        if self.collision_bound_m is not None:
            self._min_distance = MinimumDistanceLowerBoundConstraint(
                self._plant, self.collision_bound_m, self._plant_context, None,
                float(influence_distance_offset_m))

        if checker is None:
            from ipd_drake.robots.scenes import make_collision_checker

            checker_diagram = build_robot_diagram(scene=scene, scene_text=scene_text)
            plant = checker_diagram.plant()
            names = tuple(n for n in robot_model_instances if plant.HasModelInstanceNamed(n))
            if not names:
                raise ValueError(f"the scene has none of the robot model instances "
                                 f"{tuple(robot_model_instances)}")
            checker = make_collision_checker(checker_diagram, model_instance_names=names)
        self.checker = checker
        self._parts: dict[tuple[int, float], SetProgramParts] = {}
        self._row_kinds: dict[int, tuple[np.ndarray, np.ndarray, ManifoldConstraint]] = {}

    # ------------------------------------------------------------------ construction checks
    def _check_plant_layout(self) -> None:
        plant = self._plant
        if plant.num_positions() != self.nq:
            raise ValueError(f"the scene's plant has {plant.num_positions()} positions; the "
                             f"program needs exactly the {self.nq} planning coordinates "
                             "(weld every other body)")
        for i, (instance_name, joint_name) in enumerate(self.kinematics.joints):
            instance = plant.GetModelInstanceByName(instance_name)
            if plant.GetJointByName(joint_name, instance).position_start() != i:
                raise ValueError(f"joint {instance_name}::{joint_name} is not position {i} of "
                                 "the scene's plant")

    def _program_frame(self, frame):
        """The program plant's frame of the same name as a frame of the kinematics' plant."""
        if isinstance(frame, str):
            frame = self.kinematics.frame(frame)
        if frame.name() == "world" and frame.model_instance() == self._plant.world_frame(
                ).model_instance():
            return self._plant.world_frame()
        instance = self.kinematics.plant.GetModelInstanceName(frame.model_instance())
        return self._plant.GetFrameByName(frame.name(),
                                          self._plant.GetModelInstanceByName(instance))

    def _check_kinematics_agree(self) -> None:
        if self._task_frame is None:
            return
        q = np.clip(np.zeros(self.nq), self.lower, self.upper)
        self._plant.SetPositions(self._plant_context, q)
        X_scene = self._plant.CalcRelativeTransform(self._plant_context, self._frame_W,
                                                    self._task_frame).GetAsMatrix4()
        X_constraints = self.kinematics.frame_pose(self._task_frame_kin, q).GetAsMatrix4()
        if not np.allclose(X_scene, X_constraints, atol=1e-9):
            raise ValueError("the constraints' kinematics and the scene disagree on the pose of "
                             f"{self._task_frame.name()}")

    # ------------------------------------------------------------------ program pieces
    def set_parts(self, constraint: ManifoldConstraint, epsilon_scale: float) -> SetProgramParts:
        """The set constraints for the hard formulation (cached per constraint and eps)."""
        key = (id(constraint), float(epsilon_scale))
        cached = self._parts.get(key)
        if cached is not None and cached.constraint is constraint:
            return cached
        native, python, native_rows, python_rows = [], [], [], []
        parts = frame_constraints(constraint) if self.constraint_backend == "auto" else None
        if parts is None:
            if constraint.codim:
                bound = epsilon_scale * np.asarray(constraint.tolerance, dtype=float)
                python.append((with_gradient(_value_and_jacobian(constraint)), -bound, bound))
                python_rows.append(repr(constraint))
        else:
            # Position boxes of one (frame, measured-in frame, point) are merged, and added
            # after the other native constraints, in order of first appearance.
            boxes: dict[tuple, list] = {}
            for part in parts:
                rest = []
                frame_B = self._program_frame(part.frame)
                frame_A = (self._frame_W if part.measured_in is None
                           else self._program_frame(part.measured_in))
                for residual in part.residuals:
                    if isinstance(residual, TiltConeResidual):
                        native.append(AngleBetweenVectorsConstraint(
                            self._plant, frame_A, np.array([0.0, 0.0, 1.0]), frame_B,
                            np.asarray(residual.axis_E, dtype=float), 0.0,
                            residual.bound_rad + epsilon_scale * float(residual.tolerance[0]),
                            self._plant_context))
                        native_rows.append(_describe(part, residual))
                        continue
                    point = (_position_point(residual) if isinstance(residual, TsrResidual)
                             else None)
                    if point is None:
                        rest.append(residual)
                        continue
                    key_box = (part.frame.index(), None if part.measured_in is None
                               else part.measured_in.index(), tuple(point.tolist()))
                    if key_box not in boxes:
                        boxes[key_box] = [frame_A, frame_B, point,
                                          np.full(3, -_FREE_POSITION_M),
                                          np.full(3, _FREE_POSITION_M)]
                    box = boxes[key_box]
                    p_AT = residual.tsr.X_WT.translation()
                    for row, tol in zip(residual.rows, residual.tolerance, strict=True):
                        lo, hi = residual.tsr.bounds[row]
                        eps = epsilon_scale * float(tol)
                        if math.isfinite(lo):
                            box[3][row] = max(box[3][row], p_AT[row] + lo - eps)
                        if math.isfinite(hi):
                            box[4][row] = min(box[4][row], p_AT[row] + hi + eps)
                    native_rows.append(_describe(part, residual))
                if rest:
                    kept = FrameConstraint(part.kinematics, part.frame, rest,
                                           measured_in=part.measured_in, name=part.name)
                    bound = epsilon_scale * np.asarray(kept.tolerance, dtype=float)
                    python.append((with_gradient(kept.value_and_jacobian), -bound, bound))
                    python_rows += [_describe(part, r) for r in rest]
            for frame_A, frame_B, point, lo, hi in boxes.values():
                native.append(PositionConstraint(self._plant, frame_A, lo, hi, frame_B,
                                                 np.asarray(point, dtype=float) + 0.0,
                                                 self._plant_context))
        out = SetProgramParts(native, python, tuple(native_rows), tuple(python_rows),
                              constraint)
        self._parts[key] = out
        return out

    def _kinds(self, constraint: ManifoldConstraint) -> tuple[np.ndarray, np.ndarray]:
        """Index arrays of the position rows and angle rows of the set's residual."""
        cached = self._row_kinds.get(id(constraint))
        if cached is None or cached[2] is not constraint:
            kinds = np.array(row_kinds(constraint))
            cached = (np.flatnonzero(kinds == POSITION_ROW), np.flatnonzero(kinds == ANGLE_ROW),
                      constraint)
            self._row_kinds[id(constraint)] = cached
        return cached[0], cached[1]

    def _ids(self, ids: Iterable[int]) -> tuple[int, ...]:
        try:
            return tuple(sorted(set(int(i) for i in ids)))
        except (TypeError, ValueError):
            raise ValueError(f"constraint ids must be integers, got {ids!r}") from None

    def _set_constraint(self, ids: tuple[int, ...],
                        constraint: ManifoldConstraint | None) -> ManifoldConstraint:
        return self.constraint_for_set(ids) if constraint is None else constraint

    def groove_objective(self, ids: Iterable[int], keyframe: np.ndarray | None,
                         options: OmegaOptions | None = None, *,
                         constraint: ManifoldConstraint | None = None):
        """The groove-loss objective of the set: fn(q (nq,)) -> (value (1,), gradient (1, nq)).

        ``keyframe=None`` drops the keyframe terms (CO). The proximal term is not included.
        """
        ids = self._ids(ids)
        options = options or OmegaOptions()
        g = self.groove
        kin = self.kinematics
        full = self._set_constraint(ids, constraint)
        pos_rows, ang_rows = self._kinds(full) if full.codim else (np.zeros(0, int),) * 2
        w_int = options.intersection_weight
        w_pos, w_ang = w_int * g.tsr_position_weight, w_int * g.tsr_orientation_weight
        terms_kf = keyframe is not None and options.keyframe_weight > 0
        frame = self._task_frame_kin
        if terms_kf:
            if frame is None:
                raise ValueError("the groove keyframe terms need a task frame")
            X_kf = kin.frame_pose(frame, kin.validate(keyframe))
            p_kf = X_kf.translation().copy()
            R_kf_T = X_kf.rotation().matrix().T.copy()
            w_kp = options.keyframe_weight * g.keyframe_position_weight
            w_kr = options.keyframe_weight * g.keyframe_orientation_weight
        f = g.f
        nq = self.nq
        value_and_jacobian = _value_and_jacobian(full)

        def fn(q):
            value = 0.0
            grad = np.zeros(nq)
            if full.codim:
                r, J = value_and_jacobian(q)
                for rows, w, c in ((pos_rows, w_pos, g.tsr_position_c),
                                   (ang_rows, w_ang, g.tsr_orientation_c)):
                    if len(rows) and w:
                        rr = r[rows]
                        gl, dgl = groove_loss(float(rr @ rr), c, f)
                        value += w * gl
                        grad += (2.0 * w * dgl) * (rr @ J[rows])
            if terms_kf:
                X, Jv = kin.frame_pose_and_jacobian(frame, q)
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
                      collision: bool = True, constraint: ManifoldConstraint | None = None,
                      moving: np.ndarray | None = None):
        """The Omega program of ``ids`` for a candidate: (prog, q variables, initial guess).

        Exposed for inspection and tests; :meth:`intersection_point` builds and solves it.
        ``collision=False`` leaves the minimum-distance constraint out; ``moving`` (nq,) bool
        fixes the other coordinates at the candidate's values.
        """
        method = IntersectionMethod.parse(method)
        options = options or OmegaOptions()
        formulation = formulation or self.formulation
        _check_choice("formulation", formulation, FORMULATIONS)
        ids = self._ids(ids)
        full = self._set_constraint(ids, constraint)
        candidate = self.kinematics.validate(candidate)
        lower, upper = self._bounds(candidate, moving)
        q0 = np.clip(candidate, lower, upper)
        keyframe = candidate if method is IntersectionMethod.OO else None
        prog = MathematicalProgram()
        q = prog.NewContinuousVariables(self.nq, "q")
        prog.AddBoundingBoxConstraint(lower, upper, q)
        if collision and self._min_distance is not None:
            prog.AddConstraint(self._min_distance, q)
        if formulation == "hard":
            parts = self.set_parts(full, options.epsilon_scale)
            for native in parts.native:
                prog.AddConstraint(native, q)
            for evaluator, lo, hi in parts.python:
                prog.AddConstraint(evaluator, lo, hi, q, description="set residual")
            if keyframe is not None and options.keyframe_weight > 0:
                w = float(options.keyframe_weight)
                if self.keyframe_space in ("joint", "both"):
                    prog.AddQuadraticErrorCost(w, keyframe, q)
                if self.keyframe_space in ("task", "both"):
                    if self._task_frame is None:
                        raise ValueError("keyframe_space 'task' needs a task frame")
                    X_kf = self.kinematics.frame_pose(self._task_frame_kin, keyframe)
                    prog.AddCost(PositionCost(self._plant, self._frame_W, X_kf.translation(),
                                              self._task_frame, np.zeros(3), w * np.eye(3),
                                              self._plant_context), q)
                    prog.AddCost(OrientationCost(self._plant, self._frame_W, X_kf.rotation(),
                                                 self._task_frame, RotationMatrix(), 2.0 * w,
                                                 self._plant_context), q)
        else:
            prog.AddCost(with_gradient(self.groove_objective(ids, keyframe, options,
                                                             constraint=full), scalar=True),
                         q, description="groove loss")
        if options.proximal_weight > 0:
            prog.AddQuadraticErrorCost(float(options.proximal_weight), q0, q)
        return prog, q, q0

    def _bounds(self, candidate: np.ndarray, moving: np.ndarray | None
                ) -> tuple[np.ndarray, np.ndarray]:
        if moving is None:
            return self.lower, self.upper
        moving = np.asarray(moving, dtype=bool)
        if moving.shape != (self.nq,):
            raise ValueError(f"moving must be a ({self.nq},) bool mask, got shape {moving.shape}")
        fixed = np.clip(candidate, self.lower, self.upper)
        return (np.where(moving, self.lower, fixed), np.where(moving, self.upper, fixed))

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
        """An uninformed candidate for CO: uniform in the position limits, (nq,)."""
        return rng.uniform(self.lower, self.upper)

    def within_acceptance(self, ids: Iterable[int], q: np.ndarray, *,
                          constraint: ManifoldConstraint | None = None) -> bool:
        """True when every residual row of the set at q is within the acceptance tolerance."""
        full = self._set_constraint(self._ids(ids), constraint)
        if full.codim == 0:
            return True
        r = np.abs(full.value(self.kinematics.validate(q)))
        bound = (full.tolerance if self.acceptance_tolerance is None
                 else self.acceptance_tolerance)
        return bool(np.all(r <= bound))

    def is_valid(self, q: np.ndarray) -> bool:
        """Inside the position limits and collision-free (the checker ignores limits)."""
        q = self.kinematics.validate(q)
        return bool(self.kinematics.within_limits(q)
                    and config_collision_free(self.checker, q))

    def intersection_point(self, ids: Iterable[int], candidate: np.ndarray, *,
                           method: IntersectionMethod | str,
                           options: OmegaOptions | None = None,
                           formulation: str | None = None,
                           constraint: ManifoldConstraint | None = None,
                           moving: np.ndarray | None = None) -> IntersectionPoint:
        """Turns a candidate into an intersection point of the set ``ids``.

        Args:
            ids: the union of the two neighbouring constraint sets, e.g. (1, 3).
            candidate: (nq,) the keyframe sample (KF, OO) or an uninformed sample (CO).
            method: "KF", "CO" or "OO".
            options: weights, epsilon_scale (hard formulation), proximal weight and solver;
                ``OmegaOptions()`` when None.
            formulation: "hard" or "groove"; the optimizer's default when None.
            constraint: the set's constraint; ``constraint_for_set(ids)`` when None (a domain
                whose constraint depends on more than the ids, e.g. on who holds an object,
                passes it).
            moving: (nq,) bool; False coordinates stay at the candidate's values.

        Returns:
            An IntersectionPoint: ``q`` the optimised point (the candidate for KF, and on a
            failure), ``violation`` max_i |r_i| / tol_i at q, ``cost`` the program's optimal
            cost, ``solve_time_s`` the time from building the program to the final checks,
            and on failure a ``reason`` (solver status, residual, limits or collision).

        Raises:
            ValueError: unknown method, formulation, solver name or constraint id; a
                candidate that is not nq finite numbers.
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
        full = self._set_constraint(ids, constraint)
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
        build = dict(method=method, options=options, formulation=formulation, constraint=full,
                     moving=moving)
        prog, q, q0 = self.build_program(ids, candidate, **build)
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
            prog1, q1, _ = self.build_program(ids, candidate, collision=False, **build)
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
        elif (np.any(x < self.lower - _LIMITS_SLACK)
              or np.any(x > self.upper + _LIMITS_SLACK)):
            reason = f"solver {status}: outside the joint limits"
        else:
            x = np.clip(x, self.lower, self.upper)
        violation = normalized_violation(full, x) if np.isfinite(x).all() else math.inf
        if not reason and not self.within_acceptance(ids, x, constraint=full):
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
        optimizer: RobotOmegaOptimizer, ids_sequence: Sequence[Sequence[int]], count: int,
        rng: np.random.Generator, *, noise_rad: float = 0.1, max_attempts: int = 200,
) -> list[tuple[tuple[int, ...], np.ndarray, np.ndarray]]:
    """Synthetic keyframe-like candidates: perturbed projections of random configurations.

    For each set (cycling through ``ids_sequence``), a configuration uniform in the limits is
    projected onto the set (damped least squares inside the limits, the constraints'
    tolerance); a collision-free projection q_on is perturbed by N(0, noise_rad^2) per
    coordinate and clipped into the limits to give the candidate. Used where the real
    demonstrations are absent (benchmark) and in tests.

    Args:
        optimizer: supplies the constraints, limits and collision checker.
        ids_sequence: the sets, e.g. ``[(1,), (1, 3), (1, 2, 3), (1, 2)]``.
        count: number of candidates.
        rng: the random source.
        noise_rad: standard deviation of the perturbation per coordinate.
        max_attempts: projections tried per candidate before giving up on it.

    Returns:
        Up to ``count`` tuples (ids, candidate (nq,), the on-set configuration (nq,)).
    """
    from ipd_drake.manifolds.constraints import ProjectionOptions, project

    out = []
    projection = ProjectionOptions(max_iterations=100, tolerance_scale=0.5)
    for k in range(count):
        ids = optimizer._ids(ids_sequence[k % len(ids_sequence)])
        constraint = optimizer.constraint_for_set(ids)
        for _ in range(max_attempts):
            q0 = optimizer.uniform_candidate(rng)
            result = project(q0, constraint, options=projection, lower=optimizer.lower,
                             upper=optimizer.upper)
            if result.success and optimizer.is_valid(result.q):
                noise = rng.normal(0.0, noise_rad, size=optimizer.nq)
                candidate = np.clip(result.q + noise, optimizer.lower, optimizer.upper)
                out.append((ids, candidate, result.q.copy()))
                break
    return out


def _value_and_jacobian(constraint: ManifoldConstraint):
    """constraint.value_and_jacobian when it has one, else value and jacobian combined."""
    if hasattr(constraint, "value_and_jacobian"):
        return constraint.value_and_jacobian
    return lambda q: (constraint.value(q), constraint.jacobian(q))


def _check_choice(name: str, value: str, choices: Sequence[str]) -> None:
    if value not in choices:
        raise ValueError(f"unknown {name} {value!r}; choose one of {', '.join(choices)}")
