"""Cost of the capillary/toroidal cohesion model: dry Hertz vs Hertz + capillary on a dense packing.

    .venv/bin/python bench/bench_capillary.py [--steps 1000] [--repeats 5] [--workdir DIR] [--fresh]

1. (once, cached in the work dir, keyed by the preparation input) builds a dense periodic packing of
   9261 spheres, d = 20 um with the paper's narrow PSD (0.9-1.1 d, uniform by weight), by isotropic
   frictionless compression (fix deform) from a simple-cubic arrangement to a solid fraction of 0.645
   (just above frictionless jamming; Hertz, E = 70 GPa, nu = 0.25, e_r = 0.2, rho = 2500), then
   lets it come to rest with mu = 0.5 (6000 steps with viscous damping, 1000 without; dt = 1 ns).
2. In ONE LIGGGHTS process (same binary, same start state read from the restart file each round) times
   `--steps` steps of
     dry       hertz, tangential history (default neighbor cutoff: contact distance factor 1)
     dry-cdf   the same, with `neigh_modify contact_distance_factor` = the wet model's factor
               (isolates the cost of the longer neighbor list from the cost of the bridge law)
     wet       + cohesion capillary/toroidal (S = 20 kPa, T = 0.073 N/m, theta = 0), tabulated bridges (the
               default, `capillary_table on`); its contact distance factor is registered by the model
     wet-exact the same with `capillary_table off` (the exact solution every step)
   `--repeats` rounds (each variant after a `clear` + `read_restart` and 100 untimed warm-up steps; the
   initial wetting happens in the setup of the wet warm-up run), and prints the best per-step loop times
   and the ratios wet/dry and wet/dry-cdf (goal: wet/dry <= 1.15), and the table's error as the model
   reports it.
Timings are wall-clock times of a single-core run on a shared machine: use the ratios of one run (the best
round of each variant; rounds interleave the variants, so a busy spell of the machine hits all of them).
"""

from __future__ import annotations

import argparse
import hashlib
import math
import os
import re
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))

from ftmodes.capillary.toroidal import rupture_distance  # noqa: E402
from ftmodes.solver import liggghts_binary, run_liggghts  # noqa: E402

D_MEAN = 20e-6
D_MIN, D_MAX = 0.9 * D_MEAN, 1.1 * D_MEAN
N_SIDE = 21                       # 21^3 = 9261 particles
SOLID_FRACTION = 0.645
# ~0.1 x the Rayleigh time of a 9 um sphere (E = 70 GPa, rho = 2500). 2e-9 s is unstable here: the packing
# is compressed past jamming (MPa, overlaps ~0.3 % of d) and its kinetic energy then stays up even under
# viscous damping.
DT = 1e-9
SKIN = 0.1 * D_MEAN
SUCTION, TENSION = 20e3, 0.073
WARMUP = 100                      # untimed steps before each timed run

MATERIALS = """
fix m1 all property/global youngsModulus peratomtype 7e10
fix m2 all property/global poissonsRatio peratomtype 0.25
fix m3 all property/global coefficientRestitution peratomtypepair 1 0.2
fix m4 all property/global coefficientFriction peratomtypepair 1 {mu}
"""

# LIGGGHTS regions default to box units: the box is given in metres, the lattice only places the atoms.
PREP = """
atom_style      granular
atom_modify     map array
boundary        p p p
newton          off
communicate     single vel yes
units           si
hard_particles  yes
region          box block 0 {start_length!r} 0 {start_length!r} 0 {start_length!r} units box
create_box      1 box
lattice         sc {spacing!r}
create_atoms    1 box
# narrow PSD, uniform by weight on [0.9, 1.1] d: number density ~ d^-3, inverse-CDF sampling
# (LIGGGHTS wants a prime seed > 10000)
variable        dd atom ({a!r}^-2-random(0,1,15485863)*({a!r}^-2-{b!r}^-2))^-0.5
set             group all diameter v_dd
set             group all density 2500
{materials}
pair_style      gran model hertz tangential history
pair_coeff      * *
timestep        {dt!r}
neighbor        {skin!r} bin
neigh_modify    delay 0
fix             integr all nve/sphere
thermo          1000
thermo_modify   flush yes
fix             comp all deform 1 x final 0 {length!r} y final 0 {length!r} z final 0 {length!r} remap x
run             {n_compress}
unfix           comp
# friction on, and viscous damping (time scale m/gamma ~ 1 us) removes the kinetic energy of the compression
fix m4 all property/global coefficientFriction peratomtypepair 1 {mu_rest}
fix             calm all viscous {gamma!r}
run             {n_relax}
unfix           calm
run             1000
write_restart   {restart}
"""

