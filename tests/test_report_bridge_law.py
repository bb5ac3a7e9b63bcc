"""The bridge-law comparison (ftmodes.report.bridge_law) and the law's place in the aggregate and the report.

The statistics are checked against scipy's paired t test, the pairing against the fixture's invented values.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
import xarray as xr
from scipy import stats

from ftmodes.analysis.aggregate import condition_table, summary_row
from ftmodes.report import bridge_law
from ftmodes.report.replication import BRIDGE_LAW_ROWS, replication_table

from test_report_fixtures import base_config, build_data, build_matrix

SEEDS = (1, 2, 3)
# invented: per-seed sample effect shared by both laws, and the exact law's own effect with a seed noise
SAMPLE_EFFECT = {1: 0.00, 2: 0.04, 3: -0.03}
EXACT_EFFECT = {1: 0.061, 2: 0.048, 3: 0.057}


def _config(tmp_path, **overrides):
    return base_config(tmp_path / "results", dry=False, seeds=SEEDS,
                       capillary={"model": ["toroidal", "exact"]}, **overrides)


def _modify(desc, values):
    values["q_p_critical"] += SAMPLE_EFFECT[desc["seed"]]
    if desc.get("capillary_model") == "exact":
        values["q_p_critical"] += EXACT_EFFECT[desc["seed"]]
        values["sr"] *= 1.13


@pytest.fixture()
def data(tmp_path):
    return build_data(tmp_path, _config(tmp_path), _modify)


def test_per_seed_rows_pair_each_wet_run_with_the_dry_run_of_its_seed(data):
    per_seed = bridge_law.per_seed_table(data)
    # 2 densities x 3 seeds x 2 laws
    assert len(per_seed) == 12 and set(per_seed["bridge_law"]) == {"toroidal", "exact"}
    for _, row in per_seed.iterrows():
        wet, dry = data.runs[row["run_id"]], data.runs[row["dry_run_id"]]
        assert dry.desc["moisture"] == "dry" and dry.desc["seed"] == row["seed"]
        assert dry.desc["density"] == row["density"]
        expected = float(wet.analysis["q_p_critical"]) - float(dry.analysis["q_p_critical"])
        assert row["delta_q_p_wet_dry"] == pytest.approx(expected, abs=1e-12)
        # the sample effect is shared by wet and dry, so it cancels
        law_effect = EXACT_EFFECT[row["seed"]] if row["bridge_law"] == "exact" else 0.0
        assert row["delta_q_p_wet_dry"] - law_effect == pytest.approx(0.5, abs=1e-9)
        # S_r after wetting comes from wetted.json of the law's own wetted state
        assert row["degree_of_saturation_wetted"] == pytest.approx(
            0.10 * (1.13 if row["bridge_law"] == "exact" else 1.0))


def test_the_paired_difference_and_its_interval_are_scipys_paired_t(data):
    per_seed = bridge_law.per_seed_table(data)
    table = bridge_law.comparison_table(per_seed)
    row = table[(table["density"] == "dense") & (table["metric"] == "q_p_critical")].iloc[0]
    sub = per_seed[per_seed["density"] == "dense"]
    exact = sub[sub["bridge_law"] == "exact"].set_index("seed")["q_p_critical"].sort_index()
    toroidal = sub[sub["bridge_law"] == "toroidal"].set_index("seed")["q_p_critical"].sort_index()
    interval = stats.ttest_rel(exact, toroidal).confidence_interval(0.95)
    assert row["difference_mean"] == pytest.approx(np.mean(list(EXACT_EFFECT.values())), abs=1e-12)
    assert (row["difference_ci_low"], row["difference_ci_high"]) == pytest.approx(
        (interval.low, interval.high), abs=1e-12)
    assert row["n_pairs"] == 3 and row["resolved"] == "yes"
    # each law's interval is the one-sample t interval of its seeds (the sample effect widens it)
    one = stats.ttest_1samp(toroidal, 0.0).confidence_interval(0.95)
    assert (row["toroidal_ci_low"], row["toroidal_ci_high"]) == pytest.approx((one.low, one.high), abs=1e-12)
    # the pairing is what resolves it: the unpaired intervals overlap
    assert row["exact_ci_low"] < row["toroidal_ci_high"]


def test_a_law_without_effect_is_not_resolved(tmp_path):
    noise = {1: 0.004, 2: -0.006, 3: 0.001}

    def modify(desc, values):
        values["q_p_critical"] += SAMPLE_EFFECT[desc["seed"]]
        if desc.get("capillary_model") == "exact":
            values["q_p_critical"] += noise[desc["seed"]]

    data = build_data(tmp_path, _config(tmp_path), modify)
    table = bridge_law.comparison_table(bridge_law.per_seed_table(data))
    row = table[(table["density"] == "loose") & (table["metric"] == "delta_q_p_wet_dry")].iloc[0]
    assert row["difference_ci_low"] < 0 < row["difference_ci_high"] and row["resolved"] == "no"


def test_one_seed_gives_no_verdict(tmp_path):
    data = build_data(tmp_path, base_config(tmp_path / "results", dry=False, seeds=(1,),
                                            capillary={"model": ["toroidal", "exact"]}), _modify)
    table = bridge_law.comparison_table(bridge_law.per_seed_table(data))
    assert set(table["resolved"]) == {"n/a"} and (table["n_pairs"] <= 1).all()


def test_the_tensile_particle_share_counts_the_last_snapshot():
    counts = np.array([[90.0, 10.0], [70.0, 20.0]])  # (direction_strain, sign)
    ds = xr.Dataset({"n_particles_sign": (("direction_strain", "sign"), counts),
                     "n_particles_unloaded": (("direction_strain",), [0.0, 10.0])},
                    coords={"sign": ["compressive", "tensile"], "direction_strain": [0.0, 0.3]})
    assert bridge_law.tensile_particle_share(bridge_law.RunData({"run_id": "x"}, None, ds)) == pytest.approx(0.2)


def test_the_paper_figures_and_claims_use_the_paper_law_only(data):
    wet = data.conditions(study="wet", moisture="wet")
    assert len(wet) == 2 and all(c.desc.get("capillary_model") is None for c in wet)
    assert all(c.n_seeds == 3 for c in wet)
    both = data.conditions(study="wet", moisture="wet", bridge_law=("toroidal", "exact"))
    assert len(both) == 4 and all(c.n_seeds == 3 for c in both)
    table = replication_table(data)
    law_rows = table[table["section"] == "beyond the paper: bridge law"]
    assert len(law_rows) == 2 * len(BRIDGE_LAW_ROWS)  # two densities
    dq = law_rows[law_rows["claim"].str.startswith("Δ(q/p)_cs") & law_rows["claim"].str.contains("dense")]
    assert dq["result"].iloc[0] == "info: difference resolved"
    # the paper's wet claim still sees +0.5 (the toroidal runs), not the exact runs' +0.555
    wet_rise = table[table["claim"].str.startswith("critical q/p rises by about 0.5")]
    assert all(r.startswith("Δ(q/p) = 0.5") for r in wet_rise["ours"])


def test_without_the_exact_law_there_is_no_comparison(tmp_path):
    data = build_data(tmp_path, base_config(tmp_path / "results", dry=False, seeds=SEEDS))
    table = replication_table(data)
    assert not (table["section"] == "beyond the paper: bridge law").any()
    with pytest.raises(ValueError, match="capillary.model must list both"):
        bridge_law.build_comparison(data, {}, data.config)


def test_an_exact_run_is_its_own_condition_in_the_summary():
    rows = []
    for seed in (1, 2):
        for law in ("toroidal", "exact"):
            desc = {"run_id": f"r{seed}{law}", "study": "wet", "moisture": "wet", "suction_kpa": 20.0,
                    "contact_model": "hertz", "psd": "narrow", "density": "dense", "stress_kind": "absolute",
                    "stress_value": 10.0, "seed": seed, **({"capillary_model": law} if law == "exact" else {})}
            rows.append(summary_row(xr.Dataset({"q_p_critical": ((), 1.0 + (law == "exact"))}), desc))
    dry = {"run_id": "d1", "study": "wet", "moisture": "dry", "suction_kpa": math.nan, "contact_model": "hertz",
           "psd": "narrow", "density": "dense", "stress_kind": "absolute", "stress_value": 10.0, "seed": 1}
    rows.append(summary_row(xr.Dataset({"q_p_critical": ((), 0.5)}), dry))
    summary = pd.DataFrame(rows)
    assert list(summary["capillary_model"]) == ["toroidal", "exact", "toroidal", "exact", ""]
    conditions = condition_table(summary).set_index("capillary_model")
    assert conditions.loc["toroidal", "n_seeds"] == 2 and conditions.loc["exact", "n_seeds"] == 2
    assert conditions.loc["exact", "q_p_critical_mean"] == 2.0
    assert conditions.loc["toroidal", "q_p_critical_mean"] == 1.0


def test_the_comparison_writes_its_table_and_figure(tmp_path):
    matrix = build_matrix(tmp_path, _config(tmp_path), _modify)
    from ftmodes.report.data import load_report_data

    data = load_report_data(matrix["inputs"], matrix["runs"], matrix["config"])
    folder = tmp_path / "results" / "report" / "bridge_law"
    outputs = {"per_seed": folder / "per_seed.csv", "table": folder / "comparison.csv",
               "markdown": folder / "comparison.md", "figure": folder / "bridge_law.png"}
    table = bridge_law.build_comparison(data, outputs, matrix["config"])
    assert all(path.exists() for path in outputs.values()) and (folder / "bridge_law.pdf").exists()
    assert pd.read_csv(outputs["table"]).shape[0] == len(table) == 2 * len(bridge_law.METRICS)
    text = outputs["markdown"].read_text()
    assert "## narrow, dense, s = 20 kPa (seeds: 1 2 3)" in text and "| critical q/p |" in text
