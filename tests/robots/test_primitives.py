"""Tests for ipd_drake.robots.primitives (the Drake -> planner callables) and the wall scene."""

import math
import textwrap

import numpy as np
import pytest

import ipd_drake.robots.primitives as mut
from ipd_drake.domains.pouring.scene import POURING_START_Q
from ipd_drake.manifolds.constraints import Unconstrained, is_satisfied
from ipd_drake.manifolds.pose import TsrConstraint
from ipd_drake.manifolds.projection import ProjectionOptions
from ipd_drake.manifolds.tsr import Tsr
from ipd_drake.planning.cbirrt import CbirrtOptions, cbirrt
from ipd_drake.robots import held_objects, sawyer, scenes
from ipd_drake.robots import wall_benchmark as wall_scene

TABLE_DIRECTIVES = textwrap.dedent("""\
    - add_model:
        name: table
        file: package://ipd_drake_models/objects/table.sdf
    - add_weld:
        parent: world
        child: table::table_top
        X_PC:
          translation: [0.75, 0.0, -0.285]
    """)
# Sawyer + table + the cup welded in the hand.
TINY_SCENE = sawyer.SAWYER_ALONE_DIRECTIVES + TABLE_DIRECTIVES + held_objects.held_cup_directives()
ROBOT = wall_scene.WALL_SCENE_ROBOT_INSTANCES

# Known configurations (checked with CalcRobotClearance when the tests were written).
Q_ZERO = np.zeros(7)
Q_TABLE_HIT = POURING_START_Q + np.array([0.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0])  # l4/table
Q_SELF_HIT = np.array([0.0, 0.0, 0.0, 3.0, 0.0, 0.0, 0.0])  # l4..l6 fold onto l0/l1
Q_BEYOND_LIMIT = np.array([3.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])  # j0 limit 3.0503; no collision
# Both free; the straight edge between them (j2 from 1.27 to 2.07) collides in its middle.
Q_EDGE_A = np.array([0.97, 0.54, 1.27, -1.34, 2.67, -0.07, 1.98])
Q_EDGE_B = np.array([0.97, 0.54, 2.07, -1.34, 2.67, -0.07, 1.98])


def upright_constraint(kinematics, theta=0.01, tolerance=1e-3):
    """The cup frame's roll and pitch within +-theta (rad); position and yaw free."""
    inf = math.inf
    bounds = [[-inf, inf]] * 3 + [[-theta, theta]] * 2 + [[-math.pi, math.pi]]
    tsr = Tsr(None, held_objects.CUP_IN_HAND.inverse(), bounds, name="upright")
    return TsrConstraint(kinematics, tsr, tolerance=(1e-3, tolerance))


@pytest.fixture(scope="module")
def checker():
    diagram = scenes.build_robot_diagram(scene_text=TINY_SCENE)
    return scenes.make_collision_checker(diagram, model_instance_names=ROBOT, edge_step_size=0.05)


@pytest.fixture(scope="module")
def kinematics(checker):
    return sawyer.SawyerKinematics(checker.plant())


@pytest.fixture(scope="module")
def constraint(kinematics):
    return upright_constraint(kinematics)


@pytest.fixture(scope="module")
def prims(checker, kinematics, constraint):
    return mut.make_primitives(checker, kinematics, constraint, step_size=0.2,
                                   edge_step_size=0.05)


# --------------------------------------------------------------------------- held objects


def test_held_cup_directives_match_the_wall_scene():
    text = held_objects.held_cup_directives()
    assert "parent: sawyer::right_hand" in text and "child: cup::cup" in text
    # The cup welded by the helper and by the wall scene file sits at X_WE * CUP_IN_HAND.
    ours = scenes.build_robot_diagram(scene_text=TINY_SCENE).plant()
    scene = scenes.build_robot_diagram(scene=wall_scene.WALL_SCENE_URL).plant()
    q = wall_scene.WALL_START_Q
    for plant in (ours, scene):
        kin = sawyer.SawyerKinematics(plant)
        context = plant.CreateDefaultContext()
        plant.SetPositions(context, q)
        X_WC = plant.CalcRelativeTransform(context, plant.world_frame(),
                                           plant.GetFrameByName(held_objects.CUP_FRAME))
        expected = kin.X_WE(q) @ held_objects.CUP_IN_HAND
        np.testing.assert_allclose(X_WC.GetAsMatrix4(), expected.GetAsMatrix4(), atol=1e-12)


