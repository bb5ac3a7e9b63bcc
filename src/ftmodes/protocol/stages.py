"""The four LIGGGHTS stages of the study (paper 2.5, 3.1, 4.1), called by scripts/*.py.

Signature of every stage: ``(params, inputs, outputs, log, extra, launch)`` — see docs/data-contract.md;
``launch`` (ftmodes.solver.Launch, default one rank) says on how many MPI ranks LIGGGHTS runs: it changes
neither the rendered inputs nor the shear's checkpoint key, so a shear may resume on another rank count.
Each stage renders a template of workflow/templates/ into a work folder next to its outputs, runs it,
checks the result and writes its outputs atomically (a failed stage leaves no complete-looking file).
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import time
from pathlib import Path

import numpy as np

from ftmodes.analysis import packing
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


def _common_values(params: dict, friction: float, classes: numerics.SizeClasses,
                   wall_damping_scale: float = 1.0) -> dict:
    dt = numerics.time_step(params)
    values = numerics.contact_template_values(params, friction, classes, wall_damping_scale)
    if params.get("suction_kpa") is not None:
        from ftmodes.protocol import wet as wetmod
        values.update(wetmod.cohesion_values(params, values["n_types"]))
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
    growth_fast = (1.0 / s0) ** (prep["check_every"] / prep["expansion_steps"])
    # slow phase: strain rate of inertial number slow_inertial_number at the jamming stress
    slow_rate = numerics.inertial_rate(prep["slow_inertial_number"], _jam_stress(params), params)
    growth_slow = 1.0 + slow_rate * float(values["dt"]) * prep["check_every"]
    values.update(data_file=str(data.resolve()), walls=walls, pos=pos, ids=ids,
                  growth_fast=f"{growth_fast:.12f}", growth_slow=f"{min(growth_slow, growth_fast):.12f}",
                  slow_coordination=prep["slow_coordination"],
                  check_every=prep["check_every"], jam_stress=f"{_jam_stress(params):.6e}",
                  jam_checks=prep["jam_checks"], jam_coordination=prep["jam_coordination"], jam_relax_steps=prep["jam_relax_steps"],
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


def prepare_sample(params, inputs, outputs, log=None, extra=None, launch=None):
    """Radius expansion to jamming with the preparation friction, then friction reset (paper 2.5).

    Outputs ``restart`` (particles at the target PSD between fixed walls) and ``summary`` (JSON with
    void_ratio, n_particles, box, steps, wall_time_s, prep friction, jamming details).
    """
    logger = _logger(log)
    num = params["numerics"]
    prep = num["prep"]
    binary = runner.solver_from_inputs(inputs, launch)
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
    runner.run_input("settle.in", values, work, "settle", binary, num["timeout_s"])
    settled = runner.read_keyvalues(work / "settled.txt")
    total_steps += int(prep["relax_steps"])
    void_ratio = geometry.void_ratio(box, diameters)
    margin = packing.INTERIOR_MARGIN_DIAMETERS * params["material"]["mean_diameter_m"]
    void_ratio_interior = packing.interior_void_ratio(positions, diameters / 2.0, box, margin)
    summary = {
        "stage": "prepare", "sample_id": f"{params['contact_model']}-{params['psd']}-{params['density']}-seed{params['seed']}",
        "void_ratio": void_ratio, "void_ratio_lammps": settled["voidratio"],
        "void_ratio_interior": void_ratio_interior, "interior_margin_m": margin,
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
    logger.info("prepared %s: e=%.4f (interior %.4f) N=%d edge=%.2f d", summary["sample_id"], void_ratio,
                void_ratio_interior, summary["n_particles"], summary["edge_diameters"])
    return summary


# ------------------------------------------------------------------------------------------ compress


def _classes_from_params(params: dict) -> numerics.SizeClasses:
    return numerics.size_classes(params)


def _servo_walls(box: dict, work: Path, tag: str, params: dict, vel_max: float, kp: float,
                 targets: dict, kinds: dict | None = None, velocity: dict | None = None, ki: float = 0.0):
    extent = params["numerics"]["wall_extent_factor"] * float(_box_dims(box).max())
    stl = geometry.write_walls(work / f"walls_{tag}", box, extent)
    kinds = kinds or {w: "servo" for w in geometry.WALLS}
    return _wall_specs(box, stl, kinds, f"w{tag}", servo={"target": targets, "vel_max": vel_max, "kp": kp, "ki": ki},
                       velocity=velocity)


def _length_limits(box: dict, params: dict) -> tuple[float, float]:
    edge = float(_box_dims(box).max())
    # walls must stay inside the domain (domain_factor x edge) with their overhang
    max_len = edge * min(params["numerics"]["domain_factor"] - 0.2, 1.6)
    return max_len, 0.3 * edge


def _compress_to(params, restart_in, box, target, work, binary, tag, logger, wet=False,
                 min_steps=0) -> dict:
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
    if wet:
        data_out = work / "dry_state.data"
        dry = _common_values({k: v for k, v in params.items() if k != "suction_kpa"}, _stage_friction(params), classes)
        dry.update(read_restart=str(Path(restart_in).resolve()), data_out=str(data_out.resolve()))
        runner.run_input("to_data.in", dry, work, "to_data", binary, num["timeout_s"])
        values.update(data_file=str(data_out.resolve()))
        restart_in = None
    viscous_gamma = 0.0
    if comp["damping_time_steps"]:
        mass = float(numerics.sphere_mass(params["material"]["mean_diameter_m"], params["material"]["particle_density_kg_m3"]))
        viscous_gamma = mass / (comp["damping_time_steps"] * float(values["dt"]))
    values.update(viscous_gamma=f"{viscous_gamma:.9e}" if viscous_gamma else None,
                  undamped_hold_steps=int(comp["undamped_hold_steps"]),
                  creep_tolerance=f"{comp['creep_tolerance']:.9e}" if viscous_gamma and comp["undamped_hold_steps"] else None)
    values.update(read_restart=str(Path(restart_in).resolve()) if restart_in else None, walls=walls, pos=pos, ids=ids,
                  target_stress=f"{target:.9e}", check_every=comp["check_every"],
                  tolerance=comp["stress_tolerance"], ufr_limit=comp["ufr_limit"],
                  stable_checks=comp["stable_checks"], max_steps=comp["max_steps"],
                  restart_out=str(restart_out.resolve()), max_len=f"{max_len:.9e}", min_len=f"{min_len:.9e}",
                  wet=wet, wet_measure=_wet_measure(params) if wet else "", min_steps=int(min_steps),
                  switch_on_cohesion=False, servo_kp=comp["servo_kp"], integral_band=comp["integral_band"],
                  # LIGGGHTS adds ki·∫e dt to kp·e (ki not scaled by kp): integral time T_i = kp / ki
                  servo_ki=(f"{comp['servo_kp'] / (comp['servo_integral_steps'] * float(values['dt'])):.9e}"
                            if comp["servo_integral_steps"] else None))
    (work / "progress.txt").unlink(missing_ok=True)
    wall_time = runner.run_input("compress.in", values, work, f"compress_{tag}", binary, num["timeout_s"])
    state = runner.read_keyvalues(work / "compressed.txt")
    state.update(wall_time_s=wall_time, restart=restart_out, dt=float(values["dt"]))
    state["box"] = {w: state[w] for w in geometry.WALLS}
    logger.info("compress %s to %.4e Pa: sxx=%.4e syy=%.4e szz=%.4e ufr=%.3e e=%.4f step=%d (%.1f s)", tag,
                target, state["sxx"], state["syy"], state["szz"], state["ufr"], state["voidratio"],
                state["step"], wall_time)
    return state


def _undamped_hold(state: dict) -> dict:
    """Where the damping went off, how long the undamped criteria then took, how many undamped windows
    drifted beyond the creep tolerance, and the accepted window's drift (None: no damping)."""
    start = state.get("undamped_from", -1)
    if start is None or start < 0:
        return {"undamped_from_step": None, "undamped_steps": None, "creep_windows": None,
                "accepted_window_from_step": None, "accepted_window_drift": None}
    return {"undamped_from_step": int(start), "undamped_steps": int(state["step"] - start),
            "creep_windows": int(state["creep_windows"]), "accepted_window_from_step": int(state["window_from"]),
            "accepted_window_drift": float(state["window_drift"])}


