"""Conversion throughput: LIGGGHTS dumps (text and binary) -> contacts.nc, in contacts per second.

    .venv/bin/python bench/bench_convert.py [--contacts 2000000] [--repeat 3] [--workdir DIR] [--profile]
                                            [--formats text,binary] [--codec blosc_lz4|zlib|none]

Writes a synthetic run (one snapshot holding N particle-particle contacts, plus its particle and wall dumps
and a macro series) in each format: "text" = LIGGGHTS' exact `dump local` text layout ("%g " values),
"binary" = the `.bin` layout of our dump_local.cpp patch (full float64, ftmodes.io.binary_dump), same rows.
Then times `convert_run` on each: reading every file, building the three datasets and writing them
atomically with the given contact codec (as convert_run does), and prints both rates and their ratio. The
inputs are cached in the work directory between calls (generation is not timed). Target: >= 2e6 contacts/s.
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

from ftmodes.io.binary_dump import write_binary_dump
from ftmodes.io.convert import CONTACT_CODECS, convert_run
from ftmodes.io.synthetic import PAIR_COLUMNS, WALL_COLUMNS, synthetic_packing, write_dump, write_macro

FORMATS = ("text", "binary")


def make_input(directory: Path, n_contacts: int, fmt: str = "text") -> None:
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
    wall_names = [f"c_wc[{k}]" for k in range(1, len(WALL_COLUMNS) + 1)]
    step = 5000
    chunk = 200_000
    suffix = "bin" if fmt == "binary" else "dump"
    for stale in directory.glob("snapshots/*"):
        stale.unlink()
    if fmt == "binary":
        write_binary_dump(directory / f"snapshots/contacts.{step}.bin", step, rows, header_names, box=box)
        write_binary_dump(directory / f"snapshots/walls.{step}.bin", step, walls, wall_names, box=box)
    else:
        _write_text_contacts(directory / f"snapshots/contacts.{step}.dump", step, rows, header_names, box, chunk)
        write_dump(directory / f"snapshots/walls.{step}.dump", step, walls, wall_names, box=box)
    write_dump(directory / f"snapshots/particles.{step}.dump", step, particles, ["id", "radius", "x", "y", "z"],
               kind="ATOMS", box=box, int_columns=("id",))
    index = {"snapshots": [{"target_strain": 0.3, "axial_strain": 0.3, "step": step,
                            "contacts": f"snapshots/contacts.{step}.{suffix}",
                            "walls": f"snapshots/walls.{step}.{suffix}",
                            "particles": f"snapshots/particles.{step}.dump"}],
             "contact_columns": PAIR_COLUMNS, "wall_columns": WALL_COLUMNS, "moisture": "dry"}
    (directory / "snapshots.json").write_text(json.dumps(index))
    n = 100
    write_macro(directory / "macro.txt", {name: np.linspace(0, 1, n) for name in
                ["step", "time", "axial_strain", "volumetric_strain", "sigma1", "sigma2", "sigma3", "p", "q",
                 "stress_ratio", "void_ratio", "ufr", "coordination_number", "loading"]} | {"step": np.arange(n)})
    for old in directory.glob("done.*"):
        old.unlink()
    marker.touch()


def _write_text_contacts(path: Path, step: int, rows: np.ndarray, header_names: list[str], box, chunk: int):
    n_contacts = len(rows)
    with open(path, "w") as handle:
        handle.write(f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ENTRIES\n{n_contacts}\nITEM: BOX BOUNDS ff ff ff\n"
                     + "".join(f"{lo:g} {hi:g}\n" for lo, hi in box) + "ITEM: ENTRIES " + " ".join(header_names)
                     + "\n")
        for start in range(0, n_contacts, chunk):
            np.savetxt(handle, rows[start:start + chunk], fmt="%g", delimiter=" ", newline=" \n")


def phases(shear: Path, out: Path, n_contacts: int, zlib_reference: bool, fmt: str, codec: str) -> None:
    """Where the time goes: each phase of convert_run alone, wall and CPU of this process (all threads).

    read only = the contact dump read with the rows dropped (text: Arrow's CSV reader, the floor of any
    conversion built on it; binary: readinto + the finite check); read + fill = the per-contact arrays filled
    from the blocks; Dataset building is contacts_dataset minus that; then the writes.
    """
    from ftmodes.io import dumps
    from ftmodes.io.convert import (CONTACT_FAST, CONTACT_LARGE, PAIR_COLUMNS, contacts_dataset, macro_dataset,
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

    if fmt == "text":
        threads = dumps.PARSE_THREADS
        timed(f"parse only ({threads} threads)", lambda: dumps.read_dump(pair, PAIR_COLUMNS, consume=lambda *_: None))
        dumps.PARSE_THREADS = 1
        try:
            timed("parse only (1 thread)", lambda: dumps.read_dump(pair, PAIR_COLUMNS, consume=lambda *_: None))
        finally:
            dumps.PARSE_THREADS = threads
    else:
        timed("read only (binary blocks, finite check)",
              lambda: dumps.read_dump(pair, PAIR_COLUMNS, consume=lambda *_: None))
    timed("read + fill the per-contact arrays (pairs + walls)",
          lambda: (pair_contacts(pair, index.get("contact_columns")), wall_contacts(walls, index.get("wall_columns"))))
    contacts = timed("contacts_dataset (read + fill + Dataset building)",
                     lambda: contacts_dataset(index, shear, run))
    others = timed("macro_dataset + particles_dataset",
                   lambda: (macro_dataset(shear / "macro.txt", run), particles_dataset(index, shear, run)))
    codecs = {"blosc_lz4": dict(fast=CONTACT_FAST), "none": dict(uncompressed=CONTACT_LARGE), "zlib": {}}
    timed(f"write contacts.nc ({codec}, as convert_run)",
          lambda: write_atomic(contacts, out / "phase.contacts.nc", **codecs[codec]))
    if zlib_reference and codec != "zlib":
        timed("write contacts.nc, zlib 1 + shuffle on every array",
              lambda: write_atomic(contacts, out / "phase.contacts.nc"))
    timed("write macro.nc + particles.nc", lambda: [write_atomic(ds, out / f"phase.{k}.nc")
                                                    for k, ds in zip(("macro", "particles"), others)])
    (out / "phase.contacts.nc").unlink(missing_ok=True)


def bench_format(work: Path, fmt: str, args) -> float:
    """Time convert_run on the synthetic run in ``fmt``; the best wall rate in contacts/s."""
    shear = work / ("shear" if fmt == "text" else "shear-bin")
    t0 = time.perf_counter()
    make_input(shear, args.contacts, fmt)
    dump = next(shear.glob("snapshots/contacts.*"))
    print(f"[{fmt}] input: {args.contacts} contacts, {os.path.getsize(dump) / 1e6:.0f} MB contact dump {dump.name}"
          f" (prepared in {time.perf_counter() - t0:.1f} s); contact codec {args.codec}")
    out = work / f"out-{fmt}"
    out.mkdir(exist_ok=True)
    times = []
    for _ in range(args.repeat):
        # a first conversion, as in the workflow: replacing the last round's ~200 MB files (freeing their
        # blocks) is not part of it
        for name in ("macro.nc", "contacts.nc", "particles.nc"):
            (out / name).unlink(missing_ok=True)
        load = os.getloadavg()[0]
        start, cpu = time.perf_counter(), time.process_time()
        convert_run(shear / "macro.txt", shear / "snapshots.json", {"run_id": "bench", "moisture": "dry"},
                    out / "macro.nc", out / "contacts.nc", out / "particles.nc", contact_codec=args.codec)
        times.append((time.perf_counter() - start, time.process_time() - cpu))
        print(f"  convert_run: {times[-1][0]:.2f} s wall, {times[-1][1]:.2f} s CPU (load average before: {load:.2f})")
    if args.profile:
        print(f"  phases (load average before: {os.getloadavg()[0]:.2f}):")
        phases(shear, out, args.contacts, args.zlib_reference, fmt, args.codec)
    walls = sorted(t[0] for t in times)
    rate = args.contacts / walls[0]
    print(f"  contacts.nc size {os.path.getsize(out / 'contacts.nc') / 1e6:.0f} MB; load average "
          f"{os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")
    print(f"  per CPU second: {args.contacts / min(t[1] for t in times):,.0f} contacts; wall rates "
          f"{args.contacts / walls[-1]:,.0f} .. {rate:,.0f} contacts/s")
    print(f"[{fmt}] throughput: {rate:,.0f} contacts/s (best of {args.repeat}; target 2,000,000) -> "
          f"{'PASS' if rate >= 2e6 else 'BELOW TARGET'}")
    return rate


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--contacts", type=int, default=2_000_000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--workdir", default=os.path.join(tempfile.gettempdir(), "ftmodes-bench-convert"))
    parser.add_argument("--formats", default=",".join(FORMATS), help="comma-separated: text, binary")
    parser.add_argument("--codec", default="blosc_lz4", choices=CONTACT_CODECS,
                        help="filter of contacts.nc's per-contact arrays (convert_run's contact_codec)")
    parser.add_argument("--profile", action="store_true", help="also time each phase alone (read, fill, "
                                                                 "Dataset building, writes)")
    parser.add_argument("--zlib-reference", action="store_true",
                        help="with --profile: also time contacts.nc with zlib on every array (slow)")
    args = parser.parse_args(argv)
    formats = [f for f in args.formats.split(",") if f]
    unknown = set(formats) - set(FORMATS)
    if unknown:
        parser.error(f"unknown format(s) {', '.join(sorted(unknown))}")
    work = Path(args.workdir)
    rates = {fmt: bench_format(work, fmt, args) for fmt in formats}
    if {"text", "binary"} <= set(rates):
        print(f"binary / text: {rates['binary'] / rates['text']:.1f}x "
              f"({rates['binary']:,.0f} vs {rates['text']:,.0f} contacts/s, codec {args.codec})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
