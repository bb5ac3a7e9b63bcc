"""Stage 2, isotropic compression (paper 3.1 / 4.1) with stress-servo walls to the state's stress
(template compress.in); the wetting stage holds its stress with the same loop."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from ftmodes.protocol import capillary_inputs, geometry, numerics, runner
from ftmodes.protocol.common import (box_dims, common_values, length_limits, servo_walls, stage_friction,
                                     stage_logger, work_folder)


def _damping_values(params: dict, dt: float) -> dict:
    """The viscous damping of the servo phase and the undamped hold after it (numerics.compress)."""
    comp = params["numerics"]["compress"]
    viscous_gamma = 0.0
    if comp["damping_time_steps"]:
        mass = float(numerics.sphere_mass(params["material"]["mean_diameter_m"], params["material"]["particle_density_kg_m3"]))
        viscous_gamma = mass / (comp["damping_time_steps"] * dt)
    return dict(viscous_gamma=f"{viscous_gamma:.9e}" if viscous_gamma else None,
                undamped_hold_steps=int(comp["undamped_hold_steps"]),
                creep_tolerance=f"{comp['creep_tolerance']:.9e}" if viscous_gamma and comp["undamped_hold_steps"] else None)


def compress_to(params, restart_in, box, target, work, binary, tag, logger, wet=False, min_steps=0) -> dict:
    """Servo the six walls to the isotropic stress ``target`` (Pa) from ``restart_in``; returns the state
    compress.in prints (stresses, UFR, overlaps, box, ...) with its restart file and time step.

    ``wet``: the state is first written as a data file (to_data.in) and read back with the capillary model
    on, which a restart of the dry model cannot switch on."""
    num = params["numerics"]
    comp = num["compress"]
    classes = numerics.size_classes(params)
    values = common_values(params, stage_friction(params), classes)
    edge = float(box_dims(box).mean())
    rate_cap = numerics.inertial_rate(comp["inertial_number"], target, params)
    vel_max = rate_cap * 0.5 * edge
    walls, pos, ids = servo_walls(box, work, tag, params, vel_max, comp["servo_kp"],
                                  {"x": "tx", "y": "ty", "z": "tz"})
    restart_out = work / f"compressed_{tag}.restart"
    max_len, min_len = length_limits(box, params)
    if wet:
        data_out = work / "dry_state.data"
        dry = common_values({k: v for k, v in params.items() if k != "suction_kpa"}, stage_friction(params), classes)
        dry.update(read_restart=str(Path(restart_in).resolve()), data_out=str(data_out.resolve()))
        runner.run_input("to_data.in", dry, work, "to_data", binary, num["timeout_s"])
        values.update(data_file=str(data_out.resolve()))
        restart_in = None
    values.update(_damping_values(params, float(values["dt"])))
    values.update(read_restart=str(Path(restart_in).resolve()) if restart_in else None, walls=walls, pos=pos, ids=ids,
                  target_stress=f"{target:.9e}", check_every=comp["check_every"],
                  tolerance=comp["stress_tolerance"], ufr_limit=comp["ufr_limit"],
                  stable_checks=comp["stable_checks"], max_steps=comp["max_steps"],
                  restart_out=str(restart_out.resolve()), max_len=f"{max_len:.9e}", min_len=f"{min_len:.9e}",
                  wet=wet, wet_measure=capillary_inputs.measure_lines(params) if wet else "", min_steps=int(min_steps),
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


def undamped_hold(state: dict) -> dict:
    """Where the damping went off, how long the undamped criteria then took, how many undamped windows
    drifted beyond the creep tolerance, and the accepted window's drift (None: no damping)."""
    start = state.get("undamped_from", -1)
    if start is None or start < 0:
        return {"undamped_from_step": None, "undamped_steps": None, "creep_windows": None,
                "accepted_window_from_step": None, "accepted_window_drift": None}
    return {"undamped_from_step": int(start), "undamped_steps": int(state["step"] - start),
            "creep_windows": int(state["creep_windows"]), "accepted_window_from_step": int(state["window_from"]),
            "accepted_window_drift": float(state["window_drift"])}


