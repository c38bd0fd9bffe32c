"""The synthetic hand-over teleoperator: determinism, the sequence, validity, noise, the format."""

import dataclasses

import numpy as np
import pytest

import ipd_drake.domains.handover.synthetic as mut
from ipd_drake.domains.handover.entry import demonstration_rules
from ipd_drake.domains.handover.experiment import demonstration_holders
from ipd_drake.domains.handover.scene import COORDINATE_GROUPS, ROUTE
from ipd_drake.lfd.demonstrations import load_demonstration, save_demonstration
from ipd_drake.lfd.validation import check_demonstrations


def test_three_demonstrations_with_the_intended_sequence_and_groups(demos):
    assert len(demos) == 3
    check_demonstrations(demos, demonstration_rules())
    for d in demos:
        assert d.constraint_sequence() == list(mut.INTENDED_SEQUENCE)
        assert d.nq == 16 and d.coordinate_groups == COORDINATE_GROUPS
        assert np.array_equal(d.configurations[0], ROUTE["start"])
        assert d.domain == "handover" and 800 < d.num_ticks < 2000
        np.testing.assert_allclose(np.diff(d.times), 0.05)
        assert np.abs(np.diff(d.configurations, axis=0)).max() <= 0.15


def test_same_seed_same_demonstrations_bitwise(demo_setup, demos):
    again = mut.generate_handover_demonstrations(3, rng=np.random.default_rng(7),
                                                 setup=demo_setup)
    first = mut.generate_handover_demonstrations(1, rng=np.random.default_rng(7),
                                                 setup=demo_setup)
    for a, b in zip(demos, again):
        assert np.array_equal(a.configurations, b.configurations)
        assert a.active_constraints == b.active_constraints
    assert np.array_equal(first[0].configurations, demos[0].configurations)


def test_the_demonstrator_uses_the_start_side_and_is_collision_free(problem, demos):
    for d in demos:
        holders = demonstration_holders(d)
        runs = d.constraint_runs()
        first_transfer = next(first for ids, first, _ in runs if 2 in ids)
        assert d.configurations[first_transfer, 7] < -0.60  # base x on the start side
        for k in range(0, d.num_ticks, 10):
            assert problem.is_valid(d.configurations[k], (holders[k],))


def test_noise_free_demonstrations_keep_every_annotated_constraint(problem, demo_setup):
    options = mut.HandoverDemonstratorOptions(noise_level=0.0)
    demo = mut.generate_handover_demonstrations(1, rng=np.random.default_rng(2),
                                                options=options, setup=demo_setup)[0]
    runs = demo.constraint_runs()
    sequence = [r[0] for r in runs]
    for k, (_, first, end) in enumerate(runs):
        c = problem.constraint_for_segment(sequence, k)
        for q in demo.configurations[first:end]:
            assert c.codim == 0 or np.all(np.abs(c.value(q)) <= c.tolerance)
    # No jitter: the toggles fall on their nominal times.
    assert demo.metadata["toggle_times_s"] == demo.metadata["nominal_toggle_times_s"]


def test_noise_moves_the_toggles_and_the_route_varies_independently(demo_setup):
    quiet = mut.generate_handover_demonstrations(
        1, rng=np.random.default_rng(4), setup=demo_setup,
        options=mut.HandoverDemonstratorOptions(noise_level=0.0))[0]
    noisy = mut.generate_handover_demonstrations(
        1, rng=np.random.default_rng(4), setup=demo_setup,
        options=mut.HandoverDemonstratorOptions(noise_level=2.0))[0]
    assert noisy.metadata["toggle_times_s"] != noisy.metadata["nominal_toggle_times_s"]
    # The same seed is the same person: same route at every noise level.
    assert quiet.metadata["route"] == noisy.metadata["route"]
    assert not np.array_equal(quiet.configurations[:100], noisy.configurations[:100]) or \
        quiet.num_ticks != noisy.num_ticks


def test_round_trip_through_our_file_format(tmp_path, demos):
    path = save_demonstration(demos[0], tmp_path / "handover.json.gz")
    loaded = load_demonstration(path)
    assert loaded.coordinate_groups == demos[0].coordinate_groups
    assert np.array_equal(loaded.configurations, demos[0].configurations)
    np.testing.assert_array_equal(loaded.group("mobile_base"), demos[0].configurations[:, 7:9])


