"""TEST FIXTURES ONLY: a small synthetic run matrix with exactly the data-contract structures.

Every number here is invented (shapes chosen to mimic the paper so that the known answers of the
replication rows are clear); nothing from this file is ever a result. ``build_matrix`` writes, under
``tmp_path/results``: runs/<run_id>/{macro,analysis}.nc, summary.csv, summary_by_condition.csv,
aggregate/pdfs.nc, samples/<id>/prepared.json, states/<id>/{compressed,wetted}.json, and returns the
``inputs``/``outputs``/``runs``/``config`` that the ``report`` rule hands to ``build_report``.
"""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pandas as pd
import xarray as xr
from scipy import special, stats

from ftmodes import config as ftconfig
from ftmodes.report.data import ReportData, RunData
from ftmodes.analysis.fits import k_eq18
from ftmodes.report.distributions import ks_distance_binned

PAPER_PREP = {("narrow", "dense"): 0.63, ("narrow", "loose"): 0.73, ("wide", "dense"): 0.54,
              ("wide", "loose"): 0.63}


def base_config(results_dir: Path, suctions=(20,), dry=True, wet=True, seeds=(1,), **overrides) -> dict:
    raw = {"suctions_kpa": list(suctions), "seeds": list(seeds), "results_dir": str(results_dir),
           "shear": {"target_axial_strain": 0.30, "snapshot_strains": [0.0, 0.02, 0.10, 0.30]},
           "studies": {"dry": {"enabled": dry}, "wet": {"enabled": wet}}}
    raw.update(overrides)
    return ftconfig.validate_config(raw)


def synthetic_values(desc: dict) -> dict[str, Any]:
    """Invented, paper-like values of one run (the 'truth' the replication rows are tested against)."""
    wet = desc["moisture"] == "wet"
    suction = desc["suction_kpa"] if wet else 0.0
    psd, model, density = desc["psd"], desc["contact_model"], desc["density"]
    k = 1.5 * (2 / 3) ** (0.2 if psd == "narrow" else 1.0)
    qp_crit = (0.90 if psd == "narrow" else 0.85) + (0.5 * math.sqrt(suction / 20.0) if wet else 0.0)
    e_crit = 0.70 if psd == "narrow" else (0.62 if model == "hooke" else 0.58)
    if wet:
        e_crit += 0.08 * math.sqrt(suction / 20.0)
    return {
        "e_prep": PAPER_PREP.get((psd, density), 0.6),
        "q_p_critical": qp_crit,
        "q_p_peak": qp_crit + (0.3 if density == "dense" else 0.0),
        "e_critical": e_crit,
        "k": k,
        "k_force_critical": k * (0.75 if wet else 1.0),  # wet: more weak forces
        "k_tangential_critical": k * (0.6 if wet else 1.0),
        "k_overlap_critical": 2.0 if model == "hooke" else 3.0,  # Hertz: fewer small overlaps
        "sd_initial": (0.25 if density == "dense" else 0.35) + (0.15 if model == "hertz" else 0.0)
        + (0.15 if wet else 0.0),
        "sr": 0.10 * (suction / 20.0) ** 0.3 if wet else math.nan,
        "anisotropy_peak": 0.9 if wet else 0.6,
        "anisotropy_final": 0.4,
        "tensile": wet,
        "stationary": True,
        # the critical window's relative drifts (inside the stationarity tolerances 5 % and 1 %)
        "q_p_drift": 0.004, "e_drift": -0.002,
    }


