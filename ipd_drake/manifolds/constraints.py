"""Manifold constraints C(q) = 0 as value + Jacobian, their combination, and projection.

A constraint (the :class:`ManifoldConstraint` protocol) maps a configuration ``q`` of size
``ambient_dim`` to a residual of size ``codim`` that is zero on the manifold, with a per-component
``tolerance`` (same units as the residual). Inequalities (``lo <= g(q) <= hi``) are written as
the distance past the nearest bound, ``g - clip(g, lo, hi)``, which is zero inside the band, so
every constraint is an equality on its residual and one projection routine serves them all.

The same band can also be written in **band form** (the :class:`BandForm` protocol): the smooth
function g itself with its bounds, ``lower <= g(q) <= upper``, and g's Jacobian, which is not
zero inside the band. Planners that need a full-rank constraint of fixed codimension (OMPL's
atlas spaces) use it through a slack variable: g(q) - s = 0 with s held in [lower, upper]
(:mod:`ipd_drake.planning.ompl_planners`). Every constraint of this package has one.

Projection (:func:`project`) is the Jacobian pseudo-inverse / damped-least-squares iteration used
by CBiRRT2 (Berenson et al., 2011) and by the paper's Domain I protocol. Wrapped in a
:class:`MovingCoordinatesConstraint` a constraint is projected over some coordinates only (the
others stay bitwise unchanged).

Inner loops. A constraint may also offer ``value_unchecked(q)`` and ``jacobian_unchecked(q)``:
the same numbers for a q its caller has validated (a finite float (nq,) array), without the
per-call checks (:class:`~ipd_drake.manifolds.pose.FrameConstraint` has them, and the
combinations here pass them on). :func:`project` validates its start once and then calls
those; every iterate it makes is finite (a non-finite step ends it as a failure).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from typing import Protocol, runtime_checkable

import numpy as np
from scipy.linalg import lapack

#: ``clip_ufunc(q, lower, upper)``: the ufunc ``np.clip`` calls (the same numbers, without its
#: Python wrappers), for inner loops.
try:
    from numpy._core.umath import clip as clip_ufunc
except ImportError:  # numpy < 2
    try:
        from numpy.core.umath import clip as clip_ufunc
    except ImportError:
        clip_ufunc = np.clip

_TWO_PI = 2.0 * math.pi
#: ``x.all()`` of a bool array without the method's Python wrapper, for inner loops.
_all = np.logical_and.reduce


def wrap_angle(a):
    """Wraps radians to (-pi, pi] (a float for a scalar, an array for an array).

    The one angle wrap of the package (headings, TSR angle rows, joint differences).
    """
    if isinstance(a, (float, int)):
        return float(a) if -math.pi < a <= math.pi else math.pi - (math.pi - a) % _TWO_PI
    a = np.asarray(a, dtype=float)
    inside = (a > -np.pi) & (a <= np.pi)
    if inside.all():  # the common case: np.where would copy a
        return a.copy()
    return np.where(inside, a, np.pi - np.mod(np.pi - a, _TWO_PI))


@runtime_checkable
class ManifoldConstraint(Protocol):
    """A constraint manifold {q : value(q) = 0} with a Jacobian and a tolerance."""

    @property
    def ambient_dim(self) -> int:
        """Size nq of the configuration."""
        ...

    @property
    def codim(self) -> int:
        """Size of the residual."""
        ...

    @property
    def tolerance(self) -> np.ndarray:
        """(codim,) per-component tolerance on |value(q)|, in the residual's units."""
        ...

    def value(self, q: np.ndarray) -> np.ndarray:
        """(codim,) residual; zero on the manifold."""
        ...

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """(codim, nq) derivative of value at q."""
        ...


