"""Task-space constraints on the Sawyer's end-effector pose, as manifold constraints over q.

A :class:`PoseResidual` is a residual r(X_WE) of the end-effector pose with its rate matrix
D(X_WE), dr/dt = D * V_WE for E's spatial velocity V_WE = [w_WE; v_WE] (angular first, measured
and expressed in W, at E's origin: the row order of ``SawyerKinematics.jacobian``). An
:class:`EndEffectorConstraint` stacks residuals of one pose and implements
:class:`~ipd_drake.constraints.ManifoldConstraint` over the seven joint angles, with

    value(q) = r(X_WE(q)),   jacobian(q) = D(X_WE(q)) * J_WE(q)          (J_WE: 6 x 7),

evaluating forward kinematics once per q for all residuals. :class:`TsrResidual` is the
residual of a :class:`~ipd_drake.tsr.Tsr` (its displacement, bounded rows only) and
:class:`TsrConstraint` the constraint of one TSR or of a :class:`~ipd_drake.tsr.TsrSet`.

:func:`project_to_tsr` projects a configuration onto such a constraint with
:func:`ipd_drake.constraints.project` inside the joint limits (the CBiRRT2 projection of
Berenson et al., 2011).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import numpy as np

from ipd_drake.constraints import ProjectionOptions, ProjectionResult, project
from ipd_drake.tsr import DIMENSION_NAMES, Tsr, TsrSet

_logger = logging.getLogger(__name__)

#: Default residual tolerance of a TSR constraint: (translation m, rotation rad).
DEFAULT_TSR_TOLERANCE = (1e-3, 1e-3)


@runtime_checkable
class PoseResidual(Protocol):
    """A residual of the end-effector pose X_WE, zero where the constraint holds."""

    @property
    def codim(self) -> int:
        """Number of residual rows."""
        ...

    @property
    def tolerance(self) -> np.ndarray:
        """(codim,) tolerance on |residual| per row, in the rows' units."""
        ...

    def value(self, X_WE_matrix: np.ndarray) -> np.ndarray:
        """(codim,) residual at the pose given as a (4, 4) homogeneous matrix."""
        ...

    def value_and_rate(self, X_WE_matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The residual and its (codim, 6) rate matrix w.r.t. V_WE = [w_WE; v_WE]."""
        ...


class TsrResidual:
    """The displacement of a :class:`~ipd_drake.tsr.Tsr`, restricted to its bounded rows.

    Free rows (unbounded translations, angle rows at least 2*pi wide) are left out, so
    ``codim == tsr.num_bounded``.
    """

    def __init__(self, tsr: Tsr, *, tolerance: tuple[float, float] = DEFAULT_TSR_TOLERANCE):
        """Wraps ``tsr``.

        Args:
            tsr: the region.
            tolerance: (translation m, rotation rad) tolerance of the residual rows.
        """
        if not isinstance(tsr, Tsr):
            raise TypeError(f"expected a Tsr, got {type(tsr).__name__}")
        position_tol, angle_tol = (float(v) for v in tolerance)
        if not (position_tol > 0 and angle_tol > 0):
            raise ValueError(f"tolerances must be positive, got {tolerance!r}")
        self.tsr = tsr
        self.rows = tuple(int(i) for i in np.flatnonzero(tsr.bounded))
        self.row_names = tuple(DIMENSION_NAMES[i] for i in self.rows)
        self._rows_index = np.array(self.rows, dtype=int)
        self._tolerance = np.array([position_tol if i < 3 else angle_tol for i in self.rows])
        self._tolerance.flags.writeable = False
        # The last evaluation, keyed by the identity of the pose array (an EndEffectorConstraint
        # passes the same cached array for value(q) and jacobian(q)); do not mutate a pose array
        # in place between calls.
        self._last_matrix = None
        self._last_evaluation = None

    @property
    def codim(self) -> int:
        return len(self.rows)

    @property
    def tolerance(self) -> np.ndarray:
        return self._tolerance

    def _evaluate(self, X_WE_matrix: np.ndarray):
        if X_WE_matrix is not self._last_matrix:
            self._last_evaluation = self.tsr.evaluate_matrix(X_WE_matrix)
            self._last_matrix = X_WE_matrix
        return self._last_evaluation

    def value(self, X_WE_matrix: np.ndarray) -> np.ndarray:
        return self._evaluate(X_WE_matrix).displacement[self._rows_index]

    def value_and_rate(self, X_WE_matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        evaluation = self._evaluate(X_WE_matrix)
        return (evaluation.displacement[self._rows_index],
                self.tsr.displacement_rate_matrix(evaluation, self.rows))

    def __repr__(self) -> str:
        return f"TsrResidual({self.tsr!r})"


class EndEffectorConstraint:
    """A :class:`~ipd_drake.constraints.ManifoldConstraint` over q from pose residuals of E.

    The last pose (and, after :meth:`jacobian`, the last Jacobian) is cached by the bytes of q,
    so ``value(q)`` followed by ``jacobian(q)`` (what a projection iteration does) runs forward
    kinematics once. Not thread-safe (neither is the kinematics object).
    """

    def __init__(self, kinematics, residuals: Sequence[PoseResidual], *, name: str = ""):
        """Stacks ``residuals``, in order.

        Args:
            kinematics: a :class:`~ipd_drake.sawyer.SawyerKinematics` (or anything with
                ``num_joints``, ``X_WE(q)`` and ``jacobian(q)`` of the same frame E).
            residuals: the pose residuals; at least one.
            name: a label.
        """
        residuals = tuple(residuals)
        if not residuals:
            raise ValueError("EndEffectorConstraint needs at least one residual; use "
                             "constraints.Unconstrained for the empty set")
        self.kinematics = kinematics
        self.residuals = residuals
        self.name = str(name)
        self._nq = int(kinematics.num_joints)
        self._codim = sum(r.codim for r in residuals)
        self._tolerance = (np.concatenate([r.tolerance for r in residuals]) if self._codim
                           else np.zeros(0))
        self._tolerance.flags.writeable = False
        self._key = None
        self._X_WE_matrix = None

    @property
    def ambient_dim(self) -> int:
        return self._nq

    @property
    def codim(self) -> int:
        return self._codim

    @property
    def tolerance(self) -> np.ndarray:
        return self._tolerance

    def _pose(self, q) -> np.ndarray:
        q = self.kinematics.validate(q)
        key = q.tobytes()
        if key != self._key:
            self._X_WE_matrix = self.kinematics.X_WE(q).GetAsMatrix4()
            self._key = key
        return self._X_WE_matrix

    def value(self, q: np.ndarray) -> np.ndarray:
        """(codim,) stacked residuals at q (7,) rad."""
        M = self._pose(q)
        if len(self.residuals) == 1:
            return self.residuals[0].value(M)
        return np.concatenate([r.value(M) for r in self.residuals])

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """(codim, 7) analytic derivative of :meth:`value` (rate matrices times J_WE)."""
        M = self._pose(q)
        J = self.kinematics.jacobian(q)
        if len(self.residuals) == 1:
            rate = self.residuals[0].value_and_rate(M)[1]
        else:
            rate = np.vstack([r.value_and_rate(M)[1] for r in self.residuals])
        return rate @ J

    def value_and_jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Both at once (one residual evaluation)."""
        M = self._pose(q)
        J = self.kinematics.jacobian(q)
        pairs = [r.value_and_rate(M) for r in self.residuals]
        return (np.concatenate([p[0] for p in pairs]),
                np.vstack([p[1] for p in pairs]) @ J)

    def __repr__(self) -> str:
        label = f"{self.name!r}, " if self.name else ""
        return f"EndEffectorConstraint({label}{list(self.residuals)!r})"


class TsrConstraint(EndEffectorConstraint):
    """The constraint that the end-effector pose lies in a TSR (or in every TSR of a set).

    value(q) is the TSR displacement of X_WE(q) on the bounded rows only (free rows are skipped,
    so ``codim`` is the number of bounded rows); the Jacobian is analytic: the spatial Jacobian of
    E with its translation rows moved to E''s origin (the X_TE lever arm) and rotated into T, its
    rotation rows mapped to roll-pitch-yaw rates, times the band slopes.
    """

    def __init__(self, kinematics, tsr: Tsr | TsrSet | Sequence[Tsr], *,
                 tolerance: tuple[float, float] = DEFAULT_TSR_TOLERANCE, name: str = ""):
        """Builds the constraint.

        Args:
            kinematics: a :class:`~ipd_drake.sawyer.SawyerKinematics`.
            tsr: one TSR, or several (a TsrSet or a sequence) that must all hold.
            tolerance: (translation m, rotation rad) tolerance of every residual row.
            name: a label (defaults to the TSR's name).
        """
        tsrs = (tsr,) if isinstance(tsr, Tsr) else tuple(tsr)
        if not tsrs:
            raise ValueError("TsrConstraint needs at least one TSR")
        self.tsrs = tsrs
        super().__init__(kinematics, [TsrResidual(t, tolerance=tolerance) for t in tsrs],
                         name=name or "+".join(t.name for t in tsrs if t.name))
        if self.codim == 0:
            _logger.warning(f"{self!r}: every row of the TSR(s) is free (codim 0)")


def project_to_tsr(q0: np.ndarray, constraint, kinematics, *,
                   options: ProjectionOptions | None = None) -> ProjectionResult:
    """Projects q0 onto a constraint by damped least squares inside the joint limits.

    A thin wrapper of :func:`ipd_drake.constraints.project` with the kinematics' joint limits
    as the box; q0 is clipped into the limits first.

    Args:
        q0: (7,) start configuration (rad).
        constraint: e.g. a :class:`TsrConstraint` (any ManifoldConstraint over the 7 joints).
        kinematics: supplies the joint limits and validates q0.
        options: projection options (defaults of :class:`ProjectionOptions`).

    Returns:
        The ProjectionResult (``success=False`` with a reason when it did not converge).
    """
    q0 = np.clip(kinematics.validate(q0), kinematics.lower, kinematics.upper)
    return project(q0, constraint, options=options, lower=kinematics.lower,
                   upper=kinematics.upper)
