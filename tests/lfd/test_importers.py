"""Tests of ipd_drake.lfd.importers: the published planar format, dispatch and folder loading."""

import copy
import dataclasses
import gzip
import json
import math
from pathlib import Path

import numpy as np
import pytest
from testing_paths import SHARED_DATA

import ipd_drake.lfd.importers as mut
import ipd_drake.lfd.importers.planar as planar
from ipd_drake.lfd.demonstrations import Demonstration, DemonstrationFormatError, save_demonstration

PLANAR = "cairo_2d_sim"  # the published planar format
PLANAR_DATA = SHARED_DATA / "domain2_planar"
needs_shared_data = pytest.mark.skipif(
    not PLANAR_DATA.is_dir(), reason=f"shared demonstration data not found at {PLANAR_DATA}")

T0 = 1653933375.25  # a unix time, exactly representable


def _tick(t, x, y, theta, c=(False, False, False)):
    return {"robot": {"time": t, "x": x, "y": y, "theta": theta},
            "applied_constraints": {"c1": c[0], "c2": c[1], "c3": c[2]}}


def _records():
    """Six published rows; row 1 repeats row 0's timestamp, row 4 repeats row 3's."""
    return [
        _tick(T0, 100.0, 500.0, 360.0),
        _tick(T0, 101.0, 500.0, 360.0),  # duplicate timestamp, dropped
        _tick(T0 + 0.5, 405.0, 500.0, 450.0, (True, False, False)),
        _tick(T0 + 1.0, 405.0, 105.0, 540.0, (True, True, False)),
        _tick(T0 + 1.0, 405.0, 105.0, 540.0, (True, True, False)),  # duplicate, dropped
        _tick(T0 + 2.0, 800.0, 105.0, 315.0, (False, True, False)),
    ]


def _write(path: Path, data) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps(data)  # writes NaN/Infinity tokens, which json.load reads back
    if path.name.endswith(".gz"):
        with gzip.open(path, "wt", encoding="utf-8") as f:
            f.write(text)
    else:
        path.write_text(text)
    return path


def _assert_names(err: DemonstrationFormatError, file, row, field) -> None:
    message = str(err)
    assert str(file) in message
    assert err.row == row and err.field == field
    if row is not None:
        assert f"row {row}" in message
    if field is not None:
        assert f"field '{field}'" in message


# --------------------------------------------------------------------------- planar format
@pytest.mark.parametrize("name", ["a_demo.json", "a_demo.json.gz"])
def test_load_planar_published(tmp_path, name):
    path = _write(tmp_path / "participant_4" / name, _records())
    dut = planar.load_planar_published(path)
    assert dut.domain == "planar"
    assert dut.participant == "4"
    assert dut.source_file == str(path)
    assert dut.configuration_names == ("x", "y", "theta")
    np.testing.assert_allclose(dut.times, [0.0, 0.5, 1.0, 2.0])
    # World frame: y up (1000 - y_screen), theta in rad wrapped to (-pi, pi].
    np.testing.assert_allclose(dut.configurations, [
        [100.0, 500.0, 0.0],
        [405.0, 500.0, math.pi / 2],
        [405.0, 895.0, math.pi],
        [800.0, 895.0, -math.pi / 4],
    ], atol=1e-12)
    assert dut.active_constraints == ((), (1,), (1, 2), (2,))
    assert dut.metadata["dropped_duplicate_rows"] == 2
    assert dut.metadata["dropped_duplicate_rows_differing"] == 1  # row 1 moved x
    assert dut.metadata["source_rows"] == 6
    assert dut.metadata["start_time_unix_s"] == T0


def test_duplicates_keep_the_first_row_of_each_run(tmp_path):
    records = _records()
    records[1]["applied_constraints"]["c3"] = True  # a toggle within a repeated timestamp
    dut = planar.load_planar_published(_write(tmp_path / "d.json", records), participant="p")
    assert dut.participant == "p"
    assert dut.configurations[0, 0] == 100.0
    assert dut.active_constraints[0] == ()


def test_participant_default_without_prefix(tmp_path):
    path = _write(tmp_path / "alice" / "d.json", _records())
    assert planar.load_planar_published(path).participant == "alice"


def _set(record_path, value):
    def mutate(records):
        obj = records[3]
        *parents, last = record_path
        for key in parents:
            obj = obj[key]
        obj[last] = value
    return mutate


def _delete(record_path):
    def mutate(records):
        obj = records[3]
        *parents, last = record_path
        for key in parents:
            obj = obj[key]
        del obj[last]
    return mutate


def _replace_row(value):
    def mutate(records):
        records[3] = value
    return mutate


