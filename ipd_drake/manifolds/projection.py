"""Projection onto a manifold constraint: damped least squares from a start configuration.

:func:`project` is the Jacobian pseudo-inverse / damped-least-squares iteration used by CBiRRT2
(Berenson et al., 2011) and by the paper's Domain I protocol, for any
:class:`~ipd_drake.manifolds.constraints.ManifoldConstraint`. It validates its start once and
then calls the constraint's unchecked evaluations when it has them (see
:mod:`ipd_drake.manifolds.constraints`: inner loops); every iterate it makes is finite (a
non-finite step ends it as a failure). :func:`project_batch_unchecked` iterates several starts
together, with the same results bit for bit.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence

import numpy as np
from scipy.linalg import lapack

from ipd_drake.manifolds.constraints import (
    ManifoldConstraint,
    _all,
    clip_ufunc,
    normalized_violation,
    unchecked_functions,
)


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
    damping, max_step, step_fraction, max_travel, max_iterations = _iteration_settings(options)
    box = lower is not None or upper is not None
    lo, hi = _box(lower, upper)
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
    damping, max_step, step_fraction, max_travel, max_iterations = _iteration_settings(options)
    box = lower is not None or upper is not None
    lo, hi = _box(lower, upper)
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



def _iteration_settings(options: ProjectionOptions) -> tuple[float, float, float, float, int]:
    """(damping, max_step, step_fraction, max_travel, max_iterations): the options an
    iteration reads, as locals of the loop."""
    return (options.damping, options.max_step, options.step_fraction, options.max_travel,
            options.max_iterations)


def _box(lower: np.ndarray | None, upper: np.ndarray | None):
    """The (lo, hi) a box clip uses; an absent bound is infinite."""
    return (lower if lower is not None else -np.inf, upper if upper is not None else np.inf)

def _solve(A: np.ndarray, r: np.ndarray) -> np.ndarray:
    """A^-1 r by LAPACK's dgesv (what ``np.linalg.solve`` calls, bit for bit, without its
    Python checks); least squares when A is singular."""
    _, _, y, info = lapack.dgesv(A, r)
    if info != 0:
        return np.linalg.lstsq(A, r, rcond=None)[0]
    return y
