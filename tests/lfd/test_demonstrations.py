"""Tests of ipd_drake.lfd.demonstrations: the data model and our own file format."""

import gzip
import json

import numpy as np
import pytest

import ipd_drake.lfd.demonstrations as mut


def _make_demo(**overrides) -> mut.Demonstration:
    kwargs = dict(
        times=np.array([0.0, 0.1, 0.25, 0.4]),
        configurations=np.array([[100.0, 500.0, 0.0], [405.0, 500.0, 0.1],
                                 [405.0, 800.0, -3.0], [600.0, 895.0, 3.14]]),
        active_constraints=((), (1,), (1, 2), (2,)),
        domain="planar",
        participant="7",
        source_file="",
        configuration_names=("x", "y", "theta"),
        metadata={"dropped_duplicate_rows": 3, "note": "hand-made"},
    )
    kwargs.update(overrides)
    return mut.Demonstration(**kwargs)


def _assert_same(a: mut.Demonstration, b: mut.Demonstration) -> None:
    np.testing.assert_array_equal(a.times, b.times)
    np.testing.assert_array_equal(a.configurations, b.configurations)
    assert a.active_constraints == b.active_constraints
    assert a.domain == b.domain
    assert a.participant == b.participant
    assert a.configuration_names == b.configuration_names
    assert a.metadata == b.metadata


def _assert_names(err: mut.DemonstrationFormatError, file, row, field) -> None:
    message = str(err)
    assert str(file) in message
    assert err.row == row
    assert err.field == field
    if row is not None:
        assert f"row {row}" in message
    if field is not None:
        assert f"field '{field}'" in message


@pytest.mark.parametrize("name", ["demo.json", "demo.json.gz"])
def test_round_trip(tmp_path, name):
    dut = _make_demo()
    path = mut.save_demonstration(dut, tmp_path / name)
    assert path == tmp_path / name
    assert not list(tmp_path.glob(".tmp-*"))  # the temporary file was renamed away
    if name.endswith(".gz"):
        with gzip.open(path, "rt", encoding="utf-8") as f:
            assert json.load(f)["schema"] == mut.SCHEMA_NAME
    else:
        assert json.loads(path.read_text())["schema_version"] == mut.SCHEMA_VERSION
    loaded = mut.load_demonstration(path)
    _assert_same(dut, loaded)
    assert loaded.source_file == str(path)  # "" in memory -> the file it was read from


def test_round_trip_keeps_source_file(tmp_path):
    dut = _make_demo(source_file="/original/a_demo.json")
    loaded = mut.load_demonstration(mut.save_demonstration(dut, tmp_path / "d.json"))
    assert loaded.source_file == "/original/a_demo.json"


def test_constraint_runs_and_sequence():
    dut = _make_demo(active_constraints=((), (1,), (1,), ()))
    assert dut.constraint_runs() == [((), 0, 1), ((1,), 1, 3), ((), 3, 4)]
    assert dut.constraint_sequence() == [(), (1,), ()]
    assert dut.num_ticks == 4 and dut.nq == 3
    assert dut.duration_s == pytest.approx(0.4)


def _write(tmp_path, data, name="d.json"):
    path = tmp_path / name
    path.write_text(json.dumps(data))  # json.dumps writes NaN/Infinity tokens, which load reads
    return path


@pytest.mark.parametrize("mutate, row, field", [
    (lambda d: d.pop("times"), None, "times"),
    (lambda d: d.pop("domain"), None, "domain"),
    (lambda d: d.update(domain=3), None, "domain"),
    (lambda d: d.update(schema="something.else"), None, "schema"),
    (lambda d: d.update(schema_version=2), None, "schema_version"),
    (lambda d: d["times"].__setitem__(2, "0.3"), 2, "times"),
    (lambda d: d["times"].__setitem__(2, float("nan")), 2, "times"),
    (lambda d: d["times"].__setitem__(2, 0.05), 2, "times"),  # not increasing
    (lambda d: d["configurations"][1].__setitem__(0, "405"), 1, "configurations"),
    (lambda d: d["configurations"][3].__setitem__(2, float("inf")), 3, "configurations"),
    (lambda d: d["configurations"][2].pop(), 2, "configurations"),
    (lambda d: d["active_constraints"].__setitem__(1, [True]), 1, "active_constraints"),
    (lambda d: d["active_constraints"].pop(), None, "active_constraints"),
    (lambda d: d.update(times=[0.0], configurations=[[1.0, 2.0, 3.0]], active_constraints=[[]]),
     None, "times"),
])
def test_bad_own_format_names_file_row_field(tmp_path, mutate, row, field):
    data = mut.demonstration_to_dict(_make_demo())
    mutate(data)
    path = _write(tmp_path, data)
    with pytest.raises(mut.DemonstrationFormatError) as info:
        mut.load_demonstration(path)
    _assert_names(info.value, path, row, field)