def test_default_filtering_adjacent_links_and_held_cup(checker):
    pairs = scenes.filtered_robot_pairs(checker)
    chain = ["base", "right_arm_base_link", "right_l0", "right_l1", "right_l2", "right_l3",
             "right_l4", "right_l5", "right_l6", "right_hand"]
    # Every joint-connected (parent, child) pair is filtered by MultibodyPlant.
    for parent, child in zip(chain[:-1], chain[1:], strict=True):
        assert (parent, child) in pairs
    # The cup is welded to right_hand, which is welded to right_l6: one welded group.
    assert ("right_hand", "cup") in pairs
    assert ("right_l6", "cup") in pairs
    # The world-welded table and the world-welded robot base are filtered (silently).
    assert ("base", "table_top") in pairs
    # Nothing else: near-adjacent links and the cup against the wrist are checked.
    for a, b in [("right_l0", "right_l2"), ("right_l4", "right_l6"), ("right_l1", "right_l3"),
                 ("right_l5", "cup"), ("right_l4", "cup")]:
        assert (a, b) not in pairs
    assert ("right_l5", "cup") not in pairs and ("right_l0", "table_top") not in pairs


def test_held_cup_must_be_part_of_the_robot(kinematics, constraint):
    # A block that touches only the cup (2 cm into its far side) at WALL_START_Q.
    q = wall_scene.WALL_START_Q
    p = (kinematics.X_WE(q) @ held_objects.CUP_IN_HAND).translation()
    block = textwrap.dedent(f"""\
        - add_model:
            name: block
            file: package://ipd_drake_models/objects/wall.sdf
        - add_weld:
            parent: world
            child: block::wall
            X_PC:
              translation: [{p[0] + 0.37:.9f}, {p[1]:.9f}, {p[2] - 0.15:.9f}]
        """)
    text = sawyer.SAWYER_ALONE_DIRECTIVES + block + held_objects.held_cup_directives()
    with_cup = scenes.make_collision_checker(scenes.build_robot_diagram(scene_text=text),
                                             model_instance_names=ROBOT)
    assert scenes.unchecked_moving_bodies(with_cup) == []
    assert not with_cup.CheckConfigCollisionFree(q)
    arm_only = scenes.make_collision_checker(scenes.build_robot_diagram(scene_text=text),
                                             model_instance_names=("sawyer",))
    # The pitfall: the cup counts as environment, and environment pairs are never checked.
    assert arm_only.CheckConfigCollisionFree(q)
    assert scenes.unchecked_moving_bodies(arm_only) == ["cup::cup"]
    with pytest.raises(ValueError, match="cup::cup"):
        mut.make_primitives(arm_only, kinematics, constraint, step_size=0.2)
    prims = mut.make_primitives(with_cup, kinematics, constraint, step_size=0.2)
    assert not prims.is_valid_fn(q)


# --------------------------------------------------------------------------- validity


def test_known_free_and_colliding_configurations(prims, checker):
    assert prims.is_valid_fn(Q_ZERO)
    assert prims.is_valid_fn(POURING_START_Q)
    assert prims.is_valid_fn(wall_scene.WALL_START_Q)
    assert not prims.is_valid_fn(Q_TABLE_HIT)
    assert not prims.is_valid_fn(Q_SELF_HIT)
    # Outside the joint limits: invalid although the checker (which ignores limits) says free.
    assert checker.CheckConfigCollisionFree(Q_BEYOND_LIMIT)
    assert not prims.is_valid_fn(Q_BEYOND_LIMIT)
    # Edges.
    assert prims.is_edge_valid_fn(Q_ZERO, Q_ZERO + 0.1)
    assert prims.is_edge_valid_fn(POURING_START_Q, POURING_START_Q)
    assert not prims.is_edge_valid_fn(POURING_START_Q, Q_TABLE_HIT)
    # Both ends free, the middle is not (j2 sweeps the arm through a collision).
    assert prims.is_valid_fn(Q_EDGE_A) and prims.is_valid_fn(Q_EDGE_B)
    assert not prims.is_edge_valid_fn(Q_EDGE_A, Q_EDGE_B)
    assert not prims.is_edge_valid_fn(Q_BEYOND_LIMIT, Q_ZERO)
    assert checker.edge_step_size() == pytest.approx(0.05)
    assert prims.counters.config_checks > 0


