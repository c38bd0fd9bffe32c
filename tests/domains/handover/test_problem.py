"""The hand-over SMPP: who holds the cup, who moves, projections, intersection points, goal."""

import numpy as np
import pytest

import ipd_drake.domains.handover.problem as mut
from ipd_drake.domains.handover.scene import ROUTE, group_mask
from ipd_drake.omega.points import OmegaOptions
from ipd_drake.sequencing.problem import SmppProblem

SEQUENCE = [(1,), (1, 2), (1,), (1, 3), (1,)]


def test_is_an_smpp_problem(problem):
    assert isinstance(problem, SmppProblem)
    assert problem.nq == 16 and np.array_equal(problem.start, ROUTE["start"])


@pytest.mark.parametrize("sequence, holders", [
    (SEQUENCE, ["sawyer_1", "sawyer_1", "tray", "tray", "sawyer_2"]),
    ([(), (1,), (1, 2), (1,), (1, 3), (1,)],
     ["sawyer_1", "sawyer_1", "sawyer_1", "tray", "tray", "sawyer_2"]),
    # Leaving transfer B before the tray holds the cup changes nothing.
    ([(1,), (1, 3), (1,), (1, 2), (1,)], ["sawyer_1"] * 4 + ["tray"]),
    ([(1, 2), (1, 2, 3), (1, 3), (1,)], ["sawyer_1", "sawyer_1", "tray", "sawyer_2"]),
])
def test_who_holds_the_cup_follows_the_sequence_prefix(sequence, holders):
    assert mut.holders_along(sequence) == holders


def test_who_moves_in_each_segment(problem):
    expected = [("sawyer_1", "mobile_base"), ("sawyer_1", "mobile_base"),
                ("sawyer_1", "mobile_base", "sawyer_2"), ("mobile_base", "sawyer_2"),
                ("sawyer_2",)]
    for index, groups in enumerate(expected):
        np.testing.assert_array_equal(problem.moving(SEQUENCE, index), group_mask(*groups))
        assert np.array_equal(problem.segment(SEQUENCE, index).moving, group_mask(*groups))


def test_projection_moves_only_the_moving_coordinates(problem, rng):
    segment = problem.segment(SEQUENCE, 1)  # (1,2): arm 1 and the base move, arm 2 waits
    fixed = ~segment.moving
    for _ in range(5):
        q0 = ROUTE["transfer_A_point"] + rng.normal(0.0, 0.05, 16)
        q = segment.callables.project_fn(q0)
        assert q is not None
        assert np.array_equal(q[fixed], q0[fixed])  # bitwise
        c = segment.planning_constraint
        assert np.all(np.abs(c.value(q)) <= c.tolerance)


def test_segments_are_checked_with_their_holder(problem):
    q = ROUTE["transfer_B_point"]
    assert problem.segment(SEQUENCE, 3).callables.is_valid_fn(q)
    outside = q.copy()
    outside[7] = 1.3  # beyond base_x's limit
    assert not problem.segment(SEQUENCE, 3).callables.is_valid_fn(outside)


@pytest.mark.parametrize("index, name", [(1, "transfer_A_end"), (3, "transfer_B_end")])
def test_oo_hand_over_points_are_on_both_sets_and_valid_for_both_holders(problem, rng, index,
                                                                         name):
    before, after = problem.segment(SEQUENCE, index), problem.segment(SEQUENCE, index + 1)
    successes = 0
    for _ in range(4):
        candidate = ROUTE[name] + np.where(before.moving, rng.normal(0.0, 0.1, 16), 0.0)
        point = problem.transition_point(SEQUENCE, index, candidate, previous=ROUTE[name],
                                         method="OO", options=OmegaOptions())
        if not point.success:
            continue
        successes += 1
        assert point.violation <= 1.0
        assert np.array_equal(point.q[~before.moving], candidate[~before.moving])
        assert before.callables.is_valid_fn(point.q) and after.callables.is_valid_fn(point.q)
        holders = problem.transition_holders(SEQUENCE, index)
        assert len(holders) == 2 and problem.is_valid(point.q, holders)
    assert successes >= 3


