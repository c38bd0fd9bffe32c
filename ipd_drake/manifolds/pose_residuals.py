"""The residuals of a frame's pose: what :class:`~ipd_drake.manifolds.pose.FrameConstraint`
stacks into a constraint over q (see :mod:`ipd_drake.manifolds.pose` for the conventions).

A :class:`PoseResidual` is a residual r(X_AF) of the pose of a frame F measured in a frame A,
with its rate matrix D(X_AF), dr/dt = D * V_AF for F's spatial velocity V_AF = [w_AF; v_AF]
(angular first, measured and expressed in A, at F's origin). Each reports ``row_kinds``
("position" (m) or "angle" (rad) per row) and has a band form (``band_value``,
``band_value_and_rate``: a smooth g with ``band_lower <= g <= band_upper`` where the residual is
zero):

* :class:`TsrResidual`: the displacement of a :class:`~ipd_drake.manifolds.tsr.Tsr`, bounded
  rows only; g is the displacement coordinate itself (each angle within pi of its arc's centre);
* :class:`TiltConeResidual`: a body axis within a cone around A's z (an upright cup); g is
  1 - cos(tilt);
* :class:`HorizontalDiscResidual`: F's origin within a disc in A's x-y plane; g is rho^2.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import numpy as np

from ipd_drake.manifolds.constraints import wrap_angle
from ipd_drake.manifolds.tsr import DIMENSION_NAMES, Tsr

#: Default residual tolerance of a TSR constraint: (translation m, rotation rad).
DEFAULT_TSR_TOLERANCE = (1e-3, 1e-3)
#: Row kinds of a residual.
POSITION_ROW = "position"
ANGLE_ROW = "angle"


@runtime_checkable
class PoseResidual(Protocol):
    """A residual of a frame pose X_AF, zero where the constraint holds."""

    @property
    def codim(self) -> int:
        """Number of residual rows."""
        ...

    @property
    def tolerance(self) -> np.ndarray:
        """(codim,) tolerance on |residual| per row, in the rows' units."""
        ...

    @property
    def row_kinds(self) -> tuple[str, ...]:
        """(codim,) "position" (m) or "angle" (rad) per row."""
        ...

    def value(self, X_AF_matrix: np.ndarray) -> np.ndarray:
        """(codim,) residual at the pose given as a (4, 4) homogeneous matrix."""
        ...

    def value_and_rate(self, X_AF_matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The residual and its (codim, 6) rate matrix w.r.t. V_AF = [w_AF; v_AF]."""
        ...


class TsrResidual:
    """The displacement of a :class:`~ipd_drake.manifolds.tsr.Tsr`, restricted to its bounded rows.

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
    def row_kinds(self) -> tuple[str, ...]:
        return tuple(POSITION_ROW if i < 3 else ANGLE_ROW for i in self.rows)

    @property
    def tolerance(self) -> np.ndarray:
        return self._tolerance

    def _evaluate(self, X_WE_matrix: np.ndarray):
        if X_WE_matrix is not self._last_matrix:
            self._last_evaluation = self.tsr.evaluate_matrix(X_WE_matrix)
            self._last_matrix = X_WE_matrix
        return self._last_evaluation

    def _lists(self, X_WE_matrix: np.ndarray):
        # The inner loops' evaluation (plain floats), cached like _evaluate's.
        if X_WE_matrix is not self._last_list_matrix:
            self._last_lists = self.tsr.displacement_lists(X_WE_matrix)
            self._last_list_matrix = X_WE_matrix
        return self._last_lists

    _last_list_matrix = None

    def value(self, X_WE_matrix: np.ndarray) -> np.ndarray:
        return self._evaluate(X_WE_matrix).displacement[self._rows_index]

    def value_and_rate(self, X_WE_matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        evaluation = self._evaluate(X_WE_matrix)
        return (evaluation.displacement[self._rows_index],
                self.tsr.displacement_rate_matrix(evaluation, self.rows))

    def value_rows(self, X_WE_matrix: np.ndarray) -> list[float]:
        """:meth:`value` as a list of floats (for a :class:`FrameConstraint`'s inner loop)."""
        out = self._lists(X_WE_matrix)[0]
        return [out[i] for i in self.rows]

    def rate_rows(self, X_WE_matrix: np.ndarray) -> list[list[float]]:
        """The rate matrix of :meth:`value_and_rate` as rows of floats."""
        out, _, rpy = self._lists(X_WE_matrix)
        return self.tsr.rate_rows(out, rpy, X_WE_matrix, self.rows)

    def batch_evaluations(self, X_WE_matrices: np.ndarray) -> list[tuple]:
        """The TSR's evaluation (:meth:`~ipd_drake.manifolds.tsr.Tsr.displacement_lists`) of
        every pose of a (B, 4, 4) stack, the pose products stacked; :meth:`value_rows_of` and
        :meth:`rate_rows_of` turn one into :meth:`value_rows` and :meth:`rate_rows`."""
        return self.tsr.displacement_lists_batch(X_WE_matrices)

    def value_rows_of(self, evaluation: tuple) -> list[float]:
        d = evaluation[0]
        return [d[i] for i in self.rows]

    def rate_rows_of(self, evaluation: tuple, X_WE_matrix: np.ndarray) -> list[list[float]]:
        return self.tsr.rate_rows(evaluation[0], evaluation[2], X_WE_matrix, self.rows)

    # band form: the displacement coordinates of the bounded rows, within the TSR's bounds
    @property
    def band_lower(self) -> np.ndarray:
        return self.tsr.bounds[self._rows_index, 0]

    @property
    def band_upper(self) -> np.ndarray:
        return self.tsr.bounds[self._rows_index, 1]

    @property
    def band_tolerance(self) -> np.ndarray:
        return self._tolerance

    def band_value(self, X_WE_matrix: np.ndarray) -> np.ndarray:
        """(codim,) x, y, z of p_TE' (m) and roll, pitch, yaw (rad) of the bounded rows.

        An angle is taken within pi of its arc's centre (so it is continuous across the arc),
        in the rpy representation the displacement used.
        """
        evaluation = self._evaluate(X_WE_matrix)
        coordinates = tuple(evaluation.p_TE) + tuple(evaluation.rpy)
        bounds = self.tsr.bounds
        out = []
        for i in self.rows:
            if i < 3:
                out.append(coordinates[i])
            else:
                centre = 0.5 * (bounds[i, 0] + bounds[i, 1])
                out.append(centre + wrap_angle(coordinates[i] - centre))
        return np.array(out)

    def band_value_and_rate(self, X_WE_matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The band value and its (codim, 6) rate w.r.t. V_WE (no band slopes)."""
        evaluation = self._evaluate(X_WE_matrix)
        return (self.band_value(X_WE_matrix),
                self.tsr.displacement_rate_matrix(evaluation, self.rows, band_slopes=False))

    def __repr__(self) -> str:
        return f"TsrResidual({self.tsr!r})"


class TiltConeResidual:
    """Tilt of a body axis from the vertical of the measuring frame past a cone (rad).

    The residual is max(tilt - bound, 0) for the tilt of the axis a_E of frame E from z of the
    frame the pose is measured in (the world for an absolute constraint).

    tilt = angle between a_W = R_WE * a_E and z_W = atan2(|a_W,xy|, a_W,z). Rotating E about
    the world vertical leaves it unchanged. Rate: d tilt / dt = (-a_y w_x + a_x w_y) / |a_xy|
    (only rows outside the cone are non-zero, and there |a_xy| >= sin(bound) > 0).
    """

    codim = 1
    row_kinds = ("angle",)

    def __init__(self, axis_E: Sequence[float], bound_rad: float, tolerance_rad: float):
        """Builds the residual.

        Args:
            axis_E: (3,) body axis of E that should point up (normalised here).
            bound_rad: cone half-angle (rad).
            tolerance_rad: residual tolerance (rad).
        """
        a = np.asarray(axis_E, dtype=float)
        n = float(np.linalg.norm(a))
        if a.shape != (3,) or not (n > 0):
            raise ValueError(f"axis_E must be a non-zero 3-vector, got {axis_E!r}")
        self.axis_E = a / n
        self.bound_rad = float(bound_rad)
        self._tolerance = np.array([float(tolerance_rad)])
        self._tolerance.flags.writeable = False

    @property
    def tolerance(self) -> np.ndarray:
        return self._tolerance

    def tilt(self, X_WE_matrix: np.ndarray) -> tuple[float, float, float]:
        """(tilt rad, a_x, a_y) of the axis in W."""
        ax, ay, az = (X_WE_matrix[:3, :3] @ self.axis_E).tolist()
        return math.atan2(math.hypot(ax, ay), az), ax, ay

    def value(self, X_WE_matrix: np.ndarray) -> np.ndarray:
        tilt, _, _ = self.tilt(X_WE_matrix)
        return np.array([max(tilt - self.bound_rad, 0.0)])

    def value_and_rate(self, X_WE_matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        tilt, ax, ay = self.tilt(X_WE_matrix)
        rate = np.zeros((1, 6))
        excess = tilt - self.bound_rad
        if excess > 0.0:
            s = math.hypot(ax, ay)
            if s > 1e-12:
                rate[0, 0] = -ay / s
                rate[0, 1] = ax / s
            return np.array([excess]), rate
        return np.zeros(1), rate

    _last_matrix = None

    def _cached_tilt(self, X_WE_matrix: np.ndarray) -> tuple[float, float, float]:
        # Keyed by the identity of the pose array, as TsrResidual's evaluation.
        if X_WE_matrix is not self._last_matrix:
            self._last_tilt = self.tilt(X_WE_matrix)
            self._last_matrix = X_WE_matrix
        return self._last_tilt

    def value_rows(self, X_WE_matrix: np.ndarray) -> list[float]:
        """:meth:`value` as a list of floats (for a :class:`FrameConstraint`'s inner loop)."""
        return [max(self._cached_tilt(X_WE_matrix)[0] - self.bound_rad, 0.0)]

    def rate_rows(self, X_WE_matrix: np.ndarray) -> list[list[float]]:
        """The rate matrix of :meth:`value_and_rate` as rows of floats."""
        tilt, ax, ay = self._cached_tilt(X_WE_matrix)
        if tilt - self.bound_rad > 0.0:
            s = math.hypot(ax, ay)
            if s > 1e-12:
                return [[-ay / s, ax / s, 0.0, 0.0, 0.0, 0.0]]
        return [[0.0] * 6]

    # band form: g = 1 - cos(tilt) = 1 - a_z in [0, 1 - cos(bound)], smooth everywhere (its
    # gradient vanishes only at zero tilt, on the band's lower bound, where the slack keeps the
    # augmented Jacobian full rank). A zero bound is the equality tilt = 0, kept as it is.
    @property
    def band_lower(self) -> np.ndarray:
        return np.zeros(1)

    @property
    def band_upper(self) -> np.ndarray:
        return np.array([0.0 if self.bound_rad <= 0.0 else 1.0 - math.cos(self.bound_rad)])

    @property
    def band_tolerance(self) -> np.ndarray:
        tol = float(self._tolerance[0])
        if self.bound_rad <= 0.0:
            return np.array([tol])
        return np.array([math.cos(self.bound_rad) - math.cos(min(self.bound_rad + tol,
                                                                 math.pi))])

    def band_value(self, X_WE_matrix: np.ndarray) -> np.ndarray:
        if self.bound_rad <= 0.0:
            return np.array([self.tilt(X_WE_matrix)[0]])
        return np.array([1.0 - float(X_WE_matrix[2, :3] @ self.axis_E)])

    def band_value_and_rate(self, X_WE_matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """g and its (1, 6) rate: d(1 - a_z)/dt = -(w x a)_z = -a_y w_x + a_x w_y."""
        tilt, ax, ay = self.tilt(X_WE_matrix)
        rate = np.zeros((1, 6))
        if self.bound_rad <= 0.0:
            s = math.hypot(ax, ay)
            if s > 1e-12:
                rate[0, 0], rate[0, 1] = -ay / s, ax / s
            return np.array([tilt]), rate
        rate[0, 0], rate[0, 1] = -ay, ax
        return self.band_value(X_WE_matrix), rate

    def __repr__(self) -> str:
        return f"TiltConeResidual(bound={self.bound_rad:g} rad)"


class HorizontalDiscResidual:
    """Horizontal distance of E's origin from a world (x, y) point past a radius (m)."""

    codim = 1
    row_kinds = ("position",)

    def __init__(self, centre_xy: Sequence[float], radius_m: float, tolerance_m: float):
        """Builds the residual.

        Args:
            centre_xy: world (x, y) of the centre (m).
            radius_m: disc radius (m).
            tolerance_m: residual tolerance (m).
        """
        self.centre_xy = tuple(float(v) for v in centre_xy)
        self.radius_m = float(radius_m)
        self._tolerance = np.array([float(tolerance_m)])
        self._tolerance.flags.writeable = False

    @property
    def tolerance(self) -> np.ndarray:
        return self._tolerance

    def offset(self, X_WE_matrix: np.ndarray) -> tuple[float, float]:
        """(dx, dy) of E's origin from the centre (m)."""
        return (float(X_WE_matrix[0, 3]) - self.centre_xy[0],
                float(X_WE_matrix[1, 3]) - self.centre_xy[1])

    def value(self, X_WE_matrix: np.ndarray) -> np.ndarray:
        dx, dy = self.offset(X_WE_matrix)
        return np.array([max(math.hypot(dx, dy) - self.radius_m, 0.0)])

    def value_and_rate(self, X_WE_matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        dx, dy = self.offset(X_WE_matrix)
        rho = math.hypot(dx, dy)
        rate = np.zeros((1, 6))
        if rho > self.radius_m:
            rate[0, 3] = dx / rho
            rate[0, 4] = dy / rho
            return np.array([rho - self.radius_m]), rate
        return np.zeros(1), rate

    def value_rows(self, X_WE_matrix: np.ndarray) -> list[float]:
        """:meth:`value` as a list of floats (for a :class:`FrameConstraint`'s inner loop)."""
        dx, dy = self.offset(X_WE_matrix)
        return [max(math.hypot(dx, dy) - self.radius_m, 0.0)]

    def rate_rows(self, X_WE_matrix: np.ndarray) -> list[list[float]]:
        """The rate matrix of :meth:`value_and_rate` as rows of floats."""
        dx, dy = self.offset(X_WE_matrix)
        rho = math.hypot(dx, dy)
        if rho > self.radius_m:
            return [[0.0, 0.0, 0.0, dx / rho, dy / rho, 0.0]]
        return [[0.0] * 6]

    # band form: g = rho^2 in [0, radius^2] (m^2), smooth at the centre where rho is not. A
    # zero radius is the equality rho = 0, kept as it is.
    @property
    def band_lower(self) -> np.ndarray:
        return np.zeros(1)

    @property
    def band_upper(self) -> np.ndarray:
        return np.array([self.radius_m ** 2])

    @property
    def band_tolerance(self) -> np.ndarray:
        tol = float(self._tolerance[0])
        if self.radius_m <= 0.0:
            return np.array([tol])
        return np.array([(self.radius_m + tol) ** 2 - self.radius_m ** 2])

    def band_value(self, X_WE_matrix: np.ndarray) -> np.ndarray:
        dx, dy = self.offset(X_WE_matrix)
        return np.array([math.hypot(dx, dy) if self.radius_m <= 0.0 else dx * dx + dy * dy])

    def band_value_and_rate(self, X_WE_matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """g and its (1, 6) rate: d(rho^2)/dt = 2 dx v_x + 2 dy v_y."""
        dx, dy = self.offset(X_WE_matrix)
        rate = np.zeros((1, 6))
        if self.radius_m <= 0.0:
            rho = math.hypot(dx, dy)
            if rho > 0.0:
                rate[0, 3], rate[0, 4] = dx / rho, dy / rho
            return np.array([rho]), rate
        rate[0, 3], rate[0, 4] = 2.0 * dx, 2.0 * dy
        return np.array([dx * dx + dy * dy]), rate

    def __repr__(self) -> str:
        return f"HorizontalDiscResidual(centre={self.centre_xy}, radius={self.radius_m:g} m)"
