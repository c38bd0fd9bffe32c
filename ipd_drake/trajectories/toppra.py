"""Time-parameterisation of planned segments: Drake's ``Toppra`` with a conservative fallback.

Each segment (waypoints from one intersection point to the next) is timed on its own, **from rest
to rest**: the robots stop at the start, at the goal and at every intersection point, the
simplest rule that is safe at a grasp, a release and a hand-over (the holder changes only while
nothing moves). Per segment:

1. **The path** q(s) is a shape-preserving cubic (``PiecewisePolynomial.CubicShapePreserving``,
   Fritsch-Carlson PCHIP) through the waypoints, s their cumulative joint-space chord length.
   Why this spline: between two consecutive waypoints each coordinate of a PCHIP is monotone
   and stays between the two waypoints' values (no overshoot), so the curve stays inside the
   box spanned by every planned edge, which the planner densified to 0.05 rad on the manifold.
   A natural or not-a-knot cubic through the same points overshoots at every corner (it can
   leave the manifold and the collision-free edges by more than the edge length) and a
   linear path with blends needs a blend radius per corner that Toppra's acceleration bound
   then dictates. PCHIP is C1, so Toppra sees a continuous path velocity. Coordinates that do
   not move in a segment (the waiting arm) stay bitwise constant.
2. **Toppra** (``Toppra`` + ``PathParameterizedTrajectory``) finds the time-optimal s(t) under
   every coordinate's velocity and acceleration limit, scaled by the margins of
   :class:`TimingOptions`. Toppra enforces them at its grid points only (dense inside the
   intervals where the spline bends, sparse where it is straight: see ``_gridpoints``);
   where its profile exceeds a full limit between grid points (sampled at the control
   rate), the profile is uniformly slowed by the factor that brings it within (velocities
   scale with 1/k, accelerations with 1/k^2).
3. **The fallback.** Toppra can fail on planner output (RobotLocomotion/drake issues 20619 and
   21381: dense splines, near-zero path velocities; the 1.51 wheel has no fix): no solution or
   an exception. Then s(t) is a
   trapezoid along the same spline, its cruise ``s' <= min_j v_j / max|q_j'(s)|`` and
   ``sqrt(a_j / (2 max|q_j''(s)|))`` and its ramps ``|s''| <= min_j a_j / (2 max|q_j'(s)|)``:
   ``|q''| <= |q_j''| s'^2 + |q_j'| |s''| <= a_j`` holds everywhere by construction, at the
   cost of speed. The reason is recorded per segment.

Every segment's duration is rounded up to a whole number of control periods (its s(t) slowed by
the ratio, which only lowers velocities and accelerations), so every segment boundary is a
sample of the fixed-rate grid and the concatenated samples are one fixed-rate trajectory.
"""

from __future__ import annotations

import dataclasses
import functools
import logging
import math
from collections.abc import Sequence

import numpy as np
from pydrake.multibody.optimization import Toppra
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import PrismaticJoint, SpatialInertia
from pydrake.trajectories import PathParameterizedTrajectory, PiecewisePolynomial

from ipd_drake.trajectories.limits import JointLimits
from ipd_drake.trajectories.timed import RobotJoints, TimedTrajectory

_logger = logging.getLogger(__name__)

#: How a segment was timed (TimedTrajectory.timing).
TOPPRA, FALLBACK, REST = "toppra", "fallback", "rest"
#: Timing methods of TimingOptions.method.
METHODS = (TOPPRA, FALLBACK)
# Waypoints closer than this (joint-space chord, units of q) are merged into one.
_DUPLICATE = 1e-12
# Samples per spline interval where the fallback bounds |q'| and |q''| (q' is quadratic and q''
# linear on each interval, so a few per interval and both ends bound them).
_BOUND_SAMPLES = 8
# Waypoints closer than this share of the path's median spacing to the previous one are dropped.
_SHORT_STEP = 0.25
# Times Toppra's profile is slowed before the fallback takes over.
_STRETCHES = 20
# An interval of the path is straight where max_j |q_j''| is at most this share of
# max_j |q_j'| / its length (rounding: a cubic through collinear points has q'' ~ 1e-13).
_STRAIGHT = 1e-6


