"""Statistics of one run -> ``analysis.nc`` (structure documented in docs/analysis.md)."""

from __future__ import annotations

import json
from dataclasses import dataclass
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
from ftmodes.analysis.micromechanics import MICRO_DEFAULTS, snapshot_micromechanics
from ftmodes.analysis.packing import (INTERIOR_MARGIN_DIAMETERS, interior_bounds, interior_particles,
                                      interior_void_ratio, wall_distance_profile)
from ftmodes.analysis.particle_stress import (direction_density, major_principal_directions, mean_stress,
                                              particle_stress_tensors)
from ftmodes.io.netcdf import run_attributes, write_atomic

STATES = ("initial", "critical")
#: solid-fraction profile near the walls: shells of this width (in d̄) down to this depth
PROFILE_SHELL_DIAMETERS, PROFILE_DEPTH_DIAMETERS = 0.25, 3.0
PROFILE_SHELLS = int(round(PROFILE_DEPTH_DIAMETERS / PROFILE_SHELL_DIAMETERS))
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
                     "weak_force_fraction": 0.01, **MICRO_DEFAULTS}
#: region suffixes of analysis.nc: "" the interior (the default statistics), "_all" every particle/contact
REGIONS = {"": "interior", "_all": "all"}
#: force variants of the particle stresses: "" the total force, "_elastic" without the dashpot part
FORCE_VARIANTS = {"": "total", "_elastic": "elastic"}


def analysis_settings(analysis_config: dict[str, Any] | None) -> tuple[dict[str, Any], int, tuple, dict[str, Any]]:
    """(the analysis config with its defaults, pdf bins, pdf range, bootstrap settings); checks the confidence."""
    cfg = {**ANALYSIS_DEFAULTS, **(analysis_config or {})}
    bins, value_range = int(cfg["pdf_bins"]), tuple(float(v) for v in cfg["pdf_range"])
    bootstrap = {"seed": int(cfg["bootstrap_seed"]), "replicates": int(cfg["bootstrap_replicates"]),
                 "confidence": float(cfg["confidence"]), "weak_fraction": float(cfg["weak_force_fraction"])}
    if not 0 < bootstrap["confidence"] < 1:
        raise ValueError(f"analysis.confidence = {bootstrap['confidence']}: must lie in (0, 1)")
    return cfg, bins, value_range, bootstrap


def load_run(macro, contacts, particles) -> tuple[xr.Dataset, xr.Dataset, xr.Dataset]:
    """The run's macro, contacts and particles files, loaded into memory (the files are closed again)."""
    with xr.open_dataset(macro) as m, xr.open_dataset(contacts) as c, xr.open_dataset(particles) as p:
        return m.load(), c.load(), p.load()


def wall_boxes(particles: xr.Dataset, source: str, n_snapshots: int) -> list[dict]:
    """The walls' box at every snapshot (attribute ``box_at_snapshot``)."""
    boxes = json.loads(particles.attrs.get("box_at_snapshot", "[]"))
    if len(boxes) < n_snapshots:
        raise ValueError(f"{source}: attribute 'box_at_snapshot' records {len(boxes)} wall boxes for "
                         f"{n_snapshots} snapshots; the interior statistics need the walls of every snapshot")
    return boxes


class SnapshotData:
    """(contacts, particles, force parts, interior particle mask) of a snapshot, computed once each."""

    def __init__(self, contacts: xr.Dataset, particles: xr.Dataset, boxes: list[dict], margin: float,
                 law: ContactLaw):
        self.contacts, self.particles, self.boxes, self.margin, self.law = contacts, particles, boxes, margin, law
        self._cache: dict[int, tuple] = {}

    def __call__(self, snapshot: int) -> tuple:
        if snapshot not in self._cache:
            contact = snapshot_contacts(self.contacts, snapshot)
            particle = snapshot_particles(self.particles, snapshot)
            interior = interior_particles(particle["position"], self.boxes[snapshot], self.margin)
            self._cache[snapshot] = (contact, particle, snapshot_forces(contact, particle, self.law, interior),
                                     interior)
        return self._cache[snapshot]


def region_mask(forces: dict[str, np.ndarray], suffix: str) -> np.ndarray:
    """The interactions of a region (REGIONS): the interior ones for "", every one for "_all"."""
    return forces["interior"] if suffix == "" else np.ones(forces["total"].shape, dtype=bool)


def per_state_statistics(snapshot_data: SnapshotData, snapshots: dict[str, int], bins: int, value_range,
                         bootstrap: dict[str, Any]) -> dict[tuple[str, str], dict[str, Any]]:
    """``state_statistics`` at the initial and critical states, interior and all, keyed (state, suffix)."""
    per_state = {}
    for region_index, suffix in enumerate(REGIONS):
        for state_index, state in enumerate(STATES):
            contact, _, forces, _ = snapshot_data(snapshots[state])
            raw = region_samples(contact, forces, region_mask(forces, suffix))
            per_state[state, suffix] = state_statistics(raw, bins, value_range, bootstrap,
                                                        (region_index, state_index))
    return per_state


def critical_window_snapshots(macro_strain: np.ndarray, snapshot_strain: np.ndarray, window_strain: float,
                              critical: int) -> list[int]:
    """Every snapshot written within the critical window's strain span (else the critical snapshot alone)."""
    window_start = float(macro_strain.max()) - float(window_strain)
    return [k for k, strain in enumerate(snapshot_strain) if strain >= window_start] or [critical]


