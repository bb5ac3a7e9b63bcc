"""Lateral servo variants on one full-size state: how closely σ2, σ3 hold their target in shear.

    .venv/bin/python bench/bench_lateral_servo.py [RUN_ID] [--results results] [--strain 0.001]
        [--variant TAG='{"servo_crossings": 1.0, "servo_integral_crossings": 0.5, "wall_damping_scale": 1}'] ...
        [--jobs 2] [--workdir DIR]

Shears the state of RUN_ID (default hertz-narrow-dense-dry-p10kPa-seed1; results/states/<state>/
compressed.restart or wetted.restart, made by the workflow: without it the bench says so and skips) to --strain once per variant, each from the same restart, with the variant's numerics.shear
overrides on top of config/config.yaml (default variants: "old", the servo before 2026-12-16 evening, and
"default", the current defaults). Prints, per variant, the servo design used (κ crossings, integral time)
and the lateral stress σ2,3/σ3 - 1: the interval mean that the lateral rule judges (signed mean, std,
|.| p90) and single steps (max, p95), plus the UFR median, the paused fraction and the steps taken.
docs/protocol.md, "Elastic wall contacts and a faster lateral loop", lists the measured tables.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))

from ftmodes import config as ftconfig  # noqa: E402
from ftmodes.io.dumps import read_macro  # noqa: E402
from ftmodes.protocol import stages  # noqa: E402

DEFAULT_VARIANTS = {
    "old": {"servo_crossings": 1.0, "servo_integral_crossings": 0.5, "wall_damping_scale": 1.0},
    "default": {},
}


def shear_variant(results: Path, run_id: str, strain: float, overrides: dict, out: Path) -> dict:
    raw = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
    raw.setdefault("numerics", {}).setdefault("shear", {}).update(overrides)
    raw["shear"].update(target_axial_strain=strain, snapshot_strains=[0.0])
    cfg = ftconfig.validate_config(raw)
    run = ftconfig.run_table(cfg)[run_id]
    restart = ftconfig.shear_start_restart(results, run)
    stages.shear(ftconfig.shear_parameters(cfg, run), {"restart": restart},
                 {"macro": out / "macro.txt", "snapshots": out / "snapshots.json"}, None,
                 {"checkpoint_dir": out / "ck"})
    macro = read_macro(out / "macro.txt")
    meta = json.loads((out / "snapshots.json").read_text())
    target = meta["sigma3_target_pa"]
    single = np.abs(np.r_[macro["sigma2"], macro["sigma3"]] / target - 1.0)
    interval = np.r_[macro["sigma2_interval_mean"], macro["sigma3_interval_mean"]] / target - 1.0
    servo = meta.get("lateral_servo", {})
    crossing_s = servo.get("time_constant_s", np.nan) / servo.get("crossings", np.nan)
    return {"kappa": servo.get("crossings"), "integral_crossings": servo.get("integral_time_s", np.nan) / crossing_s,
            "mean": interval.mean(), "std": interval.std(), "abs_p90": np.percentile(np.abs(interval), 90),
            "single_max": single.max(), "single_p95": np.percentile(single, 95),
            "ufr_median": float(macro["ufr"].median()), "paused": float((macro["loading"] == 0).mean()),
            "steps": int(meta["steps"]), "strain": float(macro["axial_strain"].iloc[-1]),
            "dt": float(meta["timestep_s"]), "steps_per_percent": int(meta["steps"]) / (100 * float(macro["axial_strain"].iloc[-1])),
            "ufr_p90": float(macro["ufr"].quantile(0.9)),
            "q_p_last_half": float(macro["stress_ratio"][macro["axial_strain"] > 0.5 * strain].mean()),
            "e_end": float(macro["void_ratio"].iloc[-1]), "ev_end": float(macro["volumetric_strain"].iloc[-1])}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_id", nargs="?", default="hertz-narrow-dense-dry-p10kPa-seed1")
    parser.add_argument("--results", type=Path, default=REPO / "results")
    parser.add_argument("--strain", type=float, default=0.001)
    parser.add_argument("--variant", action="append", default=[], help="TAG=JSON overrides of numerics.shear")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--workdir", type=Path, default=None)
    args = parser.parse_args()
    variants = dict(DEFAULT_VARIANTS) if not args.variant else {}
    for item in args.variant:
        tag, _, text = item.partition("=")
        variants[tag] = json.loads(text) if text else {}
    cfg = ftconfig.validate_config(yaml.safe_load((REPO / "config" / "config.yaml").read_text()))
    runs = ftconfig.run_table(cfg)
    if args.run_id not in runs:
        raise SystemExit(f"run {args.run_id!r} is not in config/config.yaml's matrix ({', '.join(sorted(runs))})")
    state = runs[args.run_id].state
    restart = args.results / "states" / state.state_id / \
        ("wetted.restart" if state.suction_kpa is not None else "compressed.restart")
    if not restart.exists():
        print(f"skipped: {restart} does not exist (make it with `snakemake --cores 2 "
              f"{restart.with_suffix('.json')}`)")
        return 0
    work = args.workdir or Path(tempfile.mkdtemp(prefix="ftmodes-bench-servo-"))
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        futures = {tag: pool.submit(shear_variant, args.results, args.run_id, args.strain, over, work / tag)
                   for tag, over in variants.items()}
        rows = {tag: f.result() for tag, f in futures.items()}
    table = pd.DataFrame.from_dict(rows, orient="index")
    pd.set_option("display.width", 200)
    print(f"== lateral stress of {args.run_id} to {args.strain:g} axial strain (σ2,3/σ3 - 1; work dir {work})")
    print(table.to_string(float_format=lambda v: f"{v:.4g}"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