def test_oo_points_far_from_their_candidate_are_rejected(problem, monkeypatch):
    candidate = ROUTE["transfer_A_end"] + np.where(problem.moving(SEQUENCE, 1), 0.05, 0.0)
    kept = problem.transition_point(SEQUENCE, 1, candidate, previous=ROUTE["transfer_A_end"],
                                    method="OO", options=OmegaOptions())
    assert kept.success
    monkeypatch.setattr(problem.config, "omega_max_move", 1e-6)
    point = problem.transition_point(SEQUENCE, 1, candidate, previous=ROUTE["transfer_A_end"],
                                     method="OO", options=OmegaOptions())
    assert not point.success and "from the keyframe candidate" in point.reason


def test_co_lands_on_either_side_of_the_stem(problem):
    rng = np.random.default_rng(11)
    sides = []
    for _ in range(8):
        candidate = problem.sample_uniform(rng)
        candidate[~problem.moving(SEQUENCE, 0)] = problem.start[~problem.moving(SEQUENCE, 0)]
        point = problem.transition_point(SEQUENCE, 0, candidate, previous=problem.start,
                                         method="CO", options=OmegaOptions(keyframe_weight=0.0))
        if point.success:
            x, y = point.q[7:9]
            assert -0.801 <= x <= 0.251 and -0.601 <= y <= -0.449
            sides.append(x < -0.40)
    assert len(sides) >= 4 and not all(sides)  # CO finds the pocket side too


def test_kf_keeps_the_candidate(problem):
    q = ROUTE["transfer_A_point"] + 0.01
    point = problem.transition_point(SEQUENCE, 0, q, previous=problem.start, method="KF",
                                     options=OmegaOptions())
    assert np.array_equal(point.q, q)


def test_goal_is_valid_on_the_last_set(problem):
    finals = np.array([ROUTE["goal"], ROUTE["goal"] + np.r_[np.zeros(9), np.full(7, 0.02)]])
    goal = problem.goal_from_demonstrations(finals, SEQUENCE)
    c = problem.constraint_for_segment(SEQUENCE, 4)
    assert np.all(np.abs(c.value(goal)) <= c.tolerance)
    assert problem.is_valid(goal, ("sawyer_2",))
    with pytest.raises(ValueError, match="finite"):
        problem.goal_from_demonstrations(np.zeros((1, 7)), SEQUENCE)


def test_bad_config_names_the_field():
    with pytest.raises(ValueError, match="base_metric_weight"):
        mut.HandoverProblemConfig(base_metric_weight=0.0).validate()
    with pytest.raises(ValueError, match="planning_margin"):
        mut.HandoverProblemConfig(planning_margin=0.01).validate()
    with pytest.raises(ValueError, match="omega_max_move"):
        mut.HandoverProblemConfig(omega_max_move=0.0).validate()
    with pytest.raises(ValueError, match="search_edge_step_size"):
        mut.HandoverProblemConfig(search_edge_step_size=0.0).validate()
    mut.HandoverProblemConfig(search_edge_step_size=None).validate()  # the fine check


def test_the_search_checks_edges_coarsely_and_the_path_finely(problem):
    """CBiRRT2's edges at search_edge_step_size; the edges that leave the planner (shortcuts,
    densification) at edge_step_size."""
    callables = problem.segment(SEQUENCE, 0).callables
    assert callables.search_edge_valid_fn is not None
    assert callables.search_edge_valid_fn is not callables.is_edge_valid_fn
    assert problem.config.search_edge_step_size > problem.config.edge_step_size


def test_the_planner_keeps_a_clearance_the_re_validation_does_not(problem):
    """Padding between robots and to the scene, none within one robot; true_geometry turns
    it off and back on (and the segments' remembered verdicts are forgotten both times)."""
    v = problem.variant(("sawyer_1",))
    plant = v.plant

    def body(instance, name):
        return int(plant.GetBodyByName(name, plant.GetModelInstanceByName(instance)).index())

    l6, l4 = body("sawyer_1", "right_l6"), body("sawyer_1", "right_l4")
    wall, base = body("t_wall", "t_wall"), body("mobile_base", "base_link")
    padding = problem.config.collision_padding_m
    M = np.array(v.checker.GetPaddingMatrix())
    assert padding > 0 and M[l6, wall] == padding and M[l6, base] == padding
    assert M[l6, l4] == 0.0
    segment = problem.segment(SEQUENCE, 0)
    assert segment.callables.is_valid_fn(problem.start)
    with problem.true_geometry():
        assert not v.checker.GetPaddingMatrix().any()
        assert segment.callables.is_valid_fn(problem.start)
    assert v.checker.GetPaddingMatrix()[l6, wall] == padding