def pooled_window_statistics(snapshot_data: SnapshotData, window_snapshots: list[int], bins: int, value_range,
                             bootstrap: dict[str, Any]) -> dict[str, dict[str, dict[str, float]]]:
    """``window_statistics`` of the critical window's snapshots pooled, per region suffix."""
    per_window = {}
    for region_index, suffix in enumerate(REGIONS):
        blocks = {q: [] for q in QUANTITIES}
        for snapshot in window_snapshots:
            contact, _, forces, _ = snapshot_data(snapshot)
            raw = region_samples(contact, forces, region_mask(forces, suffix))
            for q in QUANTITIES:
                blocks[q].append(fit_sample(raw[q]).normalised)
        per_window[suffix] = window_statistics(blocks, bins, value_range, bootstrap, (region_index, len(STATES)))
    return per_window


def viscous_share_series(snapshot_data: SnapshotData, n_snapshots: int) -> dict[str, np.ndarray]:
    """The dashpot's part of the normal force, every snapshot: per region suffix an array (snapshot x
    [viscous-dominant fraction, viscous force share, solid particle-particle contacts])."""
    shares = {suffix: np.full((n_snapshots, 3), np.nan) for suffix in REGIONS}
    for snapshot in range(n_snapshots):
        _, _, forces, _ = snapshot_data(snapshot)
        for suffix in REGIONS:
            use = forces["solid_pair"] & region_mask(forces, suffix)
            dominant, share = viscous_shares(forces["elastic"][use], forces["viscous"][use], forces["total"][use])
            shares[suffix][snapshot] = (dominant, share, use.sum())
    return shares


def macro_critical_state(macro: xr.Dataset, window_strain: float) -> tuple[dict[str, Any], float, float]:
    """(critical state with its stationarity check, mean coordination number, mean degree of saturation (NaN:
    dry)) over the critical window of the macro series."""
    strain = macro["axial_strain"].values
    crit = critical_state(strain, macro["stress_ratio"].values, macro["void_ratio"].values, float(window_strain))
    window = strain >= strain.max() - float(window_strain)
    coordination = float(macro["coordination_number"].values[window].mean())
    saturation = (float(macro["degree_of_saturation"].values[window].mean())
                  if "degree_of_saturation" in macro else float("nan"))
    return crit, coordination, saturation


def principal_direction_statistics(snapshot_data: SnapshotData, direction_snapshots: list[int],
                                   n_theta: int) -> dict[str, Any]:
    """Particle stresses and principal directions (``direction_statistics``) at the ``direction_snapshots``:
    interior and all particles, from the total forces and from the forces without their dashpot part; each
    of p_theta, n_sign, n_unloaded, mean_particle_stress keyed (force variant, region suffix)."""
    variants = [(v, r) for v in FORCE_VARIANTS for r in REGIONS]
    n_strains = len(direction_snapshots)
    p_theta = {key: np.full((n_strains, len(SIGNS), n_theta), np.nan) for key in variants}
    n_sign = {key: np.zeros((n_strains, len(SIGNS)), dtype=np.int64) for key in variants}
    n_unloaded = {key: np.zeros(n_strains, dtype=np.int64) for key in variants}
    mean_particle_stress = {key: np.full(n_strains, np.nan) for key in variants}
    for k, snapshot in enumerate(direction_snapshots):
        contact, particle, forces, interior = snapshot_data(snapshot)
        for variant in FORCE_VARIANTS:
            sigma = particle_stresses(contact, particle, None if variant == "" else forces["static_force_on_i"])
            for region in REGIONS:
                use = interior if region == "" else np.ones(len(sigma), dtype=bool)
                (p_theta[variant, region][k], n_sign[variant, region][k], n_unloaded[variant, region][k],
                 mean_particle_stress[variant, region][k]) = direction_statistics(sigma, use, n_theta)
    return {"variants": variants, "p_theta": p_theta, "n_sign": n_sign, "n_unloaded": n_unloaded,
            "mean_particle_stress": mean_particle_stress,
            "n_interior": np.array([int(snapshot_data(snapshot)[3].sum()) for snapshot in direction_snapshots])}


def critical_contact_counts(contacts: xr.Dataset, particles: xr.Dataset, critical: int) -> dict[str, Any]:
    """Touching contacts, capillary-only bridges and particles of the critical snapshot (the contacts'
    own coordination number, a cross-check of the macro series)."""
    crit_contacts = snapshot_contacts(contacts, critical)
    return {"touching": (crit_contacts["kind"] == 0).sum(), "bridges": (crit_contacts["kind"] == 1).sum(),
            "n_particles": len(snapshot_particles(particles, critical)["id"])}


