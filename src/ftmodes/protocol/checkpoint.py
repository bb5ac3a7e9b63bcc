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


# The size of the shear's time step is not part of its control law: a run may move to another step at a
# checkpoint (``shear.shear_time_step`` records where). These keys therefore enter the key at fixed values,
# the ones they had when the key was defined, so that the checkpoints made before keep their keys.
STEP_SIZE_KEYS = {"dt_safety": 1.0, "dt_max_fraction_rayleigh": 1.0, "hooke_dt_factor": 2.0}


def keyed_params(params: dict) -> dict:
    """``params`` as the checkpoint key sees them: the step-size keys at their fixed values."""
    shear = params.get("numerics", {}).get("shear")
    if not shear:
        return params
    fixed = {**shear, **{k: v for k, v in STEP_SIZE_KEYS.items() if k in shear}}
    return {**params, "numerics": {**params["numerics"], "shear": fixed}}


# Earlier control texts of shear.in (its snapshot block left out) from which a shear in progress may go on
# under today's: a change of the template that keeps what a checkpoint means (its loop state, its
# measurements) freezes the text it replaces here, and the runs keyed by it resume and say so
# (``claim``, ``checkpoint_key_history.txt``). Newest first.
LEGACY_CONTROLS = ("shear.2026-12-17.control.in",)  # before snapshots stopped shortening a run


def legacy_control(name: str) -> str:
    return (runner.TEMPLATE_DIR / "legacy" / name).read_text()


def checkpoint_key(params: dict, restart: str | Path, wet: bool, control: str | None = None) -> str:
    """sha256 of the params (step size aside: ``STEP_SIZE_KEYS``), the control law and the input restart.

    ``control``: the control text to key with (default today's shear.in; ``legacy_checkpoint_keys`` passes
    the frozen earlier ones). Every byte hashed here is part of a running study's checkpoints: changing
    what goes in (or its order) makes every shear in progress start afresh, unless the text it replaces
    goes into ``LEGACY_CONTROLS``."""
    digest = hashlib.sha256(json.dumps(keyed_params(params), sort_keys=True, default=str).encode())
    # the control law lives in the templates (loop, measurements incl. the UFR, wet measurements): a resumed
    # run must not switch to another one mid-shear, other than by a declared legacy migration
    if control is None:
        control = control_text((runner.TEMPLATE_DIR / "shear.in").read_text())
    digest.update(control.encode())
    digest.update((runner.TEMPLATE_DIR / "_measure.in").read_bytes())
    if wet:
        digest.update(capillary_inputs.measure_lines(params).encode())
    with open(restart, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def legacy_checkpoint_keys(params: dict, restart: str | Path, wet: bool) -> dict[str, str]:
    """The keys the same run had under each frozen earlier control text: {key: control name}."""
    return {checkpoint_key(params, restart, wet, legacy_control(name)): name for name in LEGACY_CONTROLS}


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


KEY_HISTORY = "checkpoint_key_history.txt"


def key_history(ckdir: Path) -> list[str]:
    """The keys a run's checkpoints had before a legacy migration, oldest first."""
    path = Path(ckdir) / KEY_HISTORY
    return [line.split()[0] for line in path.read_text().splitlines() if line.strip()] if path.is_file() else []


def claim(ckdir: Path, key: str, partial_files: tuple[Path, ...], last_key: str = "yhi",
          legacy_keys: dict[str, str] | None = None, logger=None) -> dict | None:
    """The newest checkpoint of ``ckdir`` if it belongs to ``key``; else (another key, or none yet) drop the
    old checkpoints and ``partial_files`` and record ``key``, so that a re-run with other settings (or a
    recompressed sample) starts afresh instead of resuming someone else's shear.

    ``legacy_keys`` ({key: control name}, ``legacy_checkpoint_keys``): the same run under an earlier control
    text; its checkpoints are kept and re-keyed, the old key appended to ``checkpoint_key_history.txt``."""
    key_file = ckdir / "checkpoint_key.txt"
    stored = key_file.read_text().strip() if key_file.is_file() else None
    if stored is not None and stored != key and stored in (legacy_keys or {}):
        history = ckdir / KEY_HISTORY
        ck = latest_checkpoint(ckdir, last_key)
        line = f"{stored} {legacy_keys[stored]} until shear step {int(ck['sstep']) if ck else 0}\n"
        runner.atomic_write_text(history, (history.read_text() if history.is_file() else "") + line)
        runner.atomic_write_text(key_file, key + "\n")
        if logger is not None:
            logger.warning("checkpoints of %s were made under the control text %s; the run goes on under "
                           "today's from shear step %s (recorded in %s)", ckdir, legacy_keys[stored],
                           int(ck["sstep"]) if ck else 0, KEY_HISTORY)
        return ck
    if stored != key:
        for stale in list(ckdir.glob("ckpt.*")) + list(partial_files) + [ckdir / KEY_HISTORY]:
            stale.unlink(missing_ok=True)
        runner.atomic_write_text(key_file, key + "\n")
    return latest_checkpoint(ckdir, last_key)
