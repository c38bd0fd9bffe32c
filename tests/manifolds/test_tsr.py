"""Tests for ipd_drake.manifolds.tsr (Task Space Regions: pure SE(3) math)."""

import math

import numpy as np
import pytest
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

import ipd_drake.manifolds.tsr as mut

INF = math.inf
FREE = (-INF, INF)
FREE_ANGLE = (-math.pi, math.pi)
ALL_FREE = [FREE, FREE, FREE, FREE_ANGLE, FREE_ANGLE, FREE_ANGLE]


def _bounds(**rows):
    """ALL_FREE with the named rows replaced, e.g. _bounds(x=(0, 1), yaw=(-0.1, 0.1))."""
    b = list(ALL_FREE)
    for name, value in rows.items():
        b[mut.DIMENSION_NAMES.index(name)] = value
    return b


def _pose(xyz=(0, 0, 0), rpy=(0, 0, 0)) -> RigidTransform:
    return RigidTransform(RollPitchYaw(*rpy), np.asarray(xyz, dtype=float))


def _random_pose(rng) -> RigidTransform:
    return RigidTransform(RollPitchYaw(rng.uniform(-np.pi, np.pi, 3) * [1, 0.45, 1]),
                          rng.uniform(-1, 1, 3))


# ------------------------------------------------------------------------------ semantics


def test_identity_frames_bound_the_pose_directly():
    tsr = mut.Tsr(bounds=_bounds(x=(0.0, 1.0), y=(-0.5, 0.5), z=(0.2, 0.2), roll=(-0.1, 0.1)))
    assert tsr.num_bounded == 4
    np.testing.assert_array_equal(tsr.bounded, [True, True, True, True, False, False])
    inside = _pose([0.5, 0.0, 0.2], [0.05, 1.0, 2.0])
    np.testing.assert_allclose(tsr.displacement(inside), np.zeros(6), atol=1e-12)
    assert tsr.contains(inside) and tsr.distance(inside) == pytest.approx(0.0, abs=1e-12)
    outside = _pose([1.5, -0.7, 0.25], [0.3, 0.0, 0.0])
    np.testing.assert_allclose(tsr.displacement(outside), [0.5, -0.2, 0.05, 0.2, 0, 0],
                               atol=1e-12)
    assert not tsr.contains(outside)
    assert tsr.distance(outside) == pytest.approx(math.sqrt(0.25 + 0.04 + 0.0025 + 0.04))
    # contains() takes a per-row tolerance
    assert tsr.contains(outside, tol=[0.5, 0.2, 0.05, 0.2, 0, 0])


def test_default_bounds_are_a_single_pose_and_X_TE_is_the_offset_at_zero_displacement():
    X_WT = _pose([0.3, -0.2, 0.9], [0.2, -0.4, 1.0])
    X_TE = _pose([0.0, 0.05, 0.12], [math.pi / 2, 0.0, 0.3])
    tsr = mut.Tsr(X_WT, X_TE)  # bounds all zero (Berenson's default)
    assert tsr.num_bounded == 6
    X_WE = X_WT @ X_TE
    np.testing.assert_allclose(tsr.displacement(X_WE), np.zeros(6), atol=1e-12)
    assert tsr.displaced_pose(X_WE).IsNearlyIdentity(1e-12)
    # A displacement d is realised by X_WT * X_TE'(d) * X_TE.
    d = [0.01, -0.02, 0.03, 0.1, -0.2, 0.3]
    X = tsr.pose_from_displacement(d)
    np.testing.assert_allclose(mut.xyzrpy_from_pose(tsr.displaced_pose(X)), d, atol=1e-12)
    np.testing.assert_allclose(tsr.displacement(X), d, atol=1e-12)


def test_translation_bounds_are_along_the_tsr_frame_axes_the_authors_frame_mistake():
    """The authors' Domain III TSR put the pose's rotation into X_WT, so its translation bounds
    applied along the rotated T axes ("centring" bounded world z and y, "height" world x).
    Here: T rotated 90 deg about z, bound x in [-0.01, 0.01]: it bounds WORLD y, not world x."""
    rotated = mut.Tsr(_pose(rpy=[0, 0, math.pi / 2]), None, _bounds(x=(-0.01, 0.01)))
    moved_along_world_x = _pose([0.5, 0.0, 0.0])
    moved_along_world_y = _pose([0.0, 0.5, 0.0])
    assert rotated.contains(moved_along_world_x)  # world x is not bounded at all
    np.testing.assert_allclose(rotated.displacement(moved_along_world_y)[0], 0.49, atol=1e-12)
    # The intended world-frame constraint: X_WT a pure translation, the orientation elsewhere.
    world = mut.Tsr(RigidTransform(), _pose(rpy=[0, 0, math.pi / 2]), _bounds(x=(-0.01, 0.01)))
    assert world.contains(moved_along_world_y)
    np.testing.assert_allclose(world.displacement(moved_along_world_x)[0], 0.49, atol=1e-12)