def _to_sigma_star(params, prepared, restart, work, binary, logger) -> tuple[dict, float, list]:
    """Compress to the state's stress: absolute kPa, eq 14 (Hooke, direct) or eq 15 (Hertz, iterated on the
    measured mean overlap). Returns the final state, its target (Pa) and the history of tries."""
    comp = params["numerics"]["compress"]
    box = prepared["box"]
    kind, value = params["stress_kind"], float(params["stress_value"])
    if kind == "absolute" or params["contact_model"] == "hooke":
        target = 1e3 * value if kind == "absolute" else numerics.hooke_stress(value, params)
        state = compress_to(params, restart, box, target, work, binary, "0", logger)
        return state, target, [{"target": target, "step": state["step"]}]
    history = []
    target = numerics.hertz_stress_guess(value, params)
    for k in range(comp["sigma_star_iterations"]):
        state = compress_to(params, restart, box, target, work, binary, str(k), logger)
        sstar = numerics.hertz_sigma_star(target, state["mean_overlap"], params)
        history.append({"target": target, "sigma_star": sstar, "mean_overlap": state["mean_overlap"],
                        "step": state["step"]})
        if abs(sstar / value - 1.0) < comp["sigma_star_tolerance"]:
            return state, target, history
        # σ* ∝ σ / sqrt(δ̄) with δ̄ ∝ σ^(2/3) (Hertz) -> σ* ∝ σ^(2/3)
        target *= (value / sstar) ** 1.5
        box, restart = state["box"], state["restart"]
    raise runner.BlowUpError(f"eq 15 did not converge to σ*={value} in "
                             f"{comp['sigma_star_iterations']} iterations: {history}")


def compress_sample(params, inputs, outputs, log=None, extra=None, launch=None):
    """Isotropic compression with stress-servo walls to the state's stress (paper 3.1 / 4.1).

    dimensionless: σ* of eq 14 (Hooke, direct) or eq 15 (Hertz, iterated on the measured mean overlap);
    absolute: ``stress_value`` kPa. Summary records stress reached, σ*, mean overlap, void ratio.
    """
    logger = stage_logger(log)
    binary = runner.solver_from_inputs(inputs, launch)
    work = work_folder(outputs["restart"], "compress")
    prepared = json.loads(Path(inputs["summary"]).read_text())
    t0 = time.monotonic()
    state, target, history = _to_sigma_star(params, prepared, inputs["restart"], work, binary, logger)
    stresses = [state["sxx"], state["syy"], state["szz"]]
    reached = float(np.mean(stresses))
    if params["contact_model"] == "hooke":
        sstar = numerics.hooke_sigma_star(reached, params)
    else:
        sstar = numerics.hertz_sigma_star(reached, state["mean_overlap"], params)
    summary = {
        "stage": "compress", "stress_kind": params["stress_kind"], "stress_value": float(params["stress_value"]),
        "target_stress_pa": target, "stress_reached_pa": reached, "stresses_pa": stresses,
        "max_stress_deviation": float(max(abs(s / target - 1) for s in stresses)),
        "sigma_star": sstar, "mean_overlap_m": state["mean_overlap"], "max_overlap_m": state["max_overlap"],
        "mean_overlap_over_radius": state["mean_overlap"] / numerics.mean_radius(params),
        "void_ratio": state["voidratio"], "void_ratio_prepared": prepared["void_ratio"],
        "ufr": state["ufr"], "coordination_number": state["coord"], "n_particles": prepared["n_particles"],
        "box": state["box"], "steps": int(state["step"]),
        "wall_time_s": time.monotonic() - t0, "timestep_s": state["dt"], "iterations": history,
        **undamped_hold(state),
    }
    runner.atomic_copy(state["restart"], Path(outputs["restart"]))
    runner.atomic_write_json(Path(outputs["summary"]), summary)
    logger.info("compressed: σ=%.4e Pa σ*=%.4e e=%.4f", reached, sstar, state["voidratio"])
    return summary
