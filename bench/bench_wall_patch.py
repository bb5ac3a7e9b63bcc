"""Patch 0006 (mesh contact history walks only atoms with mesh neighbours) on a full-size shear: cost per
step with and without it, and whether it changes the trajectory.

    .venv/bin/python bench/bench_wall_patch.py [RUN_ID] [--results results] [--steps 3000] [--rounds 6]
        [--check-steps 2000] [--callgrind 400] [--patch 0006-...patch] [--build-baseline] [--workdir DIR]
        [--config config/config.yaml [config/beyond.yaml]]

Both binaries continue RUN_ID's shear (default hertz-narrow-dense-dry-p10kPa-seed1; a run of an overlay's
matrix with --config) from its newest checkpoint (results/runs/<run>/checkpoints, copied, never written),
or, where the run keeps none (a finished run), start it afresh from its compressed or wetted state, with the
study's own shear input
(shear.in rendered as a resumed shear renders it: walls, servo, control loop, measurements every
check_every steps), stopped after a fixed number of steps, no snapshots and no checkpoints.
"A" is the build without --patch (ftmodes.solver.patch_set_binary), "B" the project's build
(envs/liggghts/build.sh, all patches; `make liggghts`). A is the build of the recipe before the patch,
found in the cache; --build-baseline builds it if missing (else the bench says so and skips). Or any two
builds: --binary-a PATH and --binary-b PATH (e.g. a build with other compiler flags against the project's).

1. Timing: --rounds rounds of A then B (order alternating per round: ABBA...), --steps steps each: per
   run LIGGGHTS' loop time per step (wall clock) and the process's CPU time per step (the run's CPU
   seconds minus those of the same input stopped at once, i.e. restart, setup and final dumps, over the
   steps). On cores shared with other processes the wall clock mostly measures the scheduler, the CPU
   time far less. Printed: each run, each round's ratio B/A (its runs are adjacent), the medians, the
   ratio of the medians and the median of the rounds' ratios.
2. --callgrind STEPS (valgrind's callgrind; exact instruction counts, which shared cores cannot disturb):
   both binaries for STEPS steps and for 0 steps; instructions per step of the whole step and of the
   mesh-wall functions (difference over STEPS).
3. Same trajectory: --check-steps steps with each binary from the same checkpoint, then every atom's
   position, velocity, force and angular velocity, every wall contact's force (compute wall/gran/local)
   and the macro rows (wall stresses every check_every steps): the max difference relative to the
   quantity's largest magnitude (0 = bit for bit).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
import shutil
import statistics
import subprocess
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
from ftmodes.protocol import checkpoint, runner, shear  # noqa: E402

PATCH = "0006-mesh-contact-history-skip-atoms-without-mesh-neighbors.patch"
PARTICLE_FIELDS = ["x", "y", "z", "vx", "vy", "vz", "fx", "fy", "fz", "omegax", "omegay", "omegaz"]


def segment_input(params: dict, start_restart: Path, ckdir: Path, steps: int, work: Path, binary: Path) -> Path:
    """shear.in as the shear stage renders it when resuming from ckdir's newest checkpoint (shear.session_values),
    ending after ``steps`` shear steps (rounded up to check_every) with full-precision dumps of the final state."""
    logger = shear.stage_logger(None)
    folders = shear._folders({"macro": work / "shear" / "macro.txt"}, {"checkpoint_dir": ckdir})
    ck = checkpoint.latest_checkpoint(ckdir)  # None: a fresh shear from the start state
    snaps = sorted(float(s) for s in params["shear"]["snapshot_strains"])
    values, _, _ = shear.session_values(params, ck, folders, start_restart, runner.Solver(Path(binary)), 0, snaps,
                                        logger)
    values.update(next_snap="1e9", next_ckpt=10 ** 12)  # no snapshot, no checkpoint in the segment
    text = runner.render("shear.in", {**values, "workdir": str(work.resolve())})
    end = (int(ck["sstep"]) if ck is not None else 0) + steps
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
    ck = checkpoint.latest_checkpoint(source_ck)  # None (also for a missing folder): a fresh shear
    if ck is not None:
        for path in (ck["restart"], Path(ck["restart"]).with_suffix(".state"), source_ck / "time_step.json",
                     source_ck / "macro.partial", source_ck / "snapshots.log"):
            if Path(path).is_file():
                shutil.copy(path, ckdir / Path(path).name)
    return segment_input(params, start_restart, ckdir, steps, work, binary)


def _reset_macro(work: Path) -> None:
    """Every run of a work folder appends to the same partial macro series: start it from the checkpoint's."""
    macro, saved = work / "checkpoints" / "macro.partial", work / "macro.start"
    if saved.is_file():
        shutil.copy(saved, macro)
    else:
        shutil.copy(macro, saved)