def compress_sample(params, inputs, outputs, log=None, extra=None, launch=None):
    """Isotropic compression with stress-servo walls to the state's stress (paper 3.1 / 4.1).

    dimensionless: σ* of eq 14 (Hooke, direct) or eq 15 (Hertz, iterated on the measured mean overlap);
    absolute: ``stress_value`` kPa. Summary records stress reached, σ*, mean overlap, void ratio.
    """
    logger = _logger(log)
    num = params["numerics"]
    comp = num["compress"]
    binary = runner.solver_from_inputs(inputs, launch)
    work = _workdir(outputs["restart"], "compress")
    prepared = json.loads(Path(inputs["summary"]).read_text())
    t0 = time.monotonic()
    box, restart = prepared["box"], inputs["restart"]
    kind, value = params["stress_kind"], float(params["stress_value"])
    history = []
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
        **_undamped_hold(state),
    }
    runner.atomic_copy(state["restart"], Path(outputs["restart"]))
    runner.atomic_write_json(Path(outputs["summary"]), summary)
    logger.info("compressed: σ=%.4e Pa σ*=%.4e e=%.4f", reached, sstar, state["voidratio"])
    return summary


# --------------------------------------------------------------------------------------------- shear

MACRO_COLUMNS = ["step", "time", "axial_strain", "volumetric_strain", "sigma1", "sigma2", "sigma3", "p", "q",
                 "stress_ratio", "void_ratio", "ufr", "coordination_number", "loading",
                 "sigma2_interval_mean", "sigma3_interval_mean"]