def test_a_checked_edge_is_remembered_with_its_verdict(checker, kinematics, constraint):
    """An edge checked again (same ends, in order) is answered from memory with the verdict
    the checker gave; forget() drops the edges too."""
    prims = mut.make_primitives(checker, kinematics, constraint, step_size=0.2)
    counters = prims.counters
    q_free = Q_ZERO + 0.2
    for q1, q2, expected in ((Q_ZERO, q_free, True), (Q_EDGE_A, Q_EDGE_B, False)):
        assert prims.is_edge_valid_fn(q1, q2) is expected
        checks = counters.edge_collision_checks
        assert prims.is_edge_valid_fn(q1, q2) is expected
        assert counters.edge_collision_checks == checks  # from memory
    assert prims.is_edge_valid_fn(q_free, Q_ZERO)  # reversed: another edge, checked
    assert counters.edge_collision_checks == checks + 1
    prims.is_valid_fn.forget()
    assert not prims.is_edge_valid_fn(Q_EDGE_A, Q_EDGE_B)
    assert counters.edge_collision_checks == checks + 2
    step = checker.edge_step_size()
    try:  # another edge step on the checker: the edge is checked at it, not remembered
        checker.set_edge_step_size(0.5 * step)
        assert prims.is_edge_valid_fn(Q_ZERO, q_free)
        assert counters.edge_collision_checks == checks + 3
    finally:
        checker.set_edge_step_size(step)


def test_forget_drops_the_known_verdicts(checker, kinematics, constraint):
    """After the checker's geometry changes (here: a padding), remembered verdicts are not
    the checker's until forgotten."""
    prims = mut.make_primitives(checker, kinematics, constraint, step_size=0.2)
    saved = np.array(checker.GetPaddingMatrix())  # a copy: the binding returns a view
    assert prims.is_valid_fn(POURING_START_Q)
    try:
        checker.SetPaddingAllRobotEnvironmentPairs(1.0)
        assert prims.is_valid_fn(POURING_START_Q)  # remembered
        prims.is_valid_fn.forget()
        assert not prims.is_valid_fn(POURING_START_Q)
    finally:
        checker.SetPaddingMatrix(saved)
    prims.is_valid_fn.forget()
    assert prims.is_valid_fn(POURING_START_Q)


@pytest.mark.parametrize("bad", [np.zeros(6), np.zeros(8), np.zeros((1, 7)), np.zeros((7, 1)),
                                 "not a configuration", [1, 2, "x", 4, 5, 6, 7], None])
def test_bad_shapes_raise_value_error(prims, bad):
    with pytest.raises(ValueError):
        prims.is_valid_fn(bad)
    with pytest.raises(ValueError):
        prims.is_edge_valid_fn(Q_ZERO, bad)
    with pytest.raises(ValueError):
        prims.is_edge_valid_fn(bad, Q_ZERO)
    with pytest.raises(ValueError):
        prims.project_fn(bad)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, 1e308])
def test_non_finite_or_huge_values_are_invalid_not_a_crash(prims, value):
    q = Q_ZERO.copy()
    q[3] = value
    assert prims.is_valid_fn(q) is False
    assert prims.is_edge_valid_fn(Q_ZERO, q) is False
    assert prims.is_edge_valid_fn(q, Q_ZERO) is False
    if not math.isfinite(value):
        assert prims.project_fn(q) is None


