"""Readers for LIGGGHTS text outputs: `dump local` / `dump custom` snapshots and the macro series.

Every reader is strict: a truncated or malformed file raises :class:`DumpFormatError` whose message names
the file and the 1-based line. The data block is parsed by pandas' C tokenizer (no Python loop over lines);
the slow diagnostic pass that locates a bad line only runs after the fast parse has failed.

A LIGGGHTS dump frame looks like::

    ITEM: TIMESTEP
    12345
    ITEM: NUMBER OF ENTRIES          (dump local)  /  ITEM: NUMBER OF ATOMS  (dump custom)
    2
    ITEM: BOX BOUNDS ff ff ff        (triclinic: "ITEM: BOX BOUNDS xy xz yz ff ff ff", 3 numbers a line)
    0 1e-3
    0 1e-3
    0 1e-3
    ITEM: ENTRIES c_pc[1] c_pc[2] ... (dump local)  /  ITEM: ATOMS id radius x y z  (dump custom)
    <one row per entry, values written with "%g " so every row ends with a space>
"""

from __future__ import annotations

import io
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

HEADER_LINES = 9  # a single-frame dump has 9 header lines before its data block


class DumpFormatError(ValueError):
    """A LIGGGHTS output file is truncated or malformed; the message names the file and the line."""


@dataclass
class DumpFrame:
    """One frame of a LIGGGHTS dump."""

    path: str
    timestep: int
    n_rows: int
    box_lo: np.ndarray  # (3,) lower bounds x, y, z
    box_hi: np.ndarray  # (3,) upper bounds
    box_tilt: np.ndarray  # (3,) xy xz yz (zeros for an orthogonal box)
    boundary: list[str]  # e.g. ["ff", "ff", "ff"] or ["pp", "pp", "pp"]
    kind: str  # "ENTRIES" (dump local) or "ATOMS" (dump custom)
    header_columns: list[str]
    table: pd.DataFrame = field(repr=False)  # float64 columns named by `columns`

    @property
    def columns(self) -> list[str]:
        return list(self.table.columns)

    def rename(self, names: list[str]) -> None:
        self.table.columns = list(names)

    def column(self, name: str) -> np.ndarray:
        return self.table[name].to_numpy()

    def vectors(self, names: list[str]) -> np.ndarray:
        """(n_rows, len(names)) array of the named columns."""
        return np.column_stack([self.table[n].to_numpy() for n in names]) if len(self.table) else \
            np.empty((0, len(names)))


def _fail(path, line: int | None, message: str) -> DumpFormatError:
    where = f"{path}" if line is None else f"{path}, line {line}"
    return DumpFormatError(f"{where}: {message}")


