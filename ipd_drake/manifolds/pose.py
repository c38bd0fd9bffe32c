"""Residuals of frame poses, and the constraints over q they make (absolute or relative).

A :class:`PoseResidual` is a residual r(X_AF) of the pose of a frame F measured in a frame A,
with its rate matrix D(X_AF), dr/dt = D * V_AF for F's spatial velocity V_AF = [w_AF; v_AF]
(angular first, measured and expressed in A, at F's origin: the row order of
:meth:`~ipd_drake.robots.kinematics.FrameKinematics.frame_jacobian`). A
:class:`FrameConstraint` stacks residuals of one frame's pose and implements
:class:`~ipd_drake.manifolds.constraints.ManifoldConstraint` over the planning coordinates,

    value(q) = r(X_AF(q)),   jacobian(q) = D(X_AF(q)) * J_AF(q)          (J_AF: 6 x nq),

evaluating forward kinematics once per q for all residuals. With A the world (the default) the
residual constrains an absolute pose; with A another frame of the plant it is a **relative**
constraint between two frames: a hand over a tray carried by a mobile base is a position box of
the hand in the tray's frame, whatever the base does.

Residuals (every one reports ``row_kinds``, "position" (m) or "angle" (rad) per row):

* :class:`TsrResidual`: the displacement of a :class:`~ipd_drake.manifolds.tsr.Tsr`, bounded
  rows only (a position box is a TSR with only translation rows bounded);
* :class:`TiltConeResidual`: a body axis within a cone around A's z (an upright cup);
* :class:`HorizontalDiscResidual`: F's origin within a disc in A's x-y plane.

Each residual also has a **band form** (:class:`~ipd_drake.manifolds.constraints.BandForm`,
here over the pose: ``band_value(X_AF)`` and ``band_value_and_rate(X_AF)``): a smooth g with
``band_lower <= g <= band_upper`` where the residual is zero. The TSR rows' g is the
displacement coordinate itself (p_TE' and roll, pitch, yaw, each angle taken within pi of its
arc's centre); the cone's is 1 - cos(tilt) = 1 - a_z; the disc's is rho^2. A
:class:`FrameConstraint` stacks them over q. Their tolerances are the residual's at the bound,
converted to g's units.

The residuals live in :mod:`ipd_drake.manifolds.pose_residuals` (re-exported here).
:class:`TsrConstraint` is the constraint of one TSR or of a :class:`~ipd_drake.manifolds.tsr.
TsrSet`, and :func:`project_to_tsr` projects a configuration onto a constraint with
:func:`ipd_drake.manifolds.projection.project` inside the joint limits (the CBiRRT2
projection of Berenson et al., 2011).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from ipd_drake.manifolds.constraints import clip_ufunc
from ipd_drake.manifolds.pose_residuals import (  # noqa: F401  (re-exported: the pose API)
    ANGLE_ROW,
    DEFAULT_TSR_TOLERANCE,
    POSITION_ROW,
    HorizontalDiscResidual,
    PoseResidual,
    TiltConeResidual,
    TsrResidual,
)
from ipd_drake.manifolds.projection import (
    ProjectionOptions,
    ProjectionResult,
    project,
    project_batch_unchecked,
)
from ipd_drake.manifolds.tsr import Tsr, TsrSet

_logger = logging.getLogger(__name__)


class FrameConstraint:
    """A :class:`~ipd_drake.manifolds.constraints.ManifoldConstraint` over q from residuals of
    the pose of one frame F, measured in the world or in another frame A (see the module).

    The last pose is cached by the bytes of q (exact equality), so ``value(q)`` followed by
    ``jacobian(q)`` (what a projection iteration does) runs forward kinematics once. The public
    methods validate q; :meth:`value_unchecked` and :meth:`jacobian_unchecked` (what
    :func:`~ipd_drake.manifolds.projection.project` calls once it has validated its start)
    do not, and stack the residuals' rows as plain floats before making one array. Not
    thread-safe (neither is the kinematics object).
    """

    def __init__(self, kinematics, frame, residuals: Sequence[PoseResidual], *,
                 measured_in=None, name: str = ""):
        """Stacks ``residuals``, in order.

        Args:
            kinematics: a :class:`~ipd_drake.robots.kinematics.FrameKinematics` (anything with
                ``num_joints``, ``validate(q)``, ``frame_pose(F, q, measured_in=A)`` and
                ``frame_jacobian(F, q, measured_in=A)``).
            frame: the constrained frame F (a Drake frame or "instance::frame").
            residuals: the pose residuals; at least one.
            measured_in: the frame A the pose is measured in; the world when None.
            name: a label.
        """
        residuals = tuple(residuals)
        if not residuals:
            raise ValueError("FrameConstraint needs at least one residual; use "
                             "constraints.Unconstrained for the empty set")
        self.kinematics = kinematics
        self.frame = kinematics.frame(frame) if hasattr(kinematics, "frame") else frame
        self.measured_in = (None if measured_in is None else
                            kinematics.frame(measured_in) if hasattr(kinematics, "frame")
                            else measured_in)
        self.residuals = residuals
        self.name = str(name)
        self._nq = int(kinematics.num_joints)
        self._codim = sum(r.codim for r in residuals)
        self._tolerance = (np.concatenate([r.tolerance for r in residuals]) if self._codim
                           else np.zeros(0))
        self._tolerance.flags.writeable = False
        self._key = None
        self._X_WE_matrix = None
        # The inner loop's kinematics (resolved frames, no validation), when the kinematics
        # has it (a FrameKinematics); else the public calls.
        self._pose_and_jacobian_matrix = getattr(kinematics, "pose_and_jacobian_unchecked",
                                                 None)
        if hasattr(kinematics, "pose_matrix_unchecked"):
            self._pose_matrix = kinematics.pose_matrix_unchecked
            self._jacobian_matrix = kinematics.jacobian_unchecked
        else:
            self._pose_matrix = (lambda F, A, q: kinematics.frame_pose(
                F, q, measured_in=A).GetAsMatrix4())
            self._jacobian_matrix = (lambda F, A, q: kinematics.frame_jacobian(
                F, q, measured_in=A))
        self._rows_fast = all(hasattr(r, "value_rows") and hasattr(r, "rate_rows")
                              for r in residuals)
        if not self._rows_fast:  # the batched projection then goes start by start
            self.batch_rows_unchecked = None

    @property
    def ambient_dim(self) -> int:
        return self._nq

    @property
    def codim(self) -> int:
        return self._codim

    @property
    def tolerance(self) -> np.ndarray:
        return self._tolerance

    @property
    def row_kinds(self) -> tuple[str, ...]:
        """(codim,) "position" or "angle" per row."""
        return tuple(k for r in self.residuals for k in r.row_kinds)

    def _pose(self, q) -> np.ndarray:
        return self._pose_unchecked(self.kinematics.validate(q))

    def _pose_unchecked(self, q: np.ndarray) -> np.ndarray:
        key = q.tobytes()
        if key != self._key:
            self._X_WE_matrix = self._pose_matrix(self.frame, self.measured_in, q)
            self._key = key
        return self._X_WE_matrix

    def _jacobian(self, q) -> np.ndarray:
        return self._jacobian_matrix(self.frame, self.measured_in, q)

    def value(self, q: np.ndarray) -> np.ndarray:
        """(codim,) stacked residuals at q (nq,)."""
        return self.value_unchecked(self.kinematics.validate(q))

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """(codim, nq) analytic derivative of :meth:`value` (rate matrices times J_AF)."""
        return self.jacobian_unchecked(self.kinematics.validate(q))

    def value_unchecked(self, q: np.ndarray) -> np.ndarray:
        """:meth:`value` for a q the caller validated (a finite float (nq,) array)."""
        M = self._pose_unchecked(q)
        if self._rows_fast:
            rows = []
            for r in self.residuals:
                rows += r.value_rows(M)
            return np.array(rows)
        if len(self.residuals) == 1:
            return self.residuals[0].value(M)
        return np.concatenate([r.value(M) for r in self.residuals])

    def jacobian_unchecked(self, q: np.ndarray) -> np.ndarray:
        """:meth:`jacobian` for a q the caller validated (a finite float (nq,) array)."""
        M = self._pose_unchecked(q)
        J = self._jacobian_matrix(self.frame, self.measured_in, q)
        if self._rows_fast:
            rows = []
            for r in self.residuals:
                rows += r.rate_rows(M)
            return np.array(rows).reshape(self._codim, 6) @ J
        if len(self.residuals) == 1:
            rate = self.residuals[0].value_and_rate(M)[1]
        else:
            rate = np.vstack([r.value_and_rate(M)[1] for r in self.residuals])
        return rate @ J

    def batch_rows_unchecked(self, qs: Sequence[np.ndarray]):
        """The factors of :meth:`value_unchecked` and :meth:`jacobian_unchecked` at every q of
        ``qs`` (validated), for the batched projection
        (:func:`~ipd_drake.manifolds.projection.project_batch_unchecked`).

        Returns:
            (values, rates_of, jacobians): the residual rows of each q (codim floats),
            ``rates_of(i)`` the rate rows of q i (codim lists of 6 floats; computed when asked,
            a converged start needs none) and J_AF of each q (6, nq), so that
            ``np.array(values[i])`` is the value and ``np.array(rates_of(i)).reshape(codim, 6)
            @ jacobians[i]`` the Jacobian, bit for bit. Forward kinematics runs once per q for
            both; the residuals' pose arithmetic is stacked where they offer
            ``batch_evaluations`` (a :class:`TsrResidual`).
        """
        frame, measured_in = self.frame, self.measured_in
        poses, jacobians = [], []
        both = self._pose_and_jacobian_matrix
        if both is not None:
            for q in qs:
                M, J = both(frame, measured_in, q)
                poses.append(M)
                jacobians.append(J)
        else:
            for q in qs:
                poses.append(self._pose_matrix(frame, measured_in, q))
                jacobians.append(self._jacobian_matrix(frame, measured_in, q))
        self._key = None  # the kinematics moved on from the cached pose
        # The poses stacked in their own layout (Drake's are column-major): every item of a
        # stacked matmul is then the call one pose makes.
        stacked = (np.stack([M.T for M in poses]).transpose(0, 2, 1)
                   if all(M.flags.f_contiguous for M in poses) else None)
        values = [[] for _ in qs]
        plans = []  # per residual: its evaluations of every pose, or None
        for r in self.residuals:
            if stacked is not None and hasattr(r, "batch_evaluations"):
                evaluations = r.batch_evaluations(stacked)
                for i, e in enumerate(evaluations):
                    values[i] += r.value_rows_of(e)
                plans.append((r, evaluations))
            else:
                for i, M in enumerate(poses):
                    values[i] += r.value_rows(M)
                plans.append((r, None))

        def rates_of(i: int) -> list[list[float]]:
            rows = []
            for r, evaluations in plans:
                rows += (r.rate_rows(poses[i]) if evaluations is None
                         else r.rate_rows_of(evaluations[i], stacked[i]))
            return rows

        return values, rates_of, jacobians

    def value_and_jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Both at once (one residual evaluation)."""
        M = self._pose(q)
        J = self._jacobian(q)
        pairs = [r.value_and_rate(M) for r in self.residuals]
        return (np.concatenate([p[0] for p in pairs]),
                np.vstack([p[1] for p in pairs]) @ J)

    # band form (:class:`~ipd_drake.manifolds.constraints.BandForm`): the residuals' own,
    # stacked; every residual must have one (all of this module's do)
    def _band_residuals(self):
        for r in self.residuals:
            if not hasattr(r, "band_value_and_rate"):
                raise TypeError(f"{r!r} has no band form")
        return self.residuals

    @property
    def band_lower(self) -> np.ndarray:
        return np.concatenate([r.band_lower for r in self._band_residuals()])

    @property
    def band_upper(self) -> np.ndarray:
        return np.concatenate([r.band_upper for r in self._band_residuals()])

    @property
    def band_tolerance(self) -> np.ndarray:
        return np.concatenate([r.band_tolerance for r in self._band_residuals()])

    def band_value(self, q: np.ndarray) -> np.ndarray:
        """(codim,) the residuals' band values g at q (nq,)."""
        M = self._pose(q)
        return np.concatenate([r.band_value(M) for r in self._band_residuals()])

    def band_jacobian(self, q: np.ndarray) -> np.ndarray:
        """(codim, nq) analytic derivative of :meth:`band_value`."""
        M = self._pose(q)
        J = self._jacobian(q)
        return np.vstack([r.band_value_and_rate(M)[1] for r in self._band_residuals()]) @ J

    def __repr__(self) -> str:
        label = f"{self.name!r}, " if self.name else ""
        return f"FrameConstraint({label}{list(self.residuals)!r})"


