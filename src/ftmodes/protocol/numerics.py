"""Derived numerics: size classes, contact-parameter matrices, time step, reduced stresses, rates.

Every tunable number lives in ``params['numerics']`` (schema ``numerics`` in
src/ftmodes/config.schema.yaml); this module only derives quantities from them and from the
physical parameters, and documents the mappings (docs/protocol.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# the material's elastic constants have their home below the protocol and the analysis
from ftmodes.materials import effective_youngs_modulus, shear_modulus  # noqa: F401 (numerics' public names)


class NumericsError(ValueError):
    """A numerics setting is unsafe or inconsistent; the message names the key."""


def rayleigh_time(radius_m: float, density: float, youngs_pa: float, poisson: float) -> float:
    """Rayleigh-wave time of a sphere, π R sqrt(ρ/G) / (0.1631 ν + 0.8766)."""
    g = shear_modulus(youngs_pa, poisson)
    return math.pi * radius_m * math.sqrt(density / g) / (0.1631 * poisson + 0.8766)


def sphere_mass(diameter: float | np.ndarray, density: float):
    return density * math.pi / 6.0 * np.asarray(diameter) ** 3


def damped_critical_dt(mass_eff: float, stiffness: float, zeta: float) -> float:
    """Stability limit of velocity-Verlet for a damped oscillator, 2 (sqrt(1+ζ²) − ζ)/ω."""
    omega = math.sqrt(stiffness / mass_eff)
    return 2.0 * (math.sqrt(1.0 + zeta ** 2) - zeta) / omega


@dataclass
class SizeClasses:
    """Particles binned by diameter into atom types 1..n (walls are type n+1).

    The classes exist so that Hooke damping coefficients can be set per type pair (constant damping
    ratio for every contact); the Hertz model needs no classes but uses the same layout.
    """

    edges: np.ndarray  # n+1 diameter edges (m)
    representative: np.ndarray  # mass-representative diameter of each class (m)

    @property
    def n(self) -> int:
        return len(self.representative)

    def types_of(self, diameters: np.ndarray) -> np.ndarray:
        idx = np.searchsorted(self.edges, diameters, side="right") - 1
        return np.clip(idx, 0, self.n - 1) + 1


def size_classes(params: dict) -> SizeClasses:
    d_mean = params["material"]["mean_diameter_m"]
    n = int(params["numerics"]["size_classes"])
    lo, hi = params["psd_min_ratio"] * d_mean, params["psd_max_ratio"] * d_mean
    edges = np.linspace(lo, hi, n + 1)
    # for a uniform-by-weight PSD the mean particle mass in [a, b] is that of d = sqrt(2 a² b² / (a² + b²))
    a, b = edges[:-1], edges[1:]
    rep = np.sqrt(2.0 * a ** 2 * b ** 2 / (a ** 2 + b ** 2))
    return SizeClasses(edges=edges, representative=rep)


def _matrix(n_types: int, fn) -> list[str]:
    return [f"{fn(i, j):.9e}" for i in range(1, n_types + 1) for j in range(1, n_types + 1)]


def hertz_damping_beta(restitution: float) -> float:
    """LIGGGHTS' Hertz damping factor beta = -ln e / sqrt(ln^2 e + pi^2): the damping coefficient is
    proportional to it at the same stiffness and mass."""
    log_e = math.log(restitution)
    return -log_e / math.sqrt(log_e ** 2 + math.pi ** 2)


def restitution_for_damping_scale(restitution: float, scale: float) -> float:
    """The restitution whose Hertz damping coefficient is ``scale`` x that of ``restitution``:
    beta' = scale x beta, e' = exp(-pi beta' / sqrt(1 - beta'^2))."""
    if scale == 1.0:
        return restitution
    beta = scale * hertz_damping_beta(restitution)
    return math.exp(-math.pi * beta / math.sqrt(1.0 - beta ** 2))


def contact_template_values(params: dict, friction: float, classes: SizeClasses,
                            wall_damping_scale: float = 1.0) -> dict:
    """Values for templates/_contact.in: property/global matrices for particles + a wall type.

    wall_damping_scale: the particle-wall contacts' damping coefficient as a fraction of the particles' own (0:
    elastic wall contacts, Hertz restitution 1 and Hooke gamma 0; 1: the same damping).
    """
    model = params["contact_model"]
    contact = params["contact"]
    n_part = classes.n
    n_types = n_part + 1
    wall_type = n_types
    rho = params["material"]["particle_density_kg_m3"]
    values = {"model": model, "n_types": n_types, "n_particle_types": n_part, "wall_type": wall_type,
              "cohesion": None}
    # smooth walls: zero friction with the wall type
    values["friction"] = _matrix(n_types, lambda i, j: 0.0 if wall_type in (i, j) else friction)
    if model == "hertz":
        values["youngs"] = [f"{contact['youngs_modulus_pa']:.9e}"] * n_types
        values["poisson"] = [f"{contact['poisson_ratio']:.6f}"] * n_types
        wall_e = restitution_for_damping_scale(contact["restitution"], wall_damping_scale)
        values["restitution"] = _matrix(n_types, lambda i, j: wall_e if wall_type in (i, j) else contact["restitution"])
    else:
        kn, kt, zeta = contact["kn_n_per_m"], contact["kt_n_per_m"], contact["damping_ratio"]
        masses = sphere_mass(classes.representative, rho)

        def meff(i, j):
            if i == wall_type and j == wall_type:  # wall-wall: never in contact
                return masses[-1]
            if wall_type in (i, j):  # wall of infinite mass
                return masses[(j if i == wall_type else i) - 1]
            mi, mj = masses[i - 1], masses[j - 1]
            return mi * mj / (mi + mj)

        # damping ratio ζ of paper Table 1 -> absolute coefficient γ = 2 ζ sqrt(m_eff k) per class pair
        values["kn"] = _matrix(n_types, lambda i, j: kn)
        values["kt"] = _matrix(n_types, lambda i, j: kt)
        scale = (lambda i, j: wall_damping_scale if wall_type in (i, j) else 1.0)
        values["gamman"] = _matrix(n_types, lambda i, j: scale(i, j) * 2.0 * zeta * math.sqrt(meff(i, j) * kn))
        values["gammat"] = _matrix(n_types, lambda i, j: scale(i, j) * 2.0 * zeta * math.sqrt(meff(i, j) * kt))
        values["tangential_damping"] = bool(params["numerics"]["hooke_tangential_damping"])
    return values


def time_step(params: dict) -> float:
    """Safe time step: fraction of the Rayleigh time (Hertz) or of sqrt(m_min/k) (Hooke).

    For Hooke the chosen step is also checked against the velocity-Verlet limit of the damped
    oscillators it must integrate, including the tangential one whose effective mass is (2/7) m_eff
    (sliding with rolling of two spheres) — the reason a naive sqrt(m/k) step blew up with tangential
    damping on.
    """
    num = params["numerics"]
    d_mean = params["material"]["mean_diameter_m"]
    rho = params["material"]["particle_density_kg_m3"]
    d_min = params["psd_min_ratio"] * d_mean
    contact = params["contact"]
    if params["contact_model"] == "hertz":
        return num["dt_fraction_rayleigh"] * rayleigh_time(0.5 * d_min, rho, contact["youngs_modulus_pa"],
                                                           contact["poisson_ratio"])
    m_min = float(sphere_mass(d_min, rho))
    dt = num["dt_fraction_hooke"] * math.sqrt(m_min / contact["kn_n_per_m"])
    limits = hooke_stability_limits(params)
    worst = min(limits.values())
    if dt > num["hooke_dt_safety"] * worst:
        raise NumericsError(
            f"numerics.dt_fraction_hooke={num['dt_fraction_hooke']} gives dt={dt:.3e} s, above "
            f"numerics.hooke_dt_safety ({num['hooke_dt_safety']}) x the damped stability limit "
            f"{worst:.3e} s ({min(limits, key=limits.get)} oscillator of the smallest spheres)")
    return dt


def hooke_stability_limits(params: dict) -> dict[str, float]:
    """Velocity-Verlet limits (s) of the damped Hooke oscillators of the smallest spheres: one pair, and one
    sphere caged by ``numerics.hooke_dt_coordination`` static neighbours, normal and tangential."""
    num = params["numerics"]
    rho = params["material"]["particle_density_kg_m3"]
    d_min = params["psd_min_ratio"] * params["material"]["mean_diameter_m"]
    contact = params["contact"]
    m_min = float(sphere_mass(d_min, rho))
    kn, kt, zeta = contact["kn_n_per_m"], contact["kt_n_per_m"], contact["damping_ratio"]
    m_pair = 0.5 * m_min  # two smallest spheres
    # A sphere in a cage of z contacts (z = numerics.hooke_dt_coordination) against static neighbours has
    # stiffness z k and damping z gamma on its own mass: stiffer AND more damped than one pair. Both raise
    # the explicit scheme's limit violation; at 20 d̄ and 10 MPa (z ≈ 5–10) the single-pair check passed,
    # yet the whole assembly vibrated at ≈0.2 m/s with UFR ≈ 1.4 (numerical heating balanced by damping).
    z = float(num["hooke_dt_coordination"])
    gamma_n = 2.0 * zeta * math.sqrt(m_pair * kn)  # per pair, as in contact_template_values
    limits = {"normal": damped_critical_dt(m_pair, kn, zeta),
              "normal (caged)": damped_critical_dt(m_min, z * kn, z * gamma_n / (2.0 * math.sqrt(z * kn * m_min)))}
    m_t = 2.0 / 7.0 * m_min  # tangential effective mass of a sphere rolling/sliding on a static neighbour
    if num["hooke_tangential_damping"]:
        gamma_t = 2.0 * zeta * math.sqrt(m_pair * kt)
        limits["tangential"] = damped_critical_dt(2.0 / 7.0 * m_pair, kt,
                                                  gamma_t / (2.0 * math.sqrt(2.0 / 7.0 * m_pair * kt)))
        limits["tangential (caged)"] = damped_critical_dt(m_t, z * kt, z * gamma_t / (2.0 * math.sqrt(z * kt * m_t)))
    else:
        limits["tangential"] = damped_critical_dt(2.0 / 7.0 * m_pair, kt, 0.0)
        limits["tangential (caged)"] = damped_critical_dt(m_t, z * kt, 0.0)
    return limits


def hooke_shear_time_step(params: dict) -> dict:
    """The Hooke shear step: ``numerics.shear.hooke_dt_factor`` x the step of every other stage.

    The other stages keep ``hooke_dt_safety``'s margin below the caged sphere's damped limit; the shear may
    use that margin (the factor's measured basis is in docs/protocol.md), never the limit itself."""
    base = time_step(params)
    factor = float(params["numerics"]["shear"]["hooke_dt_factor"])
    limits = hooke_stability_limits(params)
    worst_mode = min(limits, key=limits.get)
    dt = factor * base
    if dt > limits[worst_mode]:
        raise NumericsError(
            f"numerics.shear.hooke_dt_factor={factor} gives a Hooke shear step of {dt:.3e} s, above the damped "
            f"stability limit {limits[worst_mode]:.3e} s ({worst_mode} oscillator of the smallest spheres)")
    return {"dt": dt, "rule": "hooke", "dt_base": base, "hooke_dt_factor": factor,
            "stability_limit": limits[worst_mode], "limiting_mode": worst_mode}


def mean_radius(params: dict) -> float:
    """R̄ of eqs 14/15: half the nominal mean diameter d̄ (the PSDs are given in multiples of d̄)."""
    return 0.5 * params["material"]["mean_diameter_m"]


def hooke_stress(sigma_star: float, params: dict) -> float:
    """Eq 14 inverted: σ = σ* k_n / R̄."""
    return sigma_star * params["contact"]["kn_n_per_m"] / mean_radius(params)


def hooke_sigma_star(sigma_pa: float, params: dict) -> float:
    """Eq 14: σ* = σ R̄ / k_n."""
    return sigma_pa * mean_radius(params) / params["contact"]["kn_n_per_m"]


def hertz_sigma_star(sigma_pa: float, mean_overlap_m: float, params: dict) -> float:
    """Eq 15: σ* = σ R̄ / ((4/3) E* sqrt(R̄ δ̄n / 2))."""
    contact = params["contact"]
    e_star = effective_youngs_modulus(contact["youngs_modulus_pa"], contact["poisson_ratio"])
    r = mean_radius(params)
    return sigma_pa * r / (4.0 / 3.0 * e_star * math.sqrt(0.5 * r * mean_overlap_m))


def hertz_overlap(force_n: float, r_eff_m: float, youngs_pa: float, poisson: float) -> float:
    """The Hertz law F = 4/3 E* sqrt(R*) δ^1.5 solved for the overlap δ (m)."""
    e_star = effective_youngs_modulus(youngs_pa, poisson)
    return (force_n / (4.0 / 3.0 * e_star * math.sqrt(r_eff_m))) ** (2.0 / 3.0)


def hertz_stress_guess(sigma_star: float, params: dict) -> float:
    """First guess for eq 15: δ̄n/R̄ ≈ 8 σ* (the Hooke relation δ ≈ F/k with F ≈ 2 σ d̄²)."""
    r = mean_radius(params)
    return hertz_sigma_star_inverse(sigma_star, 8.0 * sigma_star * r, params)


def hertz_sigma_star_inverse(sigma_star: float, mean_overlap_m: float, params: dict) -> float:
    contact = params["contact"]
    e_star = effective_youngs_modulus(contact["youngs_modulus_pa"], contact["poisson_ratio"])
    r = mean_radius(params)
    return sigma_star * 4.0 / 3.0 * e_star * math.sqrt(0.5 * r * mean_overlap_m) / r


def characteristic_stress(params: dict) -> float:
    """Stress scale of the contact law: k_n/R̄ (Hooke, eq 14) or E* (Hertz)."""
    contact = params["contact"]
    if params["contact_model"] == "hooke":
        return contact["kn_n_per_m"] / mean_radius(params)
    return effective_youngs_modulus(contact["youngs_modulus_pa"], contact["poisson_ratio"])


def inertial_rate(inertial_number: float, pressure_pa: float, params: dict) -> float:
    """Strain rate of inertial number I = ε̇ d̄ sqrt(ρ/p)."""
    d = params["material"]["mean_diameter_m"]
    rho = params["material"]["particle_density_kg_m3"]
    return inertial_number / (d * math.sqrt(rho / pressure_pa))


# ---- time step from the contact stiffness of a state (Hertz shear) ------------------------------------

def hertz_tangent_stiffness(youngs_pa: float, poisson: float, r_eff: np.ndarray, overlap: np.ndarray):
    """Normal and tangential tangent stiffness of Hertz–Mindlin contacts (N/m), as LIGGGHTS' hertz model
    sets them: k_n = dF_n/dδ = 2 E* sqrt(R* δ), k_t = 8 G* sqrt(R* δ) with G* = G / (2 (2 − ν))."""
    root = np.sqrt(np.asarray(r_eff) * np.clip(np.asarray(overlap), 0.0, None))
    g_star = shear_modulus(youngs_pa, poisson) / (2.0 * (2.0 - poisson))
    return 2.0 * effective_youngs_modulus(youngs_pa, poisson) * root, 8.0 * g_star * root


def state_contacts(positions: np.ndarray, radii: np.ndarray, box: dict) -> dict[str, np.ndarray]:
    """Particle pairs and particle–wall contacts of a packing (flat walls at the box faces), with overlaps."""
    from scipy.spatial import cKDTree  # here, not at the top: every Snakefile parse imports this module

    tree = cKDTree(positions)
    pairs = tree.query_pairs(2.0 * float(radii.max()), output_type="ndarray")
    dist = np.linalg.norm(positions[pairs[:, 0]] - positions[pairs[:, 1]], axis=1)
    overlap = radii[pairs[:, 0]] + radii[pairs[:, 1]] - dist
    touching = overlap > 0
    wall_particle, wall_overlap = [], []
    for axis, name in enumerate("xyz"):
        for side, position in (("lo", box[f"{name}lo"]), ("hi", box[f"{name}hi"])):
            gap = positions[:, axis] - position if side == "lo" else position - positions[:, axis]
            delta = radii - gap
            hit = np.nonzero(delta > 0)[0]
            wall_particle.append(hit)
            wall_overlap.append(delta[hit])
    return {"pair_i": pairs[touching, 0], "pair_j": pairs[touching, 1], "pair_overlap": overlap[touching],
            "wall_i": np.concatenate(wall_particle), "wall_overlap": np.concatenate(wall_overlap)}


def caged_sphere_dt(mass: np.ndarray, stiffness: np.ndarray, damping: np.ndarray) -> np.ndarray:
    """Velocity-Verlet limit of each sphere held by its contacts against static neighbours: stiffness and
    damping of its contacts add up on its own mass (the analysis the Hooke step uses with an assumed
    coordination, applied here to the contacts each sphere really has). Spheres without contacts: inf."""
    mass, stiffness, damping = (np.asarray(a, dtype=float) for a in (mass, stiffness, damping))
    out = np.full(mass.shape, np.inf)
    held = stiffness > 0
    omega = np.sqrt(stiffness[held] / mass[held])
    zeta = damping[held] / (2.0 * np.sqrt(stiffness[held] * mass[held]))
    out[held] = 2.0 * (np.sqrt(1.0 + zeta ** 2) - zeta) / omega
    return out


def hertz_state_time_step(params: dict, radii: np.ndarray, positions: np.ndarray, box: dict,
                          wall_damping_scale: float) -> dict:
    """Hertz time step of a shear from the contact stiffness its starting state really has.

    The Rayleigh step (``time_step``) is set by E alone; what limits an explicit integrator is the tangent
    stiffness of the contacts, 2 E* sqrt(R* δ), which at low stress is far below its value at σ* = 0.001.
    Every sphere is a damped oscillator on its own contacts (normal, and tangential with the rolling mass
    2/7 m); overlaps are first multiplied by ``numerics.shear.dt_overlap_growth`` (the peak carries larger
    forces than the isotropic state: the stiffness grows as its square root), the worst sphere's limit is
    multiplied by ``numerics.shear.dt_safety``, and the result never exceeds
    ``numerics.shear.dt_max_fraction_rayleigh`` x the Rayleigh time nor falls below the Rayleigh step.
    Returns the step and the numbers behind it (the largest overlap the step stays valid for included).
    """
    sh = params["numerics"]["shear"]
    contact = params["contact"]
    rho = params["material"]["particle_density_kg_m3"]
    youngs, poisson = contact["youngs_modulus_pa"], contact["poisson_ratio"]
    growth = float(sh["dt_overlap_growth"])
    contacts = state_contacts(positions, radii, box)
    mass = sphere_mass(2.0 * radii, rho)
    i, j = contacts["pair_i"], contacts["pair_j"]
    r_pair = radii[i] * radii[j] / (radii[i] + radii[j])
    m_pair = mass[i] * mass[j] / (mass[i] + mass[j])
    kn_p, kt_p = hertz_tangent_stiffness(youngs, poisson, r_pair, growth * contacts["pair_overlap"])
    w = contacts["wall_i"]
    kn_w, kt_w = hertz_tangent_stiffness(youngs, poisson, radii[w], growth * contacts["wall_overlap"])
    # LIGGGHTS hertz: gamma = 2 sqrt(5/6) beta sqrt(k m*), normal and tangential alike
    c_pair = 2.0 * math.sqrt(5.0 / 6.0) * hertz_damping_beta(contact["restitution"])
    wall_restitution = restitution_for_damping_scale(contact["restitution"], wall_damping_scale)
    c_wall = 2.0 * math.sqrt(5.0 / 6.0) * hertz_damping_beta(wall_restitution) if wall_restitution < 1.0 else 0.0
    n = len(radii)

    def per_sphere(k_pair, k_wall, coefficient_pair, m_eff_pair):
        k = np.bincount(i, k_pair, n) + np.bincount(j, k_pair, n) + np.bincount(w, k_wall, n)
        g_pair = coefficient_pair * np.sqrt(k_pair * m_eff_pair)
        g = np.bincount(i, g_pair, n) + np.bincount(j, g_pair, n) + np.bincount(w, c_wall * np.sqrt(k_wall * mass[w]), n)
        return k, g

    kn, gn = per_sphere(kn_p, kn_w, c_pair, m_pair)
    kt, gt = per_sphere(kt_p, kt_w, c_pair, m_pair)
    limit_normal = caged_sphere_dt(mass, kn, gn)
    limit_tangential = caged_sphere_dt(2.0 / 7.0 * mass, kt, gt)
    worst = np.minimum(limit_normal, limit_tangential)
    p = int(np.argmin(worst))
    rayleigh = rayleigh_time(float(radii.min()), rho, youngs, poisson)
    dt_rayleigh = params["numerics"]["dt_fraction_rayleigh"] * rayleigh
    dt = min(float(sh["dt_safety"]) * float(worst[p]), float(sh["dt_max_fraction_rayleigh"]) * rayleigh)
    dt = max(dt, dt_rayleigh)
    max_pair = float(contacts["pair_overlap"].max()) if len(i) else 0.0
    max_wall = float(contacts["wall_overlap"].max()) if len(w) else 0.0
    return {"dt": dt, "dt_rayleigh": dt_rayleigh, "rayleigh_time": rayleigh, "stability_limit": float(worst[p]),
            "limiting_mode": "tangential" if limit_tangential[p] < limit_normal[p] else "normal",
            "limiting_radius_m": float(radii[p]), "limiting_contacts": int(np.count_nonzero(i == p)
                                                                          + np.count_nonzero(j == p)
                                                                          + np.count_nonzero(w == p)),
            "max_pair_overlap_m": max_pair, "max_wall_overlap_m": max_wall,
            "mean_pair_overlap_m": float(contacts["pair_overlap"].mean()) if len(i) else 0.0,
            "pair_contacts": int(len(i)), "wall_contacts": int(len(w)),
            # the assumption the step rests on: the largest particle overlap may grow this far
            "overlap_limit_m": growth * max_pair}