WET_COLUMNS = ["degree_of_saturation", "n_bridges"]
# shears whose step rests on the largest overlap (numerics.shear.hertz_dt = contact_stiffness) record it
MAX_OVERLAP_COLUMN = "max_overlap"
CONTACT_COLUMNS = ["x_i", "y_i", "z_i", "x_j", "y_j", "z_j", "id_i", "id_j", "periodic", "fx", "fy", "fz",
                   "fnx", "fny", "fnz", "ftx", "fty", "ftz", "delta", "cpx", "cpy", "cpz"]
WALL_COLUMNS = ["cpx", "cpy", "cpz", "x_i", "y_i", "z_i", "mesh_id", "tri_id", "id_i", "fx", "fy", "fz",
                "fnx", "fny", "fnz", "ftx", "fty", "ftz"]


def _state_summary(restart: str | Path) -> dict:
    path = Path(restart).with_suffix(".json")
    return json.loads(path.read_text())


def latest_checkpoint(ckdir: Path) -> dict | None:
    """The newest complete checkpoint (its state file is written after its restart file)."""
    best = None
    for state_path in Path(ckdir).glob("ckpt.*.state"):
        restart = state_path.with_suffix(".restart")
        if not restart.is_file():
            continue
        state = runner.read_keyvalues(state_path)
        if "yhi" not in state:  # truncated state file
            continue
        if best is None or state["sstep"] > best["sstep"]:
            best = {**state, "restart": restart}
    return best


def _truncate_rows(path: Path, keep) -> None:
    if not path.is_file():
        return
    lines = [ln for ln in path.read_text().splitlines() if ln.strip()]
    kept = [ln for ln in lines if ln.startswith("#") or keep(ln)]
    runner.atomic_write_text(path, "\n".join(kept) + ("\n" if kept else ""))


def _wet_measure(params: dict) -> str:
    """LIGGGHTS lines defining v_saturation and v_nbridges (wet runs; see envs/liggghts/README.md)."""
    from ftmodes.protocol import wet as wetmod
    return wetmod.measure_lines(params)