#: per-snapshot scalars of ``micromechanics.snapshot_micromechanics`` in analysis.nc: (units, description)
MICRO_SCALARS = {
    "sigma_p": ("Pa", "Love-Weber mean stress tr(sigma)/3 from every interaction (contacts, bridges, walls)"),
    "sigma_q": ("Pa", "Love-Weber deviator sigma_zz - (sigma_xx + sigma_yy)/2"),
    "sigma_q_p": ("1", "Love-Weber q/p"),
    "sigma_capillary_p": ("Pa", "mean stress of the capillary forces of every bridge (touching or not); "
                                "negative: tensile"),
    "sigma_capillary_q": ("Pa", "deviator of the capillary stress"),
    "sigma_capillary_q_p": ("1", "q/p of the capillary stress"),
    "sigma_contact_p": ("Pa", "mean stress of the contact forces (sigma - sigma_capillary)"),
    "sigma_contact_q": ("Pa", "deviator of the contact stress"),
    "sigma_contact_q_p": ("1", "q/p of the contact stress"),
    "sigma_strong_p": ("Pa", "mean-stress contribution of the strong network (normal contact force above "
                             "strong_force_threshold x its mean)"),
    "sigma_strong_q": ("Pa", "deviator contribution of the strong network"),
    "sigma_weak_p": ("Pa", "mean-stress contribution of the weak network (the rest: sigma_strong + sigma_weak "
                           "= sigma)"),
    "sigma_weak_q": ("Pa", "deviator contribution of the weak network"),
    "a_c_axial": ("1", "contact-normal anisotropy a_c = A_zz - (A_xx + A_yy)/2 of a^c = (15/2) dev phi"),
    "a_n_axial": ("1", "normal-force anisotropy a_n (direction-averaged, Ouadfel & Rothenburg 2001)"),
    "a_t_axial": ("1", "tangential-force anisotropy a_t"),
    "a_l_axial": ("1", "branch-length anisotropy a_l"),
    "a_c_axial_stderr": ("1", "standard error of a_c_axial (bootstrap of the contacts, bootstrap_replicates)"),
    "a_n_axial_stderr": ("1", "standard error of a_n_axial (bootstrap of the contacts)"),
    "a_t_axial_stderr": ("1", "standard error of a_t_axial (bootstrap of the contacts)"),
    "a_l_axial_stderr": ("1", "standard error of a_l_axial (bootstrap of the contacts)"),
    "a_c_invariant": ("1", "sign(A_zz) sqrt(3/2 A:A) of a^c"),
    "a_n_invariant": ("1", "sign(A_zz) sqrt(3/2 A:A) of a^n"),
    "a_t_invariant": ("1", "sign(A_zz) sqrt(3/2 A:A) of a^t"),
    "f0": ("N", "direction-averaged mean normal contact force f0 = tr F^n"),
    "q_p_sff": ("1", "stress-force-fabric prediction (2/5)(a_c + a_n + a_t)"),
    "q_p_sff_branch": ("1", "stress-force-fabric prediction with the branch-length term (2/5)(a_c + a_l + a_n + a_t)"),
    "n_contacts": ("1", "solid particle-particle contacts behind the fabric and anisotropies"),
    "mean_contact_normal_force": ("N", "mean normal contact force (capillary part removed) of those contacts"),
    "strong_contact_fraction": ("1", "share of the contacts in the strong network"),
    "sliding_fraction": ("1", "share of the contacts at the Coulomb limit"),
    "sliding_fraction_strong": ("1", "share of the strong network's contacts at the Coulomb limit"),
    "sliding_fraction_weak": ("1", "share of the weak network's contacts at the Coulomb limit"),
    "sliding_share_weak": ("1", "share of the sliding contacts that belong to the weak network"),
    "a_c_strong_axial": ("1", "contact-normal anisotropy a_c of the strong network's contacts"),
    "a_c_weak_axial": ("1", "contact-normal anisotropy a_c of the weak network's contacts"),
    "n_bridges": ("1", "particle-particle interactions with a capillary force (touching or not)"),
    "chi_bishop": ("1", "Bishop-type parameter -sigma_capillary_p / suction (NaN: dry)"),
    "wall_relative_difference_axial": ("1", "(Love-Weber sigma_zz - wall sigma1) / sigma1 at the nearest macro row"),
    "wall_relative_difference_lateral": ("1", "(Love-Weber (sigma_xx + sigma_yy)/2 - wall (sigma2 + sigma3)/2) / "
                                              "((sigma2 + sigma3)/2) at the nearest macro row"),
}
#: per-snapshot tensors of ``snapshot_micromechanics`` in analysis.nc: (units, description)
MICRO_TENSORS = {
    "sigma": ("Pa", "Love-Weber stress -(1/V) sum lever (x) F, every interaction, compression positive"),
    "sigma_capillary": ("Pa", "Love-Weber stress of the capillary forces alone"),
    "sigma_contact": ("Pa", "Love-Weber stress of the contact forces (sigma - sigma_capillary)"),
    "sigma_strong": ("Pa", "Love-Weber stress of the strong network"),
    "phi": ("1", "contact-normal fabric <n (x) n> of the solid particle-particle contacts"),
    "phi_strong": ("1", "fabric of the strong network's contacts"),
    "phi_weak": ("1", "fabric of the weak network's contacts"),
}


def _nearest_rows(macro_steps: np.ndarray, steps: np.ndarray) -> np.ndarray:
    macro_steps = np.asarray(macro_steps, dtype=float)
    return np.array([int(np.argmin(np.abs(macro_steps - float(s)))) for s in steps], dtype=np.int64)


