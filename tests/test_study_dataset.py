"""The study dataset (ftmodes.study, results/study.nc) on files the real conversion, analysis and aggregate
made from synthetic LIGGGHTS-format output (ftmodes.io.synthetic): checked against summary.csv and against
one run's own macro.nc and analysis.nc, and the examples of docs/study-dataset.md run as written."""

from __future__ import annotations

import json
import math
import re
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import xarray as xr

import ftmodes
from ftmodes import config as ftconfig
from ftmodes import layout, study
from ftmodes.analysis import aggregate
from ftmodes.analysis import run as analysis_run
from ftmodes.io import convert, synthetic

REPO = Path(__file__).resolve().parents[1]
DOC = REPO / "docs" / "study-dataset.md"


def _run_config(cfg, run):
    """A run's configuration as the workflow stores it, with the synthetic dumps' contact law (Hooke)."""
    params = {**ftconfig.sample_parameters(cfg, run.state.sample), "contact_model": "hooke",
              "contact": cfg["contact_models"]["hooke"]}
    if run.state.suction_kpa is not None:
        params.update(suction_kpa=run.state.suction_kpa, capillary=cfg["capillary"])
    return params


def _inputs(results: Path, run_ids) -> dict:
    """The study_dataset rule's inputs (workflow/rules/analysis.smk) for these runs."""
    return {"summary_csv": results / "summary.csv", "pdfs": results / "aggregate" / "pdfs.nc",
            "macros": [layout.run_file(results, r, "macro.nc") for r in run_ids],
            "analyses": [layout.run_file(results, r, "analysis.nc") for r in run_ids],
            "shear_indexes": [layout.shear_snapshots(results, r) for r in run_ids]}


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> Path:
    """A three-run matrix (the dry study's run; the wet study's dry and 20 kPa runs at one σ3) and its
    study.nc, built as the workflow builds them."""
    results = tmp_path_factory.mktemp("study") / "results"
    cfg = ftconfig.validate_config({
        "results_dir": str(results), "suctions_kpa": [20],
        "shear": {"target_axial_strain": 0.1, "snapshot_strains": [0.0, 0.02, 0.05, 0.1]},
        "studies": {"dry": {"psds": ["narrow"], "densities": ["dense"], "contact_models": ["hertz"]},
                    "wet": {"densities": ["dense"]},
                    "retention": {"enabled": True, "suctions_kpa": [20, 50, 100], "models": ["toroidal", "exact"]}},
        # the synthetic cubes are 5 d̄ wide: a 1 d̄ wall band leaves an interior
        "analysis": {"interior_margin_diameters": 1.0, "bootstrap_replicates": 20}})
    runs = ftconfig.expand_runs(cfg)
    for k, run in enumerate(runs):
        d = run.describe()
        folder = Path(layout.run_dir(results, d["run_id"]))
        # macro series of different lengths: the ragged layout must cut each run out where it lies
        synthetic.make_shear_output(folder / "shear", wet=d["moisture"] == "wet", n_side=5, seed=k,
                                    macro_rows=150 + 60 * k)
        convert.convert_run(folder / "shear" / "macro.txt", folder / "shear" / "snapshots.json",
                            {**d, "config": json.dumps(_run_config(cfg, run))}, folder / "macro.nc",
                            folder / "contacts.nc", folder / "particles.nc")
        analysis_run.analyse_run(folder / "macro.nc", folder / "contacts.nc", folder / "particles.nc",
                                 cfg["analysis"], cfg["psds"][d["psd"]], folder / "analysis.nc")
    run_ids = [r.run_id for r in runs]
    inputs = _inputs(results, run_ids)
    aggregate.aggregate(inputs["analyses"], inputs["macros"], [r.describe() for r in runs], cfg["analysis"],
                        inputs["summary_csv"], results / "summary_by_condition.csv", inputs["pdfs"],
                        inputs["shear_indexes"])
    study.build_study(**inputs, out=layout.study_dataset(results), config=ftconfig.workflow_params(cfg),
                      **_retention_inputs(results, cfg))
    return results


