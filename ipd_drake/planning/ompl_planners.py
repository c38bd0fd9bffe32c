"""OMPL 2.0.1's constrained planners as segment planners (optional; ``pip install .[bench]``).

:class:`OmplPlanner` is a :class:`~ipd_drake.planning.segment.SegmentPlanner` that plans one
constrained segment with OMPL's RRTConnect in one of its constrained state spaces (Kingston,
Moll and Kavraki, "Exploring implicit spaces for constrained sampling-based planning", IJRR
2019):

* ``"projected"`` (``ProjectedStateSpace``): steps in the ambient space and projects onto the
  manifold (CBiRRT2's idea, with OMPL's Newton projection);
* ``"atlas"`` (``AtlasStateSpace``): an atlas of charts on the tangent spaces, built lazily;
* ``"tangent-bundle"`` (``TangentBundleStateSpace``): the atlas's lazy variant.

**Bands through slack variables** (:class:`SlackForm`, ``formulation="slack"``).
OMPL's constraint is an equality F(x) = 0 of fixed codimension, and its atlas spaces build
charts from F's Jacobian, which must have full rank. Our constraints are mostly inequality
bands lo <= g(q) <= hi, whose residual (the distance past a bound) is zero with a zero Jacobian
row inside the band: charts cannot be anchored there. Each band row becomes the equality
g(q) - s = 0 in the augmented space x = (q, sigma) with one slack coordinate per band row,
s an affine function of sigma held in [lo, hi] by the adapter's validity check. The Jacobian
[dg/dq, -ds/dsigma] has full rank everywhere, and the augmented manifold is exactly the band
lifted by s = g(q), so every state of OMPL's path is, after dropping sigma, a configuration
that satisfies our constraint. Equality rows (lo == hi) stay g(q) - lo = 0 without a slack.
The g of each row is the constraint's band form
(:class:`~ipd_drake.manifolds.constraints.BandForm`); a constraint without one is taken as the
equality of its residual, the whole of the ``formulation="residual"`` variant (only the
projected space can plan on it, since the atlas spaces need a full-rank Jacobian).

By default (``formulation=None``) the projected space plans on our residual and the atlas
spaces on the slack form: the projected space's Newton projection does not need a full-rank
Jacobian inside a band (our CBiRRT2 projects the same residual), and without slack
coordinates it succeeded at least as often on the pouring segments; the atlas spaces cannot
anchor charts without the slack form. The slack form makes a pure band full-dimensional (the
augmented manifold has dimension nq), where atlas charts lose their edge.

Each slack spans its band's s-range over ``slack_span`` metric units (a one-sided band spans
the range of g at the segment's ends, extended by ``open_band_extent`` of g's units on the open
side, for sampling only; beyond it states stay valid). A short span makes the projection move
sigma rather than q, so that projected states leave the band; a long span makes RRTConnect's
distances favour staying on one level of g.

Tolerance: every row of F is divided by its tolerance (the band form's tolerance, in g's units,
which equals our residual's tolerance at the bound) and OMPL's tolerance is 1: ``||F||_2 <= 1``
implies every row within its tolerance, so mixed units (m, rad) are handled and OMPL's states
satisfy our constraint.

Ends off the manifold. The ends of a segment are intersection points on the real constraints,
and IPD-Relaxation plans segments on bands narrowed by a margin: an end can lie a few
tolerances outside the planning band. A start outside the band gets the slack of its clipped
value, s = clip(g(q), lo, hi); when that end is still off OMPL's manifold (``||F||_2 > 1``) it
is first projected onto the planning constraint with the segment's own ``project_fn``, the
short straight edge to the projection is checked with ``is_edge_valid_fn``, and OMPL plans
between the projections (the path keeps the given ends bitwise). When that projection fails
(it may refuse to travel far, and the keyframe method's points can be far off the band),
OMPL's own Newton projection is tried. Without this OMPL cannot plan at all: its
ConstrainedMotionValidator accepts a motion only if the motion's *second*
state satisfies the constraint, and RRTConnect checks the goal tree's motions toward their
parents, so an off-manifold goal never grows a tree (the pouring runs timed out on every
constrained segment with 1 state in the goal tree).

OMPL does not enforce the position bounds of its ambient space when it projects, so the
adapter's state validity check does: a state outside the segment's bounds (joint limits) or
with a slack outside its band is invalid, then the segment's own validity callable decides
(collision). OMPL's ConstrainedMotionValidator never checks a motion's end state (its
geodesic stops within ``delta`` of it), so RRTConnect's start tree could gain invalid vertices;
the adapter's motion validator checks the end state first. OMPL checks motions along its
geodesic interpolation at ``delta``; the returned
path is that interpolation, so consecutive waypoints are at most about ``delta`` apart. The
adapter checks the returned path once more with our callables (every waypoint valid and within
our constraint's tolerance, every straight edge valid) and reports a failure if it is not.

Cost: OMPL's constrained ``interpolate`` computes the whole discrete geodesic (a projection
every ``delta``) from the tree to each random sample before it takes RRTConnect's range of it,
and every projection step calls back into Python (our constraint's value and Jacobian), so one
extension toward a far sample costs hundreds of constraint evaluations; CBiRRT2 projects only
its new vertices.

Randomness: OMPL draws from its own process-wide generator, which the adapter seeds from the
``rng`` it is given before every plan (a fresh state space and planner each time), so the same
seed gives the same plan (up to the wall-clock limit). With this module's logger at DEBUG,
OMPL's own log is printed at its LOG_DEBUG level.

Only :meth:`OmplPlanner.plan` imports ``ompl``; this module knows no Drake.
"""

