"""Capillary (wet) lines of the LIGGGHTS templates: the project's cohesion models `capillary/toroidal` (the
paper's) and `capillary/exact` (params["capillary"]["model"] == "exact").

Usage and the water-volume / bridge-count expressions follow envs/liggghts/README.md (both models fill the
per-atom properties `capillaryVolume` (half the volume of each bridge) and `capillaryBridges`).
"""

from __future__ import annotations

import os
from pathlib import Path

from ftmodes.capillary import exact_table


def bridge_law(params: dict) -> str:
    """The wet stage's bridge law; params of the paper's toroidal law carry no `model` key (and params
    without a capillary section are the toroidal law's too, as before the choice existed)."""
    return params.get("capillary", {}).get("model", "toroidal")


def exact_table_dir() -> Path:
    """Where the exact law's tables are kept (built once per suction, tension, angle and radius range, shared
    by every stage and run that needs the same one): beside the LIGGGHTS builds."""
    return Path(os.environ.get("FTMODES_CACHE", Path.home() / ".cache" / "ftmodes")) / "capillary-exact"


def exact_table_of(params: dict) -> tuple[Path, str]:
    """(path, key) of the exact law's table for a wet stage (built here if it does not exist yet)."""
    return exact_table.ensure(exact_table.spec_for(params), exact_table_dir())


def cohesion_values(params: dict, n_types: int) -> dict:
    cap = params["capillary"]
    suction_pa = 1e3 * float(params["suction_kpa"])
    angles = " ".join([f"{cap['contact_angle_deg']:.6f}"] * n_types)
    lines = [
        f"fix             cap_S all property/global matricSuction scalar {suction_pa:.9e}",
        f"fix             cap_T all property/global surfaceTension scalar {cap['surface_tension_n_per_m']:.9e}",
        f"fix             cap_theta all property/global contactAngle peratomtype {angles}",
    ]
    if bridge_law(params) == "exact":
        # the model refuses a table whose checksum is not this key: the input pins the table it was written for
        path, key = exact_table_of(params)
        lines += [f"variable        capillaryExactTable string {path}",
                  f"variable        capillaryExactTableKey string {key}"]
    return {"cohesion": f"capillary/{bridge_law(params)}", "cohesion_fixes": "\n".join(lines)}


def measure_lines(params: dict) -> str:
    """v_saturation (water volume / void volume between the walls), v_nbridges, and the wet UFR scale.

    The UFR's mean contact force (_measure.in) comes from the trace of the pair virial, which in a wet
    sample also holds the bridges' attraction (-F r each, pairs apart included). At 10 kPa and 20 kPa
    suction a bridge pulls about as hard as a contact pushes, so that net scale shrinks and the UFR looks
    twice as unbalanced as the contact network is. Adding back the model's `capillaryVirial` (sum = sum of
    F r over bridges) leaves the contact forces, the same scale as in a dry sample.
    """
    return "\n".join([
        "compute         cap_vw all reduce sum f_capillaryVolume",
        "compute         cap_nb2 all reduce sum f_capillaryBridges",
        "compute         cap_vir all reduce sum f_capillaryVirial",
        "variable        nbridges equal c_cap_nb2/2",
        "variable        watervolume equal c_cap_vw",
        "variable        saturation equal c_cap_vw/(v_vbox-v_vsolid)",
        "variable        fcontact equal (c_red[2]+c_cap_vir)/(c_red[3]+1e-300)",
    ])
