"""Statistics of one run -> ``analysis.nc`` (structure documented in docs/analysis.md)."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import xarray as xr

from ftmodes.analysis.contact_law import ContactLaw, split_normal_force, viscous_shares
from ftmodes.analysis.critical import critical_state
from ftmodes.analysis.distributions import (QUANTITIES, QUANTITY_UNITS, WALL_KIND, bin_edges, contact_samples,
                                            density_histogram, normalise_by_mean, particle_pairs, range_fractions,
                                            tensile_fraction)
from ftmodes.analysis.fits import (ESTIMATORS, bootstrap_k, fit_sample, k_eq18, k_estimates, k_fits,
                                   k_without_weakest)
from ftmodes.analysis.packing import (INTERIOR_MARGIN_DIAMETERS, interior_particles, interior_void_ratio,
                                      wall_distance_profile)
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
                        n_shells: int, margin: float) -> tuple[float, np.ndarray]:
    """(void ratio inside the walls' box shrunk by ``margin``, solid fraction in ``n_shells`` shells of
    PROFILE_SHELL_DIAMETERS d_unit from the walls) of one snapshot. NaN where the file does not record the
    wall box; on small RVEs the shells stop at 0.4 of the edge (deeper ones stay NaN)."""
    profile = np.full(n_shells, np.nan)
    if snapshot >= len(boxes) or not np.isfinite(d_unit):
        return float("nan"), profile
    box = boxes[snapshot]
    part = snapshot_particles(particles, snapshot)
    e_interior = interior_void_ratio(part["position"], part["radius"], box, margin)
    edge = min(box[f"{a}hi"] - box[f"{a}lo"] for a in "xyz")
    shell = PROFILE_SHELL_DIAMETERS * d_unit
    shells = min(n_shells, int(0.4 * edge / shell))
    if shells > 0:
        profile[:shells] = wall_distance_profile(part["position"], part["radius"], box, shell, shells * shell)[1]
    return e_interior, profile


def _run_config(dataset: xr.Dataset, source: str) -> dict[str, Any]:
    try:
        return json.loads(dataset.attrs["config"])
    except KeyError:
        raise ValueError(f"{source}: attribute 'config' (the run's configuration) missing") from None
    except (TypeError, ValueError) as err:
        raise ValueError(f"{source}: attribute 'config' is not JSON: {err}") from None


def _configured_mean_diameter(particles: xr.Dataset) -> float:
    try:
        return float(json.loads(particles.attrs["config"])["material"]["mean_diameter_m"])
    except (KeyError, TypeError, ValueError):
        return float("nan")


def diameters(radius: np.ndarray) -> dict[str, float]:
    d = 2 * np.asarray(radius, dtype=float)
    return {"d_min": float(d.min()), "d_max": float(d.max()), "d_mean": float(d.mean())}


def particle_indices(contact: dict[str, np.ndarray], particle: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Particle indices (into ``particle``) of each interaction's i and j (j = -1 for a wall contact)."""
    ids = particle["id"]
    order = np.argsort(ids)
    index_i = order[np.searchsorted(ids, contact["id_i"], sorter=order)]
    wall = contact["kind"] == WALL_KIND
    index_j = np.full(len(index_i), -1, dtype=np.int64)
    index_j[~wall] = order[np.searchsorted(ids, contact["id_j"][~wall], sorter=order)]
    return index_i, index_j


def particle_stresses(contact: dict[str, np.ndarray], particle: dict[str, np.ndarray], force_on_i=None):
    """Eq 19 tensors of every particle of a snapshot (every interaction: contacts, bridges, walls).

    ``force_on_i``: the force vectors to use (default: the total, force_normal + force_tangential)."""
    index_i, index_j = particle_indices(contact, particle)
    force = contact["force_normal"] + contact["force_tangential"] if force_on_i is None else force_on_i
    return particle_stress_tensors(len(particle["id"]), index_i, index_j, contact["branch"], force,
                                   particle["radius"])