def run(binary: Path, input_path: Path, timeout_s: float) -> tuple[float, int, float]:
    """Run the segment; LIGGGHTS' summed loop time (wall clock), steps, and the CPU seconds of the process."""
    work = input_path.parent
    for stale in ("final.dump", "walls.bin", "finished.txt", "segment.log"):
        (work / stale).unlink(missing_ok=True)
    _reset_macro(work)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    runner._run(input_path, work, work / "segment.log", work / "segment.screen", timeout_s, binary)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    if not (work / "final.dump").is_file():
        raise SystemExit(f"{binary}: the segment did not finish (log {work / 'segment.log'})")
    total, steps = 0.0, 0
    for m in re.finditer(r"Loop time of ([0-9.eE+-]+) on \d+ procs for (\d+) steps",
                         (work / "segment.log").read_text()):
        total += float(m.group(1))
        steps += int(m.group(2))
    return total, steps, cpu


WALL_FUNCTIONS = ("FixContactHistoryMesh::", "FixWallGran::post_force_mesh", "FixNeighlistMesh::", "memset")


def callgrind(binary: Path, input_path: Path, timeout_s: float) -> tuple[int, dict[str, int]]:
    """Instructions (Ir) of one run under callgrind: the total and per function (self cost)."""
    work = input_path.parent
    out = work / "callgrind.out"
    _reset_macro(work)
    cmd = ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", str(binary), "-in", str(input_path.resolve()),
           "-log", str(work / "callgrind.log"), "-echo", "none", "-screen", str(work / "callgrind.screen")]
    proc = solver.run_hard_limited(cmd, work, timeout_s)
    if proc.returncode != 0:
        raise SystemExit(f"callgrind run failed ({proc.returncode}): {proc.stderr[-2000:]}")
    text = subprocess.run(["callgrind_annotate", "--threshold=100", str(out)], capture_output=True, text=True,
                          check=True).stdout
    total, functions = 0, {}
    for line in text.splitlines():
        m = re.match(r"^\s*([\d,]+)\s+(?:\([^)]*\)\s+)?(\S.*)$", line)
        if not m:
            continue
        count, name = int(m.group(1).replace(",", "")), m.group(2)
        if "PROGRAM TOTALS" in name:
            total = count
        elif ":" in name:
            functions[name.split(":", 1)[1].split(" [")[0]] = count
    return total, functions


def final_state(work: Path) -> dict:
    atoms = read_dump(work / "final.dump").table.sort_values("id")
    walls = binary_dump.read_dump(work / "walls.bin", shear.WALL_COLUMNS).table
    walls = walls.sort_values(["id_i", "mesh_id", "tri_id"]).reset_index(drop=True)
    macro = read_macro(work / "checkpoints" / "macro.partial")
    start_rows = [ln for ln in (work / "macro.start").read_text().splitlines() if ln and not ln.startswith("#")]
    if start_rows:  # from a checkpoint: the rows after its last step are the segment's (a fresh shear's: all)
        macro = macro[macro["step"] > float(start_rows[-1].split()[0]) + 0.5].reset_index(drop=True)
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


