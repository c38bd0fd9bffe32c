"""`demos inspect` on the Sawyer domains: FK against the recorded poses."""

import json

from ipd_drake.cli import main


def test_pouring_inspect_reports_fk_errors(shared_data, capsys):
    folder = shared_data / "domain3_pouring" / "participant_1"
    assert main(["demos", "inspect", str(folder), "--domain", "pouring", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert len(rows) == 3
    for r in rows:
        assert {"file", "rows", "duration_s", "constraint_sequence"} <= set(r)
        assert r["constraint_sequence"][0] == [] and r["constraint_sequence"][-1] == [2]
        assert r["fk_position_error_mm"]["mean"] <= 5.0
        assert r["fk_position_error_mm"]["max"] <= 15.0
        assert r["fk_orientation_error_deg"]["mean"] <= 1.0
        assert all(0.0 <= s["satisfied_share"] <= 1.0 for s in r["segments"])


def test_biased_sampling_inspect_handles_tool_point_and_zeroed_poses(shared_data, capsys):
    glue = shared_data / "domain1_biased_sampling" / "glue_application"
    assert main(["demos", "inspect", str(glue), "--domain", "biased-sampling", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert rows and all(r["fk_position_error_mm"]["mean"] < 5.0 for r in rows)
    assert all(abs(r["recorded_point_offset_m"][2] - 0.137) < 0.005 for r in rows)
