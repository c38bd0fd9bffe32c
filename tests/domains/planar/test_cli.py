import pandas as pd

from ipd_drake.cli import main


def test_demo_planar_writes_a_png(tmp_path, capsys):
    assert main(["demo", "planar", "--out", str(tmp_path), "--seed", "2"]) == 0
    out = capsys.readouterr().out
    assert "success: True" in out and "planning time" in out
    png = tmp_path / "planar_demo.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_evaluate_planar_writes_tables(tmp_path, capsys):
    args = ["evaluate", "planar", "--trials", "1", "--sampling", "biased", "--ip-method", "OO",
            "KF", "--out", str(tmp_path)]
    assert main(args) == 0
    trials = pd.read_csv(tmp_path / "trials.csv")
    assert {"domain", "participant", "sampling", "ip_method", "obstacle", "trial", "seed",
            "success", "path_length", "a2s", "a2f", "planning_time_s",
            "failure_reason"} <= set(trials.columns)
    assert len(trials) == 3 * 2
    assert (tmp_path / "summary.csv").exists()
    assert "| sampling |" in (tmp_path / "summary.md").read_text()


def test_evaluate_rejects_unknown_participant(tmp_path, capsys):
    assert main(["evaluate", "planar", "--participants", "zz", "--out", str(tmp_path)]) == 2
    assert "error:" in capsys.readouterr().err
