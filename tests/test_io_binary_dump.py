"""Binary `dump local` snapshots (.bin, patch 0005): exact round trip into netCDF, errors naming the file."""

from __future__ import annotations

import json
import struct

import numpy as np
import pytest
import xarray as xr

from ftmodes.io.binary_dump import dump_bytes
from ftmodes.io.convert import convert_run
from ftmodes.io.dumps import DumpFormatError, read_dump, read_header
from ftmodes.io.synthetic import make_shear_output

from contact_checks import assert_snapshot_matches_rows

pytestmark = pytest.mark.timeout(120)

COLUMNS = ["c_pc[1]", "c_pc[2]", "c_pc[3]"]
RUN = {"run_id": "hertz-narrow-dense-dry-p10kPa-seed1", "moisture": "dry", "seed": 1}


def decode(path) -> tuple[int, np.ndarray]:
    """(timestep, rows) of a serial, orthogonal-box binary snapshot, decoded with struct from the documented
    layout (independent of ftmodes.io.binary_dump)."""
    raw = path.read_bytes()
    magic_length, = struct.unpack_from("<q", raw, 0)
    assert magic_length == -9 and raw[8:17] == b"DUMPLOCAL"
    endian, revision, timestep, n_rows, triclinic = struct.unpack_from("<iiqqi", raw, 17)
    assert (endian, revision, triclinic) == (1, 1, 0)
    at = 17 + 28 + 24 + 48  # ... boundary int32[6], box float64[6]
    n_columns, n_chars = struct.unpack_from("<ii", raw, at)
    at += 8 + n_chars
    n_chunks, n_values = struct.unpack_from("<ii", raw, at)
    assert n_chunks == 1 and n_values == n_rows * n_columns
    values = np.frombuffer(raw, "<f8", count=n_values, offset=at + 8).reshape(n_rows, n_columns)
    assert at + 8 + 8 * n_values == len(raw)
    return timestep, values


def write(tmp_path, data: bytes, name="contacts.1.bin"):
    path = tmp_path / name
    path.write_bytes(data)
    return path


@pytest.mark.parametrize("chunks", [1, 3])
def test_reader_round_trip_exact(tmp_path, chunks):
    rng = np.random.default_rng(1)
    rows = rng.standard_normal((20000, 3)) * np.array([1e-5, 1e-300, 1e300])  # a few blocks, extreme doubles
    path = write(tmp_path, dump_bytes(42, rows, COLUMNS, box=((0, 1e-3), (-1, 1), (2, 3)), boundary="pp ff fs",
                                      chunks=chunks))
    frame = read_dump(path)
    assert (frame.timestep, frame.n_rows, frame.kind) == (42, 20000, "ENTRIES")
    assert frame.boundary == ["pp", "ff", "fs"] and frame.header_columns == COLUMNS
    np.testing.assert_array_equal(frame.box_lo, [0, -1, 2])
    np.testing.assert_array_equal(frame.box_hi, [1e-3, 1, 3])
    np.testing.assert_array_equal(frame.vectors(COLUMNS), rows)
    streamed = np.full_like(rows, np.nan)
    read_dump(path, ["a", "b", "c"], consume=lambda start, block: block.vectors(
        ["a", "b", "c"], out=streamed[start:start + block.n_rows]))
    np.testing.assert_array_equal(streamed, rows)
    assert read_header(path).n_rows == 20000


def test_reader_triclinic_and_empty(tmp_path):
    frame = read_dump(write(tmp_path, dump_bytes(3, np.empty((0, 3)), COLUMNS, tilt=(0.1, 0.2, 0.3))))
    assert frame.n_rows == 0 and len(frame.column("c_pc[1]")) == 0
    np.testing.assert_array_equal(frame.box_tilt, [0.1, 0.2, 0.3])


def test_convert_binary_run_is_exact(tmp_path):
    """A hand-made binary run -> netCDF: every value as the binary file holds it (no rounding anywhere)."""
    index = make_shear_output(tmp_path / "shear", binary=True, n_side=5, strains=(0.0, 0.05))
    outs = {k: tmp_path / f"{k}.nc" for k in ("macro", "contacts", "particles")}
    convert_run(tmp_path / "shear/macro.txt", tmp_path / "shear/snapshots.json", RUN, outs["macro"],
                outs["contacts"], outs["particles"])
    with xr.open_dataset(outs["contacts"]) as contacts:
        assert contacts["branch"].encoding["blosc"] == {"compressor": "blosc_lz4", "shuffle": 1}
        for k, snap in enumerate(index["snapshots"]):
            step, pair = decode(tmp_path / "shear" / snap["contacts"])
            _, wall = decode(tmp_path / "shear" / snap["walls"])
            assert int(contacts["dump_step"][k]) == step == snap["step"]
            part = contacts.isel(contact=contacts["snapshot_index"].values == k)
            assert_snapshot_matches_rows(part, pair, wall)
        assert contacts["branch"].dtype == np.float64


