"""Sampling-noise estimates of the replication table against simulation, and the verdicts they drive:
a claim passes or fails only beyond 2σ, otherwise it is 'inconclusive' (a small RVE must not pass or
fail claims on noise). Also the smoothed peak of summary.csv and the 'not stationary' downgrade."""

import math

import numpy as np
import pandas as pd
import pytest

from ftmodes.analysis.aggregate import running_mean, smoothed_peak
from ftmodes.analysis.fits import fit_k_gamma_mle
from ftmodes.report import distributions as dist
from ftmodes.report import replication as rep
from test_report_fixtures import base_config, build_data


# ------------------------------------------------------------------------------ the σ estimates


def test_ks_noise_floor_is_the_5_percent_quantile_of_same_distribution_samples():
    rng = np.random.default_rng(1)
    n_a, n_b = 300, 200
    floor = dist.ks_noise_floor(n_a, n_b)
    exceed = 0
    trials = 600
    grid = np.linspace(0, 8, 2001)
    for _ in range(trials):
        a, b = np.sort(rng.gamma(1.4, 1 / 1.4, n_a)), np.sort(rng.gamma(1.4, 1 / 1.4, n_b))
        ks = np.max(np.abs(np.searchsorted(a, grid, side="right") / n_a - np.searchsorted(b, grid, side="right") / n_b))
        exceed += ks > floor
    assert 0.02 < exceed / trials < 0.08  # ≈ 5 %
    assert math.isnan(dist.ks_noise_floor(0, 100))


def test_gamma_k_standard_error_matches_the_spread_of_the_mle():
    rng = np.random.default_rng(2)
    k0, n = 1.383, 400
    fits = []
    for _ in range(300):
        f = rng.gamma(k0, 1 / k0, n)
        fits.append(fit_k_gamma_mle(f / f.mean()))  # normalised by the sample mean, as analysis.nc does
    assert dist.gamma_k_stderr(k0, n) == pytest.approx(np.std(fits), rel=0.15)
    assert math.isnan(dist.gamma_k_stderr(k0, 0))


def test_window_mean_sigma_of_an_ar1_series():
    rng = np.random.default_rng(3)
    phi, n = 0.8, 600
    means, estimates = [], []
    for _ in range(300):
        x = np.zeros(n + 200)
        noise = rng.normal(size=n + 200)
        for i in range(1, n + 200):
            x[i] = phi * x[i - 1] + noise[i]
        series = x[200:] + 0.3 + 1e-4 * np.arange(n)  # a small trend does not count as noise
        means.append(series.mean())
        estimates.append(dist.window_mean_sigma(series))
    truth = np.std(means)
    assert np.median(estimates) == pytest.approx(truth, rel=0.25)
    # serial correlation matters: the naive sd/sqrt(n) is three times too small here
    assert np.median(estimates) > 2 * np.std(x[200:]) / math.sqrt(n)
    assert dist.window_mean_sigma(np.linspace(0, 1, 50)) == pytest.approx(0.0, abs=1e-12)


def test_direction_ratio_sigma_matches_isotropic_resampling():
    rng = np.random.default_rng(4)
    n_particles, bins = 200, 18
    edges = np.linspace(0, np.pi, bins + 1)
    centre = 0.5 * (edges[1:] + edges[:-1])
    omega = 2 * np.pi * (np.cos(edges[:-1]) - np.cos(edges[1:]))
    ratios, sigmas = [], []
    for _ in range(400):
        v = rng.normal(size=(n_particles, 3))
        cos_theta = np.concatenate([v[:, 2], -v[:, 2]]) / np.tile(np.linalg.norm(v, axis=1), 2)
        counts, _ = np.histogram(np.arccos(cos_theta), bins=edges)
        p = counts / (2 * n_particles * omega)
        ratios.append(dist.axial_to_horizontal_ratio(p, centre))
        sigmas.append(dist.axial_to_horizontal_ratio_sigma(p, centre, n_particles))
    assert np.mean(ratios) == pytest.approx(1.0, abs=0.06)
    assert np.median(sigmas) == pytest.approx(np.std(ratios), rel=0.25)


def test_smoothed_peak_is_not_pushed_up_by_noise():
    rng = np.random.default_rng(5)
    strain = np.linspace(0, 0.1, 5000)
    clean = 0.6 * (1 - np.exp(-strain / 0.01))  # plateau 0.6
    noisy = clean + rng.normal(0, 0.1, strain.size)
    peak, at = smoothed_peak(strain, noisy)
    assert noisy.max() > 0.85  # the raw maximum is a fluctuation
    assert peak == pytest.approx(0.6, abs=0.03) and at > 0.03
    assert running_mean(np.arange(5.0), np.arange(5.0), 2.0) == pytest.approx([0.5, 1, 2, 3, 3.5])


# ------------------------------------------------------------------------------------ verdicts


