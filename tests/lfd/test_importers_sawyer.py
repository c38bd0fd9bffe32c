"""Tests for ipd_drake.lfd.importers.sawyer (published Sawyer demonstrations, FK agreement)."""

import copy
import json

import numpy as np
import pytest
from testing_paths import SHARED_DATA

import ipd_drake.lfd.importers.sawyer as mut
from ipd_drake.lfd.demonstrations import DemonstrationFormatError, save_demonstration
from ipd_drake.robots import sawyer, scenes

POURING_FILES = sorted(SHARED_DATA.glob("domain3_pouring/participant_*/raw_demo_*.json"))
DOMAIN1_FILES = sorted(SHARED_DATA.glob("domain1_biased_sampling/*/subject_*/*.json"))
needs_shared_data = pytest.mark.skipif(
    not SHARED_DATA.is_dir(), reason=f"shared demonstration data not found at {SHARED_DATA}")

Q0 = [0.45, 0.83, -1.35, 0.35, 1.70, -0.80, -1.32]


@pytest.fixture(scope="module")
def kinematics():
    diagram = scenes.build_robot_diagram(scene_text=sawyer.SAWYER_ALONE_DIRECTIVES)
    return sawyer.SawyerKinematics(diagram.plant())


def _tick(t, q=Q0, *, position=(0.7, 0.4, -0.1), orientation=(0.0, 0.0, 0.0, 1.0), ids=()):
    return {"time": t,
            "robot": {"id": 1, "position": list(position), "orientation": list(orientation),
                      "joint_angle": list(q), "joint_velocity": [0.0] * 7,
                      "gripper_position": 0.03},
            "items": [], "triggered_constraints": [], "applied_constraints": list(ids)}


def _ticks():
    return [_tick(10.0), _tick(10.05, ids=[1]), _tick(10.10, ids=[3, 1])]


def _write(tmp_path, ticks, *, folder="participant_7", name="raw_demo_test.json"):
    path = tmp_path / folder / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(ticks if isinstance(ticks, str) else json.dumps(ticks))
    return path


# ------------------------------------------------------------------------------ valid inputs


def test_loads_a_small_file(tmp_path):
    ticks = _ticks()
    ticks[1]["robot"]["orientation"] = [0.1, 0.2, 0.3, 0.9]  # xyzw, not unit
    path = _write(tmp_path, ticks)
    demo = mut.load_sawyer_published(path, domain="pouring")
    assert demo.domain == "pouring"
    assert demo.participant == "7"
    assert demo.source_file == str(path)
    assert demo.configuration_names == tuple(f"right_j{i}" for i in range(7))
    np.testing.assert_allclose(demo.times, [0.0, 0.05, 0.10])
    np.testing.assert_array_equal(demo.configurations, [Q0] * 3)
    assert demo.active_constraints == ((), (1,), (1, 3))
    meta = demo.metadata
    assert meta["source_format"] == "sawyer_published"
    assert meta["time_offset_s"] == 10.0
    assert meta["num_dropped_ticks"] == 0
    np.testing.assert_allclose(meta["recorded_p_WE"], [[0.7, 0.4, -0.1]] * 3)
    quat = np.asarray(meta["recorded_quat_wxyz"])
    assert quat.shape == (3, 4)
    np.testing.assert_allclose(quat[0], [1.0, 0.0, 0.0, 0.0])  # w first
    np.testing.assert_allclose(quat[1], np.array([0.9, 0.1, 0.2, 0.3]) / np.linalg.norm(
        [0.1, 0.2, 0.3, 0.9]))
    assert meta["recorded_position_zeroed"] == [False] * 3
    assert meta["recorded_orientation_zeroed"] == [False] * 3


def test_participant_argument_and_other_folders(tmp_path):
    path = _write(tmp_path, _ticks(), folder="subject_2")
    assert mut.load_sawyer_published(path, domain="biased-sampling").participant == "2"
    assert mut.load_sawyer_published(path, domain="x", participant="p9").participant == "p9"
    path = _write(tmp_path, _ticks(), folder="misc")
    assert mut.load_sawyer_published(path, domain="x").participant == "misc"