def test_error_names_the_file_read_not_the_stored_source(tmp_path):
    data = mut.demonstration_to_dict(_make_demo(source_file="/original/a_demo.json"))
    data["configurations"][2][1] = float("nan")
    path = _write(tmp_path, data, "converted.json")
    with pytest.raises(mut.DemonstrationFormatError) as info:
        mut.load_demonstration(path)
    _assert_names(info.value, path, 2, "configurations")
    assert "/original/" not in str(info.value)


def test_bad_json_and_unreadable_files(tmp_path):
    path = tmp_path / "broken.json"
    path.write_text('{"schema": ')
    with pytest.raises(mut.DemonstrationFormatError, match="invalid JSON") as info:
        mut.load_demonstration(path)
    assert str(path) in str(info.value)
    gz = tmp_path / "broken.json.gz"
    gz.write_bytes(b"not gzip at all")
    with pytest.raises(mut.DemonstrationFormatError, match="cannot read") as info:
        mut.load_demonstration(gz)
    assert str(gz) in str(info.value)
    with pytest.raises(mut.DemonstrationFormatError, match="JSON object"):
        mut.load_demonstration(_write(tmp_path, [1, 2], "list.json"))


def test_in_memory_validation():
    with pytest.raises(mut.DemonstrationFormatError, match="strictly increasing") as info:
        _make_demo(times=np.array([0.0, 0.1, 0.1, 0.4]))
    assert info.value.row == 2 and info.value.field == "times"
    assert "<memory>" in str(info.value)
    with pytest.raises(mut.DemonstrationFormatError, match="shape"):
        _make_demo(configurations=np.zeros((3, 3)))


def test_coordinate_groups_round_trip(tmp_path):
    dut = _make_demo(coordinate_groups={"agent": [0, 1], "heading": (2,)})
    assert dut.coordinate_groups == {"agent": (0, 1), "heading": (2,)}
    np.testing.assert_array_equal(dut.group("agent"), dut.configurations[:, :2])
    with pytest.raises(KeyError, match="agent"):
        dut.group("arm")
    path = mut.save_demonstration(dut, tmp_path / "groups.json")
    assert json.loads(path.read_text())["coordinate_groups"] == {"agent": [0, 1], "heading": [2]}
    assert mut.load_demonstration(path).coordinate_groups == dut.coordinate_groups


def test_files_without_coordinate_groups_stay_as_they_were(tmp_path):
    data = mut.demonstration_to_dict(_make_demo())
    assert "coordinate_groups" not in data  # an old reader sees the same keys as before
    assert mut.demonstration_from_dict(data).coordinate_groups == {}


@pytest.mark.parametrize("groups, reason", [
    ([0, 1], "expected dict"),
    ({"a": []}, "is empty"),
    ({"a": [0, 3]}, "outside the 3 configuration columns"),
    ({"a": [0, -1]}, "outside"),
    ({"a": [0, 1], "b": [1, 2]}, "column 1 is in two groups"),
    ({"a": [0.5]}, "not an integer"),
    ({"a": 1}, "expected a list"),
])
def test_bad_coordinate_groups_name_the_field(tmp_path, groups, reason):
    data = mut.demonstration_to_dict(_make_demo())
    data["coordinate_groups"] = groups
    path = _write(tmp_path, data)
    with pytest.raises(mut.DemonstrationFormatError, match=reason) as info:
        mut.load_demonstration(path)
    _assert_names(info.value, path, None, "coordinate_groups")
