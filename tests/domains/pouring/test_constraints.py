"""Tests for the constraints of ipd_drake.domains.pouring.constraints (Domain III)."""

import logging
import math

import numpy as np
import pytest
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RotationMatrix
from testing_paths import SHARED_DATA

import ipd_drake.domains.pouring.constraints as mut
from ipd_drake.domains.pouring.scene import POURING_START_Q
from ipd_drake.lfd.importers.sawyer import load_sawyer_published
from ipd_drake.manifolds.constraints import Unconstrained, finite_difference_jacobian
from ipd_drake.manifolds.projection import ProjectionOptions, project
from ipd_drake.robots import sawyer, scenes

POURING_FILES = sorted(SHARED_DATA.glob("domain3_pouring/participant_*/raw_demo_*.json"))
_logger = logging.getLogger(__name__)


@pytest.fixture(scope="module")
def kinematics():
    diagram = scenes.build_robot_diagram(scene_text=sawyer.SAWYER_ALONE_DIRECTIVES)
    return sawyer.SawyerKinematics(diagram.plant())


@pytest.fixture(scope="module")
def upright_q(kinematics):
    """A configuration holding the cup exactly at the reference orientation, centred, z 0.3."""
    c = mut.PouringConstraints(kinematics, mut.PouringConstraintsConfig(
        tilt_bound_rad=1e-4, centring_bound_m=1e-4, min_height_m=0.3))
    target = c.constraint_for_set((1, 2, 3))
    r = project(POURING_START_Q, target, options=ProjectionOptions(max_iterations=200),
                lower=kinematics.lower, upper=kinematics.upper)
    assert r.success, r
    return r.q


def _rotated_pose_residual(residual, X_WE: RigidTransform) -> float:
    return float(residual.value(X_WE.GetAsMatrix4())[0]) if residual.codim == 1 else \
        float(np.abs(residual.value(X_WE.GetAsMatrix4())).max())


def test_reference_orientation_and_cup_axis():
    R = mut.rotation_from_quaternion_xyzw(mut.REFERENCE_QUATERNION_XYZW)
    q = R.ToQuaternion()
    wxyz = np.array([q.w(), q.x(), q.y(), q.z()])
    expected = np.array([0.047804321047140386, 0.724142324757704, -0.011632070356660449,
                         0.687893404040879])
    assert np.allclose(wxyz, expected, atol=1e-9) or np.allclose(wxyz, -expected, atol=1e-9)


def test_presets_and_validation():
    planner = mut.PouringConstraintsConfig.planner_side()
    assert planner == mut.PouringConstraintsConfig()
    assert (planner.upright_model, planner.tilt_bound_rad) == ("cone", 0.12)
    assert (planner.centring_shape, planner.centring_bound_m) == ("box", 0.02)
    assert planner.position_tolerance_m == planner.angle_tolerance_rad == 1e-3
    demo = mut.PouringConstraintsConfig.demonstration_time()
    assert demo.tilt_bound_rad == pytest.approx(math.radians(15))
    assert (demo.centring_shape, demo.centring_bound_m) == ("disc", 0.075)
    loose = demo.with_tolerance(mut.PAPER_EPSILON)
    assert loose.position_tolerance_m == loose.angle_tolerance_rad == 0.15
    assert demo.position_tolerance_m == 1e-3  # a copy
    for bad in (dict(upright_model="quat"), dict(centring_shape="square"),
                dict(tilt_bound_rad=0.0), dict(position_tolerance_m=-1.0),
                dict(receptacle_xy_m=[0.0]), dict(min_height_m=math.nan)):
        with pytest.raises(ValueError):
            mut.PouringConstraintsConfig(**bad).validate()


@pytest.mark.parametrize("upright_model", ["cone", "rpy_box"])
def test_upright_is_free_about_world_vertical_and_bounded_in_tilt(upright_model):
    c = mut.PouringConstraints(_FakeKinematics(), mut.PouringConstraintsConfig(
        upright_model=upright_model, tilt_bound_rad=0.1))
    upright = c.residuals[1]
    R_ref = c.R_ref
    for theta in np.linspace(-math.pi, math.pi, 9):
        X = RigidTransform(RotationMatrix.MakeZRotation(theta) @ R_ref, [0.7, -0.3, 0.2])
        assert _rotated_pose_residual(upright, X) == pytest.approx(0.0, abs=1e-12)
        for axis in ([1, 0, 0], [0, 1, 0], [1, 1, 0]):
            axis = np.array(axis, float) / np.linalg.norm(axis)
            inside = RotationMatrix(AngleAxis(0.09, axis)) @ X.rotation()
            outside = RotationMatrix(AngleAxis(0.15, axis)) @ X.rotation()
            assert _rotated_pose_residual(upright, RigidTransform(inside)) == 0.0
            assert _rotated_pose_residual(upright, RigidTransform(outside)) > 0.0
    if upright_model == "cone":  # the residual is the tilt past the cone, in every direction
        for phi in np.linspace(0, 2 * math.pi, 7):
            axis = np.array([math.cos(phi), math.sin(phi), 0.0])
            X = RigidTransform(RotationMatrix(AngleAxis(0.25, axis)) @ R_ref)
            assert _rotated_pose_residual(upright, X) == pytest.approx(0.15, abs=1e-12)