def shear(params, inputs, outputs, log=None, extra=None, launch=None):
    """Triaxial shear at constant σ3 to ``shear.target_axial_strain`` with UFR control and checkpoints.

    Resumes from the newest checkpoint in ``extra['checkpoint_dir']`` when one exists.
    """
    logger = _logger(log)
    extra = extra or {}
    num = params["numerics"]
    sh = num["shear"]
    cfg_shear = params["shear"]
    binary = runner.solver_from_inputs(inputs, launch)
    shear_dir = Path(outputs["macro"]).parent
    shear_dir.mkdir(parents=True, exist_ok=True)
    work = shear_dir / "work"
    work.mkdir(exist_ok=True)
    snapdir = shear_dir / "snapshots"
    snapdir.mkdir(exist_ok=True)
    ckdir = Path(extra.get("checkpoint_dir") or shear_dir / "checkpoints")
    ckdir.mkdir(parents=True, exist_ok=True)
    macro_part, snaplog = ckdir / "macro.partial", ckdir / "snapshots.log"
    state0 = _state_summary(inputs["restart"])
    wet = params.get("suction_kpa") is not None
    columns = MACRO_COLUMNS + (WET_COLUMNS if wet else []) + (
        [MAX_OVERLAP_COLUMN] if _state_step_rule(params) else [])
    sigma3 = float(state0.get("target_stress_pa", state0.get("stress_reached_pa")))
    box0 = state0["box"]
    dims0 = _box_dims(box0)
    lz0, vbox0 = float(dims0[2]), float(np.prod(dims0))
    rate_cap0 = numerics.inertial_rate(sh["inertial_number_max"], sigma3, params)
    snaps = sorted(float(s) for s in cfg_shear["snapshot_strains"])
    target_strain = float(cfg_shear["target_axial_strain"])
    ufr_limit = float(cfg_shear["ufr_limit"])
    t_start = time.monotonic()

    # Checkpoints belong to one set of parameters and one input state: a re-run with other settings (or a
    # recompressed sample) must start afresh, not resume someone else's shear.
    key = _checkpoint_key(params, inputs["restart"], wet)
    key_file = ckdir / "checkpoint_key.txt"
    if not key_file.is_file() or key_file.read_text().strip() != key:
        for stale in list(ckdir.glob("ckpt.*")) + [macro_part, snaplog]:
            stale.unlink(missing_ok=True)
        runner.atomic_write_text(key_file, key + "\n")
    ck = latest_checkpoint(ckdir)
    if ck is None:
        for stale in (macro_part, snaplog):
            stale.unlink(missing_ok=True)
        runner.atomic_write_text(macro_part, "# " + " ".join(columns) + "\n")
        fraction = sh["initial_rate_fraction"] if sh["adaptive"] else sh["fixed_rate_fraction"]
        loop = {"rate": fraction * rate_cap0, "loading": 1, "npaused": 0, "snap_index": 0,
                "next_snap": snaps[0] if snaps else 1e9, "next_ckpt": sh["checkpoint_every"],
                "pos_zlo": box0["zlo"], "pos_zhi": box0["zhi"], "step_start": None}
        box, restart = dict(box0), inputs["restart"]
        logger.info("shear: fresh start from %s, sigma3=%.4e Pa", restart, sigma3)
    else:
        sstep = ck["sstep"]
        _truncate_rows(macro_part, lambda ln: float(ln.split()[0]) <= sstep + 0.5)
        _truncate_rows(snaplog, lambda ln: runner_kv(ln)["step"] < sstep - 0.5)
        loop = {k: ck[k] for k in ("rate", "loading", "npaused", "snap_index", "next_snap", "pos_zlo", "pos_zhi")}
        loop.update(next_ckpt=sstep + sh["checkpoint_every"], step_start=int(ck["step_start"]))
        box = {"xlo": ck["xlo"], "xhi": ck["xhi"], "ylo": ck["ylo"], "yhi": ck["yhi"],
               "zlo": ck["pos_zlo"], "zhi": ck["pos_zhi"]}
        restart = ck["restart"]
        logger.info("shear: resuming from checkpoint %s (shear step %d)", restart, sstep)
    session = len(list(work.glob("shear_*.in")))
    classes = _classes_from_params(params)
    values = _common_values(params, _stage_friction(params), classes,
                            wall_damping_scale=float(sh["wall_damping_scale"]))
    step_rule = _shear_time_step(params, inputs["restart"], state0["box"], values, work, ckdir, binary,
                                 resumed=ck is not None, logger=logger)
    values["dt"] = f"{step_rule['dt']:.9e}"
    dt = float(values["dt"])
    kinds = {w: ("moving" if w.startswith("z") else "servo") for w in geometry.WALLS}
    vel_max = sh["servo_speed_factor"] * rate_cap0 * 0.5 * lz0
    skin = float(values["skin"])
    if vel_max >= skin / (2.0 * dt):  # LIGGGHTS' servo refuses this; say which keys make it so, before running
        raise numerics.NumericsError(
            f"lateral servo speed limit {vel_max:.3g} m/s >= skin/(2 dt) = {skin / (2 * dt):.3g} m/s: lower "
            f"numerics.shear.servo_speed_factor ({sh['servo_speed_factor']}) or numerics.shear.inertial_number_max "
            f"({sh['inertial_number_max']}), or raise numerics.skin_diameters")
    if sh["servo_design"] == "acoustic":
        servo = acoustic_servo(params, state0, sigma3, float(dims0[0]), dt)
        servo_kp = servo["velocity_gain_m_s"] / vel_max
        servo_ki = servo_kp / servo["integral_time_s"]
    else:
        servo = {"design": "overlap"}
        servo_kp = _lateral_servo_velocity_gain(params, state0, sigma3, dt) / vel_max
        servo_ki = 1.0 / (sh["servo_ki_steps"] * dt) if sh["servo_ki_steps"] else 0.0
    logger.info("lateral servo: %s, kp=%.4g ki=%.4g 1/s, vel_max=%.4g m/s", servo, servo_kp, servo_ki, vel_max)
    walls, pos, ids = _servo_walls(box, work, f"{session}", params, vel_max, servo_kp,
                                   {"x": "tx", "y": "ty"}, kinds=kinds,
                                   velocity={"zlo": "vzlo", "zhi": "vzhi"}, ki=servo_ki)
    max_len, min_len = _length_limits(box0, params)
    fmt = lambda v: f"{v:.15g}"  # noqa: E731
    # lateral_tolerance 0 switches the lateral rate cut off: a threshold no deviation reaches
    lateral_tolerance = sh["lateral_tolerance"] if sh["lateral_tolerance"] > 0 else 1e9
    values.update(
        read_restart=str(Path(restart).resolve()), walls=walls, pos=pos, ids=ids, wet=wet,
        wet_measure=_wet_measure(params) if wet else "",
        step_start=loop["step_start"], dt=fmt(dt), sigma3=fmt(sigma3), lz0=fmt(lz0), vbox0=fmt(vbox0),
        inertial_max=fmt(sh["inertial_number_max"]), rho=fmt(params["material"]["particle_density_kg_m3"]),
        d_mean=fmt(params["material"]["mean_diameter_m"]), rate=fmt(loop["rate"]),
        loading=int(loop["loading"]), npaused=int(loop["npaused"]), snap_index=int(loop["snap_index"]),
        next_snap=fmt(loop["next_snap"]), next_ckpt=int(loop["next_ckpt"]), pos_zlo=fmt(loop["pos_zlo"]),
        pos_zhi=fmt(loop["pos_zhi"]), check_every=sh["check_every"], target_strain=fmt(target_strain),
        macro=str(macro_part.resolve()), max_len=fmt(max_len), min_len=fmt(min_len),
        max_evol=fmt(sh["max_volumetric_strain"]), ufr_limit=fmt(ufr_limit),
        resume_ufr=fmt(sh["resume_below"] * ufr_limit), up_ufr=fmt(sh["rate_up_below"] * ufr_limit),
        rate_up=fmt(sh["rate_up"]), rate_min_fraction=fmt(sh["rate_min_fraction"]), rate_down=fmt(sh["rate_down"]),
        lateral_rate_down=fmt(sh["lateral_rate_down"]), adaptive=bool(sh["adaptive"]),
        max_paused=sh["max_paused_checks"], snapdir=str(snapdir.resolve()), snaplog=str(snaplog.resolve()),
        snapshot_strains=[fmt(s) for s in snaps], ckdir=str(ckdir.resolve()),
        checkpoint_every=sh["checkpoint_every"],
        lateral_tolerance=fmt(lateral_tolerance), up_lateral=fmt(sh["rate_up_below"] * lateral_tolerance),
        overlap_limit=fmt(step_rule["overlap_limit_m"]) if step_rule.get("overlap_limit_m") else None)
    (work / "finished.txt").unlink(missing_ok=True)
    wall_time = runner.run_input("shear.in", values, work, f"shear_{session}", binary, num["timeout_s"])
    if not (work / "finished.txt").is_file():
        raise runner.BlowUpError(f"shear ended without reaching the target strain (log {work})")
    macro = _check_macro(macro_part, columns, target_strain, ufr_limit)
    snapshots = []
    for line in snaplog.read_text().splitlines() if snaplog.is_file() else []:
        kv = runner_kv(line)
        step = int(kv["step"])
        snapshots.append({"target_strain": snaps[int(kv["index"])], "axial_strain": kv["axial_strain"],
                          "step": step, "contacts": _local_snapshot(snapdir, "contacts", step),
                          "walls": _local_snapshot(snapdir, "walls", step),
                          "particles": f"snapshots/particles.{step}.dump",
                          "box": {w: kv[w] for w in geometry.WALLS}})
    meta = {"snapshots": snapshots, "contact_columns": CONTACT_COLUMNS, "wall_columns": WALL_COLUMNS,
            "particle_columns": ["id", "type", "radius", "x", "y", "z", "fx", "fy", "fz"],
            "moisture": "wet" if wet else "dry", "box_at_snapshot": [s["box"] for s in snapshots],
            "run": params.get("run", {}), "sigma3_target_pa": sigma3, "timestep_s": dt,
            "steps": int(macro["step"].iloc[-1]), "wall_time_s_last_session": wall_time,
            "sessions": session + 1, "lateral_stress_max_deviation": _lateral_deviation(macro, sigma3),
            "lateral_stress_max_deviation_interval_mean": _lateral_deviation(macro, sigma3, "_interval_mean"),
            "lateral_servo": servo, "lateral_tolerance": float(sh["lateral_tolerance"]), "time_step": step_rule,
            "ufr_limit": ufr_limit}
    runner.atomic_copy(macro_part, Path(outputs["macro"]))
    runner.atomic_write_json(Path(outputs["snapshots"]), meta)
    logger.info("shear done: %d steps, %.1f s (this session), max |s3/target-1|=%.4f", meta["steps"],
                time.monotonic() - t_start, meta["lateral_stress_max_deviation"])
    return meta