SETUP = """
read_restart    {restart}
newton          off
communicate     single vel yes
hard_particles  yes
{materials}
fix m5 all property/global matricSuction scalar {suction!r}
fix m6 all property/global surfaceTension scalar {tension!r}
fix m7 all property/global contactAngle peratomtype 0.0
neighbor        {skin!r} bin
neigh_modify    delay 0
timestep        {dt!r}
fix             integr all nve/sphere
"""

# state of the packing (not timed): mean number of touching neighbours
STATE = """
pair_style      gran model hertz tangential history
pair_coeff      * *
compute         cn all contact/atom
compute         cnsum all reduce sum c_cn
variable        z equal c_cnsum/count(all)
# atom-style variables do not know `radius` in this version: take it from compute property/atom
compute         rad all property/atom radius
variable        vs atom 4.0/3.0*PI*c_rad^3
compute         vs all reduce sum v_vs
variable        phi equal c_vs/(lx*ly*lz)
thermo_style    custom step atoms v_z v_phi ke
print           "BENCH-BEGIN state"
run             0
print           "BENCH-END state"
uncompute       cn
uncompute       cnsum
uncompute       vs
uncompute       rad
"""

# the end of each variant: a warm-up run (not in the per-step figure), then the timed run
TIMED_RUN = """thermo          {warmup}
print           "BENCH-BEGIN {name}-warmup"
run             {warmup}
print           "BENCH-END {name}-warmup"
print           "BENCH-BEGIN {name}"
run             {steps}
print           "BENCH-END {name}"
"""

# each variant: `clear`, the same restart, a warm-up run (not in the per-step figure), the timed run
RUN_DRY = """
clear
{setup}
pair_style      gran model hertz tangential history
pair_coeff      * *
{neigh}
thermo_style    custom step atoms ke
""" + TIMED_RUN

# The restart holds the dry contact history, which the wet pair style cannot read: the dry style takes it
# (run 0), then the wet pair_style starts a new history. Its warm-up run includes the initial wetting
# (every pair closer than its rupture distance gets a bridge: one characterisation per pair in the list),
# which happens in that run's setup force evaluation, outside LIGGGHTS' loop time.
RUN_WET = """
clear
{setup}
pair_style      gran model hertz tangential history
pair_coeff      * *
run             0
pair_style      gran model hertz tangential history cohesion capillary/toroidal capillary_table {table}
pair_coeff      * *
compute         nb all reduce sum f_capillaryBridges
compute         vw all reduce sum f_capillaryVolume
thermo_style    custom step atoms ke c_nb c_vw
""" + TIMED_RUN


def wet_contact_distance_factor() -> float:
    """The factor the model registers: 1 + 1.02 max D_rup/(R1+R2) over the corners of the radius range
    (+1e-6), here from the Python reference and the PSD bounds (theta = 0)."""
    r_min, r_max = D_MIN / 2, D_MAX / 2
    ratio = max(rupture_distance(ra, rb, SUCTION, TENSION, 0.0) / (ra + rb)
                for ra, rb in ((r_min, r_min), (r_max, r_min), (r_max, r_max)))
    return 1.0 + 1.02 * ratio + 1e-6


def prep_text(restart_name: str) -> str:
    a, b = D_MIN, D_MAX
    # <d^3> for a number density ~ d^-3 on [a, b]
    mean_d3 = 2.0 * a * a * b * b / (a + b)
    length = (N_SIDE**3 * math.pi / 6.0 * mean_d3 / SOLID_FRACTION) ** (1 / 3)
    spacing = 1.18 * D_MEAN
    return PREP.format(start_length=N_SIDE * spacing, spacing=spacing, a=a, b=b,
                       materials=MATERIALS.format(mu=0.0), dt=DT, skin=SKIN, length=length,
                       n_compress=30000, n_relax=6000, gamma=1e-5, mu_rest=0.5,
                       restart=restart_name)


def make_packing(workdir: Path, binary: Path, fresh: bool) -> Path:
    restart = workdir / "packing.restart"
    if fresh:
        restart.unlink(missing_ok=True)
    if restart.is_file():
        return restart
    inp = workdir / "in.prep"
    inp.write_text(prep_text(restart.name + ".part"))
    print(f"preparing the packing ({N_SIDE**3} spheres, 37000 steps; log {workdir / 'log.prep'}) ...", flush=True)
    start = time.monotonic()
    run_liggghts(inp, workdir, workdir / "log.prep", timeout_s=3000, binary=binary)
    (workdir / (restart.name + ".part")).rename(restart)
    print(f"  done in {time.monotonic() - start:.0f} s", flush=True)
    return restart


