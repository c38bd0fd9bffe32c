import pandas as pd
import pytest

import ipd_drake.evaluation.config as mut
from ipd_drake.cli import main
from ipd_drake.domains.planar.experiment import PlanarEvaluationConfig
from ipd_drake.domains.pouring.experiment import PouringEvaluationConfig


def test_load_config_from_text_and_file(tmp_path):
    c = mut.load_config(PlanarEvaluationConfig,
                        data='trials: 3\nparticipants: ["1", "2"]\nip_methods: [OO]\n')
    assert c.trials == 3 and c.participants == ["1", "2"] and c.ip_methods == ["OO"]
    assert c.samplings == ["biased", "uniform"]  # untouched fields keep their defaults
    path = tmp_path / "pouring.yaml"
    path.write_text('obstacles: ["yes"]\ntrials: 2\n')
    p = mut.load_config(PouringEvaluationConfig, filename=path)
    assert p.obstacles == ["yes"] and p.trials == 2


@pytest.mark.parametrize("text, match", [
    ("trialz: 3", "trialz"),
    ("trials: abc", "abc"),
    ("ip_methods: [XX]", "ip_methods"),
    ("trials: 0", "trials"),
])
def test_bad_config_names_the_field(text, match):
    with pytest.raises(mut.ConfigError, match=match):
        mut.load_config(PlanarEvaluationConfig, data=text)


def test_unquoted_yes_gets_a_hint():
    with pytest.raises(mut.ConfigError, match="quotes"):
        mut.load_config(PouringEvaluationConfig, data="obstacles: [yes]")


def test_missing_file_is_named(tmp_path):
    with pytest.raises(mut.ConfigError, match="no such config file"):
        mut.load_config(PlanarEvaluationConfig, filename=tmp_path / "none.yaml")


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


def test_config_round_trips_through_dump_config(tmp_path, capsys):
    path = tmp_path / "in_use.yaml"
    assert main(["evaluate", "pouring", "--trials", "2", "--obstacle", "yes",
                 "--segment-time-limit", "12", "--synthetic-noise", "0.5",
                 "--dump-config", str(path)]) == 0
    assert str(path) in capsys.readouterr().out
    loaded = mut.load_config(PouringEvaluationConfig, filename=path)
    assert loaded.trials == 2 and loaded.obstacles == ["yes"]
    assert loaded.planner.max_time_s == 12.0 and loaded.synthetic_noise_level == 0.5
    assert loaded.planner.step_size == 0.35 and loaded.smoothing.densify_step == 0.05
    assert loaded == mut.load_config(PouringEvaluationConfig,
                                     data=mut.yaml_dump_typed(loaded))
    expected = PouringEvaluationConfig(trials=2, obstacles=["yes"], synthetic_noise_level=0.5)
    expected.planner.max_time_s = 12.0
    assert loaded == expected


@pytest.mark.parametrize("text, match", [
    ("synthetic_participants: 0", "synthetic_participants"),
    ("synthetic_demos_per_participant: 0", "synthetic_demos_per_participant"),
    ("ip_methods: [oo]", "upper case"),
    ("samplings: []", "samplings"),
    ("planner: {step_size: .inf}", "planner.step_size"),
    ("seed: -5", "seed"),
    ("omega: {epsilon_scale: .nan}", "epsilon_scale"),
])
def test_invalid_values_are_refused(text, match):
    with pytest.raises(mut.ConfigError, match=match):
        mut.load_config(PlanarEvaluationConfig, data=text)
