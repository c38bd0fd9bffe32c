"""Manifold constraints C(q) = 0 as value + Jacobian, and their combination.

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

Projection onto a constraint is :mod:`ipd_drake.manifolds.projection`. Wrapped in a
:class:`MovingCoordinatesConstraint` a constraint is projected over some coordinates only (the
others stay bitwise unchanged).

Inner loops. A constraint may also offer ``value_unchecked(q)`` and ``jacobian_unchecked(q)``:
the same numbers for a q its caller has validated (a finite float (nq,) array), without the
per-call checks (:class:`~ipd_drake.manifolds.pose.FrameConstraint` has them, and the
combinations here pass them on), which the projection calls once it has validated its start.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Protocol, runtime_checkable

import numpy as np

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
