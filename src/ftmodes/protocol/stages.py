"""The four LIGGGHTS stages of the study (paper 2.5, 3.1, 4.1), called by scripts/*.py.

Signature of every stage: ``(params, inputs, outputs, log, extra)`` — see docs/data-contract.md.
Each stage renders a template of workflow/templates/ into a work folder next to its outputs, runs it,
checks the result and writes its outputs atomically (a failed stage leaves no complete-looking file).
"""

from __future__ import annotations

import json
import logging
import math
import shutil
import time
from pathlib import Path

import numpy as np

from ftmodes.protocol import geometry, numerics, runner

LOG = logging.getLogger("ftmodes.protocol")


# --------------------------------------------------------------------------------------------- helpers


def _logger(log: str | Path | None) -> logging.Logger:
    logger = logging.getLogger(f"ftmodes.protocol.{id(log)}")
    logger.setLevel(logging.INFO)
    logger.handlers.clear()
    if log:
        Path(log).parent.mkdir(parents=True, exist_ok=True)
        handler = logging.FileHandler(log, mode="a")
        handler.setFormatter(logging.Formatter("%(asctime)s %(message)s"))
        logger.addHandler(handler)
    return logger


def _workdir(output_path: str | Path, name: str) -> Path:
    work = Path(output_path).parent / f"{name}_work"
    work.mkdir(parents=True, exist_ok=True)
    return work


def _box_dims(box: dict) -> np.ndarray:
    return np.array([box["xhi"] - box["xlo"], box["yhi"] - box["ylo"], box["zhi"] - box["zlo"]])


def _domain(box: dict, factor: float) -> dict:
    centre = [0.5 * (box[f"{a}lo"] + box[f"{a}hi"]) for a in "xyz"]
    half = 0.5 * factor * float(_box_dims(box).max())
    return {f"{a}{s}": centre[i] + (half if s == "hi" else -half) for i, a in enumerate("xyz")
            for s in ("lo", "hi")}


def _common_values(params: dict, friction: float, classes: numerics.SizeClasses) -> dict:
    dt = numerics.time_step(params)
    values = numerics.contact_template_values(params, friction, classes)
    values.update(dt=f"{dt:.9e}", skin=f"{params['numerics']['skin_diameters'] * params['material']['mean_diameter_m']:.9e}",
                  read_restart=None, data_file=None)
    return values


def _wall_specs(box: dict, stl: dict, kinds: dict, prefix: str, servo: dict | None = None,
                velocity: dict | None = None) -> tuple[list[dict], dict, dict]:
    """Wall fix specs for _walls.in and position expressions for _measure.in."""
    centre = [0.5 * (box[f"{a}lo"] + box[f"{a}hi"]) for a in "xyz"]
    walls, pos, ids = [], {}, {}
    for wall in geometry.WALLS:
        axis_index = geometry.AXIS_OF[wall[0]]
        wid = f"{prefix}{wall}"
        ids[wall] = wid
        spec = {"id": wid, "stl": stl[wall], "kind": kinds[wall]}
        if kinds[wall] == "servo":
            com = list(centre)
            com[axis_index] = box[wall]
            axis = [0, 0, 0]
            axis[axis_index] = 1 if wall.endswith("lo") else -1  # inward normal
            spec.update(com=[f"{c:.12e}" for c in com], axis=axis, target=servo["target"][wall[0]],
                        vel_max=f"{servo['vel_max']:.6e}", kp=servo["kp"], ki=servo.get("ki", 0),
                        kd=servo.get("kd", 0))
            pos[wall] = f"f_{wid}[{axis_index + 7}]"
        elif kinds[wall] == "moving":
            spec["velocity"] = velocity[wall]
            pos[wall] = f"v_pos_{wall}"
        else:
            pos[wall] = f"{box[wall]:.12e}"
        walls.append(spec)
    return walls, pos, ids


def _read_restart_box(summary_path: str | Path) -> dict:
    return json.loads(Path(summary_path).read_text())


def _stage_friction(params: dict) -> float:
    return float(params["material"]["friction"])


# ------------------------------------------------------------------------------------------- prepare


