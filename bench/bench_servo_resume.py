"""A resumed shear's lateral servo, from rest (as before LIGGGHTS patch 0007) and continued (patch 0007): the
same strain increment from the same checkpoint of a full-size run, both ways.

    .venv/bin/python bench/bench_servo_resume.py RUN_ID [--results results] [--increment 0.001]
        [--window 0.0005] [--variants rest continued] [--workdir DIR]

Each variant shears a copy of the run's checkpoint folder (its two newest checkpoints, partial series, step
record; the source is only read) by ``--increment`` of axial strain (the copy's checkpoint key re-made for the
shortened target strain, as bench/bench_step_change.py does). "rest" starts the four lateral servos from
rest, as every resume did before 2026-12-18 (``shear.servo_resume`` returns nothing: no fix_modify);
"continued" is today's resume (``shear.servo_resume``: the wall velocities the checkpoint records, or for a
checkpoint written before they were recorded, the walls' mean velocities between its two newest
checkpoints). Both keep a wet shear's bridges (``shear.resumed_cohesion``; the docs' rows with the bridges
re-formed were measured before that). The variants run one after the other (one core). Prints, per variant, the lateral deviation
|σ2,3/σ3 − 1| of the interval mean and of single steps (max and p99) within the first ``--window`` of strain
after the resume and after it, and the largest deviation's strain. docs/protocol.md, "A resumed shear
continues its lateral servos", lists the results (and the second resume transient of the wet shears).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))
sys.path.insert(0, str(REPO / "bench"))

from bench_step_change import _params, copy_run_folder  # noqa: E402

from ftmodes import config as ftconfig  # noqa: E402
from ftmodes.io.dumps import read_macro  # noqa: E402
from ftmodes.protocol import checkpoint, stages  # noqa: E402
from ftmodes.protocol import shear as shear_stage  # noqa: E402


def lateral_stats(segment, sigma3: float, strain0: float, window: float) -> dict:
    """max and p99 of |σ2,3/σ3 − 1| (interval mean and single step) inside and after ``window`` of strain."""
    out = {}
    inside = (segment["axial_strain"] - strain0) < window
    for part, rows in (("first", segment[inside]), ("after", segment[~inside])):
        for kind, suffix in (("mean", "_interval_mean"), ("step", "")):
            dev = np.abs(np.r_[rows[f"sigma2{suffix}"], rows[f"sigma3{suffix}"]] / sigma3 - 1.0)
            out[f"{part}_{kind}_max"] = float(dev.max()) if dev.size else float("nan")
            out[f"{part}_{kind}_p99"] = float(np.percentile(dev, 99)) if dev.size else float("nan")
        out[f"{part}_rows"] = int(len(rows))
    return out


def resume_variant(results: Path, run_id: str, increment: float, window: float, variant: str, out: Path) -> dict:
    source = results / "runs" / run_id / "checkpoints"
    ck = stages.latest_checkpoint(source)
    start = read_macro(source / "macro.partial", complete_rows_only=True)
    start_strain = float(start[start["step"] <= ck["sstep"] + 0.5]["axial_strain"].iloc[-1])
    params, run = _params(run_id, {}, target=start_strain + increment)
    restart0 = ftconfig.shear_start_restart(results, run)
    ckdir = copy_run_folder(results, run_id, out, checkpoint.complete_checkpoints(source)[:2],
                            (".restart", ".state", checkpoint.DIGEST_SUFFIX))
    wet = params.get("suction_kpa") is not None
    (ckdir / "checkpoint_key.txt").write_text(checkpoint.checkpoint_key(params, restart0, wet) + "\n")
    original = shear_stage.servo_resume
    if variant == "rest":
        shear_stage.servo_resume = lambda *args, **kwargs: []
    try:
        meta = stages.shear(params, {"restart": restart0}, {"macro": out / "macro.txt", "snapshots": out / "s.json"},
                            out / "log", {"checkpoint_dir": ckdir})
    finally:
        shear_stage.servo_resume = original
    macro = read_macro(out / "macro.txt")
    segment = macro[macro["step"] > ck["sstep"]]
    stats = lateral_stats(segment, meta["sigma3_target_pa"], start_strain, window)
    worst = np.abs(np.c_[segment["sigma2_interval_mean"], segment["sigma3_interval_mean"]]
                   / meta["sigma3_target_pa"] - 1.0).max(axis=1)
    stats.update(from_strain=start_strain, sstep=int(ck["sstep"]), steps=int(segment["step"].iloc[-1] - ck["sstep"]),
                 worst_at=float(segment["axial_strain"].iloc[int(np.argmax(worst))] - start_strain),
                 wall_s=float(meta["wall_time_s_last_session"]))
    return stats


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("run_id")
    parser.add_argument("--results", type=Path, default=Path("results"))
    parser.add_argument("--increment", type=float, default=0.001)
    parser.add_argument("--window", type=float, default=0.0005)
    parser.add_argument("--variants", nargs="+", default=["rest", "continued"], choices=["rest", "continued"])
    parser.add_argument("--workdir", type=Path)
    args = parser.parse_args()
    if stages.latest_checkpoint(args.results / "runs" / args.run_id / "checkpoints") is None:
        print(f"{args.run_id}: no shear checkpoint under {args.results}: nothing to compare", file=sys.stderr)
        return 0
    root = Path(args.workdir or tempfile.mkdtemp(prefix="bench-servo-"))
    rows = {v: resume_variant(args.results, args.run_id, args.increment, args.window, v, root / v)
            for v in args.variants}
    first = next(iter(rows.values()))
    print(f"== {args.run_id}: {args.increment:g} of axial strain from {first['from_strain']:.5f} (shear step "
          f"{first['sstep']}; work in {root}); lateral |s/s3-1| in %, first {args.window:g} of strain | after")
    print("variant     steps  mean max / p99 | after   step max / p99 | after   worst at  wall(s)")
    for tag, r in rows.items():
        print(f"{tag:10s} {r['steps']:6d}  {100 * r['first_mean_max']:5.2f} / {100 * r['first_mean_p99']:5.2f} | "
              f"{100 * r['after_mean_max']:5.2f} / {100 * r['after_mean_p99']:5.2f}   "
              f"{100 * r['first_step_max']:5.2f} / {100 * r['first_step_p99']:5.2f} | "
              f"{100 * r['after_step_max']:5.2f} / {100 * r['after_step_p99']:5.2f}   {100 * r['worst_at']:.4f} %"
              f"  {r['wall_s']:6.0f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