@runtime_checkable
class BandForm(Protocol):
    """The smooth form of a constraint: ``band_lower <= band_value(q) <= band_upper`` row by row.

    It describes the same set as the constraint's residual (the residual is zero exactly where
    every row is within its bounds, up to rounding) with a function g that is smooth across the
    band, so its Jacobian has full rank where the residual's is zero. A row with equal bounds
    is an equality g(q) = bound. Infinite bounds mean one-sided rows.
    """

    @property
    def band_lower(self) -> np.ndarray:
        """(m,) lower bounds of g (-inf allowed), in g's units."""
        ...

    @property
    def band_upper(self) -> np.ndarray:
        """(m,) upper bounds of g (+inf allowed), in g's units."""
        ...

    @property
    def band_tolerance(self) -> np.ndarray:
        """(m,) tolerance on g past a bound, in g's units: ``g <= upper + band_tolerance`` is
        the residual's ``|value| <= tolerance`` at that bound."""
        ...

    def band_value(self, q: np.ndarray) -> np.ndarray:
        """(m,) g(q)."""
        ...

    def band_jacobian(self, q: np.ndarray) -> np.ndarray:
        """(m, nq) derivative of g at q."""
        ...


def band_violation(constraint: BandForm, q: np.ndarray) -> float:
    """max_i (distance of g_i(q) past its bounds) / band_tolerance_i; 0 inside every band."""
    lower, upper = constraint.band_lower, constraint.band_upper
    if lower.size == 0:
        return 0.0
    g = constraint.band_value(q)
    past = np.maximum(lower - g, 0.0) + np.maximum(g - upper, 0.0)
    return float(np.max(past / constraint.band_tolerance))


def is_satisfied(constraint: ManifoldConstraint, q: np.ndarray, *, scale: float = 1.0) -> bool:
    """True when every |residual component| <= scale * tolerance."""
    if constraint.codim == 0:
        return True
    return bool(np.all(np.abs(constraint.value(q)) <= scale * constraint.tolerance))


def normalized_violation(constraint: ManifoldConstraint, q: np.ndarray) -> float:
    """max_i |value_i(q)| / tolerance_i: <= 1 means within tolerance."""
    if constraint.codim == 0:
        return 0.0
    return float(np.max(np.abs(constraint.value(q)) / constraint.tolerance))


def normalized_violations(constraint: ManifoldConstraint, Q: np.ndarray) -> np.ndarray:
    """(M,) :func:`normalized_violation` of every row of Q (M, ambient_dim), the same numbers,
    with Q validated once and the constraint's unchecked value (see the module: inner loops).

    Raises:
        ValueError: Q is not a finite (M, ambient_dim) array.
    """
    Q = np.asarray(Q, dtype=float)
    if Q.ndim != 2 or Q.shape[1] != constraint.ambient_dim:
        raise ValueError(f"Q must have shape (M, {constraint.ambient_dim}), got {Q.shape}")
    if constraint.codim == 0:
        return np.zeros(len(Q))
    if not np.isfinite(Q).all():
        raise ValueError("Q has a NaN or infinite value")
    tolerance = constraint.tolerance
    values = getattr(constraint, "values_unchecked", None)
    if values is not None:  # the constraint's batch of the same values
        return (np.abs(values(Q)) / tolerance).max(axis=1) if len(Q) else np.zeros(0)
    value = unchecked_functions(constraint)[0]
    return np.array([float(np.max(np.abs(value(q)) / tolerance)) for q in Q])


class Unconstrained:
    """The empty constraint set (codim 0)."""

    def __init__(self, ambient_dim: int):
        self._nq = int(ambient_dim)

    @property
    def ambient_dim(self) -> int:
        return self._nq

    @property
    def codim(self) -> int:
        return 0

    @property
    def tolerance(self) -> np.ndarray:
        return np.zeros(0)

    def value(self, q: np.ndarray) -> np.ndarray:
        return np.zeros(0)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        return np.zeros((0, self._nq))

    # band form (:class:`BandForm`): no rows
    band_lower = band_upper = band_tolerance = property(lambda self: np.zeros(0))

    def band_value(self, q: np.ndarray) -> np.ndarray:
        return np.zeros(0)

    def band_jacobian(self, q: np.ndarray) -> np.ndarray:
        return np.zeros((0, self._nq))

    def __repr__(self) -> str:
        return f"Unconstrained(nq={self._nq})"