def test_repeated_and_decreasing_times_are_dropped(tmp_path):
    ticks = [_tick(1.0), _tick(1.0), _tick(1.05), _tick(1.02), _tick(1.10, ids=[2])]
    demo = mut.load_sawyer_published(_write(tmp_path, ticks), domain="pouring")
    np.testing.assert_allclose(demo.times, [0.0, 0.05, 0.10])
    assert demo.metadata["num_dropped_ticks"] == demo.metadata["dropped_duplicate_rows"] == 2
    assert demo.metadata["dropped_rows"] == [1, 3]
    assert len(demo.metadata["recorded_p_WE"]) == demo.num_ticks == 3
    assert demo.active_constraints == ((), (), (2,))


def test_no_annotations_give_empty_sets(tmp_path):
    demo = mut.load_sawyer_published(_write(tmp_path, [_tick(0.0), _tick(0.01)]),
                                     domain="biased-sampling")
    assert demo.active_constraints == ((), ())
    assert demo.constraint_sequence() == [()]


def test_zeroed_poses_are_flagged_and_recomputed(tmp_path, kinematics):
    ticks = [_tick(0.0, position=(0, 0, 0), orientation=(0, 0, 0, 0)), _tick(0.1)]
    demo = mut.load_sawyer_published(_write(tmp_path, ticks), domain="biased-sampling")
    assert demo.metadata["recorded_position_zeroed"] == [True, False]
    assert demo.metadata["recorded_orientation_zeroed"] == [True, False]
    p, quat = mut.recorded_or_fk_poses(demo, kinematics)
    X_BE = kinematics.X_BE(Q0)
    np.testing.assert_allclose(p[0], X_BE.translation())
    np.testing.assert_allclose(np.abs(quat[0] @ X_BE.rotation().ToQuaternion().wxyz()), 1.0)
    np.testing.assert_allclose(p[1], [0.7, 0.4, -0.1])  # recorded rows kept


def test_metadata_is_json_serialisable(tmp_path):
    demo = mut.load_sawyer_published(_write(tmp_path, _ticks()), domain="pouring")
    save_demonstration(demo, tmp_path / "out.json")  # uses allow_nan=False


# ------------------------------------------------------------------------------ bad inputs


def _mutated(change):
    ticks = _ticks()
    change(ticks)
    return ticks


BAD_FILES = {
    "not a list": ({"time": 1.0}, None, None),
    "one tick": ([_tick(0.0)], None, None),
    "tick not an object": (_mutated(lambda t: t.__setitem__(1, [1, 2])), 1, None),
    "missing time": (_mutated(lambda t: t[2].pop("time")), 2, "time"),
    "time is a string": (_mutated(lambda t: t[1].__setitem__("time", "10.05")), 1, "time"),
    "time is a bool": (_mutated(lambda t: t[1].__setitem__("time", True)), 1, "time"),
    "missing robot": (_mutated(lambda t: t[0].pop("robot")), 0, "robot"),
    "robot not an object": (_mutated(lambda t: t[0].__setitem__("robot", [])), 0, "robot"),
    "missing joint_angle": (_mutated(lambda t: t[1]["robot"].pop("joint_angle")), 1,
                            "robot.joint_angle"),
    "six joints": (_mutated(lambda t: t[2]["robot"].__setitem__("joint_angle", Q0[:6])), 2,
                   "robot.joint_angle"),
    "eight joints (head_pan)": (
        _mutated(lambda t: t[2]["robot"].__setitem__("joint_angle", Q0 + [0.0])), 2,
        "robot.joint_angle"),
    "joint is a string": (
        _mutated(lambda t: t[1]["robot"]["joint_angle"].__setitem__(3, "0.3")), 1,
        "robot.joint_angle"),
    "joint is null": (
        _mutated(lambda t: t[1]["robot"]["joint_angle"].__setitem__(3, None)), 1,
        "robot.joint_angle"),
    "joint_angle not a list": (
        _mutated(lambda t: t[1]["robot"].__setitem__("joint_angle", 0.5)), 1,
        "robot.joint_angle"),
    "missing position": (_mutated(lambda t: t[0]["robot"].pop("position")), 0,
                         "robot.position"),
    "short position": (_mutated(lambda t: t[0]["robot"].__setitem__("position", [0, 0])), 0,
                       "robot.position"),
    "missing orientation": (_mutated(lambda t: t[1]["robot"].pop("orientation")), 1,
                            "robot.orientation"),
    "missing applied_constraints": (_mutated(lambda t: t[2].pop("applied_constraints")), 2,
                                    "applied_constraints"),
    "string constraint id": (
        _mutated(lambda t: t[2].__setitem__("applied_constraints", ["1"])), 2,
        "applied_constraints"),
    "all times equal": ([_tick(1.0), _tick(1.0), _tick(1.0)], None, "time"),
}


