"""Tests for ipd_drake.omega.robot (Omega Optimization, here on the pouring arm)."""

import math
import subprocess
import sys

import numpy as np
import pytest
from pydrake.autodiffutils import InitializeAutoDiff
from testing_paths import REPO

import ipd_drake.omega.robot as mut
from ipd_drake.domains.pouring.constraints import (
    STRICT_TOLERANCE,
    PouringConstraints,
    PouringConstraintsConfig,
)
from ipd_drake.domains.pouring.scene import (
    POURING_SCENE_URL,
    POURING_START_Q,
    ROBOT_MODEL_INSTANCES,
)
from ipd_drake.manifolds.constraints import band_residual
from ipd_drake.manifolds.projection import ProjectionOptions, project
from ipd_drake.omega.points import OmegaOptions
from ipd_drake.omega.solvers import SolverConfig
from ipd_drake.robots import sawyer
from ipd_drake.robots.scenes import build_robot_diagram

ALL_IDS = (1, 2, 3)


def _optimizer(constraints, **kwargs):
    kwargs.setdefault("robot_model_instances", ROBOT_MODEL_INSTANCES)
    return mut.RobotOmegaOptimizer(kinematics=constraints.kinematics,
                                   constraint_for_set=constraints.constraint_for_set,
                                   scene=POURING_SCENE_URL, **kwargs)


@pytest.fixture(scope="module")
def constraints():
    diagram = build_robot_diagram(scene_text=sawyer.SAWYER_ALONE_DIRECTIVES)
    return PouringConstraints(sawyer.SawyerKinematics(diagram.plant()))


@pytest.fixture(scope="module")
def dut(constraints):
    return _optimizer(constraints)


@pytest.fixture(scope="module")
def on_set_q(constraints, dut):
    """A collision-free configuration inside the intersection (1, 2, 3), well inside the bands."""
    tight = PouringConstraints(constraints.kinematics, PouringConstraintsConfig(
        tilt_bound_rad=1e-3, centring_bound_m=1e-3, min_height_m=0.3))
    r = project(POURING_START_Q, tight.constraint_for_set(ALL_IDS),
                options=ProjectionOptions(max_iterations=200), lower=dut.lower, upper=dut.upper)
    assert r.success, r
    assert dut.is_valid(r.q)
    assert constraints.satisfied(ALL_IDS, r.q)
    return r.q


@pytest.fixture(scope="module")
def near_candidate(on_set_q, constraints):
    """on_set_q perturbed off the set (a keyframe-like sample)."""
    rng = np.random.default_rng(7)
    for _ in range(50):
        q = on_set_q + rng.normal(0.0, 0.08, size=7)
        if not constraints.satisfied(ALL_IDS, q):
            return q
    raise AssertionError("no off-set perturbation found")


def _assert_valid_point(dut, constraints, point, ids, scale=1.0):
    assert point.success, point.reason
    assert point.reason == ""
    assert point.q.shape == (7,)
    assert constraints.satisfied(ids, point.q, scale=scale)
    assert point.violation <= scale
    assert np.all(point.q >= dut.lower) and np.all(point.q <= dut.upper)
    assert dut.checker.CheckConfigCollisionFree(q=point.q)


def test_oo_from_near_candidate_is_strict_valid_and_close(dut, constraints, near_candidate):
    point = dut.intersection_point(ALL_IDS, near_candidate, method="OO")
    _assert_valid_point(dut, constraints, point, ALL_IDS)
    assert point.method == "OO" and point.constraint_ids == ALL_IDS
    assert np.array_equal(point.candidate, near_candidate)
    # The keyframe term keeps it near the candidate: closer than the on-set point we perturbed.
    assert np.linalg.norm(point.q - near_candidate) <= 0.08 * math.sqrt(7) * 2
    assert constraints.config.position_tolerance_m == STRICT_TOLERANCE
    assert 0.0 < point.solve_time_s < math.inf


@pytest.mark.parametrize("keyframe_space", ["task", "both"])
def test_oo_task_space_keyframe_terms(constraints, near_candidate, keyframe_space, dut):
    other = _optimizer(constraints, keyframe_space=keyframe_space, checker=dut.checker)
    point = other.intersection_point((1, 3), near_candidate, method="OO")
    _assert_valid_point(other, constraints, point, (1, 3))


def test_co_from_uniform_candidates(dut, constraints):
    rng = np.random.default_rng(3)
    points = [dut.intersection_point((1, 3), dut.uniform_candidate(rng), method="CO")
              for _ in range(3)]
    assert any(p.success for p in points), [p.reason for p in points]
    for p in points:
        assert p.method == "CO"
        if p.success:
            _assert_valid_point(dut, constraints, p, (1, 3))


def test_kf_returns_the_candidate_unchanged(dut, constraints, near_candidate):
    point = dut.intersection_point(ALL_IDS, near_candidate, method="KF")
    assert point.method == "KF"
    assert np.array_equal(point.q, near_candidate)
    assert point.q is not near_candidate
    assert point.success == dut.is_valid(near_candidate)
    assert point.violation > 1.0  # off the set: KF does not optimise
    outside = dut.upper + 0.1
    assert not dut.intersection_point(ALL_IDS, outside, method="KF").success


