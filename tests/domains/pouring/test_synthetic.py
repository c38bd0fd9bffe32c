"""Tests for ipd_drake.domains.pouring.synthetic: the synthetic Domain III (Sawyer pouring)
demonstrator."""

import dataclasses
import json
import math
import random

import numpy as np
import pytest

import ipd_drake.domains.pouring.synthetic as mut
from ipd_drake.domains.pouring.constraints import PouringConstraints, PouringConstraintsConfig
from ipd_drake.domains.pouring.scene import POURING_START_Q
from ipd_drake.robots import sawyer, scenes

SEQUENCE = [(), (1,), (1, 3), (1, 2, 3), (1, 2), (2,)]
NOISY = mut.PouringDemonstratorOptions(noise_level=1.0)
NOISE_FREE = mut.PouringDemonstratorOptions(noise_level=0.0)


@pytest.fixture(scope="module")
def setup():
    return mut.PouringDemonstrationSetup()


@pytest.fixture(scope="module")
def noisy_demos(setup):
    return mut.generate_pouring_demonstrations(3, rng=np.random.default_rng(1), options=NOISY,
                                               setup=setup)


@pytest.fixture(scope="module")
def noise_free_demos(setup):
    return mut.generate_pouring_demonstrations(3, rng=np.random.default_rng(0),
                                               options=NOISE_FREE, setup=setup)


@pytest.fixture(scope="module")
def kinematics():
    diagram = scenes.build_robot_diagram(scene_text=sawyer.SAWYER_ALONE_DIRECTIVES)
    return sawyer.SawyerKinematics(diagram.plant())


def _assert_identical(a, b):
    assert np.array_equal(a.times, b.times)
    assert np.array_equal(a.configurations, b.configurations)
    assert a.active_constraints == b.active_constraints
    assert a.metadata == b.metadata


def _satisfied_shares(constraints, demos) -> dict[int, float]:
    counts = {i: [0, 0] for i in (1, 2, 3)}
    for demo in demos:
        for q, ids in zip(demo.configurations, demo.active_constraints, strict=True):
            for i in ids:
                counts[i][0] += constraints.satisfied((i,), q)
                counts[i][1] += 1
    assert all(n > 0 for _, n in counts.values())
    return {i: ok / n for i, (ok, n) in counts.items()}


def test_deterministic_by_seed(setup, noisy_demos):
    numpy_state = np.random.get_state()
    python_state = random.getstate()
    # Same seed: bitwise identical; the first k of n do not depend on n; the default path
    # (which builds its own scene) gives the same result.
    again = mut.generate_pouring_demonstrations(2, rng=np.random.default_rng(1), options=NOISY,
                                                setup=setup)
    for a, b in zip(again, noisy_demos[:2], strict=True):
        _assert_identical(a, b)
    (default_path,) = mut.generate_pouring_demonstrations(1, rng=np.random.default_rng(1))
    _assert_identical(default_path, noisy_demos[0])
    # No global random state is used.
    assert python_state == random.getstate()
    after = np.random.get_state()
    assert numpy_state[0] == after[0] and np.array_equal(numpy_state[1], after[1])
    # Different seeds (and different demos of one call) differ.
    (other,) = mut.generate_pouring_demonstrations(1, rng=np.random.default_rng(2),
                                                   options=NOISY, setup=setup)
    assert not np.array_equal(other.configurations, noisy_demos[0].configurations)
    assert not np.array_equal(noisy_demos[0].configurations, noisy_demos[1].configurations)


def test_nominal_route_is_the_same_for_everyone(setup):
    options = mut.PouringDemonstratorOptions(noise_level=0.0, route_variation=0.0)
    a = mut.generate_pouring_demonstrations(1, rng=np.random.default_rng(5), options=options,
                                            setup=setup)[0]
    b = mut.generate_pouring_demonstrations(1, rng=np.random.default_rng(6), options=options,
                                            setup=setup)[0]
    assert np.array_equal(a.configurations, b.configurations)
    assert a.active_constraints == b.active_constraints


def test_sequence_format_and_metadata(noisy_demos, noise_free_demos):
    for demo in noisy_demos + noise_free_demos:
        assert demo.constraint_sequence() == SEQUENCE
        assert demo.domain == "pouring"
        assert demo.participant == "synthetic"
        assert demo.configuration_names == tuple(f"right_j{i}" for i in range(7))
        assert demo.configurations.shape == (demo.num_ticks, 7)
        assert np.isfinite(demo.configurations).all() and np.isfinite(demo.times).all()
        assert demo.times[0] == 0.0
        assert (np.diff(demo.times) > 0).all()
        np.testing.assert_allclose(np.diff(demo.times), 0.05, atol=1e-9)
        np.testing.assert_array_equal(demo.configurations[0], POURING_START_Q)
        meta = demo.metadata
        json.dumps(meta, allow_nan=False)  # serialisable as it is
        assert meta["options"] == dataclasses.asdict(
            NOISY if meta["noise_level"] == 1.0 else NOISE_FREE)
        assert meta["toggle_events"] == list(mut.TOGGLE_EVENTS)
        assert meta["attempts"] >= 1
        assert sorted(meta["toggle_times_s"]) == meta["toggle_times_s"]
    assert [d.metadata["demo_index"] for d in noisy_demos] == [0, 1, 2]


