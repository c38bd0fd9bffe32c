"""Tests for ipd_drake.robots.sawyer and ipd_drake.resources (the Sawyer model and its
kinematics)."""

import re
import socket
import textwrap

import numpy as np
import pytest
from pydrake.math import RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

import ipd_drake.robots.sawyer as mut
from ipd_drake import resources
from ipd_drake.domains.pouring.scene import POURING_START_Q
from ipd_drake.robots import scenes

# Joint limits, velocity and effort from shared/reference/sawyer_kinematics.md.
FACT_LIMITS = {
    "right_j0": (-3.0503, 3.0503, 1.74, 80.0),
    "right_j1": (-3.8183, 2.2824, 1.328, 80.0),
    "right_j2": (-3.0514, 3.0514, 1.957, 40.0),
    "right_j3": (-3.0514, 3.0514, 1.957, 40.0),
    "right_j4": (-2.9842, 2.9842, 3.485, 9.0),
    "right_j5": (-2.9842, 2.9842, 3.485, 9.0),
    "right_j6": (-4.7104, 4.7104, 4.545, 9.0),
}


@pytest.fixture(scope="module")
def robot_diagram():
    """The Sawyer alone, base welded at the world origin."""
    return scenes.build_robot_diagram(scene_text=mut.SAWYER_ALONE_DIRECTIVES)


@pytest.fixture(scope="module")
def kinematics(robot_diagram):
    return mut.SawyerKinematics(robot_diagram.plant())


@pytest.fixture(scope="module")
def self_checker():
    """Collision checker for the robot alone (it owns its own diagram)."""
    diagram = scenes.build_robot_diagram(scene_text=mut.SAWYER_ALONE_DIRECTIVES)
    return scenes.make_collision_checker(diagram, model_instance_names=("sawyer",),
                                         edge_step_size=0.05)


# ------------------------------------------------------------------------------------- resources


def test_models_dir_and_find_resource():
    root = resources.models_dir()
    assert (root / "package.xml").is_file()
    urdf = resources.find_resource(mut.SAWYER_URL)
    assert urdf == (root / "robots/sawyer/sawyer.urdf").resolve()
    assert resources.find_resource("robots/sawyer/sawyer.urdf") == urdf
    assert resources.find_resource(urdf) == urdf
    with pytest.raises(FileNotFoundError):
        resources.find_resource("package://ipd_drake_models/no/such/file.urdf")
    with pytest.raises(ValueError):
        resources.find_resource("package://drake_models/iiwa_description/urdf/iiwa14.urdf")
    with pytest.raises(ValueError):
        resources.find_resource("https://example.com/model.urdf")


def test_models_dir_missing_gives_clear_error(monkeypatch, tmp_path):
    monkeypatch.setenv(resources.MODELS_DIR_ENV, str(tmp_path))
    with pytest.raises(FileNotFoundError, match="package.xml of ipd_drake_models"):
        resources.models_dir()


def test_configure_parser_is_idempotent():
    parser = Parser(MultibodyPlant(0.0))
    resources.configure_parser(parser)
    resources.configure_parser(parser)
    assert parser.package_map().Contains(resources.PACKAGE_NAME)


def test_model_files_only_reference_our_package():
    """No model pulls another package (which Drake might fetch over the network)."""
    root = resources.models_dir()
    files = [p for p in root.rglob("*") if p.suffix in (".urdf", ".sdf", ".yaml", ".xml")]
    assert files
    for path in files:
        for url in re.findall(r"package://([^/\s\"']+)/", path.read_text()):
            assert url == resources.PACKAGE_NAME, f"{path} references package {url}"
        assert not re.search(r"<mesh", path.read_text()), f"{path} uses a mesh"


def test_scene_loads_without_network(monkeypatch):
    def no_network(*args, **kwargs):
        raise AssertionError("model loading tried to open a network connection")

    monkeypatch.setattr(socket.socket, "connect", no_network)
    monkeypatch.setattr(socket, "create_connection", no_network)
    diagram = scenes.build_robot_diagram(scene=mut.TABLETOP_SCENE_URL)
    plant = diagram.plant()
    assert plant.num_positions() == 7  # robot base and table are welded: no floating joints
    assert plant.num_velocities() == 7
    assert plant.HasModelInstanceNamed("table")
    assert plant.HasBodyNamed("table_top")