def micromechanics_series(snapshot_data: SnapshotData, n_snapshots: int, macro: xr.Dataset, steps: np.ndarray,
                          friction: float, cfg: dict[str, Any]) -> dict[str, dict[str, np.ndarray]]:
    """``micromechanics.snapshot_micromechanics`` at every snapshot, per region suffix (the interior: its
    particles' interactions with their levers over the interior box's volume; all: every interaction over
    the walls' box): each scalar (snapshot,) and tensor (snapshot, 3, 3), plus the wall comparison and the
    Bishop-type parameter."""
    law, boxes, margin = snapshot_data.law, snapshot_data.boxes, snapshot_data.margin
    rows = _nearest_rows(macro["step"].values, steps)
    wall_axial = macro["sigma1"].values[rows]
    wall_lateral = 0.5 * (macro["sigma2"].values[rows] + macro["sigma3"].values[rows])
    series = {suffix: {} for suffix in REGIONS}
    for snapshot in range(n_snapshots):
        contact, particle, forces, interior = snapshot_data(snapshot)
        index_i, index_j = particle_indices(contact, particle)
        wall = contact["kind"] == WALL_KIND
        radius = particle["radius"]
        radius_j = np.where(wall, np.inf, radius[np.maximum(index_j, 0)])
        for suffix in REGIONS:
            if suffix == "":
                lo, hi = interior_bounds(boxes[snapshot], margin)
                counts_i, counts_j = interior[index_i], interior[np.maximum(index_j, 0)] & ~wall
            else:
                lo, hi = interior_bounds(boxes[snapshot], 0.0)
                counts_i, counts_j = np.ones(len(index_i), dtype=bool), ~wall
            result = snapshot_micromechanics(
                contact["branch"], contact["force_normal"] + contact["force_tangential"], contact["kind"],
                contact["overlap"], radius[index_i], radius_j, forces["capillary"], counts_i, counts_j,
                float(np.prod(hi - lo)), friction, float(cfg["strong_force_threshold"]),
                float(cfg["sliding_tolerance"]), WALL_KIND, int(cfg["bootstrap_replicates"]),
                np.random.default_rng([int(cfg["bootstrap_seed"]), snapshot, len(suffix)]))
            sigma = result["sigma"]
            result["wall_relative_difference_axial"] = float(sigma[2, 2] / wall_axial[snapshot] - 1.0)
            result["wall_relative_difference_lateral"] = float(0.5 * (sigma[0, 0] + sigma[1, 1])
                                                               / wall_lateral[snapshot] - 1.0)
            result["chi_bishop"] = (-result["sigma_capillary_p"] / law.suction_pa if law.wet else float("nan"))
            for name in (*MICRO_SCALARS, *MICRO_TENSORS):
                value = result[name]
                store = series[suffix].setdefault(name, np.full((n_snapshots, *np.shape(value)), np.nan))
                store[snapshot] = value
    series["wall"] = {"sigma1": wall_axial, "sigma2": macro["sigma2"].values[rows],
                      "sigma3": macro["sigma3"].values[rows], "macro_row": rows,
                      "degree_of_saturation": (macro["degree_of_saturation"].values[rows]
                                               if "degree_of_saturation" in macro else np.full(len(rows), np.nan))}
    return series


def _friction(config: dict[str, Any], source: str) -> float:
    try:
        return float(config["material"]["friction"])
    except (KeyError, TypeError):
        raise ValueError(f"{source}: key 'material.friction' missing (needed for the sliding contacts)") from None


@dataclass
class RunStatistics:
    """Every statistic of one run, before it is laid out as analysis.nc (``analysis_dataset``)."""

    cfg: dict[str, Any]
    psd: dict[str, Any] | None
    bins: int
    value_range: tuple
    bootstrap: dict[str, Any]
    law: ContactLaw
    run_description: dict[str, Any]
    target_strain: np.ndarray
    snapshot_axial_strain: np.ndarray
    snapshots: dict[str, int]
    size: dict[str, float]
    margin: float
    per_state: dict
    window_snapshots: list[int]
    per_window: dict
    shares: dict[str, np.ndarray]
    k18: float
    k18_nominal: float
    crit: dict[str, Any]
    coordination: float
    saturation: float
    direction_snapshots: list[int]
    n_theta: int
    directions: dict[str, Any]
    e_interior: dict[str, float]
    wall_profile: np.ndarray
    critical_contacts: dict[str, Any]
    micro: dict[str, dict[str, np.ndarray]]