def parse_log(log: Path):
    """({name: [(loop s, steps, pair s, neigh s), ...]}, {name: last thermo row as dict})."""
    loops: dict[str, list] = {}
    last_row: dict[str, dict] = {}
    kind, header = None, None
    for line in log.read_text().splitlines():
        words = line.split()
        m = re.match(r"BENCH-BEGIN (\S+)", line)
        if m:
            kind = m.group(1)
            loops.setdefault(kind, [])
        if words[:1] == ["Step"]:
            header = words
        elif kind and header and len(words) == len(header):
            try:
                last_row[kind] = dict(zip(header, map(float, words)))
            except ValueError:
                pass
        m = re.match(r"Loop time of ([0-9.eE+-]+) on \d+ procs for (\d+) steps", line)
        if m and kind:
            loops[kind].append([float(m.group(1)), int(m.group(2)), math.nan, math.nan])
        m = re.match(r"(Pair|Neigh)\s+time \(%\) = ([0-9.eE+-]+)", line)
        if m and kind and loops[kind]:
            loops[kind][-1][2 if m.group(1) == "Pair" else 3] = float(m.group(2))
        if line.startswith("BENCH-END"):
            kind = None
    return loops, last_row


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--repeats", type=int, default=5)
    cache = Path(os.environ.get("FTMODES_CACHE", Path.home() / ".cache" / "ftmodes"))
    parser.add_argument("--workdir", type=Path, default=cache / "bench-capillary")
    parser.add_argument("--fresh", action="store_true", help="rebuild the packing")
    args = parser.parse_args()

    binary = liggghts_binary()
    # one packing per preparation input (dry Hertz only, so it does not depend on the model's build)
    workdir = args.workdir / ("packing-" + hashlib.sha256(prep_text("").encode()).hexdigest()[:12])
    workdir.mkdir(parents=True, exist_ok=True)
    restart = make_packing(workdir, binary, args.fresh)

    cdf = wet_contact_distance_factor()
    setup = SETUP.format(restart=restart.name, materials=MATERIALS.format(mu=0.5), suction=SUCTION,
                         tension=TENSION, skin=SKIN, dt=DT)
    text = setup + STATE
    for _ in range(args.repeats):
        # `clear` also gives a fresh neighbor object (the contact distance factor only ever grows)
        text += RUN_DRY.format(setup=setup, name="dry", neigh="", warmup=WARMUP, steps=args.steps)
        text += RUN_DRY.format(setup=setup, name="dry-cdf", neigh=f"neigh_modify contact_distance_factor {cdf!r}",
                               warmup=WARMUP, steps=args.steps)
        text += RUN_WET.format(setup=setup, name="wet", table="on", warmup=WARMUP, steps=args.steps)
        text += RUN_WET.format(setup=setup, name="wet-exact", table="off", warmup=WARMUP, steps=args.steps)
    inp = workdir / "in.bench"
    inp.write_text(text)
    log = workdir / "log.bench"
    start = time.monotonic()
    run_liggghts(inp, workdir, log, timeout_s=3000, binary=binary)
    wall = time.monotonic() - start

    loops, last_row = parse_log(log)
    state = last_row.get("state", {})   # thermo prints v_z as "z"
    best = {k: min(t / n for t, n, _, _ in v) for k, v in loops.items() if k != "state"}
    print(f"binary: {binary}")
    print(f"packing: {workdir / 'packing.restart'}: {N_SIDE**3} spheres, solid fraction {state.get('phi', math.nan):.4f}, "
          f"{state.get('z', math.nan):.2f} contacts per particle")
    print(f"steps per run: {args.steps}, rounds: {args.repeats}, wall {wall:.0f} s; "
          f"wet contact distance factor {cdf:.5f}")
    for k in ("dry", "dry-cdf", "wet", "wet-exact"):
        runs = ", ".join(f"{t / n * 1e3:.3f}" for t, n, _, _ in loops[k])
        i_best = min(range(len(loops[k])), key=lambda i: loops[k][i][0] / loops[k][i][1])
        t, n, pair, neigh = loops[k][i_best]
        print(f"{k:8s} best {best[k] * 1e3:.3f} ms/step (pair {pair / n * 1e3:.3f}, neigh {neigh / n * 1e3:.3f}); "
              f"all rounds [{runs}] ms/step")
    wet = last_row.get("wet", {})
    if "nb" in wet:   # thermo prints c_nb as "nb"
        print(f"wet: {wet['nb'] / 2:.0f} bridges ({wet['nb'] / N_SIDE**3:.2f} per particle) at the end, "
              f"water volume {wet['vw']:.4e} m^3")
    table = re.search(r"^capillary/toroidal: table .*$", log.read_text(), re.MULTILINE)
    print(table.group(0) if table else "capillary/toroidal: no table report in the log")
    print(f"ratio wet/dry     = {best['wet'] / best['dry']:.3f} (goal <= 1.15)")
    print(f"ratio wet/dry-cdf = {best['wet'] / best['dry-cdf']:.3f} (same neighbor cutoff)")
    print(f"ratio dry-cdf/dry = {best['dry-cdf'] / best['dry']:.3f} (cost of the longer neighbor list alone)")
    print(f"ratio wet-exact/dry = {best['wet-exact'] / best['dry']:.3f} (capillary_table off)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