def _macro(desc, values, target, p0=1e4, n=241) -> xr.Dataset:
    strain = np.linspace(0.0, target, n)
    crit, peak = values["q_p_critical"], values["q_p_peak"]
    rise = 1.0 - np.exp(-strain / 0.004)
    qp = np.where(strain < 0.02, peak * rise, crit + (peak - crit) * np.exp(-(strain - 0.02) / 0.03))
    qp = np.where(strain < 0.02, qp, qp * rise)
    e0 = values["e_prep"] - 0.005
    ev_end = (e0 - values["e_critical"]) / (1.0 + e0)  # e = e0 − (1 + e0) ε_v
    ev = ev_end * (1.0 - np.exp(-strain / 0.04)) / (1.0 - math.exp(-target / 0.04))
    void = e0 - (1.0 + e0) * ev
    sigma3 = np.full(n, p0)
    q = qp * p0 / (1.0 - qp / 3.0)
    p = sigma3 + q / 3.0
    data = {"axial_strain": strain, "volumetric_strain": ev, "sigma1": sigma3 + q, "sigma2": sigma3,
            "sigma3": sigma3, "p": p, "q": q, "stress_ratio": qp, "void_ratio": void,
            "ufr": np.full(n, 0.005), "coordination_number": np.full(n, 4.5),
            # the lateral walls' interval means within ±1 % of σ3 (Fig 16)
            "sigma2_interval_mean": sigma3 * (1.0 + 0.01 * np.sin(40 * strain)),
            "sigma3_interval_mean": sigma3 * (1.0 - 0.005 * np.cos(40 * strain))}
    if desc["moisture"] == "wet":
        data["degree_of_saturation"] = np.full(n, values["sr"])
        data["n_bridges"] = np.full(n, 3000.0)
    ds = xr.Dataset({k: ("step", v) for k, v in data.items()}, coords={"step": np.arange(n) * 100})
    ds.attrs.update({k: v for k, v in desc.items() if v is not None})
    return ds