@dataclasses.dataclass
class TimingOptions:
    """Options of :func:`time_segments`."""

    # The trajectory's sample rate (Hz): the robots' control rate.
    control_rate_hz: float = 100.0
    # Share of each velocity limit Toppra and the fallback plan to (dimensionless, (0, 1]).
    velocity_margin: float = 0.95
    # Share of each acceleration limit Toppra and the fallback plan to (dimensionless, (0, 1]).
    acceleration_margin: float = 0.9
    # Toppra's grid: at least this many points, evenly spaced when the knots give fewer.
    grid_min_points: int = 20
    # Grid points per interval of the spline that bends (count; see _gridpoints).
    grid_per_knot: int = 6
    # Grid points per interval along which the spline is straight (count).
    grid_per_straight_knot: int = 1
    # "toppra" (the fallback when it fails) or "fallback" (always the conservative retiming).
    method: str = TOPPRA
    # Tolerance of the check of Toppra's result against the margin-free limits (relative).
    limit_tolerance: float = 1e-6
    # The longest a segment may take (s): a slower timing fails the trajectory.
    max_duration_s: float = 600.0
    # Before timing, every straight edge of the waypoints gets a point this close (in every
    # coordinate) to each of its ends (units of q: rad, m, px; None: as planned; see
    # split_near_corners). The spline then follows the straight edges the planner checked
    # (within this step of their ends, exactly in between) instead of bowing away from them
    # on long edges.
    waypoint_step: float | None = None

    def validate(self) -> None:
        """Raises ValueError naming the first invalid field."""
        if not (math.isfinite(self.control_rate_hz) and self.control_rate_hz > 0):
            raise ValueError(f"control_rate_hz must be > 0, got {self.control_rate_hz!r}")
        for name in ("velocity_margin", "acceleration_margin"):
            value = getattr(self, name)
            if not 0 < value <= 1:
                raise ValueError(f"{name} must be in (0, 1], got {value!r}")
        if int(self.grid_min_points) < 2:
            raise ValueError("grid_min_points must be >= 2")
        for name in ("grid_per_knot", "grid_per_straight_knot"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name} must be >= 1")
        if self.waypoint_step is not None and not (math.isfinite(self.waypoint_step)
                                                   and self.waypoint_step > 0):
            raise ValueError(f"waypoint_step must be > 0 or None, got {self.waypoint_step!r}")
        if self.method not in METHODS:
            raise ValueError(f"unknown timing method {self.method!r}; choose one of "
                             f"{', '.join(METHODS)}")


class TimingError(ValueError):
    """A segment that cannot be timed within the options (the trajectory fails, with why)."""


@dataclasses.dataclass
class SegmentTiming:
    """One segment's timing."""

    # "toppra", "fallback" or "rest" (a segment along which nothing moves).
    method: str
    # Why Toppra was not used ("" when it was, or for a rest).
    reason: str
    # (N,) sample times from 0 (s), (N, nq) positions, velocities, accelerations.
    times: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray

    @property
    def duration_s(self) -> float:
        return float(self.times[-1])


@dataclasses.dataclass
class TimingResult:
    """The timed trajectory of a sequence of segments and how each segment was timed."""

    trajectory: TimedTrajectory
    # Per segment, why Toppra was not used ("" where it was).
    reasons: tuple[str, ...]

    @property
    def fallback_count(self) -> int:
        return sum(t == FALLBACK for t in self.trajectory.timing)


@functools.cache
def _coordinate_plant(nq: int) -> MultibodyPlant:
    """A plant of ``nq`` independent unit coordinates (a chain of prismatic joints).

    Toppra's joint velocity and acceleration limits act on q' and q'' only, so a plant with the
    right number of coordinates is all it needs; one per size serves every robot and scene.
    """
    plant = MultibodyPlant(0.0)
    parent = plant.world_body()
    inertia = SpatialInertia.SolidBoxWithMass(1.0, 0.1, 0.1, 0.1)
    for i in range(nq):
        body = plant.AddRigidBody(f"coordinate_{i}", inertia)
        plant.AddJoint(PrismaticJoint(f"q_{i}", parent.body_frame(), body.body_frame(),
                                      [1.0, 0.0, 0.0]))
        parent = body
    plant.Finalize()
    return plant