def _retention_summary(suction_kpa: float, law: str) -> dict:
    """A retention summary (ftmodes.protocol.retention's keys) on S_r = 0.1 (s / 20 kPa)^-1.3, the exact law's
    water 10 % above the toroidal's, menisci meeting at 20 kPa only."""
    saturation = 0.1 * (suction_kpa / 20.0) ** -1.3 * (1.1 if law == "exact" else 1.0)
    return {"bridge_law": law, "suction_kpa": suction_kpa, "n_particles": 1000, "n_bridges": 3000,
            "n_bridges_dumped": 3000, "n_touching": 2500, "bridges_per_particle": 6.0,
            "degree_of_saturation": saturation, "water_volume_m3": saturation * 1e-12,
            "water_volume_table_m3": saturation * 1e-12, "mean_bridge_volume_m3": saturation * 1e-12 / 3000,
            "filling_angle_mean_rad": 0.5 * (suction_kpa / 20.0) ** -0.5, "overlap_particles": 990 if suction_kpa == 20 else 0,
            "overlap_share": 0.99 if suction_kpa == 20 else 0.0, "overlap_pairs": 4000 if suction_kpa == 20 else 0,
            "void_ratio": 0.8, "void_ratio_change": -1e-4, "coordination_number": 4.5}


def _retention_inputs(results: Path, cfg: dict) -> dict:
    """The study_dataset rule's retention inputs: a summary per retention state, written as rule
    retention_state does, and the states' descriptions (workflow/rules/common.smk retention_descriptions)."""
    summaries, states = [], {}
    for state in ftconfig.retention_states(cfg):
        path = Path(layout.retention_summary(results, state.state_id))
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(_retention_summary(state.suction_kpa, state.bridge_law)))
        summaries.append(path)
        states[state.state_id] = {**ftconfig.describe_state(state), "prep_friction": state.sample.prep_friction}
    return {"retention_summaries": summaries, "retention_states": states}


def _same(a, b) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    if a.dtype.kind in "fc" or b.dtype.kind in "fc":
        return a.shape == b.shape and bool(np.array_equal(a.astype(float), b.astype(float), equal_nan=True))
    return bool(np.array_equal(a, b))


def test_conditions_and_summary_match_summary_csv(results):
    summary = pd.read_csv(results / "summary.csv")
    tree = ftmodes.open_study(results)
    table = tree["summary"].to_dataset()
    assert list(table["run"].values) == list(summary["run_id"])
    assert len(summary) == 3
    for column in summary.columns:
        if column == "run_id":
            continue
        if column in aggregate.RUN_COLUMNS:  # the conditions: coordinates on run, in every group
            ours = table[column].values
            assert column in tree["distributions"].to_dataset().coords
            if column == "capillary_model":
                assert list(ours) == list(summary[column].fillna("")), column
                continue
        else:
            ours = table[column].values
        assert _same(ours, summary[column].to_numpy()), column
    assert set(table.data_vars) == set(summary.columns) - set(aggregate.RUN_COLUMNS)
    # σ3 or σ* by name, and the σ3 each shear held
    dry_study = table.sel(run=summary.loc[summary.study == "dry", "run_id"].item())
    assert dry_study.sigma_star.item() == dry_study.stress_value.item() and math.isnan(dry_study.sigma3_kpa.item())
    wet = table.sel(run="hertz-narrow-dense-wet-s20kPa-p10kPa-seed1")
    assert wet.sigma3_kpa.item() == 10 and wet.suction_kpa.item() == 20 and wet.moisture.item() == "wet"
    shear_index = json.loads(Path(layout.shear_snapshots(results, wet.run.item())).read_text())
    assert wet.sigma3_target_pa.item() == shear_index["sigma3_target_pa"]