def run_statistics(macro, contacts, particles, analysis_config: dict[str, Any] | None,
                   psd: dict[str, Any] | None) -> RunStatistics:
    """Compute every per-run statistic of the paper from the run's macro, contacts and particles files."""
    cfg, bins, value_range, bootstrap = analysis_settings(analysis_config)
    m, c, p = load_run(macro, contacts, particles)
    target = c["target_strain"].values
    snapshots = {"initial": nearest_snapshot(target, 0.0), "critical": len(target) - 1}
    run_config = _run_config(c, str(contacts))
    law = ContactLaw.from_run_config(run_config, f"{contacts}: attribute 'config'")
    friction = _friction(run_config, f"{contacts}: attribute 'config'")

    # --- the interior region (box of the walls shrunk by the margin): one definition for e and statistics
    size = diameters(snapshot_particles(p, snapshots["initial"])["radius"])
    d_ref = _configured_mean_diameter(p)
    d_unit = d_ref if np.isfinite(d_ref) else size["d_mean"]
    margin = float(cfg["interior_margin_diameters"]) * d_unit
    boxes = wall_boxes(p, str(particles), len(target))
    snapshot_data = SnapshotData(c, p, boxes, margin, law)

    per_state = per_state_statistics(snapshot_data, snapshots, bins, value_range, bootstrap)
    window_snapshots = critical_window_snapshots(m["axial_strain"].values, c["axial_strain"].values,
                                                 cfg["critical_window_strain"], snapshots["critical"])
    per_window = pooled_window_statistics(snapshot_data, window_snapshots, bins, value_range, bootstrap)
    shares = viscous_share_series(snapshot_data, len(target))
    # --- sizes (eq 18 from the sample's actual diameters)
    k18 = k_eq18(size["d_max"], size["d_min"], size["d_mean"])
    k18_nominal = (k_eq18(psd["max_ratio"], psd["min_ratio"], 1.0) if psd and "max_ratio" in psd
                   else float("nan"))
    crit, coordination, saturation = macro_critical_state(m, cfg["critical_window_strain"])
    # --- particle stresses and principal directions at 0, peak and critical
    direction_snapshots = [nearest_snapshot(target, 0.0), nearest_snapshot(target, cfg["peak_strain"]),
                           len(target) - 1]
    n_theta = int(cfg["direction_bins"])
    directions = principal_direction_statistics(snapshot_data, direction_snapshots, n_theta)
    # --- void ratio away from the wall layers (the whole-cell e of the macro series includes them)
    wall_layer = {s: snapshot_wall_layer(p, snapshots[s], boxes, d_unit, PROFILE_SHELLS, margin) for s in STATES}
    # --- micromechanics of every snapshot (Love-Weber stress, fabric, anisotropies, strong/weak, capillary)
    micro = micromechanics_series(snapshot_data, len(target), m, c["step"].values, friction, cfg)
    return RunStatistics(
        cfg=cfg, psd=psd, bins=bins, value_range=value_range, bootstrap=bootstrap, law=law,
        run_description={k: v for k, v in m.attrs.items() if k != "source"},
        target_strain=target, snapshot_axial_strain=c["axial_strain"].values, snapshots=snapshots,
        size=size, margin=margin,
        per_state=per_state, window_snapshots=window_snapshots, per_window=per_window, shares=shares,
        k18=k18, k18_nominal=k18_nominal, crit=crit, coordination=coordination, saturation=saturation,
        direction_snapshots=direction_snapshots, n_theta=n_theta, directions=directions,
        e_interior={s: wall_layer[s][0] for s in STATES},
        wall_profile=np.array([wall_layer[s][1] for s in STATES]),
        critical_contacts=critical_contact_counts(c, p, snapshots["critical"]),
        micro=micro,
    )


# ------------------------------------------------------------------------------ analysis.nc layout


class DatasetLayout:
    """analysis.nc's variables and coordinates gathered as (dims, values, attrs) and made into one Dataset at the
    end: a variable set on a Dataset aligns it against every variable already there, and the ~220 of
    analysis.nc took a quarter of a run's analysis so."""

    def __init__(self, coords: dict, attrs: dict):
        self.data_vars: dict[str, tuple] = {}
        self.coords, self.attrs = dict(coords), dict(attrs)

    def __setitem__(self, name: str, variable: tuple) -> None:
        self.data_vars[name] = variable

    def dataset(self) -> xr.Dataset:
        return xr.Dataset(self.data_vars, coords=self.coords, attrs=self.attrs)


def put(ds: DatasetLayout, name: str, dims, values, units: str, description: str, **attrs) -> None:
    """Store ``values`` as variable ``name`` of ``ds`` with its units, description and any other attributes."""
    ds[name] = (dims, np.asarray(values), {"units": units, "description": description, **attrs})


def state_quantity_table(stats: RunStatistics, key: str, suffix: str = "") -> np.ndarray:
    """(state x quantity) array of one entry of ``state_statistics``."""
    return np.array([[stats.per_state[s, suffix][q][key] for q in QUANTITIES] for s in STATES],
                    dtype=float).reshape((len(STATES), len(QUANTITIES)))


def _state_coordinates(stats: RunStatistics) -> dict[str, tuple]:
    """Coordinates of the states, quantities and pdf bins."""
    edges = bin_edges(stats.bins, stats.value_range)
    return {
        "state": ("state", list(STATES), {"description": "initial: snapshot nearest 0 strain; critical: last"}),
        "quantity": ("quantity", list(QUANTITIES),
                     {"description": "overlap delta/mean; normal force Fn/mean; tangential force Ft/mean; "
                                     "normal_force_elastic: Fn without its dashpot part / its mean"}),
        "quantity_units": ("quantity", [QUANTITY_UNITS[q] for q in QUANTITIES],
                           {"description": "units of mean_value per quantity"}),
        "bin": ("bin", np.arange(stats.bins)),
        "bin_lower": ("bin", edges[:-1], {"units": "1", "description": "lower edge (normalised value)"}),
        "bin_upper": ("bin", edges[1:], {"units": "1", "description": "upper edge (normalised value)"}),
        "bin_center": ("bin", 0.5 * (edges[:-1] + edges[1:]), {"units": "1", "description": "bin centre"}),
        "state_snapshot_strain": ("state", [float(stats.snapshot_axial_strain[stats.snapshots[s]]) for s in STATES],
                                  {"units": "1", "description": "axial strain of the snapshot used"}),
    }