def _analysis(desc, values, cfg) -> xr.Dataset:
    n_bins = cfg["analysis"]["pdf_bins"]
    lo, hi = cfg["analysis"]["pdf_range"]
    edges = np.linspace(lo, hi, n_bins + 1)
    lower, upper = edges[:-1], edges[1:]
    centre = 0.5 * (lower + upper)
    quantities = ["overlap", "normal_force", "tangential_force"]

    def bin_density(cdf):  # exact bin-averaged density of a known distribution
        return (cdf(upper) - cdf(lower)) / (upper - lower)

    sd = values["sd_initial"]
    crit = {
        "overlap": values["k_overlap_critical"],
        "normal_force": values["k_force_critical"],
        "tangential_force": values["k_tangential_critical"],
    }
    pdf = np.empty((2, 3, n_bins))
    for j, q in enumerate(quantities):
        s_init = sd * (1.3 if q == "tangential_force" else 1.0)
        pdf[0, j] = bin_density(lambda x, s=s_init: stats.truncnorm.cdf(x, -1.0 / s, np.inf, loc=1.0, scale=s))
        pdf[1, j] = bin_density(lambda x, kk=crit[q]: stats.gamma.cdf(x, a=kk, scale=1.0 / kk))
    # wet: some normal forces are tensile (negative), below the histogram range, as analysis.nc records them
    below = np.zeros((2, 3))
    if desc["moisture"] == "wet":
        below[:, 1] = values.get("tensile_fraction", (0.03, 0.02))
        pdf[:, 1] *= (1 - below[:, 1])[:, None]
    d_min, d_max = cfg["psds"][desc["psd"]]["min_ratio"], cfg["psds"][desc["psd"]]["max_ratio"]
    d_mean = 2e-5
    k18 = k_eq18(d_max, d_min, 1.0)
    k_fit = np.array([[2.2, 1.0 / sd ** 2 / 4, 1.0 / sd ** 2 / 5],
                      [crit["overlap"], crit["normal_force"], crit["tangential_force"]]])

    strains = np.array(sorted({0.0, 0.02, float(cfg["shear"]["snapshot_strains"][-1])}))
    theta_edges = np.linspace(0, np.pi, cfg["analysis"]["direction_bins"] + 1)
    theta = 0.5 * (theta_edges[:-1] + theta_edges[1:])
    p2 = (3 * np.cos(theta) ** 2 - 1) / 2
    p_theta = np.empty((len(strains), 2, theta.size))
    n_sign = np.zeros((len(strains), 2))
    for i, eps in enumerate(strains):
        a = 0.0 if eps == 0 else (values["anisotropy_peak"] if abs(eps - 0.02) < 1e-9 else values["anisotropy_final"])
        p_theta[i, 0] = (1 + a * p2) / (4 * np.pi)  # density on the unit sphere: isotropic = 1/(4π)
        n_sign[i, 0] = 9000 - (300 if values["tensile"] else 0)
        if values["tensile"]:
            b = 0.0 if eps == 0 else -0.8
            p_theta[i, 1] = (1 + b * p2) / (4 * np.pi)
            n_sign[i, 1] = 300
        else:
            p_theta[i, 1] = np.nan
    mean_values = np.array([[1e-8, 1e-4, 3e-5], [8e-9, 1.2e-4, 4e-5]])
    # normal_force_elastic (the force without its dashpot part): the normal force's numbers here
    quantities = quantities + ["normal_force_elastic"]
    pdf, below, k_fit, mean_values = (np.concatenate([a, a[:, 1:2]], axis=1) for a in (pdf, below, k_fit, mean_values))
    ds = xr.Dataset(
        {
            "pdf": (("state", "quantity", "bin"), pdf),
            "mean_value": (("state", "quantity"), mean_values),
            "fraction_below_range": (("state", "quantity"), below),
            "K_eq17": (("state", "quantity"), k_fit * 1.05),
            "K_gamma": (("state", "quantity"), k_fit),
            "K_gamma_lsq": (("state", "quantity"), k_fit),
            "viscous_dominant_fraction": (("snapshot",), np.full(4, 0.01)),
            "viscous_force_share": (("snapshot",), np.full(4, 0.004)),
            "K_eq18": ((), k18),
            "d_min": ((), d_min * d_mean), "d_max": ((), d_max * d_mean), "d_mean": ((), d_mean),
            "p_theta": (("direction_strain", "sign", "theta_bin"), p_theta),
            "n_particles_sign": (("direction_strain", "sign"), n_sign),
            "e_initial": ((), values["e_prep"] - 0.005), "e_critical": ((), values["e_critical"]),
            "q_p_peak": ((), values["q_p_peak"]), "q_p_critical": ((), values["q_p_critical"]),
            "coordination_number": ((), 4.5), "degree_of_saturation": ((), values["sr"]),
            "critical_stationary": ((), int(values["stationary"])),
            "q_p_relative_drift": ((), values["q_p_drift"]), "e_relative_drift": ((), values["e_drift"]),
            # a looser first layer at the walls, bulk beyond (shape only; values invented)
            "solid_fraction_wall_profile": (("state", "wall_distance"), np.tile(
                0.6 - 0.3 * np.exp(-(np.arange(12) + 0.5) * 0.25 / 0.3), (2, 1))),
        },
        coords={"state": ["initial", "critical"], "quantity": quantities,
                "bin_lower": ("bin", lower), "bin_upper": ("bin", upper), "bin_center": ("bin", centre),
                "direction_strain": strains, "sign": ["compressive", "tensile"],
                "theta_center": ("theta_bin", theta),
                "wall_distance": (np.arange(12) + 0.5) * 0.25},
    )
    # micromechanics at every snapshot (analysis.micromechanics; shapes only, values invented): anisotropies
    # rising to a plateau, the SFF 0.03 below the contact q/p, the weak network 25 % of p and 6 % of q with
    # its fabric across the strong one's, 95 % of the sliding contacts weak, the Love-Weber stress off the
    # walls' by 5 % at 0 % strain only (the first macro row comes later), χ = S_r
    snapshot_strain = np.asarray(cfg["shear"]["snapshot_strains"], dtype=float)
    rise = 1 - np.exp(-snapshot_strain / 0.02)
    wet = desc["moisture"] == "wet"
    n_snap = snapshot_strain.size
    micro = {"a_c_axial": 0.65 * rise, "a_n_axial": 0.9 * rise, "a_t_axial": 0.18 * rise,
             "a_c_strong_axial": 1.6 * rise, "a_c_weak_axial": -0.1 * rise}
    for name in list(micro):
        if not name.endswith(("strong_axial", "weak_axial")):
            micro[f"{name}_stderr"] = np.full(n_snap, 0.02)
    contact_q_p = 0.4 * (micro["a_c_axial"] + micro["a_n_axial"] + micro["a_t_axial"]) + 0.03 * rise
    p_contact = np.full(n_snap, 1.3e4)
    suction_pa = 1e3 * desc["suction_kpa"] if wet else 0.0
    p_cap = np.full(n_snap, -values["sr"] * suction_pa if wet else 0.0)
    micro.update(q_p_sff=contact_q_p - 0.03 * rise, stress_contact_q_p=contact_q_p, stress_p=p_contact + p_cap,
                 stress_q=contact_q_p * p_contact, stress_weak_p=0.25 * (p_contact + p_cap),
                 stress_weak_q=0.06 * contact_q_p * p_contact,
                 stress_capillary_p=p_cap, stress_capillary_q_p=np.full(n_snap, 0.08 if wet else np.nan),
                 chi_bishop=(-p_cap / suction_pa if wet else np.full(n_snap, np.nan)),
                 strong_contact_fraction=np.full(n_snap, 0.4), sliding_fraction=np.full(n_snap, 0.12),
                 sliding_share_weak=np.full(n_snap, 0.95), n_contacts=np.full(n_snap, 2e4),
                 n_bridges=np.full(n_snap, 1.5e4 if wet else 0.0))
    micro["stress_q_p"] = micro["stress_q"] / micro["stress_p"]
    for name in ("stress_q_p", "stress_contact_q_p"):
        micro[f"{name}_all"] = micro[name]
    for direction, offset in (("axial", -0.05), ("lateral", 0.03)):
        micro[f"wall_relative_difference_{direction}_all"] = np.where(snapshot_strain > 0, offset / 20, offset)
    for name, value in micro.items():
        ds[name] = (("snapshot",), value)
    ds.coords["snapshot_axial_strain"] = ("snapshot", snapshot_strain)
    ds.coords["snapshot_target_strain"] = ("snapshot", snapshot_strain)
    if values.get("n_samples"):  # interactions behind each PDF (absent: no sampling-noise estimates)
        ds["n_samples"] = (("state", "quantity"), np.full((2, 4), float(values["n_samples"])))
        # the bootstrap interval the K rows judge with: ±1.96 x the MLE's asymptotic standard error at n,
        # 1 / sqrt(n (psi'(K) - 1/K))
        half = 1.96 / np.sqrt(float(values["n_samples"]) * (special.polygamma(1, k_fit) - 1.0 / k_fit))
        for name, k in (("K_gamma", k_fit), ("K_gamma_lsq", k_fit), ("K_eq17", 1.05 * k_fit)):
            ds[f"{name}_ci_low"] = (("state", "quantity"), k - half)
            ds[f"{name}_ci_high"] = (("state", "quantity"), k + half)
    ds.attrs.update({k: v for k, v in desc.items() if v is not None})
    return ds


