"""The whole study as one dataset: ``results/study.nc``, netCDF4 groups read as an :class:`xarray.DataTree`.

Built by the workflow's ``study_dataset`` rule (``make report``) from what the aggregate and the per-run
analysis wrote; opened with :func:`open_study`. Every group with runs in it has the dimension ``run`` (the
run id) and the run's conditions as coordinates on it (:data:`CONDITIONS`), so a selection by condition
works in each group on its own (``xarray.open_dataset(path, group="summary")`` too). Groups:

- ``summary``: every column of ``summary.csv`` (critical-state scalars, K fits, test quality), one value per
  run; units and descriptions from the analysis.nc variable each column is taken from.
- ``macro``: the macro series of every run, ragged in strain: CF's contiguous ragged array (CF 1.11,
  section 9.3.3): the runs' rows one after the other along ``row``, ``row_size(run)`` (attribute
  ``sample_dimension = "row"``) rows each, in the order of ``run``. :func:`macro_series` cuts out one run.
  A variable that a run's macro.nc lacks (the wet runs' ``degree_of_saturation``...) is NaN on its rows.
- the variables of the runs' analysis.nc stacked along ``run``, one group per kind (:data:`GROUP_OF_DIMENSION`,
  by the variables' dimensions): ``distributions`` (PDFs, means, K fits and their intervals by state and
  quantity; ``ks_distance`` of aggregate/pdfs.nc), ``directions`` (eq 20 principal-direction densities,
  particle-stress signs), ``snapshots`` (per-snapshot values), ``packing`` (the wall profile), ``scalars``,
  and ``analysis`` for dimensions none of those name. Where a dimension with coordinates differs between runs
  (another snapshot list), the runs are aligned on it and NaN fills the gaps.
- ``critical_samples``: the analysis.nc variables on a dimension without coordinates (a per-run sample of its
  own length: the normalised critical-state samples ``critical_samples_*``), contiguous ragged as ``macro``:
  ``<dimension>_count(run)``.
- ``retention`` (with ``studies.retention``): the water-retention curve, one wetted state per ``state`` (not
  runs: the wetting stage alone) with its conditions as coordinates: S_r, bridges, water and the pendular
  validity share of each state's retention summary.

A variable added to analysis.nc or a column added to summary.csv reaches the dataset without a change here:
analysis variables go to the group of their dimensions, summary columns take the units and description of
the analysis.nc variable of the same name (or the one :mod:`ftmodes.analysis.aggregate` names as its source).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np
import pandas as pd
import xarray as xr

from ftmodes import layout
from ftmodes.analysis import aggregate as agg
from ftmodes.analysis.quality import QUALITY_ATTRS, read_shear_index
from ftmodes.io.netcdf import write_atomic

#: the run conditions, coordinates on ``run`` in every group: (units, description)
CONDITIONS = {
    "study": ("", "the run's study: dry (sigma*) or wet (absolute sigma3, dry and wetted samples)"),
    "contact_model": ("", "normal contact law: hooke (linear) or hertz"),
    "psd": ("", "particle size distribution (config psds)"),
    "density": ("", "preparation density: dense or loose (prep friction)"),
    "prep_friction": ("1", "inter-particle friction of the radius-expansion preparation (config preparation.friction)"),
    "moisture": ("", "dry, or wet (capillary bridges at constant suction)"),
    "suction_kpa": ("kPa", "matric suction of a wet run (NaN: dry)"),
    "capillary_model": ("", "capillary bridge law of a wet run: toroidal (the paper's) or exact ('': dry)"),
    "stress_kind": ("", "dimensionless (sigma*, eq 14/15) or absolute (sigma3 in kPa)"),
    "stress_value": ("1 (dimensionless) or kPa (absolute)", "the confining stress as the config gives it"),
    "sigma_star": ("1", "dimensionless confining stress sigma* (eq 14/15; NaN: absolute)"),
    "sigma3_kpa": ("kPa", "confining stress sigma3 of an absolute run (NaN: sigma*)"),
    "sigma3_target_pa": ("Pa", "the lateral stress the shear held (snapshots.json sigma3_target_pa)"),
    "seed": ("1", "random seed of the sample's preparation"),
}
#: the analysis.nc groups: a variable goes to the first group naming one of its dimensions (scalars to
#: "scalars", other dimensions to "analysis")
GROUP_OF_DIMENSION = (
    ("directions", ("direction_strain", "theta_bin", "sign")),
    ("snapshots", ("snapshot",)),
    ("packing", ("wall_distance",)),
    ("distributions", ("quantity", "bin", "state")),
)
SCALAR_GROUP, OTHER_GROUP, RAGGED_GROUP = "scalars", "analysis", "critical_samples"
#: the water-retention curve's group (studies.retention): one wetted state per ``state``, not runs
RETENTION_GROUP = "retention"
#: its coordinates on ``state``, from the state's description: (units, description)
RETENTION_CONDITIONS = {
    **{key: CONDITIONS[key] for key in ("contact_model", "psd", "density", "prep_friction", "seed")},
    "sigma3_kpa": ("kPa", "confining stress sigma3 of the compressed state that was wetted"),
    "suction_kpa": ("kPa", "matric suction of the wetting"),
    "capillary_model": ("", "capillary bridge law of the wetting: toroidal (the paper's) or exact"),
}
#: its variables, from each state's retention summary (ftmodes.protocol.retention): (units, description)
RETENTION_VARIABLES = {
    "degree_of_saturation": ("1", "degree of saturation S_r after wetting: water volume / void volume"),
    "water_volume_m3": ("m3", "water held by all bridges after wetting (the wetting's own sum)"),
    "n_bridges": ("1", "capillary bridges after wetting"),
    "bridges_per_particle": ("1", "bridge ends per particle: 2 n_bridges / n_particles"),
    "mean_bridge_volume_m3": ("m3", "mean water volume of a bridge (the bridge law's volume at its gap)"),
    "filling_angle_mean_rad": ("rad", "mean filling angle of the bridges' menisci on their two spheres"),
    "n_touching": ("1", "bridges between touching particles (gap <= 0)"),
    "overlap_particles": ("1", "particles on which the wetted caps of two of its bridges intersect"),
    "overlap_share": ("1", "overlap_particles / n_particles: above the pendular limit (attribute "
                           "overlap_share_limit) the isolated-bridge laws are an extrapolation"),
    "overlap_pairs": ("1", "pairs of intersecting wetted caps"),
    "n_particles": ("1", "particles of the state"),
    "void_ratio": ("1", "void ratio after wetting"),
    "void_ratio_change": ("1", "void ratio change on wetting (at constant sigma3)"),
    "coordination_number": ("1", "contacts per particle after wetting"),
}
SAMPLE_DIMENSION = "row"
ROW_SIZE = "row_size"


class StudyDatasetError(ValueError):
    """The inputs of the study dataset do not fit together (the message names the run or the file)."""


# -------------------------------------------------------------------------------------------- reading


def open_study(results_dir: str | Path = "results") -> xr.DataTree:
    """The study dataset of a results folder (``<results_dir>/study.nc``), lazily read."""
    path = Path(layout.study_dataset(results_dir))
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no study dataset; `make report` builds it (or `snakemake --cores 2 "
                                f"{path}`)")
    return xr.open_datatree(path)


def ragged_offsets(counts: xr.DataArray) -> xr.DataArray:
    """First element of each instance in a contiguous ragged array from its count variable."""
    sizes = np.asarray(counts.values, dtype=np.int64)
    return counts.copy(data=np.concatenate([[0], np.cumsum(sizes)[:-1]]))


def ragged_instance(group: xr.Dataset | xr.DataTree, run: str, counts: str = ROW_SIZE) -> xr.Dataset:
    """One run's part of a contiguous ragged group (``macro``, ``critical_samples``), on its own dimension."""
    ds = group.to_dataset() if isinstance(group, xr.DataTree) else group
    count = ds[counts]
    dimension = count.attrs["sample_dimension"]
    if run not in ds.indexes["run"]:
        raise KeyError(f"{run!r}: no such run in the study (runs: {', '.join(ds.indexes['run'])})")
    start = int(ragged_offsets(count).sel(run=run))
    size = int(count.sel(run=run))
    names = [name for name, v in ds.variables.items() if dimension in v.dims]
    return ds[names].isel({dimension: slice(start, start + size)})


