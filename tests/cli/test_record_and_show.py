"""``ipd-drake record`` flag errors (before anything is served) and ``demos show``."""

from __future__ import annotations

import json

import numpy as np
import pytest

import ipd_drake.cli as mut
from ipd_drake.domains.planar.synthetic import generate_planar_demonstrations
from ipd_drake.domains.pouring.scene import POURING_START_Q
from ipd_drake.lfd.demonstrations import Demonstration, save_demonstration
from ipd_drake.robots import sawyer


@pytest.mark.parametrize("flags, message", [
    (["--rate", "500"], "--rate 500: choose 1 to 200 Hz"),
    (["--participant", "../x"], "--participant '../x'"),
    (["--port", "-3"], None),  # argparse: not an integer >= 0
])
def test_record_refuses_bad_flags(tmp_path, capsys, flags, message):
    code = mut.main(["record", "planar", "--out", str(tmp_path), *flags])
    err = capsys.readouterr().err
    assert code == 2
    if message:
        assert f"error: {message}" in err and "Traceback" not in err


def test_record_refuses_a_file_as_out(tmp_path, capsys):
    out = tmp_path / "a_file"
    out.write_text("x")
    assert mut.main(["record", "pouring", "--out", str(out)]) == 2
    assert f"error: --out {out}: is a file" in capsys.readouterr().err


def test_show_writes_a_planar_replay(tmp_path, capsys):
    demo = generate_planar_demonstrations(1, rng=np.random.default_rng(0))[0]
    path = save_demonstration(demo, tmp_path / "planar-001.json")
    assert mut.main(["demos", "show", str(path)]) == 0
    out = capsys.readouterr().out
    html = tmp_path / "planar-001.html"
    assert f"replay: {html}" in out and "() -> (1) -> (1,2) -> (2) -> (2,3) -> (3)" in out
    assert html.stat().st_size > 100_000


def test_show_writes_a_pouring_replay(tmp_path, capsys):
    path = np.linspace(POURING_START_Q, np.zeros(7) + 0.1, 30)
    demo = Demonstration(times=np.arange(30) / 20.0, configurations=path,
                         active_constraints=((),) * 10 + ((1,),) * 20, domain="pouring",
                         configuration_names=sawyer.JOINT_NAMES)
    file = save_demonstration(demo, tmp_path / "d.json.gz")
    out = tmp_path / "replay.html"
    assert mut.main(["demos", "show", str(file), "--out", str(out)]) == 0
    assert "1.4 s" in capsys.readouterr().out and out.stat().st_size > 100_000


def test_show_errors_name_the_file(tmp_path, capsys):
    assert mut.main(["demos", "show", str(tmp_path / "missing.json")]) == 2
    assert "missing.json: no such file" in capsys.readouterr().err
    published = tmp_path / "published.json"
    published.write_text(json.dumps([{"robot": {"time": 0.0, "x": 1, "y": 2, "theta": 0}}]))
    assert mut.main(["demos", "show", str(published)]) == 2
    assert "give --domain" in capsys.readouterr().err
    demo = Demonstration(times=np.arange(3.0), configurations=np.zeros((3, 7)),
                         active_constraints=((1,),) * 3, domain="biased-sampling")
    file = save_demonstration(demo, tmp_path / "b.json")
    assert mut.main(["demos", "show", str(file)]) == 2
    assert "has no replay" in capsys.readouterr().err