def test_make_primitives_rejects_bad_arguments(checker, kinematics, constraint):
    with pytest.raises(ValueError, match="step_size"):
        mut.make_primitives(checker, kinematics, constraint, step_size=0.0)
    with pytest.raises(ValueError, match="edge_step_size"):
        mut.make_primitives(checker, kinematics, constraint, step_size=0.2,
                            edge_step_size=-1.0)
    with pytest.raises(ValueError, match="6 coordinates"):
        mut.make_primitives(checker, kinematics, Unconstrained(6), step_size=0.2)
    other = scenes.make_collision_checker(
        scenes.build_robot_diagram(scene_text=TINY_SCENE.replace("name: sawyer", "name: kuka")
                                   .replace("sawyer::", "kuka::")),
        model_instance_names=("kuka", "cup"))
    with pytest.raises(ValueError, match="model instance"):
        mut.make_primitives(other, kinematics, constraint, step_size=0.2)


def test_extra_plant_positions_are_mapped(kinematics, constraint):
    # A spare cup floating out of reach adds 7 positions to the checker's plant.
    spare = textwrap.dedent("""\
        - add_model:
            name: spare_cup
            file: package://ipd_drake_models/objects/cup.sdf
            default_free_body_pose:
              cup:
                translation: [2.0, 2.0, 0.5]
        """)
    text = (sawyer.SAWYER_ALONE_DIRECTIVES + TABLE_DIRECTIVES + spare
            + held_objects.held_cup_directives())
    big = scenes.make_collision_checker(scenes.build_robot_diagram(scene_text=text),
                                        model_instance_names=ROBOT)
    assert big.plant().num_positions() == 14
    prims = mut.make_primitives(big, kinematics, constraint, step_size=0.2)
    assert prims.is_valid_fn(POURING_START_Q)
    assert not prims.is_valid_fn(Q_TABLE_HIT)
    assert prims.is_edge_valid_fn(Q_ZERO, Q_ZERO + 0.1)
    with pytest.raises(ValueError):
        prims.is_valid_fn(np.zeros(14))


# --------------------------------------------------------------------------- planner callables


def test_distance_steer_and_sample(prims, kinematics):
    rng = np.random.default_rng(3)
    Q = rng.uniform(-1, 1, size=(5, 7))
    q = rng.uniform(-1, 1, size=7)
    np.testing.assert_allclose(prims.distance_fn(q, Q), np.linalg.norm(Q - q, axis=1))
    assert prims.distance_fn(q, Q[:1]).shape == (1,)
    q_to = q + 1.0
    stepped = prims.steer_fn(q, q_to, 0.2)
    assert np.linalg.norm(stepped - q) == pytest.approx(0.2)
    assert np.array_equal(prims.steer_fn(q, q + 0.01, 0.2), q + 0.01)
    samples = np.array([prims.sample_fn(np.random.default_rng(7)) for _ in range(2)])
    assert np.array_equal(samples[0], samples[1])  # only the rng passed in
    many = np.array([prims.sample_fn(rng) for _ in range(200)])
    assert np.all(many >= kinematics.lower) and np.all(many <= kinematics.upper)
    np.testing.assert_array_equal(prims.lower, kinematics.lower)


def test_project_fn(prims, checker, constraint, kinematics):
    q = wall_scene.WALL_START_Q + np.array([0.05, -0.03, 0.04, 0.02, -0.05, 0.03, 0.0])
    assert not is_satisfied(constraint, q)
    q_p = prims.project_fn(q)
    assert q_p is not None
    assert is_satisfied(constraint, q_p)
    assert np.all(q_p >= kinematics.lower) and np.all(q_p <= kinematics.upper)
    assert np.linalg.norm(q_p - q) <= prims.projection_options.max_travel
    assert prims.projection_options.max_travel == pytest.approx(0.4)  # 2 * step_size
    # Already on the manifold: returned (essentially) unchanged.
    np.testing.assert_allclose(prims.project_fn(wall_scene.WALL_START_Q), wall_scene.WALL_START_Q,
                               atol=1e-9)
    # A projection that would travel farther than allowed fails (None), no exception.
    strict = mut.make_primitives(checker, kinematics, constraint,
                                     step_size=0.2, max_projection_travel=1e-3)
    assert strict.project_fn(q) is None


