"""A shear's step changed at a checkpoint: the same strain increment at the run's own step and at the step
the current rule gives, both from the run's newest checkpoint.

    .venv/bin/python bench/bench_step_change.py RUN_ID [--results results] [--increment 0.005]
        [--variant TAG='{"dt_safety": 1.6}'] ... [--jobs 2] [--workdir DIR]

Each variant shears a copy of the run's checkpoint folder (restart, loop state, partial series, step
record) by ``--increment`` of axial strain with its ``numerics.shear`` overrides on top of
config/config.yaml (a key ``numerics.KEY`` sets a key of ``numerics`` itself, e.g. a step below the Rayleigh
step: ``'{"dt_safety": 1.0, "numerics.dt_fraction_rayleigh": 0.14}'``); the default variants are "kept" (the
run's own step: the settings the run was started with) and "default" (the current defaults: the run moves
to the rule's step at the checkpoint, as the study's own resume does, ``shear.shear_time_step``). The copy's checkpoint key is re-made for the shortened target
strain (the only other change), so both variants resume instead of starting afresh. Prints, per variant, the
steps taken, q/p over the second half of the increment (mean ± std), e and ε_v at its end, the UFR
(median, p90, share above the bound), the paused share and the lateral interval-mean deviation
(std, |.| p90, |.| p99). docs/protocol.md, "The Hertz shear step on the sheared states", lists the tables.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))

from ftmodes import config as ftconfig  # noqa: E402
from ftmodes.io.dumps import read_macro  # noqa: E402
from ftmodes.protocol import checkpoint, stages  # noqa: E402

# the step-size settings the study's runs were started with (before 2026-12-18)
KEPT = {"dt_safety": 1.0}
DEFAULT_VARIANTS = {"kept": KEPT, "default": {}}


def _params(run_id: str, overrides: dict, target: float | None = None) -> tuple[dict, ftconfig.Run]:
    raw = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
    for key, value in overrides.items():  # "numerics.KEY": a key of numerics itself (the Rayleigh step's fraction)
        if key.startswith("numerics."):
            raw.setdefault("numerics", {})[key.removeprefix("numerics.")] = value
        else:
            raw.setdefault("numerics", {}).setdefault("shear", {})[key] = value
    if target is not None:  # the snapshots past it go (those before keep their indices in the loop state)
        raw["shear"]["target_axial_strain"] = target
        raw["shear"]["snapshot_strains"] = [s for s in raw["shear"]["snapshot_strains"] if s <= target]
    cfg = ftconfig.validate_config(raw)
    run = ftconfig.run_table(cfg)[run_id]
    return ftconfig.shear_parameters(cfg, run), run


def copy_run_folder(results: Path, run_id: str, out: Path, checkpoints: list[dict], suffixes) -> Path:
    """A copy of a run's resume state in ``out`` (``out/ck``: the given checkpoints' files with ``suffixes``,
    the partial series, snapshot log and step record; ``out/snapshots``: the snapshots it took, which a
    resume needs whole). Copied: a variant may take later snapshots, and the run's own folder is only read."""
    source = results / "runs" / run_id / "checkpoints"
    ckdir = out / "ck"
    ckdir.mkdir(parents=True)
    snapshots = results / "runs" / run_id / "shear" / "snapshots"
    if snapshots.is_dir():
        shutil.copytree(snapshots, out / "snapshots")
    for name in ("macro.partial", "snapshots.log", "time_step.json"):
        if (source / name).is_file():
            shutil.copy2(source / name, ckdir / name)
    for ck in checkpoints:
        for suffix in suffixes:
            path = Path(ck["restart"]).with_suffix(suffix)
            if path.is_file():
                shutil.copy2(path, ckdir / path.name)
    return ckdir