import dataclasses
import functools
import gc
import logging
import math
import time

import numpy as np

from ipd_drake.planning.cbirrt import PlanResult

_logger = logging.getLogger(__name__)

#: The state spaces, by the segment-planner names that select them.
SPACES = {"ompl-projected": "projected", "ompl-atlas": "atlas",
          "ompl-tangent-bundle": "tangent-bundle"}
#: How a constraint reaches OMPL (see the module docstring).
FORMULATIONS = ("slack", "residual")
# Slack on our own post-check of OMPL's states (OMPL's tolerance is the same bound).
_CHECK_SLACK = 1.0 + 1e-6
# What the band form of a constraint provides (ipd_drake.manifolds.constraints.BandForm; the
# planning layer does not import the manifolds layer, so it is recognised by its attributes).
_BAND_FORM = ("band_lower", "band_upper", "band_tolerance", "band_value", "band_jacobian")


def ompl_available() -> bool:
    """True when the ``ompl`` Python package can be imported."""
    import importlib.util

    return importlib.util.find_spec("ompl") is not None


class SlackForm:
    """A constraint as OMPL's equality F(x) = 0 over x = (q, sigma) (see the module docstring).

    Rows of F, each divided by its tolerance: ``g_i(q) - lower_i`` for an equality row,
    ``g_i(q) - s_i(sigma_i)`` for a band row, with s_i = s_lo_i + sigma_i * (s_hi_i - s_lo_i) /
    span and sigma_i in [0, span] for the finite sampling range [s_lo_i, s_hi_i] of s_i.
    Numpy only (the OMPL adapter wraps it).

    Attributes:
        nq: configuration size.
        ambient_dim: nq + the number of band rows.
        codim: the number of rows of F.
    """

    def __init__(self, constraint, *, ends=(), formulation: str = "slack",
                 slack_span: float = 1.0, open_band_extent: float = 1.0):
        """Reads the constraint's band form (or its residual).

        Args:
            constraint: a ManifoldConstraint, with a band form for ``formulation="slack"``
                (one without it is taken as the equality of its residual).
            ends: configurations (the segment's ends) whose g sets the sampling range of
                one-sided bands.
            formulation: "slack" or "residual".
            slack_span: length of every slack coordinate's range (metric units).
            open_band_extent: extension of a one-sided band's sampling range past the ends'
                values (g's units).
        """
        if formulation not in FORMULATIONS:
            raise ValueError(f"unknown formulation {formulation!r}; choose one of "
                             f"{', '.join(FORMULATIONS)}")
        if not (math.isfinite(slack_span) and slack_span > 0):
            raise ValueError(f"slack_span must be a positive number, got {slack_span!r}")
        self.constraint = constraint
        self.nq = int(constraint.ambient_dim)
        self.span = float(slack_span)
        self.uses_band_form = formulation == "slack" and all(
            hasattr(constraint, name) for name in _BAND_FORM)
        if self.uses_band_form:
            lower = np.asarray(constraint.band_lower, dtype=float)
            upper = np.asarray(constraint.band_upper, dtype=float)
            self._tolerance = np.asarray(constraint.band_tolerance, dtype=float)
            self._g, self._dg = constraint.band_value, constraint.band_jacobian
        else:
            lower = upper = np.zeros(int(constraint.codim))
            self._tolerance = np.asarray(constraint.tolerance, dtype=float)
            self._g, self._dg = constraint.value, constraint.jacobian
        self.codim = int(lower.size)
        self.lower, self.upper = lower, upper
        self._scale = 1.0 / self._tolerance if self.codim else np.zeros(0)
        band = upper > lower
        self.band_rows = np.flatnonzero(band)
        self.equality_rows = np.flatnonzero(~band)
        # An empty constraint gets one auxiliary coordinate pinned at 0 (F = sigma), so that
        # OMPL's spaces, which need a constraint of codimension >= 1, plan in q-space x {0}.
        self.pinned = self.codim == 0
        self.ambient_dim = self.nq + self.band_rows.size + int(self.pinned)
        lo, hi = lower[band], upper[band]
        g_ends = [self._g(np.asarray(q, dtype=float))[band] for q in ends]
        g_min = np.min(g_ends, axis=0) if g_ends else lo
        g_max = np.max(g_ends, axis=0) if g_ends else hi
        extent = float(open_band_extent)
        self.s_lower = np.where(np.isfinite(lo), lo, np.minimum(g_min, hi) - extent)
        self.s_upper = np.where(np.isfinite(hi), hi, np.maximum(g_max, lo) + extent)
        # ds/dsigma per band row
        self._ds = (self.s_upper - self.s_lower) / self.span

    def slack(self, x: np.ndarray) -> np.ndarray:
        """(k,) s of the band rows at x."""
        return self.s_lower + self._ds * x[self.nq:]

    def lift(self, q: np.ndarray) -> np.ndarray:
        """(ambient_dim,) x = (q, sigma) with s = clip(g(q), lower, upper) on the band rows."""
        q = np.asarray(q, dtype=float)
        if self.pinned:
            return np.append(q, 0.0)
        if not self.band_rows.size:
            return q.copy()
        g = self._g(q)[self.band_rows]
        s = np.clip(g, self.lower[self.band_rows], self.upper[self.band_rows])
        return np.concatenate([q, (s - self.s_lower) / self._ds])

    def value(self, x: np.ndarray) -> np.ndarray:
        """(codim,) F(x), the rows divided by their tolerances (the pinned sigma if empty)."""
        if self.pinned:
            return x[self.nq:self.nq + 1].copy()
        q = x[:self.nq]
        r = self._g(q) - self.lower
        if self.band_rows.size:
            r[self.band_rows] = r[self.band_rows] + self.lower[self.band_rows] - self.slack(x)
        return r * self._scale

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """(codim, ambient_dim) dF/dx."""
        J = np.zeros((max(self.codim, 1), self.ambient_dim))
        if self.pinned:
            J[0, self.nq] = 1.0
            return J
        J[:, :self.nq] = self._dg(x[:self.nq])
        J[self.band_rows, self.nq + np.arange(self.band_rows.size)] = -self._ds
        return J * self._scale[:, None]

    def on_manifold(self, x: np.ndarray) -> bool:
        """True when ||F(x)||_2 <= 1 (OMPL's test of a state)."""
        return bool(np.linalg.norm(self.value(x)) <= 1.0)

    def slack_inside(self, x: np.ndarray) -> bool:
        """True when every band row's s lies in [lower, upper]."""
        if not self.band_rows.size:
            return True
        s = self.slack(x)
        return bool(np.all(s >= self.lower[self.band_rows]) and
                    np.all(s <= self.upper[self.band_rows]))

    def sigma_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(k,) lower and upper ambient bounds of sigma (the sampling range)."""
        if self.pinned:
            return np.array([-self.span]), np.array([self.span])
        k = self.band_rows.size
        return np.zeros(k), np.full(k, self.span)


@dataclasses.dataclass
class OmplPlanner:
    """OMPL's RRTConnect in a constrained state space (see the module docstring)."""

    # "projected", "atlas" or "tangent-bundle".
    space: str
    # RRTConnect's range for the projected space (metric units); the atlas spaces use rho_s.
    step_size: float
    # Reach radius reported to smoothing (metric units; OMPL connects exactly).
    connection_tolerance: float
    # Wall-clock limit of one plan (s).
    max_time_s: float
    # OMPL's geodesic step: interpolation and motion-check resolution (metric units).
    delta: float
    # Newton iterations of OMPL's projection.
    projection_iterations: int = 50
    # "slack" (bands as g(q) - s = 0) or "residual" (our residual as the equality); None:
    # "residual" for the projected space, "slack" for the atlas spaces (see the module).
    formulation: str | None = None
    # Length of each slack coordinate's range (metric units).
    slack_span: float = 1.0
    # Sampling range of a one-sided band past the ends' values (the band form's units).
    open_band_extent: float = 1.0
    # Chart radius rho of the atlas spaces (metric units); OMPL's default when None.
    chart_radius: float | None = None

    def __post_init__(self):
        if self.space not in SPACES.values():
            raise ValueError(f"unknown OMPL state space {self.space!r}; choose one of "
                             f"{', '.join(SPACES.values())}")
        if self.formulation is None:
            self.formulation = "residual" if self.space == "projected" else "slack"
        if self.formulation not in FORMULATIONS:
            raise ValueError(f"unknown formulation {self.formulation!r}; choose one of "
                             f"{', '.join(FORMULATIONS)}")
        for name in ("step_size", "delta", "max_time_s", "slack_span"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, got {value!r}")

    @property
    def name(self) -> str:
        return f"ompl-{self.space}"

    def plan(self, start, goal, callables, *, rng: np.random.Generator) -> PlanResult:
        """Plans start -> goal on ``callables.constraint`` within ``callables.lower/upper``.

        Raises:
            ValueError: the callables carry no constraint or bounds (OMPL needs both).
            ImportError: ``ompl`` is not installed.
        """
        from ompl import base as ob
        from ompl import geometric as og
        from ompl import util as ou

        constraint = callables.constraint
        if constraint is None or callables.lower is None or callables.upper is None:
            raise ValueError("OMPL's planners need the segment's constraint and bounds")
        start = np.asarray(start, dtype=float)
        goal = np.asarray(goal, dtype=float)
        nq = start.shape[0]
        lower = np.asarray(callables.lower, dtype=float)
        upper = np.asarray(callables.upper, dtype=float)
        t0 = time.perf_counter()

        def failure(reason: str) -> PlanResult:
            return PlanResult(False, np.empty((0, nq)), reason, 0, time.perf_counter() - t0,
                              (0, 0))

        if not (callables.is_valid_fn(start) and _inside(start, lower, upper)):
            return failure("start invalid")
        if not (callables.is_valid_fn(goal) and _inside(goal, lower, upper)):
            return failure("goal invalid")
        form = SlackForm(constraint, ends=(start, goal), formulation=self.formulation,
                         slack_span=self.slack_span, open_band_extent=self.open_band_extent)
        n = form.ambient_dim

        class OmplConstraint(ob.Constraint):
            def __init__(self):
                super().__init__(n, max(form.codim, 1), 1.0)

            def function(self, x, out):
                out[:] = form.value(np.asarray(x))

            def jacobian(self, x, out):
                out[:, :] = form.jacobian(np.asarray(x))

        def state_valid(state) -> bool:
            x = np.array([state[i] for i in range(n)])
            q = x[:nq]
            return (_inside(q, lower, upper) and form.slack_inside(x)
                    and bool(callables.is_valid_fn(q)))

        ou.setLogLevel(ou.LOG_NONE)  # re-seeding logs "random number generation started"
        ou.RNG.setSeed(int(rng.integers(1, 2**31 - 1)))
        ou.setLogLevel(ou.LOG_DEBUG if _logger.isEnabledFor(logging.DEBUG) else ou.LOG_WARN)
        ompl_constraint = OmplConstraint()
        ompl_constraint.setMaxIterations(int(self.projection_iterations))

        ends = []
        for q, label in ((start, "start"), (goal, "goal")):
            q_plan = _onto_manifold(q, form, callables, lower, upper, fallback=functools.partial(
                _ompl_projection, form, ompl_constraint))
            if q_plan is None:
                return failure(f"{label} off the manifold and its projection failed")
            ends.append(q_plan)
        ambient = ob.RealVectorStateSpace(n)
        bounds = ob.RealVectorBounds(n)
        sigma_lo, sigma_hi = form.sigma_bounds()
        box_lo = np.concatenate([lower, sigma_lo])
        box_hi = np.concatenate([np.maximum(upper, lower + 1e-12), sigma_hi])
        for i in range(n):
            bounds.setLow(i, float(box_lo[i]))
            bounds.setHigh(i, float(box_hi[i]))
        ambient.setBounds(bounds)
        if self.space == "projected":
            space = ob.ProjectedStateSpace(ambient, ompl_constraint)
            info = ob.ConstrainedSpaceInformation(space)
        elif self.space == "atlas":
            space = ob.AtlasStateSpace(ambient, ompl_constraint)
            info = ob.ConstrainedSpaceInformation(space)
        else:
            space = ob.TangentBundleStateSpace(ambient, ompl_constraint)
            info = ob.TangentBundleSpaceInformation(space)
        space.setDelta(float(self.delta))
        if self.space != "projected" and self.chart_radius is not None:
            space.setRho(float(self.chart_radius))
        space.setup()
        setup = og.SimpleSetup(info)
        setup.setStateValidityChecker(state_valid)
        validator = None
        if self.space != "tangent-bundle":
            # OMPL's ConstrainedMotionValidator never checks a motion's end state (its geodesic
            # stops within delta of it), so RRTConnect's start tree can gain invalid vertices.
            inner = ob.ConstrainedMotionValidator(info)

            class EndCheckedMotionValidator(ob.MotionValidator):
                def checkMotion(self, s1, s2, *last_valid):
                    return state_valid(s2) and inner.checkMotion(s1, s2, *last_valid)

            validator = EndCheckedMotionValidator(info)
            info.setMotionValidator(validator)
        s, g = space.allocState(), space.allocState()
        s.copy(form.lift(ends[0]).tolist())
        g.copy(form.lift(ends[1]).tolist())
        if self.space != "projected":
            try:
                space.anchorChart(s)
                space.anchorChart(g)
            except RuntimeError as e:  # "manifold looks degenerate here"
                del setup, info, space, ambient, ompl_constraint, s, g, validator
                gc.collect()
                return failure(f"OMPL: {e}")
        setup.setStartAndGoalStates(s, g)
        planner = og.RRTConnect(info)
        planner.setRange(float(self.step_size) if self.space == "projected"
                         else float(space.getRho_s()))
        setup.setPlanner(planner)
        setup.setup()
        status = setup.solve(float(self.max_time_s))
        elapsed = time.perf_counter() - t0
        reason = ""
        if setup.haveExactSolutionPath():
            solution = setup.getSolutionPath()
            solution.interpolate()
            X = np.array([[solution.getState(k)[i] for i in range(n)]
                          for k in range(solution.getStateCount())])
            path = X[:, :nq].copy()
            path[0], path[-1] = ends[0], ends[1]
            if ends[0] is not start:
                path = np.vstack([start, path])
            if ends[1] is not goal:
                path = np.vstack([path, goal])
            path[0], path[-1] = start, goal
            reason = _check_path(path, constraint, callables, lower, upper,
                                 projected_ends=(ends[0] is not start, ends[1] is not goal))
            elapsed = time.perf_counter() - t0
        else:
            reason = "timeout" if elapsed >= self.max_time_s else f"OMPL: {status}"
        if reason:
            result = PlanResult(False, np.empty((0, nq)), reason, 0, elapsed, (0, 0))
        else:
            result = PlanResult(True, path, "", 0, elapsed, (0, 0))
        # Break the Python <-> C++ reference cycles before the next plan.
        del setup, planner, info, space, ambient, ompl_constraint, s, g, validator
        gc.collect()
        _logger.debug(f"{self.name}: {'ok' if result.success else result.reason} in "
                      f"{elapsed:.3f} s")
        return result


def _inside(q: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> bool:
    return bool(np.all(q >= lower) and np.all(q <= upper))


def _onto_manifold(q, form: SlackForm, callables, lower, upper, *, fallback):
    """q itself when its lift is on OMPL's manifold, else a valid projection of it joined to q
    by a valid straight edge: the segment's ``project_fn``'s, else ``fallback``'s (OMPL's Newton
    projection, which has no travel limit); None when neither gives one."""
    if form.on_manifold(form.lift(q)):
        return q
    for project_fn in (callables.project_fn, fallback):
        projected = project_fn(q)
        if projected is None:
            continue
        projected = np.asarray(projected, dtype=float)
        if (form.on_manifold(form.lift(projected)) and _inside(projected, lower, upper)
                and callables.is_valid_fn(projected)
                and callables.is_edge_valid_fn(q, projected)):
            return projected
    return None


def _ompl_projection(form: SlackForm, ompl_constraint, q):
    """q projected by OMPL's Newton projection of the lifted state, or None."""
    x = form.lift(q)
    return x[:form.nq] if ompl_constraint.project(x) else None


def _normalized_violation(constraint, q) -> float:
    """max_i |value_i(q)| / tolerance_i (0 for an empty constraint)."""
    if not int(constraint.codim):
        return 0.0
    return float(np.max(np.abs(constraint.value(q)) / np.asarray(constraint.tolerance)))


def _check_path(path, constraint, callables, lower, upper, *, projected_ends) -> str:
    """"" when every waypoint is valid and on the constraint and every edge valid, else why.

    The given ends are exempt from the constraint when they were projected (they are the
    caller's, off the planning band by construction).
    """
    first = 1 if projected_ends[0] else 0
    last = len(path) - 1 if projected_ends[1] else len(path)
    for k in range(len(path)):
        q = path[k]
        if not (_inside(q, lower, upper) and callables.is_valid_fn(q)):
            return f"OMPL path: waypoint {k} invalid"
        if first <= k < last and _normalized_violation(constraint, q) > _CHECK_SLACK:
            return f"OMPL path: waypoint {k} off the constraint"
    for k in range(len(path) - 1):
        if not callables.is_edge_valid_fn(path[k], path[k + 1]):
            return f"OMPL path: edge {k} invalid"
    return ""