class TsrConstraint(FrameConstraint):
    """The constraint that the end-effector pose lies in a TSR (or in every TSR of a set).

    value(q) is the TSR displacement of X_WE(q) on the bounded rows only (free rows are skipped,
    so ``codim`` is the number of bounded rows); the Jacobian is analytic: the spatial Jacobian of
    E with its translation rows moved to E''s origin (the X_TE lever arm) and rotated into T, its
    rotation rows mapped to roll-pitch-yaw rates, times the band slopes.
    """

    def __init__(self, kinematics, tsr: Tsr | TsrSet | Sequence[Tsr], *, frame=None,
                 measured_in=None, tolerance: tuple[float, float] = DEFAULT_TSR_TOLERANCE,
                 name: str = ""):
        """Builds the constraint.

        Args:
            kinematics: a :class:`~ipd_drake.robots.kinematics.FrameKinematics`.
            tsr: one TSR, or several (a TsrSet or a sequence) that must all hold.
            frame: the constrained frame E; the kinematics' end-effector frame (``frame_E``,
                e.g. a Sawyer's ``right_hand``) when None.
            measured_in: the frame the TSR is expressed in (its "world"); the world when None.
            tolerance: (translation m, rotation rad) tolerance of every residual row.
            name: a label (defaults to the TSR's name).
        """
        tsrs = (tsr,) if isinstance(tsr, Tsr) else tuple(tsr)
        if not tsrs:
            raise ValueError("TsrConstraint needs at least one TSR")
        self.tsrs = tsrs
        super().__init__(kinematics, kinematics.frame_E if frame is None else frame,
                         [TsrResidual(t, tolerance=tolerance) for t in tsrs],
                         measured_in=measured_in,
                         name=name or "+".join(t.name for t in tsrs if t.name))
        if self.codim == 0:
            _logger.warning(f"{self!r}: every row of the TSR(s) is free (codim 0)")