def macro_series(study: xr.DataTree, run: str) -> xr.Dataset:
    """One run's macro series as in its macro.nc (dimension ``step``, coordinate ``axial_strain``), without
    the variables its macro.nc lacks."""
    rows = ragged_instance(study["macro"], run).swap_dims({SAMPLE_DIMENSION: "step"})
    rows = rows.drop_vars([n for n, v in rows.data_vars.items() if v.dtype.kind == "f" and v.isnull().all()])
    return rows.assign_attrs(run_id=run)


def critical_samples(study: xr.DataTree, run: str, quantity: str) -> np.ndarray:
    """One run's normalised critical-state sample of ``quantity`` (overlap, normal_force...)."""
    dimension = f"critical_sample_{quantity}"
    rows = ragged_instance(study[RAGGED_GROUP], run, counts=f"{dimension}_count")
    return rows[f"critical_samples_{quantity}"].values


# ------------------------------------------------------------------------------------------- building


def _read_summary(path: str | Path) -> pd.DataFrame:
    summary = pd.read_csv(path)
    for key in ("study", "contact_model", "psd", "density", "moisture", "capillary_model", "stress_kind", "run_id"):
        if key in summary:
            summary[key] = summary[key].fillna("").astype(str)
    if "run_id" not in summary or summary["run_id"].duplicated().any():
        raise StudyDatasetError(f"{path}: needs a run_id column with one row per run")
    return summary.set_index("run_id")


