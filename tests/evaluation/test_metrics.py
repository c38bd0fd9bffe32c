"""Tests for ipd_drake.evaluation.metrics on hand-made inputs, and against the authors' published
trials."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from testing_paths import SHARED_DATA

import ipd_drake.evaluation.metrics as mut
from ipd_drake.domains.planar import metrics as planar_metrics
from ipd_drake.domains.planar.metrics import path_length_paper_planar as paper_length
from ipd_drake.domains.planar.metrics import planar_world_to_paper as to_paper
from ipd_drake.domains.planar.world import PlanarDomain, SegmentConstraint, screen_to_world
from ipd_drake.evaluation.trials import TrialRow
from ipd_drake.manifolds.constraints import Unconstrained

PLANAR_DATA = SHARED_DATA / "domain2_planar"
GOLD_DEMO = PLANAR_DATA / "participant_1" / "9c190ce8-8bc9-4fc8-9240-d955c724d497_demo.json"
PUBLISHED_TRIALS = [PLANAR_DATA / "published_trials" / f"1_{b}_optkf.json" for b in (0, 1)]


# ----------------------------------------------------------------------------- path length


def test_path_length_xy_of_a_square_ignores_heading():
    square = np.array([[0, 0, 0.0], [3, 0, 1.0], [3, 4, 2.0], [0, 4, 3.0], [0, 0, 0.0]])
    assert mut.path_length_xy(square) == pytest.approx(14.0)
    assert mut.path_length_xy(square[:1]) == 0.0
    assert mut.path_length_xy(np.zeros((0, 3))) == 0.0


def test_path_length_sums_step_norms_over_all_columns():
    q = np.array([[0.0, 0.0], [3.0, 4.0], [3.0, 4.0], [3.0, 5.0]])
    assert mut.path_length(q) == pytest.approx(6.0)


def test_paper_planar_path_length_counts_heading_degrees_and_wrap_jumps():
    # Stored form: (x px, y_screen px, theta deg). 350 -> 10 deg is a 340 "px" jump for them.
    rows = np.array([[0.0, 0.0, 350.0], [3.0, 4.0, 350.0], [3.0, 4.0, 10.0]])
    assert planar_metrics.path_length_paper_planar(rows) == pytest.approx(5.0 + 340.0)
    assert mut.path_length_xy(rows) == pytest.approx(5.0)


def test_planar_world_to_paper_flips_y_and_stores_degrees_in_0_360():
    world = np.array([[100.0, 500.0, 0.0], [405.0, 895.0, -np.pi / 2], [10.0, 1.0, np.pi]])
    paper = planar_metrics.planar_world_to_paper(world)
    np.testing.assert_allclose(paper, [[100, 500, 0], [405, 105, 270], [10, 999, 180]])
    np.testing.assert_allclose(screen_to_world(paper), world)
    # The paper convention applied to a world path (a half turn in place adds 180).
    assert paper_length(to_paper(world[[0, 0]] + [0, 0, np.pi])) \
        == 0.0
    turn = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, np.pi / 2]])
    assert paper_length(to_paper(turn)) == pytest.approx(90.0)


# ----------------------------------------------------------------------------- A2S


def _write_demo(path: Path, rows, times) -> Path:
    ticks = [{"robot": {"time": t, "x": x, "y": y, "theta": th},
              "applied_constraints": {"c1": False, "c2": False, "c3": False}}
             for (x, y, th), t in zip(rows, times, strict=True)]
    path.write_text(json.dumps(ticks))
    return path


def test_read_planar_reference_keeps_repeated_timestamp_rows(tmp_path):
    rows = [(100.0, 500.0, 360.0), (100.0, 500.0, 360.0), (110.0, 490.0, 370.0)]
    f = _write_demo(tmp_path / "demo.json", rows, [1.0, 1.0, 1.01])
    screen = planar_metrics.read_planar_reference(f, frame="screen")
    np.testing.assert_array_equal(screen, rows)
    world = planar_metrics.read_planar_reference(f)
    np.testing.assert_allclose(world[:, :2], [[100, 500], [100, 500], [110, 510]])
    np.testing.assert_allclose(world[:, 2], [0.0, 0.0, math.radians(10.0)], atol=1e-12)


def test_read_planar_reference_rejects_bad_rows(tmp_path):
    f = tmp_path / "bad.json"
    f.write_text(json.dumps([{"robot": {"time": 0, "x": 1, "y": "a", "theta": 0}}]))
    with pytest.raises(ValueError, match=r"row 0: robot\.y"):
        planar_metrics.read_planar_reference(f)
    f.write_text(json.dumps({"robot": {}}))
    with pytest.raises(ValueError, match="list"):
        planar_metrics.read_planar_reference(f)


def test_a2s_is_zero_on_itself_and_counts_l1_offsets():
    ref = np.stack([np.linspace(0, 100, 21), np.zeros(21), np.zeros(21)], axis=1)
    assert mut.a2s(ref, ref) == 0.0
    shifted = ref + [0.0, 3.0, 1.0]  # heading is ignored, 3 px in y on each matched pair
    assert mut.a2s(shifted, ref) == pytest.approx(3.0 * 21)
    assert mut.a2s(shifted, ref, method="dtw") == pytest.approx(3.0 * 21)
    assert mut.a2s(ref + [3.0, 4.0, 0.0], ref, method="dtw", metric="euclidean") \
        <= mut.a2s(ref + [3.0, 4.0, 0.0], ref, method="dtw")


def test_a2s_is_the_same_in_world_and_screen_frames():
    rng = np.random.default_rng(0)
    path_screen = np.column_stack([np.cumsum(rng.uniform(0, 5, 300)),
                                   500 + np.cumsum(rng.normal(0, 3, 300)),
                                   rng.uniform(0, 360, 300)])
    ref_screen = np.column_stack([np.cumsum(rng.uniform(0, 4, 410)),
                                  500 + np.cumsum(rng.normal(0, 3, 410)),
                                  rng.uniform(0, 360, 410)])
    in_screen = mut.a2s(path_screen, ref_screen)
    in_world = mut.a2s(screen_to_world(path_screen), screen_to_world(ref_screen))
    assert in_world == pytest.approx(in_screen, rel=1e-12)


def test_a2s_rejects_unknown_method():
    with pytest.raises(ValueError, match="method"):
        mut.a2s(np.zeros((3, 2)), np.zeros((3, 2)), method="lcss")


# ----------------------------------------------------------------------------- A2F


def _vertical_segment():
    # x = 405 with y in [100, 300], 5 px tolerance.
    return SegmentConstraint(0, 405.0, [100.0, 300.0], 5.0, name="c")


def test_a2f_one_constraint_per_point():
    c = _vertical_segment()
    free = Unconstrained(3)
    path = np.array([[405.0, 200.0, 0.0],   # on
                     [409.0, 150.0, 0.0],   # within tolerance
                     [420.0, 150.0, 0.0],   # off in x
                     [405.0, 320.0, 0.0],   # past the end of the band
                     [900.0, 900.0, 0.0]])  # free segment: always adherent
    assert mut.a2f(path, [c, c, c, c, free]) == pytest.approx(3 / 5)
    assert mut.a2f(path, [c, c, c, c, free], tolerance_scale=4.0) == pytest.approx(5 / 5)
    assert mut.a2f(path, c) == pytest.approx(2 / 5)


def test_a2f_with_segment_index():
    c = _vertical_segment()
    path = np.array([[0.0, 0.0, 0.0], [405.0, 200.0, 0.0], [420.0, 200.0, 0.0]])
    assert mut.a2f(path, [Unconstrained(3), c], segment_index=[0, 1, 1]) == pytest.approx(2 / 3)
    with pytest.raises(ValueError, match="segment_index"):
        mut.a2f(path, [c], segment_index=[0, 1, 1])
    with pytest.raises(ValueError, match="one per"):
        mut.a2f(path, [c, c])
    assert math.isnan(mut.a2f(np.zeros((0, 3)), []))


def test_densify_bounds_steps_and_keeps_original_points():
    path = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 1.0]])
    dense, source = mut.densify(path, 3.0)
    steps = np.linalg.norm(np.diff(dense, axis=0), axis=1)
    assert steps.max() <= 3.0 + 1e-12
    assert len(dense) == 1 + 4 + 1
    np.testing.assert_array_equal(source, [0, 0, 0, 0, 1, 2])
    np.testing.assert_array_equal(dense[[0, 4, 5]], path)
    assert mut.path_length(dense) == pytest.approx(mut.path_length(path))


def test_densify_with_planar_interpolation_and_a2f():
    domain = PlanarDomain()
    c1 = domain.constraints[1]
    a = np.array([405.0, 300.0, np.pi - 0.1])
    b = np.array([405.0, 600.0, -np.pi + 0.1])  # the short arc crosses +-pi
    xy_distance = lambda p, q: float(np.linalg.norm(q[:2] - p[:2]))  # noqa: E731
    dense, source = mut.densify(np.stack([a, b]), 25.0, interpolate_fn=domain.interpolate,
                                distance_fn=xy_distance)
    assert len(dense) == 13  # 300 px in 12 steps of 25 px
    np.testing.assert_allclose(np.diff(dense[:, 1]), 25.0)
    assert np.all(np.abs(dense[:, 2]) >= np.pi - 0.1 - 1e-12)  # never swept through 0
    assert mut.a2f(dense, [c1], segment_index=np.zeros_like(source)) == 1.0
    # The default distance also counts the raw heading difference (~6.08 rad): one more step.
    dense_default, _ = mut.densify(np.stack([a, b]), 25.0, interpolate_fn=domain.interpolate)
    assert len(dense_default) == 14


# ----------------------------------------------------------------------------- records


def _row(**values) -> TrialRow:
    key = dict(domain="planar", participant="1", sampling="biased", ip_method="OO",
               obstacle="no", trial=0, seed=0)
    key.update({k: values.pop(k) for k in list(values) if k in key})
    return TrialRow(**key, **values)


def test_trial_row_defaults_are_pessimistic():
    dut = _row()
    assert dut.success is False
    assert math.isnan(dut.path_length) and math.isnan(dut.a2s) and math.isnan(dut.a2f)
    assert dut.planning_time_s == math.inf
    assert tuple(dut.to_record()) == TrialRow.columns()


def _records():
    base = dict(domain="planar", participant="1", obstacle="no")
    out = []
    # biased OO: 3 successes (lengths 10, 20, 30) + 1 failure with garbage metrics.
    for k, (ok, length) in enumerate([(True, 10.0), (True, 20.0), (True, 30.0), (False, 1e9)]):
        out.append(_row(**base, sampling="biased", ip_method="OO", trial=k, seed=k,
                                    success=ok, path_length=length, a2s=2 * length,
                                    a2f=0.5 if ok else 0.0,
                                    planning_time_s=1.0 if ok else math.inf,
                                    failure_reason="" if ok else "timeout"))
    # uniform KF: 1 success out of 2; the failure never finished (defaults).
    out.append(_row(**base, sampling="uniform", ip_method="KF", trial=0, seed=0,
                                success=True, path_length=5.0, a2s=7.0, a2f=1.0,
                                planning_time_s=2.0, failure_reason=""))
    out.append(_row(**base, sampling="uniform", ip_method="KF", trial=1, seed=1,
                    failure_reason="never finished"))
    # uniform CO: never succeeded.
    out.append(_row(**base, sampling="uniform", ip_method="CO", trial=0, seed=0,
                                path_length=40.0, a2s=80.0, a2f=0.9, planning_time_s=3.0,
                                failure_reason="goal not reached"))
    return out


def test_summarize_uses_successful_trials_for_the_metrics():
    summary = mut.summarize(_records())
    assert len(summary) == 3
    oo = summary[(summary.sampling == "biased") & (summary.ip_method == "OO")].iloc[0]
    assert oo.num_trials == 4 and oo.num_success == 3 and oo.num_evaluated == 3
    assert oo.success_rate == pytest.approx(0.75)
    assert oo.path_length_mean == pytest.approx(20.0)
    assert oo.path_length_std == pytest.approx(10.0)  # sample std of 10, 20, 30
    assert oo.path_length_median == pytest.approx(20.0)
    assert oo.a2s_mean == pytest.approx(40.0)
    assert oo.a2f_mean == pytest.approx(0.5)
    assert oo.planning_time_s_mean == pytest.approx(1.0)
    kf = summary[summary.ip_method == "KF"].iloc[0]
    assert kf.success_rate == 0.5 and kf.path_length_mean == 5.0 and math.isnan(kf.a2s_std)
    co = summary[summary.ip_method == "CO"].iloc[0]
    assert co.success_rate == 0.0 and math.isnan(co.path_length_mean)
    population = mut.summarize(_records(), ddof=0)
    assert population[population.ip_method == "OO"].iloc[0].path_length_std == \
        pytest.approx(np.std([10.0, 20.0, 30.0]))


def test_summarize_over_finished_trials_and_from_a_dataframe():
    df = pd.DataFrame([r.to_record() for r in _records()])
    summary = mut.summarize(df, metrics_over="finished")
    co = summary[summary.ip_method == "CO"].iloc[0]
    assert co.num_evaluated == 1 and co.path_length_mean == 40.0
    kf = summary[summary.ip_method == "KF"].iloc[0]
    assert kf.num_evaluated == 1  # the unfinished one (NaN length) is left out
    with pytest.raises(ValueError, match="metrics_over"):
        mut.summarize(df, metrics_over="all")


def test_format_paper_table_matches_table_ii_layout():
    table, markdown = mut.format_paper_table(mut.summarize(_records()))
    assert list(table.columns) == ["sampling", "IP method", "success %", "path length",
                                   "A2S (DTW)", "A2F %", "time s"]
    assert table[["sampling", "IP method"]].values.tolist() == [
        ["biased", "OO"], ["uniform", "KF"], ["uniform", "CO"]]
    first = table.iloc[0]
    assert first["success %"] == "75"
    assert first["path length"] == "20 ± 10"
    assert first["A2S (DTW)"] == "40 ± 20"
    assert first["A2F %"] == "50.0"
    assert first["time s"] == "1.00 ± 0.00"
    assert table.iloc[1]["path length"] == "5"  # a single trial has no std
    assert table.iloc[2]["path length"] == "-"
    lines = markdown.strip().splitlines()
    assert lines[0] == ("| sampling | IP method | success % | path length | A2S (DTW) | A2F % "
                        "| time s |")
    assert lines[1].startswith("|---|")
    assert lines[2] == "| biased | OO | 75 | 20 ± 10 | 40 ± 20 | 50.0 | 1.00 ± 0.00 |"
    assert len(lines) == 2 + 3


def test_format_paper_table_adds_obstacle_column_and_accepts_records():
    records = _records()
    records.append(_row(domain="planar", sampling="biased", ip_method="OO",
                                    obstacle="yes", success=True, path_length=1.0, a2s=1.0,
                                    a2f=1.0, planning_time_s=1.0, failure_reason=""))
    table, markdown = mut.format_paper_table(records, path_length_decimals=2)
    assert list(table.columns)[0] == "obstacle"
    assert table.iloc[0]["obstacle"] == "yes" and table.iloc[0]["path length"] == "1.00"
    assert markdown.count("\n") == 2 + 4


# ----------------------------------------------------------------------------- published data


@pytest.mark.shared_data
@pytest.mark.skipif(not GOLD_DEMO.exists() or not all(p.exists() for p in PUBLISHED_TRIALS),
                    reason=f"the authors' planar data is not at {PLANAR_DATA}")
def test_reproduces_published_a2s_and_path_length():
    """All 100 published OO trials of participant 1: A2S and path length as the authors stored."""
    gold = planar_metrics.read_planar_reference(GOLD_DEMO, frame="screen")
    assert len(gold) == 2983  # every row, including the ones that repeat a timestamp
    trials = [t for f in PUBLISHED_TRIALS for t in json.loads(f.read_text())["trials"]]
    assert len(trials) == 100
    worst_a2s = worst_length = 0.0
    for t in trials:
        rows = np.asarray(t["trajectory"], dtype=float)
        worst_a2s = max(worst_a2s, abs(mut.a2s(rows, gold) / t["a2s_distance"] - 1))
        worst_length = max(worst_length,
                           abs(planar_metrics.path_length_paper_planar(rows) / t["path_length"] -
                           1))
    assert worst_a2s < 1e-9
    assert worst_length < 1e-9
    # In our world frame the same numbers come out (flipping y keeps the L1 distances).
    gold_world = planar_metrics.read_planar_reference(GOLD_DEMO)
    rows = np.asarray(trials[0]["trajectory"], dtype=float)
    assert mut.a2s(screen_to_world(rows), gold_world) == pytest.approx(trials[0]["a2s_distance"],
                                                                       rel=1e-9)


def test_obstacle_labels_in_the_paper_table():
    from ipd_drake.evaluation.metrics import format_paper_table, obstacle_label

    assert [obstacle_label(v) for v in ("yes", "no", True, False)] == ["yes", "no", "yes", "no"]
    rows = [dict(domain="pouring", participant="1", sampling="biased", ip_method="OO",
                 obstacle=o, trial=0, seed=0, success=True, path_length=1.0, a2s=1.0, a2f=1.0,
                 planning_time_s=0.1, failure_reason="") for o in ("yes", "no")]
    table, _ = format_paper_table(rows)
    assert sorted(table["obstacle"]) == ["no", "yes"]
