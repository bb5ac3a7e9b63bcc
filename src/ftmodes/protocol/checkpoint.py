"""The shear's checkpoints: the key that ties them to one set of parameters, one control law and one input
state; the newest complete checkpoint; and the partial series cut back to it on resume."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from ftmodes.protocol import capillary_inputs, runner


def control_text(template: str) -> str:
    """The shear template without its snapshot block (label snapshot .. jump SELF after_snapshot), which only
    writes files: a new dump format must not throw away a long shear's checkpoints."""
    lines, out, inside = template.splitlines(), [], False
    for line in lines:
        words = line.split()
        if words[:2] == ["label", "snapshot"]:
            inside = True
        if not inside:
            out.append(line)
        if inside and words[:3] == ["jump", "SELF", "after_snapshot"]:
            inside = False
    return "\n".join(out)


def checkpoint_key(params: dict, restart: str | Path, wet: bool) -> str:
    """sha256 of the params, the control law and the input restart file.

    Every byte hashed here is part of a running study's checkpoints: changing what goes in (or its order)
    makes every shear in progress start afresh."""
    digest = hashlib.sha256(json.dumps(params, sort_keys=True, default=str).encode())
    # the control law lives in the templates (loop, measurements incl. the UFR, wet measurements): a resumed
    # run must not switch to another one mid-shear
    digest.update(control_text((runner.TEMPLATE_DIR / "shear.in").read_text()).encode())
    digest.update((runner.TEMPLATE_DIR / "_measure.in").read_bytes())
    if wet:
        digest.update(capillary_inputs.measure_lines(params).encode())
        if capillary_inputs.bridge_law(params) == "exact":
            # the exact law's table: another table (a changed solver) must not continue this shear
            digest.update(capillary_inputs.exact_table_of(params)[1].encode())
    with open(restart, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def latest_checkpoint(ckdir: Path, last_key: str = "yhi") -> dict | None:
    """The newest complete checkpoint (its state file is written after its restart file, and ``last_key``
    is the last value it prints)."""
    best = None
    for state_path in Path(ckdir).glob("ckpt.*.state"):
        restart = state_path.with_suffix(".restart")
        if not restart.is_file():
            continue
        state = runner.read_keyvalues(state_path)
        if last_key not in state:  # truncated state file
            continue
        if best is None or state["sstep"] > best["sstep"]:
            best = {**state, "restart": restart}
    return best


def truncate_rows(path: Path, keep) -> None:
    """Keep the comment lines of ``path`` and the rows for which ``keep(line)`` holds."""
    if not path.is_file():
        return
    lines = [ln for ln in path.read_text().splitlines() if ln.strip()]
    kept = [ln for ln in lines if ln.startswith("#") or keep(ln)]
    runner.atomic_write_text(path, "\n".join(kept) + ("\n" if kept else ""))


def claim(ckdir: Path, key: str, partial_files: tuple[Path, ...], last_key: str = "yhi") -> dict | None:
    """The newest checkpoint of ``ckdir`` if it belongs to ``key``; else (another key, or none yet) drop the
    old checkpoints and ``partial_files`` and record ``key``, so that a re-run with other settings (or a
    recompressed sample) starts afresh instead of resuming someone else's shear."""
    key_file = ckdir / "checkpoint_key.txt"
    if not key_file.is_file() or key_file.read_text().strip() != key:
        for stale in list(ckdir.glob("ckpt.*")) + list(partial_files):
            stale.unlink(missing_ok=True)
        runner.atomic_write_text(key_file, key + "\n")
    return latest_checkpoint(ckdir, last_key)
