"""A structural check that a LIGGGHTS 3.8.0 restart file is whole (write_restart.cpp, single-file form).

LIGGGHTS does not check its ``fwrite`` calls: on a full disk ``write_restart`` leaves a short file and the
input script goes on (the checkpoint's small state file is still written). Reading such a file back stops
with "Did not assign all atoms correctly", or worse reads garbage. The file's end is provable from its own
layout, in the machine's byte order::

    header       (int flag, value) pairs: char values as int n + char[n], bigint as int64, ends with flag -1;
                 it holds NPROCS (flag 7, the number of atom chunks) and NATOMS (flag 23)
    ...          groups, type arrays, force field, fixes (variable layouts, not parsed here)
    NPROCS times:
        int32        n                     doubles in this chunk
        float64[n]   atom records          each: its own length (as a double), x y z, tag (int64 bits), ...

The chunks end the file, so they are found from its end: a chunk is an int32 ``n`` exactly ``8 n`` bytes
before the end of the next one, whose records chain (each starts with its length) to exactly ``n`` doubles.
A file is whole when NPROCS such chunks end it and hold NATOMS records with NATOMS distinct tags: a cut or
a hole anywhere in the atoms breaks the chain, a cut in the header loses NATOMS.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

# write_restart.cpp's header flags (enum VERSION, SMALLINT, ...) and how each value is stored
_CHAR_FLAGS = {0, 4, 22}  # VERSION, UNITS, ATOM_STYLE
_BIGINT_FLAGS = {5, 23, 25, 28, 31, 34}  # NTIMESTEP, NATOMS, NBONDS, NANGLES, NDIHEDRALS, NIMPROPERS
_DOUBLE_FLAGS = set(range(37, 52))  # BOXLO_0 .. YZ
NPROCS, NATOMS, ATOM_STYLE = 7, 23, 22
# the smallest atom record: length, x, y, z, tag, type, mask, image (atom_vec*.cpp pack_restart)
_MIN_RECORD = 8


def _header(data: bytes) -> dict[int, object]:
    """The header's values by flag, up to NATOMS (the atom-style settings after ATOM_STYLE are empty for
    the granular/sphere style this project uses; a hybrid style is refused)."""
    values, pos = {}, 0
    while True:
        (flag,) = struct.unpack_from("<i", data, pos)
        pos += 4
        if flag in _CHAR_FLAGS:
            (n,) = struct.unpack_from("<i", data, pos)
            if not 0 < n < 256:
                raise ValueError(f"header flag {flag}: string length {n}")
            values[flag] = data[pos + 4:pos + 4 + n].rstrip(b"\0").decode("ascii", "replace")
            pos += 4 + n
            if flag == ATOM_STYLE and values[flag] == "hybrid":
                raise ValueError("atom_style hybrid is not supported by this check")
        elif flag in _BIGINT_FLAGS:
            (values[flag],) = struct.unpack_from("<q", data, pos)
            pos += 8
        elif flag in _DOUBLE_FLAGS:
            (values[flag],) = struct.unpack_from("<d", data, pos)
            pos += 8
        elif 0 <= flag < 37:
            (values[flag],) = struct.unpack_from("<i", data, pos)
            pos += 4
        else:
            raise ValueError(f"unknown header flag {flag} at byte {pos - 4}")
        if flag == NATOMS:
            values["end"] = pos
            return values


def _chunk_records(doubles: np.ndarray) -> list[int] | None:
    """The tags of a chunk's atom records if they chain to exactly its length, else None."""
    tags, m, n = [], 0, len(doubles)
    bits = doubles.view("<i8")
    while m < n:
        length = doubles[m]
        if not (_MIN_RECORD <= length <= n - m) or length != int(length):
            return None
        tags.append(int(bits[m + 4]))
        m += int(length)
    return tags


def _chunk_candidates(data: np.ndarray, start: int, end: int):
    """Each chunk that can end at byte ``end`` (its start, its tags), searched at or after byte ``start``: an
    empty one (a rank without atoms) first, then those whose records chain to exactly their count."""
    if end - 4 >= start and data[end - 4:end].view("<i4")[0] == 0:
        yield end - 4, []
    for shift in range(4):
        first = start + shift
        ints = data[first:first + 4 * ((end - 4 - first) // 4)].view("<i4").astype(np.int64)
        # the int at byte first + 4 j is the chunk's count n when it sits 4 + 8 n bytes before the end
        hits = np.nonzero((ints > 0) & (8 * ints + 4 * np.arange(len(ints)) == end - 4 - first))[0]
        for hit in hits:
            begin = first + 4 * int(hit)
            tags = _chunk_records(np.frombuffer(data[begin + 4:end].tobytes(), dtype="<f8"))
            if tags is not None:
                yield begin, tags


def _atom_tags(data: np.ndarray, start: int, end: int, chunks: int, natoms: int) -> list[int] | None:
    """The tags of ``chunks`` chunks that end at byte ``end`` and hold ``natoms`` atoms, or None. A value
    inside the atom data can look like an empty chunk or a count: each reading is tried in turn."""
    if chunks == 0:
        return [] if natoms == 0 else None
    for begin, tags in _chunk_candidates(data, start, end):
        if len(tags) > natoms:
            continue
        rest = _atom_tags(data, start, begin, chunks - 1, natoms - len(tags))
        if rest is not None:
            return rest + tags
    return None


def restart_problem(path: str | Path) -> str | None:
    """Why the restart file ``path`` is not whole (a sentence naming the file), or None if it is."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as err:
        return f"{path}: unreadable ({err})"
    try:
        header = _header(raw)
    except (struct.error, ValueError) as err:
        return f"{path}: header unreadable ({err}; {len(raw)} bytes)"
    natoms, nprocs = int(header[NATOMS]), int(header.get(NPROCS, 1))
    data = np.frombuffer(raw, dtype=np.uint8)
    tags = _atom_tags(data, header["end"], len(raw), nprocs, natoms)
    if tags is None:
        return (f"{path}: its end is not {nprocs} atom chunk(s) holding the header's {natoms} atoms "
                f"({len(raw)} bytes): the file is cut short or damaged")
    if len(set(tags)) != natoms:
        return f"{path}: {natoms} atom records but {len(set(tags))} distinct atom ids"
    return None