def direction_statistics(sigma: np.ndarray, use: np.ndarray, n_theta: int):
    """Eq 20 over the particles ``use``: (P(theta) (sign x theta_bin), particles per sign class
    [compressive, tensile], unloaded particles, mean of the particles' mean stress)."""
    directions, sign = major_principal_directions(sigma)
    p_theta = np.full((len(SIGNS), n_theta), np.nan)
    n_sign = np.zeros(len(SIGNS), dtype=np.int64)
    for s, value in enumerate((1, -1)):
        chosen = use & (sign == value)
        p_theta[s] = direction_density(directions[chosen], n_theta)[0]
        n_sign[s] = int(chosen.sum())
    mean = float(mean_stress(sigma[use]).mean()) if np.any(use) else float("nan")
    return p_theta, n_sign, int(np.sum(use & (sign == 0))), mean


def snapshot_forces(contact: dict[str, np.ndarray], particle: dict[str, np.ndarray], law: ContactLaw,
                    interior: np.ndarray) -> dict[str, np.ndarray]:
    """Per interaction of one snapshot: the parts of its normal force (``contact_law.split_normal_force``),
    the static force vector on i (total without the dashpot part, for the elastic particle stress) and
    whether it is an interior interaction (both particles in the interior region; never a wall contact)."""
    index_i, index_j = particle_indices(contact, particle)
    wall = contact["kind"] == WALL_KIND
    radius = particle["radius"]
    radius_j = np.where(wall, np.inf, radius[np.maximum(index_j, 0)])
    unit = contact["branch"] / np.linalg.norm(contact["branch"], axis=1, keepdims=True)
    force = contact["force_normal"] + contact["force_tangential"]
    total_normal = -np.einsum("ij,ij->i", force, unit)
    parts = split_normal_force(law, total_normal, contact["overlap"], radius[index_i], radius_j, wall)
    return {**parts, "total": total_normal, "static_force_on_i": force + parts["viscous"][:, None] * unit,
            "interior": ~wall & interior[index_i] & interior[np.maximum(index_j, 0)],
            "solid_pair": ~wall & (contact["overlap"] > 0)}


def region_samples(contact: dict[str, np.ndarray], forces: dict[str, np.ndarray], keep: np.ndarray):
    """Raw samples of the four quantities over the interactions ``keep``: the three of
    ``distributions.contact_samples`` and ``normal_force_elastic``, the static normal force (total without
    the dashpot part, see ``contact_law``) over the same interactions as the total normal force."""
    sub = {name: values[keep] for name, values in contact.items()}
    raw = contact_samples(sub["kind"], sub["overlap"], sub["branch"], sub["force_normal"], sub["force_tangential"])
    raw["normal_force_elastic"] = forces["static"][keep][particle_pairs(sub["kind"])]
    return raw


def state_statistics(raw: dict[str, np.ndarray], bins: int, value_range, bootstrap: dict[str, Any],
                     rng_key: tuple[int, ...]) -> dict[str, Any]:
    """PDFs, means, K fits (three estimators, each with its bootstrap interval and its value without the
    weakest ``weak_fraction``) and normalised samples of the quantities of one snapshot and region.

    The pdf is of the whole sample / its mean; the K fits are on the positive part / its own mean
    (``fits.k_fits``), and ``tensile_fraction`` is the share of negative normal forces.
    """
    out = {name: {} for name in QUANTITIES}
    for k, name in enumerate(QUANTITIES):
        normalised, mean = normalise_by_mean(raw[name])
        pdf = density_histogram(normalised, bins, value_range)
        below, above = range_fractions(normalised, value_range)
        fits = k_fits(raw[name], bins, value_range)
        positive = fit_sample(raw[name])
        blocks = [positive.normalised] if positive.n_fit else []
        rng = np.random.default_rng([bootstrap["seed"], *rng_key, k])
        interval = bootstrap_k(blocks, bins, value_range, bootstrap["replicates"], rng, bootstrap["confidence"])
        weak = k_without_weakest(blocks, bins, value_range, bootstrap["weak_fraction"])
        out[name] = {"pdf": pdf, "mean": mean, "n": normalised.size, "below": below, "above": above,
                     "fit_mean": fits["fit_mean"], "n_fit": fits["n_fit"],
                     "fraction_excluded": fits["fraction_excluded"], "samples": normalised}
        for estimator in ESTIMATORS:
            out[name][estimator] = fits[estimator]
            out[name][f"{estimator}_ci_low"], out[name][f"{estimator}_ci_high"] = interval[estimator]
            out[name][f"{estimator}_without_weakest"] = weak[estimator]
    out["tensile_fraction"] = tensile_fraction(raw["normal_force"])
    return out