def _parse_header(path: str, raw: bytes) -> tuple[dict, int]:
    """Parse the 9 header lines; return (header, byte offset of the data block)."""
    offsets = [0]
    for _ in range(HEADER_LINES):
        end = raw.find(b"\n", offsets[-1])
        if end < 0:
            break
        offsets.append(end + 1)
    n_complete = len(offsets) - 1
    lines = [raw[offsets[k]:offsets[k + 1]].decode("ascii", "replace").strip() for k in range(n_complete)]
    if n_complete < HEADER_LINES:
        # the header itself is cut short
        last = raw[offsets[-1]:].decode("ascii", "replace").strip()
        if last:
            lines.append(last)
        raise _fail(path, len(lines) + (0 if last else 1),
                    f"truncated header: expected {HEADER_LINES} header lines (ITEM: TIMESTEP ... ITEM: "
                    f"ENTRIES/ATOMS), the file ends after {len(lines)}")

    def expect(index: int, prefix: str) -> str:
        if not lines[index].startswith(prefix):
            raise _fail(path, index + 1, f"expected '{prefix}...', found '{lines[index][:80]}'")
        return lines[index][len(prefix):].strip()

    def integer(index: int, what: str) -> int:
        try:
            return int(lines[index].split()[0]) if len(lines[index].split()) == 1 else int("x")
        except ValueError:
            raise _fail(path, index + 1, f"{what} must be one integer, found '{lines[index][:80]}'") from None

    expect(0, "ITEM: TIMESTEP")
    timestep = integer(1, "the timestep")
    count_kind = expect(2, "ITEM: NUMBER OF")
    if count_kind not in ("ENTRIES", "ATOMS"):
        raise _fail(path, 3, f"expected 'ITEM: NUMBER OF ENTRIES' or 'ITEM: NUMBER OF ATOMS', found "
                             f"'{lines[2][:80]}'")
    n_rows = integer(3, f"the number of {count_kind.lower()}")
    if n_rows < 0:
        raise _fail(path, 4, f"negative number of {count_kind.lower()} ({n_rows})")
    bounds = expect(4, "ITEM: BOX BOUNDS").split()
    triclinic = bounds[:3] == ["xy", "xz", "yz"]
    boundary = bounds[3:] if triclinic else bounds
    box = []
    for index in (5, 6, 7):
        try:
            values = [float(v) for v in lines[index].split()]
        except ValueError:
            values = []
        if len(values) != (3 if triclinic else 2):
            raise _fail(path, index + 1, f"box bounds need {3 if triclinic else 2} numbers, found "
                                         f"'{lines[index][:80]}'")
        box.append(values)
    box = np.array(box)
    kind = expect(8, "ITEM: ")
    label, _, names = kind.partition(" ")
    if label != count_kind:
        raise _fail(path, 9, f"expected 'ITEM: {count_kind} <columns>', found '{lines[8][:80]}'")
    columns = names.split()
    if not columns:
        raise _fail(path, 9, "no column names after 'ITEM: " + label + "'")
    header = dict(timestep=timestep, n_rows=n_rows, box_lo=box[:, 0].copy(), box_hi=box[:, 1].copy(),
                  box_tilt=box[:, 2].copy() if triclinic else np.zeros(3), boundary=boundary, kind=label,
                  header_columns=columns)
    return header, offsets[HEADER_LINES]


def _is_blank(block: bytes) -> bool:
    # strip() of a 500 MB block costs half a second: only small blocks can be blank
    return len(block) < 65536 and not block.strip()


def _read_block_fast(block: bytes, n_columns: int) -> pd.DataFrame | None:
    """Parse a data block written by LIGGGHTS ("%g " single-space separated, trailing space).

    Returns None when the block is not in that exact layout (the caller then uses the tolerant parser).
    """
    if _is_blank(block):
        return pd.DataFrame(np.empty((0, n_columns)))
    try:
        # low_memory=False: one pass, no chunk concatenation (a third of the time on large dumps)
        table = pd.read_csv(io.BytesIO(block), sep=" ", header=None, dtype=np.float64, engine="c",
                            low_memory=False)
    except (ValueError, pd.errors.ParserError):
        return None
    if table.shape[1] == n_columns + 1:  # the trailing space gives one empty column
        last = table.columns[-1]
        return table.drop(columns=last) if table[last].isna().all() else None
    if table.shape[1] == n_columns:
        return table
    return None


def _read_block(block: bytes) -> pd.DataFrame:
    """Tolerant parse (any whitespace) of a data block; raises on a bad token or a ragged row."""
    return pd.read_csv(io.BytesIO(block), sep=r"\s+", header=None, dtype=np.float64, engine="c",
                       low_memory=False)


def _parse_block(block: bytes, n_columns: int) -> pd.DataFrame | None:
    """Fast LIGGGHTS-layout parse, else the tolerant one; None if neither gives n_columns numbers a row."""
    values = _read_block_fast(block, n_columns)
    if values is not None:
        return values
    try:
        values = _read_block(block)
    except (ValueError, pd.errors.ParserError):
        return None
    if values.shape[1] != n_columns:
        return None
    return values


