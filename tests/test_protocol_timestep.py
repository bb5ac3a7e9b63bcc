"""The shear's contact-stiffness time step (numerics.hertz_state_time_step) against independent numbers:
a direct velocity-Verlet integration for the stability limit, hand-computed cages for the per-sphere sums."""

import json
import math

import numpy as np
import pytest

from ftmodes import config as ftconfig
from ftmodes.protocol import numerics


def _verlet_grows(omega: float, zeta: float, dt: float, steps: int = 3000) -> bool:
    """Velocity Verlet as LAMMPS/LIGGGHTS integrate (the damping force sees the half-step velocity)."""
    stiffness, damping = omega ** 2, 2.0 * zeta * omega
    x, v = 1.0, 0.0
    a = -stiffness * x
    for _ in range(steps):
        half = v + 0.5 * dt * a
        x += dt * half
        a = -stiffness * x - damping * half
        v = half + 0.5 * dt * a
        if abs(x) > 1e3:
            return True
    return abs(x) > 1.0


@pytest.mark.parametrize("zeta", [0.0, 0.42, 1.2])
def test_damped_limit_matches_direct_integration(zeta):
    omega = 3.0e7
    predicted = float(numerics.caged_sphere_dt(np.array([1.0]), np.array([omega ** 2]),
                                               np.array([2.0 * zeta * omega]))[0])
    assert not _verlet_grows(omega, zeta, 0.98 * predicted)
    assert _verlet_grows(omega, zeta, 1.02 * predicted)


def _params(**shear):
    cfg = ftconfig.validate_config(ftconfig.load_config("config/config.yaml"))
    sample = next(iter(ftconfig.sample_table(cfg).values()))
    params = ftconfig.sample_parameters(cfg, sample)
    params = {**params, "contact_model": "hertz", "contact": cfg["contact_models"]["hertz"]}
    params["numerics"] = {**params["numerics"], "shear": {**params["numerics"]["shear"], **shear}}
    return params


def test_hertz_tangent_stiffness_is_the_derivative_of_the_force():
    youngs, poisson, r_eff, delta = 7e10, 0.25, 5e-6, 3e-9
    e_star = numerics.effective_youngs_modulus(youngs, poisson)
    force = lambda d: 4.0 / 3.0 * e_star * math.sqrt(r_eff) * d ** 1.5  # noqa: E731
    kn, kt = numerics.hertz_tangent_stiffness(youngs, poisson, r_eff, delta)
    assert kn == pytest.approx((force(delta * 1.001) - force(delta * 0.999)) / (0.002 * delta), rel=1e-5)
    # Mindlin: k_t / k_n = 4 G* / E* = 2 (1 - nu) / (2 - nu) for identical materials
    assert kt / kn == pytest.approx(2.0 * (1.0 - poisson) / (2.0 - poisson))


def test_sphere_between_two_walls_hand_computed():
    """One sphere pressed by the two x walls (elastic wall contacts): an undamped cage of two springs."""
    params = _params(dt_overlap_growth=1.0, dt_safety=1.0, dt_max_fraction_rayleigh=1e9)
    radius, delta = 1.0e-5, 4.0e-9
    box = {"xlo": -radius + delta, "xhi": radius - delta, "ylo": -1.0, "yhi": 1.0, "zlo": -1.0, "zhi": 1.0}
    rule = numerics.hertz_state_time_step(params, np.array([radius]), np.zeros((1, 3)), box, wall_damping_scale=0.0)
    contact = params["contact"]
    kn, kt = numerics.hertz_tangent_stiffness(contact["youngs_modulus_pa"], contact["poisson_ratio"], radius, delta)
    mass = float(numerics.sphere_mass(2 * radius, params["material"]["particle_density_kg_m3"]))
    expected = min(2.0 / math.sqrt(2 * kn / mass), 2.0 / math.sqrt(2 * kt / (2.0 / 7.0 * mass)))
    assert rule["wall_contacts"] == 2 and rule["pair_contacts"] == 0
    assert rule["max_wall_overlap_m"] == pytest.approx(delta, rel=1e-9)
    assert rule["stability_limit"] == pytest.approx(expected, rel=1e-9)
    assert rule["limiting_mode"] == "tangential"


def test_damped_pair_hand_computed_and_rules_applied():
    """Two equal spheres: each sits on one damped contact of the pair's reduced mass; growth, safety and the
    bounds act as documented."""
    radius, delta, rho = 1.0e-5, 2.0e-9, 2500.0
    positions = np.array([[0.0, 0.0, 0.0], [2 * radius - delta, 0.0, 0.0]])
    box = {"xlo": -1.0, "xhi": 1.0, "ylo": -1.0, "yhi": 1.0, "zlo": -1.0, "zhi": 1.0}
    radii = np.full(2, radius)
    params = _params(dt_overlap_growth=4.0, dt_safety=0.5, dt_max_fraction_rayleigh=1e9)
    rule = numerics.hertz_state_time_step(params, radii, positions, box, wall_damping_scale=0.0)
    contact = params["contact"]
    kn, kt = numerics.hertz_tangent_stiffness(contact["youngs_modulus_pa"], contact["poisson_ratio"], radius / 2,
                                              4.0 * delta)
    mass = float(numerics.sphere_mass(2 * radius, rho))
    coefficient = 2.0 * math.sqrt(5.0 / 6.0) * numerics.hertz_damping_beta(contact["restitution"])

    def limit(k, m):
        gamma = coefficient * math.sqrt(k * mass / 2)
        zeta = gamma / (2 * math.sqrt(k * m))
        return 2 * (math.sqrt(1 + zeta ** 2) - zeta) / math.sqrt(k / m)

    expected = min(limit(kn, mass), limit(kt, 2.0 / 7.0 * mass))
    assert rule["stability_limit"] == pytest.approx(expected, rel=1e-9)
    assert rule["overlap_limit_m"] == pytest.approx(4.0 * delta, rel=1e-6)
    assert rule["dt"] == pytest.approx(max(0.5 * expected, rule["dt_rayleigh"]), rel=1e-12)
    capped = numerics.hertz_state_time_step(_params(dt_max_fraction_rayleigh=1e-3), radii, positions, box, 0.0)
    assert capped["dt"] == pytest.approx(capped["dt_rayleigh"])  # never below the Rayleigh step