def step_variant(results: Path, run_id: str, increment: float, overrides: dict, out: Path) -> dict:
    source = results / "runs" / run_id / "checkpoints"
    ck = stages.latest_checkpoint(source)
    start = read_macro(source / "macro.partial", complete_rows_only=True)
    start_strain = float(start[start["step"] <= ck["sstep"] + 0.5]["axial_strain"].iloc[-1])
    params, run = _params(run_id, overrides, target=start_strain + increment)
    restart0 = ftconfig.shear_start_restart(results, run)
    ckdir = copy_run_folder(results, run_id, out, [ck], (".restart", ".state"))
    wet = params.get("suction_kpa") is not None
    (ckdir / "checkpoint_key.txt").write_text(checkpoint.checkpoint_key(params, restart0, wet) + "\n")
    meta = stages.shear(params, {"restart": restart0}, {"macro": out / "macro.txt", "snapshots": out / "s.json"},
                        out / "log", {"checkpoint_dir": ckdir})
    macro = read_macro(out / "macro.txt")
    segment = macro[macro["step"] > ck["sstep"]]
    half = segment[segment["axial_strain"] >= start_strain + 0.5 * increment]
    target = meta["sigma3_target_pa"]
    interval = np.abs(np.r_[segment["sigma2_interval_mean"], segment["sigma3_interval_mean"]] / target - 1.0)
    ufr = segment["ufr"].to_numpy()
    history = meta["time_step"]["history"]
    return {"dt": history[-1]["dt"], "dt_before": history[0]["dt"] if len(history) == 1 else history[-2]["dt"],
            "steps": int(segment["step"].iloc[-1] - ck["sstep"]), "from_strain": start_strain,
            "qp_mean": float(half["stress_ratio"].mean()), "qp_std": float(half["stress_ratio"].std()),
            "e_end": float(segment["void_ratio"].iloc[-1]), "ev_end": float(segment["volumetric_strain"].iloc[-1]),
            "ufr_median": float(np.median(ufr)), "ufr_p90": float(np.percentile(ufr, 90)),
            "ufr_above": float(np.mean(ufr > float(params["shear"]["ufr_limit"]))),
            "paused": float(np.mean(segment["loading"] == 0)),
            "lat_std": float(np.std(np.r_[segment["sigma2_interval_mean"], segment["sigma3_interval_mean"]] / target)),
            "lat_p90": float(np.percentile(interval, 90)), "lat_p99": float(np.percentile(interval, 99)),
            "wall_s": float(meta["wall_time_s_last_session"])}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("run_id")
    parser.add_argument("--results", type=Path, default=Path("results"))
    parser.add_argument("--increment", type=float, default=0.005)
    parser.add_argument("--variant", action="append", default=[],
                        help='TAG=JSON of numerics.shear overrides ("numerics.KEY" for a key of numerics)')
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--workdir", type=Path)
    args = parser.parse_args()
    variants = dict(DEFAULT_VARIANTS) if not args.variant else {
        tag: json.loads(text) for tag, text in (v.split("=", 1) for v in args.variant)}
    if stages.latest_checkpoint(args.results / "runs" / args.run_id / "checkpoints") is None:
        print(f"{args.run_id}: no shear checkpoint under {args.results}: nothing to compare", file=sys.stderr)
        return 0
    root = Path(args.workdir or tempfile.mkdtemp(prefix="bench-step-"))
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        futures = {tag: pool.submit(step_variant, args.results, args.run_id, args.increment, overrides,
                                    root / tag) for tag, overrides in variants.items()}
        rows = {tag: future.result() for tag, future in futures.items()}
    print(f"== {args.run_id}: {args.increment:g} of axial strain from {next(iter(rows.values()))['from_strain']:.5f}"
          f" (work in {root})")
    print("variant   dt (s)      steps   q/p (± std)        e end     ev end     UFR med / p90 / >lim   paused"
          "  lateral std / p90 / p99   wall(s)")
    for tag, r in rows.items():
        print(f"{tag:8s}  {r['dt']:.4e}  {r['steps']:6d}  {r['qp_mean']:.4f} ± {r['qp_std']:.4f}  {r['e_end']:.5f}"
              f"  {r['ev_end']:+.5f}  {r['ufr_median']:.4f} / {r['ufr_p90']:.4f} / {100 * r['ufr_above']:.1f} %"
              f"  {100 * r['paused']:4.1f} %  {100 * r['lat_std']:.2f} / {100 * r['lat_p90']:.2f} / "
              f"{100 * r['lat_p99']:.2f} %  {r['wall_s']:7.0f}")
    if "kept" in rows and len(rows) > 1:
        for tag, r in rows.items():
            if tag != "kept":
                print(f"steps per strain, kept / {tag}: {rows['kept']['steps'] / r['steps']:.3f} "
                      f"(step ratio {r['dt'] / rows['kept']['dt']:.3f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
