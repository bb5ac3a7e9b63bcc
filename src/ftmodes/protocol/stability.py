"""Measured stability of a time step on a real state: hold it between fixed walls and watch its energy.

The step rules of ``numerics`` are analyses (a damped oscillator per sphere); this is the experiment that
checks them: a held, damped packing loses its kinetic energy, an integrator beyond its stability limit
feeds it (numerical heating). ``bench/bench_timestep.py`` scans the step with it on full-size states.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from ftmodes.protocol import geometry, numerics, runner
from ftmodes.protocol.common import common_values, servo_walls, stage_friction, state_summary


def held_state_energy(params: dict, restart: str | Path, dt: float, steps: int, every: int, work: Path,
                      binary: Path) -> dict:
    """Kinetic energy (translational + rotational, J) and UFR of ``restart`` held ``steps`` steps at ``dt``.

    Returns the series and its verdict: ``growth`` = mean energy over the last quarter / mean energy over
    the first quarter (a held damped state decays: growth < 1; heating: growth >> 1).
    """
    box = state_summary(restart)["box"]
    values = common_values(params, stage_friction(params), numerics.size_classes(params),
                           wall_damping_scale=float(params["numerics"]["shear"]["wall_damping_scale"]))
    work = Path(work)
    work.mkdir(parents=True, exist_ok=True)
    walls, pos, ids = servo_walls(box, work, "hold", params, 0.0, 0.0, {},
                                  kinds={w: "fixed" for w in geometry.WALLS})
    energy_out = work / "energy.txt"
    energy_out.unlink(missing_ok=True)
    values.update(dt=f"{dt:.9e}", read_restart=str(Path(restart).resolve()), walls=walls, pos=pos, ids=ids,
                  steps=int(steps), every=int(every), energy_out=str(energy_out.resolve()))
    wall_time = runner.run_input("hold.in", values, work, "hold", binary, params["numerics"]["timeout_s"])
    rows = np.loadtxt([ln for ln in energy_out.read_text().splitlines() if ln and not ln.startswith("#")], ndmin=2)
    energy = rows[:, 1] + rows[:, 2]
    quarter = max(1, len(energy) // 4)
    first, last = float(energy[:quarter].mean()), float(energy[-quarter:].mean())
    return {"dt": dt, "steps": int(steps), "step": rows[:, 0], "kinetic_energy_j": energy, "ufr": rows[:, 3],
            "first_quarter_j": first, "last_quarter_j": last, "growth": last / max(first, 1e-300),
            "final_ufr": float(rows[-1, 3]), "wall_time_s": wall_time}


def checkpoint_as_state(checkpoint: dict, work: Path) -> Path:
    """A shear checkpoint (``checkpoint.latest_checkpoint``) as a state ``held_state_energy`` can hold: its
    restart linked into ``work`` with the JSON summary a state carries (the box is where the walls stood at
    the checkpoint: the loop state's wall positions). The sheared states, past the peak, are the ones a
    shear step must be stable on."""
    work = Path(work)
    work.mkdir(parents=True, exist_ok=True)
    restart = work / f"checkpoint.{int(checkpoint['sstep'])}.restart"
    restart.unlink(missing_ok=True)
    os.symlink(Path(checkpoint["restart"]).resolve(), restart)
    box = {key: float(checkpoint[key]) for key in ("xlo", "xhi", "ylo", "yhi")}
    box.update(zlo=float(checkpoint["pos_zlo"]), zhi=float(checkpoint["pos_zhi"]))
    restart.with_suffix(".json").write_text(json.dumps({"box": box, "stage": "shear-checkpoint",
                                                        "shear_step": int(checkpoint["sstep"])}))
    return restart
