"""Rule ``report``: the paper's figures (4–13) and the replication table from the run matrix's outputs."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any, Mapping, Sequence

from .data import load_report_data
from .figures import make_all_figures
from .replication import replication_table, write_replication

log = logging.getLogger("ftmodes.report")


def build_report(inputs: Mapping[str, Any], outputs: Mapping[str, Any], runs: Sequence[Mapping[str, Any]],
                 config: Mapping[str, Any]) -> dict[str, Any]:
    """Draw every figure the matrix supports into ``outputs["figures"]`` (PNG + PDF each) and write the
    replication table to ``outputs["replication"]`` (Markdown) and ``outputs["replication_csv"]``.

    ``inputs``: the rule's named inputs (``summary``, ``conditions``, ``pdfs``, ``macros`` and ``analyses``
    (lists, one per run), ``capillary``); ``runs``: ``Run.describe()`` of every run; ``config``: the
    validated study config. Raises RuntimeError after writing everything else if a figure failed.
    """
    if not log.handlers and not logging.getLogger().handlers:  # Snakemake script: log to stderr
        handler = logging.StreamHandler()
        handler.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
        log.addHandler(handler)
        log.setLevel(logging.INFO)
    data = load_report_data(inputs, runs, config)
    figures_dir = Path(outputs["figures"])
    figures_dir.mkdir(parents=True, exist_ok=True)
    written, errors = make_all_figures(data, figures_dir)
    table = replication_table(data)
    write_replication(table, outputs["replication"], outputs["replication_csv"])
    log.info("report: %d figure files, %d replication rows (%s)", sum(len(v) for v in written.values()),
             len(table), table["result"].str.split(":").str[0].value_counts().to_dict())
    errors += [f"replication {r.claim}: {r.result}" for r in table.itertuples() if r.result.startswith("error")]
    if errors:
        raise RuntimeError("report incomplete:\n  " + "\n  ".join(errors))
    return {"figures": written, "replication": table}