def _diagnose(path: str, block: bytes, first_line: int, n_columns: int, n_rows: int) -> DumpFormatError:
    """Locate the first bad line of a data block (only called after the fast parse failed)."""
    lines = pd.Series(block.decode("ascii", "replace").split("\n"))
    if len(lines) and lines.iloc[-1] == "":
        lines = lines.iloc[:-1]
    tokens = lines.str.split()
    counts = tokens.str.len()
    numbers = pd.to_numeric(tokens.explode(), errors="coerce")
    bad_token = numbers.isna().groupby(level=0).any() & (counts > 0)
    wrong_count = counts != n_columns
    bad = np.flatnonzero((wrong_count | bad_token).to_numpy())
    if bad.size:
        index = int(bad[0])
        text = lines.iloc[index].strip()
        line = first_line + index
        if index >= n_rows:
            return _fail(path, line, f"more data than the header's {n_rows} rows (a second frame or junk: "
                                     f"'{text[:60]}'); one frame per file is expected")
        if counts.iloc[index] == 0:
            return _fail(path, line, "empty line inside the data block")
        if wrong_count.iloc[index]:
            what = "truncated row" if index == len(lines) - 1 else "malformed row"
            return _fail(path, line, f"{what}: expected {n_columns} values, found {counts.iloc[index]} "
                                     f"('{text[:80]}')")
        return _fail(path, line, f"malformed row: a value is not a number ('{text[:80]}')")
    return _fail(path, first_line, "the data block could not be parsed")


def _check_finite(path, block, values, first_line, n_columns, n_rows) -> None:
    """Short rows come back NaN-padded from pandas: name them as such, else report the nan/inf."""
    if all(np.isfinite(values[c].to_numpy()).all() for c in values.columns):
        return
    finite = np.isfinite(values.to_numpy())
    error = _diagnose(path, block, first_line, n_columns, n_rows)
    if "could not be parsed" not in str(error):
        raise error
    row = int(np.flatnonzero(~finite.all(axis=1))[0])
    raise _fail(path, first_line + row, "non-finite value (nan/inf) in the data")


def read_dump(path: str | os.PathLike, columns: list[str] | None = None) -> DumpFrame:
    """Read one frame of a LIGGGHTS `dump local` or `dump custom` text file.

    ``columns`` renames the header's columns (e.g. ``c_pc[1] ...`` -> ``x_i ...``); its length must match.
    Raises :class:`DumpFormatError` (file + line) for a truncated/malformed file or non-finite values.
    """
    path = str(path)
    try:
        raw = Path(path).read_bytes()
    except FileNotFoundError:
        raise DumpFormatError(f"{path}: file not found") from None
    header, start = _parse_header(path, raw)
    n_columns = len(header["header_columns"])
    if columns is not None and len(columns) != n_columns:
        raise _fail(path, HEADER_LINES, f"the header has {n_columns} columns but {len(columns)} names were "
                                        f"given ({' '.join(columns)})")
    block = raw[start:]
    first_line = HEADER_LINES + 1
    values = _parse_block(block, n_columns)
    if values is None:
        raise _diagnose(path, block, first_line, n_columns, header["n_rows"])
    n_rows = header["n_rows"]
    _check_finite(path, block, values, first_line, n_columns, n_rows)  # short rows first: they name the line
    if values.shape[0] != n_rows:
        if values.shape[0] < n_rows:
            raise _fail(path, first_line + values.shape[0],
                        f"truncated: the header (line 4) promises {n_rows} rows, the file ends after "
                        f"{values.shape[0]}")
        raise _diagnose(path, block, first_line, n_columns, n_rows)
    values.columns = list(columns or header["header_columns"])
    return DumpFrame(path=path, table=values, **header)


def read_macro(path: str | os.PathLike) -> pd.DataFrame:
    """Read the shear macro series: first line ``# col1 col2 ...``, then whitespace separated rows."""
    path = str(path)
    try:
        with open(path, encoding="ascii", errors="replace") as handle:
            first = handle.readline()
    except FileNotFoundError:
        raise DumpFormatError(f"{path}: file not found") from None
    if not first.startswith("#") or not first[1:].split():
        raise _fail(path, 1, f"expected a header '# col1 col2 ...', found '{first.strip()[:80]}'")
    names = first[1:].split()
    raw = Path(path).read_bytes()
    block = raw[raw.find(b"\n") + 1:] if b"\n" in raw else b""
    values = _parse_block(block, len(names)) if not _is_blank(block) else pd.DataFrame(np.empty((0, len(names))))
    if values is None:
        lines = block.count(b"\n") + (0 if block.endswith(b"\n") else 1)
        raise _diagnose(path, block, 2, len(names), lines)
    if values.shape[0] == 0:
        raise _fail(path, 2, "no data rows after the header")
    _check_finite(path, block, values, 2, len(names), values.shape[0])
    values.columns = names
    return values
