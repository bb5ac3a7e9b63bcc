"""The four LIGGGHTS stages of the study (paper 2.5, 3.1, 4.1), called by scripts/*.py.

One module per stage (prepare, compress, wet, shear), the lateral servo design (servo), the shear's
checkpoints (checkpoint) and what every stage renders alike (common); this module gathers the names the
scripts, tests and benchmarks import from it (runs in progress import from here: keep every name).

Signature of every stage: ``(params, inputs, outputs, log, extra, launch)`` — see docs/data-contract.md;
``launch`` (ftmodes.solver.Launch, default one rank) says on how many MPI ranks LIGGGHTS runs: it changes
neither the rendered inputs nor the shear's checkpoint key, so a shear may resume on another rank count.
Each stage renders a template of the package's templates into a work folder next to its outputs, runs it,
checks the result and writes its outputs atomically (a failed stage leaves no complete-looking file).
"""

from __future__ import annotations

from pathlib import Path

from ftmodes.protocol import numerics
from ftmodes.protocol.checkpoint import checkpoint_key as _checkpoint_key
from ftmodes.protocol.checkpoint import latest_checkpoint
from ftmodes.protocol.common import common_values as _common_values
from ftmodes.protocol.common import stage_friction as _stage_friction
from ftmodes.protocol.common import stage_logger as _logger
from ftmodes.protocol.common import state_summary as _state_summary
from ftmodes.protocol.compress import compress_sample
from ftmodes.protocol.prepare import prepare_sample
from ftmodes.protocol.servo import acoustic_servo
from ftmodes.protocol.shear import (CONTACT_COLUMNS, MACRO_COLUMNS, MAX_OVERLAP_COLUMN, PARTICLE_COLUMNS,
                                    WALL_COLUMNS, WET_COLUMNS, shear)
from ftmodes.protocol.shear import shear_time_step as _shear_time_step
from ftmodes.protocol.wet import wet_sample


def _classes_from_params(params: dict) -> numerics.SizeClasses:
    return numerics.size_classes(params)


def prepare_and_compress(sample_params: dict, work: Path, stress_kind: str = "dimensionless",
                         stress_value: float = 0.001) -> Path:
    """A sample prepared and compressed in ``work`` as the workflow's two rules make it (``p.restart`` and
    ``p.json``, then ``c.restart`` and ``c.json``; logs in ``work/log``); the compressed restart. For tests and
    benchmarks that shear a small state of their own."""
    work = Path(work)
    prepared = {"restart": work / "p.restart", "summary": work / "p.json"}
    prepare_sample(sample_params, {}, prepared, work / "log", {})
    compress_sample({**sample_params, "stress_kind": stress_kind, "stress_value": stress_value}, prepared,
                    {"restart": work / "c.restart", "summary": work / "c.json"}, work / "log", {})
    return work / "c.restart"


__all__ = ["CONTACT_COLUMNS", "MACRO_COLUMNS", "MAX_OVERLAP_COLUMN", "PARTICLE_COLUMNS", "WALL_COLUMNS",
           "WET_COLUMNS", "acoustic_servo", "compress_sample", "latest_checkpoint", "prepare_and_compress",
           "prepare_sample", "shear", "wet_sample",
           # used by tests and benchmarks (bench/bench_timestep.py)
           "_checkpoint_key", "_classes_from_params", "_common_values", "_logger", "_shear_time_step",
           "_stage_friction", "_state_summary"]