def test_world_frame_meaning_of_centring_and_height():
    c = mut.PouringConstraints(_FakeKinematics())
    centred, height = c.residuals[2], c.residuals[3]
    R = RotationMatrix.MakeYRotation(1.2)  # orientation does not matter to either
    at = RigidTransform(R, [0.678 + 0.015, -0.336 - 0.015, 5.0])
    assert not centred.value(at.GetAsMatrix4()).any()
    off = RigidTransform(R, [0.678 + 0.05, -0.336, 0.2])
    np.testing.assert_allclose(centred.value(off.GetAsMatrix4()), [0.03, 0.0], atol=1e-12)
    assert not height.value(RigidTransform(R, [3.0, -2.0, 0.151]).GetAsMatrix4()).any()
    np.testing.assert_allclose(height.value(RigidTransform(R, [0.7, 0.0, 0.1]).GetAsMatrix4()),
                               [-0.05], atol=1e-12)
    disc = mut.PouringConstraints(_FakeKinematics(), mut.PouringConstraintsConfig(
        centring_shape="disc", centring_bound_m=0.075)).residuals[2]
    corner = RigidTransform([0.678 + 0.06, -0.336 + 0.06, 0.3])  # in the box, not the disc
    np.testing.assert_allclose(disc.value(corner.GetAsMatrix4()), [math.hypot(0.06, 0.06)
                                                                    - 0.075], atol=1e-12)


@pytest.mark.parametrize("preset", ["planner_side", "demonstration_time", "rpy_box"])
def test_constraint_for_set_and_jacobians(kinematics, rng, preset):
    if preset == "rpy_box":
        config = mut.PouringConstraintsConfig(upright_model="rpy_box")
    else:
        config = getattr(mut.PouringConstraintsConfig, preset)()
    c = mut.PouringConstraints(kinematics, config)
    empty = c.constraint_for_set(())
    assert isinstance(empty, Unconstrained) and empty.ambient_dim == 7
    assert c.constraint_for_set([3, 1, 1]) is c.constraint_for_set((1, 3))
    assert c.label([3, 1]) == "(1,3)"
    with pytest.raises(ValueError, match=r"no constraint id\(s\) \[4\]"):
        c.constraint_for_set((1, 4))
    full = c.constraint_for_set((1, 2, 3))
    upright_rows = 1 if config.upright_model == "cone" else 2
    centring_rows = 2 if config.centring_shape == "box" else 1
    assert full.codim == upright_rows + centring_rows + 1
    for _ in range(15):
        q = rng.uniform(kinematics.lower, kinematics.upper)
        np.testing.assert_allclose(full.jacobian(q), finite_difference_jacobian(full.value, q),
                                   atol=1e-5)


def test_satisfied_and_projection(kinematics, upright_q, rng):
    c = mut.PouringConstraints(kinematics)
    assert c.tilt_rad(upright_q) < 1e-3
    assert np.abs(c.horizontal_offset_m(upright_q)).max() < 1e-3
    assert c.satisfied((1, 2, 3), upright_q) and c.satisfied((), upright_q)
    # right_j0 turns the whole arm about the world vertical: upright and height still hold
    turned = upright_q.copy()
    turned[0] += 0.7
    assert c.tilt_rad(turned) < 1e-3
    assert c.satisfied((1, 3), turned) and not c.satisfied((2,), turned)
    # right_j6 turns the hand about its z axis, horizontal here: that tilts the cup
    tilted = upright_q.copy()
    tilted[6] += 0.5
    assert c.tilt_rad(tilted) == pytest.approx(0.5, abs=0.05)
    assert not c.satisfied((1,), tilted) and c.satisfied((2, 3), tilted)
    # paper epsilon: a loose satisfaction test
    loose = mut.PouringConstraints(kinematics, c.config.with_tolerance(mut.PAPER_EPSILON))
    low = None
    for _ in range(200):
        q = rng.uniform(kinematics.lower, kinematics.upper)
        if 0.05 < c.height_m(q) < 0.149:
            low = q
            break
    assert low is not None
    assert not c.satisfied((3,), low) and loose.satisfied((3,), low)
    # projection onto the full set from near the solution
    full = c.constraint_for_set((1, 2, 3))
    for _ in range(10):
        r = project(upright_q + rng.normal(0, 0.2, 7), full, lower=kinematics.lower,
                    upper=kinematics.upper)
        assert r.success and c.satisfied((1, 2, 3), r.q)


@pytest.mark.shared_data
@pytest.mark.skipif(not SHARED_DATA.is_dir(),
                    reason=f"shared demonstration data not found at {SHARED_DATA}")
def test_demonstrations_mostly_satisfy_their_annotations(kinematics):
    """Share of annotated ticks that satisfy the demonstration-time definitions (15 deg cone,
    0.075 m centring disc, z >= 0.15 m). Measured: upright 0.91, centred 0.94, height 1.00;
    participant 2 tilts the cup (pours) before releasing the upright annotation."""
    assert POURING_FILES, f"no pouring demonstrations under {SHARED_DATA}"
    c = mut.PouringConstraints(kinematics, mut.PouringConstraintsConfig.demonstration_time())
    counts = {i: [0, 0] for i in mut.CONSTRAINT_IDS}
    for path in POURING_FILES:
        demo = load_sawyer_published(path, domain="pouring")
        for ids, start, end in demo.constraint_runs():
            for i in ids:
                ok = sum(c.satisfied((i,), q) for q in demo.configurations[start:end])
                counts[i][0] += ok
                counts[i][1] += end - start
    shares = {mut.CONSTRAINT_NAMES[i]: ok / n for i, (ok, n) in counts.items()}
    _logger.info(f"satisfied shares of annotated ticks: {shares}")
    assert all(n > 0 for _, n in counts.values())
    assert shares["upright"] > 0.5
    assert shares["centred"] > 0.5
    assert shares["height"] > 0.9


class _FakeKinematics:
    """Enough of SawyerKinematics to build the residuals without a plant."""

    num_joints = 7