def test_joint_limits_continuity_and_collision_free(kinematics, noisy_demos, noise_free_demos):
    diagram = scenes.build_robot_diagram(scene=mut.SCENE_URL)
    checker = scenes.make_collision_checker(diagram, model_instance_names=("sawyer", "cup"))
    for demo in noisy_demos + noise_free_demos:
        q = demo.configurations
        assert (q >= kinematics.lower).all() and (q <= kinematics.upper).all()
        # A continuous joint path (the recordings move at most 0.085 rad per tick).
        assert np.abs(np.diff(q, axis=0)).max() <= 0.15
        for qi in q[::7]:
            assert checker.CheckConfigCollisionFree(q=qi)


def test_noise_free_demonstrations_keep_their_annotations(kinematics, noise_free_demos):
    planner = PouringConstraints(kinematics, PouringConstraintsConfig.planner_side())
    for demo in noise_free_demos:
        for k, (q, ids) in enumerate(zip(demo.configurations, demo.active_constraints,
                                         strict=True)):
            assert planner.satisfied(ids, q), (k, ids)


def test_noisy_demonstrations_mostly_keep_the_loose_definitions(kinematics, noisy_demos):
    loose = PouringConstraints(kinematics, PouringConstraintsConfig.demonstration_time())
    shares = _satisfied_shares(loose, noisy_demos)
    assert all(share > 0.9 for share in shares.values()), shares
    # ... and they are imperfect: the planner-side bounds are broken somewhere.
    planner = PouringConstraints(kinematics, PouringConstraintsConfig.planner_side())
    assert min(_satisfied_shares(planner, noisy_demos).values()) < 0.9


def test_task_space_path_resembles_the_recordings(kinematics, noisy_demos):
    """Ranges measured on the nine recordings of participants 1-3 (world frame, m, deg)."""
    constraints = PouringConstraints(kinematics)
    for demo in noisy_demos:
        assert 20.0 < demo.duration_s < 55.0
        p = np.array([kinematics.p_WE(q) for q in demo.configurations])
        traverse = np.array([ids == (1, 3) for ids in demo.active_constraints])
        pour = np.array([ids == (2,) for ids in demo.active_constraints])
        assert 0.25 < np.median(p[traverse, 2]) < 0.45
        assert 0.7 < p[traverse, 0].max() < 1.1
        assert -0.1 < np.median(p[pour, 2]) < 0.06
        offset = np.linalg.norm(p[pour, :2] - np.array([0.678, -0.336]), axis=1)
        assert offset.max() < 0.075
        pour_tilt = math.degrees(max(constraints.tilt_rad(q) for q in demo.configurations[pour]))
        assert 85.0 < pour_tilt < 165.0


def test_options_and_arguments_are_checked():
    rng = np.random.default_rng(0)
    assert mut.generate_pouring_demonstrations(0, rng=rng) == []
    with pytest.raises(ValueError, match="num_demos"):
        mut.generate_pouring_demonstrations(-1, rng=rng)
    with pytest.raises(TypeError, match="Generator"):
        mut.generate_pouring_demonstrations(1, rng=0)
    for field, value in [("noise_level", -1.0), ("rate_hz", 0.0), ("tilt_wobble_deg", math.nan),
                         ("max_attempts", 0), ("check_collisions", 1), ("speed_warp", -0.5),
                         ("cruise_height_m", 0.16)]:
        options = dataclasses.replace(mut.PouringDemonstratorOptions(), **{field: value})
        with pytest.raises(ValueError, match=field.split("_")[0]):
            options.validate()


# ----------------------------------------------------------------------------- misleading
def _flange_yaw_deg(kinematics, q) -> float:
    """Heading (deg, about world z) of right_hand's z axis, the direction the cup sits in."""
    z_axis = kinematics.X_WE(q).rotation().matrix()[:, 2]
    return math.degrees(math.atan2(z_axis[1], z_axis[0]))


def _tick_of(demo, event: str) -> int:
    t = demo.metadata["toggle_times_s"][mut.TOGGLE_EVENTS.index(event)]
    return int(np.searchsorted(demo.times, t))


@pytest.fixture(scope="module")
def honest_and_misleading(setup):
    honest = mut.generate_pouring_demonstrations(3, rng=np.random.default_rng(3), options=NOISY,
                                                 setup=setup)
    misleading = mut.generate_pouring_demonstrations(
        3, rng=np.random.default_rng(3), setup=setup,
        options=dataclasses.replace(NOISY, misleading_share=1.0))
    # A redrawn attempt draws new numbers: only twins that took the same attempts compare (with
    # this seed, the first honest demonstration needs 2 attempts and its misleading twin 3).
    pairs = [(h, m) for h, m in zip(honest, misleading, strict=True)
             if h.metadata["attempts"] == m.metadata["attempts"]]
    assert len(pairs) >= 2
    return pairs


