"""Config validation: each kind of bad input stops with a message naming the key."""

from __future__ import annotations

import copy
import json
import re
from pathlib import Path

import pytest
import yaml

from ftmodes import config as ftconfig

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture()
def raw_config():
    return yaml.safe_load((REPO / "config" / "config.yaml").read_text())


def test_default_config_is_the_papers_matrix(raw_config):
    cfg = ftconfig.validate_config(raw_config)
    runs = ftconfig.expand_runs(cfg)
    assert len(runs) == 12
    dry = [r for r in runs if r.study == "dry"]
    wet = [r for r in runs if r.study == "wet"]
    assert len(dry) == 8 and len(wet) == 4
    assert {r.state.sample.contact_model for r in dry} == {"hooke", "hertz"}
    assert {r.state.sample.psd for r in wet} == {"narrow"}
    assert sorted(r.state.suction_kpa for r in wet if r.state.suction_kpa) == [20.0, 20.0]
    assert "hertz-narrow-dense-wet-s20kPa-p10kPa-seed1" in {r.run_id for r in runs}
    # Table 1 and section 2.5 values, filled in by the schema where the file is silent
    assert cfg["contact_models"]["hertz"] == {"youngs_modulus_pa": 7.0e10, "poisson_ratio": 0.25,
                                              "restitution": 0.2}
    assert cfg["preparation"]["friction"]["loose"] == {"hooke": 0.3, "hertz": 0.9}


def test_schema_defaults_equal_the_config_file(raw_config):
    """The schema's defaults alone reproduce the paper's config (so a minimal config is the paper)."""
    from_file = ftconfig.validate_config(raw_config)
    minimal = ftconfig.validate_config({"studies": {"dry": {}, "wet": {}}})
    for key in ("material", "contact_models", "psds", "preparation", "rve", "shear", "studies",
                "capillary", "analysis", "suctions_kpa", "seeds"):
        assert minimal[key] == from_file[key], key


def test_shared_samples_are_prepared_once(raw_config):
    cfg = ftconfig.validate_config(raw_config)
    # 8 dry-study samples; the wet study reuses the two Hertz narrow samples
    assert len(ftconfig.sample_table(cfg)) == 8
    # 8 dry-study states + 2 dry 10 kPa states + 2 wet states
    assert len(ftconfig.state_table(cfg)) == 12


def test_suctions_add_only_wet_runs(raw_config):
    cfg = ftconfig.validate_config(raw_config)
    more = copy.deepcopy(raw_config)
    more["suctions_kpa"] = [20, 50]
    cfg2 = ftconfig.validate_config(more)
    before = set(ftconfig.run_table(cfg))
    after = set(ftconfig.run_table(cfg2))
    assert before < after
    assert after - before == {"hertz-narrow-dense-wet-s50kPa-p10kPa-seed1",
                              "hertz-narrow-loose-wet-s50kPa-p10kPa-seed1"}


def test_seeds_give_replicates(raw_config):
    raw_config["seeds"] = [1, 2]
    assert len(ftconfig.expand_runs(ftconfig.validate_config(raw_config))) == 24


def test_model_seeds_replicate_one_models_dry_runs_alone(raw_config):
    before = ftconfig.validate_config(copy.deepcopy(raw_config))
    raw_config["studies"]["dry"]["model_seeds"] = {"hertz": [1, 2]}
    after = ftconfig.validate_config(raw_config)
    old, new = ftconfig.run_table(before), ftconfig.run_table(after)
    assert set(new) - set(old) == {f"hertz-{psd}-{density}-dry-sstar0.001-seed2"
                                   for psd in ("narrow", "wide") for density in ("dense", "loose")}
    # the runs there were keep their order and their parameters
    assert [r for r in new if r in old] == list(old)
    for run_id, run in old.items():
        assert json.dumps(ftconfig.shear_parameters(after, new[run_id]), sort_keys=True, default=str) == \
            json.dumps(ftconfig.shear_parameters(before, run), sort_keys=True, default=str)  # (NaN suction: as text)
    # a model's own seeds replace the top-level ones for it: Hooke at seed 2 alone
    raw_config["seeds"] = [1, 2]
    raw_config["studies"]["dry"]["model_seeds"] = {"hooke": [2]}
    runs = ftconfig.run_table(ftconfig.validate_config(raw_config))
    assert {r.state.sample.seed for r in runs.values() if r.state.sample.contact_model == "hooke"} == {2}
    assert {r.state.sample.seed for r in runs.values() if r.state.sample.contact_model == "hertz"} == {1, 2}