def _conditions(summary: pd.DataFrame, sigma3_target_pa: Mapping[str, float]) -> dict[str, tuple]:
    """The condition coordinates on ``run`` (summary.csv's run columns and the confining stress)."""
    coords = {}
    for key in agg.RUN_COLUMNS[1:]:
        if key not in summary:
            raise StudyDatasetError(f"summary.csv: no column {key!r} (a run condition)")
        values = summary[key].to_numpy()
        if key in agg.NUMERIC_RUN_COLUMNS:
            values = values.astype(float)
        elif key == "seed":
            values = values.astype(np.int64)
        else:
            values = values.astype(str)
        coords[key] = values
    dimensionless = coords["stress_kind"] == "dimensionless"
    coords["sigma_star"] = np.where(dimensionless, coords["stress_value"], np.nan)
    coords["sigma3_kpa"] = np.where(dimensionless, np.nan, coords["stress_value"])
    coords["sigma3_target_pa"] = np.array([float(sigma3_target_pa.get(r, math.nan)) for r in summary.index])
    return {key: ("run", coords[key], {"units": CONDITIONS[key][0], "description": CONDITIONS[key][1]})
            for key in CONDITIONS}


def summary_column_attrs(column: str, analysis: xr.Dataset) -> dict[str, str]:
    """Units and description of a summary.csv column: those of its analysis.nc variable (of the same name, or
    the one the aggregate takes it from, with the selection), of a quality or macro column, else a pointer."""
    def of(name: str, note: str = "") -> dict[str, str] | None:
        if name not in analysis.variables:
            return None
        attrs = analysis[name].attrs
        description = str(attrs.get("description", name)) + (f" ({note})" if note else "")
        return {"units": str(attrs.get("units", "1")), "description": description, "source": f"analysis.nc {name}"}

    found = None
    # the aggregate's own sources first: summary.csv's K_gamma is analysis.nc's K_gamma at one selection
    for sources in (agg.k_column_sources(), agg.tensile_column_sources()):
        if found is None and column in sources:
            name, where = sources[column]
            found = of(name, ", ".join(f"{k} {v}" for k, v in where.items()))
    dynamic = agg.dynamic_column_sources()
    if found is None and column in dynamic:
        found = of(*dynamic[column])
    if found is None:
        found = of(column)
    for table, source in ((QUALITY_ATTRS, "macro.nc, snapshots.json and the shear's logs"),
                          (agg.MACRO_COLUMN_ATTRS, "macro.nc")):
        if found is None and column in table:
            units, description = table[column]
            found = {"units": units, "description": description, "source": source}
    return found or {"description": f"summary.csv column {column} (docs/analysis.md)", "source": "summary.csv"}


def _summary_group(summary: pd.DataFrame, analysis: xr.Dataset) -> xr.Dataset:
    out = xr.Dataset()
    for column in summary.columns:
        if column in agg.RUN_COLUMNS:
            continue
        values = summary[column]
        if not pd.api.types.is_numeric_dtype(values):
            values = values.fillna("").astype(str)
        out[column] = ("run", values.to_numpy(), summary_column_attrs(column, analysis))
    return out