def _jam_stress(params: dict) -> float:
    prep = params["numerics"]["prep"]
    key = "jam_stress_hooke" if params["contact_model"] == "hooke" else "jam_stress_hertz"
    return prep[key] * numerics.characteristic_stress(params)


def _expand_once(params: dict, phi_guess: float, work: Path, binary: Path, logger) -> dict:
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
    domain = _domain(box, num["domain_factor"])
    data = work / "initial.data"
    geometry.write_data_file(data, positions, s0 * diameters, rho, domain, n_types=classes.n + 1)
    # per-class atom types
    lines = data.read_text().splitlines()
    start = lines.index("Atoms") + 2
    for k, t in enumerate(types):
        fields = lines[start + k].split()
        fields[1] = str(int(t))
        lines[start + k] = " ".join(fields)
    data.write_text("\n".join(lines) + "\n")
    stl = geometry.write_walls(work / "walls_prep", box, num["wall_extent_factor"] * edge)
    walls, pos, ids = _wall_specs(box, stl, {w: "fixed" for w in geometry.WALLS}, "wp")
    values = _common_values(params, float(params["prep_friction"]), classes)
    growth = (1.0 / s0) ** (prep["check_every"] / prep["expansion_steps"])
    values.update(data_file=str(data.resolve()), walls=walls, pos=pos, ids=ids,
                  growth_factor=f"{growth:.12f}",
                  check_every=prep["check_every"], jam_stress=f"{_jam_stress(params):.6e}",
                  jam_checks=prep["jam_checks"], jam_coordination=prep["jam_coordination"], relax_steps=prep["relax_steps"],
                  max_steps=prep["max_steps"])
    (work / "progress.txt").unlink(missing_ok=True)
    wall_time = runner.run_input("prepare.in", values, work, "prepare", binary, num["timeout_s"])
    jammed = runner.read_keyvalues(work / "jammed.txt")
    dump = runner.read_dump_atoms(work / "jammed.dump").sort_values("id")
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


def prepare_sample(params, inputs, outputs, log=None, extra=None):
    """Radius expansion to jamming with the preparation friction, then friction reset (paper 2.5).

    Outputs ``restart`` (particles at the target PSD between fixed walls) and ``summary`` (JSON with
    void_ratio, n_particles, box, steps, wall_time_s, prep friction, jamming details).
    """
    logger = _logger(log)
    num = params["numerics"]
    prep = num["prep"]
    binary = runner.binary_from_inputs(inputs)
    work = _workdir(outputs["restart"], "prepare")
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
    # rescale the jammed packing about the box centre so that the radii are the target PSD
    scale = result["scale"]
    dump = result["dump"]
    positions = dump[["x", "y", "z"]].to_numpy() * scale
    box = {k: v * scale for k, v in result["box"].items()}
    diameters = result["target_d"]
    rho = params["material"]["particle_density_kg_m3"]
    domain = _domain(box, num["domain_factor"])
    data = work / "prepared.data"
    geometry.write_data_file(data, positions, diameters, rho, domain, n_types=result["classes"].n + 1)
    lines = data.read_text().splitlines()
    start = lines.index("Atoms") + 2
    for k, t in enumerate(result["types"]):
        fields = lines[start + k].split()
        fields[1] = str(int(t))
        lines[start + k] = " ".join(fields)
    data.write_text("\n".join(lines) + "\n")
    stl = geometry.write_walls(work / "walls_settle", box, num["wall_extent_factor"] * float(_box_dims(box).max()))
    walls, pos, ids = _wall_specs(box, stl, {w: "fixed" for w in geometry.WALLS}, "ws")
    values = _common_values(params, _stage_friction(params), result["classes"])
    restart_tmp = work / "prepared.restart.tmp"
    values.update(data_file=str(data.resolve()), walls=walls, pos=pos, ids=ids,
                  relax_steps=prep["relax_steps"], restart_out=str(restart_tmp.resolve()))
    wall_time = runner.run_input("settle.in", values, work, "settle", binary, num["timeout_s"])
    settled = runner.read_keyvalues(work / "settled.txt")
    total_steps += int(prep["relax_steps"])
    void_ratio = geometry.void_ratio(box, diameters)
    summary = {
        "stage": "prepare", "sample_id": f"{params['contact_model']}-{params['psd']}-{params['density']}-seed{params['seed']}",
        "void_ratio": void_ratio, "void_ratio_lammps": settled["voidratio"],
        "solid_fraction": 1.0 / (1.0 + void_ratio), "n_particles": int(len(diameters)), "box": box,
        "edge_m": float(_box_dims(box).mean()), "edge_diameters": float(_box_dims(box).mean() / params["material"]["mean_diameter_m"]),
        "steps": total_steps, "wall_time_s": time.monotonic() - t0, "dt": float(values["dt"]),
        "prep_friction": float(params["prep_friction"]), "friction_after": _stage_friction(params),
        "jam_stress_pa": _jam_stress(params), "wall_stress_after_settle_pa": (settled["sxx"] + settled["syy"] + settled["szz"]) / 3,
        "jammed_wall_stress_pa": result["jammed"]["pwall"], "coordination_jammed": result["jammed"]["coord"],
        "passes": passes, "size_classes": result["classes"].n,
        "mean_diameter_number_m": float(np.mean(diameters)),
        "timestep_s": float(values["dt"]),
    }
    runner.atomic_copy(restart_tmp, Path(outputs["restart"]))
    restart_tmp.unlink(missing_ok=True)
    runner.atomic_write_json(Path(outputs["summary"]), summary)
    logger.info("prepared %s: e=%.4f N=%d edge=%.2f d", summary["sample_id"], void_ratio,
                summary["n_particles"], summary["edge_diameters"])
    return summary