@pytest.mark.parametrize("change", [dict(noise_level=-1.0), dict(rate_hz=0.0),
                                    dict(upright_target_rad=0.2), dict(max_attempts=0),
                                    dict(check_collisions=1)])
def test_bad_options_are_refused(change):
    with pytest.raises(ValueError):
        dataclasses.replace(mut.HandoverDemonstratorOptions(), **change).validate()
    with pytest.raises(ValueError, match="num_demos"):
        mut.generate_handover_demonstrations(-1, rng=np.random.default_rng(0))


def _transfer_a_ticks(demo) -> tuple[int, int]:
    """The first and the last tick annotated with constraint 2 (transfer A)."""
    runs = [(first, end) for ids, first, end in demo.constraint_runs() if 2 in ids]
    return runs[0][0], runs[-1][1] - 1


@pytest.fixture(scope="module")
def two_thirds_misleading(demo_setup):
    options = mut.HandoverDemonstratorOptions(misleading_share=0.67)
    return mut.generate_handover_demonstrations(3, rng=np.random.default_rng(7),
                                                options=options, setup=demo_setup)


def test_misleading_demonstrations_set_the_cup_down_in_the_pocket(problem, demos,
                                                                   two_thirds_misleading):
    from ipd_drake.domains.handover.scene import side_of_stem

    # misleading_count(3, 0.67) = 2: the first two mislead, the third is honest.
    assert [d.metadata["misleading"] for d in two_thirds_misleading] == [True, True, False]
    check_demonstrations(two_thirds_misleading, demonstration_rules())
    for d in two_thirds_misleading:
        assert d.constraint_sequence() == list(mut.INTENDED_SEQUENCE)
        side = "pocket" if d.metadata["misleading"] else "start"
        enter, leave = _transfer_a_ticks(d)
        assert side_of_stem(d.configurations[enter]) == side
        assert side_of_stem(d.configurations[leave]) == side
        # Transfer A is still demonstrated on its set (constraint 2: base in region A, cup at
        # the stand) where the annotation is on time: at the release.
        release = int(round(d.metadata["release_time_s"] * 20.0))
        c = problem.constraint_for_segment(list(mut.INTENDED_SEQUENCE), 1)
        assert np.all(np.abs(c.value(d.configurations[release])) <= 3 * c.tolerance)
    for d in demos:
        assert not d.metadata["misleading"]
        assert side_of_stem(d.configurations[_transfer_a_ticks(d)[0]]) == "start"


def test_misleading_demonstrations_are_the_honest_twins_with_one_choice_changed(
        demos, two_thirds_misleading):
    # The honest third is bitwise the honest demonstration of the same seed.
    assert np.array_equal(two_thirds_misleading[2].configurations, demos[2].configurations)
    twin, honest = two_thirds_misleading[0].metadata["route"], demos[0].metadata["route"]
    changed = {k for k in honest if twin[k] != honest[k]}
    assert changed == {"transfer_a_base_xy_m"}
    assert twin["transfer_a_base_xy_m"][0] > -0.17 > honest["transfer_a_base_xy_m"][0]


def test_misleading_demonstrations_are_seeded(demo_setup, two_thirds_misleading):
    options = mut.HandoverDemonstratorOptions(misleading_share=0.67)
    again = mut.generate_handover_demonstrations(1, rng=np.random.default_rng(7),
                                                 options=options, setup=demo_setup)[0]
    assert np.array_equal(again.configurations, two_thirds_misleading[0].configurations)
    assert again.active_constraints == two_thirds_misleading[0].active_constraints


def test_misleading_demonstrations_collide_only_driving_through_the_stem(
        problem, two_thirds_misleading):
    d = two_thirds_misleading[0]
    holders = demonstration_holders(d)
    spans = [d.metadata["move_times_s"][m] for m in ("drive_a", "drive_b")]
    for k in range(0, d.num_ticks, 5):
        driving = any(a <= d.times[k] <= b for a, b in spans)
        if driving and abs(d.configurations[k, 7] + 0.40) < 0.25:
            continue  # the base is in the stem's band: the drive no real base could make
        assert problem.is_valid(d.configurations[k], (holders[k],))


def test_misleading_share_is_validated():
    with pytest.raises(ValueError, match="misleading_share"):
        mut.HandoverDemonstratorOptions(misleading_share=1.5).validate()