def test_groove_within_paper_acceptance(constraints, near_candidate, dut):
    groove = _optimizer(constraints, formulation="groove",
                        acceptance_tolerance=mut.PAPER_ACCEPTANCE, checker=dut.checker)
    point = groove.intersection_point(ALL_IDS, near_candidate, method="OO")
    assert point.success, point.reason
    full = constraints.constraint_for_set(ALL_IDS)
    assert np.max(np.abs(full.value(point.q))) <= mut.PAPER_ACCEPTANCE
    assert dut.is_valid(point.q)
    # A soft program, so it moves toward the set: closer than the candidate.
    assert np.max(np.abs(full.value(point.q))) < np.max(np.abs(full.value(near_candidate)))
    # Per-call override of the formulation on the hard optimizer gives the same program.
    same = dut.intersection_point(ALL_IDS, near_candidate, method="OO", formulation="groove")
    np.testing.assert_allclose(same.q, point.q, atol=1e-9)


def test_groove_gradient_matches_finite_differences(dut, near_candidate, on_set_q):
    fn = dut.groove_objective(ALL_IDS, on_set_q)
    q = near_candidate
    value, grad = fn(q)
    h = 1e-6
    fd = np.array([(fn(q + h * e)[0][0] - fn(q - h * e)[0][0]) / (2 * h) for e in np.eye(7)])
    np.testing.assert_allclose(grad[0], fd, rtol=1e-4, atol=1e-6)
    # Zero at the set with the candidate on it: every GL term at its minimum -weight.
    g = dut.groove
    minimum = -(g.tsr_position_weight + g.tsr_orientation_weight
                + g.keyframe_position_weight + g.keyframe_orientation_weight)
    assert dut.groove_objective(ALL_IDS, on_set_q)(on_set_q)[0][0] == pytest.approx(minimum)
    assert mut.groove_loss(0.0, 0.3, 10.0) == (-1.0, pytest.approx(1 / 0.18 + 10.0))


def test_native_constraints_are_equivalent_to_the_residuals(dut, constraints, on_set_q):
    """The C++ constraints of the "auto" back end measure exactly the Python residuals."""
    parts = dut.set_parts(constraints.constraint_for_set(ALL_IDS), 0.0)
    assert len(parts.native_rows) == 3 and parts.python_rows == ()
    assert len(parts.native) == 2  # the centring and height boxes merge into one
    angle, position = parts.native
    c = constraints.config
    rng = np.random.default_rng(11)
    for _ in range(20):
        q = on_set_q + rng.normal(0.0, 0.15, size=7)
        cos_tilt = float(angle.Eval(q)[0])
        tilt = math.acos(min(1.0, cos_tilt))
        assert tilt == pytest.approx(constraints.tilt_rad(q), abs=1e-9)
        r_upright = constraints.residuals[1].value(constraints.kinematics.X_WE(q).GetAsMatrix4())
        bound = math.acos(angle.lower_bound()[0])  # the constraint bounds cos(tilt)
        assert bound == pytest.approx(c.tilt_bound_rad)
        assert max(tilt - bound, 0.0) == pytest.approx(r_upright[0], abs=1e-9)
        p = position.Eval(q)
        lo, hi = position.lower_bound(), position.upper_bound()
        r_native = np.array([band_residual(p[i], lo[i], hi[i]) for i in range(3)])
        r_python = constraints.constraint_for_set((2, 3)).value(q)  # (x, y, z) rows
        np.testing.assert_allclose(r_native, r_python, atol=1e-9)
        # Same verdict as the Python residual at epsilon_scale 0 ...
        assert (angle.CheckSatisfied(q, 1e-12) and position.CheckSatisfied(q, 1e-12)) == \
            bool(np.all(np.abs(constraints.constraint_for_set(ALL_IDS).value(q)) <= 1e-12))
    # ... and the bands widen by epsilon_scale * tolerance.
    wide = dut.set_parts(constraints.constraint_for_set(ALL_IDS), 0.5)
    assert wide.native[0].lower_bound()[0] == pytest.approx(
        math.cos(c.tilt_bound_rad + 0.5 * c.angle_tolerance_rad))
    assert wide.native[1].lower_bound()[2] == pytest.approx(
        c.min_height_m - 0.5 * c.position_tolerance_m)
    # Their gradients are those of the same quantities (AutoDiff through the plant).
    assert position.Eval(InitializeAutoDiff(on_set_q)).shape == (3,)


