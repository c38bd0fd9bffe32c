"""Tests of ipd_drake.evaluation.report: Wilson intervals, the tables beside the paper's, the
PNGs."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pandas as pd
import pytest

import ipd_drake.evaluation.report as mut
from ipd_drake.cli import main
from ipd_drake.domains.planar.experiment import PlanarTrialRow
from ipd_drake.evaluation import batch
from ipd_drake.evaluation.trials import TrialKey

TRIAL_COLUMNS = list(PlanarTrialRow.columns())

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("k, n, low, high", [
    (0, 10, 0.0, 0.2775),
    (5, 10, 0.2366, 0.7634),
    (10, 10, 0.7225, 1.0),
    (46, 250, 0.1409, 0.2367),  # the paper's 18.4 % (biased CO), computed by hand
])
def test_wilson_interval_known_values(k, n, low, high):
    lo, hi = mut.wilson_interval(k, n)
    assert lo == pytest.approx(low, abs=1e-4) and hi == pytest.approx(high, abs=1e-4)
    assert lo <= k / n <= hi


def test_wilson_interval_edges():
    assert all(math.isnan(v) for v in mut.wilson_interval(0, 0))
    lo95, hi95 = mut.wilson_interval(3, 7)
    lo99, hi99 = mut.wilson_interval(3, 7, confidence=0.99)
    assert lo99 < lo95 and hi99 > hi95
    with pytest.raises(ValueError):
        mut.wilson_interval(4, 3)


def _planar_rows():
    """Hand-made planar trials: KF all succeed, CO mostly fail (one engine timeout), OO none."""
    rng = np.random.default_rng(0)
    rows = []
    for method, successes in (("KF", 4), ("CO", 1), ("OO", 0)):
        for t in range(4):
            key = TrialKey("planar", "1", "biased", method, "no", t)
            ok = t < successes
            row = dict(dataclasses.asdict(key), seed=key.seed(0), success=ok,
                       path_length=float(rng.uniform(1800, 2100)) if ok else math.nan,
                       path_length_paper=float(rng.uniform(2500, 2900)) if ok else math.nan,
                       a2s=float(rng.uniform(9000, 15000)) if ok else math.nan,
                       a2f=0.95 if ok else math.nan,
                       planning_time_s=float(rng.uniform(0.02, 0.5)) if ok else 0.4,
                       failure_reason="" if ok else "segment 2 (1, 2): max_iterations")
            rows.append(row)
    rows[-1].update(failure_reason="timeout: exceeded the trial time budget of 600 s",
                    planning_time_s=math.inf)
    return pd.DataFrame(rows, columns=TRIAL_COLUMNS)


def test_summary_has_intervals_outcomes_and_paper_order():
    summary = mut.summarize_trials(_planar_rows())
    assert list(summary.ip_method) == ["KF", "CO", "OO"]
    kf, co, oo = summary.to_dict("records")
    assert kf["success_rate"] == 1.0 and kf["success_ci_high"] == 1.0
    assert kf["success_ci_low"] == pytest.approx(mut.wilson_interval(4, 4)[0])
    assert co["num_success"] == 1 and co["n_failure"] == 3
    assert oo["n_timeout"] == 1 and oo["n_failure"] == 3 and math.isnan(oo["a2s_mean"])
    assert kf["path_length_paper_mean"] > kf["path_length_mean"]


def test_report_from_csv_writes_tables_and_pngs(tmp_path, capsys):
    _planar_rows().to_csv(tmp_path / "trials.csv", index=False)
    assert main(["report", str(tmp_path)]) == 0
    printed = capsys.readouterr().out.split()
    names = {"summary.csv", "summary.md", "paper_comparison.csv", "success_rate.png",
             "planning_time.png", "path_length.png", "a2s.png"}
    assert {p.rsplit("/", 1)[-1] for p in printed} == names
    for name in names:
        if name.endswith(".png"):
            assert (tmp_path / name).read_bytes()[:8] == PNG
    md = (tmp_path / "summary.md").read_text()
    assert "## Beside the paper's Table II" in md
    assert "| biased | KF | 4 | 100 [51.0, 100] | 100 |" in md  # Wilson 95 % for 4 of 4
    assert "13758 ± 1602" in md and "0.68 ± 0.89" in md
    assert "timeout: exceeded the trial time budget" in md
    assert "![success_rate](success_rate.png)" in md
    numeric = pd.read_csv(tmp_path / "paper_comparison.csv")
    assert list(numeric.paper_success_pct) == [100.0, 18.4, 100.0]
    assert numeric.success_ci_low_pct[1] == pytest.approx(100 * mut.wilson_interval(1, 4)[0])
    summary = pd.read_csv(tmp_path / "summary.csv")
    assert {"success_ci_low", "success_ci_high", "n_timeout"} <= set(summary.columns)


def test_report_reads_the_store_of_an_unfinished_batch(tmp_path):
    rows = _planar_rows()
    keys = [TrialKey(**{f: r[f] for f in ("domain", "participant", "sampling", "ip_method",
                                          "obstacle", "trial")})
            for r in rows.to_dict("records")]
    with batch.TrialStore.open(tmp_path / batch.STORE_FILE, fingerprint={"x": 1},
                               columns=TRIAL_COLUMNS) as store:
        store.set_plan([batch.key_id(k) for k in keys] + ['{"more":1}'])
        for k, r in zip(keys[:6], rows.to_dict("records")[:6], strict=True):
            store.record(batch.TrialResult(batch.key_id(k), k, batch.row_outcome(r), r, 0.1))
    out = tmp_path / "report"
    files = mut.write_report(tmp_path, out_dir=out)
    assert out / "summary.md" in files
    md = (out / "summary.md").read_text()
    assert "6 finished trial(s) of 13 planned" in md
    assert not (tmp_path / "trials.csv").exists()


def test_stated_outcomes_and_a_domain_section(tmp_path):
    rows = _planar_rows()
    seen = []

    def section(trials):
        seen.append(len(trials))
        return ["## A domain's own section", "", f"{int(trials['success'].sum())} successes", ""]

    spec = mut.ReportSpec(stated_outcomes={("biased", "OO"): ">= 30 %"}, extra_section=section)
    rows.to_csv(tmp_path / "trials.csv", index=False)
    mut.write_report(tmp_path, specs={"planar": spec})
    md = (tmp_path / "summary.md").read_text()
    assert "## Beside the paper's stated outcomes" in md and ">= 30 %" in md
    assert "## A domain's own section" in md and "5 successes" in md
    assert seen == [12]
    assert md.index("stated outcomes") < md.index("own section") < md.index("## Plots")
