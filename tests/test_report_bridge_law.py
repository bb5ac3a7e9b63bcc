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


def _one_seed(tmp_path):
    return build_data(tmp_path, base_config(tmp_path / "results", dry=False, seeds=(1,),
                                            capillary={"model": ["toroidal", "exact"]}), _modify)


def _stationary(run, sd: float, seed: int, n: int = 2001) -> None:
    """The run's macro (in memory) replaced by a stationary critical state sampled n times over the same
    strain: each series' last value, q/p with white noise of standard deviation ``sd``."""
    strain = run.macro["axial_strain"].values
    series = {name: np.full(n, run.macro[name].values[-1]) for name in ("stress_ratio", "void_ratio", "n_bridges")
              if name in run.macro}
    series["stress_ratio"] += np.random.default_rng(seed).normal(0.0, sd, n)
    series["axial_strain"] = np.linspace(strain[0], strain[-1], n)
    run.macro = xr.Dataset({name: ("step", values) for name, values in series.items()})


def test_one_seed_is_judged_by_the_runs_sampling_noise(tmp_path):
    """One seed pair (the full-size study): no t interval, so the paired difference is judged against the
    two runs' critical-window noise. White noise of σ_x = 0.01 on q/p gives each window mean the standard
    error σ_x / sqrt(n) of n independent samples; the pair's σ is the two in quadrature."""
    data = _one_seed(tmp_path)
    window = data.config["analysis"]["critical_window_strain"]
    for k, run in enumerate(data.runs.values()):
        _stationary(run, 0.01, seed=k)
    per_seed = bridge_law.per_seed_table(data)
    strain = next(iter(data.runs.values())).macro["axial_strain"].values
    n_window = int((strain >= strain.max() - window).sum())
    expected = 0.01 / math.sqrt(n_window)
    # the AR(1) estimate of white noise: the standard error of n independent samples (with ~330 samples its
    # own sampling error and the lag-1 estimate clipped at 0 leave it within ~15 %; a σ of the samples, not
    # of their mean, would be sqrt(n) ≈ 18 times larger)
    assert n_window > 300
    assert per_seed["q_p_critical_sigma"].to_numpy() == pytest.approx(expected, rel=0.2)
    wet_dry = per_seed["delta_q_p_wet_dry_sigma"].to_numpy()
    assert (wet_dry >= per_seed["q_p_critical_sigma"].to_numpy()).all()  # the dry run's noise adds to it
    table = bridge_law.comparison_table(per_seed)
    assert (table["n_pairs"] <= 1).all()
    for density in ("dense", "loose"):
        row = table[(table["density"] == density) & (table["metric"] == "q_p_critical")].iloc[0]
        sub = per_seed[per_seed["density"] == density].set_index("bridge_law")
        assert row["difference_sigma"] == pytest.approx(math.hypot(*sub["q_p_critical_sigma"]), rel=1e-12)
        # the exact law's invented effect (0.061) is far beyond 2 σ (≈ 0.003)
        assert row["difference_mean"] == pytest.approx(EXACT_EFFECT[1], abs=1e-3)
        assert (row["resolved"], row["resolved_by"]) == ("yes", "2 σ")
        assert "±" in bridge_law.cell(row, "difference")
    # the fixture's 3000 bridges on its 1500 particles (wetted.json), steady: no noise
    wet = per_seed[per_seed["bridge_law"].isin(bridge_law.LAWS)]
    assert (wet["bridges_per_particle"] == 2.0).all() and (wet["bridges_per_particle_sigma"] == 0.0).all()
    # its tensile particles' directions are mainly horizontal (paper 4.3): an axial/horizontal ratio below 1
    assert ((wet["tensile_direction_ratio"] > 0) & (wet["tensile_direction_ratio"] < 1)).all()
    assert (wet["tensile_direction_ratio_sigma"] > 0).all()
    # S_r after wetting is a state's value, not an estimate: no σ, no verdict
    wetted = table[table["metric"] == "degree_of_saturation_wetted"]
    assert set(wetted["resolved"]) == {"n/a"} and wetted["difference_sigma"].isna().all()


def test_a_single_pair_within_two_sigma_is_not_resolved():
    def per_seed(exact_q_p: float) -> pd.DataFrame:
        rows = [{"psd": "narrow", "density": "dense", "suction_kpa": 20.0, "seed": 1, "bridge_law": law,
                 "run_id": law, "dry_run_id": "dry", **{m: math.nan for m in bridge_law.METRICS},
                 **{f"{m}_sigma": math.nan for m in bridge_law.METRICS}, "q_p_critical": value,
                 "q_p_critical_sigma": sigma} for law, value, sigma in (("toroidal", 1.10, 0.004),
                                                                        ("exact", exact_q_p, 0.003))]
        return pd.DataFrame(rows)

    def row(exact_q_p: float):
        table = bridge_law.comparison_table(per_seed(exact_q_p))
        return table[table["metric"] == "q_p_critical"].iloc[0]

    # σ of the difference: sqrt(0.004² + 0.003²) = 0.005, so 2 σ = 0.010
    assert row(1.13)["difference_sigma"] == pytest.approx(0.005, rel=1e-12)
    assert row(1.13)["resolved"] == "yes" and row(1.08)["resolved"] == "yes"  # either sign
    assert row(1.108)["resolved"] == "no" and row(1.092)["resolved"] == "no"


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
