"""The shear's lateral servo design: wall-speed gains from the sample's compression-wave crossing time
(affine Walton moduli of the packing) or, the older design, from the mean overlap per step
(docs/protocol.md)."""

from __future__ import annotations

import math

from ftmodes.protocol import numerics


def packing_state(state: dict) -> tuple[float, float]:
    """Solid fraction and coordination number of a compressed state (typical values where a state lacks them)."""
    phi = 1.0 / (1.0 + float(state.get("void_ratio") or 0.7))
    z = max(float(state.get("coordination_number") or 4.0), 1.0)
    return phi, z


def mean_overlap_estimate(params: dict, state: dict, sigma_pa: float) -> float:
    """Mean contact overlap (m) at stress sigma: the measured one of a dry state, else from the contact law.

    Wet states list capillary-only bridges with negative overlaps, so there the mean normal force of the
    assembly, f = π d̄² σ / (Z φ) (stress = Σ l f / 3V over Z N / 2 contacts of length d̄), is put through the
    contact law (Hooke f = k δ; Hertz f = 4/3 E* sqrt(R*) δ^1.5 with R* = d̄/4)."""
    measured = float(state.get("mean_overlap_m") or 0.0)
    if measured > 0 and params.get("suction_kpa") is None:
        return measured
    d_mean = params["material"]["mean_diameter_m"]
    phi, z = packing_state(state)
    force = math.pi * d_mean ** 2 * sigma_pa / (z * phi)
    contact = params["contact"]
    if params["contact_model"] == "hooke":
        return force / contact["kn_n_per_m"]
    return numerics.hertz_overlap(force, d_mean / 4.0, contact["youngs_modulus_pa"], contact["poisson_ratio"])


def overlap_velocity_gain(params: dict, state: dict, sigma_pa: float, dt: float) -> float:
    """Wall speed per unit relative force error (m/s) for the per-step loop gain numerics.shear.servo_loop_gain.

    A wall step dx changes the wall force F by F·c·dx/δ̄ (c = 1.5 Hertz, 1 Hooke), so v = g·δ̄/(c·dt) moves
    the force by the fraction g of its error per step, whatever the stress level: the same g is stable at
    10 kPa (δ̄ ~ 1e-9 m) and at MPa stresses (δ̄ ~ 1e-8 m), where a fixed wall speed either limit-cycles or lags."""
    stiffening = 1.5 if params["contact_model"] == "hertz" else 1.0
    overlap = mean_overlap_estimate(params, state, sigma_pa)
    return params["numerics"]["shear"]["servo_loop_gain"] * overlap / (stiffening * dt)


def walton_moduli(phi: float, z: float, k_n: float, k_t: float, d_mean: float) -> tuple[float, float]:
    """Bulk and shear modulus of a random sphere packing, affine estimate (Walton 1987):
    K = φ z k_n / (6π d̄), G = φ z (2 k_n + 3 k_t) / (30π d̄)."""
    bulk = phi * z * k_n / (6.0 * math.pi * d_mean)
    shear_mod = phi * z * (2.0 * k_n + 3.0 * k_t) / (30.0 * math.pi * d_mean)
    return bulk, shear_mod


def _contact_stiffness(params: dict, overlap: float) -> dict:
    """Tangent contact stiffness at the mean overlap, a wall contact's normal damping coefficient (wall mass
    infinite, R* = d̄/2) and the mean contact force."""
    contact = params["contact"]
    d_mean = params["material"]["mean_diameter_m"]
    # not numerics.sphere_mass: that rounds (ρπ/6)·d³, this ρπd³/6, and the last bit reaches the gains the
    # shears in progress were started with
    mass = params["material"]["particle_density_kg_m3"] * math.pi * d_mean ** 3 / 6.0
    if params["contact_model"] == "hooke":
        k_n = contact["kn_n_per_m"]
        return {"k_n": k_n, "k_t": contact["kt_n_per_m"], "stiffening": 1.0,
                "gamma_wall": 2.0 * contact["damping_ratio"] * math.sqrt(mass * k_n), "force": k_n * overlap}
    youngs, nu = contact["youngs_modulus_pa"], contact["poisson_ratio"]
    k_n = float(numerics.hertz_tangent_stiffness(youngs, nu, d_mean / 4.0, overlap)[0])  # R* = d̄/4
    s_n_wall = float(numerics.hertz_tangent_stiffness(youngs, nu, d_mean / 2.0, overlap)[0])
    beta = numerics.hertz_damping_beta(contact["restitution"])
    return {"k_n": k_n, "k_t": k_n * 2.0 * (1.0 - nu) / (2.0 - nu),  # Mindlin: 8 G* a vs 2 E* a
            "stiffening": 1.5, "gamma_wall": 2.0 * math.sqrt(5.0 / 6.0) * beta * math.sqrt(s_n_wall * mass),
            "force": k_n * overlap / 1.5}


