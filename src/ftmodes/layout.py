"""Run ids and the results layout: the one place that spells them.

Ids (``hertz-narrow-dense-seed1`` a prepared sample, ``hertz-narrow-dense-seed1-p10kPa`` a compressed
state, ``...-p10kPa-s20kPa`` its wetted version, ``hertz-narrow-dense-wet-s20kPa-p10kPa-seed1`` a run; a sample
prepared with another friction than the paper's carries it, ``hertz-wide-loose-pf1.3-seed1``, and so does every
state and run built on it) are formatted here and parsed back here; config.py's matrix, the rules, the stages, the status tool and the
report use these functions. Every path is relative to the results folder (``results_dir`` of the config),
given as the first argument; an id may be a Snakemake wildcard such as ``"{run_id}"``, so the rules' patterns
come from the same functions as the concrete paths.
"""

from __future__ import annotations

import re
from decimal import Decimal
from pathlib import Path

# ---------------------------------------------------------------------------------------------------- ids


def number_tag(value: float) -> str:
    """Short, filename-safe, unambiguous number: 20 -> '20', 0.5 -> '0.5', 1e-3 -> '0.001'."""
    return f"{value:g}"


def exact_number_tag(value: float) -> str:
    """Filename-safe and one-to-one (the shortest decimal that reads back as the same float, never in
    exponent form): 1.3 -> '1.3', 2.0 -> '2', 1e-5 -> '0.00001'. ``number_tag``'s six digits would give
    0.1234561 and 0.1234562 one id, and its '1e-05' a '-' that splits an id."""
    return format(Decimal(repr(float(value))).normalize(), "f")


PREP_FRICTION_TAG = "pf"


def prep_friction_tag(prep_friction: float | None) -> str:
    """'' for the paper's preparation friction (None: the ids of before the choice), else '-pf<friction>'.
    Which friction is the paper's is the config's business (its schema defaults); the caller passes None."""
    return "" if prep_friction is None else f"-{PREP_FRICTION_TAG}{exact_number_tag(prep_friction)}"


def sample_id(contact_model: str, psd: str, density: str, seed: int | str,
              prep_friction: float | None = None) -> str:
    return f"{contact_model}-{psd}-{density}{prep_friction_tag(prep_friction)}-seed{seed}"


def stress_tag(stress_kind: str, stress_value: float) -> str:
    """``sstar<σ*>`` (eq 14/15, dimensionless) or ``p<kPa>kPa`` (absolute)."""
    if stress_kind == "dimensionless":
        return f"sstar{number_tag(stress_value)}"
    return f"p{number_tag(stress_value)}kPa"


def compressed_id(sample: str, stress: str) -> str:
    return f"{sample}-{stress}"


def suction_tag(suction_kpa: float) -> str:
    return number_tag(suction_kpa)


# the bridge law of the paper (capillary.model); its ids carry no law tag, so they are those of before the choice
DEFAULT_BRIDGE_LAW = "toroidal"


def law_tag(law: str) -> str:
    """'' for the paper's toroidal bridge, '-exact' for the exact Young-Laplace one."""
    return "" if law == DEFAULT_BRIDGE_LAW else f"-{law}"


def wet_state_id(compressed: str, suction: str, law: str = DEFAULT_BRIDGE_LAW) -> str:
    """A wetted state's id from its compressed state, its suction tag (a number, or a wildcard) and its bridge law."""
    return f"{compressed}-s{suction}kPa{law_tag(law)}"


def moisture_tag(suction_kpa: float | None, law: str = DEFAULT_BRIDGE_LAW) -> str:
    return "dry" if suction_kpa is None else f"wet-s{suction_tag(suction_kpa)}kPa{law_tag(law)}"


def run_id(contact_model: str, psd: str, density: str, suction_kpa: float | None, stress: str,
           seed: int | str, law: str = DEFAULT_BRIDGE_LAW, prep_friction: float | None = None) -> str:
    return (f"{contact_model}-{psd}-{density}{prep_friction_tag(prep_friction)}-{moisture_tag(suction_kpa, law)}"
            f"-{stress}-seed{seed}")


