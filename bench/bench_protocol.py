"""Protocol cost: steps and wall time per stage, adaptive vs fixed axial rate, projected full-matrix time.

    .venv/bin/python bench/bench_protocol.py [--results results] [--quick-results results/quick]
                                             [--no-rate-comparison] [--strain 0.02]
                                             [--confining-kpa 10] [--edge-diameters 6] [--inertial-cap I]

1. Per stage (prepare, compress, wet, shear) of every run found under the results folders: steps, wall
   seconds, steps per second and particle-steps per second (from the stages' JSON summaries and
   snapshots.json, which the workflow writes).
2. Adaptive vs fixed rate, measured in one run of this script on a freshly prepared 6 d̄ Hertz sample at
   σ* = 0.001: one adaptive shear to --strain, then fixed-rate shears at 1, 1/2, 1/4, ... of the inertial
   cap (--inertial-cap, high enough that the UFR bound is what binds) until one needs no pause (its UFR
   never exceeds the limit): that is the fixed rate which meets the same bound. Printed: steps of both and
   their ratio (goal ≥ 3). At σ* = 0.001 (MPa stresses) and the study's cap of I = 1e-3 the UFR stays
   below 0.01 at a fixed rate (no pauses), so there the cap, not the UFR, sets the rate and adaptivity
   cannot save steps. At 10 kPa it is the other way round: the UFR bound holds only up to ≈ 1/5 of the cap
   (fixed 1/4 of the cap paused 80 % of the time; docs/protocol.md, "The 10 kPa chain"): `--confining-kpa 10`
   compares there, at the study's cap of 1e-3.
3. Projection of the full default matrix on 2 cores: every run's stage steps (measured where the run
   exists at full size, else the measured steps of the same stage kind scaled by the strain path) times
   the measured full-size cost per step, summed and divided by 2 (the DAG keeps both cores busy).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))

from ftmodes import config as ftconfig  # noqa: E402
from ftmodes.io.dumps import read_macro  # noqa: E402
from ftmodes.protocol import stages  # noqa: E402
from ftmodes.solver import liggghts_binary  # noqa: E402


def stage_table(results: Path, label: str) -> pd.DataFrame:
    rows = []
    for kind, pattern in [("prepare", "samples/*/prepared.json"), ("compress", "states/*/compressed.json"),
                          ("wet", "states/*/wetted.json")]:
        for path in sorted(results.glob(pattern)):
            s = json.loads(path.read_text())
            rows.append({"profile": label, "stage": kind, "id": path.parent.name, "n_particles": s.get("n_particles"),
                         "steps": s.get("steps"), "wall_s": s.get("wall_time_s")})
    n_by_sample = {r["id"]: r["n_particles"] for r in rows if r["stage"] == "prepare"}
    for path in sorted(results.glob("runs/*/shear/snapshots.json")):
        s = json.loads(path.read_text())
        run_id = path.parents[1].name
        n = next((v for k, v in n_by_sample.items() if run_id.startswith(k.rsplit("-seed", 1)[0])), None)
        if s.get("sessions", 1) != 1:
            continue  # resumed runs: the last session's wall time is not the run's
        rows.append({"profile": label, "stage": "shear", "id": run_id, "n_particles": n, "steps": s["steps"],
                     "wall_s": s["wall_time_s_last_session"]})
    table = pd.DataFrame(rows)
    if not table.empty:
        table["steps_per_s"] = table["steps"] / table["wall_s"]
        table["particle_steps_per_s"] = table["steps_per_s"] * table["n_particles"]
    return table


def rate_comparison(strain: float, workdir: Path, inertial_cap: float, confining_kpa: float | None = None,
                    edge_diameters: int = 6) -> dict:
    """Adaptive shear vs fixed-rate shears (halving from the cap) of one freshly prepared Hertz narrow dense
    sample, compressed to σ* = 0.001 (confining_kpa None) or to confining_kpa."""
    os.environ.setdefault("FTMODES_LIGGGHTS", str(liggghts_binary()))
    base = {"studies": {"dry": {}, "wet": {}}, "rve": {"edge_diameters": edge_diameters},
            "shear": {"target_axial_strain": strain, "snapshot_strains": [0.0]}}
    stress_kind, stress_value = ("dimensionless", 0.001) if confining_kpa is None else ("absolute", confining_kpa)
    cfg = ftconfig.validate_config(base)
    sample = ftconfig.Sample("hertz", "narrow", "dense", 1)
    sp = ftconfig.sample_parameters(cfg, sample)
    stages.prepare_sample(sp, {}, {"restart": workdir / "p.restart", "summary": workdir / "p.json"}, None, {})
    cp = {**sp, "stress_kind": stress_kind, "stress_value": stress_value}
    stages.compress_sample(cp, {"restart": workdir / "p.restart", "summary": workdir / "p.json"},
                           {"restart": workdir / "c.restart", "summary": workdir / "c.json"}, None, {})

    def shear(tag: str, numerics_shear: dict) -> pd.DataFrame:
        c = ftconfig.validate_config({**base, "numerics": {"shear": {"inertial_number_max": inertial_cap,
                                                                      **numerics_shear}}})
        params = {**ftconfig.sample_parameters(c, sample), "run": {"run_id": tag}, "stress_kind": stress_kind,
                  "stress_value": stress_value, "shear": c["shear"]}
        out = workdir / tag
        t0 = time.monotonic()
        stages.shear(params, {"restart": workdir / "c.restart"},
                     {"macro": out / "macro.txt", "snapshots": out / "snapshots.json"}, None,
                     {"checkpoint_dir": out / "ck"})
        macro = read_macro(out / "macro.txt")
        macro.attrs["wall_s"] = time.monotonic() - t0
        macro.attrs["ufr_limit"] = float(c["shear"]["ufr_limit"])
        return macro

    adaptive = shear("adaptive", {"adaptive": True})
    result = {"strain": strain, "stress": f"{stress_value:g} kPa" if confining_kpa is not None else "sigma* 0.001",
              "edge_diameters": edge_diameters, "inertial_cap": inertial_cap,
              "adaptive_steps": int(adaptive["step"].iloc[-1]),
              "adaptive_wall_s": adaptive.attrs["wall_s"],
              "adaptive_paused_rows": int((adaptive["loading"] == 0).sum()),
              "adaptive_max_ufr": float(adaptive["ufr"].max()), "fixed_tries": []}
    fraction = 1.0
    for _ in range(8):
        fixed = shear(f"fixed{fraction:g}", {"adaptive": False, "fixed_rate_fraction": fraction})
        paused = int((fixed["loading"] == 0).sum())
        result["fixed_tries"].append({"fraction_of_cap": fraction, "steps": int(fixed["step"].iloc[-1]),
                                      "paused_rows": paused, "max_ufr": float(fixed["ufr"].max()),
                                      "wall_s": fixed.attrs["wall_s"]})
        if paused == 0 and float(fixed["ufr"].max()) <= float(fixed.attrs.get("ufr_limit", 0.01)):
            result["fixed_steps"] = int(fixed["step"].iloc[-1])
            result["fixed_fraction"] = fraction
            result["ratio_fixed_over_adaptive"] = result["fixed_steps"] / result["adaptive_steps"]
            break
        fraction /= 2
    return result


def _shear_efficiency(results: Path) -> dict[str, dict[str, float]]:
    """Steps actually taken / steps at the inertial cap, per shear of a results folder (pauses, slow starts)."""
    out = {}
    for path in sorted(results.glob("runs/*/shear/snapshots.json")):
        meta = json.loads(path.read_text())
        run_dir = path.parents[1]
        strain = float(read_macro(path.parent / "macro.txt")["axial_strain"].iloc[-1])
        out[run_dir.name] = {"steps": meta["steps"], "dt": meta["timestep_s"], "sigma3": meta["sigma3_target_pa"],
                             "strain": strain}
    return out


def projection(table: pd.DataFrame, quick_results: Path, capillary_cost_ratio: float) -> dict | None:
    """Wall time of the full default matrix on 2 cores, from measured costs.

    Every stage that exists at full size counts with its measured wall time. A shear not (yet) run at full
    size is estimated as: minimum steps at the inertial cap (target strain / (cap rate x dt), at the run's
    σ3 and the full-size dt) x the excess of steps over that minimum measured on the same run in the quick
    profile, times the full-size cost per step of the measured shears (x the capillary/dry step cost ratio of
    bench_capillary for wet runs). The DAG keeps both cores busy, so wall = CPU / 2 (lower bound).
    """
    from ftmodes.protocol import numerics
    cfg = ftconfig.load_config(REPO / "config" / "config.yaml")
    runs = ftconfig.run_table(cfg)
    full = table[table["profile"] == "full"] if not table.empty else table
    measured_cpu = float(full["wall_s"].sum()) if not full.empty else 0.0
    full_shears = full[full["stage"] == "shear"] if not full.empty else full
    if full_shears.empty:
        return {"note": "no full-size shear measured yet: no cost per shear step to project with",
                "measured_full_size_cpu_s": measured_cpu}
    s_per_step = float((full_shears["wall_s"] / full_shears["steps"]).median())
    quick_meta = _shear_efficiency(quick_results)
    quick_cfg = ftconfig.load_config(REPO / "config" / "quick.yaml")
    estimated = []
    for run_id, run in runs.items():
        if run_id in set(full_shears["id"]):
            continue
        st = run.state
        sp = ftconfig.sample_parameters(cfg, st.sample)
        dt = numerics.time_step(sp)
        sigma3 = st.stress_value * 1e3 if st.stress_kind == "absolute" else None
        if sigma3 is None:
            ref = full_shears["steps"].median()
            steps = float(ref)
        else:
            cap = numerics.inertial_rate(cfg["numerics"]["shear"]["inertial_number_max"], sigma3, sp)
            minimum = cfg["shear"]["target_axial_strain"] / (cap * dt)
            excess = 1.0
            q = quick_meta.get(run_id)
            if q:
                qsp = ftconfig.sample_parameters(quick_cfg, st.sample)
                qcap = numerics.inertial_rate(quick_cfg["numerics"]["shear"]["inertial_number_max"], sigma3, qsp)
                excess = q["steps"] / (q["strain"] / (qcap * q["dt"]))
            steps = minimum * excess
        cost = steps * s_per_step * (capillary_cost_ratio if st.suction_kpa is not None else 1.0)
        estimated.append({"run_id": run_id, "steps_estimated": int(steps), "cpu_s_estimated": cost})
    est_cpu = sum(e["cpu_s_estimated"] for e in estimated)
    return {"full_size_s_per_shear_step": s_per_step, "measured_full_size_cpu_s": measured_cpu,
            "estimated_shears": estimated, "projected_total_cpu_h": (measured_cpu + est_cpu) / 3600,
            "projected_wall_h_on_2_cores": (measured_cpu + est_cpu) / 3600 / 2}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--results", type=Path, default=REPO / "results")
    parser.add_argument("--quick-results", type=Path, default=REPO / "results" / "quick")
    parser.add_argument("--no-rate-comparison", action="store_true")
    parser.add_argument("--strain", type=float, default=0.02)
    parser.add_argument("--capillary-cost-ratio", type=float, default=1.27,
                        help="wet/dry cost per step (bench/bench_capillary.py: 1.25-1.28 with the tabulated bridge, "
                             "2.5-2.85 with capillary_table off)")
    parser.add_argument("--inertial-cap", type=float, default=None,
                        help="inertial-number cap of both rate schemes in the comparison (default: 0.05 at σ*, "
                             "where the UFR bound then limits the rate; the study's 1e-3 with --confining-kpa, "
                             "where the UFR bound binds below it)")
    parser.add_argument("--confining-kpa", type=float, default=None,
                        help="compare at this confining stress (the wet study's 10) instead of σ* = 0.001")
    parser.add_argument("--edge-diameters", type=int, default=6, help="RVE edge of the comparison sample")
    args = parser.parse_args()
    pd.set_option("display.width", 200)
    pd.set_option("display.max_rows", 200)
    tables = [stage_table(args.quick_results, "quick"), stage_table(args.results, "full")]
    table = pd.concat([t for t in tables if not t.empty], ignore_index=True) if any(not t.empty for t in tables) \
        else pd.DataFrame()
    print("== steps and wall time per stage")
    print(table.to_string(index=False, float_format=lambda v: f"{v:.4g}") if not table.empty else "(no results found)")
    if not table.empty:
        print(table.groupby(["profile", "stage"])[["steps", "wall_s", "particle_steps_per_s"]].median()
              .to_string(float_format=lambda v: f"{v:.4g}"))
    if not args.no_rate_comparison:
        with tempfile.TemporaryDirectory(prefix="ftmodes-bench-rate-") as tmp:
            cap = args.inertial_cap or (0.05 if args.confining_kpa is None else 1e-3)
            stress = "σ* = 0.001" if args.confining_kpa is None else f"{args.confining_kpa:g} kPa"
            print(f"== adaptive vs fixed axial rate ({args.edge_diameters} d̄ Hertz narrow dense, {stress}, "
                  f"inertial cap {cap:g})")
            result = rate_comparison(args.strain, Path(tmp), cap, args.confining_kpa, args.edge_diameters)
            for k, v in result.items():
                print(f"{k}: {v}")
            if "ratio_fixed_over_adaptive" in result:
                print(f"RATIO steps(fixed, meeting the UFR bound) / steps(adaptive) = "
                      f"{result['ratio_fixed_over_adaptive']:.2f} (goal >= 3)")
            else:
                print("no fixed rate down to 1/128 of the cap met the bound without pauses")
    proj = projection(table, args.quick_results, args.capillary_cost_ratio) if not table.empty else None
    if proj:
        print("== projected wall time of the full default matrix (goal <= 4 h on 2 cores)")
        for k, v in proj.items():
            print(f"{k}: {v}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
