"""Cost of the capillary/toroidal cohesion model: dry Hertz vs Hertz + capillary on a dense packing.

    .venv/bin/python bench/bench_capillary.py [--steps 1000] [--repeats 2] [--workdir DIR] [--fresh]

1. (once, cached in the work dir) builds a dense periodic packing of ~9000 spheres, d = 20 um with the
   paper's narrow PSD (0.9-1.1 d, uniform by weight), by isotropic frictionless compression from a
   lattice (Hertz, E = 70 GPa, nu = 0.25, e_r = 0.2, rho = 2500), then relaxes it with mu = 0.5.
2. In ONE LIGGGHTS process (same binary, same start state read from the restart file) times
   `--steps` steps dry (hertz, tangential history) and wet (+ cohesion capillary/toroidal, S = 20 kPa,
   T = 0.073 N/m, theta = 0), alternating dry/wet `--repeats` times, and prints the per-step times
   (best of the repeats) and the ratio wet/dry (goal <= 1.15).
Both runs use the same neighbor skin; the wet run's contact distance factor comes from the model.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))

from ftmodes.solver import liggghts_binary, run_liggghts  # noqa: E402

D_MEAN = 20e-6
N_SIDE = 21                       # 21^3 = 9261 particles
SOLID_FRACTION = 0.635
DT = 2e-9                         # ~0.2 x the Rayleigh time of a 9 um quartz-like sphere
SUCTION, TENSION = 20e3, 0.073

MATERIALS = """
fix m1 all property/global youngsModulus peratomtype 7e10
fix m2 all property/global poissonsRatio peratomtype 0.25
fix m3 all property/global coefficientRestitution peratomtypepair 1 0.2
fix m4 all property/global coefficientFriction peratomtypepair 1 {mu}
"""

PREP = """
atom_style      granular
atom_modify     map array
boundary        p p p
newton          off
communicate     single vel yes
units           si
hard_particles  yes
lattice         sc {spacing!r}
region          box block 0 {n} 0 {n} 0 {n}
create_box      1 box
create_atoms    1 box
# narrow PSD, uniform by weight on [0.9, 1.1] d: number density ~ d^-3, inverse-CDF sampling
variable        dd atom ({a}^-2-random(0,1,4711)*({a}^-2-{b}^-2))^-0.5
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
fix             comp all deform 1 x final 0 {length!r} y final 0 {length!r} z final 0 {length!r} remap x
run             {n_compress}
unfix           comp
run             {n_relax}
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

RUN_DRY = """
pair_style      gran model hertz tangential history
pair_coeff      * *
thermo          {steps}
print           "BENCH-BEGIN dry"
run             {steps}
print           "BENCH-END dry"
"""

RUN_WET = """
pair_style      gran model hertz tangential history cohesion capillary/toroidal
pair_coeff      * *
compute         nb all reduce sum f_capillaryBridges
compute         vw all reduce sum f_capillaryVolume
thermo_style    custom step atoms c_nb c_vw
thermo          {steps}
print           "BENCH-BEGIN wet"
run             {steps}
print           "BENCH-END wet"
uncompute       nb
uncompute       vw
"""


def make_packing(workdir: Path, binary: Path) -> Path:
    restart = workdir / "packing.restart"
    if restart.is_file():
        return restart
    a, b = 0.9 * D_MEAN, 1.1 * D_MEAN
    mean_volume = 3.141592653589793 / 6 * D_MEAN**3 * 1.0   # close enough for the box size
    length = (N_SIDE**3 * mean_volume / SOLID_FRACTION) ** (1 / 3)
    text = PREP.format(spacing=1.18 * D_MEAN, n=N_SIDE, a=repr(a), b=repr(b), materials=MATERIALS.format(mu=0.0),
                       dt=DT, skin=0.1 * D_MEAN, length=length, n_compress=15000, n_relax=3000,
                       restart=restart.name + ".part")
    inp = workdir / "in.prep"
    inp.write_text(text)
    print(f"preparing the packing ({N_SIDE**3} spheres, box {length*1e6:.1f} um, 18000 steps) ...", flush=True)
    start = time.monotonic()
    run_liggghts(inp, workdir, workdir / "log.prep", timeout_s=3000, binary=binary)
    (workdir / (restart.name + ".part")).rename(restart)
    print(f"  done in {time.monotonic() - start:.0f} s", flush=True)
    return restart