# Row 3 is the third row kept after dropping duplicates: the error must name the ORIGINAL index 3.
@pytest.mark.parametrize("mutate, field", [
    (_set(("robot", "x"), "405"), "robot.x"),
    (_set(("robot", "x"), True), "robot.x"),
    (_set(("robot", "y"), None), "robot.y"),
    (_set(("robot", "theta"), float("nan")), "robot.theta"),
    (_set(("robot", "x"), float("inf")), "robot.x"),
    (_set(("robot", "time"), "later"), "robot.time"),
    (_set(("robot", "time"), T0 + 0.25), "robot.time"),  # goes backwards
    (_delete(("robot", "y")), "robot.y"),
    (_delete(("robot", "time")), "robot.time"),
    (_delete(("robot",)), "robot"),
    (_set(("robot",), [1, 2, 3]), "robot"),
    (_set(("applied_constraints", "c2"), "yes"), "applied_constraints.c2"),
    (_set(("applied_constraints", "c2"), 1), "applied_constraints.c2"),
    (_delete(("applied_constraints", "c3")), "applied_constraints.c3"),
    (_set(("applied_constraints", "c4"), True), "applied_constraints.c4"),
    (_delete(("applied_constraints",)), "applied_constraints"),
    (_set(("applied_constraints",), [1]), "applied_constraints"),
    (_replace_row("tick"), None),
])
def test_bad_rows_name_file_original_row_and_field(tmp_path, mutate, field):
    records = _records()
    mutate(records)
    path = _write(tmp_path / "bad_demo.json", records)
    with pytest.raises(DemonstrationFormatError) as info:
        planar.load_planar_published(path)
    _assert_names(info.value, path, 3, field)


def test_time_going_backwards_is_an_error_not_dropped(tmp_path):
    records = _records()
    records.append(_tick(T0 + 1.5, 900.0, 105.0, 315.0, (False, True, False)))
    path = _write(tmp_path / "d.json", records)
    with pytest.raises(DemonstrationFormatError, match="backwards") as info:
        planar.load_planar_published(path)
    _assert_names(info.value, path, 6, "robot.time")


@pytest.mark.parametrize("records, match", [
    ([], "at least 2"),
    ([_tick(T0, 1.0, 2.0, 3.0)], "at least 2"),
    ([_tick(T0, 1.0, 2.0, 3.0)] * 4, r"4 rows, 3 repeating"),
])
def test_too_few_rows(tmp_path, records, match):
    path = _write(tmp_path / "short.json", records)
    with pytest.raises(DemonstrationFormatError, match=match) as info:
        planar.load_planar_published(path)
    _assert_names(info.value, path, None, "robot.time")


def test_not_a_list_and_bad_json(tmp_path):
    path = _write(tmp_path / "obj.json", {"robot": []})
    with pytest.raises(DemonstrationFormatError, match="expected a JSON array") as info:
        mut.load_demonstrations(path, domain="planar", published_format=PLANAR)
    assert str(path) in str(info.value)
    path = tmp_path / "broken.json"
    path.write_text('[{"robot": {"time": 1.0,')
    with pytest.raises(DemonstrationFormatError, match="invalid JSON at line 1") as info:
        mut.load_demonstrations(path, domain="planar", published_format=PLANAR)
    assert str(path) in str(info.value)


# --------------------------------------------------------------------------- dispatch
def _own_format_file(tmp_path, name="converted.json", **changes):
    demo = planar.load_planar_published(_write(tmp_path / "src" / "orig_demo.json", _records()))
    if changes:
        demo = dataclasses.replace(demo, **changes)
    return save_demonstration(demo, tmp_path / name), demo


def test_own_format_is_detected_by_schema(tmp_path):
    path, demo = _own_format_file(tmp_path, "converted.json.gz", participant="")
    (loaded,) = mut.load_demonstrations(path, domain="planar", published_format=PLANAR)
    np.testing.assert_array_equal(loaded.configurations, demo.configurations)
    assert loaded.metadata["dropped_duplicate_rows"] == 2
    assert loaded.source_file == demo.source_file  # provenance kept
    assert loaded.participant == tmp_path.name  # empty stored participant -> folder name
    (again,) = mut.load_demonstrations(path, domain="planar", published_format=PLANAR,
                                       participant="9")
    assert again.participant == "9"


def test_own_format_stored_participant_wins_over_folder(tmp_path):
    path, _ = _own_format_file(tmp_path, participant="stored")
    loaded = mut.load_demonstration_file(path, domain="planar", published_format=PLANAR)
    assert loaded.participant == "stored"


def test_own_format_domain_mismatch(tmp_path):
    path, _ = _own_format_file(tmp_path)
    with pytest.raises(DemonstrationFormatError, match="'planar' demonstration") as info:
        mut.load_demonstrations(path, domain="pouring")
    _assert_names(info.value, path, None, "domain")


def test_unknown_published_format(tmp_path):
    with pytest.raises(ValueError, match="unknown published format"):
        mut.load_demonstration_file(tmp_path / "x.json", domain="planar",
                                    published_format="juggling")


def test_formats_dispatch_by_name(tmp_path, monkeypatch):
    calls = []
    marker = Demonstration(times=np.array([0.0, 0.05]), configurations=np.zeros((2, 7)),
                           active_constraints=((), (1,)), domain="pouring")

    def reader(data, path, domain, participant):
        calls.append((data, Path(path), domain, participant))
        return marker

    monkeypatch.setitem(mut.PUBLISHED_FORMATS, "fake", reader)
    path = _write(tmp_path / "participant_2" / "raw_demo_x.json", [{"time": 0.0}])
    assert mut.load_demonstration_file(path, domain="pouring", published_format="fake") is marker
    (demo,) = mut.load_demonstrations(path, domain="biased-sampling", published_format="fake",
                                      participant="5")
    assert demo is marker
    assert calls == [([{"time": 0.0}], path, "pouring", "2"),
                     ([{"time": 0.0}], path, "biased-sampling", "5")]


