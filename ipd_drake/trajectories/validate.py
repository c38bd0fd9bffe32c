"""Re-validation of what a robot would execute: the timed trajectory, sample by sample.

A plan's waypoints were checked by the planner; the timed trajectory between them is a different
curve (a spline, sampled at the control rate). :func:`validate_trajectory` checks the motion a
controller would be sent:

* **limits**, at every sample (the control rate): positions inside the position limits, and
  velocities, accelerations and the finite-difference velocity of consecutive positions (which
  catches a jump the stored velocities do not show) within the velocity and acceleration limits;
* **constraints**, at every sample: within tolerance of its segment's constraint (max_i
  |r_i| / tol_i <= 1; a boundary sample, an intersection point, against both segments'
  constraints). With ``constraint_from_manifold`` (the default; off under
  ``--strict-intersection-points``) a segment whose intersection point is off its constraint
  (a KF point: our CBiRRT2 steps onto the manifold from such a root, see the README's "KF
  question") is checked from its first sample within tolerance on (and, for an off-manifold
  end point, up to its last); the steps between the point and the manifold are not, and a
  segment with no sample within tolerance fails. OO and CO points lie on the manifolds, so
  their segments are checked at every sample either way;
* **collisions**, finer than the control rate where the motion is fast: every sample farther
  than ``collision_step`` (in any coordinate) from the last checked configuration, and the
  positions linearly interpolated between consecutive samples so that no coordinate moves more
  than ``collision_step`` between two checks, each checked with the segment's validity callable
  (collision-free, inside the scene); a segment check with ``are_valid_fn`` takes the
  segment's configurations in one batch (one call into Drake), with the same answer.

Constraint values are computed with the constraint's unchecked evaluation after one validation
of all samples (:func:`~ipd_drake.manifolds.constraints.normalized_violations`, the same
numbers as sample by sample).

The first failing check is the reason (``success=False``), as the trial rows report it.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence

import numpy as np

from ipd_drake.manifolds.constraints import ManifoldConstraint, normalized_violations
from ipd_drake.trajectories.limits import JointLimits
from ipd_drake.trajectories.timed import TimedTrajectory


@dataclasses.dataclass
class ValidationOptions:
    """Options of :func:`validate_trajectory`."""

    # The largest change of any coordinate between two collision checks (units of q: rad, m,
    # px); the trajectory's own samples are interpolated to it.
    collision_step: float = 0.01
    # Relative slack on the velocity and acceleration limits (rounding; dimensionless).
    limit_tolerance: float = 1e-3
    # Absolute slack on the position limits (units of q).
    position_tolerance: float = 1e-9
    # A sample passes its constraint when max_i |r_i| / tol_i is at most this (dimensionless).
    constraint_scale: float = 1.0
    # Check a segment whose intersection point (first or last sample) is off its constraint
    # from its first (up to its last) sample within tolerance only (see the module docstring);
    # False (--strict-intersection-points): every sample.
    constraint_from_manifold: bool = True

    def validate(self) -> None:
        if not (math.isfinite(self.collision_step) and self.collision_step > 0):
            raise ValueError(f"collision_step must be > 0, got {self.collision_step!r}")
        if not (self.limit_tolerance >= 0 and self.position_tolerance >= 0
                and self.constraint_scale > 0):
            raise ValueError("tolerances must be >= 0 and constraint_scale > 0")


@dataclasses.dataclass
class SegmentCheck:
    """What one segment's samples must satisfy."""

    # The segment's constraint (value and tolerance).
    constraint: ManifoldConstraint
    # q -> whether q is collision-free and inside the scene (the segment's scene: its holder).
    is_valid_fn: Callable[[np.ndarray], bool]
    # Q (M, nq) -> (M,) is_valid_fn of every row, in one batch (None: one at a time).
    are_valid_fn: Callable[[np.ndarray], np.ndarray] | None = None


@dataclasses.dataclass
class ValidationResult:
    """The outcome of :func:`validate_trajectory`."""

    success: bool
    # "" on success; otherwise the first failing check, with its segment and time.
    reason: str
    # Largest |q'| / limit over samples and coordinates (dimensionless).
    peak_speed_share: float
    # Largest |q''| / limit over samples and coordinates (dimensionless).
    peak_acceleration_share: float
    # Largest max_i |r_i| / tol_i over the samples (dimensionless).
    max_constraint_violation: float
    # Configurations checked for collisions (count).
    collision_checks: int


def _segment_of_samples(times: np.ndarray, segment_times: np.ndarray) -> np.ndarray:
    """(N,) the segment each sample belongs to (a boundary sample: the segment it ends)."""
    k = np.searchsorted(segment_times, times, side="left") - 1
    return np.clip(k, 0, len(segment_times) - 2)


