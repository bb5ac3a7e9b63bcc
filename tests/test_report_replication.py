"""Replication rows give pass/fail where the answer is known by construction, and n/a where the matrix
lacks the runs. The matrices are the invented fixtures of test_report_fixtures.py."""

import json
from pathlib import Path

import pandas as pd
import pytest

from ftmodes.report import replication as rep
from test_report_fixtures import base_config, build_data


def _table(tmp_path, config=None, modify=None) -> pd.DataFrame:
    return rep.replication_table(build_data(tmp_path, config, modify))


def row(table: pd.DataFrame, claim: str) -> pd.Series:
    hits = table[table["claim"] == claim]
    assert len(hits) == 1, f"{len(hits)} rows named {claim!r}"
    return hits.iloc[0]


@pytest.fixture(scope="module")
def base_table(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("base")
    return _table(tmp, base_config(tmp / "results", suctions=(20, 50)))


QP_DENSE_LOOSE = "unique critical q/p: dense = loose (narrow, Hooke)"


def test_constructed_truth_passes_everywhere(base_table):
    results = base_table["result"]
    assert set(results) <= {"pass", "n/a: the paper reports 20 kPa only"}, \
        base_table[results != "pass"][["claim", "ours", "result"]].to_string()
    for claim in [QP_DENSE_LOOSE, "wide PSD: Hooke critical e above Hertz (dense)",
                  "critical q/p rises by about 0.5 when wet (narrow, dense, s = 20 kPa)",
                  "degree of saturation Sr after wetting (narrow, loose, s = 20 kPa)",
                  "unique critical-state normal force PDF across contact models and densities (wide)",
                  "tensile directions mainly horizontal at ε_a = 2 % (dense narrow, wet, s = 20 kPa)",
                  "no particle in tension (dense narrow, dry)"]:
        assert row(base_table, claim)["result"] == "pass"


def test_second_suction_gets_its_own_rows(base_table):
    fifty = base_table[base_table["claim"].str.contains("s = 50 kPa")]
    assert len(fifty) >= 20
    assert row(base_table, "critical q/p higher when wet (narrow, dense, s = 50 kPa)")["result"] == "pass"
    sr = row(base_table, "degree of saturation Sr after wetting (narrow, dense, s = 50 kPa)")
    assert sr["result"] == "n/a: the paper reports 20 kPa only" and sr["ours"].endswith("%")


def _shift(column, amount, **where):
    def modify(desc, values):
        if all(desc.get(k) == v for k, v in where.items()):
            values[column] += amount
    return modify


@pytest.mark.parametrize("offset, expected", [(0.0, "pass"), (0.03, "pass"), (0.3, "fail"), (-0.3, "fail")])
def test_dense_loose_critical_stress_ratio(tmp_path, offset, expected):
    cfg = base_config(tmp_path / "results", wet=False)
    table = _table(tmp_path, cfg, _shift("q_p_critical", offset, psd="narrow", contact_model="hooke",
                                         density="loose"))
    r = row(table, QP_DENSE_LOOSE)
    assert r["result"] == expected
    assert r["tolerance"] == f"|Δ| ≤ {rep.CRITICAL_Q_P_ABS:g}"


def test_wide_hooke_void_ratio_must_exceed_hertz(tmp_path):
    cfg = base_config(tmp_path / "results", wet=False)
    # fixture: Hooke 0.62, Hertz 0.58; lowering Hooke by 0.05 reverses the sign
    table = _table(tmp_path, cfg, _shift("e_critical", -0.05, psd="wide", contact_model="hooke"))
    assert row(table, "wide PSD: Hooke critical e above Hertz (dense)")["result"] == "fail"
    assert row(table, "wide PSD: Hooke critical e above Hertz (loose)")["result"] == "fail"


def test_wet_increase_of_critical_stress_ratio(tmp_path):
    cfg = base_config(tmp_path / "results", dry=False)
    table = _table(tmp_path, cfg, _shift("q_p_critical", 0.3, moisture="wet", density="dense"))
    assert row(table, "critical q/p rises by about 0.5 when wet (narrow, dense, s = 20 kPa)")["result"] == "fail"
    assert row(table, "critical q/p rises by about 0.5 when wet (narrow, loose, s = 20 kPa)")["result"] == "pass"
    # still higher than dry, so the qualitative row passes
    assert row(table, "critical q/p higher when wet (narrow, dense, s = 20 kPa)")["result"] == "pass"


def test_wetting_void_ratio_change_and_saturation(tmp_path):
    cfg = base_config(tmp_path / "results", dry=False)

    def modify(desc, values):
        if desc["moisture"] == "wet" and desc["density"] == "dense":
            values["wetting_de"] = 0.05
            values["sr"] = 0.02  # the 1.7 % of Fig 13 would fail the 10 % claim
    table = _table(tmp_path, cfg, modify)
    assert row(table, "switching the bridges on leaves e unchanged (narrow, dense, s = 20 kPa)")["result"] == "fail"
    assert row(table, "switching the bridges on leaves e unchanged (narrow, loose, s = 20 kPa)")["result"] == "pass"
    assert row(table, "degree of saturation Sr after wetting (narrow, dense, s = 20 kPa)")["result"] == "fail"


def test_weak_forces_and_pdf_collapse_fail_when_broken(tmp_path):
    cfg = base_config(tmp_path / "results")

    def modify(desc, values):
        if desc["moisture"] == "wet" and desc["density"] == "loose":
            values["k_force_critical"] = 3.0  # fewer weak forces than dry (K = 1.38)
        if desc["study"] == "dry" and desc["psd"] == "wide" and desc["contact_model"] == "hertz":
            values["k_force_critical"] = 2.0  # no longer the same curve as Hooke
    table = _table(tmp_path, cfg, modify)
    weak = "more weak normal forces (F/F̄ < 0.5) wet than dry, critical state (narrow, loose, s = 20 kPa)"
    assert row(table, weak)["result"] == "fail"
    assert row(table, weak.replace("loose", "dense"))["result"] == "pass"
    collapse = "unique critical-state normal force PDF across contact models and densities"
    assert row(table, collapse + " (wide)")["result"] == "fail"
    assert row(table, collapse + " (narrow)")["result"] == "pass"
    wet_collapse = row(table, "unique critical-state normal force PDF when wet: dense = loose (narrow, s = 20 kPa)")
    assert wet_collapse["result"] == "fail"


def test_principal_direction_claims_follow_the_data(tmp_path):
    cfg = base_config(tmp_path / "results", dry=False)

    def modify(desc, values):
        if desc["moisture"] == "wet":
            values["anisotropy_peak"] = 0.3  # below dry (0.6)
        else:
            values["anisotropy_final"] = -0.2  # dry critical state horizontal
    table = _table(tmp_path, cfg, modify)
    assert row(table, "compressive anisotropy at the peak higher than dry (dense narrow, wet, s = 20 kPa)"
               )["result"] == "fail"
    assert row(table, "compressive directions mainly axial at ε_a = 30 % (dense narrow, dry)")["result"] == "fail"
    assert row(table, "compressive directions mainly axial at ε_a = 2 % (dense narrow, dry)")["result"] == "pass"


def test_k_of_eq18_against_fits(tmp_path):
    cfg = base_config(tmp_path / "results", wet=False)
    table = _table(tmp_path, cfg)
    r = row(table, "K of eq 18 matches the fitted K, normalised eq 17 (gamma), critical normal force (narrow)")
    assert r["result"] == "pass" and "1.38" in r["paper"]

    def modify(desc, values):
        if desc["psd"] == "wide":
            values["k_force_critical"] = 1.3  # 30 % above eq 18's K = 1
    table = _table(tmp_path, cfg, modify)
    r = row(table, "K of eq 18 matches the fitted K, normalised eq 17 (gamma), critical normal force (wide)")
    assert r["result"] == "fail"


def test_missing_conditions_are_not_applicable(tmp_path):
    cfg = base_config(tmp_path / "results", wet=False,
                      studies={"dry": {"psds": ["narrow"], "contact_models": ["hertz"]}, "wet": {"enabled": False}})
    table = _table(tmp_path, cfg)
    assert row(table, "wide PSD: Hooke critical e above Hertz (dense)")["result"] == rep.NOT_IN_MATRIX
    assert row(table, "critical q/p independent of contact model (narrow, dense)")["result"] == rep.NOT_IN_MATRIX
    assert row(table, "critical q/p rises by about 0.5 when wet (narrow, dense, s = 20 kPa)")["result"] == \
        rep.NOT_IN_MATRIX
    assert row(table, "void ratio after radius expansion, wide dense, Hooke")["result"] == rep.NOT_IN_MATRIX
    assert row(table, "void ratio after radius expansion, narrow dense, Hertz")["result"] == "pass"
    assert row(table, "unique critical q/p: dense = loose (narrow, Hertz)")["result"] == "pass"
    wet_rows = table[table["section"].str.startswith("4")]
    assert len(wet_rows) > 0 and set(wet_rows["result"]) == {rep.NOT_IN_MATRIX}


def test_missing_stage_json_is_reported_not_guessed(tmp_path):
    cfg = base_config(tmp_path / "results", wet=False)
    data = build_data(tmp_path, cfg)
    for path in Path(cfg["results_dir"], "samples").glob("hooke-narrow-dense-*/prepared.json"):
        path.unlink()
    table = rep.replication_table(data)
    assert row(table, "void ratio after radius expansion, narrow dense, Hooke")["result"] == \
        "n/a: void_ratio_interior in prepared.json missing"


def test_preparation_is_judged_on_the_interior_void_ratio(tmp_path):
    cfg = base_config(tmp_path / "results", wet=False)
    data = build_data(tmp_path, cfg)
    prep = row(rep.replication_table(data), "void ratio after radius expansion, narrow dense, Hooke")
    # the fixture's interior e is the paper's; its whole-cell e (0.07 looser) would fail ±0.03
    assert prep["result"] == "pass" and "whole cell 0.7" in prep["ours"]
    for path in Path(cfg["results_dir"], "samples").glob("hooke-narrow-dense-*/prepared.json"):
        path.write_text(json.dumps({"void_ratio": 0.63}))  # an old summary without the interior value
    prep = row(rep.replication_table(data), "void ratio after radius expansion, narrow dense, Hooke")
    assert prep["result"] == "n/a: void_ratio_interior in prepared.json missing"


def test_not_stationary_runs_are_named(tmp_path):
    cfg = base_config(tmp_path / "results", wet=False)

    def modify(desc, values):
        if desc["psd"] == "narrow" and desc["contact_model"] == "hooke" and desc["density"] == "loose":
            values["stationary"] = False
    table = _table(tmp_path, cfg, modify)
    assert "NOT stationary" in row(table, QP_DENSE_LOOSE)["basis"]


def test_markdown_and_csv_agree(tmp_path, base_table):
    md, csv = tmp_path / "r.md", tmp_path / "r.csv"
    rep.write_replication(base_table, md, csv)
    back = pd.read_csv(csv, keep_default_na=False)
    assert list(back.columns) == rep.COLUMNS and len(back) == len(base_table)
    text = md.read_text()
    assert text.count("\n| ") == len(base_table) + 1  # header + one line per row
    assert "Summary: pass:" in text


def test_a_second_preparation_friction_gets_its_own_preparation_row(tmp_path):
    """A wide loose Hertz sample prepared with another friction beside the paper's (config/beyond.yaml's way)
    is judged in a row of its own, from its own prepared.json; the paper's row keeps the paper's sample."""
    cfg = base_config(tmp_path / "results", wet=False,
                      preparation={"friction": {"loose": {"hertz": {"narrow": 0.9, "wide": [0.9, 0.3]}}}})
    data = build_data(tmp_path, cfg)
    samples = Path(cfg["results_dir"], "samples")
    paper_sample, other = samples / "hertz-wide-loose-seed1", samples / "hertz-wide-loose-pf0.3-seed1"
    assert (other / "prepared.json").is_file()
    for folder, interior in ((paper_sample, 0.68), (other, 0.636)):
        prepared = json.loads((folder / "prepared.json").read_text())
        (folder / "prepared.json").write_text(json.dumps({**prepared, "void_ratio_interior": interior}))
    table = rep.replication_table(data)
    paper_row = row(table, "void ratio after radius expansion, wide loose, Hertz")
    other_row = row(table, "void ratio after radius expansion, wide loose, Hertz, preparation friction 0.3 (not the paper's)")
    assert paper_row["result"] == "fail" and "0.68" in paper_row["ours"]
    assert other_row["result"] == "pass" and "0.636" in other_row["ours"]
    assert not any("preparation friction" in c for c in table["claim"] if "Hooke" in c)


def test_a_second_preparation_friction_gets_its_own_critical_state_rows(tmp_path):
    """The dense = loose claims of section 3.1 are judged once more with the loose sample of another friction
    (its own summary rows): the invented matrix gives every run of a condition one critical state, so the
    rows pass; its critical q/p moved 0.2 away from the dense run's fails them, and leaves the paper's rows."""
    cfg = base_config(tmp_path / "results", wet=False,
                      preparation={"friction": {"loose": {"hertz": {"narrow": 0.9, "wide": [0.9, 0.3]}}}})
    claim = "unique critical q/p: dense = loose (wide, Hertz{})"
    other = claim.format("; loose prepared with friction 0.3, not the paper's")
    table = rep.replication_table(build_data(tmp_path / "same", cfg))
    assert row(table, other)["result"] == "pass" and row(table, claim.format(""))["result"] == "pass"
    moved = rep.replication_table(build_data(tmp_path / "moved", cfg, _shift("q_p_critical", 0.2, prep_friction=0.3)))
    assert row(moved, other)["result"] == "fail"
    assert row(moved, claim.format(""))["result"] == "pass"
    assert not any("friction" in c for c in table["claim"] if "Hooke" in c and "critical" in c)
