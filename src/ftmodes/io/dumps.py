"""Readers for LIGGGHTS text outputs: `dump local` / `dump custom` snapshots and the macro series.

``read_dump``/``read_header`` hand a ``.bin`` file to the binary `dump local` reader
(:mod:`ftmodes.io.binary_dump`); everything below is about the text layout.

Every reader is strict: a truncated or malformed file raises :class:`DumpFormatError` whose message names
the file and the 1-based line. The data block is parsed by Apache Arrow's CSV reader (no Python loop over
lines) straight from a memory map of the file, block by block: a caller can take each block of rows as it
comes (``read_dump(..., consume=...)``) and write it into its final arrays, so the parsed text never has to
be held as a whole. A block that Arrow does not accept in LIGGGHTS' exact layout sends the whole file to
pandas' whitespace-tolerant C parser, and the slow diagnostic pass that locates a bad line only runs after
both have failed.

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

import dataclasses
import io
import os
import threading
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor, wait
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.csv as pa_csv

from ftmodes.io import binary_dump  # (it imports DumpFrame from here lazily: no import cycle)

HEADER_LINES = 9  # a single-frame dump has 9 header lines before its data block
# a large data block is cut at line ends into this many parts, parsed by as many threads (Arrow releases the
# GIL); each part knows its first row from a count of the line ends before it
PARSE_THREADS = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
# Arrow parses the text in blocks of this size (one batch of rows each); 4 MB blocks stay in cache and were
# measured faster than 1 or 16 MB ones
ARROW_BLOCK_BYTES = 1 << 22


class DumpFormatError(ValueError):
    """A LIGGGHTS output file is truncated or malformed; the message names the file and the line."""


def _chunks(values) -> list[np.ndarray]:
    """The pieces of a column (a list of arrays, one per parsed block, or one array), without copying."""
    if isinstance(values, list):
        return [piece for piece in values if len(piece)]
    return [np.asarray(values, dtype=np.float64)]


def _to_numpy(values) -> np.ndarray:
    pieces = _chunks(values)
    if len(pieces) == 1:
        return pieces[0]
    return np.concatenate(pieces) if pieces else np.empty(0)


@dataclass
class DumpFrame:
    """One frame of a LIGGGHTS dump (or one block of its rows); float64 columns, read-only from Arrow."""

    path: str
    timestep: int
    n_rows: int
    box_lo: np.ndarray  # (3,) lower bounds x, y, z
    box_hi: np.ndarray  # (3,) upper bounds
    box_tilt: np.ndarray  # (3,) xy xz yz (zeros for an orthogonal box)
    boundary: list[str]  # e.g. ["ff", "ff", "ff"] or ["pp", "pp", "pp"]
    kind: str  # "ENTRIES" (dump local) or "ATOMS" (dump custom)
    header_columns: list[str]
    names: list[str]  # column names (header_columns, or the names given to read_dump)
    # column name -> float64 values: one array, or a list of arrays (one per parsed block). Empty for a
    # header-only frame (read_header, or read_dump with consume)
    data: dict = field(default_factory=dict, repr=False)

    @property
    def columns(self) -> list[str]:
        return list(self.names)

    @property
    def table(self) -> pd.DataFrame:
        """The columns as a DataFrame (built on demand; copies)."""
        return pd.DataFrame({name: self.column(name) for name in self.names})

    def rename(self, names: list[str]) -> None:
        if self.data:
            self.data = {new: self.data[old] for new, old in zip(names, self.names)}
        self.names = list(names)

    def column(self, name: str) -> np.ndarray:
        return _to_numpy(self.data[name])

    def vectors(self, names: list[str], out: np.ndarray | None = None, subtract: bool = False) -> np.ndarray:
        """(n_rows, len(names)) array of the named columns, filled piece by piece (one copy, no temporaries).

        ``out``: fill (or with ``subtract`` decrease) this array in place instead of a new one.
        """
        if out is None:
            out = np.zeros((self.n_rows, len(names))) if subtract else np.empty((self.n_rows, len(names)))
        for j, name in enumerate(names):
            start = 0
            for piece in _chunks(self.data[name]):
                target = out[start:start + len(piece), j]
                if subtract:
                    target -= piece
                else:
                    target[...] = piece
                start += len(piece)
        return out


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


def _is_blank(block) -> bool:
    # strip() of a 500 MB block costs half a second: only small blocks can be blank
    return len(block) < 65536 and not bytes(block).strip()


class _NotFastLayout(Exception):
    """The block is not in LIGGGHTS' exact layout (or is bad): take the tolerant, diagnosing path."""