def test_share_zero_is_the_default_demonstrator_bit_for_bit(setup, noisy_demos):
    again = mut.generate_pouring_demonstrations(
        3, rng=np.random.default_rng(1), setup=setup,
        options=dataclasses.replace(NOISY, misleading_share=0.0))
    for a, b in zip(noisy_demos, again, strict=True):
        _assert_identical(a, b)
        assert a.metadata["misleading"] is False


def test_misleading_demonstrations_are_the_first_misleading_count(setup):
    from ipd_drake.lfd.synthetic import misleading_count

    options = dataclasses.replace(NOISE_FREE, misleading_share=0.67)
    demos = mut.generate_pouring_demonstrations(3, rng=np.random.default_rng(0),
                                                options=options, setup=setup)
    flags = [d.metadata["misleading"] for d in demos]
    assert flags == [True, True, False]
    assert sum(flags) == misleading_count(3, 0.67)
    again = mut.generate_pouring_demonstrations(3, rng=np.random.default_rng(0),
                                                options=options, setup=setup)
    for a, b in zip(demos, again, strict=True):
        _assert_identical(a, b)
    assert [d.constraint_sequence() for d in demos] == [SEQUENCE] * 3


def test_misleading_demonstration_is_the_same_person_with_the_cup_turned(
        kinematics, honest_and_misleading):
    """Same draws (route, timeline, toggles); at the hover the cup sits a quarter turn
    clockwise of the honest one's (flange toward world -y, the wrist trailing on the start
    side); from the pour start on, the same hand poses."""
    for honest, misleading in honest_and_misleading:
        assert honest.metadata["misleading"] is False and misleading.metadata["misleading"]
        assert np.array_equal(honest.times, misleading.times)
        assert honest.active_constraints == misleading.active_constraints
        for key in ("route", "toggle_times_s", "move_start_times_s", "route_points_m"):
            assert honest.metadata[key] == misleading.metadata[key], key
        for event in ("2 on", "3 off"):  # the hover: (1,3)->(1,2,3) and (1,2,3)->(1,2)
            i = _tick_of(honest, event)
            turn = _flange_yaw_deg(kinematics, misleading.configurations[i]) - \
                _flange_yaw_deg(kinematics, honest.configurations[i])
            # (the tilt wobble, the same in both, moves the heading of a tilted axis a little)
            assert (turn + 180.0) % 360.0 - 180.0 == pytest.approx(-90.0, abs=5.0)
            np.testing.assert_allclose(kinematics.p_WE(misleading.configurations[i]),
                                       kinematics.p_WE(honest.configurations[i]), atol=1e-3)
        for i in (_tick_of(honest, "1 off"), honest.num_ticks - 1):  # pour start, pour end
            X_h = kinematics.X_WE(honest.configurations[i])
            X_m = kinematics.X_WE(misleading.configurations[i])
            np.testing.assert_allclose(X_m.translation(), X_h.translation(), atol=1e-3)
            np.testing.assert_allclose(X_m.rotation().matrix(), X_h.rotation().matrix(),
                                       atol=1e-3)
        before = honest.times < honest.metadata["move_start_times_s"]["traverse"]
        assert before.sum() > 20  # up to the traverse (the lift, "3 on"): untouched
        assert np.array_equal(honest.configurations[before], misleading.configurations[before])


def test_misleading_share_is_checked():
    for value in (-0.1, 1.5, math.nan):
        options = dataclasses.replace(mut.PouringDemonstratorOptions(), misleading_share=value)
        with pytest.raises(ValueError, match="misleading_share"):
            options.validate()


def test_evaluation_config_share_reaches_the_synthetic_participants():
    from ipd_drake.domains.pouring.experiment import PouringEvaluationConfig, synthetic_participants

    config = PouringEvaluationConfig(synthetic_participants=1,
                                     synthetic_demos_per_participant=2,
                                     synthetic_noise_level=0.0, synthetic_misleading_share=0.5)
    (demos,) = synthetic_participants(config).values()
    assert [d.metadata["misleading"] for d in demos] == [True, False]
    assert demos[0].metadata["options"]["misleading_share"] == 0.5


def test_high_noise_levels_generate_or_say_why():
    """Level 2 generates (the faster side of the speed noise is capped); level 4 is beyond
    what the arm can follow and says so in one message naming the level."""
    options = dataclasses.replace(mut.PouringDemonstratorOptions(), noise_level=2.0)
    demo, = mut.generate_pouring_demonstrations(1, rng=np.random.default_rng(3), options=options)
    assert np.all(np.diff(demo.times) > 0)
    options = dataclasses.replace(options, noise_level=4.0, max_attempts=2)
    with pytest.raises(ValueError, match="at noise level 4"):
        mut.generate_pouring_demonstrations(1, rng=np.random.default_rng(3), options=options)