def _contiguous_ragged(pieces: Sequence[xr.Dataset], dimension: str, count_name: str,
                       description: str) -> xr.Dataset:
    """Concatenate the runs' datasets along ``dimension`` (CF contiguous ragged array), a NaN-filled variable
    for each one a run lacks, and the count variable that cuts them apart again."""
    names = list(dict.fromkeys(name for piece in pieces for name in piece.variables if dimension in
                               piece[name].dims))
    filled = []
    for piece in pieces:
        piece = piece[[n for n in names if n in piece.variables]]
        for name in names:
            if name not in piece.variables:
                template = next(p[name] for p in pieces if name in p.variables)
                kind = template.dtype.kind
                fill = np.nan if kind in "fc" else (-1 if kind in "iu" else "")
                dtype = float if kind in "fc" else template.dtype
                piece[name] = (dimension, np.full(piece.sizes[dimension], fill, dtype=dtype), template.attrs)
        filled.append(piece.drop_indexes(list(piece.indexes)).reset_coords())
    # each variable keeps the attributes (units, description) of the first run's file
    out = xr.concat(filled, dim=dimension, data_vars="all", coords="minimal", compat="override",
                    join="override", combine_attrs="override").drop_attrs(deep=False)
    counts = np.array([piece.sizes[dimension] for piece in pieces], dtype=np.int64)
    out[count_name] = ("run", counts, {"sample_dimension": dimension, "units": "1",
                                       "description": description})
    return out


def _macro_group(macros: Mapping[str, xr.Dataset], run_ids: Sequence[str]) -> xr.Dataset:
    pieces = []
    for run_id in run_ids:
        ds = macros[run_id]
        (dimension,) = ds["axial_strain"].dims
        pieces.append(ds.rename_dims({dimension: SAMPLE_DIMENSION}).reset_index(dimension).reset_coords())
    out = _contiguous_ragged(pieces, SAMPLE_DIMENSION, ROW_SIZE, "macro rows of each run (CF contiguous "
                             "ragged array: run k is row[sum(row_size[:k]) : sum(row_size[:k + 1])])")
    return out.set_coords([n for n in ("axial_strain", "step") if n in out.variables])


def _analysis_groups(analyses: Mapping[str, xr.Dataset], run_ids: Sequence[str]) -> dict[str, xr.Dataset]:
    """analysis.nc of every run stacked along run, split by the variables' dimensions, and the ragged ones."""
    datasets = [analyses[r] for r in run_ids]
    # a dimension without coordinates is a per-run sample of its own length (critical_sample_*): ragged,
    # whatever the lengths of this study's runs happen to be
    ragged_dims = sorted({d for ds in datasets for d in ds.dims if d not in ds.indexes})
    ragged_names = [n for n in dict.fromkeys(n for ds in datasets for n in ds.variables)
                    if any(n in ds.variables and set(ds[n].dims) & set(ragged_dims) for ds in datasets)]
    stacked = [ds.drop_vars([n for n in ragged_names if n in ds.variables]).drop_attrs(deep=False)
               for ds in datasets]
    # coords "different": a coordinate the runs share stays one-dimensional, a per-run one (the strains of
    # each run's snapshots) takes the run dimension
    together = xr.concat(stacked, dim=pd.Index(list(run_ids), name="run"), data_vars="all", coords="different",
                         compat="equals", join="outer", combine_attrs="drop_conflicts")
    groups: dict[str, list[str]] = {}
    for name, variable in together.data_vars.items():
        dims = set(variable.dims) - {"run"}
        group = SCALAR_GROUP if not dims else next(
            (g for g, named in GROUP_OF_DIMENSION if dims & set(named)), OTHER_GROUP)
        groups.setdefault(group, []).append(name)
    out = {group: together[names] for group, names in groups.items()}
    for dimension in ragged_dims:
        pieces = [ds[[n for n in ragged_names if n in ds.variables and dimension in ds[n].dims]] for ds in datasets]
        part = _contiguous_ragged(pieces, dimension, f"{dimension}_count",
                                  f"elements of each run along {dimension} (CF contiguous ragged array)")
        out[RAGGED_GROUP] = part if RAGGED_GROUP not in out else xr.merge([out[RAGGED_GROUP], part])
    return out