def test_cbirrt_plans_a_short_constrained_motion(prims, constraint):
    start = np.array(wall_scene.WALL_START_Q)
    # The goal: a nearby configuration projected onto the upright manifold (deterministic).
    goal = prims.project_fn(start + np.array([0.45, -0.2, 0.1, -0.15, 0.0, 0.1, 0.2]))
    assert goal is not None and prims.is_valid_fn(goal)
    assert np.linalg.norm(goal - start) > 0.4  # more than two steps
    result = cbirrt(start, goal, **prims.planner_kwargs(),
                    options=CbirrtOptions(step_size=0.2, max_iterations=2000, max_time_s=20.0),
                    rng=np.random.default_rng(0))
    assert result.success, result.reason
    assert result.path.shape[0] > 2
    assert_valid_constrained_path(result.path, start, goal, prims, constraint, step_size=0.2)


def assert_valid_constrained_path(path, start, goal, prims, constraint, *, step_size):
    assert np.array_equal(path[0], start) and np.array_equal(path[-1], goal)
    for q in path:
        assert is_satisfied(constraint, q)
        assert prims.is_valid_fn(q)
    for a, b in zip(path[:-1], path[1:], strict=True):
        assert prims.is_edge_valid_fn(a, b)
        assert np.linalg.norm(b - a) <= step_size + 1e-3  # a step (+ a root's tiny offset)


# --------------------------------------------------------------------------- wall scene


@pytest.fixture(scope="module")
def wall():
    diagram = scenes.build_robot_diagram(scene=wall_scene.WALL_SCENE_URL)
    checker = scenes.make_collision_checker(diagram, model_instance_names=ROBOT,
                                            edge_step_size=0.05)
    kinematics = sawyer.SawyerKinematics(checker.plant())
    return checker, kinematics


def test_wall_problem_endpoints(wall):
    checker, kinematics = wall
    assert scenes.unchecked_moving_bodies(checker) == []
    equality = upright_constraint(kinematics, theta=0.0, tolerance=1e-4)
    for q, p_expected in ((wall_scene.WALL_START_Q, wall_scene.WALL_START_CUP_POSITION),
                          (wall_scene.WALL_GOAL_Q, wall_scene.WALL_GOAL_CUP_POSITION)):
        assert kinematics.within_limits(q)
        assert checker.CheckConfigCollisionFree(q)
        assert checker.CalcRobotClearance(q, 0.1).distances().min() > 0.03
        assert is_satisfied(equality, q)  # tilt < 1e-4 rad
        X_WC = kinematics.X_WE(q) @ held_objects.CUP_IN_HAND
        np.testing.assert_allclose(X_WC.translation(), p_expected, atol=1e-6)
    assert wall_scene.WALL_START_CUP_POSITION[1] < 0 < wall_scene.WALL_GOAL_CUP_POSITION[1]
    # The straight joint-space edge is blocked: the problem needs a detour.
    assert not checker.CheckEdgeCollisionFree(wall_scene.WALL_START_Q, wall_scene.WALL_GOAL_Q)


