"""Stage 1, preparation (paper 2.5): radius expansion to jamming with the preparation friction, rescaling
to the target PSD, and a settle with the stage friction between fixed walls (templates prepare.in,
settle.in)."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from ftmodes import layout
from ftmodes.analysis import packing
from ftmodes.io.dumps import read_dump
from ftmodes.protocol import geometry, numerics, runner
from ftmodes.protocol.common import (box_dims, common_values, domain, stage_friction, stage_logger, wall_specs,
                                     work_folder)


def jam_stress(params: dict) -> float:
    """The wall stress (Pa) that marks jamming: numerics.prep.jam_stress_* x the contact law's stress scale."""
    prep = params["numerics"]["prep"]
    key = "jam_stress_hooke" if params["contact_model"] == "hooke" else "jam_stress_hertz"
    return prep[key] * numerics.characteristic_stress(params)


def _fixed_walls(box: dict, work: Path, name: str, prefix: str, extent: float):
    stl = geometry.write_walls(work / name, box, extent)
    return wall_specs(box, stl, {w: "fixed" for w in geometry.WALLS}, prefix)


def _expand_once(params: dict, phi_guess: float, work: Path, binary: runner.Solver, logger) -> dict:
    """One radius-expansion pass: N from ``phi_guess``; returns the jammed state (before rescaling)."""
    num = params["numerics"]
    prep = num["prep"]
    d_mean = params["material"]["mean_diameter_m"]
    rho = params["material"]["particle_density_kg_m3"]
    edge = params["rve_edge_diameters"] * d_mean
    rng = np.random.default_rng(int(params["seed"]))
    diameters = geometry.diameters_for_solid_volume(rng, phi_guess * edge ** 3,
                                                    params["psd_min_ratio"] * d_mean,
                                                    params["psd_max_ratio"] * d_mean)
    classes = numerics.size_classes(params)
    types = classes.types_of(diameters)
    s0 = (prep["initial_solid_fraction"] / phi_guess) ** (1.0 / 3.0)
    half = 0.5 * edge
    box = {"xlo": -half, "xhi": half, "ylo": -half, "yhi": half, "zlo": -half, "zhi": half}
    positions = geometry.random_nonoverlapping(rng, 0.5 * s0 * diameters, np.full(3, -half),
                                               np.full(3, half))
    data = work / "initial.data"
    geometry.write_data_file(data, positions, s0 * diameters, rho, domain(box, num["domain_factor"]),
                             n_types=classes.n + 1, types=types)
    walls, pos, ids = _fixed_walls(box, work, "walls_prep", "wp", num["wall_extent_factor"] * edge)
    values = common_values(params, float(params["prep_friction"]), classes)
    growth_fast = (1.0 / s0) ** (prep["check_every"] / prep["expansion_steps"])
    # slow phase: strain rate of inertial number slow_inertial_number at the jamming stress
    slow_rate = numerics.inertial_rate(prep["slow_inertial_number"], jam_stress(params), params)
    growth_slow = 1.0 + slow_rate * float(values["dt"]) * prep["check_every"]
    values.update(data_file=str(data.resolve()), walls=walls, pos=pos, ids=ids,
                  growth_fast=f"{growth_fast:.12f}", growth_slow=f"{min(growth_slow, growth_fast):.12f}",
                  slow_coordination=prep["slow_coordination"],
                  check_every=prep["check_every"], jam_stress=f"{jam_stress(params):.6e}",
                  jam_checks=prep["jam_checks"], jam_coordination=prep["jam_coordination"], jam_relax_steps=prep["jam_relax_steps"],
                  max_steps=prep["max_steps"])
    (work / "progress.txt").unlink(missing_ok=True)
    wall_time = runner.run_input("prepare.in", values, work, "prepare", binary, num["timeout_s"])
    jammed = runner.read_keyvalues(work / "jammed.txt")
    dump = read_dump(work / "jammed.dump").table.sort_values("id")
    ids_sorted = dump["id"].to_numpy().astype(int)
    target_d = diameters[ids_sorted - 1]
    ratio = 2.0 * dump["radius"].to_numpy() / target_d
    if np.ptp(ratio) > 1e-9 * ratio.mean():
        raise runner.BlowUpError(f"radius expansion was not uniform (ratio spread {np.ptp(ratio):.3e})")
    scale = 1.0 / float(ratio.mean())  # grows the jammed packing to the target PSD
    phi_jam = float(np.sum(math.pi / 6 * (target_d / scale) ** 3) / edge ** 3)
    logger.info("prepare pass: N=%d phi_guess=%.4f phi_jam=%.4f scale=%.4f steps=%d wall=%.1fs",
                len(diameters), phi_guess, phi_jam, scale, jammed["step"], wall_time)
    return {"dump": dump, "target_d": target_d, "types": types[ids_sorted - 1], "scale": scale,
            "phi_jam": phi_jam, "steps": int(jammed["step"]), "wall_time_s": wall_time,
            "jammed": jammed, "box": box, "classes": classes, "edge": edge}