def test_stiffer_state_gives_smaller_step():
    """k ~ sqrt(delta): 16x the overlap halves omega's inverse -> the limit falls by 2."""
    radius = 1.0e-5
    box = {"xlo": -1.0, "xhi": 1.0, "ylo": -1.0, "yhi": 1.0, "zlo": -1.0, "zhi": 1.0}
    params = _params(dt_overlap_growth=1.0)
    limits = []
    for delta in (1e-9, 16e-9):
        positions = np.array([[0.0, 0.0, 0.0], [2 * radius - delta, 0.0, 0.0]])
        limits.append(numerics.hertz_state_time_step(params, np.full(2, radius), positions, box, 0.0)["stability_limit"])
    assert limits[0] / limits[1] == pytest.approx(2.0, rel=1e-6)


def _hooke_run_params(shear_numerics=None):
    raw = ftconfig.load_config("config/config.yaml")
    if shear_numerics:
        raw = {**raw, "numerics": {**raw.get("numerics", {}), "shear": {**raw.get("numerics", {}).get("shear", {}),
                                                                          **shear_numerics}}}
    cfg = ftconfig.validate_config(raw)
    runs = ftconfig.run_table(cfg)
    return cfg, runs, ftconfig.shear_parameters(cfg, runs["hooke-wide-dense-dry-sstar0.001-seed1"])


def test_hooke_shear_step_may_use_the_safety_margin_but_never_the_caged_limit():
    _, _, params = _hooke_run_params()
    factor = params["numerics"]["shear"]["hooke_dt_factor"]
    rule = numerics.hooke_shear_time_step(params)
    assert rule["dt"] == pytest.approx(factor * numerics.time_step(params), rel=1e-15)
    # the caged tangential oscillator of the smallest sphere, written out again: mass (2/7) m, z contacts
    # of stiffness k_t and damping 2 ζ sqrt(m_pair k_t) each (m_pair: two smallest spheres)
    rho = params["material"]["particle_density_kg_m3"]
    d_min = params["psd_min_ratio"] * params["material"]["mean_diameter_m"]
    m_min = rho * math.pi / 6.0 * d_min ** 3
    kt, zeta = params["contact"]["kt_n_per_m"], params["contact"]["damping_ratio"]
    z = params["numerics"]["hooke_dt_coordination"]
    stiffness, mass = z * kt, 2.0 / 7.0 * m_min
    damping = z * 2.0 * zeta * math.sqrt(0.5 * m_min * kt)
    omega, zeta_eff = math.sqrt(stiffness / mass), damping / (2.0 * math.sqrt(stiffness * mass))
    assert rule["limiting_mode"] == "tangential (caged)"
    assert not _verlet_grows(omega, zeta_eff, 0.98 * rule["stability_limit"])
    assert _verlet_grows(omega, zeta_eff, 1.02 * rule["stability_limit"])
    # the largest factor the rule accepts lands on that limit; one beyond it is refused, naming the key
    too_far = 1.001 * rule["stability_limit"] / numerics.time_step(params)
    _, _, beyond = _hooke_run_params({"hooke_dt_factor": too_far})
    with pytest.raises(numerics.NumericsError, match="numerics.shear.hooke_dt_factor"):
        numerics.hooke_shear_time_step(beyond)


def _as_hashed(params):
    """The params as the checkpoint key hashes them (a dry run's suction is NaN, which != itself)."""
    return json.dumps(params, sort_keys=True, default=str)


def test_a_contact_law_s_own_shear_keys_leave_the_other_law_s_runs_alone():
    cfg, runs, _ = _hooke_run_params()
    edited, _, _ = _hooke_run_params({"hooke_dt_factor": 1.5, "dt_safety": 0.5})
    for run_id, run in runs.items():
        before, after = ftconfig.shear_parameters(cfg, run), ftconfig.shear_parameters(edited, run)
        shear = after["numerics"]["shear"]
        if run.state.sample.contact_model == "hertz":
            assert "hooke_dt_factor" not in shear and shear["dt_safety"] == 0.5, run_id
        else:
            assert "dt_safety" not in shear and "hertz_dt" not in shear and shear["hooke_dt_factor"] == 1.5, run_id
        # the other law's key alone: the run's params are unchanged, and so is its checkpoint key
        only_other, _, _ = _hooke_run_params({"dt_safety": 0.5} if run.state.sample.contact_model == "hooke"
                                             else {"hooke_dt_factor": 1.5})
        assert _as_hashed(ftconfig.shear_parameters(only_other, run)) == _as_hashed(before), run_id