def test_one_run_matches_its_own_files(results):
    tree = ftmodes.open_study(results)
    run_id = "hertz-narrow-dense-wet-s20kPa-p10kPa-seed1"
    with xr.open_dataset(layout.run_file(results, run_id, "macro.nc")) as macro:
        series = study.macro_series(tree, run_id)
        assert set(series.variables) == set(macro.variables)
        for name, variable in macro.variables.items():
            assert _same(series[name].values, variable.values), name
            assert series[name].attrs.get("units") == variable.attrs.get("units"), name
            assert series[name].attrs.get("description") == variable.attrs.get("description"), name
    with xr.open_dataset(layout.run_file(results, run_id, "analysis.nc")) as analysis:
        found = set()
        for node in tree.subtree:
            group = node.to_dataset()
            if "run" not in group.dims:
                continue
            for name in analysis.data_vars:
                if name not in group.data_vars or node.name in ("summary", "macro", study.RETENTION_GROUP):
                    continue
                found.add(name)
                mine = group[name]
                if name.startswith("critical_samples_"):
                    quantity = name.removeprefix("critical_samples_")
                    assert _same(study.critical_samples(tree, run_id, quantity), analysis[name].values), name
                else:
                    assert _same(mine.sel(run=run_id).transpose(*analysis[name].dims).values,
                                 analysis[name].values), name
                assert mine.attrs["units"] == analysis[name].attrs["units"], name
                assert mine.attrs["description"] == analysis[name].attrs["description"], name
        assert found == set(analysis.data_vars)  # every variable of analysis.nc is in the dataset
        # a coordinate keeps each run's values (with the run dimension where the runs' values differ)
        for name, coord in analysis.coords.items():
            mine = next(node.to_dataset()[name] for node in tree.subtree if name in node.to_dataset().coords)
            assert _same(mine.sel(run=run_id) if "run" in mine.dims else mine, coord), name
    with xr.open_dataset(results / "aggregate" / "pdfs.nc") as pdfs:
        assert _same(tree["distributions"].to_dataset().ks_distance.values, pdfs.ks_distance.values)


def test_the_macro_series_are_a_cf_contiguous_ragged_array(results):
    """Read with nothing but netCDF4 and CF's rule: run k is the row_size[k] rows after those of runs < k."""
    netCDF4 = pytest.importorskip("netCDF4")
    with netCDF4.Dataset(layout.study_dataset(results)) as nc:
        group = nc.groups["macro"]
        counts = group["row_size"]
        assert counts.sample_dimension == "row" and counts.dimensions == ("run",)
        runs = list(nc["run"][:])
        sizes = counts[:]
        start = int(np.sum(sizes[:2]))
        rows = slice(start, start + int(sizes[2]))
        with xr.open_dataset(layout.run_file(results, runs[2], "macro.nc")) as macro:
            assert np.array_equal(group["stress_ratio"][rows], macro.stress_ratio.values)
            assert np.array_equal(group["step"][rows], macro.step.values)


def test_every_variable_has_units_and_a_description(results):
    tree = ftmodes.open_study(results)
    for node in tree.subtree:
        for name, variable in node.to_dataset(inherit=False).data_vars.items():
            assert variable.attrs.get("units") is not None, (node.path, name)
            assert variable.attrs.get("description"), (node.path, name)
            assert "(docs/analysis.md)" not in variable.attrs["description"], (node.path, name, "no source found")
    summary = tree["summary"].to_dataset()
    assert summary.K_gamma_ft_initial.attrs["description"].endswith("(state initial, quantity tangential_force)")
    assert summary.core_hours.attrs["units"] == "h"


def _doc_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)