def path_spline(waypoints: np.ndarray, columns: np.ndarray | None = None
                ) -> tuple[PiecewisePolynomial, float]:
    """The path q(s) through ``waypoints`` (M, nq), s the cumulative chord length, and its
    length; consecutive duplicates are merged (see the module docstring for the spline).

    ``columns``: the spline of these coordinates only (s still from all of them; each
    coordinate of the spline depends on its own values and s alone)."""
    Q = np.atleast_2d(np.asarray(waypoints, dtype=float))
    steps = np.linalg.norm(np.diff(Q, axis=0), axis=1)
    Q = Q[np.concatenate([[True], steps > _DUPLICATE])]
    if len(Q) < 2:
        raise ValueError("a path needs two distinct waypoints")
    # A waypoint much closer to the previous one than the path's typical spacing (the short
    # remainder of a densified edge) puts a sharp corner into the spline (|q''| ~ 1/step);
    # it is dropped (the spline then passes within that short step of it).
    typical = float(np.median(np.linalg.norm(np.diff(Q, axis=0), axis=1)))
    short = _SHORT_STEP * typical
    kept = [0]
    for i in range(1, len(Q) - 1):
        d = Q[i] - Q[kept[-1]]
        if math.sqrt(d.dot(d)) >= short:  # np.linalg.norm's formula, bit for bit
            kept.append(i)
    if len(kept) > 1 and np.linalg.norm(Q[-1] - Q[kept[-1]]) < short:
        kept.pop()
    kept.append(len(Q) - 1)
    Q = Q[kept]
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(Q, axis=0), axis=1))])
    if columns is not None:
        Q = Q[:, columns]
    if len(Q) == 2:
        return PiecewisePolynomial.FirstOrderHold(s, Q.T), float(s[-1])
    return PiecewisePolynomial.CubicShapePreserving(s, Q.T, False), float(s[-1])


def split_edges(waypoints: np.ndarray, step: float) -> np.ndarray:
    """``waypoints`` (M, nq) with points inserted on each straight edge, evenly, so that no
    coordinate moves more than ``step`` between consecutive rows (input rows kept bitwise)."""
    Q = np.atleast_2d(np.asarray(waypoints, dtype=float))
    if len(Q) < 2:
        return Q.copy()
    rows = [Q[:1]]
    for a, b in zip(Q[:-1], Q[1:], strict=True):
        n = max(1, math.ceil(float(np.abs(b - a).max()) / step - 1e-9))
        f = (np.arange(1, n) / n)[:, None]
        rows.append(a + f * (b - a))
        rows.append(b[None, :])
    return np.vstack(rows)


def _derivatives(curve: PiecewisePolynomial) -> tuple:
    """(curve, its first derivative, its second), built once per curve: every sampling of a
    segment reuses them."""
    return curve, curve.derivative(1), curve.derivative(2)


def _gridpoints(path: tuple, options: TimingOptions) -> np.ndarray:
    """Toppra's grid on ``path``: its ends, and inside every interval of the spline
    ``grid_per_knot`` evenly spaced points where it bends, ``grid_per_straight_knot`` where it is
    straight (at least ``grid_min_points`` evenly spaced points when the knots give fewer).

    Toppra enforces the limits at its grid points only and costs a fixed time per point. A
    path whose straight edges were split (``waypoint_step``) is straight (q'' = 0: every
    coordinate of a shape-preserving cubic through collinear points is linear) on most of its
    intervals, where the limits are the same all along and a sparse grid loses nothing; the
    curvature, and with it the acceleration the limits bound, sits in the intervals beside
    the planned waypoints, which get the dense grid (one point per knot everywhere left the
    profile above the limits between grid points on those corners, often beyond what slowing
    repairs, and the far slower fallback took over). The points lie strictly inside the
    intervals: grids that contain the knots themselves return infinite durations where the
    spline has a sharp corner (a short interval beside long ones); between grid points the
    sampled result is checked and slowed instead.
    """
    knots = np.asarray(path[0].get_segment_times())
    if len(knots) * int(options.grid_per_knot) < int(options.grid_min_points):
        return np.linspace(knots[0], knots[-1], int(options.grid_min_points))
    middles = 0.5 * (knots[:-1] + knots[1:])
    bend = np.abs(path[2].vector_values(middles)).max(axis=0)
    speed = np.abs(path[1].vector_values(middles)).max(axis=0)
    straight = bend <= _STRAIGHT * speed / np.diff(knots)
    counts = np.where(straight, int(options.grid_per_straight_knot), int(options.grid_per_knot))
    # Point k of n in the interval [a, b]: a + (k + 1/2) / n (b - a).
    interval = np.repeat(np.arange(len(middles)), counts)
    first = np.repeat(np.cumsum(counts) - counts, counts)
    fraction = (np.arange(interval.size) - first + 0.5) / counts[interval]
    inside = knots[interval] + fraction * np.diff(knots)[interval]
    return np.concatenate([knots[:1], inside, knots[-1:]])