def same_trajectory(params: dict, start_restart: Path, source_ck: Path, steps: int, work: Path,
                    binaries: dict[str, Path], timeout: float) -> float:
    """``steps`` steps with binary A and with B from the same start; the largest relative difference (printed)."""
    print(f"== same trajectory: {steps} steps with each binary")
    inputs = {tag: prepare(params, start_restart, source_ck, steps, work / f"check_{tag}", binaries["B"])
              for tag in binaries}
    for tag, binary in binaries.items():
        run(binary, inputs[tag], timeout)
    worst = compare(work / "check_A", work / "check_B")
    print(f"  largest relative difference: {worst:.3e}")
    return worst


def timing(params: dict, start_restart: Path, source_ck: Path, steps: int, rounds: int, work: Path,
           binaries: dict[str, Path], timeout: float) -> dict[str, float]:
    """``rounds`` rounds of A and B (ABBA...), ``steps`` steps each; printed per run and summarised; returns
    the median of the rounds' B/A ratios of the wall clock and of the CPU time per step."""
    print(f"== timing: {rounds} rounds x {steps} steps per binary, order alternating (ABBA...)")
    inputs = {tag: prepare(params, start_restart, source_ck, steps, work / f"time_{tag}", binaries["B"])
              for tag in binaries}
    setups = {tag: prepare(params, start_restart, source_ck, 0, work / f"setup_{tag}", binaries["B"])
              for tag in binaries}
    wall: dict[str, list[float]] = {"A": [], "B": []}
    cpu: dict[str, list[float]] = {"A": [], "B": []}
    for rnd in range(rounds):
        order = ("A", "B") if rnd % 2 == 0 else ("B", "A")
        for tag in order:
            loop, n_steps, cpu_run = run(binaries[tag], inputs[tag], timeout)
            _, _, cpu_setup = run(binaries[tag], setups[tag], timeout)
            wall[tag].append(1e3 * loop / n_steps)
            cpu[tag].append(1e3 * (cpu_run - cpu_setup) / n_steps)
            print(f"  round {rnd + 1} {tag}: {n_steps} steps, loop {wall[tag][-1]:.3f} ms/step wall clock, "
                  f"{cpu[tag][-1]:.3f} ms/step CPU (run {cpu_run:.2f} s - setup-only run {cpu_setup:.2f} s; "
                  f"load {os.getloadavg()[0]:.2f})", flush=True)
        print(f"  round {rnd + 1}: B/A = {wall['B'][-1] / wall['A'][-1]:.3f} wall clock, "
              f"{cpu['B'][-1] / cpu['A'][-1]:.3f} CPU")
    summary = {}
    for label, series in (("wall clock", wall), ("CPU", cpu)):
        med = {tag: statistics.median(v) for tag, v in series.items()}
        ratios = [b / a for a, b in zip(series["A"], series["B"])]
        summary[label] = statistics.median(ratios)
        print(f"  {label}: A median {med['A']:.3f} ms/step (best {min(series['A']):.3f}), B median "
              f"{med['B']:.3f} (best {min(series['B']):.3f}); B/A: ratio of the medians "
              f"{med['B'] / med['A']:.3f}, median of the rounds' ratios {summary[label]:.3f} "
              f"(range {min(ratios):.3f}-{max(ratios):.3f}), best/best {min(series['B']) / min(series['A']):.3f}")
    return summary


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_id", nargs="?", default="hertz-narrow-dense-dry-p10kPa-seed1")
    parser.add_argument("--results", type=Path, default=REPO / "results")
    parser.add_argument("--steps", type=int, default=3000, help="steps of each timed run")
    parser.add_argument("--rounds", type=int, default=6, help="timed rounds (one run of each binary)")
    parser.add_argument("--check-steps", type=int, default=2000, help="steps of the trajectory check (0: none)")
    parser.add_argument("--callgrind", type=int, default=0, metavar="STEPS",
                        help="count instructions per step under callgrind over STEPS steps (0: no)")
    parser.add_argument("--patch", default=PATCH, help="the patch that A leaves out")
    parser.add_argument("--build-baseline", action="store_true", help="build A if it is not cached")
    parser.add_argument("--binary-a", type=Path, default=None, help="A: this LIGGGHTS binary instead")
    parser.add_argument("--binary-b", type=Path, default=None, help="B: this LIGGGHTS binary instead")
    parser.add_argument("--workdir", type=Path, default=None)
    parser.add_argument("--config", nargs="+", default=["config/config.yaml"],
                        help="config file and overlays (e.g. config/config.yaml config/beyond.yaml)")
    args = parser.parse_args()
    cfg = ftconfig.load_config(*(REPO / c for c in args.config))
    runs = ftconfig.run_table(cfg)
    if args.run_id not in runs:
        raise SystemExit(f"run {args.run_id!r} is not in the matrix of {' '.join(args.config)}")
    run_cfg = runs[args.run_id]
    params = ftconfig.shear_parameters(cfg, run_cfg)
    start_restart = ftconfig.shear_start_restart(args.results, run_cfg)
    source_ck = args.results / "runs" / args.run_id / "checkpoints"
    if not start_restart.is_file():
        print(f"skipped: needs {start_restart}")
        return 0
    try:
        baseline = args.binary_a or solver.patch_set_binary([args.patch], build=args.build_baseline)
    except solver.SolverError as err:
        print(f"skipped: {err}\n(build it with --build-baseline: one LIGGGHTS build, 3-15 min)")
        return 0
    binaries = {"A": baseline, "B": args.binary_b or solver.liggghts_binary()}
    work = args.workdir or Path(tempfile.mkdtemp(prefix="ftmodes-bench-wallpatch-"))
    timeout = float(params["numerics"]["timeout_s"])
    ck = checkpoint.latest_checkpoint(source_ck)
    start = (f"checkpoint {ck['restart'].name} (shear step {int(ck['sstep'])})" if ck is not None
             else f"the start of its shear ({start_restart.name}: the run has no checkpoint)")
    print(f"{args.run_id} from {start}; load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; "
          f"work dir {work}")
    named = {"A": args.binary_a is not None, "B": args.binary_b is not None}
    for tag, binary in binaries.items():
        what = "" if named[tag] else f" (without {args.patch})" if tag == "A" else " (all patches)"
        print(f"  {tag}: {binary}{what}")

    worst = None
    if args.check_steps > 0:
        worst = same_trajectory(params, start_restart, source_ck, args.check_steps, work, binaries, timeout)
    if args.rounds > 0:
        timing(params, start_restart, source_ck, args.steps, args.rounds, work, binaries, timeout)
    if args.callgrind > 0:
        print(f"== instructions per step (callgrind, {args.callgrind} steps minus 0 steps)")
        counts = {}
        for tag, binary in binaries.items():
            full = prepare(params, start_restart, source_ck, args.callgrind, work / f"cg_{tag}", binaries["B"])
            empty = prepare(params, start_restart, source_ck, 0, work / f"cg0_{tag}", binaries["B"])
            (n_total, n_funcs), (z_total, z_funcs) = (callgrind(binary, path, 20 * timeout) for path in (full, empty))
            counts[tag] = ((n_total - z_total) / args.callgrind,
                           {f: (n_funcs.get(f, 0) - z_funcs.get(f, 0)) / args.callgrind for f in n_funcs})
        (a_total, a_funcs), (b_total, b_funcs) = counts["A"], counts["B"]
        print(f"  whole step: A {a_total / 1e6:.2f} M, B {b_total / 1e6:.2f} M instructions, B/A {b_total / a_total:.3f}")
        names = sorted({f for f in (*a_funcs, *b_funcs) if any(key in f for key in WALL_FUNCTIONS)},
                       key=lambda f: -a_funcs.get(f, 0))
        for name in names:
            a, b = a_funcs.get(name, 0), b_funcs.get(name, 0)
            if max(a, b) >= 1e-4 * a_total:
                print(f"  {name[:90]:90s} A {a / 1e6:7.3f} M ({100 * a / a_total:5.2f} %)  "
                      f"B {b / 1e6:7.3f} M ({100 * b / b_total:5.2f} %)")
    print(json.dumps({"max_relative_difference": worst}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