def test_cbirrt_solves_the_wall_problem(wall):
    checker, kinematics = wall
    # The benchmark's equality form: tilt (roll, pitch) = 0 within 1e-3 rad per row.
    constraint = upright_constraint(kinematics, theta=0.0, tolerance=1e-3)
    prims = mut.make_primitives(checker, kinematics, constraint, step_size=0.2,
                                    projection_options=ProjectionOptions(tolerance_scale=1.0))
    start, goal = np.array(wall_scene.WALL_START_Q), np.array(wall_scene.WALL_GOAL_Q)
    result = cbirrt(start, goal, **prims.planner_kwargs(),
                    options=CbirrtOptions(step_size=0.2, max_iterations=5000, max_time_s=30.0),
                    rng=np.random.default_rng(0))
    assert result.success, result.reason
    assert result.num_iterations > 0  # the direct attempt is blocked by the wall
    assert_valid_constrained_path(result.path, start, goal, prims, constraint, step_size=0.2)
    # The cup went over the wall (top at z = 0.015) or around its near end (x = 0.45).
    cups = np.array([(kinematics.X_WE(q) @ held_objects.CUP_IN_HAND).translation()
                     for q in result.path])
    crossing = cups[np.argmax(cups[:, 1] > 0)]
    assert crossing[2] - held_objects.CUP_HEIGHT / 2 > 0.015 or crossing[0] < 0.45


def test_planner_kwargs_fit_shortcut_smoothing(prims, constraint):
    from ipd_drake.planning.smoothing import shortcut_smooth

    start = np.array(wall_scene.WALL_START_Q)
    goal = prims.project_fn(start + np.array([0.45, -0.2, 0.1, -0.15, 0.0, 0.1, 0.2]))
    path = np.array([start, prims.project_fn(0.5 * (start + goal) + 0.05), goal])
    result = shortcut_smooth(path, **prims.planner_kwargs(with_sample_fn=False), step_size=0.2,
                             connection_tolerance=0.1, max_iterations=20, max_time_s=5.0,
                             rng=np.random.default_rng(0))
    assert np.array_equal(result.path[0], start) and np.array_equal(result.path[-1], goal)
    assert all(is_satisfied(constraint, q) for q in result.path[1:-1])


def test_remembered_verdicts_give_drakes_edge_answers(checker, kinematics, constraint):
    """Edges with known ends are checked point by point; the answers are Drake's own."""
    prims = mut.make_primitives(checker, kinematics, constraint, step_size=0.2,
                                edge_step_size=0.05)
    rng = np.random.default_rng(7)
    plant_q = np.asarray(checker.plant().GetPositions(checker.plant().CreateDefaultContext()))
    indices = mut._position_indices(checker, kinematics.joints)

    def full(q):
        out = plant_q.copy()
        out[indices] = q
        return out

    agree = 0
    for _ in range(60):
        q1 = rng.uniform(kinematics.lower, kinematics.upper) * 0.5
        q2 = q1 + rng.normal(0.0, 0.3, 7)
        q2 = np.clip(q2, kinematics.lower, kinematics.upper)
        expected = bool(checker.CheckEdgeCollisionFree(full(q1), full(q2)))
        prims.is_valid_fn(q1)  # q1 known (free or not), as a planner's vertex is
        if rng.random() < 0.5:
            prims.is_valid_fn(q2)
        assert prims.is_edge_valid_fn(q1, q2) == expected
        assert prims.is_edge_valid_fn(q1, q2) == expected  # both ends known now
        assert prims.is_valid_fn(q2) == bool(checker.CheckConfigCollisionFree(full(q2)))
        agree += expected
    assert 0 < agree < 60  # both verdicts occurred
    assert prims.counters.checked_configurations > 0


def test_batched_validity_is_is_valid_fn_row_by_row(checker, kinematics, constraint):
    """are_valid_fn (one Drake call for the unknown rows) answers what is_valid_fn answers for
    each row: free, colliding, outside the limits, non-finite, known or not."""
    prims = mut.make_primitives(checker, kinematics, constraint, step_size=0.2)
    rng = np.random.default_rng(3)
    rows = [Q_ZERO, POURING_START_Q, Q_TABLE_HIT, Q_SELF_HIT, Q_BEYOND_LIMIT,
            np.where(np.arange(7) == 3, math.nan, Q_ZERO)]
    rows += [rng.uniform(kinematics.lower, kinematics.upper) for _ in range(30)]
    Q = np.array(rows)
    prims.is_valid_fn(Q[7])  # one row known already
    batched = prims.are_valid_fn(Q)
    fresh = mut.make_primitives(checker, kinematics, constraint, step_size=0.2)
    expected = [fresh.is_valid_fn(q) for q in Q]
    assert batched.dtype == bool and batched.tolist() == expected
    assert prims.is_valid_fn.batch is prims.are_valid_fn  # what the re-validation looks for
    assert 0 < sum(expected) < len(expected)
    with pytest.raises(ValueError):
        prims.are_valid_fn(Q[:, :6])