@pytest.mark.parametrize("edit, key", [
    (lambda c: c["studies"]["dry"].__setitem__("contact_models", ["hooke", "jkr"]), "studies.dry.contact_models[1]"),
    (lambda c: c.__setitem__("suctions_kpa", [-5]), "suctions_kpa[0]"),
    (lambda c: c.__setitem__("suctions_kpa", ["wet"]), "suctions_kpa[0]"),
    (lambda c: c.__setitem__("suctions_kpa", [0]), "suctions_kpa[0]"),
    (lambda c: c["psds"].__setitem__("narrow", {"min_ratio": 1.1, "max_ratio": 0.9}), "psds.narrow"),
    (lambda c: c["psds"].__setitem__("narrow", {"min_ratio": 1.0, "max_ratio": 1.0}), "psds.narrow"),
    (lambda c: c["studies"]["wet"].__setitem__("densities", ["medium"]), "studies.wet.densities[0]"),
    (lambda c: c.__delitem__("studies"), "studies"),
    (lambda c: c["studies"].__delitem__("wet"), "studies.wet"),
    (lambda c: c["psds"]["wide"].__delitem__("max_ratio"), "psds.wide.max_ratio"),
    (lambda c: c["material"].__setitem__("friction", "half"), "material.friction"),
    (lambda c: c.__setitem__("suction_kpa", [20]), "suction_kpa"),
    (lambda c: c["studies"]["dry"].__setitem__("psds", ["medium"]), "studies.dry.psds[0]"),
    (lambda c: c["shear"].__setitem__("snapshot_strains", [0.0, 0.4]), "shear.snapshot_strains[1]"),
    (lambda c: c["studies"]["dry"].__setitem__("model_seeds", {"hertz": [0]}), "studies.dry.model_seeds.hertz[0]"),
    (lambda c: c["studies"]["dry"].__setitem__("model_seeds", {"hertz": [2, 2]}), "studies.dry.model_seeds.hertz"),
    (lambda c: c["studies"]["dry"].update(contact_models=["hertz"], model_seeds={"hooke": [2]}),
     "studies.dry.model_seeds.hooke"),
])
def test_bad_input_names_the_key(raw_config, edit, key):
    edit(raw_config)
    with pytest.raises(ftconfig.ConfigError) as err:
        ftconfig.validate_config(raw_config)
    assert f"'{key}'" in str(err.value)


def test_numeric_strings_from_the_command_line_are_numbers(raw_config):
    raw_config["suctions_kpa"] = ["20", "50.5"]
    cfg = ftconfig.validate_config(raw_config)
    assert cfg["suctions_kpa"] == [20, 50.5]


def test_missing_config_file_names_the_file(tmp_path):
    with pytest.raises(ftconfig.ConfigError, match="nope.yaml"):
        ftconfig.load_config(tmp_path / "nope.yaml")


def test_quick_profile_is_the_same_matrix():
    quick = ftconfig.load_config(REPO / "config" / "quick.yaml")
    full = ftconfig.load_config(REPO / "config" / "config.yaml")
    assert set(ftconfig.run_table(quick)) == set(ftconfig.run_table(full))
    assert quick["rve"]["edge_diameters"] < full["rve"]["edge_diameters"]
    assert quick["results_dir"] != full["results_dir"]


def test_stage_params_ignore_other_stages_numerics():
    """Tuning the shear servo must not change the params of a preparation (Snakemake would re-run it)."""
    cfg = ftconfig.load_config(REPO / "config" / "config.yaml")
    sample = next(iter(ftconfig.sample_table(cfg).values()))
    base = ftconfig.for_stage(ftconfig.sample_parameters(cfg, sample), "prepare")
    cfg["numerics"]["shear"]["check_every"] += 1
    cfg["numerics"]["compress"]["check_every"] += 1
    tuned = ftconfig.for_stage(ftconfig.sample_parameters(cfg, sample), "prepare")
    assert tuned == base
    assert "shear" in ftconfig.for_stage(ftconfig.sample_parameters(cfg, sample), "shear")["numerics"]
    cfg["numerics"]["dt_fraction_rayleigh"] /= 2  # a shared key (the time step) does change it
    assert ftconfig.for_stage(ftconfig.sample_parameters(cfg, sample), "prepare") != base
    with pytest.raises(ftconfig.ConfigError, match="unknown stage"):
        ftconfig.for_stage(base, "sinter")


