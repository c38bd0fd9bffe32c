"""Task Space Regions (Berenson, Srinivasa and Kuffner, IJRR 2011): pure SE(3) math, no plant.

A TSR is three things (Berenson's names in brackets):

* ``X_WT`` (``T0_w``): the pose of the TSR frame T in the world W;
* ``X_TE`` (``Tw_e``): the end-effector offset, the pose of E in T when the displacement is zero;
* ``bounds`` (``Bw``, shape (6, 2)): [lower, upper] of the displacement, rows x, y, z (m), then
  roll, pitch, yaw (rad).

For an end-effector pose X_WE the **displaced pose** is

    X_TE' = X_WT^-1 * X_WE * X_TE^-1,

the pose, in T, of the frame E' rigidly attached to E by X_EE' = X_TE^-1 (E' coincides with T
when X_WE = X_WT * X_TE). The pose X_WE is in the TSR when

* the translation p_TE' (**expressed in frame T**) lies within rows 0-2, and
* the roll-pitch-yaw of R_TE' lies within rows 3-5, with Drake's convention
  (:class:`pydrake.math.RollPitchYaw`: R = Rz(yaw) * Ry(pitch) * Rx(roll), extrinsic x-y-z, so
  yaw is a rotation about T's z axis applied last).

Consequences to keep in mind (the authors' Domain III code got the first one wrong):

* Translation bounds are along **T's axes**. To bound **world** axes, give X_WT the identity
  rotation (a pure translation) and put the reference orientation into X_TE or into the centre of
  the rotation bounds. With a rotated T (e.g. 90 deg about z) the "x" bound bounds world y.
* With X_WT = translation only and X_TE = (R_ref, 0), R_TE' = R_WE * R_ref^T, so a yaw bound is a
  bound on rotation about the **world vertical** and roll/pitch measure the tilt about world x/y
  (tilt angle = arccos(cos(roll) cos(pitch))).

Angles are compared modulo 2*pi: an angle row [lo, hi] narrower than 2*pi is the arc of centre
c = (lo + hi)/2 and half-width w = (hi - lo)/2, and the displacement of an angle a is
``d - clip(d, -w, w)`` for d = wrap(a - c) in [-pi, pi] (so an angle just past +pi is close to a
band that ends at +pi). A row at least 2*pi wide is free. Roll-pitch-yaw has two representations
of every rotation, (r, p, y) and (r + pi, pi - p, y + pi); Drake returns the one with
|pitch| <= pi/2, and :meth:`Tsr.displacement` uses whichever is closer to the rotation bounds, so
pitch bounds beyond +-pi/2 behave as written. RPY is singular at |pitch| = pi/2 (gimbal lock): put
the reference orientation into X_TE so that the bounded region stays far from it.

Translation rows may be infinite (``-inf`` lower / ``+inf`` upper) to leave a direction unbounded;
NaN, a lower bound of +inf, an upper bound of -inf and lower > upper are rejected.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from typing import NamedTuple

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from ipd_drake.manifolds.constraints import wrap_angle

#: Names of the six displacement coordinates (rows of ``bounds``).
DIMENSION_NAMES = ("x", "y", "z", "roll", "pitch", "yaw")

_TWO_PI = 2.0 * math.pi
# An angle row at least this wide is free (2*pi minus a little rounding slack).
_FREE_ANGLE_WIDTH = _TWO_PI - 1e-12
# |cos(pitch)| floor of the rpy rate map at gimbal lock (the rates are capped, not infinite).
_GIMBAL_COS = 1e-9


def angle_band_residual(angle: float, lower: float, upper: float) -> float:
    """Signed amount by which ``angle`` lies outside the arc [lower, upper] (rad), 0 inside.

    The arc is compared modulo 2*pi (see the module docstring); an arc at least 2*pi wide is
    the whole circle and gives 0. Positive past the upper end, negative before the lower end.
    """
    width = upper - lower
    if width >= _FREE_ANGLE_WIDTH:
        return 0.0
    half = 0.5 * width
    d = wrap_angle(angle - 0.5 * (lower + upper))
    if d > half:
        return d - half
    if d < -half:
        return d + half
    return 0.0


def _angle_residuals(rows, angles) -> list[float]:
    """:func:`angle_band_residual` of three angles against the row plans of a :class:`Tsr`
    (None: free; else (centre, half-width)), the same numbers without the calls."""
    out = [0.0, 0.0, 0.0]
    for k, plan in enumerate(rows):
        if plan is None:
            continue
        centre, half = plan
        d = angles[k] - centre
        if not -math.pi < d <= math.pi:  # wrap_angle's formula
            d = math.pi - (math.pi - d) % _TWO_PI
        if d > half:
            out[k] = d - half
        elif d < -half:
            out[k] = d + half
    return out


def rpy_from_rotation_matrix(R: np.ndarray) -> tuple[float, float, float]:
    """Drake's roll-pitch-yaw (|pitch| <= pi/2) of a (3, 3) rotation matrix, in plain floats.

    A lean version of ``RollPitchYaw(RotationMatrix(R))`` (about 4x cheaper); it agrees with Drake
    to rounding away from gimbal lock and sets yaw = 0 within ~1e-12 of it.
    """
    (r00, _r01, _r02), (r10, r11, r12), (r20, r21, r22) = R.tolist()
    c = math.hypot(r00, r10)
    pitch = math.atan2(-r20, c)
    if c < 1e-12:  # gimbal lock: only roll - yaw (or roll + yaw) is defined
        return math.atan2(-r12, r11), pitch, 0.0
    return math.atan2(r21, r22), pitch, math.atan2(r10, r00)


def rpy_rate_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """(3, 3) matrix N with d(rpy)/dt = N * w, for w the angular velocity expressed in the parent.

    The inverse of the map rpy_dot -> w of Drake's RollPitchYaw (R = Rz(yaw) Ry(pitch) Rx(roll));
    the same as ``RollPitchYaw.CalcRpyDtFromAngularVelocityInParent``. Singular at
    |pitch| = pi/2.
    """
    del roll  # the map does not depend on roll
    sp, cp = math.sin(pitch), math.cos(pitch)
    sy, cy = math.sin(yaw), math.cos(yaw)
    return np.array([[cy / cp, sy / cp, 0.0],
                     [-sy, cy, 0.0],
                     [cy * sp / cp, sy * sp / cp, 1.0]])


def _as_transform(X, name: str) -> RigidTransform:
    if X is None:
        return RigidTransform()
    if isinstance(X, RigidTransform):
        return RigidTransform(X)
    raise TypeError(f"{name} must be a pydrake.math.RigidTransform, got {type(X).__name__}")


def validate_bounds(bounds) -> np.ndarray:
    """Returns ``bounds`` as a read-only (6, 2) float array, or raises ValueError naming the row."""
    try:
        B = np.array(bounds, dtype=float)
    except (TypeError, ValueError) as e:
        raise ValueError(f"bounds must be a (6, 2) array of numbers: {e}") from None
    if B.shape != (6, 2):
        raise ValueError(f"bounds must have shape (6, 2) (rows x, y, z, roll, pitch, yaw; "
                         f"columns lower, upper), got {B.shape}")
    for i, (lo, hi) in enumerate(B):
        row = f"bounds row {i} ({DIMENSION_NAMES[i]})"
        if math.isnan(lo) or math.isnan(hi):
            raise ValueError(f"{row}: NaN bound ({lo}, {hi})")
        if lo == math.inf or hi == -math.inf:
            raise ValueError(f"{row}: lower {lo}, upper {hi}: no value can satisfy an infinite "
                             "bound of that sign (use -inf lower / +inf upper for 'unbounded')")
        if lo > hi:
            raise ValueError(f"{row}: lower {float(lo)} > upper {float(hi)}")
    B.flags.writeable = False
    return B


class TsrEvaluation(NamedTuple):
    """Intermediate quantities of one displacement evaluation (for Jacobians and inspection)."""

    #: (6,) displacement past each bound: translation (m, along T's axes), then rpy (rad).
    displacement: np.ndarray
    #: (x, y, z) of p_TE' (m), the displaced position expressed in T.
    p_TE: tuple[float, float, float]
    #: roll, pitch, yaw of R_TE' (rad), in the representation used for the displacement.
    rpy: tuple[float, float, float]
    #: (4, 4) homogeneous matrix of X_WE that was evaluated.
    X_WE_matrix: np.ndarray


class Tsr:
    """A Task Space Region: X_WT, X_TE and (6, 2) bounds (see the module docstring).

    Attributes:
        X_WT: pose of the TSR frame T in the world.
        X_TE: end-effector offset (pose of E in T at zero displacement).
        bounds: (6, 2) read-only [lower, upper]: x, y, z (m, along T's axes), roll, pitch, yaw
            (rad, of R_TE').
        name: a label for messages and plots.
    """

    def __init__(self, X_WT: RigidTransform | None = None, X_TE: RigidTransform | None = None,
                 bounds=None, *, name: str = ""):
        """Builds a TSR.

        Args:
            X_WT: pose of T in W; identity when None.
            X_TE: end-effector offset; identity when None.
            bounds: (6, 2) [lower, upper] per row x, y, z (m), roll, pitch, yaw (rad); all zeros
                (a single pose) when None, as in Berenson's convention.
            name: a label.

        Raises:
            ValueError: bounds of the wrong shape, NaN, or lower > upper (the message names the
                row, e.g. "bounds row 2 (z): lower 0.1 > upper 0.0"). Infinite translation
                bounds (-inf lower, +inf upper) are allowed and mean unbounded.
            TypeError: X_WT or X_TE not a RigidTransform.
        """
        self.X_WT = _as_transform(X_WT, "X_WT")
        self.X_TE = _as_transform(X_TE, "X_TE")
        self.bounds = validate_bounds(np.zeros((6, 2)) if bounds is None else bounds)
        self.name = str(name)
        X_TW = self.X_WT.inverse()
        self._H_TW = X_TW.GetAsMatrix4()
        self._R_TW_rows = X_TW.rotation().matrix().tolist()
        X_EEp = self.X_TE.inverse()  # the offset of E' in E
        self._H_EEp = X_EEp.GetAsMatrix4()
        self._H_EEp_is_identity = bool(np.array_equal(self._H_EEp, np.eye(4)))
        self._p_EEp = X_EEp.translation()
        self._p_EEp_is_zero = not self._p_EEp.any()
        lo, hi = self.bounds[:, 0], self.bounds[:, 1]
        free = np.zeros(6, dtype=bool)
        free[:3] = np.isneginf(lo[:3]) & np.isposinf(hi[:3])
        free[3:] = (hi[3:] - lo[3:]) >= _FREE_ANGLE_WIDTH
        self._bounded = ~free
        self._bounded.flags.writeable = False
        self._lo = lo.tolist()
        self._hi = hi.tolist()
        self._any_rotation_bounded = bool(self._bounded[3:].any())
        # The inner loop's row plans (the numbers angle_band_residual computes, ahead):
        # (row, lower, upper) of the bounded translation rows (a free row's displacement is 0
        # whatever the value), and per angle row None (free) or (centre, half-width).
        self._translation_rows = [(i, self._lo[i], self._hi[i]) for i in range(3)
                                  if self._bounded[i]]
        self._angle_rows = []
        for k in range(3):
            lower, upper = self._lo[3 + k], self._hi[3 + k]
            width = upper - lower
            self._angle_rows.append(None if width >= _FREE_ANGLE_WIDTH
                                    else (0.5 * (lower + upper), 0.5 * width))

    @classmethod
    def from_xyzrpy(cls, xyzrpy_WT: Sequence[float], bounds, *,
                    xyzrpy_TE: Sequence[float] | None = None, name: str = "") -> Tsr:
        """A TSR from [x, y, z (m), roll, pitch, yaw (rad)] poses (Drake's extrinsic x-y-z RPY).

        Args:
            xyzrpy_WT: (6,) pose of T in W.
            bounds: (6, 2) bounds, as in the constructor.
            xyzrpy_TE: (6,) end-effector offset; identity when None.
            name: a label.
        """
        return cls(pose_from_xyzrpy(xyzrpy_WT), None if xyzrpy_TE is None
                   else pose_from_xyzrpy(xyzrpy_TE), bounds, name=name)

    # ------------------------------------------------------------------------ properties
    @property
    def bounded(self) -> np.ndarray:
        """(6,) read-only mask of the constrained rows.

        False for an unbounded translation row or an angle row at least 2*pi wide.
        """
        return self._bounded

    @property
    def num_bounded(self) -> int:
        return int(self._bounded.sum())

    def __repr__(self) -> str:
        label = f"{self.name!r}, " if self.name else ""
        rows = ", ".join(f"{n}=[{lo:g}, {hi:g}]" for n, (lo, hi), b in
                         zip(DIMENSION_NAMES, self.bounds, self._bounded, strict=True) if b)
        return f"Tsr({label}{rows})"

    # ------------------------------------------------------------------------ evaluation
    def displaced_pose(self, X_WE: RigidTransform) -> RigidTransform:
        """X_TE' = X_WT^-1 * X_WE * X_TE^-1."""
        return self.X_WT.InvertAndCompose(X_WE) @ self.X_TE.inverse()

    def evaluate_matrix(self, X_WE_matrix: np.ndarray) -> TsrEvaluation:
        """Displacement and its intermediates from the (4, 4) homogeneous matrix of X_WE.

        The lean core of :meth:`displacement` (no RigidTransform built);
        ``X_WE_matrix`` is e.g. ``X_WE.GetAsMatrix4()``.
        """
        out, p_TE, rpy = self.displacement_lists(X_WE_matrix)
        return TsrEvaluation(np.array(out), p_TE, rpy, X_WE_matrix)

    def displacement_lists(self, X_WE_matrix: np.ndarray
                           ) -> tuple[list[float], tuple[float, float, float],
                                      tuple[float, float, float]]:
        """The numbers of :meth:`evaluate_matrix` as plain floats, for inner loops.

        Returns:
            (displacement (6 floats), p_TE' (x, y, z), rpy of the representation used).
        """
        H = self._H_TW @ X_WE_matrix
        if not self._H_EEp_is_identity:
            H = H @ self._H_EEp
        return self._displacement_from_rows(H.tolist())

    def displacement_lists_batch(self, X_WE_matrices: np.ndarray) -> list[tuple]:
        """:meth:`displacement_lists` of every pose of a (B, 4, 4) stack: the same numbers
        (the two pose products are one stacked matmul each, the same BLAS call per item when
        the items have the layout of one pose, e.g. Drake's column-major matrices)."""
        H = self._H_TW @ X_WE_matrices
        if not self._H_EEp_is_identity:
            H = H @ self._H_EEp
        return [self._displacement_from_rows(rows) for rows in H.tolist()]

    def _displacement_from_rows(self, H_rows: list) -> tuple:
        # The scalar core of displacement_lists, from the rows of X_TE' (nested lists).
        (r00, _r01, r02, x), (r10, r11, r12, y), (r20, r21, r22, z), _ = H_rows
        out = [0.0] * 6
        p = (x, y, z)
        for i, lower, upper in self._translation_rows:
            v = p[i]
            if v > upper:
                out[i] = v - upper
            elif v < lower:
                out[i] = v - lower
        rpy = (0.0, 0.0, 0.0)
        if self._any_rotation_bounded:
            c = math.hypot(r00, r10)
            pitch = math.atan2(-r20, c)
            if c < 1e-12:  # gimbal lock (see rpy_from_rotation_matrix)
                roll, yaw = math.atan2(-r12, r11), 0.0
            else:
                roll, yaw = math.atan2(r21, r22), math.atan2(r10, r00)
            rpy = (roll, pitch, yaw)
            d = _angle_residuals(self._angle_rows, rpy)
            if d[0] or d[1] or d[2]:
                # The other representation of the same rotation may be closer to the bounds.
                alt = (wrap_angle(roll + math.pi), math.pi - pitch, wrap_angle(yaw + math.pi))
                d_alt = _angle_residuals(self._angle_rows, alt)
                if (d_alt[0] ** 2 + d_alt[1] ** 2 + d_alt[2] ** 2
                        < d[0] ** 2 + d[1] ** 2 + d[2] ** 2):
                    d, rpy = d_alt, alt
            out[3], out[4], out[5] = d
        return out, (x, y, z), rpy

    def displacement_rate_matrix(self, evaluation: TsrEvaluation,
                                 rows: Sequence[int] = range(6), *,
                                 band_slopes: bool = True) -> np.ndarray:
        """d(displacement)/dt as a linear map of E's spatial velocity [w_WE; v_WE] (in W).

        The translation rows are R_TW * (v_WE + w_WE x r_W), the velocity of E''s origin rotated
        into T (r_W = R_WE * p_EE', from E's origin to E''s); the rotation rows are
        N(rpy) * R_TW * w_WE with N the rpy rate map (:func:`rpy_rate_matrix`). Each row is
        multiplied by its band slope (0 inside the band, 1 outside), so the rows of satisfied
        bounds are zero; with ``band_slopes=False`` they are not: the rate of the displacement
        coordinates themselves (p_TE' and the rpy of the evaluated representation), which is
        what the band form of :class:`~ipd_drake.manifolds.pose.TsrResidual` needs.

        Args:
            evaluation: from :meth:`evaluate_matrix` at the pose of interest.
            rows: the displacement rows wanted, in order (default all six).
            band_slopes: multiply by the band slopes (zero rows inside the band).

        Returns:
            (len(rows), 6) matrix; columns: angular velocity (3), then translational (3).
        """
        out = self.rate_rows(evaluation.displacement.tolist(), evaluation.rpy,
                             evaluation.X_WE_matrix, rows, band_slopes=band_slopes)
        return np.array(out).reshape(len(out), 6)

    def rate_rows(self, displacement: Sequence[float], rpy: Sequence[float],
                  X_WE_matrix: np.ndarray, rows: Sequence[int] = range(6), *,
                  band_slopes: bool = True) -> list[list[float]]:
        """The rows of :meth:`displacement_rate_matrix` as lists of floats, from the numbers
        of :meth:`displacement_lists` (for inner loops that stack several residuals)."""
        d = displacement
        R = self._R_TW_rows
        out = []
        trans_cols = None
        rot_rows = None
        for i in rows:
            if band_slopes and not d[i]:
                out.append([0.0] * 6)
            elif i < 3:
                if trans_cols is None:
                    if self._p_EEp_is_zero:
                        trans_cols = [[0.0, 0.0, 0.0] + R[k] for k in range(3)]
                    else:
                        rx, ry, rz = (X_WE_matrix[:3, :3] @ self._p_EEp).tolist()
                        # R_TW (w x r) = -R_TW [r]x w
                        trans_cols = [[-a[1] * rz + a[2] * ry, a[0] * rz - a[2] * rx,
                                       -a[0] * ry + a[1] * rx] + a for a in R]
                out.append(trans_cols[i])
            else:
                if rot_rows is None:
                    _, pitch, yaw = rpy
                    sp, cp = math.sin(pitch), math.cos(pitch)
                    if abs(cp) < _GIMBAL_COS:  # gimbal lock: keep the rates finite
                        cp = math.copysign(_GIMBAL_COS, cp)
                    sy, cy = math.sin(yaw), math.cos(yaw)
                    rot_rows = ((cy / cp, sy / cp, 0.0), (-sy, cy, 0.0),
                                (cy * sp / cp, sy * sp / cp, 1.0))  # N, made rows on demand
                n0, n1, n2 = rot_rows[i - 3]
                (a0, a1, a2), (b0, b1, b2), (c0, c1, c2) = R
                out.append([n0 * a0 + n1 * b0 + n2 * c0, n0 * a1 + n1 * b1 + n2 * c1,
                            n0 * a2 + n1 * b2 + n2 * c2, 0.0, 0.0, 0.0])
        return out

    def displacement(self, X_WE: RigidTransform) -> np.ndarray:
        """(6,) signed amount past each bound (0 inside; free rows always 0).

        Rows: x, y, z (m, along T's axes) of p_TE', then roll, pitch, yaw (rad) of R_TE',
        compared modulo 2*pi.
        """
        return self.evaluate_matrix(X_WE.GetAsMatrix4()).displacement

    def distance(self, X_WE: RigidTransform) -> float:
        """Euclidean norm of :meth:`displacement` (mixes m and rad, as Berenson's distance does)."""
        return float(np.linalg.norm(self.displacement(X_WE)))

    def contains(self, X_WE: RigidTransform, tol: float | Sequence[float] = 1e-9) -> bool:
        """True when every |displacement_i| <= tol_i (tol a scalar or (6,), m and rad)."""
        return bool(np.all(np.abs(self.displacement(X_WE)) <= np.asarray(tol, dtype=float)))

    # ------------------------------------------------------------------------ sampling
    def sample_displacement(self, rng: np.random.Generator, *,
                            translation_box: np.ndarray | None = None) -> np.ndarray:
        """(6,) a displaced pose [x, y, z, roll, pitch, yaw] drawn uniformly within the bounds.

        Free angle rows are drawn in [-pi, pi). Uniform in RPY is not uniform on SO(3).

        Args:
            rng: the random generator.
            translation_box: optional (3, 2) finite [lower, upper] (m, along T's axes) that
                replaces the infinite ends of the translation bounds for sampling.

        Raises:
            ValueError: a translation row is unbounded and no finite ``translation_box`` end
                replaces it.
        """
        lo = self.bounds[:, 0].copy()
        hi = self.bounds[:, 1].copy()
        if translation_box is not None:
            box = np.asarray(translation_box, dtype=float)
            if box.shape != (3, 2):
                raise ValueError(f"translation_box must have shape (3, 2), got {box.shape}")
            lo[:3] = np.where(np.isinf(lo[:3]), box[:, 0], lo[:3])
            hi[:3] = np.where(np.isinf(hi[:3]), box[:, 1], hi[:3])
        for i in range(3):
            if not (np.isfinite(lo[i]) and np.isfinite(hi[i])):
                raise ValueError(f"cannot sample bounds row {i} ({DIMENSION_NAMES[i]}): "
                                 f"[{lo[i]}, {hi[i]}] is unbounded; pass translation_box")
            if lo[i] > hi[i]:
                raise ValueError(f"bounds row {i} ({DIMENSION_NAMES[i]}) clipped by "
                                 f"translation_box is empty: [{lo[i]}, {hi[i]}]")
        free = ~self._bounded[3:]
        lo[3:] = np.where(free, -math.pi, lo[3:])
        hi[3:] = np.where(free, math.pi, hi[3:])
        return rng.uniform(lo, hi)

    def pose_from_displacement(self, xyzrpy_TE: Sequence[float]) -> RigidTransform:
        """X_WE = X_WT * X_TE'(xyzrpy) * X_TE for a displacement [x, y, z, roll, pitch, yaw]."""
        return self.X_WT @ pose_from_xyzrpy(xyzrpy_TE) @ self.X_TE

    def sample_pose(self, rng: np.random.Generator, *,
                    translation_box: np.ndarray | None = None) -> RigidTransform:
        """An end-effector pose X_WE inside the TSR (see :meth:`sample_displacement`)."""
        return self.pose_from_displacement(
            self.sample_displacement(rng, translation_box=translation_box))


class TsrSet:
    """Several TSRs that must all hold at once (their conjunction): displacements are stacked.

    Not a Berenson "TSR chain" (a serial composition of TSRs, for articulated objects): every
    member here constrains the same end-effector pose X_WE independently.
    """

    def __init__(self, tsrs: Sequence[Tsr], *, name: str = ""):
        tsrs = tuple(tsrs)
        for t in tsrs:
            if not isinstance(t, Tsr):
                raise TypeError(f"TsrSet members must be Tsr, got {type(t).__name__}")
        self.tsrs = tsrs
        self.name = str(name)

    def __len__(self) -> int:
        return len(self.tsrs)

    def __iter__(self) -> Iterator[Tsr]:
        return iter(self.tsrs)

    def __repr__(self) -> str:
        return f"TsrSet({self.name!r}, {list(self.tsrs)!r})"

    @property
    def bounded(self) -> np.ndarray:
        """(6 * len,) mask of constrained rows, member after member."""
        if not self.tsrs:
            return np.zeros(0, dtype=bool)
        return np.concatenate([t.bounded for t in self.tsrs])

    def displacement(self, X_WE: RigidTransform) -> np.ndarray:
        """(6 * len,) the members' displacements, stacked in order."""
        if not self.tsrs:
            return np.zeros(0)
        M = X_WE.GetAsMatrix4()
        return np.concatenate([t.evaluate_matrix(M).displacement for t in self.tsrs])

    def distance(self, X_WE: RigidTransform) -> float:
        """Norm of the stacked displacement."""
        return float(np.linalg.norm(self.displacement(X_WE)))

    def contains(self, X_WE: RigidTransform, tol: float | Sequence[float] = 1e-9) -> bool:
        """True when every member contains X_WE (tol a scalar or (6,), applied to each)."""
        return all(t.contains(X_WE, tol) for t in self.tsrs)


def pose_from_xyzrpy(xyzrpy: Sequence[float]) -> RigidTransform:
    """RigidTransform from [x, y, z (m), roll, pitch, yaw (rad)] (Drake's extrinsic x-y-z RPY)."""
    v = np.asarray(xyzrpy, dtype=float)
    if v.shape != (6,) or not np.isfinite(v).all():
        raise ValueError(f"expected 6 finite numbers [x, y, z, roll, pitch, yaw], got {xyzrpy!r}")
    return RigidTransform(RollPitchYaw(v[3:]), v[:3])


def xyzrpy_from_pose(X: RigidTransform) -> np.ndarray:
    """(6,) [x, y, z, roll, pitch, yaw] of a pose (Drake's RPY, |pitch| <= pi/2)."""
    return np.concatenate([X.translation(), RollPitchYaw(X.rotation()).vector()])


def rotation_from_quaternion_xyzw(xyzw: Sequence[float]) -> RotationMatrix:
    """RotationMatrix from a quaternion in ROS order (x, y, z, w), normalised first."""
    q = np.asarray(xyzw, dtype=float)
    n = float(np.linalg.norm(q)) if q.shape == (4,) else 0.0
    if not (np.isfinite(n) and n > 1e-9):
        raise ValueError(f"expected a non-zero quaternion (x, y, z, w), got {xyzw!r}")
    x, y, z, w = (q / n).tolist()
    return RotationMatrix(Quaternion(w=w, x=x, y=y, z=z))
