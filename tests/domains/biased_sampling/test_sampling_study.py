"""Tests for ipd_drake.domains.biased_sampling.sampling_study (Domain I), its synthetic
demonstrator and its CLI command."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from testing_paths import REPO

import ipd_drake.domains.biased_sampling.sampling_study as mut
from ipd_drake.domains.biased_sampling import scene
from ipd_drake.domains.biased_sampling.synthetic import (
    SawyerPoseDemonstratorOptions,
    generate_sawyer_pose_demonstrations,
)

# Short synthetic demonstrations keep the tests fast (~0.1 s each).
SHORT_DEMO = SawyerPoseDemonstratorOptions(num_demos=1, duration_s=6.0, rate_hz=20.0)
REPO = REPO


@pytest.fixture(scope="module")
def kinematics():
    return mut.build_domain1_kinematics()


@pytest.fixture(scope="module")
def orientation_demos(kinematics):
    return generate_sawyer_pose_demonstrations("orientation", rng=np.random.default_rng(0),
                                               options=SHORT_DEMO, kinematics=kinematics)


def test_scene_puts_the_base_at_0_9(kinematics):
    np.testing.assert_allclose(kinematics.X_WB().translation(), [0.0, 0.0, 0.9])
    q = np.zeros(7)
    # X_WE = X_WB X_BE: the world pose is the base-frame pose lifted by 0.9 m.
    np.testing.assert_allclose(kinematics.X_WE(q).translation(),
                               kinematics.X_BE(q).translation() + [0.0, 0.0, 0.9], atol=1e-12)


def test_task_tsrs():
    upright = mut.task_tsr("orientation")
    assert upright.bounded.tolist() == [False, False, False, True, True, False]
    glue = mut.task_tsr("glue_application")  # the data folder's name is accepted
    assert glue.bounded.tolist() == [True, False, True, True, True, True]
    with pytest.raises(ValueError, match="unknown Domain I task"):
        mut.task_tsr("pouring")


def test_upright_tsr_is_level_hand_with_free_rotation_about_the_vertical(kinematics):
    from pydrake.math import RigidTransform, RotationMatrix

    tsr = scene.orientation_tsr()
    R_ref = tsr.X_TE.rotation()
    # right_hand: x up, z (approach) forward and level.
    np.testing.assert_allclose(R_ref.matrix()[:, 0], [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(R_ref.matrix()[:, 2], [1, 0, 0], atol=1e-12)
    for yaw in (0.0, 1.0, -2.5):  # any rotation about world z, anywhere
        X = RigidTransform(RotationMatrix.MakeZRotation(yaw) @ R_ref, [0.3, -0.2, 1.4])
        assert tsr.contains(X)
    tilted = RigidTransform(RotationMatrix.MakeXRotation(0.1) @ R_ref, [0.3, -0.2, 1.4])
    assert not tsr.contains(tilted)
    np.testing.assert_allclose(tsr.displacement(tilted)[3], 0.1 - 0.07, atol=1e-9)


def test_glue_tsr_bounds_the_tool_point_along_world_axes():
    from pydrake.math import RigidTransform, RollPitchYaw

    tsr = scene.glue_tsr()
    R_g = RollPitchYaw(-2.35393, -0.05158, -1.54997).ToRotationMatrix()
    p_EP = np.array(scene.GLUE_TOOL_OFFSET_M)
    for y in (-0.4, 0.0, 0.3):  # anywhere along the line (world y), 2 cm above the base pose
        p_WP = np.array([0.7436, y, 0.7416])
        X_WE = RigidTransform(R_g, p_WP - R_g.multiply(p_EP))
        assert tsr.contains(X_WE, 1e-9)
    low = RigidTransform(R_g, np.array([0.7436, 0.0, 0.70]) - R_g.multiply(p_EP))
    np.testing.assert_allclose(tsr.displacement(low)[2], 0.70 - 0.7216, atol=1e-9)


def test_synthetic_demonstrations(kinematics, orientation_demos):
    (demo,) = orientation_demos
    assert demo.domain == "biased-sampling" and demo.nq == 7
    assert demo.num_ticks == 120
    assert all(s == () for s in demo.active_constraints)
    assert np.all(demo.configurations >= kinematics.lower)
    assert np.all(demo.configurations <= kinematics.upper)
    tsr = scene.orientation_tsr()
    clean = np.asarray(demo.metadata["clean_configurations"])
    clean_err = [np.abs(tsr.displacement(kinematics.X_WE(q))).max() for q in clean]
    assert max(clean_err) < 2e-4  # the clean path is on the manifold
    noisy_err = np.array([np.abs(tsr.displacement(kinematics.X_WE(q))).max()
                          for q in demo.configurations])
    assert 0.0 < np.median(noisy_err) < 0.05  # human-like: near, not exactly, compliant
    assert demo.configurations.std(axis=0).max() > 0.05  # the arm moves
    again = generate_sawyer_pose_demonstrations("orientation", rng=np.random.default_rng(0),
                                                options=SHORT_DEMO, kinematics=kinematics)
    np.testing.assert_array_equal(again[0].configurations, demo.configurations)
    other = generate_sawyer_pose_demonstrations("orientation", rng=np.random.default_rng(1),
                                                options=SHORT_DEMO, kinematics=kinematics)
    assert not np.array_equal(other[0].configurations, demo.configurations)


def test_tiny_study(kinematics, orientation_demos):
    table = mut.run_sampling_study("orientation", orientation_demos, points=20,
                                   bias_fractions=(0.0, 1.0), seed=3, kinematics=kinematics)
    assert list(table.columns[:6]) == ["task", "bias_fraction", "seconds", "compliant_points",
                                       "candidates", "mean_iterations"]
    assert list(table.columns) == list(mut.COLUMNS)
    assert table["bias_fraction"].tolist() == [0.0, 1.0]
    assert (table["compliant_points"] == 20).all()
    assert (table["candidates"] >= table["compliant_points"]).all()
    assert (table["seconds"] > 0).all() and not table["capped"].any()
    # More bias: no more candidates and fewer projection iterations.
    assert table["candidates"].iloc[1] <= table["candidates"].iloc[0]
    assert table["mean_iterations"].iloc[1] < table["mean_iterations"].iloc[0]
    assert table["kde_candidates"].tolist() == [0, table["candidates"].iloc[1]]
    # The counts are a function of the seed (the timings are not).
    again = mut.run_sampling_study("orientation", orientation_demos, points=20,
                                   bias_fractions=(1.0,), seed=3, kinematics=kinematics)
    assert again["candidates"].iloc[0] == table["candidates"].iloc[1]
    assert again["mean_iterations"].iloc[0] == table["mean_iterations"].iloc[1]
    ratios = mut.speedup_ratios(table)
    assert set(ratios) == {1.0} and ratios[1.0] > 0


def test_compliant_points_are_collision_free(kinematics, orientation_demos, monkeypatch):
    """Every counted point is collision-free; candidates checked first are never projected;
    the count stops at the N-th compliant point although the whole batch was projected."""
    checker = mut.make_domain1_collision_checker()
    constraint = mut.TsrConstraint(kinematics, mut.task_tsr("orientation"),
                                   tolerance=(1e-3, 1e-3))
    uniform_sampler = mut.make_biased_sampler(orientation_demos, kinematics, 0.0)
    real_project = mut.project_batch_to_tsr
    rows = {}
    for check in mut.CANDIDATE_CHECKS:
        starts, results = [], []

        def recording_project(Q, *args, starts=starts, results=results, **kwargs):
            out = real_project(Q, *args, **kwargs)
            starts.extend(np.array(q) for q in Q)
            results.extend(out)
            return out

        monkeypatch.setattr(mut, "project_batch_to_tsr", recording_project)
        row = mut.run_bias_level("orientation", uniform_sampler, constraint, kinematics,
                                 points=15, rng=np.random.default_rng(5), checker=checker,
                                 options=mut.SamplingStudyOptions(candidate_check=check))
        rows[check] = row
        assert row["compliant_points"] == 15
        # the projections in order, and where the 15th compliant one is
        compliant = [r.success and kinematics.within_limits(r.q)
                     and checker.CheckConfigCollisionFree(q=r.q) for r in results]
        fifteenth = int(np.flatnonzero(compliant)[14])
        if check == "none":  # every candidate is projected: the count stops at the 15th
            assert fifteenth + 1 == row["candidates"] <= len(starts)
        else:  # uniform candidates in collision were given up before projection
            assert fifteenth + 1 < row["candidates"]
            assert all(checker.CheckConfigCollisionFree(q=q) for q in starts)
    monkeypatch.setattr(mut, "project_batch_to_tsr", real_project)
    off = mut.run_sampling_study("orientation", orientation_demos, points=15,
                                 bias_fractions=(0.0,), seed=5, kinematics=kinematics,
                                 options=mut.SamplingStudyOptions(check_collisions=False))
    assert off["candidate_check"].iloc[0] == "none" and not off["check_collisions"].iloc[0]
    # Without collision checks nearly every uniform candidate converges; with them most of the
    # uniform candidates (or their projections) hit the robot's head, pedestal or itself.
    assert off["success_rate"].iloc[0] > 0.9 > 0.6 > rows["none"]["success_rate"]


def test_batches_of_one_candidate(kinematics, orientation_demos):
    """Candidates are projected a batch at a time: a batch whose candidates all collide
    projects nothing (with batches of one, most of them at 0 % bias)."""
    checker = mut.make_domain1_collision_checker()
    constraint = mut.TsrConstraint(kinematics, mut.task_tsr("orientation"),
                                   tolerance=(1e-3, 1e-3))
    sampler = mut.make_biased_sampler(orientation_demos, kinematics, 0.0)
    row = mut.run_bias_level("orientation", sampler, constraint, kinematics, points=8,
                             rng=np.random.default_rng(2), checker=checker,
                             options=mut.SamplingStudyOptions(batch_size=1))
    assert row["compliant_points"] == 8 and row["candidates"] > 8 and not row["capped"]


def test_glue_study_and_limits(kinematics):
    demos = generate_sawyer_pose_demonstrations("glue", rng=np.random.default_rng(0),
                                                options=SHORT_DEMO, kinematics=kinematics)
    table = mut.run_sampling_study("glue", demos, points=10, bias_fractions=(1.0,), seed=0,
                                   kinematics=kinematics)
    assert table["compliant_points"].iloc[0] == 10
    capped = mut.run_sampling_study(
        "glue", demos, points=10_000, bias_fractions=(0.0,), seed=0, kinematics=kinematics,
        options=mut.SamplingStudyOptions(max_candidates=15))
    assert bool(capped["capped"].iloc[0]) and capped["candidates"].iloc[0] == 15


def test_repeats_and_validation(kinematics, orientation_demos):
    table = mut.run_sampling_study("orientation", orientation_demos, points=5,
                                   bias_fractions=(0.5,), repeats=3, kinematics=kinematics)
    row = table.iloc[0]
    assert row["repeats"] == 3 and row["seconds_min"] <= row["seconds"] <= row["seconds_max"]
    with pytest.raises(ValueError, match="bias fractions"):
        mut.run_sampling_study("orientation", orientation_demos, bias_fractions=(1.5,))
    with pytest.raises(ValueError, match="points"):
        mut.run_sampling_study("orientation", orientation_demos, points=0)
    with pytest.raises(ValueError, match="tolerance"):
        mut.SamplingStudyOptions(tolerance=0.0).validate()
    with pytest.raises(ValueError, match="at least one demonstration"):
        mut.run_sampling_study("orientation", [], points=5, kinematics=kinematics)


def test_presets():
    protocol = mut.SamplingStudyOptions.from_preset("protocol")
    assert (protocol.tolerance, protocol.max_iterations) == (0.1, 500)
    default = mut.SamplingStudyOptions()
    assert (default.tolerance, default.max_iterations) == (1e-3, 100)
    assert mut.SamplingStudyOptions.from_preset("protocol", max_iterations=7).max_iterations == 7
    paper_options = mut.SamplingStudyOptions.from_preset("paper")
    paper = paper_options.projection_options()
    assert (paper.damping, paper.step_fraction, paper.max_travel) == (0.5625, 0.25, 12.0)
    assert paper.reject_outside_box and paper_options.candidate_check == "all"
    assert default.check_collisions and default.candidate_check == "uniform"
    for bad in ({"candidate_check": "some"}, {"step_fraction": 0.0}, {"step_fraction": 1.5}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            mut.SamplingStudyOptions(**bad).validate()
    with pytest.raises(ValueError, match="unknown projection preset"):
        mut.SamplingStudyOptions.from_preset("fast")


def test_speedup_ratios_and_published_results(tmp_path):
    table = pd.DataFrame({"task": ["glue"] * 3, "bias_fraction": [0.0, 0.2, 1.0],
                          "seconds": [10.0, 5.0, 2.0]})
    assert mut.speedup_ratios(table) == {0.2: 2.0, 1.0: 5.0}
    path = tmp_path / "published_results.json"
    path.write_text(json.dumps({"Subject 1": [[1, 30.0], [0.2, 43.0], [0, 72.0]]}))
    published = mut.load_published_results(path)
    assert published["bias_fraction"].tolist() == [1.0, 0.2, 0.0]
    assert published["seconds"].tolist() == [30.0, 43.0, 72.0]


@pytest.mark.shared_data
def test_published_demonstrations_are_near_compliant(shared_data, kinematics):
    """The real recordings are close to (not exactly on) our reading of the TSRs."""
    root = shared_data / "domain1_biased_sampling"
    for task, folder, at_most in (("orientation", "orientation", 0.05),
                                  ("glue", "glue_application", 0.06)):
        demos = mut.load_domain1_demonstrations(task, root / folder)
        tsr = mut.task_tsr(task)
        Q = mut.demonstration_configurations(demos)
        err = np.array([np.abs(tsr.displacement(kinematics.X_WE(q))).max() for q in Q[::5]])
        assert np.median(err) < at_most, task
    published = mut.load_published_results(root / "orientation" / "published_results.json")
    at_zero = published[np.isclose(published["bias_fraction"], 0.0)]["seconds"].mean()
    assert at_zero == pytest.approx(70.4, abs=0.1)  # the paper's number, at 0 % bias


def test_cli_writes_csv_and_png(tmp_path, capsys):
    from ipd_drake.cli import main

    out = tmp_path / "run"
    code = main(["evaluate", "biased-sampling", "--task", "orientation", "--points", "20",
                 "--bias", "0", "1", "--seed", "1", "--out", str(out)])
    assert code == 0
    table = pd.read_csv(out / "sampling.csv")
    assert table["bias_fraction"].tolist() == [0.0, 1.0]
    assert (table["compliant_points"] == 20).all()
    assert (out / "sampling.png").stat().st_size > 10_000
    assert not [p for p in out.iterdir() if p.name.startswith(".tmp")]
    printed = capsys.readouterr().out
    assert "speed-up 0 % -> 100 % bias:" in printed and "synthetic" in printed
    assert main(["evaluate", "biased-sampling", "--task", "orientation", "--bias", "2"]) == 2
