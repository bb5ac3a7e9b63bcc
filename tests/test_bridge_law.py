"""capillary.model, the bridge law of the wet runs: toroidal (the paper's, what a config without the key
runs) or exact, or both. Adding the exact law must leave every toroidal run exactly as it was: its id, its
params (which Snakemake compares and the shear's checkpoint key hashes) and its rendered inputs
(tests/test_golden_inputs.py renders the default configs byte for byte)."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest
import yaml

from ftmodes import config as ftconfig
from ftmodes import layout
from ftmodes.protocol import capillary_inputs

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture()
def raw_config():
    return yaml.safe_load((REPO / "config" / "config.yaml").read_text())


def same(a, b) -> bool:
    """Equal as the checkpoint key sees them (json; NaN suctions of dry runs compare equal there)."""
    return json.dumps(a, sort_keys=True, default=str) == json.dumps(b, sort_keys=True, default=str)


def with_laws(raw, laws):
    raw = copy.deepcopy(raw)
    raw["capillary"]["model"] = laws
    return ftconfig.validate_config(raw)


def test_a_config_without_the_key_is_the_papers_and_gains_no_default(raw_config):
    cfg = ftconfig.validate_config(raw_config)
    assert "model" not in cfg["capillary"]
    assert ftconfig.bridge_laws(cfg) == ["toroidal"]
    assert ftconfig.validate_config({**raw_config, "capillary": {**raw_config["capillary"], "model": "toroidal"}}) \
        ["capillary"]["model"] == "toroidal"


@pytest.mark.parametrize("laws", ["toroidal", ["toroidal"], ["toroidal", "exact"], ["exact", "toroidal"]])
def test_toroidal_runs_keep_ids_params_and_inputs(raw_config, laws):
    base = ftconfig.validate_config(raw_config)
    both = with_laws(raw_config, laws)
    base_runs, runs = ftconfig.run_table(base), ftconfig.run_table(both)
    assert set(base_runs) <= set(runs)
    for rid, run in base_runs.items():
        assert same(ftconfig.shear_parameters(both, runs[rid]), ftconfig.shear_parameters(base, run)), rid
        assert same(ftconfig.run_description(both, runs[rid]), ftconfig.run_description(base, run)), rid
        assert ftconfig.shear_start_restart("r", runs[rid]) == ftconfig.shear_start_restart("r", run)
    base_states, states = ftconfig.state_table(base), ftconfig.state_table(both)
    for sid, state in base_states.items():
        if state.suction_kpa is not None:
            assert same(ftconfig.wet_parameters(both, states[sid]), ftconfig.wet_parameters(base, state)), sid
    assert set(ftconfig.compressed_table(both)) == set(ftconfig.compressed_table(base))


def test_exact_runs_say_so_and_start_from_the_same_compressed_states(raw_config):
    cfg = with_laws(raw_config, ["toroidal", "exact"])
    runs = ftconfig.run_table(cfg)
    exact = {rid: r for rid, r in runs.items() if r.state.bridge_law == "exact"}
    assert sorted(exact) == ["hertz-narrow-dense-wet-s20kPa-exact-p10kPa-seed1",
                             "hertz-narrow-loose-wet-s20kPa-exact-p10kPa-seed1"]
    assert len(runs) == 14
    for rid, run in exact.items():
        twin = runs[rid.replace("-exact", "")]
        assert run.state.compressed_id == twin.state.compressed_id
        assert run.state.state_id == twin.state.state_id + "-exact"
        params = ftconfig.shear_parameters(cfg, run)
        assert params["capillary"]["model"] == "exact" and params["run"]["capillary_model"] == "exact"
        assert ftconfig.wet_parameters(cfg, run.state)["capillary"]["model"] == "exact"
        assert str(ftconfig.shear_start_restart("r", run)) == layout.wetted_restart("r", run.state.state_id)
    # the exact law alone: only exact wet runs (and the dry references)
    alone = ftconfig.run_table(with_laws(raw_config, "exact"))
    assert {r.state.bridge_law for r in alone.values() if r.state.suction_kpa} == {"exact"}


@pytest.mark.parametrize("laws,key", [("torodial", "capillary.model"), ([], "capillary.model"),
                                      (["exact", "exact"], "capillary.model"), (3, "capillary.model")])
def test_bad_law_names_the_key(raw_config, laws, key):
    with pytest.raises(ftconfig.ConfigError, match=key.replace(".", r"\.")):
        with_laws(raw_config, laws)


def test_exact_law_needs_a_contact_angle_below_90(raw_config):
    raw = copy.deepcopy(raw_config)
    raw["capillary"].update(model="exact", contact_angle_deg=90)
    with pytest.raises(ftconfig.ConfigError, match=r"capillary\.model.*contact_angle_deg"):
        ftconfig.validate_config(raw)


def test_exact_stage_renders_the_exact_model_with_its_table_and_key(raw_config, monkeypatch, tmp_path):
    cfg = with_laws(raw_config, ["toroidal", "exact"])
    states = ftconfig.state_table(cfg)
    table = tmp_path / "exact.table"
    monkeypatch.setattr(capillary_inputs, "exact_table_of", lambda params: (table, "00112233aabbccdd"))
    exact = capillary_inputs.cohesion_values(ftconfig.wet_parameters(cfg, states["hertz-narrow-dense-seed1-p10kPa-s20kPa-exact"]), 6)
    toroidal = capillary_inputs.cohesion_values(ftconfig.wet_parameters(cfg, states["hertz-narrow-dense-seed1-p10kPa-s20kPa"]), 6)
    assert exact["cohesion"] == "capillary/exact" and toroidal["cohesion"] == "capillary/toroidal"
    assert f"variable        capillaryExactTable string {table}" in exact["cohesion_fixes"]
    assert "variable        capillaryExactTableKey string 00112233aabbccdd" in exact["cohesion_fixes"]
    assert "capillaryExact" not in toroidal["cohesion_fixes"]
    # the table's key is part of an exact shear's checkpoint key
    from ftmodes.protocol import checkpoint

    restart = tmp_path / "state.restart"
    restart.write_bytes(b"state")
    run = ftconfig.run_table(cfg)["hertz-narrow-dense-wet-s20kPa-exact-p10kPa-seed1"]
    params = ftconfig.shear_parameters(cfg, run)
    first = checkpoint.checkpoint_key(params, restart, wet=True)
    monkeypatch.setattr(capillary_inputs, "exact_table_of", lambda params: (table, "ffffffffffffffff"))
    assert checkpoint.checkpoint_key(params, restart, wet=True) != first


def test_quick_comparison_config_runs_both_laws_on_three_seeds():
    """config/quick-bridge-law.yaml (on top of config/quick.yaml): the wet study only, dry references and
    s = 20 kPa with each law, seeds 1-3 (the issue's quick-size comparison)."""
    raw = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
    for name in ("quick.yaml", "quick-bridge-law.yaml"):   # Snakemake merges config files key by key
        extra = yaml.safe_load((REPO / "config" / name).read_text())
        for key, value in extra.items():
            raw[key] = {**raw[key], **value} if isinstance(value, dict) and isinstance(raw.get(key), dict) else value
    runs = ftconfig.run_table(ftconfig.validate_config(raw)).values()
    assert len(runs) == 18 and {r.study for r in runs} == {"wet"}
    laws = {(r.state.sample.density, r.state.bridge_law) for r in runs if r.state.suction_kpa == 20.0}
    assert laws == {(d, law) for d in ("dense", "loose") for law in ("toroidal", "exact")}
    assert {r.state.sample.seed for r in runs} == {1, 2, 3}