def test_the_documented_examples_run_as_written(results, monkeypatch):
    import matplotlib

    matplotlib.use("Agg")
    blocks = _doc_blocks()
    assert len(blocks) >= 4
    monkeypatch.chdir(results.parent)  # the examples open "results"
    namespace: dict = {}
    for block in blocks:
        exec(compile(block, str(DOC), "exec"), namespace)
    summary = pd.read_csv(results / "summary.csv")
    # q/p at the critical state by suction, from summary.csv by pandas
    wet_study = summary[summary.study == "wet"]
    expected = wet_study.groupby(wet_study.suction_kpa.fillna(0)).q_p_critical.mean()
    q_p = namespace["q_p_by_suction"]
    assert list(q_p["suction_kpa"].values) == [0.0, 20.0]
    assert np.allclose(q_p.values, expected.loc[q_p["suction_kpa"].values].values, rtol=1e-12)
    # the weak-force share (f < mean) from the PDF, against each run's own sample counted
    weak = namespace["weak_share"]
    for run_id in summary.run_id:
        with xr.open_dataset(layout.run_file(results, run_id, "analysis.nc")) as analysis:
            sample = analysis.critical_samples_normal_force.values
            assert weak.sel(run=run_id).item() == pytest.approx(np.mean(sample < 1), abs=1e-12), run_id
    dry_wet = namespace["weak_share_dry_wet"]
    for moisture in ("dry", "wet"):
        ids = wet_study.loc[wet_study.moisture == moisture, "run_id"]
        assert dry_wet.sel(moisture=moisture).item() == pytest.approx(weak.sel(run=list(ids)).mean().item())
    # P(θ) at the critical state, each run's own density of its last direction snapshot
    p_theta = namespace["p_theta_cs"]
    for run_id in summary.run_id:
        with xr.open_dataset(layout.run_file(results, run_id, "analysis.nc")) as analysis:
            critical = int(np.flatnonzero(analysis.direction_role.values == "critical")[0])
            assert _same(p_theta.sel(run=run_id).values, analysis.p_theta.isel(direction_strain=critical)
                         .sel(sign="compressive").values), run_id
    # the retention curve: the dense toroidal states' S_r by suction, and where each law is pendular
    states = [json.loads(p.read_text()) for p in sorted((results / "retention").glob("*.json"))]
    toroidal = sorted((r["suction_kpa"], r["degree_of_saturation"]) for r in states if r["bridge_law"] == "toroidal")
    s_r = namespace["s_r"]
    assert list(s_r["suction_kpa"].values) == [s for s, _ in toroidal]
    assert np.allclose(s_r.values, [v for _, v in toroidal], rtol=1e-12)
    pendular_from = namespace["pendular_from"]
    assert dict(zip(pendular_from["capillary_model"].values, pendular_from.values)) == {"exact": 50.0, "toroidal": 50.0}
    # q/p against axial strain: one line per run of the wet study, each its macro.nc
    lines = namespace["ax"].get_lines()
    assert len(lines) == len(wet_study)
    for line, run_id in zip(lines, wet_study.run_id):
        with xr.open_dataset(layout.run_file(results, run_id, "macro.nc")) as macro:
            assert np.array_equal(line.get_xdata(), macro.axial_strain.values)
            assert np.array_equal(line.get_ydata(), macro.stress_ratio.values)


def test_new_per_run_variables_flow_in_without_a_change(results, tmp_path):
    """A new analysis.nc variable (on a new dimension, or a scalar) and a new summary.csv column named after
    it reach the dataset, with their units and description."""
    copy = tmp_path / "results"
    shutil.copytree(results, copy)
    summary = pd.read_csv(copy / "summary.csv")
    for k, run_id in enumerate(summary.run_id):
        path = Path(layout.run_file(copy, run_id, "analysis.nc"))
        with xr.open_dataset(path) as ds:
            ds = ds.load()
        ds["weak_network_share"] = ((), 0.6 + k / 100, {"units": "1", "description": "share of the weak network"})
        ds["chain_length_pdf"] = (("chain_length",), np.arange(4.0) + k,
                                  {"units": "1", "description": "force-chain length density"})
        ds = ds.assign_coords(chain_length=("chain_length", np.arange(1, 5)))
        path.unlink()
        ds.to_netcdf(path)
    summary = pd.concat([summary, pd.DataFrame({"weak_network_share": 0.6 + np.arange(len(summary)) / 100})],
                        axis=1)
    summary.to_csv(copy / "summary.csv", index=False)
    tree = study.build_study(**_inputs(copy, list(summary.run_id)), out=copy / "study.nc")
    assert np.allclose(tree["summary"].to_dataset().weak_network_share, summary.weak_network_share)
    assert tree["summary"].to_dataset().weak_network_share.attrs["description"] == "share of the weak network"
    assert np.allclose(tree["scalars"].to_dataset().weak_network_share, summary.weak_network_share)
    chains = tree[study.OTHER_GROUP].to_dataset().chain_length_pdf
    assert chains.dims == ("run", "chain_length") and chains.sel(run=summary.run_id[2]).values.tolist() == [2, 3, 4, 5]


