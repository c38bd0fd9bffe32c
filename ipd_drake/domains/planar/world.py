"""The paper's Domain II: a holonomic planar agent (x, y, theta) on explicit manifolds.

World frame W (ours): x to the right, **y up**, both in pixels of the authors' 1800 x 1000 px
simulator; theta in radians, counter-clockwise from +x, wrapped to (-pi, pi]. The published
demonstrations use screen coordinates (y down) with theta in degrees; :func:`screen_to_world`
converts (y_W = height - y_screen; theta_W = wrap(radians(theta_screen)), because their heading
convention ``360 - atan2(ty - y, tx - x)`` in screen axes is exactly the counter-clockwise
heading in y-up axes).

Constraints (ids as in the published files, tolerance 5 px and 5 deg):

* 1 (red): x = 405 with y_screen in [105, 805] (a vertical segment).
* 2 (green): y_screen = 105 **or** y_screen = 705 with x in [405, 1205] (two disjoint horizontal
  segments) and the heading aimed at the target "X" at (805, 500) screen.
* 3 (blue): x = 1205 with y_screen in [105, 505].

The intersection-point-dependence trap: (1) meets (2) on two disjoint points; only the top one
(405, 105 screen) leads along the top line to (1205, 105 screen), the only point of (2) on (3).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np

from ipd_drake.lfd.importers.planar import (  # noqa: F401  (re-exported)
    CONFIGURATION_NAMES,
    DOMAIN_NAME,
    screen_to_world,
    world_to_screen,
)
from ipd_drake.manifolds.constraints import (  # noqa: F401  (wrap_angle re-exported)
    ManifoldConstraint,
    Unconstrained,
    band_residual,
    band_slope,
    combine,
    wrap_angle,
)


@dataclasses.dataclass
class PlanarDomainConfig:
    """Geometry of the planar domain, in screen pixels as the authors' simulator defines it."""

    # World width and height (px).
    width_px: float = 1800.0
    height_px: float = 1000.0
    # Start and goal (x px, y_screen px, theta deg in the screen convention).
    start_screen: list[float] = dataclasses.field(default_factory=lambda: [100.0, 500.0, 360.0])
    goal_screen: list[float] = dataclasses.field(default_factory=lambda: [1205.0, 500.0, 360.0])
    # Heading target "X" (x px, y_screen px). Their optimiser used (800, 500): a bug we do not copy.
    target_screen: list[float] = dataclasses.field(default_factory=lambda: [805.0, 500.0])
    # Red segment: x (px) and the y_screen range (px).
    c1_x_px: float = 405.0
    c1_y_screen_range: list[float] = dataclasses.field(default_factory=lambda: [105.0, 805.0])
    # Green segments: the two y_screen values (px) and the x range (px).
    c2_y_screen_values: list[float] = dataclasses.field(default_factory=lambda: [105.0, 705.0])
    c2_x_range: list[float] = dataclasses.field(default_factory=lambda: [405.0, 1205.0])
    # Blue segment: x (px) and the y_screen range (px).
    c3_x_px: float = 1205.0
    c3_y_screen_range: list[float] = dataclasses.field(default_factory=lambda: [105.0, 505.0])
    # Constraint tolerances: position (px) and heading (deg).
    position_tolerance_px: float = 5.0
    heading_tolerance_deg: float = 5.0
    # Success: final xy within this distance of the goal (px), as the authors measured it.
    goal_tolerance_px: float = 50.0


_PI = math.pi
_NEG_PI = -math.pi
_TWO_PI = 2.0 * math.pi
#: ``x.all()`` for a bool array without the method's Python wrapper (inner loops).
_all = np.logical_and.reduce
#: The C function ``np.einsum`` calls (without optimize), without its Python wrapper.
try:
    from numpy._core._multiarray_umath import c_einsum as _einsum
except ImportError:  # another numpy layout: the public wrapper, the same numbers
    _einsum = np.einsum


class SegmentConstraint:
    """An axis-aligned line segment in xy: coordinate ``axis`` fixed, the other in a band.

    Residual: [q[axis] - value, band excess of q[other]] (px); theta is free.
    """

    def __init__(self, axis: int, value: float, other_range: Sequence[float], tolerance_px: float,
                 name: str = ""):
        self.axis = int(axis)
        self.other = 1 - self.axis
        self.value_px = float(value)
        self.lo, self.hi = float(min(other_range)), float(max(other_range))
        self._tol = np.full(2, float(tolerance_px))
        self.name = name

    ambient_dim = 3
    codim = 2

    @property
    def tolerance(self) -> np.ndarray:
        return self._tol

    def value(self, q: np.ndarray) -> np.ndarray:
        g, lo, hi = float(q[self.other]), self.lo, self.hi  # band_residual, inline
        return np.array([q[self.axis] - self.value_px,
                         g - hi if g > hi else (g - lo if g < lo else 0.0)])

    def values_unchecked(self, Q: np.ndarray) -> np.ndarray:
        """(M, 2) :meth:`value` of every row of a finite (M, 3) array, the same numbers."""
        g, lo, hi = Q[:, self.other], self.lo, self.hi
        band = np.where(g > hi, g - hi, np.where(g < lo, g - lo, 0.0))
        return np.column_stack([Q[:, self.axis] - self.value_px, band])

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        J = np.zeros((2, 3))
        J[0, self.axis] = 1.0
        g = q[self.other]  # band_slope, inline
        J[1, self.other] = 1.0 if (g < self.lo or g > self.hi) else 0.0
        return J

    def __repr__(self) -> str:
        return f"SegmentConstraint({self.name or self.axis})"


