"""LIGGGHTS dump/macro parsing: exact round trip, and errors that name the file and the line."""

from __future__ import annotations

import numpy as np
import pytest

from ftmodes.io.dumps import DumpFormatError, read_dump, read_macro
from ftmodes.io.synthetic import dump_text

COLUMNS = ["c_pc[1]", "c_pc[2]", "c_pc[3]"]
ROWS = np.array([[1.5e-5, -2.25e-4, 3.0], [4.0, 5.0e-7, -6.125]])


def write(tmp_path, text, name="contacts.1.dump"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_liggghts_layout_parses_exactly(tmp_path):
    text = dump_text(1234, ROWS, COLUMNS, box=((0, 1e-3), (-1, 2), (0, 3)), boundary="ff pp ff")
    assert text.splitlines()[9].endswith(" ")  # LIGGGHTS' "%g " leaves a trailing space
    frame = read_dump(write(tmp_path, text))
    assert frame.timestep == 1234 and frame.n_rows == 2 and frame.kind == "ENTRIES"
    assert frame.columns == COLUMNS and frame.boundary == ["ff", "pp", "ff"]
    np.testing.assert_array_equal(frame.box_lo, [0, -1, 0])
    np.testing.assert_array_equal(frame.box_hi, [1e-3, 2, 3])
    # independent reference: Python's float() of every token of the text
    expected = np.array([[float(t) for t in line.split()] for line in text.splitlines()[9:]])
    np.testing.assert_array_equal(frame.vectors(COLUMNS), expected)


def test_tolerant_whitespace_and_renaming(tmp_path):
    lines = dump_text(1, ROWS, COLUMNS).split("\n")
    lines[9] = "  " + lines[9].strip().replace(" ", " \t  ")  # hand-made: tabs, runs of spaces
    lines[10] = lines[10].strip()
    frame = read_dump(write(tmp_path, "\n".join(lines)), ["a", "b", "c"])
    np.testing.assert_array_equal(frame.vectors(["a", "b", "c"]), ROWS)


def test_atoms_dump_and_empty_frame(tmp_path):
    atoms = read_dump(write(tmp_path, dump_text(5, [[1, 1e-5, 0, 0, 0]], ["id", "radius", "x", "y", "z"],
                                                kind="ATOMS", int_columns=("id",))))
    assert atoms.kind == "ATOMS" and atoms.column("radius")[0] == 1e-5
    empty = read_dump(write(tmp_path, dump_text(5, np.empty((0, 3)), COLUMNS), "e.dump"))
    assert empty.n_rows == 0 and empty.vectors(COLUMNS).shape == (0, 3)


@pytest.mark.parametrize("mutate, line, words", [
    (lambda lines: lines[:-1], 11, "truncated: the header (line 4) promises 2 rows"),  # a row missing
    (lambda lines: lines[:-1] + [lines[-1][:8]], 11, "truncated row"),  # last row cut mid-way
    (lambda lines: lines[:10] + ["1 2 x "] + lines[11:], 11, "not a number"),
    (lambda lines: lines[:10] + ["1 2 3 4 "] + lines[11:], 11, "expected 3 values, found 4"),
    (lambda lines: lines + lines[:9] + lines[9:], 12, "more data than the header's 2 rows"),
    (lambda lines: lines[:3] + ["two"] + lines[4:], 4, "must be one integer"),
    (lambda lines: lines[:5] + ["0"] + lines[6:], 6, "box bounds need 2 numbers"),
    (lambda lines: lines[:2] + ["ITEM: NUMBER OF THINGS"] + lines[3:], 3, "NUMBER OF ENTRIES"),
    (lambda lines: lines[:6], 7, "truncated header"),
    (lambda lines: lines[:10] + ["nan 1 2 "] + lines[11:], 11, "not a number"),
])
def test_malformed_dumps_name_file_and_line(tmp_path, mutate, line, words):
    lines = dump_text(7, ROWS, COLUMNS).rstrip("\n").split("\n")
    path = write(tmp_path, "\n".join(mutate(lines)) + "\n")
    with pytest.raises(DumpFormatError) as err:
        read_dump(path)
    message = str(err.value)
    assert message.startswith(f"{path}, line {line}:"), message
    assert words in message


def test_missing_file_is_named(tmp_path):
    with pytest.raises(DumpFormatError, match="missing.dump: file not found"):
        read_dump(tmp_path / "missing.dump")


def test_wrong_number_of_column_names(tmp_path):
    with pytest.raises(DumpFormatError, match=r"line 9: the header has 3 columns but 2 names"):
        read_dump(write(tmp_path, dump_text(1, ROWS, COLUMNS)), ["a", "b"])


def test_macro_round_trip_and_errors(tmp_path):
    path = tmp_path / "macro.txt"
    path.write_text("# step axial_strain q\n0 0 1.5\n10 0.001 2.25\n")
    table = read_macro(path)
    assert list(table.columns) == ["step", "axial_strain", "q"]
    np.testing.assert_array_equal(table.to_numpy(), [[0, 0, 1.5], [10, 0.001, 2.25]])
    path.write_text("# step axial_strain q\n0 0 1.5\n10 0.001\n")
    with pytest.raises(DumpFormatError, match=r"macro.txt, line 3: truncated row"):
        read_macro(path)
    path.write_text("step axial_strain q\n0 0 1.5\n")
    with pytest.raises(DumpFormatError, match=r"macro.txt, line 1: expected a header"):
        read_macro(path)


def test_a_running_shear_s_unfinished_last_row_is_left_out_on_request(tmp_path):
    path = tmp_path / "macro.partial"
    path.write_text("# step axial_strain\n100 0.001\n200 0.002\n30")  # LIGGGHTS is still writing row 3
    with pytest.raises(DumpFormatError):
        read_macro(path)
    table = read_macro(path, complete_rows_only=True)
    assert table["step"].tolist() == [100, 200] and table["axial_strain"].tolist() == [0.001, 0.002]
    path.write_text("# step axial_strain\n100 0.001\n")  # complete: nothing is left out
    assert read_macro(path, complete_rows_only=True)["step"].tolist() == [100]
    path.write_text("# step axial_strain\n10")
    with pytest.raises(DumpFormatError, match="no data rows"):
        read_macro(path, complete_rows_only=True)


def test_many_arrow_blocks_parse_exactly(tmp_path, monkeypatch):
    """A dump spread over many parser blocks (chunks) gives the same numbers as float() of each token."""
    from ftmodes.io import dumps
    monkeypatch.setattr(dumps, "ARROW_BLOCK_BYTES", 4096)
    monkeypatch.setattr(dumps, "PARSE_THREADS", 3)  # parts parsed in parallel, whatever the machine
    rng = np.random.default_rng(3)
    values = rng.normal(size=(3000, 5)) * 10.0 ** rng.integers(-12, 6, size=(3000, 5))
    names = ["id", "a", "b", "c", "d"]
    values[:, 0] = np.arange(1, 3001)
    text = dump_text(9, values, names)
    frame = read_dump(write(tmp_path, text))
    assert isinstance(frame.data["a"], list) and len(frame.data["a"]) > 10  # one piece per parsed block
    expected = np.array([[float(t) for t in line.split()] for line in text.splitlines()[9:]])
    np.testing.assert_array_equal(frame.vectors(names), expected)
    np.testing.assert_array_equal(frame.column("c"), expected[:, 3])
    out = np.ones((3000, 2))
    frame.vectors(["b", "d"], out=out, subtract=True)
    np.testing.assert_array_equal(out, 1 - expected[:, [2, 4]])


@pytest.mark.parametrize("row, words", [
    ("1 2 3 4", "expected 3 values, found 4"),  # a value where LIGGGHTS leaves the trailing field empty
    ("1 2 3 4 ", "expected 3 values, found 4"),
    ("1 2 ", "expected 3 values, found 2"),
    ("1 2 3e ", "not a number"),
    ("1 2 inf ", "non-finite value"),
])
@pytest.mark.parametrize("index", [100, 1600, 2900])  # in the first, middle and last of 3 parallel parts
def test_bad_row_in_a_large_dump(tmp_path, monkeypatch, row, words, index):
    """The fast parser rejects it (any block, any part), and the line is found."""
    from ftmodes.io import dumps
    monkeypatch.setattr(dumps, "ARROW_BLOCK_BYTES", 4096)
    monkeypatch.setattr(dumps, "PARSE_THREADS", 3)
    lines = dump_text(7, np.arange(9000.0).reshape(3000, 3), COLUMNS).rstrip("\n").split("\n")
    assert len(dumps._parts(dumps.pa.py_buffer("\n".join(lines[9:]).encode()), 3)) == 3
    lines[9 + index] = row
    path = write(tmp_path, "\n".join(lines) + "\n")
    with pytest.raises(DumpFormatError) as err:
        read_dump(path)
    assert str(err.value).startswith(f"{path}, line {10 + index}:") and words in str(err.value), str(err.value)


def test_empty_line_inside_data_is_tolerated_only_when_all_rows_are_there(tmp_path):
    lines = dump_text(7, ROWS, COLUMNS).rstrip("\n").split("\n")
    frame = read_dump(write(tmp_path, "\n".join(lines[:10] + [""] + lines[10:]) + "\n"))
    np.testing.assert_array_equal(frame.vectors(COLUMNS), ROWS)
    with pytest.raises(DumpFormatError, match=r", line 11: truncated: the header \(line 4\) promises 2"):
        read_dump(write(tmp_path, "\n".join(lines[:10] + [""]) + "\n", "short.dump"))


def test_dump_rows_reads_the_header_count(tmp_path):
    from ftmodes.io.dumps import dump_rows
    assert dump_rows(write(tmp_path, dump_text(3, ROWS, COLUMNS))) == 2
    with pytest.raises(DumpFormatError, match="line 4: the number of entries must be one integer"):
        dump_rows(write(tmp_path, dump_text(3, ROWS, COLUMNS).replace("\n2\n", "\nx\n", 1), "b.dump"))


def test_consume_gets_every_block_once(tmp_path, monkeypatch):
    from ftmodes.io import dumps
    monkeypatch.setattr(dumps, "ARROW_BLOCK_BYTES", 4096)
    monkeypatch.setattr(dumps, "PARSE_THREADS", 3)  # parts parsed in parallel, whatever the machine
    values = np.arange(6000.0).reshape(2000, 3)
    path = write(tmp_path, dump_text(7, values, COLUMNS))
    got = np.full_like(values, np.nan)
    starts = []

    def consume(start, rows):
        starts.append((start, rows.n_rows))
        got[start:start + rows.n_rows] = rows.vectors(COLUMNS)

    frame = read_dump(path, consume=consume)
    assert frame.n_rows == 2000 and not frame.data and len(starts) > 5
    starts.sort()  # parts of a large file are parsed in parallel: blocks may come in any order
    assert [s for s, _ in starts] == list(np.cumsum([0] + [n for _, n in starts[:-1]]))  # they tile the rows
    np.testing.assert_array_equal(got, values)
    # hand-edited (tabs): the fast parser gives up, then every row comes once more from the tolerant one
    text = dump_text(7, values, COLUMNS).split("\n")
    text[1500] = text[1500].replace(" ", "\t")
    starts.clear()
    got[:] = np.nan
    read_dump(write(tmp_path, "\n".join(text), "tabs.dump"), consume=consume)
    assert starts[-1] == (0, 2000) and all(n <= 2000 for _, n in starts)
    np.testing.assert_array_equal(got, values)


def test_consume_never_gets_rows_beyond_the_header(tmp_path, monkeypatch):
    from ftmodes.io import dumps
    monkeypatch.setattr(dumps, "ARROW_BLOCK_BYTES", 4096)
    monkeypatch.setattr(dumps, "PARSE_THREADS", 3)  # parts parsed in parallel, whatever the machine
    values = np.arange(6000.0).reshape(2000, 3)
    text = dump_text(7, values, COLUMNS).replace("\n2000\n", "\n1000\n", 1)  # more rows than promised
    seen = []
    with pytest.raises(DumpFormatError, match=r", line 1010: more data than the header's 1000 rows"):
        read_dump(write(tmp_path, text), consume=lambda start, rows: seen.append(start + rows.n_rows))
    assert max(seen, default=0) <= 1000