def test_build_robot_diagram_arguments():
    with pytest.raises(ValueError):
        scenes.build_robot_diagram(scene=mut.TABLETOP_SCENE_URL, scene_text="directives: []")
    with pytest.raises(ValueError):
        scenes.build_robot_diagram()
    with pytest.raises(FileNotFoundError):
        scenes.build_robot_diagram(scene="scenes/no_such_scene.dmd.yaml")


# ------------------------------------------------------------------------------------ kinematics


def test_joints_and_limits_match_the_facts(robot_diagram, kinematics):
    plant = robot_diagram.plant()
    assert kinematics.arm_joint_names == tuple(FACT_LIMITS)
    assert kinematics.joint_names == tuple(f"sawyer::{n}" for n in FACT_LIMITS)
    assert kinematics.num_joints == 7
    for i, (name, (lower, upper, velocity, effort)) in enumerate(FACT_LIMITS.items()):
        joint = plant.GetJointByName(name)
        assert joint.type_name() == "revolute"
        assert kinematics.lower[i] == pytest.approx(lower)
        assert kinematics.upper[i] == pytest.approx(upper)
        assert joint.velocity_upper_limits()[0] == pytest.approx(velocity)
        assert joint.velocity_lower_limits()[0] == pytest.approx(-velocity)
        assert plant.GetJointActuatorByName(name).effort_limit() == pytest.approx(effort)
    for body in ("base", "right_arm_base_link", "right_hand",
                 *(f"right_l{i}" for i in range(7))):
        assert plant.HasBodyNamed(body)
    assert not plant.HasJointNamed("head_pan")
    assert mut.SawyerKinematics(plant).within_limits(POURING_START_Q)


def test_neutral_pose_matches_the_facts(robot_diagram, kinematics):
    q0 = np.zeros(7)
    np.testing.assert_allclose(kinematics.p_WE(q0), [1.015, 0.160, 0.317], atol=2e-3)
    plant = robot_diagram.plant()
    context = plant.CreateDefaultContext()
    p_WL6 = plant.CalcRelativeTransform(
        context, plant.world_frame(), plant.GetFrameByName("right_l6")).translation()
    np.testing.assert_allclose(p_WL6, [0.991, 0.160, 0.317], atol=2e-3)
    # Base welded at the origin: base frame = world, so X_BE = X_WE.
    assert kinematics.X_WB().IsExactlyIdentity()
    assert kinematics.X_BE(q0).IsNearlyEqualTo(kinematics.X_WE(q0), 1e-12)


def _rotation_vector(R: RotationMatrix) -> np.ndarray:
    angle_axis = R.ToAngleAxis()
    return angle_axis.angle() * angle_axis.axis()


def test_jacobian_matches_finite_differences(kinematics):
    rng = np.random.default_rng(7)
    h = 1e-6
    for q in [np.zeros(7), POURING_START_Q, *rng.uniform(kinematics.lower, kinematics.upper,
                                                               size=(3, 7))]:
        J = kinematics.jacobian(q)
        assert J.shape == (6, 7)
        X_WE, J2 = kinematics.pose_and_jacobian(q)
        np.testing.assert_array_equal(J, J2)
        assert X_WE.IsExactlyEqualTo(kinematics.X_WE(q))
        for j in range(7):
            dq = np.zeros(7)
            dq[j] = h
            X_plus, X_minus = kinematics.X_WE(q + dq), kinematics.X_WE(q - dq)
            v_fd = (X_plus.translation() - X_minus.translation()) / (2 * h)
            # R_plus R_minus^T = exp([w] 2h), with w expressed in W.
            w_fd = _rotation_vector(
                X_plus.rotation().multiply(X_minus.rotation().inverse())) / (2 * h)
            np.testing.assert_allclose(J[3:, j], v_fd, atol=1e-6)
            np.testing.assert_allclose(J[:3, j], w_fd, atol=1e-6)


def test_same_q_cache_does_not_go_stale(kinematics):
    q = POURING_START_Q.copy()
    X1 = kinematics.X_WE(q)
    q[0] += 0.1  # mutate the caller's array in place: must be seen as a new q
    X2 = kinematics.X_WE(q)
    assert not X1.IsNearlyEqualTo(X2, 1e-6)
    assert kinematics.X_WE(POURING_START_Q).IsExactlyEqualTo(X1)