class StackedConstraint:
    """Several constraints that must hold together: residuals and Jacobians are stacked."""

    def __init__(self, constraints: Sequence[ManifoldConstraint]):
        if not constraints:
            raise ValueError("StackedConstraint needs at least one constraint; "
                             "use Unconstrained for the empty set")
        dims = {c.ambient_dim for c in constraints}
        if len(dims) != 1:
            raise ValueError(f"constraints disagree on the configuration size: {sorted(dims)}")
        self.constraints = tuple(constraints)
        self._nq = dims.pop()
        self._codim = sum(c.codim for c in constraints)
        self._tolerance = np.concatenate([c.tolerance for c in constraints])
        self._values = [unchecked_functions(c)[0] for c in self.constraints]
        self._jacobians = [unchecked_functions(c)[1] for c in self.constraints]

    @property
    def ambient_dim(self) -> int:
        return self._nq

    @property
    def codim(self) -> int:
        return self._codim

    @property
    def tolerance(self) -> np.ndarray:
        return self._tolerance

    def value(self, q: np.ndarray) -> np.ndarray:
        return np.concatenate([c.value(q) for c in self.constraints])

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        return np.vstack([c.jacobian(q) for c in self.constraints])

    def value_unchecked(self, q: np.ndarray) -> np.ndarray:
        """:meth:`value` for a validated q (see the module: inner loops)."""
        return np.concatenate([f(q) for f in self._values])

    def jacobian_unchecked(self, q: np.ndarray) -> np.ndarray:
        """:meth:`jacobian` for a validated q."""
        return np.vstack([f(q) for f in self._jacobians])

    # band form (:class:`BandForm`), stacked; every member must have one
    @property
    def band_lower(self) -> np.ndarray:
        return np.concatenate([_band(c).band_lower for c in self.constraints])

    @property
    def band_upper(self) -> np.ndarray:
        return np.concatenate([_band(c).band_upper for c in self.constraints])

    @property
    def band_tolerance(self) -> np.ndarray:
        return np.concatenate([_band(c).band_tolerance for c in self.constraints])

    def band_value(self, q: np.ndarray) -> np.ndarray:
        return np.concatenate([_band(c).band_value(q) for c in self.constraints])

    def band_jacobian(self, q: np.ndarray) -> np.ndarray:
        return np.vstack([_band(c).band_jacobian(q) for c in self.constraints])

    def __repr__(self) -> str:
        return f"StackedConstraint({list(self.constraints)!r})"


def _band(constraint) -> BandForm:
    if not isinstance(constraint, BandForm):
        raise TypeError(f"{constraint!r} has no band form (band_lower, band_upper, "
                        "band_tolerance, band_value, band_jacobian)")
    return constraint