def _arrow_options(block: pa.Buffer, n_columns: int, use_threads: bool = True):
    """Arrow CSV options for LIGGGHTS' layout: single spaces; each row ends with one space (`dump local` /
    `dump custom`) or with its last value (the macro series), as the first line shows.

    The empty field after a trailing space is typed null, so a value there fails; "" elsewhere (a doubled
    space, an empty line) comes back null and is rejected by the caller.
    """
    first_line = block[:min(len(block), 1 << 16)].to_pybytes().split(b"\n", 1)[0].rstrip(b"\r")
    trailing = first_line.endswith(b" ")
    names = [f"c{k}" for k in range(n_columns + trailing)]
    types = {name: pa.float64() for name in names[:n_columns]}
    if trailing:
        types[names[-1]] = pa.null()
    return dict(
        read_options=pa_csv.ReadOptions(column_names=names, use_threads=use_threads,
                                        block_size=ARROW_BLOCK_BYTES),
        parse_options=pa_csv.ParseOptions(delimiter=" ", quote_char=False, double_quote=False,
                                          escape_char=False, newlines_in_values=False, ignore_empty_lines=False),
        convert_options=pa_csv.ConvertOptions(column_types=types, null_values=[""], check_utf8=False,
                                              strings_can_be_null=False))


def _arrow_batches(block: pa.Buffer, n_columns: int, options: dict | None = None) -> Iterator[list[np.ndarray]]:
    """The block's rows in LIGGGHTS' layout, one list of float64 columns per parsed block of text.

    Raises _NotFastLayout at the first block Arrow rejects or that holds a null (see _arrow_options).
    """
    try:
        reader = pa_csv.open_csv(pa.BufferReader(block), **(options or _arrow_options(block, n_columns)))
    except (pa.ArrowException, ValueError):
        raise _NotFastLayout from None
    while True:
        try:
            batch = reader.read_next_batch()
        except StopIteration:
            return
        except (pa.ArrowException, ValueError):
            raise _NotFastLayout from None
        columns = [batch.column(k) for k in range(n_columns)]
        if any(column.null_count for column in columns):
            raise _NotFastLayout
        yield [column.to_numpy(zero_copy_only=True) for column in columns]


def _read_block_arrow(block: pa.Buffer, n_columns: int) -> list | None:
    """The whole block in LIGGGHTS' layout as columns (lists of per-block arrays), or None if not in it."""
    columns: list[list[np.ndarray]] = [[] for _ in range(n_columns)]
    try:
        for batch in _arrow_batches(block, n_columns):
            for pieces, values in zip(columns, batch):
                pieces.append(values)
    except _NotFastLayout:
        return None
    return columns


def _read_block(block: bytes) -> pd.DataFrame:
    """Tolerant parse (any whitespace) of a data block; raises on a bad token or a ragged row."""
    return pd.read_csv(io.BytesIO(block), sep=r"\s+", header=None, dtype=np.float64, engine="c",
                       low_memory=False)