def window_statistics(blocks_by_quantity: dict[str, list[np.ndarray]], bins: int, value_range,
                      bootstrap: dict[str, Any], rng_key: tuple[int, ...]) -> dict[str, dict[str, float]]:
    """K of the snapshots of the critical window pooled (each normalised by its own mean) with a two-level
    bootstrap interval (snapshots, then contacts within each)."""
    out = {}
    for k, name in enumerate(QUANTITIES):
        blocks = [b for b in blocks_by_quantity[name] if b.size]
        estimate = k_estimates(blocks, bins, value_range)
        rng = np.random.default_rng([bootstrap["seed"], *rng_key, k])
        interval = bootstrap_k(blocks, bins, value_range, bootstrap["replicates"], rng, bootstrap["confidence"])
        out[name] = {}
        for estimator in ESTIMATORS:
            out[name][f"{estimator}_window"] = estimate[estimator]
            out[name][f"{estimator}_window_ci_low"], out[name][f"{estimator}_window_ci_high"] = interval[estimator]
    return out


#: analysis-config defaults (src/ftmodes/config.schema.yaml, section analysis, holds the same values)
ANALYSIS_DEFAULTS = {"pdf_bins": 60, "pdf_range": [0.0, 3.0], "critical_window_strain": 0.05, "peak_strain": 0.02,
                     "direction_bins": 18, "interior_margin_diameters": INTERIOR_MARGIN_DIAMETERS,
                     "bootstrap_replicates": 400, "bootstrap_seed": 2017, "confidence": 0.95,
                     "weak_force_fraction": 0.01}
#: region suffixes of analysis.nc: "" the interior (the default statistics), "_all" every particle/contact
REGIONS = {"": "interior", "_all": "all"}
#: force variants of the particle stresses: "" the total force, "_elastic" without the dashpot part
FORCE_VARIANTS = {"": "total", "_elastic": "elastic"}


