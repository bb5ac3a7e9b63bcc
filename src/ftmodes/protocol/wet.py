"""Stage 3, wetting (paper 4.1): the compressed state read back with the capillary model on at the run's
suction and equilibrated at the boundary stress of its compression (the compression loop, compress.in)."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from ftmodes.protocol import runner
from ftmodes.protocol.common import stage_logger, work_folder
from ftmodes.protocol.compress import compress_to, undamped_hold


def wet_sample(params, inputs, outputs, log=None, extra=None, launch=None):
    """Switch on the capillary model at the run's suction with the boundary stress held (paper 4.1).

    Equilibrates (stress within tolerance, UFR small, at least numerics.wet.min_steps); records the degree
    of saturation (water volume / void volume), number of bridges and the void-ratio change.
    """
    logger = stage_logger(log)
    num = params["numerics"]
    binary = runner.solver_from_inputs(inputs, launch)
    work = work_folder(outputs["restart"], "wet")
    compressed = json.loads(Path(inputs["summary"]).read_text())
    t0 = time.monotonic()
    target = float(compressed["target_stress_pa"])
    params = {**params, "numerics": {**num, "compress": {**num["compress"], "max_steps": num["wet"]["max_steps"]}}}
    state = compress_to(params, inputs["restart"], compressed["box"], target, work, binary, "wet", logger,
                        wet=True, min_steps=num["wet"]["min_steps"])
    stresses = [state["sxx"], state["syy"], state["szz"]]
    summary = {
        "stage": "wet", "suction_kpa": float(params["suction_kpa"]), "target_stress_pa": target,
        "stress_reached_pa": float(np.mean(stresses)), "stresses_pa": stresses,
        "max_stress_deviation": float(max(abs(s / target - 1) for s in stresses)),
        "degree_of_saturation": state["saturation"], "n_bridges": int(round(state["nbridges"])),
        "water_volume_m3": state["watervolume"], "void_ratio": state["voidratio"],
        "void_ratio_dry": compressed["void_ratio"], "void_ratio_change": state["voidratio"] - compressed["void_ratio"],
        "ufr": state["ufr"], "coordination_number": state["coord"], "mean_overlap_m": state["mean_overlap"],
        "n_particles": compressed["n_particles"], "box": state["box"], "steps": int(state["step"]),
        "wall_time_s": time.monotonic() - t0, "timestep_s": state["dt"],
        "capillary": params["capillary"], **undamped_hold(state),
    }
    runner.atomic_copy(state["restart"], Path(outputs["restart"]))
    runner.atomic_write_json(Path(outputs["summary"]), summary)
    logger.info("wetted: Sr=%.4f bridges=%d de=%.4e", summary["degree_of_saturation"], summary["n_bridges"],
                summary["void_ratio_change"])
    return summary