def _parse_block(block: pa.Buffer, n_columns: int) -> list | None:
    """Fast LIGGGHTS-layout parse, else the tolerant one; None if neither gives n_columns numbers a row."""
    if _is_blank(block):
        return [np.empty(0) for _ in range(n_columns)]
    columns = _read_block_arrow(block, n_columns)
    if columns is not None:
        return columns
    try:
        values = _read_block(block.to_pybytes())
    except (ValueError, pd.errors.ParserError):
        return None
    if values.shape[1] != n_columns:
        return None
    return [values[c].to_numpy() for c in values.columns]


def _diagnose(path: str, block, first_line: int, n_columns: int, n_rows: int) -> DumpFormatError:
    """Locate the first bad line of a data block (only called after the fast parse failed)."""
    if isinstance(block, pa.Buffer):
        block = block.to_pybytes()
    lines = pd.Series(block.decode("ascii", "replace").split("\n"))
    if len(lines) and lines.iloc[-1] == "":
        lines = lines.iloc[:-1]
    tokens = lines.str.split()
    counts = tokens.str.len()
    numbers = pd.to_numeric(tokens.explode(), errors="coerce")
    bad_token = numbers.isna().groupby(level=0).any() & (counts > 0)
    wrong_count = counts != n_columns
    beyond = np.arange(len(lines)) >= n_rows  # well-formed rows after the promised ones count too
    bad = np.flatnonzero((wrong_count | bad_token).to_numpy() | beyond)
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


def _n_rows(columns: list) -> int:
    return sum(len(piece) for piece in _chunks(columns[0])) if columns else 0


def _all_finite(columns: list) -> bool:
    return all(np.isfinite(piece).all() for column in columns for piece in _chunks(column))


def _check_finite(path, block, columns, first_line, n_columns, n_rows) -> None:
    """Short rows come back NaN-padded from pandas: name them as such, else report the nan/inf."""
    if _all_finite(columns):
        return
    error = _diagnose(path, block, first_line, n_columns, n_rows)
    if "could not be parsed" not in str(error):
        raise error
    finite = np.column_stack([np.isfinite(_to_numpy(column)) for column in columns])
    row = int(np.flatnonzero(~finite.all(axis=1))[0])
    raise _fail(path, first_line + row, "non-finite value (nan/inf) in the data")


def _read_all(path: str, block: pa.Buffer, first_line: int, n_columns: int, n_rows: int) -> list:
    """The whole data block, checked: every row has n_columns finite numbers and there are n_rows rows."""
    values = _parse_block(block, n_columns)
    if values is None:
        raise _diagnose(path, block, first_line, n_columns, n_rows)
    _check_finite(path, block, values, first_line, n_columns, n_rows)  # short rows first: they name the line
    found = _n_rows(values)
    if found < n_rows:
        raise _fail(path, first_line + found,
                    f"truncated: the header (line 4) promises {n_rows} rows, the file ends after {found}")
    if found > n_rows:
        raise _diagnose(path, block, first_line, n_columns, n_rows)
    return values


def _count_newlines(block: pa.Buffer) -> int:
    data = np.frombuffer(block, dtype=np.uint8)
    step = 1 << 22  # in cache-sized pieces: no block-sized temporary
    return sum(int(np.count_nonzero(data[k:k + step] == 10)) for k in range(0, len(data), step))