_SAMPLE = re.compile(r"^(?P<contact_model>[^-]+)-(?P<psd>[^-]+)-(?P<density>[^-]+)"
                     rf"(?:-{PREP_FRICTION_TAG}(?P<prep_friction>\d+(?:\.\d+)?))?-seed(?P<seed>\d+)")


def parse_sample_id(identifier: str) -> dict:
    """contact_model, psd, density, seed and prep_friction (None: the paper's) of a sample id (or of a state
    id, which starts with one)."""
    match = _SAMPLE.match(identifier)
    if match is None:
        raise ValueError(f"not a sample id: {identifier!r} (expected <model>-<psd>-<density>[-pf<friction>]-seed<n>)")
    friction = match["prep_friction"]
    return {**match.groupdict(), "seed": int(match["seed"]),
            "prep_friction": None if friction is None else float(friction)}


# ------------------------------------------------------------------------------------------------ layout


def _join(results: str | Path, *parts: str) -> str:
    return "/".join([str(results), *parts])


def sample_dir(results, sample: str) -> str:
    return _join(results, "samples", sample)


def prepared_restart(results, sample: str) -> str:
    return _join(results, "samples", sample, "prepared.restart")


def prepared_summary(results, sample: str) -> str:
    return _join(results, "samples", sample, "prepared.json")


def compressed_restart(results, compressed: str) -> str:
    return _join(results, "states", compressed, "compressed.restart")


def compressed_summary(results, compressed: str) -> str:
    return _join(results, "states", compressed, "compressed.json")


def wetted_restart(results, state: str) -> str:
    return _join(results, "states", state, "wetted.restart")


def wetted_summary(results, state: str) -> str:
    return _join(results, "states", state, "wetted.json")


def retention_summary(results, state: str) -> str:
    """A wetted state's row of the water-retention curve (its bridges' pendular validity)."""
    return _join(results, "retention", f"{state}.json")


def stage_summary(results, kind: str, identifier: str) -> str:
    """``kind``: prepared (a sample), compressed or wetted (a state)."""
    folder = "samples" if kind == "prepared" else "states"
    return _join(results, folder, identifier, f"{kind}.json")


def work_dir(output: str | Path, stage: str) -> str:
    """A stage's work folder (LIGGGHTS' inputs, logs, checkpoints and progress file while it runs):
    ``<stage>_work`` beside the stage's output ``output`` (its restart or summary). The stages make it; the
    status tool, its watch mode and the study-state save read it."""
    return str(Path(output).parent / f"{stage}_work")


def run_dir(results, run: str) -> str:
    return _join(results, "runs", run)


def run_file(results, run: str, name: str) -> str:
    """A file of a run's folder: ``shear/macro.txt``, ``shear/snapshots.json``, ``macro.nc``, ``analysis.nc``..."""
    return _join(results, "runs", run, name)


def shear_macro(results, run: str) -> str:
    return run_file(results, run, "shear/macro.txt")


def shear_snapshots(results, run: str) -> str:
    return run_file(results, run, "shear/snapshots.json")


def checkpoint_dir(results, run: str) -> str:
    return run_file(results, run, "checkpoints")


def log_file(results, rule: str, name: str | None = None) -> str:
    """The log of a rule's job (``logs/<rule>/<name>.log``), or of a rule with one job (``logs/<rule>.log``)."""
    return _join(results, "logs", f"{rule}.log") if name is None else _join(results, "logs", rule, f"{name}.log")


def results_file(results, name: str) -> str:
    """A study-wide output: ``summary.csv``, ``report/replication.md``, ``solver/liggghts.path``..."""
    return _join(results, name)


def study_dataset(results) -> str:
    """Every run of the study side by side in one netCDF4 file (``ftmodes.study``)."""
    return _join(results, "study.nc")


def solver_path(results) -> str:
    """The file holding the LIGGGHTS binary's path (the solver rule's output, every LIGGGHTS rule's input)."""
    return _join(results, "solver", "liggghts.path")