class MovingCoordinatesConstraint:
    """A constraint restricted to the coordinates that move: fixed columns of J are zero.

    The residual is the wrapped constraint's; its Jacobian has the columns of the fixed
    coordinates (``moving[i]`` False) set to zero. The damped least-squares step of
    :func:`project` is ``-J^T (J J^T + lambda I)^-1 r``, so those coordinates get a zero step
    and stay **bitwise** unchanged (two arms and a base: the arm that waits keeps its posture
    while the others are projected). A residual that only fixed coordinates could reduce then
    stays unsatisfied: the projection reports failure instead of moving them.
    """

    def __init__(self, constraint: ManifoldConstraint, moving: Sequence[bool] | np.ndarray):
        """Wraps ``constraint``.

        Args:
            constraint: the constraint over all nq coordinates.
            moving: (nq,) bool, True for the coordinates the projection may change.
        """
        moving = np.asarray(moving)
        if moving.dtype != bool or moving.shape != (constraint.ambient_dim,):
            raise ValueError(f"moving must be a ({constraint.ambient_dim},) bool mask, got "
                             f"{moving.dtype} {moving.shape}")
        self.constraint = constraint
        self.moving = moving.copy()
        self.moving.flags.writeable = False
        self._fixed = np.flatnonzero(~self.moving)
        self._value, self._jacobian = unchecked_functions(constraint)

    @property
    def ambient_dim(self) -> int:
        return self.constraint.ambient_dim

    @property
    def codim(self) -> int:
        return self.constraint.codim

    @property
    def tolerance(self) -> np.ndarray:
        return self.constraint.tolerance

    def value(self, q: np.ndarray) -> np.ndarray:
        return self.constraint.value(q)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        J = np.array(self.constraint.jacobian(q), dtype=float)
        J[:, self._fixed] = 0.0
        return J

    def value_unchecked(self, q: np.ndarray) -> np.ndarray:
        """:meth:`value` for a validated q (see the module: inner loops)."""
        return self._value(q)

    def jacobian_unchecked(self, q: np.ndarray) -> np.ndarray:
        """:meth:`jacobian` for a validated q."""
        J = np.array(self._jacobian(q), dtype=float)
        J[:, self._fixed] = 0.0
        return J

    def __repr__(self) -> str:
        return (f"MovingCoordinatesConstraint({self.constraint!r}, "
                f"moving={int(self.moving.sum())}/{self.ambient_dim})")


def unchecked_functions(constraint: ManifoldConstraint
                        ) -> tuple[Callable[[np.ndarray], np.ndarray],
                                   Callable[[np.ndarray], np.ndarray]]:
    """(value, jacobian) of a constraint for validated configurations: its
    ``value_unchecked`` / ``jacobian_unchecked`` when it has them, else ``value`` / ``jacobian``
    (see the module: inner loops)."""
    return (getattr(constraint, "value_unchecked", constraint.value),
            getattr(constraint, "jacobian_unchecked", constraint.jacobian))


def combine(constraints: Sequence[ManifoldConstraint], ambient_dim: int) -> ManifoldConstraint:
    """The constraint that all of ``constraints`` hold (Unconstrained for an empty list)."""
    constraints = [c for c in constraints if c.codim > 0 or not isinstance(c, Unconstrained)]
    if not constraints:
        return Unconstrained(ambient_dim)
    if len(constraints) == 1:
        return constraints[0]
    return StackedConstraint(constraints)


@dataclasses.dataclass
class ProjectionOptions:
    """Options of :func:`project`."""

    # Converged when every |residual_i| <= tolerance_scale * tolerance_i (dimensionless).
    tolerance_scale: float = 0.01
    # Maximum Gauss-Newton iterations.
    max_iterations: int = 50
    # Damping lambda of the damped least-squares step (residual units squared); 0 = pseudo-inverse.
    damping: float = 1e-6
    # Largest step norm per iteration (configuration units); inf = no limit.
    max_step: float = float("inf")
    # Fraction of the damped least-squares step taken per iteration (dimensionless, in (0, 1]);
    # the authors' projection took 0.25 of it.
    step_fraction: float = 1.0
    # Give up when the configuration moves farther than this from the start (configuration
    # units); inf = no limit. CBiRRT2 rejects projections that travel far from the sample.
    max_travel: float = float("inf")
    # Outside [lower, upper]: False clips the iterate to the box (default); True gives up, as
    # the authors' projection did at joint limits.
    reject_outside_box: bool = False


@dataclasses.dataclass
class ProjectionResult:
    """Outcome of :func:`project`."""

    # True when the residual met the tolerance.
    success: bool
    # (nq,) the last iterate (the projected configuration when success).
    q: np.ndarray
    # Gauss-Newton iterations used.
    iterations: int
    # max_i |residual_i| / tolerance_i at q (dimensionless).
    violation: float
    # Why it stopped, "" on success.
    reason: str = ""


