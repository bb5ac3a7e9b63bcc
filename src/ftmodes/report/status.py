"""What a results folder holds so far: prepared samples, compressed/wetted states, finished shears.

    python -m ftmodes.report.status results [--markdown]

For a study that runs in chunks (Snakemake resumes), this prints the numbers already computed: void ratios
after preparation (paper: narrow dense 0.63, loose 0.73; wide 0.54 / 0.63), compression and wetting states,
and per finished shear the strain reached, q/p at peak and at the end, the final void ratio and the lateral
stress deviation from σ3 (raw maximum, 95th percentile and after a 20-check moving average).
"""

from __future__ import annotations

import argparse
import glob
import json
from pathlib import Path

import numpy as np
import pandas as pd

from ftmodes import layout, paper
from ftmodes.config import schema_default
from ftmodes.io.dumps import read_macro



def _found(pattern: str) -> list[Path]:
    return sorted(Path(p) for p in glob.glob(pattern))


def samples(results: Path) -> pd.DataFrame:
    rows = []
    for path in _found(layout.prepared_summary(results, "*")):
        s = json.loads(path.read_text())
        sample = layout.parse_sample_id(path.parent.name)
        psd, density = sample["psd"], sample["density"]
        rows.append({"sample": path.parent.name, "n_particles": s["n_particles"],
                     "edge_d": round(s["edge_diameters"], 2), "prep_friction": s["prep_friction"],
                     "e_prepared": round(s["void_ratio"], 3),
                     "e_interior": round(s["void_ratio_interior"], 3) if "void_ratio_interior" in s else None,
                     "e_paper": paper.PREP_VOID_RATIO.get((psd, density)),
                     "steps": s["steps"], "wall_min": round(s["wall_time_s"] / 60, 1)})
    return pd.DataFrame(rows)


def states(results: Path) -> pd.DataFrame:
    rows = []
    for pattern in (layout.compressed_summary(results, "*"), layout.wetted_summary(results, "*")):
        for path in _found(pattern):
            s = json.loads(path.read_text())
            rows.append({"state": path.parent.name, "stage": s["stage"],
                         "stress_pa": float(np.mean(s["stresses_pa"])), "max_stress_dev": s["max_stress_deviation"],
                         "e": round(s["void_ratio"], 4), "Z": round(s["coordination_number"], 2),
                         "S_r": s.get("degree_of_saturation"), "n_bridges": s.get("n_bridges"),
                         "ufr": s.get("ufr"),
                         # steps of the undamped hold (None: made before it existed, or no damping)
                         "undamped_steps": s.get("undamped_steps"),
                         "steps": s["steps"], "wall_min": round(s["wall_time_s"] / 60, 1)})
    return pd.DataFrame(rows)


def shears(results: Path) -> pd.DataFrame:
    rows = []
    for path in _found(layout.shear_snapshots(results, "*")):
        meta = json.loads(path.read_text())
        macro = read_macro(path.parent / "macro.txt")
        sigma3 = meta["sigma3_target_pa"]
        lateral = macro[["sigma2", "sigma3"]] / sigma3 - 1.0
        smooth = macro[["sigma2", "sigma3"]].rolling(20, min_periods=1).mean() / sigma3 - 1.0
        deviation = lateral.abs().max(axis=1)
        rows.append({"run": path.parents[1].name, "strain": round(float(macro["axial_strain"].iloc[-1]), 3),
                     "q_p_peak": round(float(macro["stress_ratio"].max()), 3),
                     "q_p_end": round(float(macro["stress_ratio"].iloc[-20:].mean()), 3),
                     "e_end": round(float(macro["void_ratio"].iloc[-1]), 4),
                     "ev_end": round(float(macro["volumetric_strain"].iloc[-1]), 4),
                     "lat_dev_max": round(float(deviation.max()), 3),
                     "lat_dev_p95": round(float(deviation.quantile(0.95)), 3),
                     "lat_rows_beyond_tol": round(float((deviation > meta.get("lateral_tolerance", schema_default("numerics.shear.lateral_tolerance"))).mean()), 3),
                     "lat_dev_smoothed_max": round(float(smooth.abs().max(axis=1).max()), 3),
                     "lat_dev_interval_mean_max": (round(float(meta["lateral_stress_max_deviation_interval_mean"]), 3)
                                                   if "lateral_stress_max_deviation_interval_mean" in meta else None),
                     "ufr_median": float(macro["ufr"].median()), "paused_fraction": round(float((macro["loading"] == 0).mean()), 2),
                     "steps": meta["steps"], "wall_min": round(meta["wall_time_s_last_session"] / 60, 1),
                     "sessions": meta.get("sessions", 1)})
    return pd.DataFrame(rows)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("results", type=Path)
    parser.add_argument("--markdown", action="store_true")
    args = parser.parse_args(argv)
    for title, table in (("Prepared samples", samples(args.results)), ("Compressed and wetted states", states(args.results)),
                         ("Finished shears", shears(args.results))):
        print(f"\n### {title}\n" if args.markdown else f"== {title}")
        if table.empty:
            print("(none yet)")
        else:
            print(table.to_markdown(index=False) if args.markdown else table.to_string(index=False))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
