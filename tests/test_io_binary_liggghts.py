"""LIGGGHTS' binary `dump local` (patch 0005) against its text output of the same contacts.

tests/liggghts_inputs/in.dump_local_binary: 27 overlapping dry Hertz spheres, a few steps, then
`write_dump all local` of `compute pair/gran/local pos id force force_normal force_tangential delta
contactPoint` (the shear snapshot's compute) as "%g" text, as .bin and as "%.17g" text, plus a periodic
`dump local` into per-step .bin files. The binary values must be the doubles themselves (equal to the
"%.17g" text, which round-trips a double exactly) and agree with the "%g" text to its 6 digits.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ftmodes.io.dumps import read_dump
from ftmodes.solver import run_liggghts

pytestmark = [pytest.mark.liggghts, pytest.mark.timeout(180)]

INPUT = Path(__file__).parent / "liggghts_inputs" / "in.dump_local_binary"
NSTEPS, EVERY = 20, 10


@pytest.fixture(scope="module")
def dumps(tmp_path_factory, liggghts_path):
    workdir = tmp_path_factory.mktemp("dump_local_binary")
    run_liggghts(INPUT, workdir, workdir / "log.liggghts", timeout_s=120, binary=liggghts_path,
                 variables=dict(seed=15485863, nsteps=NSTEPS, every=EVERY))
    return workdir


def test_binary_equals_the_doubles_and_the_text(dumps):
    binary, text, exact = (read_dump(dumps / name) for name in ("contacts.bin", "contacts.dump", "contacts17.dump"))
    assert binary.n_rows == text.n_rows == exact.n_rows > 20  # most neighbour pairs still overlap
    assert binary.timestep == text.timestep == NSTEPS
    assert binary.header_columns == text.header_columns == [f"c_cl[{k}]" for k in range(1, 23)]
    assert binary.boundary == text.boundary == ["ff", "ff", "ff"] and binary.kind == "ENTRIES"
    np.testing.assert_array_equal(binary.box_lo, exact.box_lo)
    np.testing.assert_array_equal(binary.box_hi, exact.box_hi)
    values = binary.vectors(binary.names)
    np.testing.assert_array_equal(values, exact.vectors(exact.names))  # binary: exact float64
    np.testing.assert_allclose(values, text.vectors(text.names), rtol=1e-5, atol=0)  # "%g": 6 digits
    assert np.abs(values[:, 15:18]).max() > 0  # tangential history has built up: not a trivial snapshot


def test_periodic_binary_dump_writes_one_file_per_step(dumps):
    frames = [read_dump(dumps / f"pairs.{step}.bin") for step in range(0, NSTEPS + 1, EVERY)]
    assert [f.timestep for f in frames] == list(range(0, NSTEPS + 1, EVERY))
    assert all(f.n_rows > 0 and len(f.columns) == 22 for f in frames)
    np.testing.assert_array_equal(frames[-1].vectors(frames[-1].names),
                                  read_dump(dumps / "contacts.bin").vectors(frames[-1].names))
