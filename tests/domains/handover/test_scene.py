"""The hand-over workcell: the plant's coordinates, each robot's motion, the cup's holders."""

import numpy as np
import pytest

import ipd_drake.domains.handover.scene as mut
from ipd_drake.robots.kinematics import FrameKinematics
from ipd_drake.robots.scenes import build_robot_diagram, make_collision_checker


@pytest.fixture(scope="module")
def bare():
    robot = build_robot_diagram(scene=mut.HANDOVER_SCENE_URL)
    return robot, FrameKinematics(robot.plant(), mut.JOINTS)


def test_the_plant_has_the_16_coordinates_in_q_order(bare):
    robot, kinematics = bare
    plant = robot.plant()
    assert plant.num_positions() == mut.NQ == 16
    np.testing.assert_array_equal(kinematics.position_indices, np.arange(16))
    for name, columns in mut.COORDINATE_GROUPS.items():
        instance = plant.GetModelInstanceByName(name)
        assert plant.num_positions(instance) == len(columns)
    assert mut.CONFIGURATION_NAMES[7] == "mobile_base::base_x"
    assert mut.CONFIGURATION_NAMES[9] == "sawyer_2::right_j0"


def test_every_robot_moves_only_its_own_bodies(bare):
    _, kin = bare
    q0 = np.array(mut.ROUTE["start"])
    frames = {"sawyer_1": mut.HAND_FRAMES["sawyer_1"], "mobile_base": mut.CUP_SPOT,
              "sawyer_2": mut.HAND_FRAMES["sawyer_2"]}
    p0 = {k: kin.frame_pose(f, q0).translation() for k, f in frames.items()}
    for group, columns in mut.COORDINATE_GROUPS.items():
        q = q0.copy()
        q[list(columns)] += 0.1
        for other, frame in frames.items():
            moved = np.linalg.norm(kin.frame_pose(frame, q).translation() - p0[other]) > 1e-3
            assert moved == (other == group), (group, other)


def test_the_base_coordinates_are_the_world_xy_of_its_link(bare):
    _, kin = bare
    q = np.array(mut.ROUTE["start"])
    q[7:9] = [0.3, -0.2]
    np.testing.assert_allclose(kin.frame_pose(mut.BASE_LINK, q).translation(), [0.3, -0.2, 0])
    np.testing.assert_allclose(kin.frame_pose(mut.CUP_SPOT, q).translation(), [0.3, -0.2, 0.75])
    # No rotation joint: the cup spot stays level wherever the base drives.
    np.testing.assert_allclose(kin.frame_pose(mut.CUP_SPOT, q).rotation().matrix(), np.eye(3))


@pytest.mark.parametrize("holders", [("sawyer_1",), ("tray",), ("sawyer_2",),
                                     ("sawyer_1", "tray"), ("tray", "sawyer_2")])
def test_each_variant_welds_the_cup_to_its_holder(problem, holders):
    v = problem.variant(holders)
    assert v.plant.num_positions() == 16  # the cups are welded: no extra coordinates
    q = np.array(mut.ROUTE["transfer_A_end"])
    for holder, instance in zip(holders, mut.cup_instances(holders)):
        X_WC = v.kinematics.frame_pose(f"{instance}::cup", q)
        X_WH = v.kinematics.frame_pose(mut.HOLDER_FRAMES[holder], q)
        assert X_WH.multiply(mut.X_HOLDER_CUP[holder]).IsNearlyEqualTo(X_WC, 1e-12)


def test_the_two_copies_of_a_hand_over_do_not_collide_with_each_other():
    q = np.array(mut.ROUTE["transfer_A_end"])  # the cup in the hand, just above the stand
    filtered = build_robot_diagram(scene_text=mut.scene_text(("sawyer_1", "tray")))
    names = mut.checker_model_instances(("sawyer_1", "tray"))
    assert make_collision_checker(filtered, model_instance_names=names).CheckConfigCollisionFree(q)
    text = mut.scene_text(("sawyer_1", "tray"))
    unfiltered = build_robot_diagram(scene_text=text[:text.index("- add_collision_filter_group")])
    checker = make_collision_checker(unfiltered, model_instance_names=names)
    assert not checker.CheckConfigCollisionFree(q)  # the copies overlap: only the filter helps


@pytest.mark.parametrize("name, holders", [
    ("start", ("sawyer_1",)), ("transfer_A_point", ("sawyer_1",)),
    ("transfer_A_end", ("sawyer_1", "tray")), ("transfer_B_point", ("tray",)),
    ("transfer_B_end", ("tray", "sawyer_2")), ("goal", ("sawyer_2",))])
def test_the_route_is_valid_with_the_cup_on_its_holders(problem, name, holders):
    assert problem.is_valid(mut.ROUTE[name], holders)


def test_bad_holders_are_refused():
    with pytest.raises(ValueError, match="unknown cup holder"):
        mut.cup_directives("table_1")
    with pytest.raises(ValueError, match="one or two distinct holders"):
        mut.scene_text(("tray", "tray"))