def test_runs_that_do_not_fit_together_are_named(results, tmp_path):
    summary = pd.read_csv(results / "summary.csv")
    inputs = _inputs(results, list(summary.run_id))
    inputs["analyses"] = inputs["analyses"][:-1]
    with pytest.raises(study.StudyDatasetError, match=f"no analysis.nc for .*{summary.run_id.iloc[-1]}"):
        study.build_study(**inputs, out=tmp_path / "study.nc")
    assert not (tmp_path / "study.nc").exists()


def test_open_study_without_the_dataset_says_how_to_build_it(tmp_path):
    with pytest.raises(FileNotFoundError, match="make report"):
        ftmodes.open_study(tmp_path)


def test_the_retention_curve_is_a_group_of_its_states(results):
    """Each retention state's summary on dimension state, its conditions as coordinates from its description,
    with units and the pendular limit; the runs' groups do not see it."""
    cfg = ftconfig.load_config("config/config.yaml")
    retention = ftmodes.open_study(results)[study.RETENTION_GROUP].to_dataset()
    states = {p.stem: json.loads(p.read_text()) for p in sorted((results / "retention").glob("*.json"))}
    assert set(retention.state.values) == set(states) and len(states) == 6
    for state_id, summary in states.items():
        one = retention.sel(state=state_id)
        assert one.suction_kpa.item() == summary["suction_kpa"] and one.capillary_model.item() == summary["bridge_law"]
        assert one.degree_of_saturation.item() == summary["degree_of_saturation"]
        assert one.n_bridges.item() == summary["n_bridges"] and one.n_bridges.dtype == np.int64
        assert one.overlap_share.item() == summary["overlap_share"]
        assert (one.contact_model.item(), one.psd.item(), one.density.item(), one.seed.item()) == (
            "hertz", "narrow", "dense", 1)
        assert one.sigma3_kpa.item() == 10.0
        assert one.prep_friction.item() == cfg["preparation"]["friction"]["dense"]["hertz"]
    assert retention.overlap_share.attrs["overlap_share_limit"] == 0.05
    assert retention.suction_kpa.attrs["units"] == "kPa" and retention.water_volume_m3.attrs["units"] == "m3"
    # the root's run index reaches every group; none of the retention group's own variables is on it
    own = ftmodes.open_study(results)[study.RETENTION_GROUP].to_dataset(inherit=False)
    assert all(variable.dims == ("state",) for variable in own.variables.values())


def test_a_retention_summary_of_another_suction_or_state_is_named(results, tmp_path):
    summary = pd.read_csv(results / "summary.csv")
    cfg = {"studies": {"retention": {"overlap_share_limit": 0.05}}}
    paths = sorted((results / "retention").glob("*.json"))
    states = {p.stem: {"suction_kpa": float(json.loads(p.read_text())["suction_kpa"])} for p in paths}
    wrong = dict(states)
    wrong[paths[0].stem] = {"suction_kpa": 999.0}
    with pytest.raises(study.StudyDatasetError, match=f"{paths[0].name}: suction .* not the 999.0 kPa"):
        study.build_study(**_inputs(results, list(summary.run_id)), out=tmp_path / "a.nc", config=cfg,
                          retention_summaries=paths, retention_states=wrong)
    with pytest.raises(study.StudyDatasetError, match=f"not the config's: {paths[0].stem}"):
        study.build_study(**_inputs(results, list(summary.run_id)), out=tmp_path / "b.nc", config=cfg,
                          retention_summaries=paths, retention_states={k: v for k, v in states.items() if k != paths[0].stem})
    assert not (tmp_path / "a.nc").exists() and not (tmp_path / "b.nc").exists()