def split_near_corners(waypoints: np.ndarray, step: float) -> np.ndarray:
    """``waypoints`` (M, nq) with, on each straight edge longer than ``step`` in some
    coordinate, a point inserted near each end: at 1 / n and 1 - 1 / n of the edge, n =
    ceil(max |b - a| / step) (the midpoint for n = 2). Input rows are kept bitwise.

    The shape-preserving cubic through the result is the same curve as through
    :func:`split_edges`' evenly split edges where it matters: every coordinate is linear
    between two collinear points whose neighbours are collinear too (so exactly straight
    between the two inserted points), and within the pieces of at most ``step`` beside each
    waypoint, where it turns the corner, it stays in the box of that piece. It has 3 knots
    per edge instead of n, and Toppra's time grows with the knots (see :func:`_gridpoints`).
    """
    Q = np.atleast_2d(np.asarray(waypoints, dtype=float))
    if len(Q) < 2:
        return Q.copy()
    # All edges at once, each row the number the edge-by-edge a + f (b - a) gives.
    A, D = Q[:-1], Q[1:] - Q[:-1]
    n = np.maximum(1.0, np.ceil(np.abs(D).max(axis=1) / step - 1e-9))
    inserted = np.where(n >= 3, 2, np.where(n == 2, 1, 0))
    first = np.where(n >= 3, 1.0 / n, 0.5)[:, None]
    out = np.empty((len(Q) + int(inserted.sum()), Q.shape[1]))
    ends = np.cumsum(inserted + 1)  # row of each edge's end b
    out[0] = Q[0]
    out[ends] = Q[1:]
    one = inserted >= 1
    out[ends[one] - inserted[one]] = (A + first * D)[one]
    two = inserted == 2
    out[ends[two] - 1] = (A + (1.0 - 1.0 / n)[:, None] * D)[two]
    return out


def _toppra(path: tuple, limits: JointLimits,
            options: TimingOptions) -> PiecewisePolynomial:
    """s(t) from Toppra on the grid of :func:`_gridpoints` (``path``: :func:`_derivatives` of
    q(s)); raises RuntimeError with the reason when it finds none."""
    gridpoints = _gridpoints(path, options)
    toppra = Toppra(path[0], _coordinate_plant(limits.nq), gridpoints)
    v = limits.velocity * options.velocity_margin
    a = limits.acceleration * options.acceleration_margin
    toppra.AddJointVelocityLimit(-v, v)
    toppra.AddJointAccelerationLimit(-a, a)
    s_of_t = toppra.SolvePathParameterization()
    if s_of_t is None:
        raise RuntimeError("Toppra found no path parameterization")
    duration = s_of_t.end_time() - s_of_t.start_time()
    if not math.isfinite(duration) or not np.isfinite(s_of_t.vector_values(
            np.asarray(s_of_t.get_segment_times()))).all():
        raise RuntimeError(f"Toppra's parameterization is not finite (duration {duration} s)")
    return s_of_t


