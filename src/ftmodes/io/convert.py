"""LIGGGHTS shear output of one run -> ``macro.nc``, ``contacts.nc``, ``particles.nc`` (see docs/analysis.md).

Column layouts (LIGGGHTS' fixed order of ``compute pair/gran/local pos id force force_normal
force_tangential delta contactPoint``; the names come from ``snapshots.json``):

- particle-particle (``contact_columns``): ``x_i y_i z_i x_j y_j z_j id_i id_j periodic fx fy fz fnx fny fnz
  ftx fty ftz delta cpx cpy cpz``. ``force`` is the force on particle i, ``delta`` = r_i + r_j - |x_j - x_i|
  (negative: gap of a capillary-only bridge), ``contactPoint`` = (x_i r_j + x_j r_i)/(r_i + r_j).
- particle-wall (``wall_columns``, ``compute wall/gran/local pos id force force_normal force_tangential
  delta``): ``x_c y_c z_c x_p y_p z_p mesh_id element_id id_p fx fy fz fnx fny fnz ftx fty ftz delta``
  (contact point on the wall, particle centre, mesh and element ids, particle id, force on the particle,
  overlap = r - |x_p - x_c|). A ``wall_columns`` list spelled with the particle-particle names (x_i ...
  periodic ...) is understood positionally, as LIGGGHTS writes the same slots.
"""

from __future__ import annotations

import contextlib
import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from ftmodes.io.dumps import DumpFormatError, read_dump, read_header, read_macro
from ftmodes.io.netcdf import run_attributes, write_atomic

PAIR_COLUMNS = ["x_i", "y_i", "z_i", "x_j", "y_j", "z_j", "id_i", "id_j", "periodic", "fx", "fy", "fz",
                "fnx", "fny", "fnz", "ftx", "fty", "ftz", "delta", "cpx", "cpy", "cpz"]
WALL_COLUMNS = ["x_c", "y_c", "z_c", "x_p", "y_p", "z_p", "mesh_id", "element_id", "id_p", "fx", "fy", "fz",
                "fnx", "fny", "fnz", "ftx", "fty", "ftz", "delta"]
# the wall compute fills the pair compute's slots: same position, different meaning
WALL_FROM_PAIR_NAMES = dict(zip(PAIR_COLUMNS[:19], WALL_COLUMNS))
# names used by ftmodes.protocol (contact point "cp", particle "i")
WALL_ALIASES = {"cpx": "x_c", "cpy": "y_c", "cpz": "z_c", "x_i": "x_p", "y_i": "y_p", "z_i": "z_p",
                "tri_id": "element_id", "id_i": "id_p"}

KIND_CONTACT, KIND_BRIDGE, KIND_WALL = 0, 1, 2
KIND_MEANINGS = "particle_particle_contact capillary_only_bridge particle_wall_contact"

MACRO_REQUIRED = ["axial_strain", "volumetric_strain", "sigma1", "sigma2", "sigma3", "p", "q", "stress_ratio",
                  "void_ratio", "ufr", "coordination_number"]
MACRO_WET = ["degree_of_saturation", "n_bridges"]
MACRO_META = {
    "step": ("1", "LIGGGHTS time step number"),
    "time": ("s", "simulated time"),
    "axial_strain": ("1", "axial (z) strain, compression positive"),
    "volumetric_strain": ("1", "volumetric strain, compression positive"),
    "sigma1": ("Pa", "axial (z) wall stress, compression positive"),
    "sigma2": ("Pa", "lateral (y) wall stress, compression positive"),
    "sigma3": ("Pa", "lateral (x) wall stress, compression positive"),
    "p": ("Pa", "mean stress (sigma1 + sigma2 + sigma3)/3"),
    "q": ("Pa", "deviatoric stress sigma1 - sigma3"),
    "stress_ratio": ("1", "q/p"),
    "void_ratio": ("1", "void ratio e = V_voids / V_solids"),
    "ufr": ("1", "unbalanced force ratio (mean unbalanced force / mean contact force)"),
    "coordination_number": ("1", "mean number of interactions per particle"),
    "loading": ("1", "1 while the axial walls move, 0 while paused (UFR beyond its bound)"),
    "sigma2_interval_mean": ("Pa", "lateral (y) wall stress averaged over the last check interval (what the "
                                   "lateral-stress rate rule judges)"),
    "sigma3_interval_mean": ("Pa", "lateral (x) wall stress averaged over the last check interval"),
    "degree_of_saturation": ("1", "degree of saturation S_r (water volume / void volume)"),
    "n_bridges": ("1", "number of capillary bridges"),
    "max_overlap": ("m", "largest particle-particle overlap (shears whose time step rests on it)"),
}
COMPONENT = ["x", "y", "z"]


