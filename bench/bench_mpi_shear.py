"""MPI speedup of the shear: one full-size compressed state sheared for a fixed number of steps on 1 and
N ranks, printed as the speedup of the LIGGGHTS loop (goal >= 1.7 on 2 ranks).

    .venv/bin/python bench/bench_mpi_shear.py --state results/states/hertz-narrow-dense-seed1-sstar0.001 \
        [--steps 20000] [--ranks 1,2] [--repeats 1] [--workdir DIR]

The shear is the study's own stage (ftmodes.protocol.stages.shear, workflow template, servo, measurements
every check_every steps) at a fixed axial rate (the inertial-number cap), with no UFR pause, no snapshots
and no checkpoints, to the strain that --steps steps of the stage's own step take at that rate (the run
may take more or fewer: the servo sets the true axial rate); every rank count runs the same steps.
1 rank uses the serial build, N ranks the OpenMPI build (envs/liggghts/build.sh --mpi). Meaningful only
on otherwise idle cores: the script prints the load average and refuses to time when it exceeds
--max-load (pass --max-load inf to time anyway).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import shutil
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from ftmodes import config as ftconfig  # noqa: E402
from ftmodes.job_resources import particle_count  # noqa: E402
from ftmodes.protocol import numerics, stages  # noqa: E402
from ftmodes.solver import Launch, liggghts_binary  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


def shear_params(state_id: str, config_path: Path) -> dict:
    config = ftconfig.load_config(config_path)
    runs = [r for r in ftconfig.run_table(config).values() if r.state.state_id == state_id]
    if not runs:
        raise SystemExit(f"no run of {config_path} shears the state '{state_id}'")
    state = runs[0].state
    params = {**ftconfig.sample_parameters(config, state.sample), "run": runs[0].describe(),
              "stress_kind": state.stress_kind, "stress_value": state.stress_value, "shear": dict(config["shear"])}
    if state.suction_kpa is not None:
        params.update(suction_kpa=state.suction_kpa, capillary=ftconfig.capillary_parameters(config, state.bridge_law))
    return ftconfig.for_stage(params, "shear")


def shear_step(params: dict, restart: Path, work: Path) -> float:
    """The step the shear stage will take on this state (the contact-stiffness rule probes the state)."""
    classes = stages._classes_from_params(params)
    values = stages._common_values(params, stages._stage_friction(params), classes)
    work.mkdir(parents=True, exist_ok=True)
    rule = stages._shear_time_step(params, restart, stages._state_summary(restart)["box"], values, work, work,
                                   liggghts_binary("serial"), resumed=False, logger=stages._logger(None))
    return float(rule["dt"])


def fixed_steps(params: dict, sigma3: float, steps: int, dt: float) -> dict:
    """The shear at the cap's fixed rate for about ``steps`` steps of ``dt``, no pauses, snapshots or
    checkpoints."""
    sh = dict(params["numerics"]["shear"], adaptive=False, fixed_rate_fraction=1.0, checkpoint_every=10 ** 9,
              lateral_tolerance=0)
    rate_per_step = numerics.inertial_rate(sh["inertial_number_max"], sigma3, params) * dt
    shear = dict(params["shear"], snapshot_strains=[], ufr_limit=1e9,
                 target_axial_strain=(steps - 0.5) * rate_per_step)
    return {**params, "numerics": {**params["numerics"], "shear": sh}, "shear": shear}


def loop_seconds(log: Path) -> tuple[float, int]:
    """LIGGGHTS' summed "Loop time of T on P procs for S steps" lines of one log."""
    total, steps = 0.0, 0
    for m in re.finditer(r"Loop time of ([0-9.eE+-]+) on \d+ procs for (\d+) steps", log.read_text()):
        total += float(m.group(1))
        steps += int(m.group(2))
    return total, steps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--state", type=Path, required=True, help="a results/states/<id> folder (compressed or wetted)")
    ap.add_argument("--config", type=Path, default=REPO / "config" / "config.yaml")
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--ranks", default="1,2")
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--max-load", type=float, default=0.5)
    ap.add_argument("--workdir", type=Path)
    args = ap.parse_args()
    restart = next((args.state / n for n in ("wetted.restart", "compressed.restart") if (args.state / n).is_file()), None)
    if restart is None:
        raise SystemExit(f"{args.state} holds no compressed.restart or wetted.restart")
    load = os.getloadavg()[0]
    print(f"load average {load:.2f} on {os.cpu_count()} cores")
    if load > args.max_load:
        raise SystemExit(f"not timed: load {load:.2f} > --max-load {args.max_load} (other processes share the cores)")
    params = shear_params(args.state.name, args.config)
    summary = json.loads(restart.with_suffix(".json").read_text())
    sigma3 = float(summary.get("target_stress_pa", summary.get("stress_reached_pa")))
    work = Path(args.workdir or tempfile.mkdtemp(prefix="bench_mpi_shear_"))
    dt = shear_step(params, restart, work / "step_probe")
    params = fixed_steps(params, sigma3, args.steps, dt)
    ranks = [int(r) for r in args.ranks.split(",")]
    print(f"{args.state.name}: {summary.get('n_particles', particle_count(params))} particles, {args.steps} steps "
          f"of {dt:.4e} s")
    best: dict[int, float] = {}
    for repeat in range(args.repeats):
        for n in ranks:
            binary = liggghts_binary("serial" if n == 1 else "mpi")
            run_dir = work / f"ranks{n}-{repeat}"
            shutil.rmtree(run_dir, ignore_errors=True)
            (run_dir / "state").mkdir(parents=True)
            shutil.copy(restart, run_dir / "state" / restart.name)
            shutil.copy(restart.with_suffix(".json"), run_dir / "state" / restart.with_suffix(".json").name)
            solver_file = run_dir / "liggghts.path"
            solver_file.write_text(f"{binary}\n")
            start = time.monotonic()
            stages.shear(params, {"solver": str(solver_file), "restart": str(run_dir / "state" / restart.name)},
                         {"macro": str(run_dir / "shear" / "macro.txt"),
                          "snapshots": str(run_dir / "shear" / "snapshots.json")},
                         log=str(run_dir / "shear.log"), launch=Launch(n))
            wall = time.monotonic() - start
            loop, steps = loop_seconds(next((run_dir / "shear" / "work").glob("shear_*.log")))
            per_step = loop / max(steps, 1)
            best[n] = min(best.get(n, math.inf), per_step)
            print(f"  {n} rank(s): {steps} steps, loop {loop:.1f} s ({1e3 * per_step:.3f} ms/step), stage {wall:.1f} s")
    if 1 in best:
        for n in ranks:
            if n > 1:
                print(f"speedup on {n} ranks: {best[1] / best[n]:.2f} (efficiency {best[1] / best[n] / n:.2f})")


if __name__ == "__main__":
    main()
