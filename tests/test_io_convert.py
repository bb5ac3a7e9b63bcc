"""convert_run: a hand-made LIGGGHTS shear directory round-trips into netCDF; failures keep old files."""

from __future__ import annotations

import errno
import json
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from ftmodes.io.convert import PAIR_COLUMNS, convert_run
from ftmodes.io.dumps import DumpFormatError
from ftmodes.io.synthetic import make_shear_output

from contact_checks import PAIR_COL, assert_snapshot_matches_rows

RUN = {"run_id": "hertz-narrow-dense-wet-s20kPa-p10kPa-seed1", "moisture": "wet", "suction_kpa": 20.0,
       "seed": 1, "config": json.dumps({"shear": {"target_axial_strain": 0.1}})}


def tokens(path):
    """Every data row of a dump as Python floats (independent of pandas)."""
    lines = path.read_text().splitlines()
    return np.array([[float(t) for t in line.split()] for line in lines[9:]])


@pytest.fixture()
def converted(tmp_path):
    index = make_shear_output(tmp_path / "shear", wet=True, n_side=5)
    outs = {k: tmp_path / f"{k}.nc" for k in ("macro", "contacts", "particles")}
    convert_run(tmp_path / "shear/macro.txt", tmp_path / "shear/snapshots.json", RUN, outs["macro"],
                outs["contacts"], outs["particles"])
    return tmp_path, index, {k: xr.open_dataset(v) for k, v in outs.items()}


def test_contacts_round_trip(converted):
    root, index, ds = converted
    contacts = ds["contacts"]
    assert list(contacts["target_strain"].values) == [s["target_strain"] for s in index["snapshots"]]
    for k, snap in enumerate(index["snapshots"]):
        pair = tokens(root / "shear" / snap["contacts"])
        wall = tokens(root / "shear" / snap["walls"])
        part = contacts.isel(contact=contacts["snapshot_index"].values == k)
        assert int(contacts["contact_count"][k]) == len(pair) + len(wall)
        assert_snapshot_matches_rows(part, pair, wall)
        pp = part.isel(contact=slice(0, len(pair)))
        np.testing.assert_array_equal(pp["kind"], np.where(pair[:, PAIR_COL["delta"]] > 0, 0, 1))
        assert (pp["kind"] == 1).any()  # wet: capillary-only bridges exist and are flagged
    for name in ("branch", "force_normal", "overlap", "id_i", "kind"):
        assert contacts[name].attrs["units"] and contacts[name].attrs["description"]
    for name in ("branch", "contact_point", "force_normal", "force_tangential", "overlap", "id_i", "id_j",
                 "kind", "periodic", "snapshot_index"):
        # per-contact arrays: Blosc LZ4 with its byte shuffle in chunks of whole rows (the fast default)
        encoding = contacts[name].encoding
        assert encoding["blosc"] == {"compressor": "blosc_lz4", "shuffle": 1} and not encoding.get("zlib"), name
        assert encoding["chunksizes"][1:] == contacts[name].shape[1:]
    for name in ("contact_count", "box_lo"):
        # the per-snapshot arrays: zlib
        assert contacts[name].encoding.get("zlib") is True and contacts[name].encoding.get("shuffle"), name
    assert contacts["id_i"].dtype == np.int32 and contacts["kind"].dtype == np.int8
    assert contacts["branch"].dtype == np.float64  # lossless: no float32 rounding of the parsed values


@pytest.mark.parametrize("codec", ["zlib", "none"])
def test_other_contact_codecs_read_back_equal(converted, tmp_path, codec):
    root, index, ds = converted
    outs = [tmp_path / f"{codec}.{k}.nc" for k in ("macro", "contacts", "particles")]
    convert_run(root / "shear/macro.txt", root / "shear/snapshots.json", RUN, *outs, contact_codec=codec)
    with xr.open_dataset(outs[1]) as other:
        encoding = other["branch"].encoding
        if codec == "zlib":
            assert encoding.get("zlib") is True and encoding.get("shuffle") and not encoding.get("blosc")
        else:
            assert encoding.get("contiguous") is True and not encoding.get("zlib") and not encoding.get("blosc")
        xr.testing.assert_identical(other.load(), ds["contacts"].load())
    with pytest.raises(ValueError, match="contact_codec 'lzma'"):
        convert_run(root / "shear/macro.txt", root / "shear/snapshots.json", RUN, *outs, contact_codec="lzma")


