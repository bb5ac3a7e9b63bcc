"""Conversion throughput: LIGGGHTS dump text -> contacts.nc, in contacts per second.

    .venv/bin/python bench/bench_convert.py [--contacts 2000000] [--repeat 3] [--workdir DIR]

Writes a synthetic run (one snapshot holding N particle-particle contacts in LIGGGHTS' exact `dump local`
layout, "%g " values, plus its particle and wall dumps and a macro series), then times `convert_run` on it:
parsing every file, building the three datasets and writing them (zlib) atomically. The dump is cached in
the work directory between calls (generation is not timed). Target: >= 2e6 contacts/s.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from ftmodes.io.convert import convert_run
from ftmodes.io.synthetic import PAIR_COLUMNS, WALL_COLUMNS, synthetic_packing, write_dump, write_macro


def make_input(directory: Path, n_contacts: int) -> None:
    marker = directory / f"done.{n_contacts}"
    if marker.exists():
        return
    (directory / "snapshots").mkdir(parents=True, exist_ok=True)
    particles, pairs, walls, box = synthetic_packing(n_side=20, seed=1)
    # realistic contact rows: resample the packing's rows with jitter so every row's text differs
    rng = np.random.default_rng(2)
    rows = pairs[rng.integers(0, len(pairs), n_contacts)]
    jitter = 1 + 1e-3 * rng.standard_normal((n_contacts, rows.shape[1]))
    jitter[:, 6:9] = 1  # ids and the periodic flag stay exact
    rows = rows * jitter
    header_names = [f"c_pc[{k}]" for k in range(1, len(PAIR_COLUMNS) + 1)]
    step = 5000
    chunk = 200_000
    with open(directory / f"snapshots/contacts.{step}.dump", "w") as handle:
        handle.write(f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ENTRIES\n{n_contacts}\nITEM: BOX BOUNDS ff ff ff\n"
                     + "".join(f"{lo:g} {hi:g}\n" for lo, hi in box) + "ITEM: ENTRIES " + " ".join(header_names)
                     + "\n")
        for start in range(0, n_contacts, chunk):
            np.savetxt(handle, rows[start:start + chunk], fmt="%g", delimiter=" ", newline=" \n")
    write_dump(directory / f"snapshots/walls.{step}.dump", step, walls,
               [f"c_wc[{k}]" for k in range(1, len(WALL_COLUMNS) + 1)], box=box)
    write_dump(directory / f"snapshots/particles.{step}.dump", step, particles, ["id", "radius", "x", "y", "z"],
               kind="ATOMS", box=box, int_columns=("id",))
    index = {"snapshots": [{"target_strain": 0.3, "axial_strain": 0.3, "step": step,
                            "contacts": f"snapshots/contacts.{step}.dump", "walls": f"snapshots/walls.{step}.dump",
                            "particles": f"snapshots/particles.{step}.dump"}],
             "contact_columns": PAIR_COLUMNS, "wall_columns": WALL_COLUMNS, "moisture": "dry"}
    (directory / "snapshots.json").write_text(json.dumps(index))
    n = 100
    write_macro(directory / "macro.txt", {name: np.linspace(0, 1, n) for name in
                ["step", "time", "axial_strain", "volumetric_strain", "sigma1", "sigma2", "sigma3", "p", "q",
                 "stress_ratio", "void_ratio", "ufr", "coordination_number", "loading"]} | {"step": np.arange(n)})
    marker.touch()


def stages(shear: Path, out: Path) -> None:
    """Where the time goes: cProfile of one convert_run, the parser, the array filling and the writes."""
    import cProfile
    import pstats

    profile = cProfile.Profile()
    profile.enable()
    convert_run(shear / "macro.txt", shear / "snapshots.json", {"run_id": "bench", "moisture": "dry"},
                out / "macro.nc", out / "contacts.nc", out / "particles.nc")
    profile.disable()
    stats = pstats.Stats(profile)
    # (the parser runs in worker threads, which cProfile does not see: it is what convert_run spends
    # waiting in _stream)
    wanted = {"_stream": "parse + fill (threads)", "__setitem__": "netCDF writes", "to_netcdf": "to_netcdf total",
              "convert_run": "convert_run total"}
    for (filename, _, function), (_, _, _, cumulative, _) in sorted(stats.stats.items(), key=lambda i: -i[1][3]):
        if function in wanted and ("ftmodes" in filename or function in ("__setitem__", "to_netcdf")):
            print(f"    {wanted.pop(function):22s} {cumulative:6.2f} s")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--contacts", type=int, default=2_000_000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--workdir", default=os.path.join(tempfile.gettempdir(), "ftmodes-bench-convert"))
    parser.add_argument("--profile", action="store_true", help="also print a per-stage breakdown (cProfile)")
    args = parser.parse_args(argv)
    work = Path(args.workdir)
    shear = work / "shear"
    t0 = time.perf_counter()
    make_input(shear, args.contacts)
    print(f"input: {args.contacts} contacts, {os.path.getsize(next(shear.glob('snapshots/contacts.*'))) / 1e6:.0f} MB"
          f" of dump text (prepared in {time.perf_counter() - t0:.1f} s)")
    out = work / "out"
    out.mkdir(exist_ok=True)
    times = []
    for _ in range(args.repeat):
        load = os.getloadavg()[0]
        start, cpu = time.perf_counter(), time.process_time()
        convert_run(shear / "macro.txt", shear / "snapshots.json", {"run_id": "bench", "moisture": "dry"},
                    out / "macro.nc", out / "contacts.nc", out / "particles.nc")
        times.append((time.perf_counter() - start, time.process_time() - cpu))
        print(f"  convert_run: {times[-1][0]:.2f} s wall, {times[-1][1]:.2f} s CPU (load average before: {load:.2f})")
    if args.profile:
        stages(shear, out)
    walls = sorted(t[0] for t in times)
    rate = args.contacts / walls[0]
    print(f"contacts.nc size {os.path.getsize(out / 'contacts.nc') / 1e6:.0f} MB; load average "
          f"{os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")
    print(f"per CPU second: {args.contacts / min(t[1] for t in times):,.0f} contacts; wall rates "
          f"{args.contacts / walls[-1]:,.0f} .. {rate:,.0f} contacts/s")
    print(f"throughput: {rate:,.0f} contacts/s (best of {args.repeat}; target 2,000,000) -> "
          f"{'PASS' if rate >= 2e6 else 'BELOW TARGET'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