@pytest.mark.parametrize("name", list(BAD_FILES))
def test_bad_files_name_file_row_and_field(tmp_path, name):
    ticks, row, field = BAD_FILES[name]
    path = _write(tmp_path, copy.deepcopy(ticks))
    with pytest.raises(DemonstrationFormatError) as info:
        mut.load_sawyer_published(path, domain="pouring")
    error = info.value
    assert error.file == str(path)
    assert str(path) in str(error)
    assert error.row == row
    assert error.field == field


@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity"])
@pytest.mark.parametrize("field", ["time", "joint_angle", "position", "orientation"])
def test_non_finite_values_are_rejected(tmp_path, literal, field):
    text = json.dumps(_ticks())
    ticks = json.loads(text)
    if field == "time":
        ticks[1]["time"] = "@@"
        expected_field = "time"
    else:
        ticks[1]["robot"][field][0] = "@@"
        expected_field = f"robot.{field}"
    path = _write(tmp_path, json.dumps(ticks).replace('"@@"', literal))
    with pytest.raises(DemonstrationFormatError) as info:
        mut.load_sawyer_published(path, domain="pouring")
    assert (info.value.row, info.value.field) == (1, expected_field)


@pytest.mark.parametrize("text", ["", "[{\"time\": 1.0,", "not json", "[1, 2,]"])
def test_invalid_json(tmp_path, text):
    path = _write(tmp_path, text)
    with pytest.raises(DemonstrationFormatError, match="raw_demo_test.json"):
        mut.load_sawyer_published(path, domain="pouring")


def test_missing_file(tmp_path):
    with pytest.raises(DemonstrationFormatError, match="cannot read"):
        mut.load_sawyer_published(tmp_path / "nope.json", domain="pouring")


# ------------------------------------------------------------------------------ FK errors


def test_fk_errors_are_zero_for_poses_from_our_fk(tmp_path, kinematics):
    rng = np.random.default_rng(3)
    qs = rng.uniform(kinematics.lower, kinematics.upper, size=(4, 7))
    ticks = []
    for i, q in enumerate(qs):
        X_BE = kinematics.X_BE(q)
        w, x, y, z = X_BE.rotation().ToQuaternion().wxyz()
        ticks.append(_tick(0.1 * i, q.tolist(), position=X_BE.translation(),
                           orientation=(x, y, z, w)))
    ticks[2]["robot"]["position"] = [0.0, 0.0, 0.0]  # skipped for the position error
    ticks[3]["robot"]["position"] = [0.0, 0.0, 0.0]
    demo = mut.load_sawyer_published(_write(tmp_path, ticks), domain="pouring")
    errors = mut.fk_errors(demo, kinematics)
    assert errors["fk_position_error_mm"]["count"] == 2
    assert errors["fk_orientation_error_deg"]["count"] == 4
    assert errors["fk_position_error_mm"]["max"] < 1e-6
    assert errors["fk_orientation_error_deg"]["max"] < 1e-4
    # A tool-point offset along E's z is recovered and accounted for.
    p_EP = np.array([0.0, 0.0, 0.137])
    for i, q in enumerate(qs):
        ticks[i]["robot"]["position"] = kinematics.X_BE(q).multiply(p_EP).tolist()
    demo = mut.load_sawyer_published(_write(tmp_path, ticks), domain="pouring")
    np.testing.assert_allclose(mut.estimate_recorded_point_offset(demo, kinematics), p_EP,
                               atol=1e-9)
    assert mut.fk_errors(demo, kinematics)["fk_position_error_mm"]["mean"] > 100
    assert mut.fk_errors(demo, kinematics, p_EP=p_EP)["fk_position_error_mm"]["max"] < 1e-6