def _state_step_rule(params: dict) -> bool:
    """True if this shear's step comes from its state's contact stiffness (Hertz only: a Hooke contact's
    stiffness does not depend on the state)."""
    return params["contact_model"] == "hertz" and params["numerics"]["shear"]["hertz_dt"] == "contact_stiffness"


def _shear_time_step(params: dict, restart: str | Path, box: dict, values: dict, work: Path, ckdir: Path,
                     binary: Path, resumed: bool, logger) -> dict:
    """The shear's time step and what it rests on (``numerics.hertz_state_time_step``), fixed for the run.

    The step of a fresh run is stored beside its checkpoints; a resumed run keeps that step even if the rule
    would now give another one (a shear must not change its integrator mid-run), and says so in the log.
    """
    if not _state_step_rule(params):
        return {"dt": float(values["dt"]), "rule": "rayleigh" if params["contact_model"] == "hertz" else "hooke"}
    stored = ckdir / "time_step.json"
    dump = work / "state_positions.dump"
    runner.run_input("state_positions.in", {**values, "read_restart": str(Path(restart).resolve()),
                                            "dump_out": str(dump.resolve())},
                     work, "state_positions", binary, params["numerics"]["timeout_s"])
    atoms = runner.read_dump_atoms(dump)
    rule = numerics.hertz_state_time_step(params, atoms["radius"].to_numpy(), atoms[["x", "y", "z"]].to_numpy(),
                                          box, float(params["numerics"]["shear"]["wall_damping_scale"]))
    rule["rule"] = "contact_stiffness"
    if resumed and stored.is_file():
        kept = json.loads(stored.read_text())
        if abs(kept["dt"] - rule["dt"]) > 1e-12 * rule["dt"]:
            logger.info("shear: the step rule now gives dt=%.4e s; the run keeps its own dt=%.4e s", rule["dt"],
                        kept["dt"])
        return kept
    runner.atomic_write_json(stored, rule)
    logger.info("shear: dt=%.4e s from the contact stiffness (%.2f x the Rayleigh step; stability limit %.4e s, "
                "%s mode; largest overlap %.3e m, valid up to %.3e m)", rule["dt"], rule["dt"] / rule["dt_rayleigh"],
                rule["stability_limit"], rule["limiting_mode"], rule["max_pair_overlap_m"], rule["overlap_limit_m"])
    return rule