def test_particles_and_macro_round_trip(converted):
    root, index, ds = converted
    particles, macro = ds["particles"], ds["macro"]
    for k, snap in enumerate(index["snapshots"]):
        rows = tokens(root / "shear" / snap["particles"])
        order = np.argsort(rows[:, 0])
        np.testing.assert_array_equal(particles["particle_id"], rows[order, 0])
        np.testing.assert_array_equal(particles["radius"][k], rows[order, 1])
        np.testing.assert_array_equal(particles["position"][k], rows[order, 2:5])
    lines = (root / "shear/macro.txt").read_text().splitlines()
    names = lines[0][1:].split()
    table = np.array([[float(t) for t in line.split()] for line in lines[1:]])
    for j, name in enumerate(names):
        np.testing.assert_array_equal(macro[name].values, table[:, j])
    assert macro["sigma1"].dims == ("step",) and "axial_strain" in macro.coords
    assert macro["sigma1"].attrs["units"] == "Pa"
    for d in ds.values():
        assert d.attrs["run_id"] == RUN["run_id"] and json.loads(d.attrs["config"]) == json.loads(RUN["config"])


def test_failed_conversion_keeps_existing_netcdf(converted):
    root, index, ds = converted
    for d in ds.values():
        d.close()
    before = {k: (root / f"{k}.nc").read_bytes() for k in ("macro", "contacts", "particles")}
    broken = root / "shear" / index["snapshots"][-1]["contacts"]
    lines = broken.read_text().splitlines()
    broken.write_text("\n".join(lines[:-3]) + "\n" + lines[-3][:15] + "\n")  # cut mid-row: a crashed run
    with pytest.raises(DumpFormatError) as err:
        convert_run(root / "shear/macro.txt", root / "shear/snapshots.json", RUN, root / "macro.nc",
                    root / "contacts.nc", root / "particles.nc")
    assert f"{broken}, line {len(lines) - 2}:" in str(err.value)
    for k, content in before.items():
        assert (root / f"{k}.nc").read_bytes() == content
    assert not list(root.glob(".*.tmp"))


def test_write_failure_leaves_no_partial_file(tmp_path, monkeypatch):
    from ftmodes.io import netcdf
    target = tmp_path / "x.nc"
    target.write_bytes(b"old good file")

    def explode(self, path, **kwargs):
        open(path, "wb").write(b"partial")
        raise OSError("disk full")

    monkeypatch.setattr(xr.Dataset, "to_netcdf", explode)
    with pytest.raises(OSError, match="disk full"):
        netcdf.write_atomic(xr.Dataset({"a": ("x", [1.0])}), target)
    assert target.read_bytes() == b"old good file" and list(tmp_path.iterdir()) == [target]


def test_wet_macro_requires_saturation_columns(tmp_path):
    make_shear_output(tmp_path / "shear", wet=False, n_side=4, strains=(0.0, 0.1))
    with pytest.raises(DumpFormatError, match=r"macro.txt, line 1: missing column\(s\) degree_of_saturation"):
        convert_run(tmp_path / "shear/macro.txt", tmp_path / "shear/snapshots.json", RUN, tmp_path / "m.nc",
                    tmp_path / "c.nc", tmp_path / "p.nc")
    assert not list(tmp_path.glob("*.nc"))


def test_periodic_pairs_use_minimum_image(tmp_path):
    from ftmodes.io.convert import pair_contacts
    from ftmodes.io.synthetic import write_dump
    row = np.zeros(len(PAIR_COLUMNS))
    row[0:3] = [0.95, 0.5, 0.5]  # i near the upper x face, j wrapped to the lower one
    row[3:6] = [0.05, 0.5, 0.5]
    row[8] = 1  # LIGGGHTS' periodic flag
    row[18] = 0.01
    row[12] = -1.0
    path = tmp_path / "c.dump"
    write_dump(path, 1, row[None, :], PAIR_COLUMNS, boundary="pp ff ff")
    arrays, _ = pair_contacts(path, None)
    np.testing.assert_allclose(arrays["branch"], [[0.1, 0, 0]], atol=1e-12)