def _attrs(units: str, description: str, **extra) -> dict[str, Any]:
    return {"units": units, "description": description, **extra}


# -------------------------------------------------------------------------------------------- macro


def macro_dataset(path: str | os.PathLike, run: dict[str, Any] | None = None) -> xr.Dataset:
    """The macro series as a Dataset with dimension ``step`` (``axial_strain`` also a coordinate)."""
    table = read_macro(path)
    wet = (run or {}).get("moisture") == "wet"
    required = ["step", *MACRO_REQUIRED, *(MACRO_WET if wet else [])]
    missing = [name for name in required if name not in table.columns]
    if missing:
        raise DumpFormatError(f"{path}, line 1: missing column(s) {', '.join(missing)} "
                              f"(header: {' '.join(table.columns)})")
    steps = table["step"].to_numpy()
    if np.any(np.diff(steps) < 0):
        bad = int(np.flatnonzero(np.diff(steps) < 0)[0]) + 1
        raise DumpFormatError(f"{path}, line {bad + 2}: step {steps[bad]:g} is smaller than the previous one")
    # consecutive LIGGGHTS runs print their boundary step twice: keep its last row
    repeated = np.append(np.diff(steps) == 0, False)
    table = table[~repeated].reset_index(drop=True)
    steps = table["step"].to_numpy()
    data_vars = {}
    for name in table.columns:
        if name == "step":
            continue
        units, description = MACRO_META.get(name, ("1", f"LIGGGHTS output column '{name}'"))
        data_vars[name] = ("step", table[name].to_numpy(), _attrs(units, description))
    ds = xr.Dataset(data_vars, coords={"step": ("step", steps.astype(np.int64), _attrs(*MACRO_META["step"]))})
    ds = ds.set_coords("axial_strain")
    ds.attrs.update(run_attributes(run))
    ds.attrs["source"] = str(path)
    ds.attrs["repeated_steps_dropped"] = int(repeated.sum())
    return ds


# ----------------------------------------------------------------------------------------- snapshots


def read_snapshot_index(path: str | os.PathLike) -> dict[str, Any]:
    path = Path(path)
    try:
        index = json.loads(path.read_text())
    except FileNotFoundError:
        raise DumpFormatError(f"{path}: file not found") from None
    except json.JSONDecodeError as err:
        raise DumpFormatError(f"{path}, line {err.lineno}: not valid JSON ({err.msg})") from None
    snapshots = index.get("snapshots")
    if not isinstance(snapshots, list) or not snapshots:
        raise DumpFormatError(f"{path}: no 'snapshots' list")
    for k, snap in enumerate(snapshots):
        for key in ("target_strain", "axial_strain", "step", "contacts", "particles"):
            if key not in snap:
                raise DumpFormatError(f"{path}: snapshots[{k}] lacks '{key}'")
    index["snapshots"] = sorted(snapshots, key=lambda s: s["step"])
    return index


def _named(frame, required: list[str], what: str) -> None:
    missing = [c for c in required if c not in frame.columns]
    if missing:
        raise DumpFormatError(f"{frame.path}, line 9: {what} dump lacks column(s) {', '.join(missing)} "
                              f"(columns: {' '.join(frame.columns)})")


def _minimum_image(branch: np.ndarray, periodic: np.ndarray, frame) -> np.ndarray:
    """LIGGGHTS writes remapped (wrapped) positions: undo the wrap for pairs across a periodic boundary."""
    flagged = periodic > 0.5
    if not flagged.any():
        return branch
    lengths = frame.box_hi - frame.box_lo
    for dim, bound in enumerate(frame.boundary[:3]):
        if bound.startswith("p"):
            column = branch[flagged, dim]
            branch[flagged, dim] = column - lengths[dim] * np.round(column / lengths[dim])
    return branch