def project(q0: np.ndarray, constraint: ManifoldConstraint, *,
            options: ProjectionOptions | None = None,
            lower: np.ndarray | None = None, upper: np.ndarray | None = None,
            weights: np.ndarray | None = None,
            wrap: Callable[[np.ndarray], np.ndarray] | None = None) -> ProjectionResult:
    """Projects q0 onto the constraint manifold by damped least squares.

    Each iteration solves ``min |J dq + r|^2 + lambda |dq|^2`` for the residual r and Jacobian J
    (with optional per-coordinate ``weights``, a metric in which small-weight coordinates move
    more), clamps the step to ``options.max_step``, then clips to [lower, upper].

    q0 is validated here, once; the iterations then use the constraint's unchecked
    evaluations when it has them (see the module: inner loops).

    Args:
        q0: (nq,) start configuration.
        constraint: the manifold.
        options: tolerances and limits.
        lower, upper: optional (nq,) box (e.g. joint limits), enforced after every step.
        weights: optional (nq,) positive metric weights.
        wrap: optional function applied to each iterate (e.g. angle wrapping).

    Returns:
        A ProjectionResult; success=False with the reason when it did not converge.

    Raises:
        ValueError: q0 is not a finite (ambient_dim,) array.
    """
    q = np.array(q0, dtype=float)
    if constraint.codim == 0:
        return ProjectionResult(True, q, 0, 0.0)
    nq = constraint.ambient_dim
    if q.shape != (nq,):
        raise ValueError(f"q0 must have shape ({nq},), got {q.shape}")
    if not np.isfinite(q).all():
        raise ValueError(f"q0 has a NaN or infinite value: {q}")
    return project_unchecked(q, constraint, options=options, lower=lower, upper=upper,
                             weights=weights, wrap=wrap)


def project_unchecked(q: np.ndarray, constraint: ManifoldConstraint, *,
                      options: ProjectionOptions | None = None,
                      lower: np.ndarray | None = None, upper: np.ndarray | None = None,
                      weights: np.ndarray | None = None,
                      wrap: Callable[[np.ndarray], np.ndarray] | None = None
                      ) -> ProjectionResult:
    """:func:`project` for a start its caller has validated: a finite float (nq,) array that
    the projection may keep as its first iterate (the caller does not modify it after)."""
    options = options or ProjectionOptions()
    if constraint.codim == 0:
        return ProjectionResult(True, q, 0, 0.0)
    q_start = q
    value, jacobian = unchecked_functions(constraint)
    tolerance = constraint.tolerance
    tol = options.tolerance_scale * tolerance
    inv_w = None if weights is None else 1.0 / np.asarray(weights, dtype=float)
    damping = options.damping
    max_step = options.max_step
    step_fraction = options.step_fraction
    max_travel = options.max_travel
    max_iterations = options.max_iterations
    box = lower is not None or upper is not None
    if box:
        lo = lower if lower is not None else -np.inf
        hi = upper if upper is not None else np.inf
    for it in range(max_iterations + 1):
        r = value(q)
        if _all(np.abs(r) <= tol):
            return ProjectionResult(True, q, it, float((np.abs(r) / tolerance).max()))
        if it == max_iterations:
            break
        J = jacobian(q)
        Jw = J if inv_w is None else J * inv_w
        # dq = -Jw^T (Jw Jw^T + lambda I)^-1 r  (minimum-norm damped step)
        A = Jw @ Jw.T
        A.flat[:: A.shape[0] + 1] += damping
        y = _solve(A, r)
        dq = -(Jw.T @ y)
        if inv_w is not None:
            dq = dq * inv_w
        if step_fraction != 1.0:
            dq *= step_fraction
        norm = math.sqrt(dq.dot(dq))  # np.linalg.norm's own formula, bit for bit
        if not math.isfinite(norm):
            return ProjectionResult(False, q, it + 1, normalized_violation(constraint, q),
                                    "non-finite step")
        if norm > max_step:
            dq *= max_step / norm
        q = q + dq
        if wrap is not None:
            q = wrap(q)
        if box:
            if options.reject_outside_box and ((q < lo).any() or (q > hi).any()):
                return ProjectionResult(False, q, it + 1, normalized_violation(constraint, q),
                                        "left the box (joint limits)")
            q = clip_ufunc(q, lo, hi)
        if max_travel < np.inf:
            d = q - q_start
            if math.sqrt(d.dot(d)) > max_travel:
                return ProjectionResult(False, q, it + 1, normalized_violation(constraint, q),
                                        "moved farther than max_travel")
        if norm < 1e-14:
            break
    return ProjectionResult(False, q, max_iterations, normalized_violation(constraint, q),
                            "did not converge")


