"""What every stage renders alike: its log and work folder, the contact and numerics values of the
templates, and the six walls (fixed, servo-controlled or moving) with their position expressions."""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np

from ftmodes import layout
from ftmodes.protocol import capillary_inputs, geometry, numerics


def stage_logger(log: str | Path | None) -> logging.Logger:
    """A logger that appends to the rule's log file (none: logs nowhere)."""
    logger = logging.getLogger(f"ftmodes.protocol.{id(log)}")
    logger.setLevel(logging.INFO)
    logger.handlers.clear()
    if log:
        Path(log).parent.mkdir(parents=True, exist_ok=True)
        handler = logging.FileHandler(log, mode="a")
        handler.setFormatter(logging.Formatter("%(asctime)s %(message)s"))
        logger.addHandler(handler)
    return logger


def work_folder(output_path: str | Path, name: str) -> Path:
    """The stage's work folder ``<name>_work`` next to its outputs (layout.work_dir), made."""
    work = Path(layout.work_dir(output_path, name))
    work.mkdir(parents=True, exist_ok=True)
    return work


def box_dims(box: dict) -> np.ndarray:
    return np.array([box["xhi"] - box["xlo"], box["yhi"] - box["ylo"], box["zhi"] - box["zlo"]])


def domain(box: dict, factor: float) -> dict:
    """The simulation domain: a cube ``factor`` x the box's largest edge about the box centre."""
    centre = [0.5 * (box[f"{a}lo"] + box[f"{a}hi"]) for a in "xyz"]
    half = 0.5 * factor * float(box_dims(box).max())
    return {f"{a}{s}": centre[i] + (half if s == "hi" else -half) for i, a in enumerate("xyz")
            for s in ("lo", "hi")}


def stage_friction(params: dict) -> float:
    """The friction of compression, wetting and shear (the preparation has its own)."""
    return float(params["material"]["friction"])


def state_summary(restart: str | Path) -> dict:
    """The JSON summary written beside a state's restart file."""
    return json.loads(Path(restart).with_suffix(".json").read_text())


def common_values(params: dict, friction: float, classes: numerics.SizeClasses,
                  wall_damping_scale: float = 1.0) -> dict:
    """Template values of _setup.in and _contact.in (plus the cohesion model of a wet stage)."""
    dt = numerics.time_step(params)
    values = numerics.contact_template_values(params, friction, classes, wall_damping_scale)
    if params.get("suction_kpa") is not None:
        values.update(capillary_inputs.cohesion_values(params, values["n_types"]))
    values.update(dt=f"{dt:.9e}", skin=f"{params['numerics']['skin_diameters'] * params['material']['mean_diameter_m']:.9e}",
                  read_restart=None, data_file=None)
    return values


def wall_specs(box: dict, stl: dict, kinds: dict, prefix: str, servo: dict | None = None,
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


def servo_walls(box: dict, work: Path, tag: str, params: dict, vel_max: float, kp: float,
                targets: dict, kinds: dict | None = None, velocity: dict | None = None, ki: float = 0.0):
    """Wall meshes in ``work/walls_<tag>`` and their specs (all servo-controlled unless ``kinds`` says)."""
    extent = params["numerics"]["wall_extent_factor"] * float(box_dims(box).max())
    stl = geometry.write_walls(work / f"walls_{tag}", box, extent)
    kinds = kinds or {w: "servo" for w in geometry.WALLS}
    return wall_specs(box, stl, kinds, f"w{tag}", servo={"target": targets, "vel_max": vel_max, "kp": kp, "ki": ki},
                      velocity=velocity)


def length_limits(box: dict, params: dict) -> tuple[float, float]:
    """Longest and shortest box edge before a stage counts the sample as exploding or collapsing."""
    edge = float(box_dims(box).max())
    # walls must stay inside the domain (domain_factor x edge) with their overhang
    max_len = edge * min(params["numerics"]["domain_factor"] - 0.2, 1.6)
    return max_len, 0.3 * edge
