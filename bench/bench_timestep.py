"""The shear's time step against the measured stability of real states.

For each run's starting state (compressed or wetted): the contact-stiffness analysis
(numerics.hertz_state_time_step: the worst sphere's velocity-Verlet limit and the step the rule takes),
then the state held between fixed walls at several steps (multiples of the Rayleigh step), with the
kinetic-energy growth over the hold (a held damped state decays; a step beyond stability heats it).

    python bench/bench_timestep.py RUN_ID [RUN_ID ...] [--results results] [--factors 1 2 3 4 6]
                                   [--hold-time-rayleigh-steps 40000] [--config config/config.yaml]
                                   [--from-checkpoint]

The hold lasts the same simulated time for every factor (``--hold-time-rayleigh-steps`` Rayleigh steps).
``--from-checkpoint`` holds each run's newest shear checkpoint instead of its starting state: the sheared
state past the peak, with the stiffness the shear really meets.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))

from ftmodes import config as ftconfig  # noqa: E402
from ftmodes.io.dumps import read_dump  # noqa: E402
from ftmodes.protocol import numerics, runner, stability, stages  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("run_ids", nargs="+")
    parser.add_argument("--results", default="results")
    parser.add_argument("--config", default=str(REPO / "config" / "config.yaml"))
    parser.add_argument("--factors", type=float, nargs="+", default=[1.0, 2.0, 3.0, 4.0, 6.0])
    parser.add_argument("--hold-time-rayleigh-steps", type=int, default=40000)
    parser.add_argument("--from-checkpoint", action="store_true",
                        help="hold the run's newest shear checkpoint instead of its starting state")
    args = parser.parse_args()
    cfg = ftconfig.validate_config(ftconfig.load_config(args.config))
    binary = runner.solver.liggghts_binary()
    for run_id in args.run_ids:
        run = ftconfig.run_table(cfg)[run_id]
        params = ftconfig.shear_parameters(cfg, run)
        restart = ftconfig.shear_start_restart(args.results, run)
        with tempfile.TemporaryDirectory(prefix="bench-dt-") as tmp:
            work = Path(tmp)
            if args.from_checkpoint:
                ck = stages.latest_checkpoint(Path(args.results) / "runs" / run_id / "checkpoints")
                if ck is None:
                    print(f"== {run_id}: no shear checkpoint in {args.results}", file=sys.stderr)
                    return 1
                restart = stability.checkpoint_as_state(ck, work / "state")
            classes = stages._classes_from_params(params)
            values = stages._common_values(params, stages._stage_friction(params), classes)
            rule = stages._shear_time_step(params, restart, stages._state_summary(restart)["box"], values, work,
                                           work, binary, resumed=False, logger=stages._logger(None))
            rayleigh_step = rule.get("dt_rayleigh", float(values["dt"]))
            print(f"== {run_id}: {restart}")
            if "stability_limit" in rule:
                print(f"analysis: worst-sphere limit {rule['stability_limit']:.4e} s "
                      f"({rule['stability_limit'] / rayleigh_step:.2f} x Rayleigh step, {rule['limiting_mode']}), "
                      f"rule dt {rule['dt']:.4e} s ({rule['dt'] / rayleigh_step:.2f} x); largest overlap "
                      f"{rule['max_pair_overlap_m']:.3e} m (pairs), {rule['max_wall_overlap_m']:.3e} m (walls)")
                no_growth = {**params, "numerics": {**params["numerics"], "shear": {
                    **params["numerics"]["shear"], "dt_overlap_growth": 1.0}}}
                atoms = read_dump(work / "state_positions.dump").table
                bare = numerics.hertz_state_time_step(no_growth, atoms["radius"].to_numpy(),
                                                      atoms[["x", "y", "z"]].to_numpy(),
                                                      stages._state_summary(restart)["box"],
                                                      float(params["numerics"]["shear"]["wall_damping_scale"]))
                print(f"analysis without overlap growth: limit {bare['stability_limit']:.4e} s "
                      f"({bare['stability_limit'] / rayleigh_step:.2f} x Rayleigh step)")
            print("factor  dt(s)       steps    KE first q. (J)  KE last q. (J)  KE max (J)  vs ref.  final UFR  wall(s)")
            reference = None
            for factor in args.factors:
                dt = factor * rayleigh_step
                steps = int(round(args.hold_time_rayleigh_steps / factor))
                try:
                    held = stability.held_state_energy(params, restart, dt, steps, max(1, steps // 40),
                                                       work / f"hold_{factor:g}", binary)
                    last = held["last_quarter_j"]
                    reference = last if reference is None else reference
                    print(f"{factor:6.2f}  {dt:.4e}  {steps:7d}  {held['first_quarter_j']:15.4e}  {last:14.4e}"
                          f"  {held['kinetic_energy_j'].max():10.4e}  {last / reference:7.3g}  {held['final_ufr']:9.3g}"
                          f"  {held['wall_time_s']:7.1f}", flush=True)
                except runner.BlowUpError as err:
                    print(f"{factor:6.2f}  {dt:.4e}  {steps:7d}  blew up: {str(err).splitlines()[0][:80]}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