def _fallback(path: tuple, length: float, limits: JointLimits,
              options: TimingOptions) -> PiecewisePolynomial:
    """A trapezoidal s(t) whose every q' and q'' is within the limits by construction
    (``path``: :func:`_derivatives` of q(s))."""
    breaks = np.asarray(path[0].get_segment_times())
    fractions = np.linspace(0.0, 1.0, _BOUND_SAMPLES)
    s = np.unique(np.concatenate([breaks[:-1, None] + np.diff(breaks)[:, None] * fractions]
                                 ).ravel())
    d1 = np.abs(path[1].vector_values(s)).max(axis=1)
    d2 = np.abs(path[2].vector_values(s)).max(axis=1)
    v = limits.velocity * options.velocity_margin
    a = limits.acceleration * options.acceleration_margin
    with np.errstate(divide="ignore"):
        cruise = float(min(np.min(v / d1), np.min(np.sqrt(a / (2.0 * d2)))))
        ramp = float(np.min(a / (2.0 * d1)))
    if not (math.isfinite(cruise) and math.isfinite(ramp) and cruise > 0 and ramp > 0):
        raise TimingError("the path has no finite bound on its derivatives")
    duration = length / cruise + cruise / ramp
    if duration > options.max_duration_s:
        raise TimingError(f"the conservative retiming needs {duration:.3g} s, more than "
                          f"max_duration_s = {options.max_duration_s:g} s")
    if cruise * cruise / ramp >= length:  # triangle: never reaches the cruise
        peak = math.sqrt(length * ramp)
        t1 = peak / ramp
        return PiecewisePolynomial.CubicHermite([0.0, t1, 2.0 * t1],
                                                [[0.0, length / 2.0, length]],
                                                [[0.0, peak, 0.0]])
    t1 = cruise / ramp
    s1 = cruise * t1 / 2.0
    t2 = t1 + (length - 2.0 * s1) / cruise
    return PiecewisePolynomial.CubicHermite([0.0, t1, t2, t2 + t1],
                                            [[0.0, s1, length - s1, length]],
                                            [[0.0, cruise, cruise, 0.0]])


def _sample(path: tuple, s_of_t: tuple, length: float, rate_hz: float,
            stretch: float = 1.0):
    """Samples of q(t) on the fixed-rate grid, the duration multiplied by ``stretch`` (>= 1)
    and rounded up to whole periods (``path``, ``s_of_t``: :func:`_derivatives` of q(s) and
    s(t))."""
    s_of_t, sd_of_t, sdd_of_t = s_of_t
    duration = float(s_of_t.end_time() - s_of_t.start_time())
    periods = max(1, math.ceil(duration * stretch * rate_hz - 1e-9))
    stretched = periods / rate_hz
    ratio = duration / stretched  # <= 1: the stretched motion is slower
    times = np.arange(periods + 1) / rate_hz
    tau = s_of_t.start_time() + times * ratio
    s = np.clip(s_of_t.vector_values(tau)[0], 0.0, length)
    sd = sd_of_t.vector_values(tau)[0] * ratio
    sdd = sdd_of_t.vector_values(tau)[0] * ratio * ratio
    q = PathParameterizedTrajectory(path[0], s_of_t).vector_values(tau).T
    d1 = path[1].vector_values(s).T
    d2 = path[2].vector_values(s).T
    qd = d1 * sd[:, None]
    qdd = d2 * (sd * sd)[:, None] + d1 * sdd[:, None]
    return times, q, qd, qdd


def _excess(qd: np.ndarray, qdd: np.ndarray, limits: JointLimits) -> float:
    """The time stretch (>= 1) that brings every sample within the limits: velocities scale
    with 1 / stretch, accelerations with 1 / stretch^2."""
    v_share = float((np.abs(qd) / limits.velocity).max())
    a_share = float((np.abs(qdd) / limits.acceleration).max())
    return max(1.0, v_share, math.sqrt(a_share))