def _settle(params: dict, result: dict, work: Path, binary: runner.Solver) -> dict:
    """The jammed packing grown about the box centre to the target PSD, settled with the stage friction."""
    num = params["numerics"]
    scale = result["scale"]
    positions = result["dump"][["x", "y", "z"]].to_numpy() * scale
    box = {k: v * scale for k, v in result["box"].items()}
    data = work / "prepared.data"
    geometry.write_data_file(data, positions, result["target_d"], params["material"]["particle_density_kg_m3"],
                             domain(box, num["domain_factor"]), n_types=result["classes"].n + 1,
                             types=result["types"])
    walls, pos, ids = _fixed_walls(box, work, "walls_settle", "ws",
                                   num["wall_extent_factor"] * float(box_dims(box).max()))
    values = common_values(params, stage_friction(params), result["classes"])
    restart_tmp = work / "prepared.restart.tmp"
    values.update(data_file=str(data.resolve()), walls=walls, pos=pos, ids=ids,
                  relax_steps=num["prep"]["relax_steps"], restart_out=str(restart_tmp.resolve()))
    runner.run_input("settle.in", values, work, "settle", binary, num["timeout_s"])
    return {"settled": runner.read_keyvalues(work / "settled.txt"), "positions": positions, "box": box,
            "restart": restart_tmp, "dt": float(values["dt"])}


def _summary(params: dict, result: dict, settled: dict, passes: list, total_steps: int, t0: float) -> dict:
    box, diameters, kv = settled["box"], result["target_d"], settled["settled"]
    d_mean = params["material"]["mean_diameter_m"]
    void_ratio = geometry.void_ratio(box, diameters)
    margin = packing.INTERIOR_MARGIN_DIAMETERS * d_mean
    edge = float(box_dims(box).mean())
    return {
        "stage": "prepare", "sample_id": layout.sample_id_of(params),
        "void_ratio": void_ratio, "void_ratio_lammps": kv["voidratio"],
        "void_ratio_interior": packing.interior_void_ratio(settled["positions"], diameters / 2.0, box, margin),
        "interior_margin_m": margin,
        "solid_fraction": 1.0 / (1.0 + void_ratio), "n_particles": int(len(diameters)), "box": box,
        "edge_m": edge, "edge_diameters": float(edge / d_mean),
        "steps": total_steps, "wall_time_s": time.monotonic() - t0, "dt": settled["dt"],
        "prep_friction": float(params["prep_friction"]), "friction_after": stage_friction(params),
        "jam_stress_pa": jam_stress(params), "wall_stress_after_settle_pa": (kv["sxx"] + kv["syy"] + kv["szz"]) / 3,
        "jammed_wall_stress_pa": result["jammed"]["pwall"], "coordination_jammed": result["jammed"]["coord"],
        "passes": passes, "size_classes": result["classes"].n,
        "mean_diameter_number_m": float(np.mean(diameters)),
        "timestep_s": settled["dt"],
    }


def prepare_sample(params, inputs, outputs, log=None, extra=None, launch=None):
    """Radius expansion to jamming with the preparation friction, then friction reset (paper 2.5).

    Outputs ``restart`` (particles at the target PSD between fixed walls) and ``summary`` (JSON with
    void_ratio, n_particles, box, steps, wall_time_s, prep friction, jamming details).
    """
    logger = stage_logger(log)
    prep = params["numerics"]["prep"]
    binary = runner.solver_from_inputs(inputs, launch)
    work = work_folder(outputs["restart"], "prepare")
    width = params["psd_max_ratio"] - params["psd_min_ratio"]
    phi_guess = prep["solid_fraction_guess"][params["density"]] + prep["psd_solid_fraction_bonus"] * width
    t0 = time.monotonic()
    passes, total_steps = [], 0
    for _ in range(prep["max_passes"]):
        result = _expand_once(params, phi_guess, work, binary, logger)
        total_steps += result["steps"]
        passes.append({"phi_guess": phi_guess, "phi_jam": result["phi_jam"], "scale": result["scale"],
                       "n_particles": len(result["target_d"]), "steps": result["steps"]})
        if abs(result["scale"] - 1.0) <= prep["edge_tolerance"]:
            break
        phi_guess = result["phi_jam"]
    settled = _settle(params, result, work, binary)
    summary = _summary(params, result, settled, passes, total_steps + int(prep["relax_steps"]), t0)
    runner.atomic_copy(settled["restart"], Path(outputs["restart"]))
    settled["restart"].unlink(missing_ok=True)
    runner.atomic_write_json(Path(outputs["summary"]), summary)
    logger.info("prepared %s: e=%.4f (interior %.4f) N=%d edge=%.2f d", summary["sample_id"], summary["void_ratio"],
                summary["void_ratio_interior"], summary["n_particles"], summary["edge_diameters"])
    return summary