class HeadingConstraint:
    """theta aimed at the target point: residual wrap(theta - atan2(ty - y, tx - x)) (rad)."""

    def __init__(self, target_xy: Sequence[float], tolerance_rad: float):
        self.target = np.asarray(target_xy, dtype=float)
        self.target_x, self.target_y = (float(v) for v in self.target)
        self._tol = np.array([float(tolerance_rad)])

    ambient_dim = 3
    codim = 1

    @property
    def tolerance(self) -> np.ndarray:
        return self._tol

    def heading(self, x: float, y: float) -> float:
        return math.atan2(self.target[1] - y, self.target[0] - x)

    def value(self, q: np.ndarray) -> np.ndarray:
        return np.array([wrap_angle(float(q[2]) - self.heading(q[0], q[1]))])

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        return np.array([self.jacobian_row(q)])

    def jacobian_row(self, q: np.ndarray) -> list[float]:
        """The row of :meth:`jacobian` as floats."""
        u = self.target_x - float(q[0])
        v = self.target_y - float(q[1])
        r2 = u * u + v * v
        return [-v / r2, u / r2, 1.0]


class DisjointSegmentsConstraint:
    """Several parallel horizontal segments (a disjoint manifold) plus a heading constraint.

    The residual is taken with respect to the **nearest** segment, so projection from near one
    segment stays on it: a constrained planner cannot jump between the pieces, which is what
    makes the domain intersection-point dependent.
    """

    def __init__(self, y_values: Sequence[float], x_range: Sequence[float], tolerance_px: float,
                 heading: HeadingConstraint | None):
        self.y_values = np.asarray(sorted(float(v) for v in y_values))
        self._y_list = self.y_values.tolist()
        self.lo, self.hi = float(min(x_range)), float(max(x_range))
        self.heading_constraint = heading
        self._tol = np.concatenate([np.full(2, float(tolerance_px)),
                                    heading.tolerance if heading is not None else np.zeros(0)])

    ambient_dim = 3

    @property
    def codim(self) -> int:
        return 2 + (1 if self.heading_constraint is not None else 0)

    @property
    def tolerance(self) -> np.ndarray:
        return self._tol

    def nearest_piece(self, q: np.ndarray) -> int:
        # np.argmin(np.abs(y_values - y)) in floats: the first of the nearest pieces
        y = float(q[1])
        gaps = [abs(v - y) for v in self._y_list]
        return gaps.index(min(gaps))

    def value(self, q: np.ndarray) -> np.ndarray:
        x, y = float(q[0]), float(q[1])
        gaps = [abs(v - y) for v in self._y_list]
        y_piece = self._y_list[gaps.index(min(gaps))]
        lo, hi = self.lo, self.hi  # band_residual, inline
        r = [y - y_piece, x - hi if x > hi else (x - lo if x < lo else 0.0)]
        h = self.heading_constraint
        if h is not None:
            a = float(q[2]) - math.atan2(h.target_y - y, h.target_x - x)
            r.append(a if -math.pi < a <= math.pi else math.pi - (math.pi - a) % _TWO_PI)
        return np.array(r)

    def values_unchecked(self, Q: np.ndarray) -> np.ndarray:
        """(M, codim) :meth:`value` of every row of a finite (M, 3) array, the same numbers
        (the heading's atan2 row by row: numpy's vectorised atan2 rounds differently)."""
        x, y = Q[:, 0], Q[:, 1]
        piece = np.argmin(np.abs(self.y_values[None, :] - y[:, None]), axis=1)
        lo, hi = self.lo, self.hi
        columns = [y - self.y_values[piece],
                   np.where(x > hi, x - hi, np.where(x < lo, x - lo, 0.0))]
        h = self.heading_constraint
        if h is not None:
            tx, ty, pi = h.target_x, h.target_y, math.pi
            heading = []
            # columns as flat lists of floats (a list per row would be thousands of live
            # containers for the garbage collector)
            for xi, yi, ti in zip(x.tolist(), y.tolist(), Q[:, 2].tolist(), strict=True):
                a = ti - math.atan2(ty - yi, tx - xi)
                heading.append(a if -pi < a <= pi else pi - (pi - a) % _TWO_PI)
            columns.append(np.array(heading))
        return np.column_stack(columns)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        J = np.zeros((self.codim, 3))
        J[0, 1] = 1.0
        x = q[0]  # band_slope, inline
        J[1, 0] = 1.0 if (x < self.lo or x > self.hi) else 0.0
        if self.heading_constraint is not None:
            J[2] = self.heading_constraint.jacobian_row(q)
        return J

    def __repr__(self) -> str:
        return f"DisjointSegmentsConstraint(y={self.y_values.tolist()})"


