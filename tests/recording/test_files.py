"""Where takes are written: participant folders, numbering, atomic and no-clobber writes."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

import ipd_drake.recording.files as mut
from ipd_drake.lfd.demonstrations import Demonstration
from ipd_drake.lfd.importers import discover_participants, load_demonstration_file


def _demo(n=5) -> Demonstration:
    return Demonstration(times=np.arange(n) / 50.0, configurations=np.zeros((n, 3)),
                         active_constraints=((),) * 2 + ((1,),) * (n - 2), domain="planar",
                         participant="ada", configuration_names=("x", "y", "theta"))


def test_recording_folder_names_participant_folders(tmp_path):
    assert mut.recording_folder(tmp_path) == tmp_path
    assert mut.recording_folder(tmp_path, "ada") == tmp_path / "participant_ada"
    for bad in ("../x", "a/b", ".hidden", "two words"):
        with pytest.raises(ValueError, match="--participant"):
            mut.recording_folder(tmp_path, bad)


def test_takes_are_numbered_after_the_highest(tmp_path):
    assert mut.next_path(tmp_path / "missing", "planar").name == "planar-001.json"
    (tmp_path / "planar-007.json").write_text("{}")
    (tmp_path / "planar-notes.json").write_text("{}")
    assert mut.next_path(tmp_path, "planar").name == "planar-008.json"


def test_write_is_complete_and_never_overwrites(tmp_path):
    folder = tmp_path / "participant_ada"
    first = mut.write_new_demonstration(_demo(), folder)
    second = mut.write_new_demonstration(_demo(7), folder)
    assert (first.name, second.name) == ("planar-001.json", "planar-002.json")
    assert sorted(os.listdir(folder)) == ["planar-001.json", "planar-002.json"]  # no temporaries
    assert len(json.loads(first.read_text())["times"]) == 5
    demo = load_demonstration_file(second, domain="planar")
    assert demo.num_ticks == 7 and demo.participant == "ada"
    assert discover_participants(tmp_path) == {"ada": [first, second]}


def test_a_name_taken_meanwhile_is_skipped(tmp_path, monkeypatch):
    # Another recorder creates planar-001.json between choosing the name and linking.
    real_link = os.link

    def racing_link(src, dst):
        if str(dst).endswith("planar-001.json") and not os.path.exists(dst):
            (tmp_path / "planar-001.json").write_text("{}")
        return real_link(src, dst)

    monkeypatch.setattr(mut.os, "link", racing_link)
    path = mut.write_new_demonstration(_demo(), tmp_path)
    assert path.name == "planar-002.json"
    assert (tmp_path / "planar-001.json").read_text() == "{}"


def test_a_failed_write_leaves_nothing(tmp_path):
    demo = _demo()
    demo.metadata["bad"] = float("nan")  # not JSON: refused before anything is written
    with pytest.raises(ValueError):
        mut.write_new_demonstration(demo, tmp_path)
    assert os.listdir(tmp_path) == []