def _snapshot_coordinates(stats: RunStatistics) -> dict[str, tuple]:
    """Coordinates of the direction snapshots, every snapshot, the sign classes, wall shells and θ bins."""
    target, axial = stats.target_strain, stats.snapshot_axial_strain
    theta_edges = np.linspace(0, np.pi, stats.n_theta + 1)
    return {
        "direction_strain": ("direction_strain", [float(target[i]) for i in stats.direction_snapshots],
                             {"units": "1", "description": "requested strain of the snapshot used "
                                                           "(nearest to 0, peak_strain, and the last)"}),
        "direction_axial_strain": ("direction_strain", [float(axial[i]) for i in stats.direction_snapshots],
                                   {"units": "1", "description": "axial strain when that snapshot was written"}),
        "direction_role": ("direction_strain", ["initial", "peak", "critical"]),
        "snapshot": ("snapshot", np.arange(len(target))),
        "snapshot_target_strain": ("snapshot", np.asarray(target, dtype=float),
                                   {"units": "1", "description": "requested strain of each snapshot"}),
        "snapshot_axial_strain": ("snapshot", np.asarray(axial, dtype=float),
                                  {"units": "1", "description": "axial strain when the snapshot was written"}),
        "sign": ("sign", list(SIGNS), {"description": "compressive: mean particle stress > 0; tensile: < 0"}),
        "wall_distance": ("wall_distance", (np.arange(PROFILE_SHELLS) + 0.5) * PROFILE_SHELL_DIAMETERS,
                          {"units": "1", "description": "distance from the nearest wall in d̄ "
                                                        "(material.mean_diameter_m), shell centre"}),
        "theta_bin": ("theta_bin", np.arange(stats.n_theta)),
        "theta_center": ("theta_bin", 0.5 * (theta_edges[:-1] + theta_edges[1:]),
                         {"units": "rad", "description": "angle of the major principal direction to z"}),
        "theta_lower": ("theta_bin", theta_edges[:-1], {"units": "rad"}),
        "theta_upper": ("theta_bin", theta_edges[1:], {"units": "rad"}),
    }


def _dataset_attributes(stats: RunStatistics) -> dict[str, Any]:
    return {**run_attributes(stats.run_description),
            "analysis_config": json.dumps(stats.cfg, sort_keys=True),
            "psd": json.dumps(stats.psd or {}, sort_keys=True),
            "statistics_region": "variables without suffix: interior interactions and particles (centres "
                                 "interior_margin or more from every wall); suffix _all: every one",
            "normal_force_elastic": "total normal force without its dashpot part: the contact law of the "
                                    "overlap, minus the capillary pull in wet runs (ftmodes.analysis.contact_law)",
            "contact_law": stats.law.model + (f" + capillary/{stats.law.bridge_law}" if stats.law.wet else "")}


def _region_text(suffix: str) -> str:
    return (" over the interior (interactions of two particles whose centres lie interior_margin or more "
            "from every wall)" if suffix == "" else " over every particle-particle interaction")


def _put_distributions(ds: DatasetLayout, stats: RunStatistics, suffix: str) -> None:
    """pdf, means, sample sizes, range fractions, tensile fraction and fit samples of a region."""
    where = _region_text(suffix)

    def table(key):
        return state_quantity_table(stats, key, suffix)

    pdf = np.array([[stats.per_state[s, suffix][q]["pdf"] for q in QUANTITIES] for s in STATES])
    put(ds, f"pdf{suffix}", ("state", "quantity", "bin"), pdf, "1",
        "probability density of the normalised quantity" + where + "; counts / (N_all * bin width), N_all "
        "the whole sample (out-of-range values included), so sum(pdf) * width = fraction_in_range")
    put(ds, f"mean_value{suffix}", ("state", "quantity"), table("mean"),
        "m (overlap), N (forces): see quantity_units", "mean used for the normalisation (whole sample)" + where)
    put(ds, f"n_samples{suffix}", ("state", "quantity"), table("n"), "1", "sample size N_all" + where)
    put(ds, f"fraction_below_range{suffix}", ("state", "quantity"), table("below"), "1",
        "fraction of normalised values below pdf_range (tensile normal forces for the default range from 0)")
    put(ds, f"fraction_above_range{suffix}", ("state", "quantity"), table("above"), "1",
        "fraction above pdf_range")
    put(ds, f"fraction_in_range{suffix}", ("state", "quantity"), 1 - table("below") - table("above"),
        "1", "integral of pdf over the range")
    put(ds, f"tensile_fraction{suffix}", ("state",),
        [stats.per_state[s, suffix]["tensile_fraction"] for s in STATES], "1",
        "fraction of the normal-force sample (particle-particle interactions, capillary-only bridges "
        "included) with a tensile (negative) normal force" + where)
    put(ds, f"n_fit_samples{suffix}", ("state", "quantity"), table("n_fit"), "1",
        "positive values used by the K fits")
    put(ds, f"fraction_excluded_from_fit{suffix}", ("state", "quantity"), table("fraction_excluded"), "1",
        "fraction of the sample left out of the K fits (values <= 0: tensile normal forces, zero forces)")
    put(ds, f"fit_mean_value{suffix}", ("state", "quantity"), table("fit_mean"),
        "m (overlap), N (forces): see quantity_units",
        "mean of the positive part of the sample: the normalisation of the K fits")