def test_config_readme_explains_every_top_and_second_level_key():
    """config/README.md names every key of the schema's first two levels (as `key` in its tables)."""
    schema = ftconfig.load_schema()["properties"]
    text = (REPO / "config" / "README.md").read_text()
    missing = []
    for key, sub in schema.items():
        if f"`{key}`" not in text:
            missing.append(key)
        entries = sub.get("properties") or (sub.get("additionalProperties") or {}).get("properties") or {}
        missing += [f"{key}.{name}" for name in entries if f"`{name}`" not in text]
    assert not missing, f"config/README.md does not explain: {missing}"


def test_schema_defaults_are_read_from_the_schema_and_a_wrong_key_is_named():
    assert ftconfig.schema_default("analysis.critical_window_strain") == 0.05
    assert ftconfig.schema_default("numerics.shear.lateral_tolerance") == 0.02
    assert ftconfig.schema_default("capillary.surface_tension_n_per_m") == 0.073
    with pytest.raises(ftconfig.ConfigError, match="analysis.no_such_key"):
        ftconfig.schema_default("analysis.no_such_key")


def test_beyond_overlay_adds_runs_and_keeps_the_papers_parameters():
    """config/beyond.yaml over config.yaml: the paper's twelve runs with their stage parameters unchanged (so
    their checkpoints and finished stages stay valid), the toroidal sweep at every suction and the exact
    bridge at 20 kPa only."""
    paper = ftconfig.load_config(REPO / "config" / "config.yaml")
    both = ftconfig.load_config(REPO / "config" / "config.yaml", REPO / "config" / "beyond.yaml")
    paper_runs, all_runs = ftconfig.run_table(paper), ftconfig.run_table(both)
    assert set(paper_runs) <= set(all_runs)
    def same(a, b):  # as the checkpoint keys see them (a dry run's suction is NaN, which != itself)
        return json.dumps(a, sort_keys=True, default=str) == json.dumps(b, sort_keys=True, default=str)

    for run_id, run in paper_runs.items():
        assert same(ftconfig.shear_parameters(both, all_runs[run_id]), ftconfig.shear_parameters(paper, run)), run_id
    for state_id, state in ftconfig.state_table(paper).items():
        if state.suction_kpa is not None:
            assert same(ftconfig.wet_parameters(both, state), ftconfig.wet_parameters(paper, state)), state_id
    for sample_id, sample in ftconfig.sample_table(paper).items():  # the paper's samples: same preparation
        assert same(ftconfig.prepare_parameters(both, ftconfig.sample_table(both)[sample_id]),
                    ftconfig.prepare_parameters(paper, sample)), sample_id
    new_runs = {i: r for i, r in all_runs.items() if i not in paper_runs}
    wet_new = {(r.state.suction_kpa, r.state.bridge_law) for r in new_runs.values() if r.state.suction_kpa is not None}
    assert wet_new == {(20.0, "exact"), (50.0, "toroidal"), (100.0, "toroidal"), (200.0, "toroidal")}
    # the wide loose Hertz and Hooke samples at the paper's density (preparation frictions 0.3, 0.1), beside the paper's
    dry_new = {i for i, r in new_runs.items() if r.state.suction_kpa is None}
    assert dry_new == {
        "hertz-wide-loose-pf0.3-dry-sstar0.001-seed1",
        "hooke-wide-loose-pf0.1-dry-sstar0.001-seed1",
    }
    assert len(all_runs) == len(paper_runs) + 2 * len(wet_new) + len(dry_new)


def test_overlay_merges_mappings_and_replaces_lists(tmp_path):
    overlay = tmp_path / "overlay.yaml"
    overlay.write_text("suctions_kpa: [30]\ncapillary: {surface_tension_n_per_m: 0.05}\n")
    cfg = ftconfig.load_config(REPO / "config" / "config.yaml", overlay)
    assert cfg["suctions_kpa"] == [30]
    assert cfg["capillary"]["surface_tension_n_per_m"] == 0.05
    assert cfg["capillary"]["contact_angle_deg"] == 0.0  # kept from config.yaml
    bad = tmp_path / "list.yaml"
    bad.write_text("- 1\n- 2\n")
    with pytest.raises(ftconfig.ConfigError, match="list.yaml is not a mapping"):
        ftconfig.load_config(REPO / "config" / "config.yaml", bad)