@pytest.mark.parametrize("delta, sigma, expected", [
    (0.1, None, "pass"), (-0.1, None, "fail"), (0.1, 0.01, "pass"), (-0.1, 0.01, "fail"),
    (0.1, 0.06, "inconclusive"), (-0.1, 0.06, "inconclusive")])
def test_verdict_greater(delta, sigma, expected):
    assert rep.verdict_greater(delta, sigma).split(":")[0] == expected


@pytest.mark.parametrize("delta, sigma, expected", [
    (0.03, None, "pass"), (0.07, None, "fail"), (0.03, 0.005, "pass"), (0.03, 0.02, "inconclusive"),
    (0.2, 0.02, "fail"), (0.07, 0.02, "inconclusive"), (-0.2, 0.02, "fail")])
def test_verdict_within(delta, sigma, expected):
    assert rep.verdict_within(delta, 0.05, sigma).split(":")[0] == expected


@pytest.mark.parametrize("value, sigma, expected", [
    (1.0, 0.05, "pass"), (1.0, 0.2, "inconclusive"), (1.6, 0.1, "fail"), (0.5, 0.1, "fail"),
    (1.3, None, "fail"), (1.2, None, "pass")])
def test_verdict_range(value, sigma, expected):
    assert rep.verdict_range(value, 0.8, 1.25, sigma).split(":")[0] == expected


@pytest.mark.parametrize("low, high, expected", [
    (-0.10, 0.20, "pass"), (-0.30, -0.26, "fail"), (0.26, 0.40, "fail"), (0.10, 0.30, "inconclusive"),
    (-0.30, 0.30, "inconclusive")])
def test_verdict_interval(low, high, expected):
    assert rep.verdict_interval(low, high, 0.25).split(":")[0] == expected


# ----------------------------------------------------------------------------- on the table


def _row(table: pd.DataFrame, claim: str) -> pd.Series:
    hits = table[table["claim"] == claim]
    assert len(hits) == 1, claim
    return hits.iloc[0]


WEAK_TANGENTIAL = "more weak tangential forces (F/F̄ < 0.5) wet than dry, critical state (narrow, dense, s = 20 kPa)"
K_NARROW = "K of eq 18 matches the fitted K, normalised eq 17 (gamma), critical normal force (narrow)"


@pytest.mark.parametrize("n, expected", [(None, "pass"), (1e6, "pass"), (60, "inconclusive")])
def test_small_samples_make_claims_inconclusive(tmp_path, n, expected):
    cfg = base_config(tmp_path / "results")

    def modify(desc, values):
        if n is not None:
            values["n_samples"] = n
        if desc["moisture"] == "wet":
            values["k_tangential_critical"] = values["k"] * 0.9  # a small real difference from dry
    table = rep.replication_table(build_data(tmp_path, cfg, modify))
    weak = _row(table, WEAK_TANGENTIAL)
    assert weak["result"].split(":")[0] == expected
    assert ("σ = " in weak["ours"]) == (n is not None)
    # a K 20 % off eq 18 passes on a large sample, is inconclusive on a small one (SE of K ≈ 0.16 at n = 60)
    def off(desc, values):
        modify(desc, values)
        if desc["study"] == "dry" and desc["psd"] == "narrow":
            values["k_force_critical"] = values["k"] * 1.2
    k_row = _row(rep.replication_table(build_data(tmp_path / "k", cfg, off)), K_NARROW)
    assert k_row["result"].split(":")[0] == ("inconclusive" if n == 60 else "pass")


def test_small_samples_cannot_confirm_the_same_curve(tmp_path):
    cfg = base_config(tmp_path / "results", wet=False)

    def modify(desc, values):
        values["n_samples"] = 100  # KS floor 0.19 > the 0.1 tolerance
    table = rep.replication_table(build_data(tmp_path, cfg, modify))
    r = _row(table, "unique critical-state normal force PDF across contact models and densities (narrow)")
    assert r["result"] == "inconclusive: sampling floor above the tolerance" and "floor" in r["ours"]


def test_runs_not_at_the_critical_state_give_no_critical_verdict(tmp_path):
    cfg = base_config(tmp_path / "results", wet=False)

    def modify(desc, values):
        if desc["psd"] == "narrow" and desc["contact_model"] == "hooke" and desc["density"] == "loose":
            values["stationary"] = False
    table = rep.replication_table(build_data(tmp_path, cfg, modify))
    r = _row(table, "unique critical q/p: dense = loose (narrow, Hooke)")
    assert r["result"] == "inconclusive: not stationary (end of shear: pass)"
    assert "hooke-narrow-loose" in r["basis"]
    assert _row(table, "unique critical q/p: dense = loose (narrow, Hertz)")["result"] == "pass"
    notes = rep.matrix_notes(build_data(tmp_path / "notes", cfg, modify))
    assert any(n.startswith("Critical state: 1 of 8 runs are NOT stationary") for n in notes)
