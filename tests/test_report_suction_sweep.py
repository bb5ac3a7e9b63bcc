"""The suction sweep (ftmodes.report.suction_sweep): the wet critical state against the suction.

Checked against the report fixture's invented truth (tests/test_report_fixtures.py: q/p_cs rises by
0.5 sqrt(s / 20 kPa) over the dry run's, S_r = 0.10 (s / 20 kPa)^0.3, p^cap = −S_r s so χ = S_r), a
retention summary written by hand, and seeds whose spread is known."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ftmodes import layout
from ftmodes.report import suction_sweep as sweep

from test_report_fixtures import base_config, build_data

SUCTIONS = (20, 50, 200)


def _data(tmp_path, seeds=(1,), modify=None, **overrides):
    return build_data(tmp_path, base_config(tmp_path / "results", dry=False, suctions=SUCTIONS, seeds=seeds,
                                            **overrides), modify)


def _row(table: pd.DataFrame, density: str, suction: float, metric: str) -> pd.Series:
    rows = table[(table["density"] == density) & (table["suction_kpa"] == suction) & (table["metric"] == metric)]
    assert len(rows) == 1, (density, suction, metric)
    return rows.iloc[0]


def test_the_sweep_reads_each_suctions_critical_state(tmp_path):
    table = sweep.sweep_table(sweep.per_run_table(_data(tmp_path)))
    assert sorted(table["suction_kpa"].unique()) == list(map(float, SUCTIONS))
    assert set(table["bridge_law"]) == {"toroidal"}
    for density in ("dense", "loose"):
        for suction in SUCTIONS:
            # the fixture's wet q/p_cs is its dry one plus 0.5 sqrt(s / 20 kPa)
            assert _row(table, density, suction, "delta_q_p_wet_dry")["mean"] == pytest.approx(
                0.5 * math.sqrt(suction / 20), abs=1e-9)
            s_r = 0.10 * (suction / 20) ** 0.3
            assert _row(table, density, suction, "degree_of_saturation")["mean"] == pytest.approx(s_r, rel=1e-9)
            # p^cap = −S_r s in the fixture's snapshots: Bishop's χ = −p^cap / s is S_r
            assert _row(table, density, suction, "chi_bishop")["mean"] == pytest.approx(s_r, rel=1e-9)
            assert _row(table, density, suction, "stress_capillary_p")["mean"] == pytest.approx(
                -s_r * suction * 1e3, rel=1e-9)
            assert _row(table, density, suction, "q_p_critical")["n_seeds"] == 1


def test_a_void_ratio_still_drifting_over_the_critical_window_is_flagged(tmp_path):
    def modify(desc, values):
        if desc["moisture"] == "wet" and desc["suction_kpa"] == 50 and desc["density"] == "dense":
            values["e_drift"] = 0.0131  # a wet sample still dilating at the end (beyond the 1 % tolerance)

    table = sweep.sweep_table(sweep.per_run_table(_data(tmp_path, modify=modify)))
    assert _row(table, "dense", 50, "e_relative_drift")["mean"] == pytest.approx(0.0131)
    text = sweep.to_markdown(table, overlap_limit=0.05)
    dense = text[text.index("## narrow, dense"):text.index("## narrow, loose")]
    assert ("| drift of e over the critical window | -0.20 % | +1.31 % (beyond ±1 %: not stationary) | -0.20 % |"
            in dense), dense
    assert "| drift of q/p over the critical window | +0.4 % | +0.4 % | +0.4 % |" in dense
    assert "not stationary" not in text[text.index("## narrow, loose"):]


def test_the_seeds_spread_is_the_sigma_where_it_exceeds_the_runs_noise(tmp_path):
    offsets = {1: -0.03, 2: 0.0, 3: 0.03}

    def modify(desc, values):
        if desc["moisture"] == "wet":
            values["q_p_critical"] += offsets[desc["seed"]]

    table = sweep.sweep_table(sweep.per_run_table(_data(tmp_path, seeds=(1, 2, 3), modify=modify)))
    row = _row(table, "dense", 50, "q_p_critical")
    # the seeds' standard error: sd 0.03 over sqrt(3) (the fixture's noise-free curves have a far smaller σ)
    assert row["sigma"] == pytest.approx(0.03 / math.sqrt(3), rel=1e-9) and row["n_seeds"] == 3
    assert row["mean"] == pytest.approx(0.90 + 0.5 * math.sqrt(2.5), abs=1e-9)


def test_the_pendular_share_marks_a_suction_beyond_the_isolated_bridge(tmp_path):
    data = _data(tmp_path)
    run = next(r for r in data.runs.values() if r.desc["moisture"] == "wet" and r.desc["suction_kpa"] == 20
               and r.desc["density"] == "dense")
    path = Path(layout.retention_summary(data.results_dir, run.desc["state_id"]))
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"overlap_share": 0.99}))
    table = sweep.sweep_table(sweep.per_run_table(data))
    assert _row(table, "dense", 20, "q_p_critical")["overlap_share"] == pytest.approx(0.99)
    assert np.isnan(_row(table, "dense", 50, "q_p_critical")["overlap_share"])  # not looked at: unknown
    text = sweep.to_markdown(table, overlap_limit=0.05)
    dense = text[text.index("## narrow, dense"):text.index("## narrow, loose")]
    assert "| pendular share | 99.0 % (beyond) | – | – |" in dense
    assert "s = 20 kPa (paper)" in dense


def test_build_writes_the_tables_and_the_figure_and_needs_two_suctions(tmp_path):
    folder = tmp_path / "out"
    outputs = {"per_run": folder / "per_run.csv", "table": folder / "sweep.csv", "markdown": folder / "sweep.md",
               "figure": folder / "suction_sweep.png"}
    folder.mkdir()
    table = sweep.build_sweep(_data(tmp_path), outputs, 0.05)
    assert all(path.is_file() for path in outputs.values()) and (folder / "suction_sweep.pdf").is_file()
    assert len(pd.read_csv(outputs["table"])) == len(table) == 2 * len(SUCTIONS) * len(sweep.METRICS)
    assert len(pd.read_csv(outputs["per_run"])) == 2 * len(SUCTIONS)
    one = build_data(tmp_path / "one", base_config(tmp_path / "one" / "results", dry=False, suctions=(20,)))
    with pytest.raises(ValueError, match="suctions_kpa"):
        sweep.build_sweep(one, outputs, 0.05)