def _split_force(force: np.ndarray, branch: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Normal/tangential parts of the force along the branch (as LIGGGHTS computes force_normal)."""
    unit = branch / np.linalg.norm(branch, axis=1, keepdims=True)
    normal = np.einsum("ij,ij->i", force, unit)[:, None] * unit
    return normal, force - normal


CONTACT_DTYPES = {"snapshot_index": np.int32, "kind": np.int8, "id_i": np.int32, "id_j": np.int32,
                  "periodic": np.int8}
CONTACT_VECTORS = ["branch", "contact_point", "force_normal", "force_tangential"]
CONTACT_VARIABLES = ["snapshot_index", "kind", "id_i", "id_j", *CONTACT_VECTORS, "overlap", "periodic"]
# the large per-contact arrays of contacts.nc: Blosc LZ4 + shuffle by default (netcdf.FAST_COMPRESSION).
# zlib level 1 + shuffle saves ~20 % on them for ~5 s CPU per 2e6 contacts, several times the rest of a
# conversion from binary dumps; Blosc LZ4 saves ~10 % (float64 mantissas are noise) for ~0.2 s.
CONTACT_LARGE = ["id_i", "id_j", *CONTACT_VECTORS, "overlap"]
# the per-contact flags and snapshot index take the same fast filter: they compress to a few kB either way,
# and zlib on their 12 MB (one chunk each) cost 0.05-0.1 s of a ~0.7 s write of 2e6 contacts
CONTACT_FAST = [*CONTACT_LARGE, "snapshot_index", "kind", "periodic"]
CONTACT_CODECS = ("blosc_lz4", "zlib", "none")


def _allocate_contacts(n: int) -> dict[str, np.ndarray]:
    """Empty per-contact arrays, filled in place by the readers (no per-file copies to concatenate)."""
    return {name: np.empty((n, 3) if name in CONTACT_VECTORS else n, dtype=CONTACT_DTYPES.get(name, np.float64))
            for name in CONTACT_VARIABLES}


def _view(arrays: dict[str, np.ndarray], start: int, stop: int) -> dict[str, np.ndarray]:
    return {name: values[start:stop] for name, values in arrays.items()}


def _check_forces(frame, what: str) -> None:
    if not ({"fnx", "ftx"} <= set(frame.columns) or "fx" in frame.columns):
        raise DumpFormatError(f"{frame.path}, line 9: {what} dump needs force or force_normal + "
                              f"force_tangential columns (columns: {' '.join(frame.columns)})")


def _forces(frame, names: set[str], branch: np.ndarray, out: dict[str, np.ndarray]) -> None:
    if {"fnx", "ftx"} <= names:
        frame.vectors(["fnx", "fny", "fnz"], out=out["force_normal"])
        frame.vectors(["ftx", "fty", "ftz"], out=out["force_tangential"])
    else:
        out["force_normal"][...], out["force_tangential"][...] = _split_force(frame.vectors(["fx", "fy", "fz"]),
                                                                              branch)


PAIR_REQUIRED = ["x_i", "y_i", "z_i", "x_j", "y_j", "z_j", "id_i", "id_j", "delta"]
WALL_REQUIRED = ["x_c", "y_c", "z_c", "x_p", "y_p", "z_p", "id_p"]


def _stream_into(path, names: list[str] | None, out: dict[str, np.ndarray], fill, *args):
    """Parse a dump block by block straight into ``out`` (arrays of its header's row count)."""
    return read_dump(path, names, consume=lambda start, rows: fill(rows, _view(out, start, start + rows.n_rows),
                                                                  *args))


def read_pair_header(path: str | os.PathLike, columns: list[str] | None):
    """The header of a particle-particle dump, its column names checked."""
    frame = read_header(path, columns or None)
    _named(frame, PAIR_REQUIRED, "particle-particle")
    _check_forces(frame, "particle-particle")
    return frame


def fill_pair_contacts(frame, out: dict[str, np.ndarray]) -> None:
    """Write the particle-particle interactions of ``frame`` into ``out`` (arrays of frame.n_rows rows)."""
    cols = set(frame.columns)
    branch = frame.vectors(["x_j", "y_j", "z_j"], out=out["branch"])
    frame.vectors(["x_i", "y_i", "z_i"], out=branch, subtract=True)
    if "periodic" in cols:
        periodic = frame.column("periodic")
        _minimum_image(branch, periodic, frame)
        out["periodic"][...] = periodic
    else:
        out["periodic"][...] = 0
    _forces(frame, cols, branch, out)
    if "cpx" in cols:
        frame.vectors(["cpx", "cpy", "cpz"], out=out["contact_point"])
    else:
        out["contact_point"][...] = np.nan
    overlap = out["overlap"]
    overlap[...] = frame.column("delta")
    out["kind"][...] = np.where(overlap > 0, np.int8(KIND_CONTACT), np.int8(KIND_BRIDGE))
    out["id_i"][...] = frame.column("id_i")
    out["id_j"][...] = frame.column("id_j")


def pair_contacts(path: str | os.PathLike, columns: list[str] | None) -> tuple[dict[str, np.ndarray], Any]:
    """Particle-particle interactions of one `dump local` file as flat arrays (and the header frame)."""
    frame = read_pair_header(path, columns)
    arrays = _allocate_contacts(frame.n_rows)
    del arrays["snapshot_index"]
    _stream_into(path, frame.columns, arrays, fill_pair_contacts)
    return arrays, frame


def read_wall_header(path: str | os.PathLike, columns: list[str] | None):
    """The header of a particle-wall dump with its columns named as in WALL_COLUMNS, checked."""
    frame = read_header(path, None)
    names = list(columns) if columns else list(frame.columns)
    if len(names) != len(frame.columns):
        raise DumpFormatError(f"{path}, line 9: the header has {len(frame.columns)} columns but "
                              f"wall_columns names {len(names)}")
    if names == PAIR_COLUMNS[:len(names)]:  # spelled with the pair compute's names: map the slots
        names = [WALL_FROM_PAIR_NAMES.get(n, n) for n in names]
    else:
        names = [WALL_ALIASES.get(n, n) for n in names]
    frame.rename(names)
    _named(frame, WALL_REQUIRED, "particle-wall")
    _check_forces(frame, "particle-wall")
    return frame


def fill_wall_contacts(frame, out: dict[str, np.ndarray], radius_of=None) -> None:
    """Write the particle-wall contacts of ``frame`` into ``out`` (see :func:`wall_contacts`)."""
    cols = set(frame.columns)
    contact_point = frame.vectors(["x_c", "y_c", "z_c"], out=out["contact_point"])
    branch = out["branch"]
    branch[...] = contact_point
    frame.vectors(["x_p", "y_p", "z_p"], out=branch, subtract=True)  # particle centre -> wall contact point
    _forces(frame, cols, branch, out)
    out["id_i"][...] = frame.column("id_p")
    out["id_j"][...] = -(frame.column("mesh_id") + 1) if "mesh_id" in cols else -1
    out["kind"][...] = KIND_WALL
    if "delta" in cols:
        out["overlap"][...] = frame.column("delta")
    else:
        out["overlap"][...] = _wall_overlap(branch, frame.column("id_p"), radius_of)
    out["periodic"][...] = 0


def wall_contacts(path: str | os.PathLike, columns: list[str] | None,
                  radius_of: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[dict[str, np.ndarray], Any]:
    """Particle-wall contacts of one `compute wall/gran/local` dump as flat arrays (and the header frame).

    Without a ``delta`` column the overlap is r - |x_c - x_p| with r looked up in ``radius_of`` =
    (sorted particle ids, radii) of the same snapshot (NaN if not given).
    """
    frame = read_wall_header(path, columns)
    arrays = _allocate_contacts(frame.n_rows)
    del arrays["snapshot_index"]
    _stream_into(path, frame.columns, arrays, fill_wall_contacts, radius_of)
    return arrays, frame


def _wall_overlap(branch: np.ndarray, particle_id: np.ndarray, radius_of) -> np.ndarray:
    if radius_of is None:
        return np.full(len(branch), np.nan)
    ids, radii = radius_of
    where = np.clip(np.searchsorted(ids, particle_id), 0, max(len(ids) - 1, 0))
    found = ids[where] == particle_id if len(ids) else np.zeros(len(branch), bool)
    return np.where(found, radii[where] - np.linalg.norm(branch, axis=1), np.nan)


CONTACT_META = {
    "snapshot_index": ("1", "index along `snapshot` of the snapshot this interaction belongs to"),
    "kind": ("1", "0 particle-particle contact (overlap > 0), 1 capillary-only bridge (overlap <= 0), "
                  "2 particle-wall contact"),
    "id_i": ("1", "LIGGGHTS id of particle i (for a wall contact: the particle)"),
    "id_j": ("1", "LIGGGHTS id of particle j; for a wall contact -(mesh id + 1), or -1 if unknown"),
    "branch": ("m", "branch vector x_j - x_i (minimum image across periodic boundaries); for a wall contact "
                    "the wall contact point minus the particle centre"),
    "contact_point": ("m", "LIGGGHTS contactPoint (x_i r_j + x_j r_i)/(r_i + r_j); for a wall contact the "
                           "contact point on the wall"),
    "force_normal": ("N", "normal part (along the branch) of the total interaction force on particle i, "
                          "capillary force included"),
    "force_tangential": ("N", "tangential part of the total interaction force on particle i "
                              "(total force = force_normal + force_tangential)"),
    "overlap": ("m", "overlap delta = r_i + r_j - |x_j - x_i| (wall: r - |x_c - x_p|); negative = gap of a "
                     "capillary-only bridge"),
    "periodic": ("1", "1 if LIGGGHTS flagged the pair as across a periodic boundary"),
}


def contacts_dataset(index: dict[str, Any], shear_dir: Path, run: dict[str, Any] | None = None) -> xr.Dataset:
    """All interactions of all snapshots on one flat ``contact`` dimension (see docs/analysis.md).

    The headers give every file's row count first, so each file is parsed straight into its slice of the
    final arrays (read_dump checks that the rows match the header).
    """
    snaps = index["snapshots"]
    pair_headers = [read_pair_header(shear_dir / snap["contacts"], index.get("contact_columns")) for snap in snaps]
    wall_headers = [read_wall_header(shear_dir / snap["walls"], index.get("wall_columns")) if snap.get("walls")
                    else None for snap in snaps]
    pair_rows = [frame.n_rows for frame in pair_headers]
    wall_rows = [frame.n_rows if frame is not None else 0 for frame in wall_headers]
    counts = [p + w for p, w in zip(pair_rows, wall_rows)]
    offsets = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64) if counts else np.zeros(0, np.int64)
    arrays = _allocate_contacts(int(sum(counts)))
    for k, (snap, pair, wall) in enumerate(zip(snaps, pair_headers, wall_headers)):
        start = int(offsets[k])
        arrays["snapshot_index"][start:start + counts[k]] = k
        _stream_into(pair.path, pair.columns, _view(arrays, start, start + pair_rows[k]), fill_pair_contacts)
        if wall is not None:
            radius_of = None
            if "delta" not in wall.columns:
                atoms = read_dump(shear_dir / snap["particles"])
                order = np.argsort(atoms.column("id"))
                radius_of = (atoms.column("id")[order], atoms.column("radius")[order])
            _stream_into(wall.path, wall.columns, _view(arrays, start + pair_rows[k], start + counts[k]),
                         fill_wall_contacts, radius_of)
    box_lo = [frame.box_lo for frame in pair_headers]
    box_hi = [frame.box_hi for frame in pair_headers]
    steps_in_file = [frame.timestep for frame in pair_headers]
    data_vars = {}
    for name in CONTACT_VARIABLES:
        values = arrays[name]
        dims = ("contact", "component") if values.ndim == 2 else ("contact",)
        units, description = CONTACT_META[name]
        extra = {}
        if name == "kind":
            extra = {"flag_values": np.array([0, 1, 2], dtype=np.int8), "flag_meanings": KIND_MEANINGS}
        data_vars[name] = (dims, values, _attrs(units, description, **extra))
    snap_coords = _snapshot_coords(index)
    data_vars.update({
        "contact_offset": ("snapshot", np.array(offsets, dtype=np.int64),
                           _attrs("1", "first index along `contact` of each snapshot")),
        "contact_count": ("snapshot", np.array(counts, dtype=np.int64),
                          _attrs("1", "number of interactions (particle-particle + wall) of each snapshot")),
        "n_particle_particle": ("snapshot", np.array(pair_rows, dtype=np.int64),
                                _attrs("1", "particle-particle interactions incl. capillary-only bridges")),
        "n_particle_wall": ("snapshot", np.array(wall_rows, dtype=np.int64), _attrs("1", "wall contacts")),
        "box_lo": (("snapshot", "component"), np.array(box_lo), _attrs("m", "lower box bounds (dump header)")),
        "box_hi": (("snapshot", "component"), np.array(box_hi), _attrs("m", "upper box bounds (dump header)")),
        "dump_step": ("snapshot", np.array(steps_in_file, dtype=np.int64),
                      _attrs("1", "TIMESTEP in the contact dump header")),
    })
    ds = xr.Dataset(data_vars, coords={**snap_coords, "component": ("component", COMPONENT)})
    ds.attrs.update(run_attributes(run))
    ds.attrs["layout"] = ("ragged: interactions of all snapshots concatenated along `contact`; those of "
                          "snapshot k are contact_offset[k] : contact_offset[k] + contact_count[k] "
                          "(particle-particle first, then wall contacts), also marked by snapshot_index")
    return ds


def _snapshot_coords(index: dict[str, Any]) -> dict[str, Any]:
    snaps = index["snapshots"]
    return {
        "snapshot": ("snapshot", np.arange(len(snaps)), _attrs("1", "snapshot number, in order of step")),
        "target_strain": ("snapshot", np.array([s["target_strain"] for s in snaps], dtype=float),
                          _attrs("1", "axial strain at which the snapshot was requested")),
        "axial_strain": ("snapshot", np.array([s["axial_strain"] for s in snaps], dtype=float),
                         _attrs("1", "axial strain when the snapshot was written, compression positive")),
        "step": ("snapshot", np.array([s["step"] for s in snaps], dtype=np.int64),
                 _attrs("1", "LIGGGHTS time step of the snapshot")),
    }


def particles_dataset(index: dict[str, Any], shear_dir: Path, run: dict[str, Any] | None = None) -> xr.Dataset:
    """Particle snapshots padded on (snapshot, particle); ``particle_id`` is the union of ids (NaN if absent)."""
    frames = [read_dump(shear_dir / snap["particles"]) for snap in index["snapshots"]]
    for frame in frames:
        _named(frame, ["id", "radius", "x", "y", "z"], "particle")
    ids = np.unique(np.concatenate([f.column("id") for f in frames])).astype(np.int64)
    extra = sorted({c for f in frames for c in f.columns} - {"id", "radius", "x", "y", "z"})
    n_snap, n_part = len(frames), len(ids)
    radius = np.full((n_snap, n_part), np.nan)
    position = np.full((n_snap, n_part, 3), np.nan)
    extras = {name: np.full((n_snap, n_part), np.nan) for name in extra}
    for k, frame in enumerate(frames):
        where = np.searchsorted(ids, frame.column("id").astype(np.int64))
        if len(np.unique(where)) != len(where):
            raise DumpFormatError(f"{frame.path}: duplicate particle ids")
        radius[k, where] = frame.column("radius")
        position[k, where] = frame.vectors(["x", "y", "z"])
        for name in extra:
            if name in frame.columns:
                extras[name][k, where] = frame.column(name)
    data_vars = {
        "radius": (("snapshot", "particle"), radius, _attrs("m", "particle radius")),
        "position": (("snapshot", "particle", "component"), position, _attrs("m", "particle centre")),
        "box_lo": (("snapshot", "component"), np.array([f.box_lo for f in frames]),
                   _attrs("m", "lower box bounds (dump header)")),
        "box_hi": (("snapshot", "component"), np.array([f.box_hi for f in frames]),
                   _attrs("m", "upper box bounds (dump header)")),
        "n_particles": ("snapshot", np.array([f.n_rows for f in frames], dtype=np.int64),
                        _attrs("1", "particles in the snapshot")),
    }
    units = {"fx": "N", "fy": "N", "fz": "N", "vx": "m/s", "vy": "m/s", "vz": "m/s", "mass": "kg"}
    for name in extra:
        data_vars[name] = (("snapshot", "particle"), extras[name],
                           _attrs(units.get(name, "1"), f"LIGGGHTS per-atom column '{name}'"))
    coords = {**_snapshot_coords(index), "component": ("component", COMPONENT),
              "particle_id": ("particle", ids, _attrs("1", "LIGGGHTS particle id"))}
    ds = xr.Dataset(data_vars, coords=coords)
    ds.attrs.update(run_attributes(run))
    ds.attrs["boundary"] = " ".join(frames[0].boundary)
    return ds


@contextlib.contextmanager
def _normal_pages():
    """numpy madvises transparent huge pages for large arrays; where THP faults defragment (defrag=madvise,
    as on the study's VM) the first touch of the fresh per-contact arrays then costs ~0.35 s CPU per 2e6
    contacts in a new process, more than reading a binary snapshot. Use normal pages while converting."""
    setter = getattr(getattr(np, "_core", None), "multiarray", None)
    setter = getattr(setter, "_set_madvise_hugepage", None)  # private numpy API: skip it if it is gone
    if setter is None:
        yield
        return
    previous = setter(False)
    try:
        yield
    finally:
        setter(previous)


def convert_run(shear_macro, shear_snapshots, run, out_macro, out_contacts, out_particles,
                contact_codec: str = "blosc_lz4") -> None:
    """Convert one run's LIGGGHTS shear output into its three netCDF files.

    Everything is parsed and checked before anything is written, and each file is written to a temporary
    file and moved into place, so a failed conversion never replaces an existing good netCDF.

    ``contact_codec`` is the filter of contacts.nc's per-contact float64 and id arrays (``CONTACT_LARGE``):
    "blosc_lz4" (Blosc LZ4 with byte shuffle, the default, which the per-contact flags and snapshot index
    also get), "zlib" (level 1 + shuffle, ~15x the CPU for ~10 % smaller files) or "none" (contiguous,
    unfiltered). Everything else is zlib-compressed (docs/analysis.md, Performance).
    """
    if contact_codec not in CONTACT_CODECS:
        raise ValueError(f"contact_codec {contact_codec!r}: expected one of {', '.join(CONTACT_CODECS)}")
    with _normal_pages():
        _convert(shear_macro, shear_snapshots, dict(run or {}), out_macro, out_contacts, out_particles,
                 contact_codec)


def _convert(shear_macro, shear_snapshots, run, out_macro, out_contacts, out_particles, contact_codec) -> None:
    index = read_snapshot_index(shear_snapshots)
    shear_dir = Path(shear_snapshots).parent
    macro = macro_dataset(shear_macro, run)
    if "time_step" in index:  # the step(s) the shear ran at, and from which shear step each
        rule = index["time_step"]
        macro.attrs["time_step_s"] = float(index.get("timestep_s", rule["dt"]))
        macro.attrs["time_step_rule"] = str(rule.get("rule", ""))
        macro.attrs["time_step_history"] = json.dumps(rule.get("history")
                                                      or [{"from_shear_step": 0, "dt": rule["dt"]}])
    contacts = contacts_dataset(index, shear_dir, run)
    particles = particles_dataset(index, shear_dir, run)
    for ds in (contacts, particles):
        ds.attrs["moisture_in_snapshots"] = str(index.get("moisture", ""))
        if "box_at_snapshot" in index:
            ds.attrs["box_at_snapshot"] = json.dumps(index["box_at_snapshot"], default=str)
    write_atomic(macro, out_macro)
    write_atomic(contacts, out_contacts, uncompressed=CONTACT_LARGE if contact_codec == "none" else (),
                 fast=CONTACT_FAST if contact_codec == "blosc_lz4" else ())
    write_atomic(particles, out_particles)