def project_batch_to_tsr(starts, constraint, kinematics, *,
                         options: ProjectionOptions | None = None) -> list[ProjectionResult]:
    """:func:`project_to_tsr` of every row of ``starts`` (M, nq), the same results bit for bit,
    iterated together (:func:`ipd_drake.manifolds.projection.project_batch_unchecked`)."""
    lower, upper = kinematics.lower, kinematics.upper
    nq = constraint.ambient_dim
    prepared = []
    for q0 in starts:
        q = clip_ufunc(kinematics.validate(q0), lower, upper)
        if q.shape != (nq,):
            raise ValueError(f"q0 must have shape ({nq},), got {q.shape}")
        prepared.append(q)
    return project_batch_unchecked(prepared, constraint, options=options, lower=lower,
                                   upper=upper)


def project_to_tsr(q0: np.ndarray, constraint, kinematics, *,
                   options: ProjectionOptions | None = None) -> ProjectionResult:
    """Projects q0 onto a constraint by damped least squares inside the joint limits.

    A thin wrapper of :func:`ipd_drake.manifolds.projection.project` with the kinematics' joint
    limits as the box; q0 is clipped into the limits first.

    Args:
        q0: (nq,) start configuration.
        constraint: e.g. a :class:`TsrConstraint` (any ManifoldConstraint over the same q).
        kinematics: supplies the joint limits and validates q0.
        options: projection options (defaults of :class:`ProjectionOptions`).

    Returns:
        The ProjectionResult (``success=False`` with a reason when it did not converge).
    """
    q0 = np.clip(kinematics.validate(q0), kinematics.lower, kinematics.upper)
    return project(q0, constraint, options=options, lower=kinematics.lower,
                   upper=kinematics.upper)