def _parts(block: pa.Buffer, n_parts: int) -> list[pa.Buffer]:
    """The block cut just after line ends into about n_parts equal parts (one if it is small)."""
    size = len(block)
    if n_parts < 2 or size < 4 * ARROW_BLOCK_BYTES:
        return [block]
    cuts = [0]
    for k in range(1, n_parts):
        at = max(k * size // n_parts, cuts[-1])
        newline = block[at:min(size, at + (1 << 16))].to_pybytes().find(b"\n")
        if newline >= 0 and at + newline + 1 < size:
            cuts.append(at + newline + 1)
    cuts.append(size)
    return [block[a:b] for a, b in zip(cuts, cuts[1:]) if b > a]


def _stream(block: pa.Buffer, n_columns: int, n_rows: int, deliver: Callable[[int, list], None]) -> int:
    """Parse the block in LIGGGHTS' layout part by part in parallel, delivering each parsed block of rows.

    Returns the number of rows; raises _NotFastLayout (the caller takes the tolerant path) at anything
    unexpected: a block Arrow rejects, a null, a non-finite value, more rows than ``n_rows``.
    """
    parts = _parts(block, PARSE_THREADS)
    options = _arrow_options(block, n_columns, use_threads=len(parts) == 1)
    stop = threading.Event()

    def run(part: pa.Buffer, first_row: int, expected: int | None) -> int:
        try:
            found = 0
            for batch in _arrow_batches(part, n_columns, options):
                if stop.is_set():
                    return found
                rows = len(batch[0])
                if first_row + found + rows > n_rows or not _all_finite(batch):
                    raise _NotFastLayout
                deliver(first_row + found, batch)
                found += rows
            if expected is not None and found != expected:  # a part's rows are its line ends
                raise _NotFastLayout
            return found
        except BaseException:
            stop.set()  # the other parts stop at their next block
            raise

    if len(parts) == 1:
        return run(block, 0, None)
    with ThreadPoolExecutor(len(parts)) as pool:
        # the first part starts at row 0: parse it while another thread counts the line ends that place the rest
        counting = [pool.submit(_count_newlines, part) for part in parts[:-1]]
        futures = [pool.submit(run, parts[0], 0, None)]
        counts = [future.result() for future in counting]
        firsts = np.concatenate([[0], np.cumsum(counts)]).astype(int).tolist()
        futures += [pool.submit(run, part, first, count)
                    for part, first, count in zip(parts[1:], firsts[1:], counts[1:] + [None])]
        wait(futures)
    errors = [future.exception() for future in futures if future.exception() is not None]
    if errors:  # a consumer's own error first: it is the real one
        raise next((e for e in errors if not isinstance(e, _NotFastLayout)), errors[0])
    if futures[0].result() != counts[0]:  # the first part ran without knowing its line ends: check them now
        raise _NotFastLayout
    return firsts[-1] + futures[-1].result()


def _map(path: str) -> pa.Buffer:
    """The whole file as a zero-copy Arrow buffer over a read-only memory map."""
    try:
        with pa.memory_map(path, "r") as mapped:
            return mapped.read_buffer()
    except FileNotFoundError:
        raise DumpFormatError(f"{path}: file not found") from None


def _head(raw: pa.Buffer) -> bytes:
    """Enough leading bytes of the file to hold its header lines."""
    size = 1 << 16
    while True:
        head = raw[:min(size, len(raw))].to_pybytes()
        if head.count(b"\n") >= HEADER_LINES or size >= len(raw):
            return head
        size *= 4


def _open(path: str, columns: list[str] | None) -> tuple[DumpFrame, pa.Buffer]:
    raw = _map(path)
    header, start = _parse_header(path, _head(raw))
    n_columns = len(header["header_columns"])
    if columns is not None and len(columns) != n_columns:
        raise _fail(path, HEADER_LINES, f"the header has {n_columns} columns but {len(columns)} names were "
                                        f"given ({' '.join(columns)})")
    return DumpFrame(path=path, names=list(columns or header["header_columns"]), **header), raw[start:]


def read_header(path: str | os.PathLike, columns: list[str] | None = None) -> DumpFrame:
    """The header of a dump as a frame without data (``n_rows`` is what the header promises).

    A ``.bin`` file is a binary `dump local` snapshot (ftmodes.io.binary_dump).
    """
    if binary_dump.is_binary(path):
        return binary_dump.read_header(path, columns)
    return _open(str(path), columns)[0]


def dump_rows(path: str | os.PathLike) -> int:
    """The number of rows a dump's header promises (reads only the header; read_dump checks it holds)."""
    return read_header(path).n_rows


def read_dump(path: str | os.PathLike, columns: list[str] | None = None,
              consume: Callable[[int, DumpFrame], None] | None = None) -> DumpFrame:
    """Read one frame of a LIGGGHTS `dump local` or `dump custom` text file.

    ``columns`` renames the header's columns (e.g. ``c_pc[1] ...`` -> ``x_i ...``); its length must match.
    Raises :class:`DumpFormatError` (file + line) for a truncated/malformed file or non-finite values.

    ``consume(first_row, rows)``: called with each block of rows as it is parsed (``rows`` is a DumpFrame
    of that block, valid during the call), possibly from several threads at once for disjoint row ranges,
    never for rows beyond those the header promises; the returned frame then holds no data. After a block
    that is not in LIGGGHTS' layout, it is called once more with all rows (``first_row`` 0) from the
    tolerant parser. If read_dump raises, the rows consumed so far are not to be used.

    A ``.bin`` file is read as a binary `dump local` snapshot (ftmodes.io.binary_dump), same contract.
    """
    if binary_dump.is_binary(path):
        return binary_dump.read_dump(path, columns, consume)
    path = str(path)
    frame, block = _open(path, columns)
    n_columns, n_rows, first_line = len(frame.names), frame.n_rows, HEADER_LINES + 1
    collected: list[tuple[int, list]] = []  # (first row, columns) when no consumer is given

    def deliver(start: int, values: list) -> None:
        if consume is None:
            collected.append((start, values))
        else:
            rows = sum(len(piece) for piece in _chunks(values[0]))
            consume(start, dataclasses.replace(frame, n_rows=rows, data=dict(zip(frame.names, values))))

    try:
        if _is_blank(block):
            raise _NotFastLayout  # no rows (or a header that promises some: the full path says so)
        found = _stream(block, n_columns, n_rows, deliver)
        if found < n_rows:
            raise _fail(path, first_line + found,
                        f"truncated: the header (line 4) promises {n_rows} rows, the file ends after {found}")
    except _NotFastLayout:  # the full path names the bad line, or parses a tolerable layout
        collected.clear()
        values = _read_all(path, block, first_line, n_columns, n_rows)
        if n_rows or consume is None:
            deliver(0, values)
    if consume is None:
        collected.sort(key=lambda item: item[0])
        frame.data = {name: [piece for _, values in collected for piece in _chunks(values[k])]
                      for k, name in enumerate(frame.names)}
    return frame


def read_macro(path: str | os.PathLike, complete_rows_only: bool = False) -> pd.DataFrame:
    """Read the shear macro series: first line ``# col1 col2 ...``, then whitespace separated rows.

    ``complete_rows_only``: leave out a last row without its newline (a running shear's ``macro.partial``
    may end in one that LIGGGHTS is still writing); otherwise such a row is read, or fails, like any other."""
    path = str(path)
    raw = _map(path)
    if complete_rows_only and raw.size and raw[raw.size - 1:].to_pybytes() != b"\n":
        last_newline = raw.to_pybytes().rfind(b"\n")
        raw = raw[:last_newline + 1] if last_newline >= 0 else raw[:0]
    head = _head(raw)
    first = head.split(b"\n", 1)[0].decode("ascii", "replace")
    if not first.startswith("#") or not first[1:].split():
        raise _fail(path, 1, f"expected a header '# col1 col2 ...', found '{first.strip()[:80]}'")
    names = first[1:].split()
    newline = head.find(b"\n")
    block = raw[newline + 1:] if newline >= 0 else pa.py_buffer(b"")
    values = _parse_block(block, len(names))
    if values is None:
        text = block.to_pybytes()
        lines = text.count(b"\n") + (0 if text.endswith(b"\n") else 1)
        raise _diagnose(path, text, 2, len(names), lines)
    if _n_rows(values) == 0:
        raise _fail(path, 2, "no data rows after the header")
    _check_finite(path, block, values, 2, len(names), _n_rows(values))
    return pd.DataFrame({name: _to_numpy(column) for name, column in zip(names, values)})