def _make(tmp_path: Path, config: dict | None, modify, write_netcdf: bool) -> dict[str, Any]:
    results = Path(tmp_path) / "results"
    cfg = copy.deepcopy(config) if config is not None else base_config(results)
    cfg["results_dir"] = str(results)
    runs = ftconfig.expand_runs(cfg)
    descriptions = [r.describe() for r in runs]
    macros, analyses, rows, pdfs, datasets = [], [], [], {}, []
    target = cfg["shear"]["target_axial_strain"]
    for desc in descriptions:
        values = synthetic_values(desc)
        if modify is not None:
            modify(desc, values)
        run_dir = results / "runs" / desc["run_id"]
        run_dir.mkdir(parents=True, exist_ok=True)
        macro = _macro(desc, values, target)
        analysis = _analysis(desc, values, cfg)
        datasets.append((desc, macro, analysis))
        if write_netcdf:
            macro.to_netcdf(run_dir / "macro.nc")
            analysis.to_netcdf(run_dir / "analysis.nc")
        (run_dir / "shear").mkdir(exist_ok=True)  # the shear's index: its target σ3 and UFR bound (Fig 16)
        (run_dir / "shear" / "snapshots.json").write_text(json.dumps({"sigma3_target_pa": 1e4, "ufr_limit": 0.01}))
        macros.append(str(run_dir / "macro.nc"))
        analyses.append(str(run_dir / "analysis.nc"))
        pdfs[desc["run_id"]] = analysis
        # stage JSON
        sample_dir = results / "samples" / desc["sample_id"]
        sample_dir.mkdir(parents=True, exist_ok=True)
        # the whole cell is looser than its interior by the wall layers (~0.07 at 20 d̄)
        (sample_dir / "prepared.json").write_text(json.dumps({"void_ratio": values["e_prep"] + 0.07,
                                                              "void_ratio_interior": values["e_prep"]}))
        comp_dir = results / "states" / desc["compressed_id"]
        comp_dir.mkdir(parents=True, exist_ok=True)
        e_comp = values["e_prep"] - 0.005
        (comp_dir / "compressed.json").write_text(json.dumps({"void_ratio": e_comp}))
        if desc["moisture"] == "wet":
            wet_dir = results / "states" / desc["state_id"]
            wet_dir.mkdir(parents=True, exist_ok=True)
            (wet_dir / "wetted.json").write_text(json.dumps(
                {"void_ratio": e_comp + values.get("wetting_de", 0.002),
                 "degree_of_saturation": values["sr"], "n_particles": 1500}))
        rows.append({
            **{k: desc[k] for k in ("run_id", "contact_model", "psd", "density", "moisture", "suction_kpa",
                                    "seed")},
            "e_initial": e_comp, "e_critical": values["e_critical"], "q_p_peak": values["q_p_peak"],
            "q_p_critical": values["q_p_critical"], "degree_of_saturation": values["sr"],
            "coordination_number": 4.5, "K_eq17": values["k_force_critical"] * 1.05,
            "K_gamma": values["k_force_critical"], "K_eq18": float(analysis["K_eq18"]),
            "critical_stationary": values["stationary"]})
    summary = pd.DataFrame(rows)
    summary.to_csv(results / "summary.csv", index=False)
    summary.groupby(["contact_model", "psd", "density", "moisture"], dropna=False).mean(
        numeric_only=True).reset_index().to_csv(results / "summary_by_condition.csv", index=False)
    # aggregate/pdfs.nc
    ids = list(pdfs)
    first = pdfs[ids[0]]
    stacked = xr.concat([pdfs[i]["pdf"] for i in ids], dim="run_id").assign_coords(run_id=ids)
    n_quantities = first.sizes["quantity"]
    ks = np.zeros((n_quantities, len(ids), len(ids)))
    critical = {i: pdfs[i]["pdf"].sel(state="critical").values for i in ids}  # (quantity, bin)
    lower, upper = first["bin_lower"].values, first["bin_upper"].values
    for qi in range(n_quantities):
        for a, ra in enumerate(ids):
            for b, rb in enumerate(ids):
                ks[qi, a, b] = ks_distance_binned(critical[ra][qi], critical[rb][qi], lower, upper)
    agg = xr.Dataset({"pdf": stacked,
                      "ks_distance": (("quantity", "run_a", "run_b"), ks)},
                     coords={"run_a": ids, "run_b": ids})
    (results / "aggregate").mkdir(exist_ok=True)
    if write_netcdf:
        agg.to_netcdf(results / "aggregate" / "pdfs.nc")
    report = results / "report"
    inputs = {"summary": str(results / "summary.csv"), "conditions": str(results / "summary_by_condition.csv"),
              "pdfs": str(results / "aggregate" / "pdfs.nc"), "macros": macros, "analyses": analyses,
              "capillary": str(report / "capillary_toroidal_vs_exact.csv")}
    outputs = {"replication": str(report / "replication.md"), "replication_csv": str(report / "replication.csv"),
               "figures": str(report / "figures" / "paper")}
    return {"inputs": inputs, "outputs": outputs, "runs": descriptions, "config": cfg,
            "_datasets": datasets, "_summary": summary, "_pdfs": agg, "_results": results}