def test_python_backend_and_non_native_models(constraints, near_candidate, dut):
    python = _optimizer(constraints, constraint_backend="python", checker=dut.checker)
    parts = python.set_parts(constraints.constraint_for_set(ALL_IDS), 1e-3)
    assert parts.native == [] and len(parts.python) == 1
    point = python.intersection_point(ALL_IDS, near_candidate, method="OO")
    _assert_valid_point(python, constraints, point, ALL_IDS)
    disc = PouringConstraints(constraints.kinematics, PouringConstraintsConfig(
        upright_model="rpy_box", centring_shape="disc"))
    mixed = _optimizer(disc, checker=dut.checker)
    parts = mixed.set_parts(disc.constraint_for_set(ALL_IDS), 1e-3)
    assert len(parts.native_rows) == 1 and len(parts.python_rows) == 2
    assert "TsrResidual" in parts.native_rows[0]  # the height box
    point = mixed.intersection_point(ALL_IDS, near_candidate, method="OO")
    _assert_valid_point(mixed, disc, point, ALL_IDS)


def test_solver_selection(dut, constraints, near_candidate, monkeypatch):
    assert OmegaOptions().solver.name == "nlopt"
    available = mut.available_solvers()
    assert "nlopt" in available
    used = []
    real = mut.make_solver

    def spy(config):
        used.append(config.name)
        return real(config)

    monkeypatch.setattr(mut, "make_solver", spy)
    dut.intersection_point((1, 3), near_candidate, method="OO")
    assert used == ["nlopt"]
    for name in ("snopt", "ipopt"):
        if name not in available:
            continue
        point = dut.intersection_point((1, 3), near_candidate, method="OO",
                                       options=OmegaOptions(solver=SolverConfig(name=name)))
        _assert_valid_point(dut, constraints, point, (1, 3))
    assert used[1:] == [n for n in ("snopt", "ipopt") if n in available]


def test_bad_inputs_raise_value_error(dut, constraints, near_candidate):
    with pytest.raises(ValueError, match="unknown solver 'gurobi'"):
        dut.intersection_point((1,), near_candidate, method="OO",
                               options=OmegaOptions(solver=SolverConfig(name="gurobi")))
    with pytest.raises(ValueError, match="unknown solver"):  # even when no solve is needed
        dut.intersection_point((1,), near_candidate, method="KF",
                               options=OmegaOptions(solver=SolverConfig(name="gurobi")))
    for bad in (near_candidate[:6], np.append(near_candidate, 0.0), [math.nan] * 7,
                np.full(7, np.inf), "q", np.zeros((7, 1))):
        for method in ("OO", "CO", "KF"):
            with pytest.raises(ValueError):
                dut.intersection_point((1, 3), bad, method=method)
    with pytest.raises(ValueError, match="no constraint id"):
        dut.intersection_point((1, 4), near_candidate, method="OO")
    with pytest.raises(ValueError, match="method"):
        dut.intersection_point((1,), near_candidate, method="XX")
    with pytest.raises(ValueError, match="formulation"):
        dut.intersection_point((1,), near_candidate, method="OO", formulation="soft")
    with pytest.raises(ValueError, match="keyframe_space"):
        _optimizer(constraints, keyframe_space="pose", checker=dut.checker)


def test_synthetic_candidates(dut, constraints):
    rng = np.random.default_rng(5)
    sets = [(1,), (1, 3), (1, 2, 3), (1, 2)]
    found = mut.near_intersection_candidates(dut, sets, 4, rng, noise_rad=0.05)
    assert len(found) == 4
    assert [ids for ids, _, _ in found] == sets
    for ids, candidate, q_on in found:
        assert constraints.satisfied(ids, q_on) and dut.is_valid(q_on)
        assert np.all(candidate >= dut.lower) and np.all(candidate <= dut.upper)


def test_collision_pairs_count_the_cup_as_robot(dut):
    pairs = dut.collision_candidate_pairs()
    cup = "cup::cup"
    assert (cup, "table::table_top") in pairs
    assert tuple(sorted((cup, "sawyer::right_l4"))) in pairs
    for hand in ("sawyer::right_hand", "sawyer::right_l6"):
        assert tuple(sorted((cup, hand))) not in pairs  # one welded group: filtered
    environment = ("table::", "receptacle::", "lower_box::")
    assert not any(a.startswith(environment) and b.startswith(environment) for a, b in pairs)
    assert dut.checker.CheckConfigCollisionFree(q=np.clip(POURING_START_Q, dut.lower,
                                                          dut.upper))


def test_bench_script_smoke():
    script = REPO / "scripts" / "bench_omega_solvers.py"
    run = subprocess.run([sys.executable, str(script), "--test", "--synthetic"],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr[-2000:]
    assert "nlopt  hard    auto" in run.stdout and "groove" in run.stdout


def test_fixed_coordinates_stay_put(dut, constraints, near_candidate):
    """A moving mask keeps the other coordinates at the candidate's values, bitwise."""
    moving = np.array([True] * 6 + [False])
    point = dut.intersection_point((1, 3), near_candidate, method="OO", moving=moving)
    if point.success:
        assert point.q[6] == np.clip(near_candidate, dut.lower, dut.upper)[6]
        _assert_valid_point(dut, constraints, point, (1, 3))
    with pytest.raises(ValueError, match="moving"):
        dut.intersection_point((1, 3), near_candidate, method="OO", moving=np.ones(6, bool))