def _local_snapshot(snapdir: Path, kind: str, step: int) -> str:
    """A `dump local` snapshot's path in snapshots.json: shear.in writes binary (.bin, patch 0005); a
    session run before that wrote "%g" text (.dump), which the converter still reads."""
    binary = f"{kind}.{step}.bin"
    if (snapdir / binary).is_file() or not (snapdir / f"{kind}.{step}.dump").is_file():
        return f"snapshots/{binary}"
    return f"snapshots/{kind}.{step}.dump"


def _packing_state(state: dict) -> tuple[float, float]:
    """Solid fraction and coordination number of a compressed state (typical values where a state lacks them)."""
    phi = 1.0 / (1.0 + float(state.get("void_ratio") or 0.7))
    z = max(float(state.get("coordination_number") or 4.0), 1.0)
    return phi, z


def _mean_overlap_estimate(params: dict, state: dict, sigma_pa: float) -> float:
    """Mean contact overlap (m) at stress sigma: the measured one of a dry state, else from the contact law.

    Wet states list capillary-only bridges with negative overlaps, so there the mean normal force of the
    assembly, f = π d̄² σ / (Z φ) (stress = Σ l f / 3V over Z N / 2 contacts of length d̄), is put through the
    contact law (Hooke f = k δ; Hertz f = 4/3 E* sqrt(d̄/4) δ^1.5)."""
    measured = float(state.get("mean_overlap_m") or 0.0)
    if measured > 0 and params.get("suction_kpa") is None:
        return measured
    d_mean = params["material"]["mean_diameter_m"]
    phi, z = _packing_state(state)
    force = math.pi * d_mean ** 2 * sigma_pa / (z * phi)
    contact = params["contact"]
    if params["contact_model"] == "hooke":
        return force / contact["kn_n_per_m"]
    e_star = numerics.effective_youngs_modulus(contact["youngs_modulus_pa"], contact["poisson_ratio"])
    return (force / (4.0 / 3.0 * e_star * math.sqrt(d_mean / 4.0))) ** (2.0 / 3.0)