def build_matrix(tmp_path: Path, config: dict | None = None,
                 modify: Callable[[dict, dict], None] | None = None) -> dict[str, Any]:
    """Write the synthetic matrix to disk; ``modify(desc, values)`` may change a run's invented values.

    Returns the keyword arguments of ``build_report`` (inputs, outputs, runs, config).
    """
    made = _make(tmp_path, config, modify, write_netcdf=True)
    return {k: made[k] for k in ("inputs", "outputs", "runs", "config")}


def build_data(tmp_path: Path, config: dict | None = None,
               modify: Callable[[dict, dict], None] | None = None) -> ReportData:
    """The same matrix as a ReportData held in memory (stage JSON still on disk): fast, for table tests."""
    made = _make(tmp_path, config, modify, write_netcdf=False)
    runs = [RunData(dict(desc), macro, analysis) for desc, macro, analysis in made["_datasets"]]
    return ReportData(runs, made["_summary"], made["_pdfs"], None, made["config"], made["_results"])


def test_fixture_matrix_follows_the_contract(tmp_path):
    matrix = build_matrix(tmp_path)
    analysis = xr.load_dataset(matrix["inputs"]["analyses"][0])
    assert list(analysis["state"].values) == ["initial", "critical"]
    widths = analysis["bin_upper"] - analysis["bin_lower"]
    # the bin-averaged densities hold the probability mass inside 0–3
    mass = (analysis["pdf"] * widths).sum("bin")
    assert float(mass.min()) > 0.9 and float(mass.max()) <= 1.0 + 1e-9
    macro = xr.load_dataset(matrix["inputs"]["macros"][0])
    assert set(["axial_strain", "stress_ratio", "void_ratio", "volumetric_strain"]) <= set(macro)