def test_macro_repeated_boundary_step_kept_once_and_decreasing_step_fails(tmp_path):
    from ftmodes.io.convert import macro_dataset
    names = ["step", "axial_strain", "volumetric_strain", "sigma1", "sigma2", "sigma3", "p", "q", "stress_ratio",
             "void_ratio", "ufr", "coordination_number"]
    rows = [[0] + [0.0] * 11, [10] + [1.0] * 11, [10] + [2.0] * 11, [20] + [3.0] * 11]
    path = tmp_path / "macro.txt"
    path.write_text("# " + " ".join(names) + "\n" + "\n".join(" ".join(f"{v:g}" for v in r) for r in rows) + "\n")
    ds = macro_dataset(path, {"moisture": "dry"})
    assert ds["step"].values.tolist() == [0, 10, 20] and ds["q"].values.tolist() == [0.0, 2.0, 3.0]
    rows[3][0] = 5
    path.write_text("# " + " ".join(names) + "\n" + "\n".join(" ".join(f"{v:g}" for v in r) for r in rows) + "\n")
    with pytest.raises(DumpFormatError, match=r"macro.txt, line 5: step 5 is smaller"):
        macro_dataset(path, {"moisture": "dry"})


def test_protocol_wall_columns_without_delta(tmp_path):
    """ftmodes.protocol names wall columns cpx.. x_i.. id_i and dumps no delta: overlap from the radius."""
    from ftmodes.io.convert import wall_contacts
    from ftmodes.io.synthetic import write_dump
    names = ["cpx", "cpy", "cpz", "x_i", "y_i", "z_i", "mesh_id", "tri_id", "id_i", "fx", "fy", "fz",
             "fnx", "fny", "fnz", "ftx", "fty", "ftz"]
    row = [0.5, 0.5, 0.0, 0.5, 0.5, 0.9e-5, 2, 7, 42, 0, 0, 1e-3, 0, 0, 1e-3, 0, 0, 0]
    path = tmp_path / "w.dump"
    write_dump(path, 1, np.array([row]), [f"c_wl[{k}]" for k in range(1, 19)])
    arrays, _ = wall_contacts(path, names, (np.array([41, 42]), np.array([2e-5, 1e-5])))
    assert arrays["id_i"][0] == 42 and arrays["id_j"][0] == -3 and arrays["kind"][0] == 2
    np.testing.assert_allclose(arrays["branch"], [[0, 0, -0.9e-5]])
    np.testing.assert_allclose(arrays["overlap"], [1e-6], rtol=1e-9)


def test_conversion_in_many_parser_blocks_is_identical(converted, tmp_path, monkeypatch):
    """Rows streamed block by block into the final arrays give the same files as one block per dump."""
    from ftmodes.io import dumps
    root, index, ds = converted
    monkeypatch.setattr(dumps, "ARROW_BLOCK_BYTES", 2048)
    monkeypatch.setattr(dumps, "PARSE_THREADS", 3)
    outs = [tmp_path / f"b.{k}.nc" for k in ("macro", "contacts", "particles")]
    convert_run(root / "shear/macro.txt", root / "shear/snapshots.json", RUN, *outs)
    for out, name in zip(outs, ("macro", "contacts", "particles")):
        with xr.open_dataset(out) as blocks:
            xr.testing.assert_identical(blocks.load(), ds[name].load())


def test_a_conversion_onto_a_full_disk_names_it_and_leaves_no_file(tmp_path, small_filesystem):
    """The netCDF library reports a full disk as "NetCDF: HDF error": the conversion says it is a full disk,
    naming the file and the free space, leaves no file (nor temporary) there, and completes once space is
    freed, with the datasets of a conversion that never met a full disk."""
    make_shear_output(tmp_path / "shear", wet=True, n_side=5)
    inputs = (tmp_path / "shear/macro.txt", tmp_path / "shear/snapshots.json", RUN)
    full = small_filesystem(64 << 10)
    outs = {k: full / f"{k}.nc" for k in ("macro", "contacts", "particles")}
    with pytest.raises(OSError, match="no space left writing") as info:
        convert_run(*inputs, outs["macro"], outs["contacts"], outs["particles"])
    assert info.value.errno == errno.ENOSPC and f"bytes free on the file system of {full}" in str(info.value)
    failed = Path(info.value.filename)
    assert failed.parent == full and not failed.exists()
    assert not [p for p in full.iterdir() if p.name.startswith(".")]  # no temporary left behind
    small_filesystem.resize(full, 32 << 20)
    convert_run(*inputs, outs["macro"], outs["contacts"], outs["particles"])
    roomy = {k: tmp_path / f"{k}.nc" for k in outs}
    convert_run(*inputs, roomy["macro"], roomy["contacts"], roomy["particles"])
    for k in outs:
        with xr.open_dataset(outs[k]) as written, xr.open_dataset(roomy[k]) as reference:
            xr.testing.assert_identical(written, reference)