# ------------------------------------------------------------------------------------------ compress


def _classes_from_params(params: dict) -> numerics.SizeClasses:
    return numerics.size_classes(params)


def _servo_walls(box: dict, work: Path, tag: str, params: dict, vel_max: float, kp: float,
                 targets: dict, kinds: dict | None = None, velocity: dict | None = None):
    extent = params["numerics"]["wall_extent_factor"] * float(_box_dims(box).max())
    stl = geometry.write_walls(work / f"walls_{tag}", box, extent)
    kinds = kinds or {w: "servo" for w in geometry.WALLS}
    return _wall_specs(box, stl, kinds, f"w{tag}", servo={"target": targets, "vel_max": vel_max, "kp": kp},
                       velocity=velocity)


def _length_limits(box: dict, params: dict) -> tuple[float, float]:
    edge = float(_box_dims(box).max())
    # walls must stay inside the domain (domain_factor x edge) with their overhang
    max_len = edge * min(params["numerics"]["domain_factor"] - 0.2, 1.6)
    return max_len, 0.3 * edge


def _compress_to(params, restart_in, box, target, work, binary, tag, logger) -> dict:
    num = params["numerics"]
    comp = num["compress"]
    classes = _classes_from_params(params)
    values = _common_values(params, _stage_friction(params), classes)
    edge = float(_box_dims(box).mean())
    rate_cap = numerics.inertial_rate(comp["inertial_number"], target, params)
    vel_max = rate_cap * 0.5 * edge
    walls, pos, ids = _servo_walls(box, work, tag, params, vel_max, comp["servo_kp"],
                                   {"x": "tx", "y": "ty", "z": "tz"})
    restart_out = work / f"compressed_{tag}.restart"
    max_len, min_len = _length_limits(box, params)
    values.update(read_restart=str(Path(restart_in).resolve()), walls=walls, pos=pos, ids=ids,
                  target_stress=f"{target:.9e}", check_every=comp["check_every"],
                  tolerance=comp["stress_tolerance"], ufr_limit=comp["ufr_limit"],
                  stable_checks=comp["stable_checks"], max_steps=comp["max_steps"],
                  restart_out=str(restart_out.resolve()), max_len=f"{max_len:.9e}", min_len=f"{min_len:.9e}")
    (work / "progress.txt").unlink(missing_ok=True)
    wall_time = runner.run_input("compress.in", values, work, f"compress_{tag}", binary, num["timeout_s"])
    state = runner.read_keyvalues(work / "compressed.txt")
    state.update(wall_time_s=wall_time, restart=restart_out, dt=float(values["dt"]))
    state["box"] = {w: state[w] for w in geometry.WALLS}
    logger.info("compress %s to %.4e Pa: sxx=%.4e syy=%.4e szz=%.4e ufr=%.3e e=%.4f step=%d (%.1f s)", tag,
                target, state["sxx"], state["syy"], state["szz"], state["ufr"], state["voidratio"],
                state["step"], wall_time)
    return state