def _lateral_servo_velocity_gain(params: dict, state: dict, sigma_pa: float, dt: float) -> float:
    """Wall speed per unit relative force error (m/s) for the per-step loop gain numerics.shear.servo_loop_gain.

    A wall step dx changes the wall force F by F·c·dx/δ̄ (c = 1.5 Hertz, 1 Hooke), so v = g·δ̄/(c·dt) moves
    the force by the fraction g of its error per step, whatever the stress level: the same g is stable at
    10 kPa (δ̄ ~ 1e-9 m) and at MPa stresses (δ̄ ~ 1e-8 m), where a fixed wall speed either limit-cycles or lags."""
    stiffening = 1.5 if params["contact_model"] == "hertz" else 1.0
    overlap = _mean_overlap_estimate(params, state, sigma_pa)
    return params["numerics"]["shear"]["servo_loop_gain"] * overlap / (stiffening * dt)


def acoustic_servo(params: dict, state: dict, sigma_pa: float, lateral_edge_m: float, dt: float) -> dict:
    """Gains of the lateral PI servo from the sample's compression-wave speed (docs/protocol.md).

    A wall's push reaches the bulk of the sample only after a compression wave has crossed it (L/c), so the
    servo's time scales are set in crossing times, which grow with the RVE (the per-step design of
    `_lateral_servo_velocity_gain` tuned at 6 d̄ oscillated with growing amplitude at 20 d̄). Whole-sample
    stiffness: both walls of an axis move, so a wall displacement dx changes σ by 2 M dx / L (M: P-wave
    modulus). For the closed-loop time constant τ = servo_crossings · L/c the proportional wall speed per unit
    relative error is σ L / (2 M τ) = σ / (2 · servo_crossings · Z), Z = ρ_bulk c the acoustic impedance. The
    integral time is servo_integral_crossings · L/c: the integral supplies the wall speed that dilation or
    contraction needs. M comes from the affine estimate for a random sphere packing (Walton 1987):
    K = φ z k_n / (6π d̄), G = φ z (2 k_n + 3 k_t) / (30π d̄), M = K + 4G/3, with the tangent contact stiffness
    at the mean overlap. Two local limits (servo_local_gain_max, servo_damping_gain_max) can slow the loop.
    """
    sh = params["numerics"]["shear"]
    d_mean = params["material"]["mean_diameter_m"]
    rho = params["material"]["particle_density_kg_m3"]
    phi, z = _packing_state(state)
    overlap = _mean_overlap_estimate(params, state, sigma_pa)
    contact = params["contact"]
    if params["contact_model"] == "hooke":
        k_n, k_t, stiffening = contact["kn_n_per_m"], contact["kt_n_per_m"], 1.0
    else:
        e_star = numerics.effective_youngs_modulus(contact["youngs_modulus_pa"], contact["poisson_ratio"])
        k_n = 2.0 * e_star * math.sqrt(d_mean / 4.0 * overlap)  # dF/dδ of Hertz, R_eff = d̄/4
        nu = contact["poisson_ratio"]
        k_t = k_n * 2.0 * (1.0 - nu) / (2.0 - nu)  # Mindlin: 8 G* a vs 2 E* a
        stiffening = 1.5
    # a wall contact's normal damping coefficient (wall mass infinite, R* = d̄/2) and the mean contact force
    mass = rho * math.pi * d_mean ** 3 / 6.0
    if params["contact_model"] == "hooke":
        gamma_wall, force = 2.0 * contact["damping_ratio"] * math.sqrt(mass * k_n), k_n * overlap
    else:
        beta = numerics.hertz_damping_beta(contact["restitution"])
        s_n_wall = 2.0 * e_star * math.sqrt(d_mean / 2.0 * overlap)
        gamma_wall, force = 2.0 * math.sqrt(5.0 / 6.0) * beta * math.sqrt(s_n_wall * mass), k_n * overlap / 1.5
    gamma_wall *= float(sh["wall_damping_scale"])   # wall contacts' damping (numerics.shear.wall_damping_scale)
    bulk = phi * z * k_n / (6.0 * math.pi * d_mean)
    shear_mod = phi * z * (2.0 * k_n + 3.0 * k_t) / (30.0 * math.pi * d_mean)
    p_wave = bulk + 4.0 * shear_mod / 3.0
    bulk_density = phi * rho
    wave_speed = math.sqrt(p_wave / bulk_density)
    crossing = lateral_edge_m / wave_speed
    crossings = float(sh["servo_crossings"])
    # The same gain seen by the wall's own contacts (one layer, stiffness ~ stiffening · F / δ̄), per step:
    # the first particle layer answers a wall step only after its contact period, so this must stay small.
    # A moving wall also pulls a damping force γ v on each of its contacts: with v = gain·error that is a
    # same-step feedback of gain·γ/f̄, which must stay well below 1 (0.89 tracked; 1.12 Hooke and 1.27 Hertz
    # lost the sample). Whichever limit binds slows the loop down.
    gain = sigma_pa / (2.0 * crossings * bulk_density * wave_speed)
    slow_down = max(1.0, gain * stiffening * dt / overlap / sh["servo_local_gain_max"],
                    gain * gamma_wall / force / sh["servo_damping_gain_max"])
    crossings *= slow_down
    gain /= slow_down
    tau = crossings * crossing
    return {"design": "acoustic", "wave_speed_m_s": wave_speed, "crossing_steps": crossing / dt,
            "crossings": crossings, "time_constant_s": tau, "integral_time_s": sh["servo_integral_crossings"] * crossing,
            "velocity_gain_m_s": gain, "local_gain_per_step": gain * stiffening * dt / overlap,
            "damping_gain": gain * gamma_wall / force,
            "p_wave_modulus_pa": p_wave}


