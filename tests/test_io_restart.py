"""The structural check of LIGGGHTS restart files (ftmodes.io.restart) on a restart LIGGGHTS wrote.

tests/liggghts_inputs/in.dump_local_binary ends with `write_restart` of 27 overlapping Hertz spheres with
tangential history (so the atom records differ in length: the contact history travels with the atoms).
The whole file passes; every cut (seeded random lengths, and one byte short) is named as such, as is a
restart whose atom records do not add up; atom values that look like chunk counts do not mislead it. The layout of a restart written on several ranks (one chunk per
rank, write_restart.cpp) is rebuilt from the serial one by splitting its chunk, an empty chunk included.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest

from ftmodes.io import restart
from ftmodes.solver import run_liggghts

pytestmark = [pytest.mark.liggghts, pytest.mark.timeout(180)]

INPUT = Path(__file__).parent / "liggghts_inputs" / "in.dump_local_binary"


@pytest.fixture(scope="module")
def written(tmp_path_factory, liggghts_path) -> bytes:
    workdir = tmp_path_factory.mktemp("restart_layout")
    run_liggghts(INPUT, workdir, workdir / "log.liggghts", timeout_s=120, binary=liggghts_path,
                 variables=dict(seed=15485863, nsteps=20, every=10))
    return (workdir / "state.restart").read_bytes()


def _chunk(raw: bytes) -> tuple[int, np.ndarray]:
    """The serial restart's single atom chunk (int n, then n doubles, ending the file): its start, its doubles."""
    n = next(n for n in range(1, len(raw) // 8) if struct.unpack_from("<i", raw, len(raw) - 4 - 8 * n)[0] == n)
    start = len(raw) - 4 - 8 * n
    return start, np.frombuffer(raw, "<f8", count=n, offset=start + 4)


def _as_ranks(raw: bytes, cuts: list[int]) -> bytes:
    """``raw`` as if written on len(cuts) + 1 ranks: its atom chunk split after the records ``cuts``."""
    start, doubles = _chunk(raw)
    bounds, m = [0], 0
    lengths = []
    while m < len(doubles):
        lengths.append(int(doubles[m]))
        m += lengths[-1]
    ends = np.cumsum(lengths)
    bounds += [int(ends[c - 1]) if c else 0 for c in cuts] + [len(doubles)]
    body = b"".join(struct.pack("<i", b - a) + doubles[a:b].tobytes() for a, b in zip(bounds, bounds[1:]))
    header = bytearray(raw[:start])
    nprocs_at = header.index(struct.pack("<i", restart.NPROCS) + struct.pack("<i", 1))
    header[nprocs_at + 4:nprocs_at + 8] = struct.pack("<i", len(cuts) + 1)
    return bytes(header) + body


def _problem(tmp_path: Path, data: bytes) -> str | None:
    path = tmp_path / "ckpt.restart"
    path.write_bytes(data)
    return restart.restart_problem(path)


def test_a_whole_restart_passes_and_every_cut_is_named(written, tmp_path):
    header = restart._header(written)
    assert header[restart.NATOMS] == 27 and header[restart.NPROCS] == 1
    assert _problem(tmp_path, written) is None
    rng = np.random.default_rng(20261218)
    for size in [len(written) - 1, len(written) - 8, len(written) // 2, 200, *rng.integers(1, len(written), 20)]:
        problem = _problem(tmp_path, written[:size])
        assert problem is not None and str(tmp_path / "ckpt.restart") in problem, size


def test_atom_records_that_do_not_add_up_are_named(written, tmp_path):
    start, doubles = _chunk(written)
    first = int(doubles[0])
    # one record dropped, the chunk's count fixed: the chain holds, the header's atom count does not
    dropped = written[:start] + struct.pack("<i", len(doubles) - first) + doubles[first:].tobytes()
    assert "holding the header's 27 atoms" in _problem(tmp_path, dropped)
    # the first record's length made one longer: the chain no longer ends the file
    longer = bytearray(written)
    longer[start + 4:start + 12] = struct.pack("<d", first + 1)
    assert "cut short or damaged" in _problem(tmp_path, bytes(longer))


def test_atom_values_that_look_like_an_empty_chunk_are_read_as_values(written, tmp_path):
    # the file's last double is an atom value; 0.0 ends the file with an int 0, as an empty rank's chunk would
    # (one of the study's checkpoints does): the whole file must still pass
    assert _problem(tmp_path, written[:-8] + struct.pack("<d", 0.0)) is None


def test_the_layout_of_several_ranks_is_read(written, tmp_path):
    assert _problem(tmp_path, _as_ranks(written, [10])) is None
    assert _problem(tmp_path, _as_ranks(written, [0, 10, 27])) is None  # ranks without atoms: empty chunks
    two = _as_ranks(written, [10])
    assert _problem(tmp_path, two[:-100]) is not None
    assert _problem(tmp_path, two[:len(two) // 2]) is not None