def test_reference_orientation_in_X_TE_makes_yaw_the_rotation_about_world_vertical():
    R_ref = RotationMatrix(RollPitchYaw(2.3152, -1.4984, 0.7423))  # near gimbal lock itself
    tsr = mut.Tsr(None, RigidTransform(R_ref), _bounds(roll=(-0.1, 0.1), pitch=(-0.1, 0.1)))
    for theta in np.linspace(-3.1, 3.1, 7):
        about_world_z = RigidTransform(RotationMatrix.MakeZRotation(theta) @ R_ref, [1, 2, 3])
        assert tsr.contains(about_world_z)
        d = tsr.displacement_rate_matrix(tsr.evaluate_matrix(about_world_z.GetAsMatrix4()))
        assert not d.any()
    tilted = RigidTransform(RotationMatrix.MakeXRotation(0.15) @ R_ref)
    np.testing.assert_allclose(tsr.displacement(tilted), [0, 0, 0, 0.05, 0, 0], atol=1e-12)
    tilted = RigidTransform(RotationMatrix.MakeYRotation(-0.15) @ R_ref)
    np.testing.assert_allclose(tsr.displacement(tilted), [0, 0, 0, 0, -0.05, 0], atol=1e-12)


def test_from_xyzrpy_matches_the_constructor():
    xyzrpy = [0.678, -0.336, 0.15, math.pi / 2, -math.pi / 2 + 0.1, math.pi / 2]
    a = mut.Tsr.from_xyzrpy(xyzrpy, _bounds(x=(-0.02, 0.02)), xyzrpy_TE=[0, 0, 0.1, 0, 0, 0.3],
                            name="a")
    b = mut.Tsr(_pose(xyzrpy[:3], xyzrpy[3:]), _pose([0, 0, 0.1], [0, 0, 0.3]),
                _bounds(x=(-0.02, 0.02)))
    assert a.name == "a" and "x=[-0.02, 0.02]" in repr(a)
    assert a.X_WT.IsExactlyEqualTo(b.X_WT) and a.X_TE.IsExactlyEqualTo(b.X_TE)
    np.testing.assert_array_equal(a.bounds, b.bounds)
    with pytest.raises(ValueError, match="6 finite numbers"):
        mut.pose_from_xyzrpy([0, 0, 0, 0, np.nan, 0])


def test_quaternion_xyzw_conversion():
    R = mut.rotation_from_quaternion_xyzw([0.0, 0.0, math.sin(0.25), math.cos(0.25)])
    np.testing.assert_allclose(R.matrix(), RotationMatrix.MakeZRotation(0.5).matrix(),
                               atol=1e-12)
    R2 = mut.rotation_from_quaternion_xyzw([0.0, 0.0, 2 * math.sin(0.25), 2 * math.cos(0.25)])
    np.testing.assert_allclose(R2.matrix(), R.matrix(), atol=1e-12)
    with pytest.raises(ValueError):
        mut.rotation_from_quaternion_xyzw([0, 0, 0, 0])


# ------------------------------------------------------------------------------ angles


@pytest.mark.parametrize(("angle", "lower", "upper", "expected"), [
    (0.3, -0.1, 0.1, 0.2),
    (-0.3, -0.1, 0.1, -0.2),
    (0.05, -0.1, 0.1, 0.0),
    (3.0, -math.pi, math.pi, 0.0),            # [-pi, pi]: free
    (1.0, -4.0, 4.0, 0.0),                    # wider than 2*pi: free
    (-3.1, 3.0, math.pi, 2 * math.pi - 3.1 - math.pi),  # just past +pi: small, not ~2*pi
    (-3.1, 3.0, 3.3, 0.0),                    # the band crosses +pi: -3.1 = 3.18 is inside
    (3.1, -3.3, -3.0, 0.0),                   # same, from the other side
    (math.pi - 0.05, -0.1, 0.1, math.pi - 0.15),   # farthest point of the circle: +-(pi - w)
    (-math.pi + 0.05, -0.1, 0.1, -(math.pi - 0.15)),
    (0.3 + 2 * math.pi, -0.1, 0.1, 0.2),      # angles compared modulo 2*pi
    (0.0, 0.5, 0.5, -0.5),                    # a zero-width band
])
def test_angle_band_residual(angle, lower, upper, expected):
    assert mut.angle_band_residual(angle, lower, upper) == pytest.approx(expected, abs=1e-12)