@pytest.mark.parametrize("bad_q", [
    np.zeros(6), np.zeros(8), np.zeros((7, 1)), np.zeros((1, 7)), 0.0, [],
    [0, 0, 0, np.nan, 0, 0, 0], [0, 0, 0, 0, 0, 0, np.inf], [0, 0, 0, 0, 0, 0, -np.inf],
    ["a"] * 7, None, [None] * 7,
])
def test_bad_inputs_raise_value_error(kinematics, bad_q):
    for method in (kinematics.X_WE, kinematics.p_WE, kinematics.X_BE, kinematics.jacobian,
                   kinematics.pose_and_jacobian, kinematics.within_limits):
        with pytest.raises(ValueError):
            method(bad_q)
    # The kinematics still work after refusing bad input.
    np.testing.assert_allclose(kinematics.p_WE(np.zeros(7)), [1.0155, 0.1603, 0.317], atol=1e-3)


def test_huge_finite_q_is_accepted(kinematics):
    kinematics.p_WE(np.full(7, 1e200))


def test_constructor_checks_names(robot_diagram):
    plant = robot_diagram.plant()
    with pytest.raises(ValueError):
        mut.SawyerKinematics(plant, model_instance="no_such_robot")
    with pytest.raises(ValueError):
        mut.SawyerKinematics(plant, end_effector_frame="no_such_frame")
    with pytest.raises(ValueError):
        mut.SawyerKinematics(plant, joint_names=("right_j0", "head_pan"))
    with pytest.raises(ValueError):
        mut.SawyerKinematics(MultibodyPlant(0.0))  # not finalized


def test_kinematics_with_a_moved_base():
    """X_WE follows the weld; X_BE (the recordings' frame) does not."""
    text = mut.SAWYER_ALONE_DIRECTIVES + "    X_PC:\n      translation: [0, 0, 0.9]\n"
    moved = mut.SawyerKinematics(scenes.build_robot_diagram(scene_text=text).plant())
    q = POURING_START_Q
    np.testing.assert_allclose(moved.X_WB().translation(), [0, 0, 0.9])
    reference = mut.SawyerKinematics(
        scenes.build_robot_diagram(scene_text=mut.SAWYER_ALONE_DIRECTIVES).plant())
    np.testing.assert_allclose(moved.p_WE(q), reference.p_WE(q) + [0, 0, 0.9], atol=1e-12)
    assert moved.X_BE(q).IsNearlyEqualTo(reference.X_WE(q), 1e-12)


# ------------------------------------------------------------------------------------- collision


def test_parent_child_pairs_are_filtered(self_checker):
    plant = self_checker.plant()
    chain = ["right_arm_base_link", *(f"right_l{i}" for i in range(7))]
    for parent, child in zip(chain[:-1], chain[1:]):
        assert self_checker.IsCollisionFilteredBetween(
            plant.GetBodyByName(parent), plant.GetBodyByName(child)), (parent, child)
    # Near-adjacent pairs are left to the checker (they can really collide).
    assert not self_checker.IsCollisionFilteredBetween(
        plant.GetBodyByName("right_l0"), plant.GetBodyByName("right_l2"))


@pytest.mark.parametrize("q", [np.zeros(7), POURING_START_Q], ids=["zero", "pouring_start"])
def test_reference_configurations_are_self_collision_free(self_checker, q):
    assert self_checker.CheckConfigCollisionFree(q)


def test_checker_detects_self_collision(self_checker):
    folded = np.array([0.0, 0.0, 0.0, 2.9, 0.0, 0.0, 0.0])  # elbow folded onto the upper arm
    assert not self_checker.CheckConfigCollisionFree(folded)
    assert not self_checker.CheckEdgeCollisionFree(np.zeros(7), folded)
    assert self_checker.CheckEdgeCollisionFree(np.zeros(7), POURING_START_Q)