def test_max_edge_metric_checks_no_joint_moving_more_than_a_step(checker, kinematics, constraint):
    """edge_metric="max": an edge is free exactly when its ends and every point
    q1 + k / n (q2 - q1), n = ceil(max_j |q2_j - q1_j| / edge_step), are collision-free, known
    ends or not; fewer points than Drake's L2 spacing."""
    prims = mut.make_primitives(checker, kinematics, constraint, step_size=0.2,
                                edge_step_size=0.05, edge_metric="max")
    rng = np.random.default_rng(11)
    agree = 0
    for _ in range(40):
        q1 = rng.uniform(kinematics.lower, kinematics.upper) * 0.5
        q2 = np.clip(q1 + rng.normal(0.0, 0.3, 7), kinematics.lower, kinematics.upper)
        n = max(1, math.ceil(np.abs(q2 - q1).max() / 0.05))
        points = [q2] + [(1 - k / n) * q1 + k / n * q2 for k in range(n)]
        expected = all(checker.CheckConfigCollisionFree(q) for q in points)
        if rng.random() < 0.5:
            prims.is_valid_fn(q1)
        assert prims.is_edge_valid_fn(q1, q2) == expected
        assert prims.is_edge_valid_fn(q1, q2) == expected  # both ends known now
        agree += expected
    assert 0 < agree < 40
    with pytest.raises(ValueError, match="edge_metric"):
        mut.make_primitives(checker, kinematics, constraint, step_size=0.2, edge_metric="l3")


def test_penetration_prefilter_flags_only_configurations_the_checker_calls_colliding(
        checker, kinematics):
    """scenes.penetration_prefilter: True only where CheckConfigCollisionFree says collision
    (so 'prefilter or not checker' is the checker's verdict), and for most colliding draws."""
    from ipd_drake.robots.scenes import penetration_prefilter

    colliding = penetration_prefilter(checker)
    rng = np.random.default_rng(2)
    flagged = missed = 0
    for _ in range(150):
        q = rng.uniform(kinematics.lower, kinematics.upper)
        free = checker.CheckConfigCollisionFree(q)
        if colliding(q):
            assert not free
            flagged += 1
        elif not free:
            missed += 1
    assert flagged > 0 and missed <= flagged // 4
    assert not colliding(POURING_START_Q)


def test_the_search_edge_check_is_coarser_and_none_without_a_step(checker, kinematics,
                                                                  constraint):
    """search_edge_valid_fn checks an edge at the coarser step (fewer configurations), with
    the same verdicts on a free and on a colliding edge here; it is None when no step is
    given."""
    assert mut.make_primitives(checker, kinematics, constraint,
                               step_size=0.2).search_edge_valid_fn is None
    fine = mut.make_primitives(checker, kinematics, constraint, step_size=0.2,
                               edge_step_size=0.01, edge_metric="max")
    coarse = mut.make_primitives(checker, kinematics, constraint, step_size=0.2,
                                 edge_step_size=0.01, edge_metric="max",
                                 search_edge_step_size=0.05)
    q_free = Q_ZERO + 0.2
    assert fine.is_edge_valid_fn(Q_ZERO, q_free) and coarse.search_edge_valid_fn(Q_ZERO, q_free)
    assert fine.counters.checked_configurations > 2 * coarse.counters.checked_configurations
    assert not coarse.search_edge_valid_fn(Q_EDGE_A, Q_EDGE_B)
    assert coarse.is_edge_valid_fn(Q_ZERO, q_free)  # the fine check is still there
    with pytest.raises(ValueError, match="search_edge_step_size"):
        mut.make_primitives(checker, kinematics, constraint, step_size=0.2,
                            search_edge_step_size=0.0)