def test_binary_and_text_runs_convert_alike(tmp_path):
    """Same packing as "%g" text and as binary: the same netCDF up to the text's 6 digits."""
    for kind in ("text", "bin"):
        make_shear_output(tmp_path / kind / "shear", binary=kind == "bin", n_side=4, strains=(0.0, 0.05))
        convert_run(tmp_path / kind / "shear/macro.txt", tmp_path / kind / "shear/snapshots.json", RUN,
                    *(tmp_path / kind / f"{k}.nc" for k in ("macro", "contacts", "particles")))
    with xr.open_dataset(tmp_path / "text/contacts.nc") as text, \
            xr.open_dataset(tmp_path / "bin/contacts.nc") as binary:
        for name in ("snapshot_index", "kind", "id_i", "id_j", "contact_count"):
            np.testing.assert_array_equal(text[name], binary[name])
        for name in ("contact_point", "force_normal", "force_tangential", "overlap"):
            np.testing.assert_allclose(text[name], binary[name], rtol=1e-5, atol=0)


def test_truncated_binary_names_file_and_sizes(tmp_path):
    rows = np.arange(60.0).reshape(20, 3)
    good = dump_bytes(7, rows, COLUMNS)
    path = write(tmp_path, good[:-12])  # a crashed writer: the last row is incomplete
    with pytest.raises(DumpFormatError) as err:
        read_dump(path)
    assert str(err.value) == (f"{path}: truncated: expected 20 rows x 3 columns of float64 (480 bytes of data), "
                              f"the file ({len(good) - 12} bytes) ends after 19 complete rows")
    with pytest.raises(DumpFormatError, match=f"^{path}: truncated header: the fixed header"):
        read_header(write(tmp_path, good[:50]))
    with pytest.raises(DumpFormatError, match=f"^{path}: truncated header: the column labels"):
        read_header(write(tmp_path, good[:130]))


@pytest.mark.parametrize("damage, message", [
    (lambda b: b"\x00" * 8 + b[8:], "not a LIGGGHTS dump local binary file"),
    (lambda b: b"ITEM: TIMESTEP\n7\n" + b[:20], "holds a text dump (starts with 'ITEM:')"),
    (lambda b: b[:17] + struct.pack(">i", 1) + b[21:], "written in the other byte order"),
    (lambda b: b[:21] + struct.pack("<i", 2) + b[25:], "layout revision 2"),
    (lambda b: b + b"\x00" * 8, "8 bytes after the snapshot's data"),
    (lambda b: b[:33] + struct.pack("<q", 21) + b[41:], "the header promises 21 rows, its chunks hold 20"),
])
def test_malformed_binary_says_what(tmp_path, damage, message):
    path = write(tmp_path, damage(dump_bytes(7, np.arange(60.0).reshape(20, 3), COLUMNS)))
    with pytest.raises(DumpFormatError, match=f"^{path}: .*"):
        read_dump(path)
    with pytest.raises(DumpFormatError) as err:
        read_dump(path)
    assert message in str(err.value)


def test_binary_nonfinite_and_column_count(tmp_path):
    rows = np.arange(60.0).reshape(20, 3)
    rows[12, 1] = np.nan
    path = write(tmp_path, dump_bytes(7, rows, COLUMNS))
    with pytest.raises(DumpFormatError, match=r"row 13, column c_pc\[2\]: non-finite value \(nan\)"):
        read_dump(path, consume=lambda *_: None)
    with pytest.raises(DumpFormatError, match=r"row 13, column c_pc\[2\]"):
        read_dump(path)
    with pytest.raises(DumpFormatError, match="the header has 3 columns but 2 names were given"):
        read_dump(path, ["a", "b"])
    with pytest.raises(DumpFormatError, match="file not found"):
        read_dump(tmp_path / "missing.bin")


def test_failed_binary_conversion_keeps_existing_netcdf(tmp_path):
    index = make_shear_output(tmp_path / "shear", binary=True, n_side=4, strains=(0.0, 0.05))
    outs = [tmp_path / f"{k}.nc" for k in ("macro", "contacts", "particles")]
    convert_run(tmp_path / "shear/macro.txt", tmp_path / "shear/snapshots.json", RUN, *outs)
    before = [p.read_bytes() for p in outs]
    broken = tmp_path / "shear" / index["snapshots"][-1]["walls"]
    broken.write_bytes(broken.read_bytes()[:-100])
    with pytest.raises(DumpFormatError, match=f"^{broken}: truncated: expected"):
        convert_run(tmp_path / "shear/macro.txt", tmp_path / "shear/snapshots.json", RUN, *outs)
    assert [p.read_bytes() for p in outs] == before
    assert not list(tmp_path.glob(".*.tmp"))
    assert json.loads((tmp_path / "shear/snapshots.json").read_text())["snapshots"][0]["contacts"].endswith(".bin")