def analyse_run(macro, contacts, particles, analysis_config: dict[str, Any], psd: dict[str, Any] | None,
                out) -> xr.Dataset:
    """Compute every per-run statistic of the paper and write ``out`` (analysis.nc) atomically."""
    cfg = {**ANALYSIS_DEFAULTS, **(analysis_config or {})}
    bins, value_range = int(cfg["pdf_bins"]), tuple(float(v) for v in cfg["pdf_range"])
    bootstrap = {"seed": int(cfg["bootstrap_seed"]), "replicates": int(cfg["bootstrap_replicates"]),
                 "confidence": float(cfg["confidence"]), "weak_fraction": float(cfg["weak_force_fraction"])}
    if not 0 < bootstrap["confidence"] < 1:
        raise ValueError(f"analysis.confidence = {bootstrap['confidence']}: must lie in (0, 1)")
    with xr.open_dataset(macro) as m, xr.open_dataset(contacts) as c, xr.open_dataset(particles) as p:
        m, c, p = m.load(), c.load(), p.load()
    target = c["target_strain"].values
    snapshots = {"initial": nearest_snapshot(target, 0.0), "critical": len(target) - 1}
    law = ContactLaw.from_run_config(_run_config(c, str(contacts)), f"{contacts}: attribute 'config'")

    # --- the interior region (box of the walls shrunk by the margin): one definition for e and statistics
    size = diameters(snapshot_particles(p, snapshots["initial"])["radius"])
    d_ref = _configured_mean_diameter(p)
    d_unit = d_ref if np.isfinite(d_ref) else size["d_mean"]
    margin = float(cfg["interior_margin_diameters"]) * d_unit
    boxes = json.loads(p.attrs.get("box_at_snapshot", "[]"))
    if len(boxes) < len(target):
        raise ValueError(f"{particles}: attribute 'box_at_snapshot' records {len(boxes)} wall boxes for "
                         f"{len(target)} snapshots; the interior statistics need the walls of every snapshot")

    cache: dict[int, tuple] = {}

    def snapshot_data(snap: int):
        """(contacts, particles, force parts, interior particle mask) of a snapshot, computed once."""
        if snap not in cache:
            contact, particle = snapshot_contacts(c, snap), snapshot_particles(p, snap)
            interior = interior_particles(particle["position"], boxes[snap], margin)
            cache[snap] = (contact, particle, snapshot_forces(contact, particle, law, interior), interior)
        return cache[snap]

    def keep_mask(forces, suffix):
        return forces["interior"] if suffix == "" else np.ones(forces["total"].shape, dtype=bool)

    # --- PDFs and K fits at the initial and critical states, interior and all
    per_state = {}
    for region_index, suffix in enumerate(REGIONS):
        for state_index, state in enumerate(STATES):
            contact, _, forces, _ = snapshot_data(snapshots[state])
            raw = region_samples(contact, forces, keep_mask(forces, suffix))
            per_state[state, suffix] = state_statistics(raw, bins, value_range, bootstrap,
                                                        (region_index, state_index))

    # --- the critical window pooled: every snapshot written within its strain span
    window_start = float(m["axial_strain"].values.max()) - float(cfg["critical_window_strain"])
    window_snaps = [k for k, strain in enumerate(c["axial_strain"].values) if strain >= window_start] or \
        [snapshots["critical"]]
    per_window = {}
    for region_index, suffix in enumerate(REGIONS):
        blocks = {q: [] for q in QUANTITIES}
        for snap in window_snaps:
            contact, _, forces, _ = snapshot_data(snap)
            raw = region_samples(contact, forces, keep_mask(forces, suffix))
            for q in QUANTITIES:
                part = fit_sample(raw[q])
                blocks[q].append(part.normalised)
        per_window[suffix] = window_statistics(blocks, bins, value_range, bootstrap, (region_index, len(STATES)))

    # --- the dashpot's part of the normal force, every snapshot
    shares = {suffix: np.full((len(target), 3), np.nan) for suffix in REGIONS}
    for snap in range(len(target)):
        _, _, forces, _ = snapshot_data(snap)
        for suffix in REGIONS:
            use = forces["solid_pair"] & keep_mask(forces, suffix)
            dominant, share = viscous_shares(forces["elastic"][use], forces["viscous"][use], forces["total"][use])
            shares[suffix][snap] = (dominant, share, use.sum())

    shape = (len(STATES), len(QUANTITIES))

    def table(key, suffix=""):
        return np.array([[per_state[s, suffix][q][key] for q in QUANTITIES] for s in STATES],
                        dtype=float).reshape(shape)

    edges = bin_edges(bins, value_range)
    pdf = {suffix: np.array([[per_state[s, suffix][q]["pdf"] for q in QUANTITIES] for s in STATES])
           for suffix in REGIONS}

    # --- sizes (eq 18 from the sample's actual diameters)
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

    # --- particle stresses and principal directions at 0, peak and critical: interior and all particles,
    # from the total forces and from the forces without their dashpot part
    direction_snapshots = [nearest_snapshot(target, 0.0), nearest_snapshot(target, cfg["peak_strain"]),
                           len(target) - 1]
    n_theta = int(cfg["direction_bins"])
    variants = [(v, r) for v in FORCE_VARIANTS for r in REGIONS]
    p_theta = {key: np.full((3, 2, n_theta), np.nan) for key in variants}
    n_sign = {key: np.zeros((3, 2), dtype=np.int64) for key in variants}
    n_unloaded = {key: np.zeros(3, dtype=np.int64) for key in variants}
    mean_particle_stress = {key: np.full(3, np.nan) for key in variants}
    for k, snap in enumerate(direction_snapshots):
        contact, particle, forces, interior = snapshot_data(snap)
        for variant in FORCE_VARIANTS:
            sigma = particle_stresses(contact, particle, None if variant == "" else forces["static_force_on_i"])
            for region in REGIONS:
                use = interior if region == "" else np.ones(len(sigma), dtype=bool)
                (p_theta[variant, region][k], n_sign[variant, region][k], n_unloaded[variant, region][k],
                 mean_particle_stress[variant, region][k]) = direction_statistics(sigma, use, n_theta)
    n_interior = np.array([int(snapshot_data(snap)[3].sum()) for snap in direction_snapshots])
    theta_edges = np.linspace(0, np.pi, n_theta + 1)

    # --- void ratio away from the wall layers (the whole-cell e of the macro series includes them)
    n_shells = int(round(PROFILE_DEPTH_DIAMETERS / PROFILE_SHELL_DIAMETERS))
    wall_layer = {s: snapshot_wall_layer(p, snapshots[s], boxes, d_unit, n_shells, margin) for s in STATES}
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
                         {"description": "overlap delta/mean; normal force Fn/mean; tangential force Ft/mean; "
                                         "normal_force_elastic: Fn without its dashpot part / its mean"}),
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
            "snapshot": ("snapshot", np.arange(len(target))),
            "snapshot_target_strain": ("snapshot", np.asarray(target, dtype=float),
                                       {"units": "1", "description": "requested strain of each snapshot"}),
            "snapshot_axial_strain": ("snapshot", np.asarray(c["axial_strain"].values, dtype=float),
                                      {"units": "1", "description": "axial strain when the snapshot was written"}),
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
               "analysis_config": json.dumps(cfg, sort_keys=True), "psd": json.dumps(psd or {}, sort_keys=True),
               "statistics_region": "variables without suffix: interior interactions and particles (centres "
                                    "interior_margin or more from every wall); suffix _all: every one",
               "normal_force_elastic": "total normal force without its dashpot part: the contact law of the "
                                       "overlap, minus the capillary pull in wet runs (ftmodes.analysis.contact_law)",
               "contact_law": law.model + (" + capillary/toroidal" if law.wet else "")},
    )

    def put(name, dims, values, units, description):
        ds[name] = (dims, np.asarray(values), {"units": units, "description": description})

    for suffix, region in REGIONS.items():
        where = (f" over the interior (interactions of two particles whose centres lie interior_margin or more "
                 f"from every wall)" if suffix == "" else " over every particle-particle interaction")
        put(f"pdf{suffix}", ("state", "quantity", "bin"), pdf[suffix], "1",
            "probability density of the normalised quantity" + where + "; counts / (N_all * bin width), N_all "
            "the whole sample (out-of-range values included), so sum(pdf) * width = fraction_in_range")
        put(f"mean_value{suffix}", ("state", "quantity"), table("mean", suffix),
            "m (overlap), N (forces): see quantity_units", "mean used for the normalisation (whole sample)" + where)
        put(f"n_samples{suffix}", ("state", "quantity"), table("n", suffix), "1", "sample size N_all" + where)
        put(f"fraction_below_range{suffix}", ("state", "quantity"), table("below", suffix), "1",
            "fraction of normalised values below pdf_range (tensile normal forces for the default range from 0)")
        put(f"fraction_above_range{suffix}", ("state", "quantity"), table("above", suffix), "1",
            "fraction above pdf_range")
        put(f"fraction_in_range{suffix}", ("state", "quantity"), 1 - table("below", suffix) - table("above", suffix),
            "1", "integral of pdf over the range")
        put(f"tensile_fraction{suffix}", ("state",), [per_state[s, suffix]["tensile_fraction"] for s in STATES], "1",
            "fraction of the normal-force sample (particle-particle interactions, capillary-only bridges "
            "included) with a tensile (negative) normal force" + where)
        put(f"n_fit_samples{suffix}", ("state", "quantity"), table("n_fit", suffix), "1",
            "positive values used by the K fits")
        put(f"fraction_excluded_from_fit{suffix}", ("state", "quantity"), table("fraction_excluded", suffix), "1",
            "fraction of the sample left out of the K fits (values <= 0: tensile normal forces, zero forces)")
        put(f"fit_mean_value{suffix}", ("state", "quantity"), table("fit_mean", suffix),
            "m (overlap), N (forces): see quantity_units",
            "mean of the positive part of the sample: the normalisation of the K fits")
        for estimator, description in ESTIMATORS.items():
            what = f"K, {description}" + where
            put(f"{estimator}{suffix}", ("state", "quantity"), table(estimator, suffix), "1", what)
            ds[f"{estimator}{suffix}"].attrs["estimator"] = description
            for bound in ("low", "high"):
                put(f"{estimator}{suffix}_ci_{bound}", ("state", "quantity"),
                    table(f"{estimator}_ci_{bound}", suffix), "1",
                    f"{bound} end of the {bootstrap['confidence']:.0%} percentile bootstrap interval of "
                    f"{estimator}{suffix} ({bootstrap['replicates']} resamples of the contacts)")
            put(f"{estimator}{suffix}_without_weakest", ("state", "quantity"),
                table(f"{estimator}_without_weakest", suffix), "1",
                f"{estimator}{suffix} refitted without the weakest {bootstrap['weak_fraction']:.0%} of the fit "
                "sample (sensitivity to the weak contacts)")
            window = per_window[suffix]
            put(f"{estimator}{suffix}_window", ("quantity",),
                [window[q][f"{estimator}_window"] for q in QUANTITIES], "1",
                f"{estimator}{suffix} of the critical window's snapshots pooled (each / its own mean)")
            for bound in ("low", "high"):
                put(f"{estimator}{suffix}_window_ci_{bound}", ("quantity",),
                    [window[q][f"{estimator}_window_ci_{bound}"] for q in QUANTITIES], "1",
                    f"{bound} end of the {bootstrap['confidence']:.0%} two-level bootstrap interval of "
                    f"{estimator}{suffix}_window (snapshots, then contacts)")
        put(f"viscous_dominant_fraction{suffix}", ("snapshot",), shares[suffix][:, 0], "1",
            "share of the solid particle-particle contacts whose dashpot part of the normal force exceeds its "
            "elastic part in magnitude" + where)
        put(f"viscous_force_share{suffix}", ("snapshot",), shares[suffix][:, 1], "1",
            "sum |dashpot part| / sum |total normal force| over the solid particle-particle contacts" + where)
        put(f"n_solid_contacts{suffix}", ("snapshot",), shares[suffix][:, 2].astype(np.int64), "1",
            "solid particle-particle contacts behind viscous_*" + where)
    put("n_window_snapshots", (), len(window_snaps), "1", "snapshots pooled in the *_window K")
    put("K_eq18", (), k18, "1", "eq 18: 1.5 (2/3)^((d_max - d_min)/d_mean) from the sample's diameters")
    put("K_eq18_nominal", (), k18_nominal, "1", "eq 18 from the configured PSD ratios (max - min)")
    for key in ("d_min", "d_max", "d_mean"):
        put(key, (), size[key], "m", f"{key} particle diameter (d_mean: number mean) of the initial snapshot")
    for variant, region in variants:
        suffix = variant + region
        where = (" interior particles (centre interior_margin or more from every wall)" if region == ""
                 else " all particles") + (", stresses from the forces without their dashpot part"
                                           if variant else ", stresses from the total forces")
        put(f"p_theta{suffix}", ("direction_strain", "sign", "theta_bin"), p_theta[variant, region], "1/sr",
            "eq 20: density per unit solid angle of major principal directions (+v and -v, N = 2 x particles of "
            "that sign); isotropic = 1/(4 pi);" + where)
        put(f"n_particles_sign{suffix}", ("direction_strain", "sign"), n_sign[variant, region], "1",
            "particles in each sign class;" + where)
        put(f"n_particles_unloaded{suffix}", ("direction_strain",), n_unloaded[variant, region], "1",
            "particles without interactions;" + where)
        put(f"mean_particle_stress{suffix}", ("direction_strain",), mean_particle_stress[variant, region], "Pa",
            "mean over particles of tr(sigma^P)/3 (compression positive);" + where)
    put("n_interior_particles", ("direction_strain",), n_interior, "1",
        "particles whose centre lies interior_margin or more from every wall")
    for q in QUANTITIES:
        samples = per_state["critical", ""][q]["samples"]
        ds[f"critical_samples_{q}"] = (f"critical_sample_{q}", samples,
                                       {"units": "1", "description": f"normalised {q} of every interior "
                                        "interaction used in the critical-state pdf (for KS tests)"})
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
    put("interior_margin", (), margin, "m", "distance from every wall to the interior region of e_*_interior and "
        "of the interior statistics (analysis.interior_margin_diameters x material.mean_diameter_m of the run's "
        "config, else x the number-mean diameter)")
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