def compress_sample(params, inputs, outputs, log=None, extra=None):
    """Isotropic compression with stress-servo walls to the state's stress (paper 3.1 / 4.1).

    dimensionless: σ* of eq 14 (Hooke, direct) or eq 15 (Hertz, iterated on the measured mean overlap);
    absolute: ``stress_value`` kPa. Summary records stress reached, σ*, mean overlap, void ratio.
    """
    logger = _logger(log)
    num = params["numerics"]
    comp = num["compress"]
    binary = runner.binary_from_inputs(inputs)
    work = _workdir(outputs["restart"], "compress")
    prepared = json.loads(Path(inputs["summary"]).read_text())
    t0 = time.monotonic()
    box, restart = prepared["box"], inputs["restart"]
    kind, value = params["stress_kind"], float(params["stress_value"])
    history = []
    steps0 = None
    if kind == "absolute":
        target = 1e3 * value
        state = _compress_to(params, restart, box, target, work, binary, "0", logger)
        history.append({"target": target, "step": state["step"]})
    elif params["contact_model"] == "hooke":
        target = numerics.hooke_stress(value, params)
        state = _compress_to(params, restart, box, target, work, binary, "0", logger)
        history.append({"target": target, "step": state["step"]})
    else:
        target = numerics.hertz_stress_guess(value, params)
        for k in range(comp["sigma_star_iterations"]):
            state = _compress_to(params, restart, box, target, work, binary, str(k), logger)
            sstar = numerics.hertz_sigma_star(target, state["mean_overlap"], params)
            history.append({"target": target, "sigma_star": sstar, "mean_overlap": state["mean_overlap"],
                            "step": state["step"]})
            if abs(sstar / value - 1.0) < comp["sigma_star_tolerance"]:
                break
            # σ* ∝ σ / sqrt(δ̄) with δ̄ ∝ σ^(2/3) (Hertz) -> σ* ∝ σ^(2/3)
            target *= (value / sstar) ** 1.5
            box, restart = state["box"], state["restart"]
        else:
            raise runner.BlowUpError(f"eq 15 did not converge to σ*={value} in "
                                     f"{comp['sigma_star_iterations']} iterations: {history}")
    stresses = [state["sxx"], state["syy"], state["szz"]]
    reached = float(np.mean(stresses))
    if params["contact_model"] == "hooke":
        sstar = reached * numerics.mean_radius(params) / params["contact"]["kn_n_per_m"]
    else:
        sstar = numerics.hertz_sigma_star(reached, state["mean_overlap"], params)
    summary = {
        "stage": "compress", "stress_kind": kind, "stress_value": value, "target_stress_pa": target,
        "stress_reached_pa": reached, "stresses_pa": stresses,
        "max_stress_deviation": float(max(abs(s / target - 1) for s in stresses)),
        "sigma_star": sstar, "mean_overlap_m": state["mean_overlap"], "max_overlap_m": state["max_overlap"],
        "mean_overlap_over_radius": state["mean_overlap"] / numerics.mean_radius(params),
        "void_ratio": state["voidratio"], "void_ratio_prepared": prepared["void_ratio"],
        "ufr": state["ufr"], "coordination_number": state["coord"], "n_particles": prepared["n_particles"],
        "box": state["box"], "steps": int(sum(h["step"] for h in history)) if False else int(state["step"]),
        "wall_time_s": time.monotonic() - t0, "timestep_s": state["dt"], "iterations": history,
    }
    runner.atomic_copy(state["restart"], Path(outputs["restart"]))
    runner.atomic_write_json(Path(outputs["summary"]), summary)
    logger.info("compressed: σ=%.4e Pa σ*=%.4e e=%.4f", reached, sstar, state["voidratio"])
    return summary