def parse_loops(log: Path) -> dict[str, list[tuple[float, int, float]]]:
    """{'dry'|'wet': [(loop seconds, steps, pair seconds), ...]} in run order."""
    result: dict[str, list] = {"dry": [], "wet": []}
    kind = None
    for line in log.read_text().splitlines():
        m = re.match(r"BENCH-BEGIN (\w+)", line)
        if m:
            kind = m.group(1)
        m = re.match(r"Loop time of ([0-9.eE+-]+) on \d+ procs for (\d+) steps", line)
        if m and kind:
            result[kind].append([float(m.group(1)), int(m.group(2)), float("nan")])
        m = re.match(r"Pair\s+time \(%\) = ([0-9.eE+-]+)", line)
        if m and kind and result[kind]:
            result[kind][-1][2] = float(m.group(1))
        if line.startswith("BENCH-END"):
            kind = None
    return result


def thermo_last(log: Path, column: str) -> float | None:
    header, value = None, None
    for line in log.read_text().splitlines():
        words = line.split()
        if words[:1] == ["Step"]:
            header = words
        elif header and len(words) == len(header) and column in header:
            try:
                value = float(words[header.index(column)])
            except ValueError:
                pass
    return value


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--repeats", type=int, default=2)
    cache = Path(os.environ.get("FTMODES_CACHE", Path.home() / ".cache" / "ftmodes"))
    parser.add_argument("--workdir", type=Path, default=cache / "bench-capillary")
    parser.add_argument("--fresh", action="store_true", help="rebuild the packing")
    args = parser.parse_args()

    binary = liggghts_binary()
    workdir = args.workdir / binary.parent.parent.name   # one packing per build
    workdir.mkdir(parents=True, exist_ok=True)
    if args.fresh:
        (workdir / "packing.restart").unlink(missing_ok=True)
    restart = make_packing(workdir, binary)

    text = SETUP.format(restart=restart.name, materials=MATERIALS.format(mu=0.5), suction=SUCTION,
                        tension=TENSION, skin=0.1 * D_MEAN, dt=DT)
    for _ in range(args.repeats):
        text += RUN_DRY.format(steps=args.steps) + RUN_WET.format(steps=args.steps)
        text += "clear\n" + SETUP.format(restart=restart.name, materials=MATERIALS.format(mu=0.5), suction=SUCTION,
                                         tension=TENSION, skin=0.1 * D_MEAN, dt=DT)
    inp = workdir / "in.bench"
    inp.write_text(text)
    log = workdir / "log.bench"
    run_liggghts(inp, workdir, log, timeout_s=3000, binary=binary)

    loops = parse_loops(log)
    best = {k: min(t / n for t, n, _ in v) for k, v in loops.items()}
    pair = {k: min(p / n for _, n, p in v) for k, v in loops.items()}
    bridges = thermo_last(log, "nb")
    volume = thermo_last(log, "vw")
    print(f"binary: {binary}")
    print(f"particles: {N_SIDE**3}, steps per run: {args.steps}, repeats: {args.repeats}")
    for k in ("dry", "wet"):
        runs = ", ".join(f"{t / n * 1e3:.3f}" for t, n, _ in loops[k])
        print(f"{k}: best {best[k] * 1e3:.3f} ms/step (pair {pair[k] * 1e3:.3f} ms/step); all runs [{runs}] ms/step")
    if bridges is not None:
        print(f"wet: {bridges / 2:.0f} bridges at the end, water volume {volume:.4e} m^3")
    ratio = best["wet"] / best["dry"]
    print(f"ratio wet/dry = {ratio:.3f} (goal <= 1.15)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