@pytest.mark.parametrize("capillary, suctions, key", [
    ({"model": ["toroidal", "exact"], "model_suctions_kpa": {"exact": [30]}}, [20], "capillary.model_suctions_kpa.exact[0]"),
    ({"model": "toroidal", "model_suctions_kpa": {"exact": [20]}}, [20], "capillary.model_suctions_kpa.exact"),
    ({"model": ["toroidal", "exact"], "model_suctions_kpa": {"exakt": [20]}}, [20], "capillary.model_suctions_kpa.exakt"),
    ({"model": ["toroidal", "exact"], "model_suctions_kpa": {"exact": [-20]}}, [20], "capillary.model_suctions_kpa.exact[0]"),
    ({"model": ["toroidal", "exact"]}, [20, -5], "suctions_kpa[1]"),
    ({"model": ["toroidal", "exact"]}, [20, 20], "suctions_kpa"),
    ({"model": ["toroidal", "young-laplace"]}, [20], "capillary.model"),
])
def test_bad_bridge_law_restrictions_name_the_key(raw_config, capillary, suctions, key):
    raw = copy.deepcopy(raw_config)
    raw["capillary"].update(capillary)
    raw["suctions_kpa"] = suctions
    with pytest.raises(ftconfig.ConfigError, match=re.escape(f"'{key}'")):
        ftconfig.validate_config(raw)


# ------------------------------------------------------------------------------------------- names


@pytest.mark.parametrize("bad_name", ["x\nshell touch /tmp/p", "../../x", "Narrow", "wide-psd", "a b", "", "1st",
                                      "n" * 41])
def test_a_psd_name_that_could_escape_is_refused_naming_the_key(raw_config, bad_name):
    """A PSD's name becomes part of ids, of paths under results_dir and of LIGGGHTS input: outside the one
    pattern (lower-case letters, digits, _, a letter first) it is refused before any planning."""
    raw_config["psds"][bad_name] = {"min_ratio": 0.9, "max_ratio": 1.1}
    with pytest.raises(ftconfig.ConfigError) as err:
        ftconfig.validate_config(raw_config)
    assert "config key 'psds'" in str(err.value)
    assert repr(bad_name) in str(err.value) and "not a valid name" in str(err.value)


@pytest.mark.parametrize("bad_name", ["x\nshell touch /tmp/p", "../../x"])
@pytest.mark.parametrize("study", ["dry", "wet"])
def test_a_study_naming_a_bad_psd_is_refused_naming_the_item(raw_config, bad_name, study):
    raw_config["studies"][study]["psds"] = ["narrow", bad_name]
    with pytest.raises(ftconfig.ConfigError) as err:
        ftconfig.validate_config(raw_config)
    assert f"config key 'studies.{study}.psds[1]'" in str(err.value) and repr(bad_name) in str(err.value)


def test_a_solid_fraction_guess_keyed_by_a_bad_name_is_refused(raw_config):
    raw_config.setdefault("numerics", {}).setdefault("prep", {})["solid_fraction_guess"] = {
        "dense": 0.6, "../loose": 0.57}
    with pytest.raises(ftconfig.ConfigError) as err:
        ftconfig.validate_config(raw_config)
    assert "config key 'numerics.prep.solid_fraction_guess'" in str(err.value) and "'../loose'" in str(err.value)


def test_every_name_key_of_the_schema_uses_the_one_pattern():
    """Each map of names in the schema (psds, solid_fraction_guess) and each list of PSD names checks its
    names against $defs.name, and that pattern is the one config/README.md documents."""
    schema = ftconfig.load_schema()
    props = schema["properties"]
    ref = {"$ref": "#/$defs/name"}
    assert props["psds"]["propertyNames"] == ref
    assert props["numerics"]["properties"]["prep"]["properties"]["solid_fraction_guess"]["propertyNames"] == ref
    for study in ("dry", "wet"):
        assert props["studies"]["properties"][study]["properties"]["psds"]["items"] == ref
    assert f"`{ftconfig.name_pattern()}`" in (REPO / "config" / "README.md").read_text()


#: the shipped overlays and the config each is laid over (config/README.md)
OVERLAY_BASES = {"beyond.yaml": "config.yaml", "friction-scan.yaml": "config.yaml", "quick-bridge-law.yaml": "quick.yaml"}


@pytest.mark.parametrize("path", sorted((REPO / "config").glob("*.yaml")), ids=lambda p: p.name)
def test_every_shipped_config_validates(path):
    base = OVERLAY_BASES.get(path.name)
    cfg = ftconfig.load_config(*([REPO / "config" / base] if base else []), path)
    assert ftconfig.expand_runs(cfg)


def test_a_good_new_psd_name_is_planned(raw_config):
    raw_config["psds"]["medium_2"] = {"min_ratio": 0.7, "max_ratio": 1.3}
    raw_config["studies"]["dry"]["psds"] = ["narrow", "medium_2"]
    cfg = ftconfig.validate_config(raw_config)
    assert any(r.run_id.startswith("hooke-medium_2-dense-dry-") for r in ftconfig.expand_runs(cfg))
