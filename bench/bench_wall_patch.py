"""Patch 0006 (mesh contact history walks only atoms with mesh neighbours) on a full-size shear: cost per
step with and without it, and whether it changes the trajectory.

    .venv/bin/python bench/bench_wall_patch.py [RUN_ID] [--results results] [--steps 3000] [--rounds 4]
        [--check-steps 2000] [--patch 0006-...patch] [--workdir DIR]

Both binaries continue RUN_ID's shear (default hertz-narrow-dense-dry-p10kPa-seed1) from its newest
checkpoint (results/runs/<run>/checkpoints, copied, never written) with the study's own shear input
(shear.in rendered as a resumed shear renders it: walls, servo, control loop, measurements every
check_every steps), stopped after a fixed number of steps, no snapshots and no checkpoints.
"A" is the build without --patch (ftmodes.solver.patch_set_binary), "B" the project's build
(envs/liggghts/build.sh, all patches); neither is built here (`make liggghts`; A is the build of the
recipe before the patch, which `patch_set_binary(..., build=True)` makes).

1. Timing: --rounds rounds of A then B (order alternating per round: ABBA...), --steps steps each, the
   LIGGGHTS loop time per step of every run, the median and best of each and the ratio B/A of the
   medians, plus each round's own ratio (the machine's noise is ~15 %; a round's two runs are adjacent).
2. Same trajectory: --check-steps steps with each binary from the same checkpoint, then every atom's
   position, velocity, force and angular velocity, every wall contact's force (compute wall/gran/local)
   and the macro rows (wall stresses every check_every steps): the max difference relative to the
   quantity's largest magnitude (0 = bit for bit).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import statistics
import sys
import tempfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))

from ftmodes import config as ftconfig  # noqa: E402
from ftmodes import solver  # noqa: E402
from ftmodes.io import binary_dump  # noqa: E402
from ftmodes.io.dumps import read_dump, read_macro  # noqa: E402
from ftmodes.protocol import checkpoint, geometry, numerics, runner, servo, shear  # noqa: E402
from ftmodes.protocol.common import box_dims, common_values, servo_walls, stage_friction, state_summary  # noqa: E402

PATCH = "0006-mesh-contact-history-skip-atoms-without-mesh-neighbors.patch"
PARTICLE_FIELDS = ["x", "y", "z", "vx", "vy", "vz", "fx", "fy", "fz", "omegax", "omegay", "omegaz"]


def segment_input(params: dict, start_restart: Path, ckdir: Path, steps: int, work: Path, binary: Path) -> Path:
    """shear.in as the shear stage renders it when resuming from ckdir's newest checkpoint, ending after
    ``steps`` shear steps (rounded up to check_every) with full-precision dumps of the final state."""
    sh = params["numerics"]["shear"]
    logger = shear.stage_logger(None)
    folders = shear._folders({"macro": work / "shear" / "macro.txt"}, {"checkpoint_dir": ckdir})
    state0 = state_summary(start_restart)
    sigma3 = float(state0.get("target_stress_pa", state0.get("stress_reached_pa")))
    box0 = state0["box"]
    dims0 = box_dims(box0)
    rate_cap0 = numerics.inertial_rate(sh["inertial_number_max"], sigma3, params)
    ck = checkpoint.latest_checkpoint(ckdir)
    if ck is None:
        raise SystemExit(f"{ckdir} holds no complete checkpoint")
    loop, box, restart = shear._start(params, ck, folders, state0, rate_cap0, [], start_restart, logger)
    loop.update(next_snap=1e9, next_ckpt=10 ** 12)  # no snapshot, no checkpoint in the segment
    values = common_values(params, stage_friction(params), numerics.size_classes(params),
                           wall_damping_scale=float(sh["wall_damping_scale"]))
    step_rule = shear.shear_time_step(params, start_restart, box0, values, work, ckdir, binary, resumed=True,
                                      logger=logger)
    values["dt"] = f"{step_rule['dt']:.9e}"
    dt = float(values["dt"])
    vel_max = shear._servo_speed_limit(params, rate_cap0, float(dims0[2]), values, dt)
    _, kp, ki = servo.lateral_servo(params, state0, sigma3, float(dims0[0]), dt, vel_max)
    kinds = {w: ("moving" if w.startswith("z") else "servo") for w in geometry.WALLS}
    walls, pos, ids = servo_walls(box, work, "0", params, vel_max, kp, {"x": "tx", "y": "ty"}, kinds=kinds,
                                  velocity={"zlo": "vzlo", "zhi": "vzhi"}, ki=ki)
    values.update(read_restart=str(Path(restart).resolve()), walls=walls, pos=pos, ids=ids,
                  **shear._loop_values(params, loop, folders, sigma3, box0, [], step_rule, dt))
    text = runner.render("shear.in", {**values, "workdir": str(work.resolve())})
    end = int(ck["sstep"]) + steps
    stop = f'if "${{sstep}} >= {end}" then "jump SELF finished"\n'
    text = text.replace("label           shear_loop\n", "label           shear_loop\n" + stop, 1)
    assert stop in text, "shear.in has no 'label shear_loop'"
    fmt = " ".join(["%d"] + ["%.17g"] * len(PARTICLE_FIELDS))
    wall_columns = " ".join(f"c_wl[{i}]" for i in range(1, 19))
    text += (f'write_dump      all custom {work.resolve()}/final.dump id {" ".join(PARTICLE_FIELDS)} '
             f'modify sort id format "{fmt}"\n'
             f"write_dump      all local {work.resolve()}/walls.bin {wall_columns}\n")
    path = work / "segment.in"
    path.write_text(text)
    return path


def prepare(params: dict, start_restart: Path, source_ck: Path, steps: int, work: Path, binary: Path) -> Path:
    """A work folder with its own copy of the newest checkpoint (and the run's time step) and the input."""
    if work.exists():
        shutil.rmtree(work)
    ckdir = work / "checkpoints"
    ckdir.mkdir(parents=True)
    ck = checkpoint.latest_checkpoint(source_ck)
    if ck is None:
        raise SystemExit(f"{source_ck} holds no complete checkpoint")
    for path in (ck["restart"], Path(ck["restart"]).with_suffix(".state"), source_ck / "time_step.json",
                 source_ck / "macro.partial", source_ck / "snapshots.log"):
        if Path(path).is_file():
            shutil.copy(path, ckdir / Path(path).name)
    return segment_input(params, start_restart, ckdir, steps, work, binary)


def run(binary: Path, input_path: Path, timeout_s: float) -> tuple[float, int]:
    """Run the segment; LIGGGHTS' summed loop time and steps."""
    work = input_path.parent
    for stale in ("final.dump", "walls.bin", "finished.txt", "segment.log"):
        (work / stale).unlink(missing_ok=True)
    macro = work / "checkpoints" / "macro.partial"
    saved = work / "macro.start"
    if saved.is_file():
        shutil.copy(saved, macro)
    else:
        shutil.copy(macro, saved)
    runner._run(input_path, work, work / "segment.log", work / "segment.screen", timeout_s, binary)
    if not (work / "final.dump").is_file():
        raise SystemExit(f"{binary}: the segment did not finish (log {work / 'segment.log'})")
    total, steps = 0.0, 0
    for m in re.finditer(r"Loop time of ([0-9.eE+-]+) on \d+ procs for (\d+) steps",
                         (work / "segment.log").read_text()):
        total += float(m.group(1))
        steps += int(m.group(2))
    return total, steps


def final_state(work: Path) -> dict:
    atoms = read_dump(work / "final.dump").table.sort_values("id")
    walls = binary_dump.read_dump(work / "walls.bin", shear.WALL_COLUMNS).table
    walls = walls.sort_values(["id_i", "mesh_id", "tri_id"]).reset_index(drop=True)
    macro = read_macro(work / "checkpoints" / "macro.partial")
    start = read_macro(work / "macro.start")
    macro = macro[macro["step"] > start["step"].iloc[-1] + 0.5].reset_index(drop=True)  # the segment's rows
    return {"atoms": atoms.reset_index(drop=True), "walls": walls, "macro": macro}


def relative_difference(a: np.ndarray, b: np.ndarray) -> float:
    """max |a - b| over the largest |a| (one scale per quantity, so near-zero entries do not blow it up)."""
    scale = float(np.max(np.abs(a))) if a.size else 0.0
    return float(np.max(np.abs(a - b))) / scale if scale > 0 else float(np.max(np.abs(a - b), initial=0.0))


def compare(work_a: Path, work_b: Path) -> float:
    a, b = final_state(work_a), final_state(work_b)
    worst = 0.0
    if not np.array_equal(a["atoms"]["id"], b["atoms"]["id"]):
        raise SystemExit("the two runs end with different atoms")
    print(f"  atoms: {len(a['atoms'])}, wall contacts: {len(a['walls'])} / {len(b['walls'])}, "
          f"macro rows: {len(a['macro'])} / {len(b['macro'])}")
    for group in ("x y z", "vx vy vz", "fx fy fz", "omegax omegay omegaz"):
        cols = group.split()
        d = relative_difference(a["atoms"][cols].to_numpy(), b["atoms"][cols].to_numpy())
        worst = max(worst, d)
        print(f"  particles {group:20s} max rel. difference {d:.3e}")
    if len(a["walls"]) != len(b["walls"]) or not np.array_equal(a["walls"][["id_i", "mesh_id", "tri_id"]],
                                                                b["walls"][["id_i", "mesh_id", "tri_id"]]):
        print("  wall contacts differ (different contact sets)")
        worst = np.inf
    else:
        for group in ("fx fy fz", "fnx fny fnz", "ftx fty ftz", "cpx cpy cpz"):
            cols = group.split()
            d = relative_difference(a["walls"][cols].to_numpy(), b["walls"][cols].to_numpy())
            worst = max(worst, d)
            print(f"  wall contacts {group:18s} max rel. difference {d:.3e}")
    if len(a["macro"]) != len(b["macro"]):
        print("  macro rows differ in number")
        worst = np.inf
    else:
        cols = ["sigma1", "sigma2", "sigma3", "axial_strain", "volumetric_strain", "ufr", "coordination_number"]
        d = max(relative_difference(a["macro"][c].to_numpy(), b["macro"][c].to_numpy()) for c in cols)
        worst = max(worst, d)
        print(f"  macro rows ({', '.join(cols)}) max rel. difference {d:.3e}")
    return worst


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_id", nargs="?", default="hertz-narrow-dense-dry-p10kPa-seed1")
    parser.add_argument("--results", type=Path, default=REPO / "results")
    parser.add_argument("--steps", type=int, default=3000, help="steps of each timed run")
    parser.add_argument("--rounds", type=int, default=4, help="timed rounds (one run of each binary)")
    parser.add_argument("--check-steps", type=int, default=2000, help="steps of the trajectory check (0: none)")
    parser.add_argument("--patch", default=PATCH, help="the patch that A leaves out")
    parser.add_argument("--workdir", type=Path, default=None)
    args = parser.parse_args()
    cfg = ftconfig.validate_config(ftconfig.load_config(REPO / "config" / "config.yaml"))
    runs = ftconfig.run_table(cfg)
    if args.run_id not in runs:
        raise SystemExit(f"run {args.run_id!r} is not in config/config.yaml's matrix")
    run_cfg = runs[args.run_id]
    params = ftconfig.shear_parameters(cfg, run_cfg)
    start_restart = ftconfig.shear_start_restart(args.results, run_cfg)
    source_ck = args.results / "runs" / args.run_id / "checkpoints"
    if not start_restart.is_file() or checkpoint.latest_checkpoint(source_ck) is None:
        print(f"skipped: needs {start_restart} and a checkpoint in {source_ck}")
        return 0
    binaries = {"A": solver.patch_set_binary([args.patch]), "B": solver.liggghts_binary()}
    work = args.workdir or Path(tempfile.mkdtemp(prefix="ftmodes-bench-wallpatch-"))
    timeout = float(params["numerics"]["timeout_s"])
    ck = checkpoint.latest_checkpoint(source_ck)
    print(f"{args.run_id} from checkpoint {ck['restart'].name} (shear step {int(ck['sstep'])}); "
          f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; work dir {work}")
    for tag, binary in binaries.items():
        print(f"  {tag}: {binary}{' (without ' + args.patch + ')' if tag == 'A' else ' (all patches)'}")

    worst = None
    if args.check_steps > 0:
        print(f"== same trajectory: {args.check_steps} steps with each binary")
        inputs = {tag: prepare(params, start_restart, source_ck, args.check_steps, work / f"check_{tag}", binaries["B"])
                  for tag in binaries}
        for tag, binary in binaries.items():
            run(binary, inputs[tag], timeout)
        worst = compare(work / "check_A", work / "check_B")
        print(f"  largest relative difference: {worst:.3e}")

    if args.rounds > 0:
        print(f"== timing: {args.rounds} rounds x {args.steps} steps per binary, order alternating (ABBA...)")
        inputs = {tag: prepare(params, start_restart, source_ck, args.steps, work / f"time_{tag}", binaries["B"])
                  for tag in binaries}
        per_step: dict[str, list[float]] = {"A": [], "B": []}
        for rnd in range(args.rounds):
            order = ("A", "B") if rnd % 2 == 0 else ("B", "A")
            for tag in order:
                loop, steps = run(binaries[tag], inputs[tag], timeout)
                per_step[tag].append(1e3 * loop / steps)
                print(f"  round {rnd + 1} {tag}: {steps} steps, {1e3 * loop / steps:.3f} ms/step "
                      f"(load {os.getloadavg()[0]:.2f})", flush=True)
            print(f"  round {rnd + 1}: B/A = {per_step['B'][-1] / per_step['A'][-1]:.3f}")
        med = {tag: statistics.median(v) for tag, v in per_step.items()}
        for tag, v in per_step.items():
            print(f"  {tag}: median {med[tag]:.3f} ms/step, best {min(v):.3f}, worst {max(v):.3f}")
        ratios = [b / a for a, b in zip(per_step["A"], per_step["B"])]
        print(f"  B/A: median of the rounds' ratios {statistics.median(ratios):.3f} (range {min(ratios):.3f}-"
              f"{max(ratios):.3f}); ratio of the medians {med['B'] / med['A']:.3f}; best/best "
              f"{min(per_step['B']) / min(per_step['A']):.3f}")
    print(json.dumps({"max_relative_difference": worst}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