def _limit_failure(name: str, share: np.ndarray, times: np.ndarray, names: Sequence[str],
                   tolerance: float) -> str:
    if share.size == 0 or share.max() <= 1.0 + tolerance:
        return ""
    i, j = np.unravel_index(share.argmax(), share.shape)
    return (f"{name} of {names[j]} at {share.max():.3g} x its limit at t = {times[i]:.2f} s")


def _interpolated(Q: np.ndarray, chosen: np.ndarray) -> np.ndarray:
    """The configurations of ``chosen`` rows (sample i, piece p of n): Q[i] + p / n (Q[i + 1] -
    Q[i]), the sample itself for p = 0."""
    i, p, n = chosen[:, 0], chosen[:, 1], chosen[:, 2]
    out = Q[i].copy()
    moving = p > 0
    if moving.any():
        f = (p[moving] / n[moving])[:, None]
        out[moving] = Q[i[moving]] + f * (Q[i[moving] + 1] - Q[i[moving]])
    return out


def _collision_configurations(Q: np.ndarray, times: np.ndarray, segment: np.ndarray,
                              step: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Which configurations the collision check takes (see the module docstring), in order.

    Each straight piece between consecutive samples i, i + 1 is cut into n = ceil(max |Q[i + 1]
    - Q[i]| / step) pieces; their starts Q[i] + p / n (Q[i + 1] - Q[i]) and the last sample are
    the candidates, and a candidate is checked unless it lies within ``step`` (in every
    coordinate) of the last one checked in its segment (the last sample is always checked).

    Returns:
        (C, 3) rows (sample i, piece p, pieces n) of the checked configurations, their times (C,)
        (s) and the segment (C,) whose scene checks each (an edge's: the segment of its end).
    """
    N = len(Q)
    if N > 1:
        pieces = np.maximum(1, np.ceil(np.abs(np.diff(Q, axis=0)).max(axis=1) / step)
                            ).astype(np.int64)
    else:
        pieces = np.zeros(0, dtype=np.int64)
    edge = np.repeat(np.arange(N - 1), pieces)
    piece = np.arange(edge.size) - np.repeat(np.cumsum(pieces) - pieces, pieces)
    rows = np.column_stack([np.concatenate([edge, [N - 1]]), np.concatenate([piece, [0]]),
                            np.concatenate([pieces[edge], [1]])])
    owner = np.concatenate([segment[edge + 1], segment[N - 1:]])
    candidates = _interpolated(Q, rows)
    M = len(rows)
    chosen = []
    j = 0
    # The greedy scan in floats (the same comparisons as on the arrays: |c_k - c_j| >= step in
    # some coordinate, or another segment), one candidate at a time: most are one or two apart.
    # One flat list of floats (untracked by the garbage collector: a list per row would be
    # thousands of live containers, and the collections they trigger in a trial's process
    # cost more than the scan).
    flat = candidates.ravel().tolist()
    nq = candidates.shape[1]
    owners = owner.tolist()
    while j < M:
        chosen.append(j)
        if j == M - 1:
            break
        # the next candidate not within step of candidate j: a new segment, the last sample,
        # or one step away
        cj, oj = flat[j * nq:(j + 1) * nq], owners[j]
        k = j + 1
        while k < M and owners[k] == oj and not any(
                abs(a - b) >= step for a, b in zip(flat[k * nq:(k + 1) * nq], cj, strict=True)):
            k += 1
        j = k if k < M else M - 1
    chosen = np.array(chosen, dtype=np.int64)
    dt = np.diff(times)
    i, p, n = rows[chosen, 0], rows[chosen, 1], rows[chosen, 2]
    where = times[i] + np.where(i < N - 1, p / n * np.concatenate([dt, [0.0]])[i], 0.0)
    return rows[chosen], where, owner[chosen]


def validate_trajectory(trajectory: TimedTrajectory, checks: Sequence[SegmentCheck],
                        limits: JointLimits, options: ValidationOptions | None = None,
                        *, wrap_fn: Callable[[np.ndarray], np.ndarray] | None = None
                        ) -> ValidationResult:
    """Checks every sample of ``trajectory`` (see the module docstring).

    Args:
        trajectory: the timed trajectory (its segment_times name the segments).
        checks: one per segment.
        limits: every coordinate's limits.
        options: collision resolution and tolerances.
        wrap_fn: maps a sample to the configuration the checks take (e.g. a heading wrapped to
            (-pi, pi]); the identity when None. A ``wrap_fn.batch`` (the same map on a
            (M, nq) array) is used when it has one.

    Returns:
        A ValidationResult; success=False names the first failing check.
    """
    options = options or ValidationOptions()
    options.validate()
    T = trajectory
    K = len(T.segment_times) - 1
    if len(checks) != K:
        raise ValueError(f"{len(checks)} segment checks for {K} segments")
    times, Q = np.asarray(T.times, float), np.asarray(T.positions, float)
    v_share = np.abs(T.velocities) / limits.velocity
    a_share = np.abs(T.accelerations) / limits.acceleration
    dt = np.diff(times)
    fd_share = (np.abs(np.diff(Q, axis=0)) / dt[:, None] / limits.velocity
                if len(times) > 1 else np.zeros((0, limits.nq)))
    peak_v = float(v_share.max()) if v_share.size else 0.0
    peak_a = float(a_share.max()) if a_share.size else 0.0
    segment = _segment_of_samples(times, np.asarray(T.segment_times, float))
    worst_violation, collision_checks = 0.0, 0

    def result(reason: str) -> ValidationResult:
        return ValidationResult(not reason, reason, peak_v, peak_a, worst_violation,
                                collision_checks)

    low = limits.lower - options.position_tolerance
    high = limits.upper + options.position_tolerance
    outside = (Q < low) | (Q > high)
    if outside.any():
        i, j = np.argwhere(outside)[0]
        return result(f"position of {limits.names[j]} = {Q[i, j]:.4g} outside its limits "
                      f"[{limits.lower[j]:.4g}, {limits.upper[j]:.4g}] at t = {times[i]:.2f} s")
    for name, share, at in (("velocity", v_share, times), ("acceleration", a_share, times),
                            ("finite-difference velocity", fd_share, times[1:])):
        reason = _limit_failure(name, share, at, limits.names, options.limit_tolerance)
        if reason:
            return result(reason)
    wrap_rows = None
    if wrap_fn is not None:
        batch_wrap = getattr(wrap_fn, "batch", None)  # the same map on a (M, nq) array

        def wrap_rows(C: np.ndarray) -> np.ndarray:
            if batch_wrap is not None:
                return batch_wrap(C)
            return np.array([wrap_fn(q) for q in C]).reshape(C.shape)

    W = Q if wrap_rows is None else wrap_rows(Q)
    # Sample i belongs to segment[i]; a boundary sample (an intersection point) inside the
    # trajectory also to the segment it starts.
    boundary = np.isin(np.round(times * 1e9).astype(np.int64),
                       np.round(np.asarray(T.segment_times) * 1e9).astype(np.int64))
    boundary[[0, -1]] = False
    starts_next = boundary & (segment + 1 < K)
    failures = []  # (sample, segment, violation)
    for s, check in enumerate(checks):
        own = np.flatnonzero((segment == s) | (starts_next & (segment == s - 1)))
        if not own.size:
            continue
        violation = normalized_violations(check.constraint, W[own])
        first, last = 0, own.size
        within = np.flatnonzero(violation <= options.constraint_scale)
        if options.constraint_from_manifold and within.size:
            # the steps from / to an off-manifold intersection point are left out
            first, last = int(within[0]), int(within[-1]) + 1
        checked = violation[first:last]
        if checked.size:
            worst_violation = max(worst_violation, float(checked.max()))
        bad = np.flatnonzero(checked > options.constraint_scale)
        if bad.size:
            j = first + int(bad[0])
            failures.append((int(own[j]), s, float(violation[j])))
    if failures:
        i, s, violation = min(failures)
        return result(f"segment {s}: {violation:.3g} x its constraint's tolerance at "
                      f"t = {times[i]:.2f} s")
    chosen, where, owner = _collision_configurations(Q, times, segment, options.collision_step)
    for k in np.unique(owner):  # segments in order (owner is non-decreasing)
        rows = np.flatnonzero(owner == k)
        C = _interpolated(Q, chosen[rows])
        if wrap_rows is not None:
            C = wrap_rows(C)
        batch = checks[k].are_valid_fn
        if batch is not None:
            free = np.asarray(batch(C), dtype=bool)
            blocked = np.flatnonzero(~free)
            first_bad = int(blocked[0]) if blocked.size else -1
        else:
            first_bad = next((j for j, q in enumerate(C) if not checks[k].is_valid_fn(q)), -1)
        if first_bad >= 0:
            collision_checks += first_bad + 1
            return result(f"segment {k}: in collision (or outside the scene) at "
                          f"t = {where[rows[first_bad]]:.2f} s")
        collision_checks += len(rows)
    return result("")