def project_batch_unchecked(starts: Sequence[np.ndarray], constraint: ManifoldConstraint, *,
                            options: ProjectionOptions | None = None,
                            lower: np.ndarray | None = None,
                            upper: np.ndarray | None = None) -> list[ProjectionResult]:
    """:func:`project_unchecked` of every start, the same results bit for bit, iterated together.

    Each iteration evaluates the residuals, rate rows and frame Jacobians of every start still
    iterating (forward kinematics one configuration at a time, the pose arithmetic stacked),
    then takes their damped least-squares steps in a few stacked numpy operations (matmul
    runs the same BLAS call per item as on one matrix, with the same memory layouts). It
    needs a constraint with ``batch_rows_unchecked(qs)`` (a :class:`~ipd_drake.manifolds.pose.
    FrameConstraint` of row-wise residuals: values, rate rows on request, Jacobians); any
    other constraint is projected start by start.

    Args:
        starts: validated starts (finite float (nq,) arrays the projection may keep).
        constraint, options, lower, upper: as for :func:`project`.
    """
    options = options or ProjectionOptions()
    batch_rows = getattr(constraint, "batch_rows_unchecked", None)
    if constraint.codim == 0 or batch_rows is None:
        return [project_unchecked(q, constraint, options=options, lower=lower, upper=upper)
                for q in starts]
    tolerance = constraint.tolerance
    tol = (options.tolerance_scale * tolerance).tolist()
    codim = constraint.codim
    damping = options.damping
    max_step = options.max_step
    step_fraction = options.step_fraction
    max_travel = options.max_travel
    max_iterations = options.max_iterations
    box = lower is not None or upper is not None
    if box:
        lo = lower if lower is not None else -np.inf
        hi = upper if upper is not None else np.inf
    diagonal = np.arange(codim)
    qs = list(starts)
    results: list[ProjectionResult | None] = [None] * len(qs)
    active = list(range(len(qs)))

    def failed(k: int, q: np.ndarray, iterations: int, reason: str) -> None:
        results[k] = ProjectionResult(False, q, iterations, normalized_violation(constraint, q),
                                      reason)

    for it in range(max_iterations + 1):
        if not active:
            break
        stepping, residuals, rates, jacobians = [], [], [], []
        values, rates_of, all_jacobians = batch_rows([qs[k] for k in active])
        for i, (k, r, J) in enumerate(zip(active, values, all_jacobians, strict=True)):
            q = qs[k]
            for v, t in zip(r, tol, strict=True):  # (np.abs(r) <= tol).all(), in floats
                if not abs(v) <= t:
                    break
            else:
                results[k] = ProjectionResult(True, q, it,
                                              float((np.abs(np.array(r)) / tolerance).max()))
                continue
            if it == max_iterations:
                failed(k, q, max_iterations, "did not converge")
                continue
            stepping.append(k)
            residuals.append(r)
            rates.append(rates_of(i))
            jacobians.append(J)
        if not stepping:
            break
        m = len(stepping)
        # The Jacobians stacked in their own layout (Drake's are column-major), so that every
        # item of the stacked matmul is the call the single projection makes.
        if all(J.flags.f_contiguous for J in jacobians):
            Js = np.stack([J.T for J in jacobians]).transpose(0, 2, 1)
        else:
            Js = np.stack(jacobians)
        Jw = np.array(rates).reshape(m, codim, 6) @ Js
        A = Jw @ Jw.transpose(0, 2, 1)
        A[:, diagonal, diagonal] += damping
        R = np.array(residuals)
        try:  # LAPACK's dgesv per item, as _solve calls it (the same numbers)
            Y = np.linalg.solve(A, R[:, :, None])[:, :, 0]
        except np.linalg.LinAlgError:  # a singular item: least squares for it, as _solve
            Y = np.array([_solve(A[i], R[i]) for i in range(m)])
        DQ = -(Jw.transpose(0, 2, 1) @ Y[:, :, None])[:, :, 0]
        if step_fraction != 1.0:
            DQ *= step_fraction
        norms = []
        for dq in DQ:
            norm = math.sqrt(dq.dot(dq))
            if norm > max_step:
                dq *= max_step / norm
            norms.append(norm)
        Q = np.array([qs[k] for k in stepping]) + DQ  # row by row q + dq
        outside = ((Q < lo).any(axis=1) | (Q > hi).any(axis=1) if box and
                   options.reject_outside_box else None)
        if box:
            Q = clip_ufunc(Q, lo, hi)
        still = []
        for i, k in enumerate(stepping):
            norm = norms[i]
            if not math.isfinite(norm):
                failed(k, qs[k], it + 1, "non-finite step")
                continue
            if outside is not None and outside[i]:
                failed(k, qs[k] + DQ[i], it + 1, "left the box (joint limits)")
                continue
            q = Q[i]
            if max_travel < np.inf:
                d = q - starts[k]
                if math.sqrt(d.dot(d)) > max_travel:
                    failed(k, q, it + 1, "moved farther than max_travel")
                    continue
            if norm < 1e-14:
                failed(k, q, max_iterations, "did not converge")
                continue
            qs[k] = q
            still.append(k)
        active = still
    return results


