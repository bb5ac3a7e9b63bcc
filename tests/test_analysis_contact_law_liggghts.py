"""The elastic/dashpot split against LIGGGHTS itself: two Hertz spheres at a known overlap and relative
velocity, dry and with the capillary/toroidal bridge, whose dashpot force is known in closed form."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from ftmodes.analysis.contact_law import ContactLaw, split_normal_force
from ftmodes.solver import run_liggghts

pytestmark = pytest.mark.liggghts

YOUNG, POISSON, RESTITUTION, DENSITY = 7e10, 0.25, 0.2, 2500.0
R1, R2 = 10e-6, 13e-6
COLUMNS = 22  # pos(6) id(2) periodic force(3) force_normal(3) force_tangential(3) delta contactPoint(3)


def pair_input(wet: bool, velocity: float, overlap: float, dt: float, steps: int) -> str:
    """Particle 1 fixed at the origin, particle 2 at +x moving at ``velocity`` (< 0: approaching) with no
    force acting on it, so its relative velocity is exact at every step; dump local every step."""
    capillary = ("fix m5 all property/global matricSuction scalar 20000\n"
                 "fix m6 all property/global surfaceTension scalar 0.073\n"
                 "fix m7 all property/global contactAngle peratomtype 0 0\n") if wet else ""
    cohesion = " cohesion capillary/toroidal" if wet else ""
    return f"""atom_style granular
atom_modify map array
boundary f f f
newton off
communicate single vel yes
units si
hard_particles yes
region box block -1e-4 1e-4 -1e-4 1e-4 -1e-4 1e-4 units box
create_box 2 box
neighbor 1e-6 bin
neigh_modify delay 0
fix m1 all property/global youngsModulus peratomtype {YOUNG} {YOUNG}
fix m2 all property/global poissonsRatio peratomtype {POISSON} {POISSON}
fix m3 all property/global coefficientRestitution peratomtypepair 2 {RESTITUTION} {RESTITUTION} {RESTITUTION} {RESTITUTION}
fix m4 all property/global coefficientFriction peratomtypepair 2 0.5 0.5 0.5 0.5
{capillary}pair_style gran model hertz tangential history{cohesion}
pair_coeff * *
timestep {dt!r}
create_atoms 1 single 0 0 0 units box
create_atoms 2 single {R1 + R2 - overlap!r} 0 0 units box
set atom 1 diameter {2 * R1!r} density {DENSITY}
set atom 2 diameter {2 * R2!r} density {DENSITY}
group mover id 2
velocity mover set {velocity!r} 0 0 units box
fix integ mover nve/sphere
fix hold mover setforce 0 0 0
compute pgl all pair/gran/local pos id force force_normal force_tangential delta contactPoint
dump dl all local 1 pairs.*.dump {' '.join(f'c_pgl[{k}]' for k in range(1, COLUMNS + 1))}
dump_modify dl format "{' '.join(['%.17g'] * COLUMNS)}"
run {steps}
"""


def run_pair(workdir: Path, wet: bool, velocity: float, overlap=2e-9, dt=1e-10, steps=4) -> np.ndarray:
    workdir.mkdir(parents=True, exist_ok=True)
    (workdir / "in.pair").write_text(pair_input(wet, velocity, overlap, dt, steps))
    run_liggghts(workdir / "in.pair", workdir, workdir / "log.liggghts", timeout_s=120)
    rows = []
    for path in sorted(workdir.glob("pairs.*.dump")):
        lines = path.read_text().splitlines()
        assert lines[8].startswith("ITEM: ENTRIES"), path
        rows += [list(map(float, line.split())) for line in lines[9:9 + int(lines[3])]]
    return np.array(rows)


def expected_dashpot(overlap: np.ndarray, approach_speed: float) -> np.ndarray:
    """LIGGGHTS' Hertz dashpot (normal_model_hertz.h): 2 sqrt(5/6) beta sqrt(S_n m*) v_n, S_n = 2 E* sqrt(R* d),
    beta = -ln e / sqrt(ln^2 e + pi^2), repulsive while the spheres approach."""
    e_star = YOUNG / (2 * (1 - POISSON ** 2))
    r_eff = R1 * R2 / (R1 + R2)
    m1, m2 = (DENSITY * 4 / 3 * math.pi * r ** 3 for r in (R1, R2))
    beta = -math.log(RESTITUTION) / math.sqrt(math.log(RESTITUTION) ** 2 + math.pi ** 2)
    stiffness = 2 * e_star * np.sqrt(r_eff * overlap)
    return 2 * math.sqrt(5 / 6) * beta * np.sqrt(stiffness * m1 * m2 / (m1 + m2)) * approach_speed


@pytest.mark.timeout(120)
@pytest.mark.parametrize("wet", [False, True])
@pytest.mark.parametrize("velocity", [-0.02, 0.0, 0.02])
def test_split_recovers_the_liggghts_dashpot(tmp_path, wet, velocity):
    rows = run_pair(tmp_path, wet, velocity)
    assert len(rows) >= 3
    branch = rows[:, 3:6] - rows[:, 0:3]
    unit = branch / np.linalg.norm(branch, axis=1, keepdims=True)
    total = -np.einsum("ij,ij->i", rows[:, 12:15], unit)  # normal force on particle 1, repulsion positive
    overlap = rows[:, 18]
    config = {"contact_model": "hertz", "contact": {"youngs_modulus_pa": YOUNG, "poisson_ratio": POISSON}}
    if wet:
        config.update(suction_kpa=20.0, capillary={"surface_tension_n_per_m": 0.073, "contact_angle_deg": 0.0})
    parts = split_normal_force(ContactLaw.from_run_config(config), total, overlap, np.full(len(rows), R1),
                               np.full(len(rows), R2))
    dashpot = expected_dashpot(overlap, -velocity)
    # total ~1e-5 N, dashpot ~4e-6 N at 2 cm/s; measured agreement ~1e-15 relative (a 1 % error in E* gives
    # 7e-3 of the total force): agree to 1e-9 of the total force
    np.testing.assert_allclose(parts["viscous"], dashpot, rtol=0, atol=1e-9 * np.abs(total).max())
    if velocity != 0:
        assert np.all(np.sign(parts["viscous"]) == np.sign(-velocity))  # it resists the relative motion
        assert np.abs(parts["viscous"]).min() > 100 * 1e-6 * np.abs(total).max()  # resolved, not noise
    if wet:
        assert np.all(parts["capillary"] > 0)