def _put_k_estimates(ds: DatasetLayout, stats: RunStatistics, suffix: str) -> None:
    """K of every estimator of a region: per state with its bootstrap interval and without the weakest
    contacts, and of the critical window pooled with its two-level interval."""
    where, bootstrap, window = _region_text(suffix), stats.bootstrap, stats.per_window[suffix]
    for estimator, description in ESTIMATORS.items():
        name = f"{estimator}{suffix}"
        put(ds, name, ("state", "quantity"), state_quantity_table(stats, estimator, suffix), "1",
            f"K, {description}" + where, estimator=description)
        for bound in ("low", "high"):
            put(ds, f"{name}_ci_{bound}", ("state", "quantity"),
                state_quantity_table(stats, f"{estimator}_ci_{bound}", suffix), "1",
                f"{bound} end of the {bootstrap['confidence']:.0%} percentile bootstrap interval of "
                f"{name} ({bootstrap['replicates']} resamples of the contacts)")
        put(ds, f"{name}_without_weakest", ("state", "quantity"),
            state_quantity_table(stats, f"{estimator}_without_weakest", suffix), "1",
            f"{name} refitted without the weakest {bootstrap['weak_fraction']:.0%} of the fit "
            "sample (sensitivity to the weak contacts)")
        put(ds, f"{name}_window", ("quantity",), [window[q][f"{estimator}_window"] for q in QUANTITIES], "1",
            f"{name} of the critical window's snapshots pooled (each / its own mean)")
        for bound in ("low", "high"):
            put(ds, f"{name}_window_ci_{bound}", ("quantity",),
                [window[q][f"{estimator}_window_ci_{bound}"] for q in QUANTITIES], "1",
                f"{bound} end of the {bootstrap['confidence']:.0%} two-level bootstrap interval of "
                f"{name}_window (snapshots, then contacts)")


def _put_viscous_shares(ds: DatasetLayout, stats: RunStatistics, suffix: str) -> None:
    where, shares = _region_text(suffix), stats.shares[suffix]
    put(ds, f"viscous_dominant_fraction{suffix}", ("snapshot",), shares[:, 0], "1",
        "share of the solid particle-particle contacts whose dashpot part of the normal force exceeds its "
        "elastic part in magnitude" + where)
    put(ds, f"viscous_force_share{suffix}", ("snapshot",), shares[:, 1], "1",
        "sum |dashpot part| / sum |total normal force| over the solid particle-particle contacts" + where)
    put(ds, f"n_solid_contacts{suffix}", ("snapshot",), shares[:, 2].astype(np.int64), "1",
        "solid particle-particle contacts behind viscous_*" + where)


def _put_sizes(ds: DatasetLayout, stats: RunStatistics) -> None:
    put(ds, "n_window_snapshots", (), len(stats.window_snapshots), "1", "snapshots pooled in the *_window K")
    put(ds, "K_eq18", (), stats.k18, "1", "eq 18: 1.5 (2/3)^((d_max - d_min)/d_mean) from the sample's diameters")
    put(ds, "K_eq18_nominal", (), stats.k18_nominal, "1", "eq 18 from the configured PSD ratios (max - min)")
    for key in ("d_min", "d_max", "d_mean"):
        put(ds, key, (), stats.size[key], "m", f"{key} particle diameter (d_mean: number mean) of the initial "
            "snapshot")


def _put_directions(ds: DatasetLayout, stats: RunStatistics) -> None:
    """Eq 20 P(θ), sign classes and mean particle stress of every force variant and region."""
    directions = stats.directions
    for variant, region in directions["variants"]:
        suffix, key = variant + region, (variant, region)
        where = (" interior particles (centre interior_margin or more from every wall)" if region == ""
                 else " all particles") + (", stresses from the forces without their dashpot part"
                                           if variant else ", stresses from the total forces")
        put(ds, f"p_theta{suffix}", ("direction_strain", "sign", "theta_bin"), directions["p_theta"][key], "1/sr",
            "eq 20: density per unit solid angle of major principal directions (+v and -v, N = 2 x particles of "
            "that sign); isotropic = 1/(4 pi);" + where)
        put(ds, f"n_particles_sign{suffix}", ("direction_strain", "sign"), directions["n_sign"][key], "1",
            "particles in each sign class;" + where)
        put(ds, f"n_particles_unloaded{suffix}", ("direction_strain",), directions["n_unloaded"][key], "1",
            "particles without interactions;" + where)
        put(ds, f"mean_particle_stress{suffix}", ("direction_strain",), directions["mean_particle_stress"][key],
            "Pa", "mean over particles of tr(sigma^P)/3 (compression positive);" + where)
    put(ds, "n_interior_particles", ("direction_strain",), directions["n_interior"], "1",
        "particles whose centre lies interior_margin or more from every wall")