def test_fk_errors_with_every_pose_zeroed(tmp_path, kinematics):
    ticks = [_tick(t, position=(0, 0, 0), orientation=(0, 0, 0, 0)) for t in (0.0, 0.1)]
    demo = mut.load_sawyer_published(_write(tmp_path, ticks), domain="biased-sampling")
    errors = mut.fk_errors(demo, kinematics)
    assert errors["fk_position_error_mm"] == {"mean": None, "max": None, "count": 0}
    assert errors["fk_orientation_error_deg"] == {"mean": None, "max": None, "count": 0}
    assert mut.estimate_recorded_point_offset(demo, kinematics) is None


# ------------------------------------------------------------------------- shared data


@pytest.mark.shared_data
@needs_shared_data
def test_pouring_demonstrations_agree_with_our_fk(kinematics):
    assert POURING_FILES, f"no pouring demonstrations under {SHARED_DATA}"
    for path in POURING_FILES:
        demo = mut.load_sawyer_published(path, domain="pouring")
        assert demo.participant == path.parent.name.removeprefix("participant_")
        assert demo.num_ticks > 100
        assert demo.metadata["num_dropped_ticks"] == 0
        assert not any(demo.metadata["recorded_position_zeroed"])
        assert set().union(*demo.active_constraints) <= {1, 2, 3}
        assert kinematics.within_limits(demo.configurations[0])
        errors = mut.fk_errors(demo, kinematics)
        position, orientation = errors["fk_position_error_mm"], errors["fk_orientation_error_deg"]
        assert position["count"] == demo.num_ticks, path
        assert position["mean"] <= 5.0, (path, errors)
        assert position["max"] <= 15.0, (path, errors)
        assert orientation["mean"] <= 1.0, (path, errors)


@pytest.mark.shared_data
@needs_shared_data
def test_domain1_demonstrations(kinematics):
    assert DOMAIN1_FILES, f"no Domain I demonstrations under {SHARED_DATA}"
    for path in DOMAIN1_FILES:
        demo = mut.load_sawyer_published(path, domain="biased-sampling")
        assert demo.constraint_sequence() == [()]
        errors = mut.fk_errors(demo, kinematics)
        zeroed = demo.metadata["recorded_position_zeroed"]
        if all(zeroed):  # the orientation demonstration: no recorded pose at all
            assert errors["fk_position_error_mm"]["count"] == 0
            p, _ = mut.recorded_or_fk_poses(demo, kinematics)
            assert np.isfinite(p).all() and not (p == 0).all(axis=1).any()
            continue
        # The glue demonstrations record a tool point ~0.137 m along right_hand's z axis.
        p_EP = mut.estimate_recorded_point_offset(demo, kinematics)
        np.testing.assert_allclose(p_EP, [0.0, 0.0, 0.137], atol=3e-3)
        errors = mut.fk_errors(demo, kinematics, p_EP=[0.0, 0.0, 0.137])
        assert errors["fk_position_error_mm"]["mean"] <= 5.0, (path, errors)
        assert errors["fk_orientation_error_deg"]["mean"] <= 1.0, (path, errors)