def _open_all(paths: Iterable[str | Path], what: str) -> dict[str, xr.Dataset]:
    """run_id -> the loaded dataset (its run_id attribute, else its run folder's name)."""
    out = {}
    for path in paths:
        with xr.open_dataset(path) as ds:
            run_id = str(ds.attrs.get("run_id") or Path(path).parent.name)
            if run_id in out:
                raise StudyDatasetError(f"{path}: a second {what} of run {run_id}")
            out[run_id] = ds.load()
    return out


def build_study(summary_csv: str | Path, macros: Iterable[str | Path], analyses: Iterable[str | Path],
                pdfs: str | Path | None, out: str | Path, shear_indexes: Iterable[str | Path] = (),
                config: Mapping[str, Any] | None = None, retention_summaries: Sequence[str | Path] = (),
                retention_states: Mapping[str, Mapping[str, Any]] | None = None) -> xr.DataTree:
    """Write the study dataset (see the module docstring) to ``out`` and return it.

    ``summary_csv`` sets the runs and their order; each needs its macro.nc and analysis.nc. ``pdfs``
    (aggregate/pdfs.nc) gives the KS distances; ``shear_indexes`` (the shears' snapshots.json) the σ3 each
    shear held; ``config`` is recorded as JSON in the root's attributes. ``retention_summaries`` (the
    retention curve's ``<state id>.json``; none without studies.retention) with ``retention_states`` (their
    descriptions by state id) add group ``retention``.
    """
    summary = _read_summary(summary_csv)
    run_ids = list(summary.index)
    macro_by_run, analysis_by_run = _open_all(macros, "macro.nc"), _open_all(analyses, "analysis.nc")
    for what, table in (("macro.nc", macro_by_run), ("analysis.nc", analysis_by_run)):
        missing = [r for r in run_ids if r not in table]
        extra = [r for r in table if r not in summary.index]
        if missing or extra:
            raise StudyDatasetError(f"study dataset: the runs of summary.csv and of the {what} files differ: "
                                    f"no {what} for {missing or 'none'}; not in summary.csv: {extra or 'none'}")
    sigma3 = {}
    for path in shear_indexes:
        index = read_shear_index(path)
        sigma3[Path(path).parent.parent.name] = float(index.get("sigma3_target_pa", math.nan))

    conditions = _conditions(summary, sigma3)
    run_coords = {"run": ("run", run_ids, {"description": "run id (ftmodes.layout.run_id)"}), **conditions}
    first = analysis_by_run[run_ids[0]]
    groups = {"summary": _summary_group(summary, first), "macro": _macro_group(macro_by_run, run_ids),
              **_analysis_groups(analysis_by_run, run_ids)}
    if pdfs is not None:
        with xr.open_dataset(pdfs) as aggregate_pdfs:
            ks = aggregate_pdfs["ks_distance"].load() if "ks_distance" in aggregate_pdfs else None
        if ks is not None:
            if set(ks["run_a"].values) != set(run_ids):
                raise StudyDatasetError(f"{pdfs}: its runs are not those of summary.csv")
            ks = ks.sel(run_a=run_ids, run_b=run_ids)
            groups["distributions"]["ks_distance"] = ks.reset_coords(drop=True)
    if retention_summaries:
        limit = (config or {}).get("studies", {}).get("retention", {}).get("overlap_share_limit")
        groups[RETENTION_GROUP] = _retention_group(list(retention_summaries), retention_states or {}, limit)
    # the condition coordinates on every group with runs (a DataTree passes only indexes on to its children)
    nodes = {"/": xr.Dataset(coords=run_coords, attrs=_root_attrs(config, macro_by_run, run_ids, groups))}
    for name, group in groups.items():
        group = group.assign_coords(run=("run", run_ids)).assign_coords(conditions) if "run" in group.dims else group
        for variable in group.variables.values():
            variable.encoding = {}  # the source files' chunks and filters do not fit the stacked arrays
        nodes[f"/{name}"] = group.drop_vars("run", errors="ignore").assign_attrs(description=_GROUP_TEXT.get(name, ""))
    tree = xr.DataTree.from_dict(nodes)
    write_atomic(tree, out)
    return tree


