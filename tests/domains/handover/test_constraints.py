"""The hand-over constraints: residuals on the route, Jacobians against finite differences."""

import dataclasses

import numpy as np
import pytest

import ipd_drake.domains.handover.constraints as mut
from ipd_drake.domains.handover.scene import ROUTE, group_mask
from ipd_drake.manifolds.constraints import finite_difference_jacobian

SETS = [((1,), ("sawyer_1",)), ((1, 2), ("sawyer_1",)), ((1, 2), ("sawyer_1", "tray")),
        ((1,), ("tray",)), ((1, 3), ("tray",)), ((1, 3), ("tray", "sawyer_2")),
        ((1,), ("sawyer_2",)), ((2, 3), ("tray",))]


@pytest.fixture(scope="module")
def constraints(problem):
    return problem.variant(("sawyer_1",)).constraints


@pytest.mark.parametrize("ids, holders", SETS)
def test_jacobians_match_finite_differences(constraints, ids, holders):
    c = constraints.constraint(ids, holders)
    rng = np.random.default_rng(sum(ids) + len(holders))
    for name in ("transfer_A_point", "transfer_B_end", "start"):
        for _ in range(3):
            q = ROUTE[name] + rng.normal(0.0, 0.15, 16)
            if c.codim == 0:
                assert c.jacobian(q).shape == (0, 16)
                continue
            np.testing.assert_allclose(c.jacobian(q), finite_difference_jacobian(c.value, q),
                                       atol=1e-5)


@pytest.mark.parametrize("name, ids, holders", [
    ("start", (1,), ("sawyer_1",)), ("transfer_A_point", (1, 2), ("sawyer_1",)),
    ("transfer_A_end", (1, 2), ("sawyer_1", "tray")), ("transfer_B_point", (1, 3), ("tray",)),
    ("transfer_B_end", (1, 3), ("tray", "sawyer_2")), ("goal", (1,), ("sawyer_2",))])
def test_the_route_satisfies_its_sets(constraints, name, ids, holders):
    assert constraints.satisfied(ids, holders, ROUTE[name])


def test_upright_follows_the_holder(constraints):
    q = ROUTE["start"]  # arm 1 holds the cup upright; arm 2 waits with its hand tilted
    assert constraints.tilt_rad("sawyer_1", q) < 0.03 < 0.5 < constraints.tilt_rad("sawyer_2", q)
    assert constraints.satisfied((1,), ("sawyer_1",), q)
    assert not constraints.satisfied((1,), ("sawyer_2",), q)
    assert constraints.constraint((1,), ("tray",)).codim == 0  # the tray is always level
    both = constraints.constraint((1,), ("sawyer_1", "sawyer_2"))
    assert both.codim == 2


def test_transfer_a_is_relative_to_the_tray(constraints):
    q = ROUTE["transfer_A_point"].copy()
    c = constraints.constraint((2,), ("sawyer_1",))
    assert np.allclose(c.value(q), 0.0)
    J = c.jacobian(q + 1e-3)  # off the band edges: every row active nearby
    # The grasp rows depend on arm 1 and the base, never on arm 2.
    assert np.abs(J[:, group_mask("sawyer_2")]).max() == 0.0
    moved = q.copy()
    moved[7] += 0.05  # the base drives away under the cup
    # The grasp point is now 0.045 m behind the spot: 0.025 past the box edge at -0.02.
    assert np.abs(c.value(moved)[:3]).max() == pytest.approx(0.025, abs=1e-3)
    np.testing.assert_allclose(constraints.grasp_in_spot("sawyer_1", q), [0.005, 0.005, 0.069],
                               atol=1e-3)


def test_regions_and_the_narrowed_config(constraints):
    config = mut.HandoverConstraintsConfig()
    narrowed = config.narrowed(0.002)
    assert narrowed.tilt_bound_rad == pytest.approx(0.118)
    assert narrowed.spot_box_lower_m[2] == pytest.approx(0.068)
    assert narrowed.region_a_m[0] == pytest.approx(-0.798)
    q = ROUTE["transfer_B_point"].copy()
    np.testing.assert_allclose(constraints.base_xy(q), [0.80, 0.55])
    q[8] = 0.30  # below region B
    assert not constraints.satisfied((3,), ("tray",), q)


@pytest.mark.parametrize("change, field", [
    (dict(tilt_bound_rad=0.0), "tilt_bound_rad"),
    (dict(spot_box_lower_m=[0.0, 0.0, 0.1]), "spot box is empty"),
    (dict(region_a_m=[1.0, 0.0, 0.0, 1.0]), "region_a_m"),
    (dict(position_tolerance_m=float("nan")), "position_tolerance_m")])
def test_bad_configs_name_the_field(change, field):
    with pytest.raises(ValueError, match=field):
        dataclasses.replace(mut.HandoverConstraintsConfig(), **change).validate()


def test_unknown_ids_and_holders(constraints):
    with pytest.raises(ValueError, match="no constraint id"):
        constraints.constraint((4,), ("tray",))
    with pytest.raises(ValueError, match="unknown cup holder"):
        constraints.constraint((1,), ("table",))


def test_the_omega_program_expresses_every_residual_natively(problem):
    """Tilt cones and (relative) position boxes map onto Drake's C++ constraints exactly."""
    for holders in (("sawyer_1", "tray"), ("tray", "sawyer_2")):
        v = problem.variant(holders)
        for ids in ((1, 2), (1, 3)):
            parts = v.omega.set_parts(v.constraints.constraint(ids, holders), 1e-3)
            assert parts.python_rows == () and parts.native