def time_segment(waypoints: np.ndarray, limits: JointLimits,
                 options: TimingOptions | None = None) -> SegmentTiming:
    """One segment, from rest to rest (see the module docstring).

    Args:
        waypoints: (M, nq) the segment's path, first and last exact.
        limits: the limits of the nq coordinates.
        options: rate, margins, Toppra's grid, method.
    """
    options = options or TimingOptions()
    Q = np.atleast_2d(np.asarray(waypoints, dtype=float))
    if Q.shape[1] != limits.nq:
        raise ValueError(f"waypoints have {Q.shape[1]} coordinates, the limits {limits.nq}")
    if len(Q) < 2 or np.linalg.norm(np.diff(Q, axis=0), axis=1).max() <= _DUPLICATE:
        zero = np.zeros((1, limits.nq))
        return SegmentTiming(REST, "", np.zeros(1), Q[:1].copy(), zero, zero.copy())
    # Only the coordinates that move are timed (the waiting arm of a hand-over stays bitwise
    # where it is): Toppra's time grows with the coordinates its limits hold.
    moving = (Q != Q[0]).any(axis=0)
    columns = None if moving.all() else np.flatnonzero(moving)
    full_limits = limits
    if columns is not None:
        limits = JointLimits(tuple(limits.names[i] for i in columns), limits.lower[columns],
                             limits.upper[columns], limits.velocity[columns],
                             limits.acceleration[columns])
    spline, length = path_spline(Q if options.waypoint_step is None
                                 else split_near_corners(Q, options.waypoint_step), columns)
    path = _derivatives(spline)
    method, reason, s_of_t = FALLBACK, "fallback requested", None
    if options.method == TOPPRA:
        try:
            s_of_t = _toppra(path, limits, options)
        except RuntimeError as e:
            reason = str(e).splitlines()[0] if str(e) else "Toppra failed"
        if s_of_t is not None and (s_of_t.end_time() - s_of_t.start_time()
                                   > options.max_duration_s):
            reason = (f"Toppra's parameterization takes longer than max_duration_s = "
                      f"{options.max_duration_s:g} s")
            s_of_t = None
        if s_of_t is not None:
            profile = _derivatives(s_of_t)
            sampled = _sample(path, profile, length, options.control_rate_hz)
            stretch = 1.0
            for _ in range(_STRETCHES):
                excess = _excess(sampled[2], sampled[3], limits)
                if excess <= 1.0 + options.limit_tolerance:
                    method, reason = TOPPRA, ""
                    break
                # Between its grid points Toppra's profile can exceed a limit (where the
                # spline's curvature changes fast): the same profile, uniformly slowed (the
                # slowed samples fall elsewhere, so this repeats until they are within).
                stretch *= excess * (1.0 + options.limit_tolerance)
                if stretch * (s_of_t.end_time() - s_of_t.start_time()) > options.max_duration_s:
                    break
                sampled = _sample(path, profile, length, options.control_rate_hz, stretch)
            else:
                reason = "Toppra's profile still exceeds a limit after slowing it"
    if method == FALLBACK:
        _logger.debug(f"segment timing: fallback ({reason})")
        sampled = _sample(path, _derivatives(_fallback(path, length, limits, options)),
                          length, options.control_rate_hz)
    times, q, qd, qdd = sampled
    if columns is not None:  # the coordinates that did not move, at rest
        parts = (q, qd, qdd)
        q = np.repeat(Q[:1], len(times), axis=0)
        qd, qdd = np.zeros((len(times), full_limits.nq)), np.zeros((len(times), full_limits.nq))
        for whole, part in zip((q, qd, qdd), parts, strict=True):
            whole[:, columns] = part
    q[0], q[-1] = Q[0], Q[-1]  # endpoints exact (the spline meets them to rounding)
    qd[0] = qd[-1] = 0.0
    return SegmentTiming(method, "" if method == TOPPRA else reason, times, q, qd, qdd)


def time_segments(paths: Sequence[np.ndarray], limits: JointLimits,
                  robots: Sequence[RobotJoints],
                  options: TimingOptions | None = None) -> TimingResult:
    """The timed trajectory of consecutive segments (each segment's first waypoint is the
    previous one's last), at rest at every boundary.

    Args:
        paths: per segment, (M_k, nq) waypoints.
        limits: the limits of the nq coordinates (every robot of the scene).
        robots: which columns belong to which robot (TimedTrajectory.robots).
        options: rate, margins, Toppra's grid, method.
    """
    options = options or TimingOptions()
    options.validate()
    if not paths:
        raise ValueError("no segments to time")
    parts = [time_segment(p, limits, options) for p in paths]
    times, positions, velocities, accelerations, starts = [], [], [], [], [0.0]
    offset = 0.0
    for k, part in enumerate(parts):
        first = 0 if k == 0 else 1  # a boundary sample belongs to the segment it ends
        times.append(offset + part.times[first:])
        positions.append(part.positions[first:])
        velocities.append(part.velocities[first:])
        accelerations.append(part.accelerations[first:])
        offset += part.duration_s
        starts.append(offset)
    # Times on the fixed-rate grid exactly (sums of rounded durations drift by 1e-15).
    t = np.concatenate(times)
    t = np.round(t * options.control_rate_hz) / options.control_rate_hz
    segment_times = np.round(np.array(starts) * options.control_rate_hz) / options.control_rate_hz
    trajectory = TimedTrajectory(t, np.vstack(positions), np.vstack(velocities),
                                 np.vstack(accelerations), tuple(robots), segment_times,
                                 tuple(p.method for p in parts))
    return TimingResult(trajectory, tuple(p.reason for p in parts))