_GROUP_TEXT = {
    "summary": "summary.csv: one value per run (critical-state scalars, K fits, test quality)",
    "macro": "macro series of every run, CF contiguous ragged array along row (row_size per run)",
    "distributions": "analysis.nc: PDFs of the normalised quantities, their means and K fits, by state and "
                     "quantity; ks_distance from aggregate/pdfs.nc",
    "directions": "analysis.nc: eq 20 densities of the major principal directions and the particle-stress signs",
    "snapshots": "analysis.nc: values of each snapshot of the shear",
    "packing": "analysis.nc: solid fraction by distance from the walls",
    "scalars": "analysis.nc: one value per run",
    "critical_samples": "analysis.nc: the normalised critical-state samples, CF contiguous ragged arrays",
    "analysis": "analysis.nc: variables on dimensions the other groups do not name",
    RETENTION_GROUP: "the water-retention curve (studies.retention): each wetted state's S_r, bridges and "
                     "pendular validity, on dimension state",
}


#: the retention conditions named otherwise in a state's description (ftmodes.config.describe_state)
_RETENTION_DESCRIPTION_KEYS = {"sigma3_kpa": "stress_value", "capillary_model": "bridge_law"}


def _retention_group(summaries: Sequence[str | Path], states: Mapping[str, Mapping[str, Any]],
                     overlap_share_limit: float | None) -> xr.Dataset:
    """The retention curve's states side by side, in the order of ``summaries`` (``<state id>.json``, rule
    retention_state); ``states``: each state's description (ftmodes.config.describe_state, with the sample's
    ``prep_friction``)."""
    ids = [Path(path).stem for path in summaries]
    unknown = [state_id for state_id in ids if state_id not in states]
    if unknown:
        raise StudyDatasetError(f"retention summaries of states that are not the config's: {', '.join(unknown)}")
    rows, conditions = [], {key: [] for key in RETENTION_CONDITIONS}
    for path, state_id in zip(summaries, ids):
        desc = states[state_id]
        summary = json.loads(Path(path).read_text())
        if float(summary.get("suction_kpa", math.nan)) != float(desc["suction_kpa"]):
            raise StudyDatasetError(f"{path}: suction {summary.get('suction_kpa')} kPa, not the {desc['suction_kpa']} "
                                    f"kPa of state {state_id}")
        missing = [name for name in RETENTION_VARIABLES if name not in summary]
        if missing:
            raise StudyDatasetError(f"{path}: no {', '.join(missing)} (a retention summary of an older version: "
                                    f"remove it and rerun rule retention_state)")
        rows.append(summary)
        for key in RETENTION_CONDITIONS:
            conditions[key].append(desc.get(_RETENTION_DESCRIPTION_KEYS.get(key, key)))
    coords = {"state": ("state", ids, {"description": "wetted state id (ftmodes.layout.wet_state_id)"})}
    for key, (units, text) in RETENTION_CONDITIONS.items():
        values = np.asarray(conditions[key], dtype=np.int64 if key == "seed" else
                            float if units in ("1", "kPa") else str)
        coords[key] = ("state", values, {"units": units, "description": text})
    data = {}
    for name, (units, text) in RETENTION_VARIABLES.items():
        attrs = {"units": units, "description": text}
        if name == "overlap_share" and overlap_share_limit is not None:
            attrs["overlap_share_limit"] = float(overlap_share_limit)
        values = [row[name] for row in rows]
        # counts stay integers: the summary's JSON says which variables are counts
        counts = all(isinstance(value, int) and not isinstance(value, bool) for value in values)
        data[name] = ("state", np.asarray(values, dtype=np.int64 if counts else float), attrs)
    return xr.Dataset(data, coords=coords)


def _root_attrs(config: Mapping[str, Any] | None, macros: Mapping[str, xr.Dataset], run_ids,
                groups: Iterable[str]) -> dict[str, Any]:
    attrs = {"title": "ftmodes study dataset: every run of the configuration side by side",
             "description": __doc__.split("\n\n")[1].replace("\n", " "),
             "groups": "; ".join(f"{k}: {v}" for k, v in _GROUP_TEXT.items()
                                 if k in groups or k != RETENTION_GROUP),
             "run_configs": json.dumps({r: json.loads(str(macros[r].attrs.get("config", "{}")) or "{}")
                                        for r in run_ids}, sort_keys=True)}
    if config is not None:
        attrs["config"] = json.dumps(config, sort_keys=True, default=str)
    return attrs
