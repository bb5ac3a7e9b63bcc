"""Profile-guided and link-time optimisation of the project's LIGGGHTS, measured against its build.

    .venv/bin/python bench/bench_pgo.py [--results results] [--config config/config.yaml [config/beyond.yaml]]
        [--run RUN_ID ...] [--train-steps 3000] [--steps 2000] [--rounds 4] [--check-steps 1000]
        [--workdir DIR]

1. The recipe's source tree: envs/liggghts/build.sh (FTMODES_KEEP_BUILD_TREE=1) into a cache of the bench's
   own, so that B is the same tarball, patches and models as the project's build A, compiled once more.
2. In that tree the serial makefile's own flags plus ``-fprofile-generate``: an instrumented binary, which
   runs the study's shear input (bench_wall_patch.prepare: a run's newest checkpoint continued, or a
   finished run's shear started afresh from its compressed or wetted state) --train-steps steps on each --run.
3. The same tree rebuilt with those flags plus ``-flto -fprofile-use``: binary B.
4. Per --run, against A (``ftmodes.solver.liggghts_binary()``): bench_wall_patch.same_trajectory (B must
   give the same steps bit for bit: the flags leave the floating-point semantics alone) and
   bench_wall_patch.timing (B/A of the CPU time per step, ABBA rounds in this one run).

The default runs are a dry and a wet (toroidal, s = 20 kPa) Hertz narrow dense shear at 10 kPa and the dry
Hooke narrow dense sigma* shear of the paper's matrix, each started afresh (results/states must hold their
states: `make restore-state`). Training and measurement use the same inputs. envs/liggghts/README.md,
"Compiler flags", lists what it measured.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))
sys.path.insert(0, str(REPO / "bench"))

import bench_wall_patch as segments  # noqa: E402
from ftmodes import config as ftconfig  # noqa: E402
from ftmodes import solver  # noqa: E402

DEFAULT_RUNS = ["hertz-narrow-dense-dry-p10kPa-seed1", "hertz-narrow-dense-wet-s20kPa-p10kPa-seed1",
                "hooke-narrow-dense-dry-sstar0.001-seed1"]
BUILD_JOBS = os.environ.get("FTMODES_BUILD_JOBS", "2")


def source_tree(work: Path) -> Path:
    """The LIGGGHTS src/ folder of a build of the project's recipe kept with its objects (build.sh)."""
    env = {**os.environ, "FTMODES_CACHE": str(work / "cache"), "FTMODES_KEEP_BUILD_TREE": "1"}
    binary = subprocess.run([str(REPO / "envs" / "liggghts" / "build.sh"), "--print-path"], env=env, check=True,
                            capture_output=True, text=True).stdout.strip()
    src = Path(binary).parents[1] / "build-tree" / "src"
    if not (src / "MAKE" / "Makefile.serial").is_file():
        raise SystemExit(f"build.sh left no source tree at {src}")
    return src


def build(src: Path, name: str, extra_flags: str, log: Path) -> Path:
    """``make <name>`` in ``src`` with the serial makefile's compile and link flags plus ``extra_flags``."""
    text = (src / "MAKE" / "Makefile.serial").read_text()
    for key in ("CCFLAGS", "LINKFLAGS"):
        text = re.sub(rf"^{key} =(.*)$", lambda m: f"{key} ={m.group(1)} {extra_flags}", text, count=1, flags=re.M)
    (src / "MAKE" / f"Makefile.{name}").write_text(text)
    with open(log, "w") as out:
        subprocess.run(["make", f"-j{BUILD_JOBS}", name], cwd=src, stdout=out, stderr=subprocess.STDOUT, check=True)
    return src / f"lmp_{name}"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--results", type=Path, default=REPO / "results")
    parser.add_argument("--config", nargs="+", default=["config/config.yaml"])
    parser.add_argument("--run", nargs="+", default=DEFAULT_RUNS, help="runs to train and measure on")
    parser.add_argument("--train-steps", type=int, default=3000)
    parser.add_argument("--steps", type=int, default=2000, help="steps of each timed run")
    parser.add_argument("--rounds", type=int, default=4)
    parser.add_argument("--check-steps", type=int, default=1000)
    parser.add_argument("--workdir", type=Path, default=None)
    args = parser.parse_args()
    cfg = ftconfig.load_config(*(REPO / c for c in args.config))
    table = ftconfig.run_table(cfg)
    cases = []
    for run_id in args.run:
        if run_id not in table:
            raise SystemExit(f"run {run_id!r} is not in the matrix of {' '.join(args.config)}")
        start = ftconfig.shear_start_restart(args.results, table[run_id])
        if not start.is_file():
            print(f"skipped: needs {start} (make restore-state)")
            return 0
        cases.append((run_id, ftconfig.shear_parameters(cfg, table[run_id]), start,
                      args.results / "runs" / run_id / "checkpoints"))
    work = args.workdir or Path(tempfile.mkdtemp(prefix="ftmodes-bench-pgo-"))
    work.mkdir(parents=True, exist_ok=True)
    baseline = solver.liggghts_binary()
    print(f"A: {baseline}; work dir {work}; load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")

    src = source_tree(work)
    profile = work / "profile"
    generate = build(src, "pgo_generate", f"-fprofile-generate={profile} -fprofile-update=single",
                     work / "build-generate.log")
    print(f"== training: {args.train_steps} steps of each run with the instrumented build")
    for run_id, params, start, source_ck in cases:
        segment = segments.prepare(params, start, source_ck, args.train_steps, work / "train" / run_id, generate)
        loop, steps, cpu = segments.run(generate, segment, float(params["numerics"]["timeout_s"]))
        print(f"  {run_id}: {steps} steps, {cpu:.1f} CPU s")
    optimised = build(src, "pgo_use", f"-flto={BUILD_JOBS} -fprofile-use={profile} -fprofile-correction "
                      "-Wno-missing-profile", work / "build-use.log")
    binaries = {"A": baseline, "B": optimised}
    print(f"B: {optimised} (the serial flags + -flto -fprofile-use)")

    results = {}
    for run_id, params, start, source_ck in cases:
        print(f"######## {run_id}")
        timeout = float(params["numerics"]["timeout_s"])
        case_dir = work / "compare" / run_id
        worst = (segments.same_trajectory(params, start, source_ck, args.check_steps, case_dir, binaries, timeout)
                 if args.check_steps > 0 else None)
        ratios = segments.timing(params, start, source_ck, args.steps, args.rounds, case_dir, binaries, timeout)
        results[run_id] = {"max_relative_difference": worst, "cpu_ratio_b_over_a": ratios["CPU"],
                           "wall_ratio_b_over_a": ratios["wall clock"]}
    print(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
