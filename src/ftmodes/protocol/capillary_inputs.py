"""Capillary (wet) lines of the LIGGGHTS templates: the project's `capillary/toroidal` cohesion model.

Usage and the water-volume / bridge-count expressions follow envs/liggghts/README.md (the model fills the
per-atom properties `capillaryVolume` (half the volume of each bridge) and `capillaryBridges`).
"""

from __future__ import annotations


def cohesion_values(params: dict, n_types: int) -> dict:
    cap = params["capillary"]
    suction_pa = 1e3 * float(params["suction_kpa"])
    angles = " ".join([f"{cap['contact_angle_deg']:.6f}"] * n_types)
    fixes = "\n".join([
        f"fix             cap_S all property/global matricSuction scalar {suction_pa:.9e}",
        f"fix             cap_T all property/global surfaceTension scalar {cap['surface_tension_n_per_m']:.9e}",
        f"fix             cap_theta all property/global contactAngle peratomtype {angles}",
    ])
    return {"cohesion": "capillary/toroidal", "cohesion_fixes": fixes}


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