def acoustic_servo(params: dict, state: dict, sigma_pa: float, lateral_edge_m: float, dt: float) -> dict:
    """Gains of the lateral PI servo from the sample's compression-wave speed (docs/protocol.md).

    A wall's push reaches the bulk of the sample only after a compression wave has crossed it (L/c), so the
    servo's time scales are set in crossing times, which grow with the RVE (the per-step design of
    `overlap_velocity_gain` tuned at 6 d̄ oscillated with growing amplitude at 20 d̄). Whole-sample
    stiffness: both walls of an axis move, so a wall displacement dx changes σ by 2 M dx / L (M: P-wave
    modulus). For the closed-loop time constant τ = servo_crossings · L/c the proportional wall speed per unit
    relative error is σ L / (2 M τ) = σ / (2 · servo_crossings · Z), Z = ρ_bulk c the acoustic impedance. The
    integral time is servo_integral_crossings · L/c: the integral supplies the wall speed that dilation or
    contraction needs. M = K + 4G/3 from `walton_moduli`, with the tangent contact stiffness at the mean
    overlap. Two local limits (servo_local_gain_max, servo_damping_gain_max) can slow the loop.
    """
    sh = params["numerics"]["shear"]
    d_mean = params["material"]["mean_diameter_m"]
    rho = params["material"]["particle_density_kg_m3"]
    phi, z = packing_state(state)
    overlap = mean_overlap_estimate(params, state, sigma_pa)
    stiffness = _contact_stiffness(params, overlap)
    stiffening, force = stiffness["stiffening"], stiffness["force"]
    gamma_wall = stiffness["gamma_wall"] * float(sh["wall_damping_scale"])  # numerics.shear.wall_damping_scale
    bulk, shear_mod = walton_moduli(phi, z, stiffness["k_n"], stiffness["k_t"], d_mean)
    p_wave = bulk + 4.0 * shear_mod / 3.0
    bulk_density = phi * rho
    wave_speed = math.sqrt(p_wave / bulk_density)
    crossing = lateral_edge_m / wave_speed
    crossings = float(sh["servo_crossings"])
    # The same gain seen by the wall's own contacts (one layer, stiffness ~ stiffening · F / δ̄), per step:
    # the first particle layer answers a wall step only after its contact period, so this must stay small.
    # A moving wall also pulls a damping force γ v on each of its contacts: with v = gain·error that is a
    # same-step feedback of gain·γ/f̄, which must stay well below 1 (0.89 tracked; 1.12 Hooke and 1.27 Hertz
    # lost the sample). Whichever limit binds slows the loop down.
    gain = sigma_pa / (2.0 * crossings * bulk_density * wave_speed)
    slow_down = max(1.0, gain * stiffening * dt / overlap / sh["servo_local_gain_max"],
                    gain * gamma_wall / force / sh["servo_damping_gain_max"])
    crossings *= slow_down
    gain /= slow_down
    tau = crossings * crossing
    return {"design": "acoustic", "wave_speed_m_s": wave_speed, "crossing_steps": crossing / dt,
            "crossings": crossings, "time_constant_s": tau, "integral_time_s": sh["servo_integral_crossings"] * crossing,
            "velocity_gain_m_s": gain, "local_gain_per_step": gain * stiffening * dt / overlap,
            "damping_gain": gain * gamma_wall / force,
            "p_wave_modulus_pa": p_wave}


def lateral_servo(params: dict, state: dict, sigma_pa: float, lateral_edge_m: float, dt: float,
                  vel_max: float) -> tuple[dict, float, float]:
    """The design numerics.shear.servo_design names, and the kp (per unit of ``vel_max``) and ki (1/s) it
    gives LIGGGHTS' servo walls."""
    sh = params["numerics"]["shear"]
    if sh["servo_design"] == "acoustic":
        servo = acoustic_servo(params, state, sigma_pa, lateral_edge_m, dt)
        servo_kp = servo["velocity_gain_m_s"] / vel_max
        return servo, servo_kp, servo_kp / servo["integral_time_s"]
    servo_kp = overlap_velocity_gain(params, state, sigma_pa, dt) / vel_max
    return {"design": "overlap"}, servo_kp, 1.0 / (sh["servo_ki_steps"] * dt) if sh["servo_ki_steps"] else 0.0
