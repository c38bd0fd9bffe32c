import numpy as np
import pytest

import ipd_drake.domains.planar.omega as mut
from ipd_drake.domains.planar.world import PlanarDomain
from ipd_drake.manifolds.constraints import is_satisfied
from ipd_drake.omega.solvers import SolverConfig


@pytest.fixture
def domain():
    return PlanarDomain()


def test_oo_picks_the_branch_near_the_keyframe(domain):
    near_top = np.array([415.0, 880.0, -0.5])
    p = mut.planar_intersection_point(domain, (1, 2), near_top, method="OO")
    assert p.success and p.piece == "top"
    assert is_satisfied(domain.constraint_for_set((1, 2)), p.q, scale=0.01)
    near_bottom = np.array([390.0, 310.0, 0.5])
    p = mut.planar_intersection_point(domain, (1, 2), near_bottom, method="OO")
    assert p.success and p.piece == "bottom"


def test_co_is_the_projection_of_an_uninformed_candidate(domain):
    p = mut.planar_intersection_point(domain, (1, 2), np.array([1500.0, 700.0, 2.0]),
                                      method="CO")
    assert p.success and p.piece == "top"
    p = mut.planar_intersection_point(domain, (1, 2), np.array([100.0, 450.0, 2.0]),
                                      method="CO")
    assert p.success and p.piece == "bottom"


def test_kf_returns_the_raw_sample(domain):
    c = np.array([412.0, 890.0, 0.1])
    p = mut.planar_intersection_point(domain, (1, 2), c, method="KF")
    assert p.success and np.array_equal(p.q, c) and p.violation > 1


def test_single_constraint_and_segment_pieces(domain):
    p = mut.planar_intersection_point(domain, (1,), np.array([380.0, 600.0, 0.5]), method="OO")
    assert p.success and p.q[0] == pytest.approx(405.0, abs=0.01)
    assert p.q[1] == pytest.approx(600.0, abs=0.5) and p.q[2] == pytest.approx(0.5, abs=1e-3)
    assert mut.planar_intersection_point(domain, (1, 3), np.zeros(3), method="OO").reason


@pytest.mark.parametrize("solver", ["nlopt", "snopt", "ipopt"])
def test_solvers_agree(domain, solver):
    options = mut.OmegaOptions(solver=SolverConfig(name=solver))
    p = mut.planar_intersection_point(domain, (2, 3), np.array([1190.0, 880.0, -2.0]),
                                      method="OO", options=options)
    assert p.success
    np.testing.assert_allclose(p.q[:2], [1205.0, 895.0], atol=0.01)


def test_paper_epsilon_allows_a_relaxed_point(domain):
    p = mut.planar_intersection_point(domain, (1, 2), np.array([390.0, 880.0, -0.5]),
                                      method="OO", options=mut.paper_omega_options())
    assert p.success and p.violation <= 5.0


def test_bad_method_and_solver(domain):
    with pytest.raises(ValueError, match="unknown intersection-point method"):
        mut.IntersectionMethod.parse("XX")
    with pytest.raises(ValueError, match="unknown solver"):
        mut.planar_intersection_point(domain, (1,), np.zeros(3), method="OO",
                                      options=mut.OmegaOptions(solver=SolverConfig(name="foo")))