def test_no_published_format_reads_only_ours(tmp_path):
    path = _write(tmp_path / "raw_demo_x.json", [{"time": 0.0}])
    with pytest.raises(DemonstrationFormatError, match="no published format") as info:
        mut.load_demonstrations(path, domain="handover")
    assert str(path) in str(info.value)
    # Our own format needs no published reader, whatever the domain.
    own, _ = _own_format_file(tmp_path, domain="pouring")
    assert mut.load_demonstrations(own, domain="pouring")[0].domain == "pouring"


# --------------------------------------------------------------------------- folders
def test_folder_of_files_sorted(tmp_path):
    folder = tmp_path / "participant_3"
    _write(folder / "b_demo.json", _records())
    _write(folder / "a_demo.json.gz", _records())
    _write(folder / ".tmp-c_demo.json", "half written")  # hidden: ignored
    (folder / "notes.txt").write_text("ignored")
    demos = mut.load_demonstrations(folder, domain="planar", published_format=PLANAR)
    assert [Path(d.source_file).name for d in demos] == ["a_demo.json.gz", "b_demo.json"]
    assert {d.participant for d in demos} == {"3"}


def test_folder_of_participant_folders(tmp_path):
    for participant in ("10", "2", "1"):
        _write(tmp_path / f"participant_{participant}" / "x_demo.json", _records())
    _write(tmp_path / "published_trials" / "1_0_optkf.json", {"trials": []})  # not demos
    _write(tmp_path / "config.json", {"not": "a demo"})
    groups = mut.discover_participants(tmp_path)
    assert list(groups) == ["1", "2", "10"]
    assert groups["10"] == [tmp_path / "participant_10" / "x_demo.json"]
    demos = mut.load_demonstrations(tmp_path, domain="planar", published_format=PLANAR)
    assert [d.participant for d in demos] == ["1", "2", "10"]


def test_folder_of_unmarked_subfolders(tmp_path):
    _write(tmp_path / "bob" / "x.json", _records())
    _write(tmp_path / "alice" / "y.json.gz", _records())
    (tmp_path / "empty").mkdir()
    assert list(mut.discover_participants(tmp_path)) == ["alice", "bob"]
    demos = mut.load_demonstrations(tmp_path, domain="planar", published_format=PLANAR)
    assert [d.participant for d in demos] == ["alice", "bob"]


def test_discover_file_and_missing(tmp_path):
    path = _write(tmp_path / "participant_8" / "x.json", _records())
    assert mut.discover_participants(path) == {"8": [path]}
    with pytest.raises(FileNotFoundError, match="no such file"):
        mut.discover_participants(tmp_path / "nope")
    (tmp_path / "empty").mkdir()
    with pytest.raises(FileNotFoundError, match="no demonstration files"):
        mut.load_demonstrations(tmp_path / "empty", domain="planar", published_format=PLANAR)


def test_folder_load_is_all_or_nothing(tmp_path):
    good = _write(tmp_path / "participant_1" / "a_demo.json", _records())
    bad_records = copy.deepcopy(_records())
    bad_records[4]["applied_constraints"]["c2"] = "true"
    bad = _write(tmp_path / "participant_2" / "b_demo.json", bad_records)
    with pytest.raises(DemonstrationFormatError) as info:
        mut.load_demonstrations(tmp_path, domain="planar", published_format=PLANAR)
    _assert_names(info.value, bad, 4, "applied_constraints.c2")
    assert str(good) not in str(info.value)


# --------------------------------------------------------------------------- real data
@pytest.mark.shared_data
@needs_shared_data
def test_published_planar_demonstrations():
    demos = mut.load_demonstrations(PLANAR_DATA / "participant_1", domain="planar",
                                    published_format=PLANAR)
    assert len(demos) >= 1
    for demo in demos:
        assert demo.participant == "1"
        assert demo.constraint_sequence() == [(), (1,), (1, 2), (2,), (2, 3), (3,)]
        assert demo.metadata["dropped_duplicate_rows"] > 0
        assert demo.metadata["source_rows"] == demo.num_ticks + demo.metadata[
            "dropped_duplicate_rows"]
        assert np.all(np.diff(demo.times) > 0) and demo.times[0] == 0.0
        # Start (100, 500 screen) -> (100, 500 world); theta wrapped.
        np.testing.assert_allclose(demo.configurations[0, :2], [100.0, 500.0])
        assert np.all(np.abs(demo.configurations[:, 2]) <= math.pi)
    groups = mut.discover_participants(PLANAR_DATA)  # skips published_trials/
    assert {"1", "2", "3"} <= set(groups)
    assert all(p.name.endswith("_demo.json") for files in groups.values() for p in files)