@dataclasses.dataclass(frozen=True)
class PlanarIntersectionPiece:
    """One connected piece of an intersection of planar constraints.

    Every piece in this domain is an axis-aligned box in xy (possibly degenerate: a point or a
    segment) with theta either free or set by the heading constraint.
    """

    # xy box (px): [[x_lo, x_hi], [y_lo, y_hi]] in the world frame.
    xy_box: tuple[tuple[float, float], tuple[float, float]]
    # True when theta must aim at the target.
    heading: bool
    # Human-readable label, e.g. "top".
    label: str


class PlanarDomain:
    """Constants, frames, constraints and planner primitives of the planar domain."""

    name = DOMAIN_NAME
    nq = 3
    configuration_names = CONFIGURATION_NAMES
    constraint_ids = (1, 2, 3)
    # Normalised units for KDEs and distances: (x px, y px, theta rad) divided by this.
    feature_scale = np.array([100.0, 100.0, 1.0])
    # Weight of heading in the planner's distance (px per rad).
    theta_weight_px_per_rad = 50.0

    def __init__(self, config: PlanarDomainConfig | None = None):
        self.config = config or PlanarDomainConfig()
        c = self.config
        H = c.height_px
        self.height_px = H
        self.start = screen_to_world(np.array(c.start_screen), H)
        self.goal = screen_to_world(np.array(c.goal_screen), H)
        self.target_xy = np.array([c.target_screen[0], H - c.target_screen[1]])
        self.lower = np.array([0.0, 0.0, -np.pi])
        self.upper = np.array([c.width_px, H, np.pi])
        tol_px = c.position_tolerance_px
        tol_rad = math.radians(c.heading_tolerance_deg)
        y1 = [H - v for v in c.c1_y_screen_range]
        y2 = [H - v for v in c.c2_y_screen_values]
        y3 = [H - v for v in c.c3_y_screen_range]
        self.c1_y_range = (min(y1), max(y1))
        self.c2_y_values = tuple(sorted(y2, reverse=True))  # top first
        self.c2_x_range = (min(c.c2_x_range), max(c.c2_x_range))
        self.c3_y_range = (min(y3), max(y3))
        self.heading = HeadingConstraint(self.target_xy, tol_rad)
        self.constraints: dict[int, ManifoldConstraint] = {
            1: SegmentConstraint(0, c.c1_x_px, y1, tol_px, name="c1"),
            2: DisjointSegmentsConstraint(y2, c.c2_x_range, tol_px, self.heading),
            3: SegmentConstraint(0, c.c3_x_px, y3, tol_px, name="c3"),
        }

    # ----------------------------------------------------------------- constraints
    def constraint_for_set(self, ids: Sequence[int]) -> ManifoldConstraint:
        """The combined constraint of a set of ids (Unconstrained for the empty set)."""
        unknown = [i for i in ids if i not in self.constraints]
        if unknown:
            raise ValueError(f"planar domain has no constraint id(s) {unknown}; "
                             f"known: {sorted(self.constraints)}")
        return combine([self.constraints[i] for i in sorted(set(ids))], self.nq)

    def intersection_pieces(self, ids: Sequence[int]) -> list[PlanarIntersectionPiece]:
        """The connected pieces of the manifold of a constraint set (exact, explicit)."""
        ids = set(ids)
        H = self.height_px
        big = ((self.lower[0], self.upper[0]), (self.lower[1], self.upper[1]))
        boxes: list[tuple[tuple[tuple[float, float], tuple[float, float]], str]] = [(big, "")]

        def intersect(box_list, other, label):
            out = []
            for (bx, by), lab in box_list:
                x = (max(bx[0], other[0][0]), min(bx[1], other[0][1]))
                y = (max(by[0], other[1][0]), min(by[1], other[1][1]))
                if x[0] <= x[1] and y[0] <= y[1]:
                    out.append(((x, y), (lab + " " + label).strip()))
            return out

        c = self.config
        if 1 in ids:
            boxes = intersect(boxes, ((c.c1_x_px, c.c1_x_px), self.c1_y_range), "")
        if 3 in ids:
            boxes = intersect(boxes, ((c.c3_x_px, c.c3_x_px), self.c3_y_range), "")
        if 2 in ids:
            new = []
            names = ["top", "bottom"] + [f"piece{i}" for i in range(2, len(self.c2_y_values))]
            for yv, nm in zip(self.c2_y_values, names, strict=False):
                new += intersect(boxes, (self.c2_x_range, (yv, yv)), nm)
            boxes = new
        del H
        return [PlanarIntersectionPiece(b, 2 in ids, lab or "all") for b, lab in boxes]

    # ----------------------------------------------------------------- primitives
    def wrap(self, q: np.ndarray) -> np.ndarray:
        q = np.array(q, dtype=float)
        if q.ndim == 1:
            a = float(q[2])
            if not -_PI < a <= _PI:  # wrap_angle's scalar formula
                q[2] = _PI - (_PI - a) % _TWO_PI
        else:
            q[..., 2] = wrap_angle(q[..., 2])
        return q

    def difference(self, q_from: np.ndarray, q_to: np.ndarray) -> np.ndarray:
        """q_to - q_from with the heading difference wrapped (shortest arc)."""
        d = np.asarray(q_to, dtype=float) - np.asarray(q_from, dtype=float)
        if d.ndim == 1:
            d[2] = wrap_angle(float(d[2]))
        else:
            d[..., 2] = wrap_angle(d[..., 2])
        return d

    def distance(self, q: np.ndarray, Q: np.ndarray) -> np.ndarray:
        """Distances (px) from q to each row of Q (M, 3): sqrt(dx^2 + dy^2 + (w dtheta)^2)."""
        Q = np.asanyarray(Q)
        d = (Q if Q.ndim == 2 else np.atleast_2d(Q)) - q
        theta = d[:, 2]
        # wrap_angle's array path, inline (the planners call this for every nearest neighbour)
        if not _all((theta > _NEG_PI) & (theta <= _PI)):
            theta = np.where((theta > _NEG_PI) & (theta <= _PI), theta,
                             _PI - np.mod(_PI - theta, _TWO_PI))
        d[:, 2] = self.theta_weight_px_per_rad * theta
        return np.sqrt(_einsum("ij,ij->i", d, d))

    def steer(self, q_from: np.ndarray, q_to: np.ndarray, step: float) -> np.ndarray:
        """Moves from q_from toward q_to by at most ``step`` (px, in the planner's metric)."""
        dx = float(q_to[0] - q_from[0])
        dy = float(q_to[1] - q_from[1])
        dt = wrap_angle(float(q_to[2] - q_from[2]))
        w = self.theta_weight_px_per_rad
        dist = math.sqrt(dx * dx + dy * dy + w * w * dt * dt)
        if dist <= step:
            return np.array(q_to, dtype=float)
        f = step / dist
        return np.array([q_from[0] + f * dx, q_from[1] + f * dy,
                         wrap_angle(float(q_from[2] + f * dt))])

    def interpolate(self, q_from: np.ndarray, q_to: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Points q_from + s (q_to - q_from) for s in [0, 1] (K,), heading along the short arc."""
        d = self.difference(q_from, q_to)
        return self.wrap(np.asarray(q_from)[None, :] + np.asarray(s)[:, None] * d[None, :])

    def in_bounds(self, q: np.ndarray) -> bool:
        return bool(self.lower[0] <= q[0] <= self.upper[0]
                    and self.lower[1] <= q[1] <= self.upper[1])

    def sample_uniform(self, rng: np.random.Generator) -> np.ndarray:
        return rng.uniform(self.lower, self.upper)

    def to_features(self, Q: np.ndarray) -> np.ndarray:
        """(N, 3) configurations -> normalised features (x/100 px, y/100 px, theta rad)."""
        return np.asarray(Q, dtype=float) / self.feature_scale

    def from_features(self, F: np.ndarray) -> np.ndarray:
        return self.wrap(np.asarray(F, dtype=float) * self.feature_scale)

    def is_success(self, q_final: np.ndarray) -> bool:
        return bool(np.linalg.norm(q_final[:2] - self.goal[:2]) <= self.config.goal_tolerance_px)


def demonstration_rules():
    """What a planar demonstration must be: the configuration names, constraint ids and the
    screen's bounds (heading unbounded), within 1 px of slack."""
    from ipd_drake.lfd.validation import DemonstrationRules

    domain = PlanarDomain()
    return DemonstrationRules(domain=DOMAIN_NAME, nq=domain.nq,
                              configuration_names=CONFIGURATION_NAMES,
                              constraint_ids=tuple(domain.constraint_ids),
                              lower=(float(domain.lower[0]), float(domain.lower[1]), -math.inf),
                              upper=(float(domain.upper[0]), float(domain.upper[1]), math.inf),
                              slack=1.0)
