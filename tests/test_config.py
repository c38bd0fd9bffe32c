import pandas as pd
import pytest

import ipd_drake.config as mut
from ipd_drake.cli import main


def test_load_config_from_text_and_file(tmp_path):
    c = mut.load_config(mut.PlanarEvaluationConfig,
                        data='trials: 3\nparticipants: ["1", "2"]\nip_methods: [OO]\n')
    assert c.trials == 3 and c.participants == ["1", "2"] and c.ip_methods == ["OO"]
    assert c.samplings == ["biased", "uniform"]  # untouched fields keep their defaults
    path = tmp_path / "pouring.yaml"
    path.write_text('obstacles: ["yes"]\ntrials: 2\n')
    p = mut.load_config(mut.PouringEvaluationConfig, filename=path)
    assert p.obstacles == ["yes"] and p.trials == 2


@pytest.mark.parametrize("text, match", [
    ("trialz: 3", "trialz"),
    ("trials: abc", "abc"),
    ("ip_methods: [XX]", "ip_methods"),
    ("trials: 0", "trials"),
])
def test_bad_config_names_the_field(text, match):
    with pytest.raises(mut.ConfigError, match=match):
        mut.load_config(mut.PlanarEvaluationConfig, data=text)


def test_unquoted_yes_gets_a_hint():
    with pytest.raises(mut.ConfigError, match="quotes"):
        mut.load_config(mut.PouringEvaluationConfig, data="obstacles: [yes]")


def test_missing_file_is_named(tmp_path):
    with pytest.raises(mut.ConfigError, match="no such config file"):
        mut.load_config(mut.PlanarEvaluationConfig, filename=tmp_path / "none.yaml")


def test_cli_flags_override_the_config_file(tmp_path, capsys):
    path = tmp_path / "planar.yaml"
    out = tmp_path / "run"
    path.write_text(f"trials: 1\nsamplings: [biased]\nip_methods: [CO]\n"
                    f"synthetic_participants: 1\nout: {out}\n")
    assert main(["evaluate", "planar", "--config", str(path), "--ip-method", "OO",
                 "--workers", "0"]) == 0
    trials = pd.read_csv(out / "trials.csv")
    assert list(trials.ip_method) == ["OO"] and list(trials.sampling) == ["biased"]
    bad = tmp_path / "bad.yaml"
    bad.write_text("trialz: 1\n")
    assert main(["evaluate", "planar", "--config", str(bad)]) == 2
    assert "trialz" in capsys.readouterr().err