def _solve(A: np.ndarray, r: np.ndarray) -> np.ndarray:
    """A^-1 r by LAPACK's dgesv (what ``np.linalg.solve`` calls, bit for bit, without its
    Python checks); least squares when A is singular."""
    _, _, y, info = lapack.dgesv(A, r)
    if info != 0:
        return np.linalg.lstsq(A, r, rcond=None)[0]
    return y


def band_residual(g: np.ndarray | float, lower: float, upper: float) -> np.ndarray | float:
    """Distance of g past the nearest bound of [lower, upper] (0 inside), signed."""
    if np.ndim(g) == 0:
        g = float(g)
        return g - upper if g > upper else (g - lower if g < lower else 0.0)
    return g - np.clip(g, lower, upper)


def band_slope(g: np.ndarray | float, lower: float, upper: float) -> np.ndarray | float:
    """d band_residual / d g: 1 outside the band, 0 inside."""
    if np.ndim(g) == 0:
        return 1.0 if (g < lower or g > upper) else 0.0
    return np.where((g < lower) | (g > upper), 1.0, 0.0)


def finite_difference_jacobian(f: Callable[[np.ndarray], np.ndarray], q: np.ndarray,
                               h: float = 1e-6) -> np.ndarray:
    """Central-difference Jacobian of f at q (for tests and checks)."""
    q = np.asarray(q, dtype=float)
    f0 = np.asarray(f(q))
    J = np.zeros((f0.size, q.size))
    for i in range(q.size):
        dq = np.zeros_like(q)
        dq[i] = h
        J[:, i] = (np.asarray(f(q + dq)) - np.asarray(f(q - dq))) / (2 * h)
    return J
