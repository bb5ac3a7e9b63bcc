"""The retention curve's summary (ftmodes.report.retention.to_markdown): the suctions at the paper's two S_r
statements and the reading each curve supports, and where the pendular laws hold, on curves made by hand
whose answers are known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from ftmodes.report import retention

SUCTIONS = np.array([10.0, 20.0, 50.0, 100.0, 200.0])


def _curve(density: str, law: str, sr_at_20: float, exponent: float, shares: list[float]) -> pd.DataFrame:
    """S_r = sr_at_20 (s / 20 kPa)^-exponent: log-log interpolation between its points is exact."""
    return pd.DataFrame({"contact_model": "hertz", "psd": "narrow", "density": density, "bridge_law": law,
                         "seed": 1, "suction_kpa": SUCTIONS,
                         "degree_of_saturation": sr_at_20 * (SUCTIONS / 20.0) ** -exponent,
                         "bridges_per_particle": 7.0 - np.log10(SUCTIONS), "mean_bridge_volume_m3": 1e-16 / SUCTIONS,
                         "overlap_share": shares})


def _table() -> pd.DataFrame:
    table = pd.concat([
        # S_r 10 % at 16 kPa, 1.7 % at 16 x (10/1.7)^(1/1.2) kPa: the 10 % statement is nearer 20 kPa
        _curve("dense", "toroidal", 0.1 * (20 / 16) ** -1.2, 1.2, [0.99, 0.97, 0.0, 0.0, 0.0]),
        # S_r 1.7 % at 25 kPa, 10 % at 25 x (1.7/10)^(1/1.5): the Fig 13 statement is nearer
        _curve("loose", "toroidal", 0.017 * (20 / 25) ** -1.5, 1.5, [0.5, 0.0, 0.2, 0.0, 0.0]),
    ], ignore_index=True)
    table["pendular"] = table["overlap_share"] <= 0.05
    return table


def test_each_curve_supports_the_statement_whose_suction_is_nearest_the_papers():
    readings = retention.paper_readings(_table(), 20.0).set_index(["density", "statement"])
    dense_10 = readings.loc[("dense", "section 4.1 at 20 kPa")]
    assert dense_10["suction_kpa"] == pytest.approx(16.0, rel=1e-12)
    assert readings.loc[("dense", "Fig 13 wet specimen"), "suction_kpa"] == pytest.approx(
        16.0 * (10 / 1.7) ** (1 / 1.2), rel=1e-12)
    assert dense_10["nearest"] and not readings.loc[("dense", "Fig 13 wet specimen"), "nearest"]
    loose_17 = readings.loc[("loose", "Fig 13 wet specimen")]
    assert loose_17["suction_kpa"] == pytest.approx(25.0, rel=1e-12)
    assert loose_17["log_distance"] == pytest.approx(math.log(25 / 20), rel=1e-12)
    assert loose_17["nearest"] and not readings.loc[("loose", "section 4.1 at 20 kPa"), "nearest"]


def test_a_statement_the_curve_does_not_reach_is_not_its_reading():
    table = _table()
    table = table[table["density"] == "dense"].assign(degree_of_saturation=lambda t: 0.5 * t["degree_of_saturation"] ** 0)
    readings = retention.paper_readings(table, 20.0)
    assert readings["suction_kpa"].isna().all() and not readings["nearest"].any()
    assert "not reached | not reached" in retention.to_markdown(table, 0.05, 20.0)


def test_the_pendular_limit_is_the_last_suction_with_meeting_menisci():
    """Dense: beyond the limit at 10 and 20 kPa, pendular from 50. Loose: a lone share above the limit at 50 kPa
    puts the limit there, so the curve is physics from 100 kPa, not from 20."""
    limits = retention.pendular_limits(_table()).set_index("density")
    assert limits.loc["dense", "funicular_below_kpa"] == 20.0 and limits.loc["dense", "pendular_from_kpa"] == 50.0
    assert limits.loc["loose", "funicular_below_kpa"] == 50.0 and limits.loc["loose", "pendular_from_kpa"] == 100.0


def test_the_summary_names_each_curves_reading_and_its_numbers():
    text = retention.to_markdown(_table(), 0.05, 20.0)
    assert "| narrow dense, toroidal | 16 kPa (×0.80) **nearest** |" in text
    assert "| narrow loose, toroidal |" in text and "25 kPa (×1.25) **nearest**" in text
    assert "*section 4.1 at 20 kPa*: nearest the paper's suction on 1 of 2 curves" in text
    assert "*Fig 13 wet specimen*: nearest the paper's suction on 1 of 2 curves" in text
    assert "up to 20 kPa; pendular from 50 kPa" in text
    assert "| 20 (paper) | " in text
    # S_r at the paper's suction, as the table holds it
    assert f"{100 * 0.1 * (20 / 16) ** -1.2:.2f} %" in text