def test_tabletop_start_is_collision_free(self_checker):
    checker = scenes.make_collision_checker(
        scenes.build_robot_diagram(scene=mut.TABLETOP_SCENE_URL), model_instance_names=("sawyer",),
        edge_step_size=0.05)
    assert checker.CheckConfigCollisionFree(POURING_START_Q)
    # Reaching down through the table top (surface z = -0.285) collides with the table only.
    down = np.array([0.0, 0.9, 0.0, 0.0, 0.0, 0.0, 0.0])
    p_WE = mut.SawyerKinematics(checker.plant()).p_WE(down)
    assert p_WE[2] < -0.35 and 0.35 < p_WE[0] < 1.15
    assert self_checker.CheckConfigCollisionFree(down)
    assert not checker.CheckConfigCollisionFree(down)


def test_make_collision_checker_validates_arguments():
    with pytest.raises(ValueError):
        scenes.make_collision_checker(
            scenes.build_robot_diagram(scene_text=mut.SAWYER_ALONE_DIRECTIVES),
            model_instance_names=("sawyer",), edge_step_size=0.0)
    with pytest.raises(ValueError):
        scenes.make_collision_checker(
            scenes.build_robot_diagram(scene_text=mut.SAWYER_ALONE_DIRECTIVES),
            model_instance_names=("no_such_robot",))


def test_kinematics_of_one_arm_in_a_larger_plant(kinematics):
    """Column/position selection when the plant holds more than our 7 joints (two arms)."""
    text = textwrap.dedent(f"""\
        directives:
        - add_model:
            name: sawyer_a
            file: {mut.SAWYER_URL}
        - add_weld:
            parent: world
            child: sawyer_a::base
            X_PC:
              translation: [0, 1.0, 0]
        - add_model:
            name: sawyer_b
            file: {mut.SAWYER_URL}
        - add_weld:
            parent: world
            child: sawyer_b::base
        """)
    plant = scenes.build_robot_diagram(scene_text=text).plant()
    assert plant.num_positions() == 14
    arm_b = mut.SawyerKinematics(plant, model_instance="sawyer_b")
    q = POURING_START_Q
    assert arm_b.X_WE(q).IsNearlyEqualTo(kinematics.X_WE(q), 1e-12)
    np.testing.assert_allclose(arm_b.jacobian(q), kinematics.jacobian(q), atol=1e-12)


def test_head_and_pedestal_are_part_of_the_model(self_checker):
    """The arm collides with the robot's head (on right_l0) and its pedestal (on the base)."""
    plant = self_checker.plant()
    kinematics = mut.SawyerKinematics(plant)

    def closest_pair(q):
        clearance = self_checker.CalcRobotClearance(q, 0.3)
        k = int(np.argmin(clearance.distances()))
        names = {plant.get_body(clearance.robot_indices()[k]).name(),
                 plant.get_body(clearance.other_indices()[k]).name()}
        return names, float(clearance.distances()[k])

    # The hand above the head: right_l6 inside the head sphere, higher than right_l0's capsule.
    over_head = np.array([2.3, 0.0, 0.0, -2.1, 1.0, -1.1, 2.0])
    assert kinematics.p_WE(over_head)[2] > 0.55
    assert not self_checker.CheckConfigCollisionFree(over_head)
    assert closest_pair(over_head)[0] == {"right_l0", "right_l6"}
    # The arm hanging straight down along the pedestal column.
    down = np.array([0.0, 1.57, 0.0, 0.0, 0.0, 0.0, 0.0])
    assert not self_checker.CheckConfigCollisionFree(down)
    assert closest_pair(down)[0] == {"base", "right_l4"}
    # The pedestal column ends at the base plane: right_l0 keeps 4 cm above it at q = 0.
    _, distance = closest_pair(np.zeros(7))
    assert distance > 0.02


@pytest.mark.shared_data
def test_recorded_demonstrations_do_not_collide_with_the_robot(shared_data, self_checker):
    """The kinesthetic recordings (real robot) are free of the model's own geometry."""
    from ipd_drake.lfd.importers import load_demonstrations

    folders = [("domain3_pouring", f"participant_{i}", "pouring") for i in (1, 2, 3)]
    folders += [("domain1_biased_sampling", task, "biased-sampling")
                for task in ("orientation", "glue_application")]
    for domain, folder, name in folders:
        for demo in load_demonstrations(shared_data / domain / folder, domain=name,
                                        published_format="cairo_sawyer"):
            Q = np.asarray(demo.configurations)[::5]
            free = [self_checker.CheckConfigCollisionFree(q) for q in Q]
            assert all(free), (demo.source_file, int(np.argmin(free)) * 5)