def _control_text(template: str) -> str:
    """The shear template without its snapshot block (label snapshot .. jump SELF after_snapshot), which only
    writes files: a new dump format must not throw away a long shear's checkpoints."""
    lines, out, inside = template.splitlines(), [], False
    for line in lines:
        words = line.split()
        if words[:2] == ["label", "snapshot"]:
            inside = True
        if not inside:
            out.append(line)
        if inside and words[:3] == ["jump", "SELF", "after_snapshot"]:
            inside = False
    return "\n".join(out)


def _checkpoint_key(params: dict, restart: str | Path, wet: bool) -> str:
    digest = hashlib.sha256(json.dumps(params, sort_keys=True, default=str).encode())
    # the control law lives in the templates (loop, measurements incl. the UFR, wet measurements): a resumed
    # run must not switch to another one mid-shear
    digest.update(_control_text((runner.TEMPLATE_DIR / "shear.in").read_text()).encode())
    digest.update((runner.TEMPLATE_DIR / "_measure.in").read_bytes())
    if wet:
        digest.update(_wet_measure(params).encode())
    with open(restart, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def runner_kv(line: str) -> dict:
    out = {}
    for token in line.split():
        if "=" in token:
            k, v = token.split("=", 1)
            out[k] = float(v)
    return out


def _lateral_deviation(macro, sigma3: float, suffix: str = "") -> float:
    lateral = macro[[f"sigma2{suffix}", f"sigma3{suffix}"]].to_numpy()
    return float(np.max(np.abs(lateral / sigma3 - 1.0)))


def _check_macro(path: Path, columns: list[str], target_strain: float, ufr_limit: float):
    from ftmodes.io.dumps import DumpFormatError, read_macro
    try:  # the shared reader checks the header, the row widths and finiteness, naming file and line
        macro = read_macro(path)
    except DumpFormatError as err:
        raise runner.BlowUpError(f"{path}: unusable macro series: {err}") from err
    if list(macro.columns) != columns:
        raise runner.BlowUpError(f"{path}: columns {list(macro.columns)} differ from the expected {columns}")
    if np.any(np.diff(macro["step"].to_numpy()) <= 0):
        raise runner.BlowUpError(f"{path}: steps not strictly increasing (duplicate rows after a resume?)")
    if macro["axial_strain"].iloc[-1] < target_strain - 1e-9:
        raise runner.BlowUpError(f"{path}: axial strain {macro['axial_strain'].iloc[-1]} < target {target_strain}")
    return macro


# ----------------------------------------------------------------------------------------------- wet


def wet_sample(params, inputs, outputs, log=None, extra=None, launch=None):
    """Switch on the capillary model at the run's suction with the boundary stress held (paper 4.1).

    Equilibrates (stress within tolerance, UFR small, at least numerics.wet.min_steps); records the degree
    of saturation (water volume / void volume), number of bridges and the void-ratio change.
    """
    logger = _logger(log)
    num = params["numerics"]
    binary = runner.solver_from_inputs(inputs, launch)
    work = _workdir(outputs["restart"], "wet")
    compressed = json.loads(Path(inputs["summary"]).read_text())
    t0 = time.monotonic()
    target = float(compressed["target_stress_pa"])
    params = {**params, "numerics": {**num, "compress": {**num["compress"], "max_steps": num["wet"]["max_steps"]}}}
    state = _compress_to(params, inputs["restart"], compressed["box"], target, work, binary, "wet", logger,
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
        "capillary": params["capillary"], **_undamped_hold(state),
    }
    runner.atomic_copy(state["restart"], Path(outputs["restart"]))
    runner.atomic_write_json(Path(outputs["summary"]), summary)
    logger.info("wetted: Sr=%.4f bridges=%d de=%.4e", summary["degree_of_saturation"], summary["n_bridges"],
                summary["void_ratio_change"])
    return summary
