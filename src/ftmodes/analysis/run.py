"""Statistics of one run -> ``analysis.nc`` (structure documented in docs/analysis.md)."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import xarray as xr

from ftmodes.analysis.critical import critical_state
from ftmodes.analysis.distributions import (QUANTITIES, QUANTITY_UNITS, bin_edges, contact_samples,
                                            density_histogram, normalise_by_mean, range_fractions,
                                            tensile_fraction)
from ftmodes.analysis.fits import k_eq18, k_fits
from ftmodes.analysis.packing import INTERIOR_MARGIN_DIAMETERS, interior_void_ratio, wall_distance_profile
from ftmodes.analysis.particle_stress import (direction_density, major_principal_directions, mean_stress,
                                              particle_stress_tensors)
from ftmodes.io.netcdf import run_attributes, write_atomic

STATES = ("initial", "critical")
#: solid-fraction profile near the walls: shells of this width (in d̄) down to this depth
PROFILE_SHELL_DIAMETERS, PROFILE_DEPTH_DIAMETERS = 0.25, 3.0
SIGNS = ("compressive", "tensile")


def nearest_snapshot(target_strain: np.ndarray, strain: float) -> int:
    """Index of the snapshot whose requested strain is nearest ``strain`` (first of ties)."""
    return int(np.argmin(np.abs(np.asarray(target_strain, dtype=float) - strain)))


def snapshot_contacts(contacts: xr.Dataset, snapshot: int) -> dict[str, np.ndarray]:
    """The interactions of one snapshot as numpy arrays."""
    start = int(contacts["contact_offset"].values[snapshot])
    stop = start + int(contacts["contact_count"].values[snapshot])
    part = contacts.isel(contact=slice(start, stop))
    names = ("kind", "id_i", "id_j", "overlap", "branch", "force_normal", "force_tangential")
    return {name: part[name].values for name in names}


def snapshot_particles(particles: xr.Dataset, snapshot: int) -> dict[str, np.ndarray]:
    part = particles.isel(snapshot=snapshot)
    present = np.isfinite(part["radius"].values)
    return {"id": particles["particle_id"].values[present], "radius": part["radius"].values[present],
            "position": part["position"].values[present]}


def snapshot_wall_layer(particles: xr.Dataset, snapshot: int, boxes: list[dict], d_unit: float,
                        n_shells: int) -> tuple[float, np.ndarray]:
    """(void ratio inside the walls' box shrunk by INTERIOR_MARGIN_DIAMETERS d_unit, solid fraction in
    ``n_shells`` shells of PROFILE_SHELL_DIAMETERS d_unit from the walls) of one snapshot. NaN where the file
    does not record the wall box; on small RVEs the shells stop at 0.4 of the edge (deeper ones stay NaN)."""
    profile = np.full(n_shells, np.nan)
    if snapshot >= len(boxes) or not np.isfinite(d_unit):
        return float("nan"), profile
    box = boxes[snapshot]
    part = snapshot_particles(particles, snapshot)
    e_interior = interior_void_ratio(part["position"], part["radius"], box, INTERIOR_MARGIN_DIAMETERS * d_unit)
    edge = min(box[f"{a}hi"] - box[f"{a}lo"] for a in "xyz")
    shell = PROFILE_SHELL_DIAMETERS * d_unit
    shells = min(n_shells, int(0.4 * edge / shell))
    if shells > 0:
        profile[:shells] = wall_distance_profile(part["position"], part["radius"], box, shell, shells * shell)[1]
    return e_interior, profile


def _configured_mean_diameter(particles: xr.Dataset) -> float:
    try:
        return float(json.loads(particles.attrs["config"])["material"]["mean_diameter_m"])
    except (KeyError, TypeError, ValueError):
        return float("nan")


def diameters(radius: np.ndarray) -> dict[str, float]:
    d = 2 * np.asarray(radius, dtype=float)
    return {"d_min": float(d.min()), "d_max": float(d.max()), "d_mean": float(d.mean())}


def particle_stresses(contact: dict[str, np.ndarray], particle: dict[str, np.ndarray]):
    """Eq 19 tensors of every particle of a snapshot (every interaction: contacts, bridges, walls)."""
    ids = particle["id"]
    order = np.argsort(ids)
    index_i = order[np.searchsorted(ids, contact["id_i"], sorter=order)]
    wall = contact["kind"] == 2
    index_j = np.full(len(index_i), -1, dtype=np.int64)
    index_j[~wall] = order[np.searchsorted(ids, contact["id_j"][~wall], sorter=order)]
    force = contact["force_normal"] + contact["force_tangential"]
    return particle_stress_tensors(len(ids), index_i, index_j, contact["branch"], force, particle["radius"])


def state_statistics(contact: dict[str, np.ndarray], bins: int, value_range) -> dict[str, Any]:
    """PDFs, means, K fits and normalised samples of the three quantities for one snapshot.

    The pdf is of the whole sample / its mean; the K fits are on the positive part / its own mean
    (``fits.k_fits``), and ``tensile_fraction`` is the share of negative normal forces.
    """
    raw = contact_samples(contact["kind"], contact["overlap"], contact["branch"], contact["force_normal"],
                          contact["force_tangential"])
    out = {name: {} for name in QUANTITIES}
    for name in QUANTITIES:
        normalised, mean = normalise_by_mean(raw[name])
        pdf = density_histogram(normalised, bins, value_range)
        below, above = range_fractions(normalised, value_range)
        fits = k_fits(raw[name], bins, value_range)
        out[name] = {"pdf": pdf, "mean": mean, "n": normalised.size, "below": below, "above": above,
                     "K_eq17": fits["K_eq17"], "K_gamma": fits["K_gamma"], "fit_mean": fits["fit_mean"],
                     "n_fit": fits["n_fit"], "fraction_excluded": fits["fraction_excluded"],
                     "samples": normalised}
    out["tensile_fraction"] = tensile_fraction(raw["normal_force"])
    return out


def analyse_run(macro, contacts, particles, analysis_config: dict[str, Any], psd: dict[str, Any] | None,
                out) -> xr.Dataset:
    """Compute every per-run statistic of the paper and write ``out`` (analysis.nc) atomically."""
    cfg = {"pdf_bins": 60, "pdf_range": [0.0, 3.0], "critical_window_strain": 0.05, "peak_strain": 0.02,
           "direction_bins": 18, **(analysis_config or {})}
    bins, value_range = int(cfg["pdf_bins"]), tuple(float(v) for v in cfg["pdf_range"])
    with xr.open_dataset(macro) as m, xr.open_dataset(contacts) as c, xr.open_dataset(particles) as p:
        m, c, p = m.load(), c.load(), p.load()
    target = c["target_strain"].values
    snapshots = {"initial": nearest_snapshot(target, 0.0), "critical": len(target) - 1}

    # --- PDFs and K fits at the initial and critical states
    per_state = {s: state_statistics(snapshot_contacts(c, snapshots[s]), bins, value_range) for s in STATES}
    shape = (len(STATES), len(QUANTITIES))

    def table(key):
        return np.array([[per_state[s][q][key] for q in QUANTITIES] for s in STATES], dtype=float).reshape(shape)

    edges = bin_edges(bins, value_range)
    pdf = np.array([[per_state[s][q]["pdf"] for q in QUANTITIES] for s in STATES])

    # --- sizes (eq 18 from the sample's actual diameters)
    size = diameters(snapshot_particles(p, snapshots["initial"])["radius"])
    k18 = k_eq18(size["d_max"], size["d_min"], size["d_mean"])
    k18_nominal = (k_eq18(psd["max_ratio"], psd["min_ratio"], 1.0) if psd and "max_ratio" in psd
                   else float("nan"))

    # --- macro: critical state with its stationarity check
    strain = m["axial_strain"].values
    crit = critical_state(strain, m["stress_ratio"].values, m["void_ratio"].values,
                          float(cfg["critical_window_strain"]))
    window = strain >= strain.max() - float(cfg["critical_window_strain"])
    coordination = float(m["coordination_number"].values[window].mean())
    saturation = (float(m["degree_of_saturation"].values[window].mean())
                  if "degree_of_saturation" in m else float("nan"))

    # --- particle stresses and principal directions at 0, peak and critical
    direction_snapshots = [nearest_snapshot(target, 0.0), nearest_snapshot(target, cfg["peak_strain"]),
                           len(target) - 1]
    n_theta = int(cfg["direction_bins"])
    p_theta = np.full((3, 2, n_theta), np.nan)
    n_sign = np.zeros((3, 2), dtype=np.int64)
    n_unloaded = np.zeros(3, dtype=np.int64)
    mean_particle_stress = np.full(3, np.nan)
    for k, snap in enumerate(direction_snapshots):
        sigma = particle_stresses(snapshot_contacts(c, snap), snapshot_particles(p, snap))
        directions, sign = major_principal_directions(sigma)
        for s, value in enumerate((1, -1)):
            p_theta[k, s], theta_edges, _ = direction_density(directions[sign == value], n_theta)
            n_sign[k, s] = int(np.sum(sign == value))
        n_unloaded[k] = int(np.sum(sign == 0))
        mean_particle_stress[k] = float(mean_stress(sigma).mean())
    theta_edges = np.linspace(0, np.pi, n_theta + 1)

    # --- void ratio away from the wall layers (the whole-cell e of the macro series includes them)
    d_ref = _configured_mean_diameter(p)
    d_unit = d_ref if np.isfinite(d_ref) else size["d_mean"]
    margin = INTERIOR_MARGIN_DIAMETERS * d_unit
    n_shells = int(round(PROFILE_DEPTH_DIAMETERS / PROFILE_SHELL_DIAMETERS))
    boxes = json.loads(p.attrs.get("box_at_snapshot", "[]"))
    wall_layer = {s: snapshot_wall_layer(p, snapshots[s], boxes, d_unit, n_shells) for s in STATES}
    e_interior = {s: wall_layer[s][0] for s in STATES}
    profile = np.array([wall_layer[s][1] for s in STATES])

    # --- coordination number of the critical snapshot from the contacts themselves (cross-check)
    crit_contacts = snapshot_contacts(c, snapshots["critical"])
    n_particles_crit = len(snapshot_particles(p, snapshots["critical"])["id"])
    touching = (crit_contacts["kind"] == 0).sum()
    bridges = (crit_contacts["kind"] == 1).sum()

    ds = xr.Dataset(
        coords={
            "state": ("state", list(STATES), {"description": "initial: snapshot nearest 0 strain; critical: last"}),
            "quantity": ("quantity", list(QUANTITIES),
                         {"description": "overlap delta/mean; normal force Fn/mean; tangential force Ft/mean"}),
            "quantity_units": ("quantity", [QUANTITY_UNITS[q] for q in QUANTITIES],
                               {"description": "units of mean_value per quantity"}),
            "bin": ("bin", np.arange(bins)),
            "bin_lower": ("bin", edges[:-1], {"units": "1", "description": "lower edge (normalised value)"}),
            "bin_upper": ("bin", edges[1:], {"units": "1", "description": "upper edge (normalised value)"}),
            "bin_center": ("bin", 0.5 * (edges[:-1] + edges[1:]), {"units": "1", "description": "bin centre"}),
            "state_snapshot_strain": ("state", [float(c["axial_strain"].values[snapshots[s]]) for s in STATES],
                                      {"units": "1", "description": "axial strain of the snapshot used"}),
            "direction_strain": ("direction_strain", [float(target[i]) for i in direction_snapshots],
                                 {"units": "1", "description": "requested strain of the snapshot used "
                                                               "(nearest to 0, peak_strain, and the last)"}),
            "direction_axial_strain": ("direction_strain", [float(c["axial_strain"].values[i])
                                                            for i in direction_snapshots],
                                       {"units": "1", "description": "axial strain when that snapshot was written"}),
            "direction_role": ("direction_strain", ["initial", "peak", "critical"]),
            "sign": ("sign", list(SIGNS), {"description": "compressive: mean particle stress > 0; tensile: < 0"}),
            "wall_distance": ("wall_distance", (np.arange(n_shells) + 0.5) * PROFILE_SHELL_DIAMETERS,
                              {"units": "1", "description": "distance from the nearest wall in d̄ "
                                                            "(material.mean_diameter_m), shell centre"}),
            "theta_bin": ("theta_bin", np.arange(n_theta)),
            "theta_center": ("theta_bin", 0.5 * (theta_edges[:-1] + theta_edges[1:]),
                             {"units": "rad", "description": "angle of the major principal direction to z"}),
            "theta_lower": ("theta_bin", theta_edges[:-1], {"units": "rad"}),
            "theta_upper": ("theta_bin", theta_edges[1:], {"units": "rad"}),
        },
        attrs={**run_attributes({k: v for k, v in m.attrs.items() if k != "source"}),
               "analysis_config": json.dumps(cfg, sort_keys=True), "psd": json.dumps(psd or {}, sort_keys=True)},
    )

    def put(name, dims, values, units, description):
        ds[name] = (dims, np.asarray(values), {"units": units, "description": description})

    put("pdf", ("state", "quantity", "bin"), pdf, "1",
        "probability density of the normalised quantity; counts / (N_all * bin width), N_all the whole sample "
        "(out-of-range values included), so sum(pdf) * width = fraction_in_range")
    put("mean_value", ("state", "quantity"), table("mean"), "m (overlap), N (forces): see quantity_units",
        "mean used for the normalisation (whole sample)")
    put("n_samples", ("state", "quantity"), table("n"), "1", "sample size N_all")
    put("fraction_below_range", ("state", "quantity"), table("below"), "1",
        "fraction of normalised values below pdf_range (tensile normal forces for the default range from 0)")
    put("fraction_above_range", ("state", "quantity"), table("above"), "1", "fraction above pdf_range")
    put("fraction_in_range", ("state", "quantity"), 1 - table("below") - table("above"), "1",
        "integral of pdf over the range")
    put("tensile_fraction", ("state",), [per_state[s]["tensile_fraction"] for s in STATES], "1",
        "fraction of the normal-force sample (particle-particle interactions, capillary-only bridges included) "
        "with a tensile (negative) normal force")
    put("n_fit_samples", ("state", "quantity"), table("n_fit"), "1",
        "positive values used by the K fits")
    put("fraction_excluded_from_fit", ("state", "quantity"), table("fraction_excluded"), "1",
        "fraction of the sample left out of the K fits (values <= 0: tensile normal forces, zero forces)")
    put("fit_mean_value", ("state", "quantity"), table("fit_mean"), "m (overlap), N (forces): see quantity_units",
        "mean of the positive part of the sample: the normalisation of the K fits")
    put("K_eq17", ("state", "quantity"), table("K_eq17"), "1",
        "least-squares K of eq 17 as printed, K^K f^(K-1) exp(-K f) (no 1/Gamma(K)), on the density of the "
        "positive part of the sample / its own mean")
    put("K_gamma", ("state", "quantity"), table("K_gamma"), "1",
        "maximum-likelihood shape of the mean-1 gamma density (scale 1/K) on the positive part of the sample / "
        "its own mean")
    put("K_eq18", (), k18, "1", "eq 18: 1.5 (2/3)^((d_max - d_min)/d_mean) from the sample's diameters")
    put("K_eq18_nominal", (), k18_nominal, "1", "eq 18 from the configured PSD ratios (max - min)")
    for key in ("d_min", "d_max", "d_mean"):
        put(key, (), size[key], "m", f"{key} particle diameter (d_mean: number mean) of the initial snapshot")
    put("p_theta", ("direction_strain", "sign", "theta_bin"), p_theta, "1/sr",
        "eq 20: density per unit solid angle of major principal directions (+v and -v, N = 2 x particles of "
        "that sign); isotropic = 1/(4 pi)")
    put("n_particles_sign", ("direction_strain", "sign"), n_sign, "1", "particles in each sign class")
    put("n_particles_unloaded", ("direction_strain",), n_unloaded, "1", "particles without interactions")
    put("mean_particle_stress", ("direction_strain",), mean_particle_stress, "Pa",
        "mean over particles of tr(sigma^P)/3 (compression positive)")
    for q in QUANTITIES:
        samples = per_state["critical"][q]["samples"]
        ds[f"critical_samples_{q}"] = (f"critical_sample_{q}", samples,
                                       {"units": "1", "description": f"normalised {q} of every interaction used "
                                                                     "in the critical-state pdf (for KS tests)"})
    scalar = {
        "e_initial": ("1", "void ratio of the first macro row"),
        "e_critical": ("1", "mean void ratio over the critical window"),
        "q_p_peak": ("1", "maximum q/p"),
        "strain_at_q_p_peak": ("1", "axial strain of the maximum q/p"),
        "q_p_critical": ("1", "mean q/p over the critical window"),
        "critical_window_start": ("1", "first axial strain of the critical window"),
        "critical_window_end": ("1", "last axial strain"),
        "critical_window_rows": ("1", "macro rows in the window"),
        "critical_stationary": ("1", "1 if both q/p and e are stationary over the window (see q_p_/e_ vars)"),
        "q_p_stationary": ("1", "|q_p_relative_drift| <= q_p_tolerance"),
        "e_stationary": ("1", "|e_relative_drift| <= e_tolerance"),
        "q_p_slope": ("1", "d(q/p)/d(axial strain) over the window (linear regression)"),
        "q_p_slope_stderr": ("1", "standard error of q_p_slope"),
        "q_p_relative_drift": ("1", "q_p_slope * window span / mean q/p"),
        "e_slope": ("1", "de/d(axial strain) over the window"),
        "e_slope_stderr": ("1", "standard error of e_slope"),
        "e_relative_drift": ("1", "e_slope * window span / mean e"),
        "q_p_tolerance": ("1", "tolerance on |q_p_relative_drift|"),
        "e_tolerance": ("1", "tolerance on |e_relative_drift|"),
    }
    for key, (units, description) in scalar.items():
        put(key, (), crit[key], units, description)
    put("coordination_number", (), coordination, "1", "mean macro coordination number over the critical window")
    put("interior_margin", (), margin, "m", "distance from every wall to the interior region of e_*_interior "
        "(2 x material.mean_diameter_m of the run's config, else 2 x the number-mean diameter)")
    put("e_initial_interior", (), e_interior["initial"], "1",
        "void ratio inside the box shrunk by interior_margin, initial snapshot (wall layers excluded)")
    put("e_critical_interior", (), e_interior["critical"], "1",
        "void ratio inside the box shrunk by interior_margin, last snapshot (wall layers excluded)")
    put("solid_fraction_wall_profile", ("state", "wall_distance"), profile, "1",
        "solid fraction in shells parallel to the walls (width 0.25 d̄): the wall layer behind e_*_interior")
    put("degree_of_saturation", (), saturation, "1", "mean degree of saturation over the critical window (NaN: dry)")
    put("coordination_number_contacts", (), 2 * touching / max(n_particles_crit, 1), "1",
        "2 x touching particle-particle contacts / particles in the critical snapshot (no walls, no bridges)")
    put("n_bridges_critical_snapshot", (), bridges, "1", "capillary-only bridges in the critical snapshot")
    write_atomic(ds, out)
    return ds
