"""Conversion throughput: LIGGGHTS dump text -> contacts.nc, in contacts per second.

    .venv/bin/python bench/bench_convert.py [--contacts 2000000] [--repeat 3] [--workdir DIR] [--profile]

Writes a synthetic run (one snapshot holding N particle-particle contacts in LIGGGHTS' exact `dump local`
layout, "%g " values, plus its particle and wall dumps and a macro series), then times `convert_run` on it:
parsing every file, building the three datasets and writing them atomically (as convert_run does). The dump is cached in
the work directory between calls (generation is not timed). Target: >= 2e6 contacts/s.
"""

from __future__ import annotations

import argparse
import json
import os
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


def phases(shear: Path, out: Path, n_contacts: int, zlib_reference: bool) -> None:
    """Where the time goes: each phase of convert_run alone, wall and CPU of this process (all threads).

    parse only = Arrow's CSV reader on the contact dump with the rows dropped (the floor of any conversion
    built on it); parse + fill = the per-contact arrays filled from the parsed blocks; Dataset building is
    contacts_dataset minus that; then the writes.
    """
    from ftmodes.io import dumps
    from ftmodes.io.convert import (CONTACT_UNCOMPRESSED, PAIR_COLUMNS, contacts_dataset, macro_dataset,
                                    pair_contacts, particles_dataset, read_snapshot_index, wall_contacts)
    from ftmodes.io.netcdf import write_atomic

    run = {"run_id": "bench", "moisture": "dry"}
    index = read_snapshot_index(shear / "snapshots.json")
    snap = index["snapshots"][0]
    pair, walls = shear / snap["contacts"], shear / snap["walls"]

    def timed(label, work):
        start, cpu = time.perf_counter(), time.process_time()
        result = work()
        wall, used = time.perf_counter() - start, time.process_time() - cpu
        print(f"    {label:58s} {wall:6.2f} s wall {used:6.2f} s CPU  {n_contacts / wall:>12,.0f} contacts/s")
        return result

    threads = dumps.PARSE_THREADS
    timed(f"parse only ({threads} threads)", lambda: dumps.read_dump(pair, PAIR_COLUMNS, consume=lambda *_: None))
    dumps.PARSE_THREADS = 1
    try:
        timed("parse only (1 thread)", lambda: dumps.read_dump(pair, PAIR_COLUMNS, consume=lambda *_: None))
    finally:
        dumps.PARSE_THREADS = threads
    timed("parse + fill the per-contact arrays (pairs + walls)",
          lambda: (pair_contacts(pair, index.get("contact_columns")), wall_contacts(walls, index.get("wall_columns"))))
    contacts = timed("contacts_dataset (parse + fill + Dataset building)",
                     lambda: contacts_dataset(index, shear, run))
    others = timed("macro_dataset + particles_dataset",
                   lambda: (macro_dataset(shear / "macro.txt", run), particles_dataset(index, shear, run)))
    timed("write contacts.nc (as convert_run)",
          lambda: write_atomic(contacts, out / "phase.contacts.nc", uncompressed=CONTACT_UNCOMPRESSED))
    if zlib_reference:
        timed("write contacts.nc, zlib 1 + shuffle on every array",
              lambda: write_atomic(contacts, out / "phase.contacts.nc"))
    timed("write macro.nc + particles.nc", lambda: [write_atomic(ds, out / f"phase.{k}.nc")
                                                    for k, ds in zip(("macro", "particles"), others)])
    (out / "phase.contacts.nc").unlink(missing_ok=True)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--contacts", type=int, default=2_000_000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--workdir", default=os.path.join(tempfile.gettempdir(), "ftmodes-bench-convert"))
    parser.add_argument("--profile", action="store_true", help="also time each phase alone (parse, fill, "
                                                                 "Dataset building, writes)")
    parser.add_argument("--zlib-reference", action="store_true",
                        help="with --profile: also time contacts.nc with zlib on every array (slow)")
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
        print(f"  phases (load average before: {os.getloadavg()[0]:.2f}):")
        phases(shear, out, args.contacts, args.zlib_reference)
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