def test_yaw_band_across_plus_pi():
    tsr = mut.Tsr(bounds=_bounds(yaw=(math.pi - 0.1, math.pi + 0.1)))
    for yaw in (math.pi - 0.05, math.pi, -math.pi + 0.05):
        assert tsr.contains(_pose(rpy=[0, 0, yaw]))
    np.testing.assert_allclose(tsr.displacement(_pose(rpy=[0, 0, -math.pi + 0.15]))[5], 0.05,
                               atol=1e-12)
    np.testing.assert_allclose(tsr.displacement(_pose(rpy=[0, 0, math.pi - 0.15]))[5], -0.05,
                               atol=1e-12)


def test_the_closer_rpy_representation_is_used():
    """Ry(1.7) is (pi, 1.44, pi) in Drake's RPY (|pitch| <= pi/2) and (0, 1.7, 0) written out:
    a pitch band [1.6, 1.8] with roll and yaw near 0 contains it."""
    tsr = mut.Tsr(bounds=_bounds(roll=(-0.1, 0.1), pitch=(1.6, 1.8), yaw=(-0.1, 0.1)))
    X = RigidTransform(RotationMatrix.MakeYRotation(1.7))
    assert abs(RollPitchYaw(X.rotation()).roll_angle()) == pytest.approx(math.pi)
    np.testing.assert_allclose(tsr.displacement(X), np.zeros(6), atol=1e-12)
    X = RigidTransform(RotationMatrix.MakeYRotation(1.9))
    np.testing.assert_allclose(tsr.displacement(X), [0, 0, 0, 0, 0.1, 0], atol=1e-12)


def test_rpy_helpers_agree_with_drake(rng):
    for _ in range(50):
        rpy = RollPitchYaw(rng.uniform(-np.pi, np.pi, 3) * [1, 0.49, 1])
        R = RotationMatrix(rpy).matrix()
        np.testing.assert_allclose(mut.rpy_from_rotation_matrix(R), rpy.vector(), atol=1e-9)
        w = rng.normal(size=3)
        np.testing.assert_allclose(
            mut.rpy_rate_matrix(*rpy.vector()) @ w,
            rpy.CalcRpyDtFromAngularVelocityInParent(w), atol=1e-9)
    # gimbal lock: still a valid decomposition of the same rotation
    R = RotationMatrix(RollPitchYaw(0.3, math.pi / 2, 0.1))
    r, p, y = mut.rpy_from_rotation_matrix(R.matrix())
    np.testing.assert_allclose(RotationMatrix(RollPitchYaw(r, p, y)).matrix(), R.matrix(),
                               atol=1e-9)


def test_displacement_rate_matrix_matches_finite_differences_of_a_moving_pose(rng):
    """d(displacement)/dt for X_WE(t) = (exp([w] t) R_WE, p_WE + v t) equals rate @ [w; v]."""
    X_WT = _pose([0.2, 0.1, -0.3], [0.4, -0.3, 1.2])
    X_TE = _pose([0.05, -0.1, 0.12], [-0.7, 0.2, 0.5])
    tsr = mut.Tsr(X_WT, X_TE, [(-0.1, 0.1), (-0.05, 0.2), (0, 0.1), (-0.3, 0.3), (-0.2, 0.4),
                               (-1.0, 0.5)])
    h = 1e-6
    checked = 0
    for _ in range(100):
        X = _random_pose(rng)
        V = rng.normal(size=6)
        w, v = V[:3], V[3:]

        def moved(t, X=X, w=w, v=v):
            R = RotationMatrix(AngleAxis(np.linalg.norm(w) * t, w / np.linalg.norm(w)))
            return RigidTransform(R @ X.rotation(), X.translation() + v * t)

        d_plus, d_minus = tsr.displacement(moved(h)), tsr.displacement(moved(-h))
        if np.any(np.abs(d_plus - d_minus) > 0.1):  # crossed the wrap point of an angle band
            continue
        fd = (d_plus - d_minus) / (2 * h)
        rate = tsr.displacement_rate_matrix(tsr.evaluate_matrix(X.GetAsMatrix4()))
        np.testing.assert_allclose(rate @ V, fd, atol=1e-5)
        checked += 1
    assert checked > 90


# ------------------------------------------------------------------------------ sampling