class PoseTerm(NamedTuple):
    """One residual of a constraint id: of ``frame``'s pose measured in ``measured_in``.

    None for ``frame`` means the :class:`ConstraintSets`' default frame; None for
    ``measured_in`` the world.
    """

    residual: PoseResidual
    frame: object = None
    measured_in: object = None


class ConstraintSets:
    """A domain's constraints by id, and the constraint of any set of ids (cached).

    Each id maps to one residual of the default frame's pose, or to a list of
    :class:`PoseTerm` (several frames, absolute or relative). The constraint of a set stacks the
    terms of its ids in id order: one :class:`FrameConstraint` per (frame, measured-in frame),
    in order of first appearance (one FK evaluation serves all residuals of a frame), a
    :class:`~ipd_drake.manifolds.constraints.StackedConstraint` of them when there are
    several, :class:`~ipd_drake.manifolds.constraints.Unconstrained` for the empty set. Not
    thread-safe (the constraints cache poses): one instance per thread.

    Attributes:
        kinematics: the planning coordinates' kinematics.
        constraint_ids: the known ids, sorted.
    """

    def __init__(self, kinematics, terms, *, frame=None, domain: str = ""):
        """Args:
            kinematics: a :class:`~ipd_drake.robots.kinematics.FrameKinematics`.
            terms: id -> a PoseResidual (of ``frame``) or a sequence of PoseTerm.
            frame: the default frame; the kinematics' ``frame_E`` when None.
            domain: the domain's name, for messages.
        """
        self.kinematics = kinematics
        self._frame = frame
        self.domain = str(domain)
        self.terms: dict[int, tuple[PoseTerm, ...]] = {}
        for key, value in terms.items():
            items = [value] if not isinstance(value, (list, tuple)) else list(value)
            self.terms[int(key)] = tuple(t if isinstance(t, PoseTerm) else PoseTerm(t)
                                         for t in items)
        self.constraint_ids = tuple(sorted(self.terms))
        self._cache: dict = {}

    @property
    def frame(self):
        """The default frame (resolved when first needed)."""
        if self._frame is None:
            self._frame = self.kinematics.frame_E
        elif isinstance(self._frame, str):
            self._frame = self.kinematics.frame(self._frame)
        return self._frame

    def ids(self, ids) -> tuple[int, ...]:
        """``ids`` sorted and unique; ValueError for an unknown id."""
        ids = tuple(sorted(set(int(i) for i in ids)))
        unknown = [i for i in ids if i not in self.terms]
        if unknown:
            raise ValueError(f"{self.domain or 'the'} domain has no constraint id(s) {unknown}; "
                             f"known: {list(self.constraint_ids)}")
        return ids

    def label(self, ids) -> str:
        """"(1,2)" for the set {1, 2}."""
        return "(" + ",".join(str(i) for i in self.ids(ids)) + ")"

    def constraint_for_set(self, ids):
        """The constraint that every id in ``ids`` holds (cached per set)."""
        from ipd_drake.manifolds.constraints import StackedConstraint, Unconstrained

        key = self.ids(ids)
        if key not in self._cache:
            groups: dict[tuple, list] = {}
            for i in key:
                for term in self.terms[i]:
                    frame = self.frame if term.frame is None else self.kinematics.frame(
                        term.frame)
                    measured = (None if term.measured_in is None
                                else self.kinematics.frame(term.measured_in))
                    group = (frame.index(), None if measured is None else measured.index())
                    groups.setdefault(group, [frame, measured, []])[2].append(term.residual)
            parts = [FrameConstraint(self.kinematics, frame, residuals, measured_in=measured,
                                     name=self.label(key))
                     for frame, measured, residuals in groups.values()]
            if not parts:
                self._cache[key] = Unconstrained(self.kinematics.num_joints)
            elif len(parts) == 1:
                self._cache[key] = parts[0]
            else:
                self._cache[key] = StackedConstraint(parts)
        return self._cache[key]

    def satisfied(self, ids, q: np.ndarray, *, scale: float = 1.0) -> bool:
        """True when every residual of the set is within scale * tolerance at q."""
        from ipd_drake.manifolds.constraints import is_satisfied

        return is_satisfied(self.constraint_for_set(ids), q, scale=scale)