def _put_critical_samples(ds: DatasetLayout, stats: RunStatistics) -> None:
    for q in QUANTITIES:
        samples = stats.per_state["critical", ""][q]["samples"]
        ds[f"critical_samples_{q}"] = (f"critical_sample_{q}", samples,
                                       {"units": "1", "description": f"normalised {q} of every interior "
                                        "interaction used in the critical-state pdf (for KS tests)"})


#: the scalars of ``critical.critical_state``: (units, description)
CRITICAL_STATE_SCALARS = {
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


def _put_critical_state(ds: DatasetLayout, stats: RunStatistics) -> None:
    """The macro critical state, the interior void ratios, the wall-layer profile and the coordination."""
    for key, (units, description) in CRITICAL_STATE_SCALARS.items():
        put(ds, key, (), stats.crit[key], units, description)
    put(ds, "coordination_number", (), stats.coordination, "1",
        "mean macro coordination number over the critical window")
    put(ds, "interior_margin", (), stats.margin, "m", "distance from every wall to the interior region of "
        "e_*_interior and of the interior statistics (analysis.interior_margin_diameters x "
        "material.mean_diameter_m of the run's config, else x the number-mean diameter)")
    put(ds, "e_initial_interior", (), stats.e_interior["initial"], "1",
        "void ratio inside the box shrunk by interior_margin, initial snapshot (wall layers excluded)")
    put(ds, "e_critical_interior", (), stats.e_interior["critical"], "1",
        "void ratio inside the box shrunk by interior_margin, last snapshot (wall layers excluded)")
    put(ds, "solid_fraction_wall_profile", ("state", "wall_distance"), stats.wall_profile, "1",
        "solid fraction in shells parallel to the walls (width 0.25 d̄): the wall layer behind e_*_interior")
    put(ds, "degree_of_saturation", (), stats.saturation, "1",
        "mean degree of saturation over the critical window (NaN: dry)")
    counts = stats.critical_contacts
    put(ds, "coordination_number_contacts", (), 2 * counts["touching"] / max(counts["n_particles"], 1), "1",
        "2 x touching particle-particle contacts / particles in the critical snapshot (no walls, no bridges)")
    put(ds, "n_bridges_critical_snapshot", (), counts["bridges"], "1",
        "capillary-only bridges in the critical snapshot")


def micro_variable(name: str) -> str:
    """analysis.nc name of a micromechanics quantity: sigma* -> stress*, phi* -> fabric*."""
    for short, long in (("sigma", "stress"), ("phi", "fabric")):
        if name.startswith(short):
            return long + name[len(short):]
    return name


def _put_micromechanics(ds: DatasetLayout, stats: RunStatistics) -> None:
    """The per-snapshot micromechanics of both regions, the wall stresses they are compared with."""
    ds.coords["axis_a"] = ("axis_a", ["x", "y", "z"], {"description": "first tensor index (lever / normal)"})
    ds.coords["axis_b"] = ("axis_b", ["x", "y", "z"], {"description": "second tensor index (force / normal)"})
    for suffix in REGIONS:
        where = (" over the interior (its particles' interactions, levers from their centres, volume of the "
                 "interior box)" if suffix == "" else " over every interaction (volume of the walls' box)")
        for name, (units, description) in MICRO_SCALARS.items():
            put(ds, f"{micro_variable(name)}{suffix}", ("snapshot",), stats.micro[suffix][name], units,
                description + where)
        for name, (units, description) in MICRO_TENSORS.items():
            put(ds, f"{micro_variable(name)}_tensor{suffix}", ("snapshot", "axis_a", "axis_b"),
                stats.micro[suffix][name], units, description + where)
    wall = stats.micro["wall"]
    for key in ("sigma1", "sigma2", "sigma3"):
        put(ds, f"wall_{key}", ("snapshot",), wall[key], "Pa", f"macro.nc {key} at the row nearest the snapshot")
    put(ds, "degree_of_saturation_snapshot", ("snapshot",), wall["degree_of_saturation"], "1",
        "macro.nc degree_of_saturation at the row nearest the snapshot (NaN: dry)")
    ds.attrs["micromechanics"] = ("ftmodes.analysis.micromechanics; strong_force_threshold "
                                  f"{stats.cfg['strong_force_threshold']}, sliding_tolerance "
                                  f"{stats.cfg['sliding_tolerance']}")


def analysis_dataset(stats: RunStatistics) -> xr.Dataset:
    """The statistics of one run laid out as analysis.nc (structure documented in docs/analysis.md)."""
    ds = DatasetLayout({**_state_coordinates(stats), **_snapshot_coordinates(stats)}, _dataset_attributes(stats))
    for suffix in REGIONS:
        _put_distributions(ds, stats, suffix)
        _put_k_estimates(ds, stats, suffix)
        _put_viscous_shares(ds, stats, suffix)
    _put_sizes(ds, stats)
    _put_directions(ds, stats)
    _put_critical_samples(ds, stats)
    _put_critical_state(ds, stats)
    _put_micromechanics(ds, stats)
    return ds.dataset()


def analyse_run(macro, contacts, particles, analysis_config: dict[str, Any], psd: dict[str, Any] | None,
                out) -> xr.Dataset:
    """Compute every per-run statistic of the paper and write ``out`` (analysis.nc) atomically."""
    ds = analysis_dataset(run_statistics(macro, contacts, particles, analysis_config, psd))
    write_atomic(ds, out)
    return ds