def test_samples_stay_inside(rng):
    tsr = mut.Tsr(_pose([0.6, -0.3, 0.2], [0.1, 0.2, 0.3]), _pose([0, 0, 0.1], [1.0, 0, 0]),
                  [(-0.1, 0.1), (0.0, 0.02), (-0.05, 0.0), (-0.2, 0.2), (-0.3, 0.1),
                   (math.pi - 0.2, math.pi + 0.2)])
    for _ in range(200):
        X = tsr.sample_pose(rng)
        assert tsr.contains(X, tol=1e-9)
    free = mut.Tsr(bounds=_bounds(z=(0.0, INF), roll=(-0.1, 0.1)))
    with pytest.raises(ValueError, match=r"row 0 \(x\).*translation_box"):
        free.sample_pose(rng)
    box = [[-1, 1], [-2, 2], [0, 3]]
    samples = [free.sample_displacement(rng, translation_box=box) for _ in range(200)]
    samples = np.array(samples)
    assert (samples[:, :3] >= [-1, -2, 0.0]).all() and (samples[:, :3] <= [1, 2, 3]).all()
    assert samples[:, 5].min() < -2.5 and samples[:, 5].max() > 2.5  # free yaw: whole circle
    for d in samples:
        assert free.contains(free.pose_from_displacement(d), tol=1e-9)
    # the same generator state gives the same samples
    a = tsr.sample_displacement(np.random.default_rng(7))
    b = tsr.sample_displacement(np.random.default_rng(7))
    np.testing.assert_array_equal(a, b)


# ------------------------------------------------------------------------------ validation


def test_bad_bounds_are_rejected_naming_the_row():
    b = _bounds(z=(0.1, 0.0))
    with pytest.raises(ValueError, match=r"^bounds row 2 \(z\): lower 0\.1 > upper 0\.0$"):
        mut.Tsr(bounds=b)
    with pytest.raises(ValueError, match=r"bounds row 5 \(yaw\): lower 0\.5 > upper -0\.5"):
        mut.Tsr(bounds=_bounds(yaw=(0.5, -0.5)))
    with pytest.raises(ValueError, match=r"row 3 \(roll\): NaN"):
        mut.Tsr(bounds=_bounds(roll=(np.nan, 0.1)))
    with pytest.raises(ValueError, match=r"row 0 \(x\).*infinite"):
        mut.Tsr(bounds=_bounds(x=(INF, INF)))
    with pytest.raises(ValueError, match=r"row 1 \(y\).*infinite"):
        mut.Tsr(bounds=_bounds(y=(-INF, -INF)))
    with pytest.raises(ValueError, match="shape"):
        mut.Tsr(bounds=np.zeros((3, 2)))
    with pytest.raises(ValueError, match="numbers"):
        mut.Tsr(bounds=[["a", "b"]] * 6)
    with pytest.raises(TypeError, match="X_WT"):
        mut.Tsr(np.eye(4))
    tsr = mut.Tsr(bounds=_bounds(x=(0, 1)))
    assert not tsr.bounds.flags.writeable
    with pytest.raises(ValueError):
        tsr.bounds[0, 0] = 5.0


def test_free_rows():
    tsr = mut.Tsr(bounds=[FREE, (0, INF), (-INF, 0), (-math.pi, math.pi), (-4, 4),
                          (-3.0, 3.0)])
    np.testing.assert_array_equal(tsr.bounded, [False, True, True, False, False, True])
    X = _pose([100.0, 1.0, -1.0], [3.0, 1.5, 2.0])
    np.testing.assert_allclose(tsr.displacement(X), np.zeros(6), atol=1e-12)
    np.testing.assert_allclose(tsr.displacement(_pose([5, -1, 2]))[:3], [0, -1, 2])


# ------------------------------------------------------------------------------ sets


def test_tsr_set_stacks_displacements():
    a = mut.Tsr(bounds=_bounds(x=(0, 1)), name="a")
    b = mut.Tsr(RigidTransform([0, 0, 0.15]), None, _bounds(z=(0, INF)), name="b")
    both = mut.TsrSet([a, b], name="ab")
    assert len(both) == 2 and [t.name for t in both] == ["a", "b"]
    X = _pose([2.0, 0.0, 0.1])
    d = both.displacement(X)
    assert d.shape == (12,)
    np.testing.assert_allclose(d[:6], a.displacement(X))
    np.testing.assert_allclose(d[6:], [0, 0, -0.05, 0, 0, 0], atol=1e-12)
    assert both.distance(X) == pytest.approx(math.hypot(1.0, 0.05))
    assert not both.contains(X)
    assert both.contains(_pose([0.5, 0.0, 0.2]))
    assert both.bounded.sum() == 2
    assert mut.TsrSet([]).displacement(X).shape == (0,)
    with pytest.raises(TypeError):
        mut.TsrSet([a, "b"])
