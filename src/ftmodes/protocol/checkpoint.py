"""The shear's checkpoints (and the preparation's): the key that ties them to one set of parameters, one
control law and one input state; the newest good checkpoint; and the partial series cut back to it on resume.

A checkpoint is ``ckpt.<step>.restart`` (LIGGGHTS write_restart) and ``ckpt.<step>.state`` (the loop state,
printed after the restart is written). LIGGGHTS does not check its writes, so on a full disk the restart
can be short while the state file is whole. While a stage runs, :func:`sealing` proves each new restart
whole (ftmodes.io.restart) and records its size and sha256 in ``ckpt.<step>.digest``, written last; a reader
takes a checkpoint only if its restart matches its digest, or, without one (written before digests, or
killed before it was sealed), passes the structural check. A bad checkpoint is named in the log and the
previous good one is used; the two newest good ones are kept.
"""

from __future__ import annotations

import hashlib
import json
import logging
import shutil
import threading
from contextlib import contextmanager
from pathlib import Path

from ftmodes import config as ftconfig
from ftmodes.io.restart import restart_problem
from ftmodes.protocol import capillary_inputs, runner

DIGEST_SUFFIX = ".digest"
# good checkpoints kept while a stage runs: the newest, and one to fall back to if the newest is damaged later
KEEP = 2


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
    """``params`` as the checkpoint key sees them: the step-size keys at their fixed values, and the stage
    limits (``config.STAGE_CAPS``: the hard time limit of a LIGGGHTS process) at their held ones."""
    params = ftconfig.with_caps_held(params)
    shear = params.get("numerics", {}).get("shear")
    if not shear:
        return params
    fixed = {**shear, **{k: v for k, v in STEP_SIZE_KEYS.items() if k in shear}}
    return {**params, "numerics": {**params["numerics"], "shear": fixed}}


# Earlier control texts of shear.in (its snapshot block left out) from which a shear in progress may go on
# under today's: a change of the template that keeps what a checkpoint means (its loop state, its
# measurements) freezes the text it replaces here, and the runs keyed by it resume and say so
# (``claim``, ``checkpoint_key_history.txt``). Newest first.
LEGACY_CONTROLS = ("shear.2026-12-18.control.in",  # before a resume continued the lateral servos (patch 0007)
                   "shear.2026-12-17.control.in")  # before snapshots stopped shortening a run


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
        if capillary_inputs.bridge_law(params) == "exact":
            # the exact law's table: another table (a changed solver) must not continue this shear
            digest.update(capillary_inputs.exact_table_of(params)[1].encode())
    with open(restart, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def legacy_checkpoint_keys(params: dict, restart: str | Path, wet: bool) -> dict[str, str]:
    """The keys the same run had under each frozen earlier control text: {key: control name}."""
    return {checkpoint_key(params, restart, wet, legacy_control(name)): name for name in LEGACY_CONTROLS}


def file_sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def digest_path(restart: str | Path) -> Path:
    """The sidecar that proves ``restart`` whole: ``ckpt.<step>.digest`` beside ``ckpt.<step>.restart``."""
    return Path(restart).with_suffix(DIGEST_SUFFIX)


def write_digest(restart: str | Path) -> None:
    """Record the size and sha256 of ``restart`` (proven whole by the caller) in its digest sidecar."""
    restart = Path(restart)
    runner.atomic_write_json(digest_path(restart), {"bytes": restart.stat().st_size, "sha256": file_sha256(restart)})


def restart_damage(restart: str | Path) -> str | None:
    """Why the checkpoint restart ``restart`` must not be used (a sentence naming it), or None.

    With a digest: its size and sha256 must match. Without one: the structural check, as for the study's
    checkpoints written before digests existed."""
    restart = Path(restart)
    sidecar = digest_path(restart)
    if not restart.is_file():
        return f"{restart}: missing"
    if not sidecar.is_file():
        return restart_problem(restart)
    try:
        sealed = json.loads(sidecar.read_text())
        size, sha = int(sealed["bytes"]), sealed["sha256"]
    except (ValueError, KeyError, TypeError) as err:
        return f"{sidecar}: unreadable digest ({err})"
    actual = restart.stat().st_size
    if actual != size:
        return f"{restart}: {actual} bytes where its digest {sidecar.name} says {size} (cut short or replaced)"
    if file_sha256(restart) != sha:
        return f"{restart}: sha256 differs from its digest {sidecar.name} (damaged)"
    return None


def complete_checkpoints(ckdir: Path, last_key: str = "yhi") -> list[dict]:
    """The checkpoints of ``ckdir`` whose state file is whole (``last_key`` is the last value it prints) and
    whose restart exists, newest first; their restarts are not checked here."""
    found = []
    for state_path in Path(ckdir).glob("ckpt.*.state"):
        restart = state_path.with_suffix(".restart")
        if not restart.is_file():
            continue
        try:
            state = runner.read_keyvalues(state_path)
        except FileNotFoundError:  # dropped by its stage's rotation since the listing (a reader beside it)
            continue
        if last_key not in state:  # truncated state file
            continue
        found.append({**state, "restart": restart})
    return sorted(found, key=lambda ck: ck["sstep"], reverse=True)


def latest_checkpoint(ckdir: Path, last_key: str = "yhi", logger: logging.Logger | None = None,
                      usable=None) -> dict | None:
    """The newest good checkpoint: complete, its restart whole (``restart_damage``) and, with ``usable``
    (a function of the checkpoint: None, or why a resume must not start there, e.g. a shear's snapshot
    before it is not whole), usable. Each newer bad one is named in ``logger`` (default: this module's,
    which reaches stderr) as passed over."""
    logger = logger or logging.getLogger(__name__)
    for ck in complete_checkpoints(ckdir, last_key):
        try:
            damage = restart_damage(ck["restart"])
        except FileNotFoundError as err:
            damage = f"{ck['restart']}: removed while it was read ({err})"
        if damage is not None and not ck["restart"].is_file():
            # listed, then dropped by the running stage's rotation of older checkpoints (the status tool reads
            # beside it): as if it had not been listed, like a restart already gone at the listing
            continue
        if damage is None:
            reason = usable(ck) if usable is not None else None
            if reason is None:
                return ck
            logger.warning("checkpoint at step %d passed over: %s", ck["sstep"], reason)
            continue
        logger.warning("checkpoint at step %d passed over, its restart is not usable: %s", ck["sstep"], damage)
    return None


def free_space(folder: Path) -> str:
    """The free space of ``folder``'s file system, for messages about a write that did not fit."""
    return f"{shutil.disk_usage(folder).free} bytes free on the file system of {folder}"


class CheckpointWriteError(RuntimeError):
    """A checkpoint (or the files written beside it) came out incomplete: the run's outputs are not trusted."""


def _drop(restart: Path) -> None:
    for name in (restart, restart.with_suffix(".state"), digest_path(restart)):
        name.unlink(missing_ok=True)


def seal(ckdir: Path, last_key: str, logger: logging.Logger, judged: set, problems: list[str],
         keep: int = KEEP, final: bool = False, outputs=None) -> None:
    """Write the digest of every new complete checkpoint whose restart is whole, then drop the checkpoints
    older than the ``keep`` newest good ones. A restart that is not whole, a digest that cannot be written
    and (``final``: LIGGGHTS has stopped) a state file left incomplete are named once in ``logger`` and
    added to ``problems`` (``judged`` holds the restarts already seen).

    ``outputs``: what else the stage writes as it runs (a shear's snapshots; ``shear.SnapshotWatch``): its
    ``report(problems, logger)`` names each output that came out incomplete, and a checkpoint for which its
    ``unusable(ck)`` gives a reason (it comes after such an output: a resume from it would not write that
    output again) is dropped, so that the good checkpoints before it are kept."""

    def bad(message: str) -> None:
        problems.append(message)
        logger.warning("%s (%s)", message, free_space(ckdir))

    if outputs is not None:
        outputs.report(problems, logger)
    good = 0
    for ck in complete_checkpoints(ckdir, last_key):
        restart = Path(ck["restart"])
        reason = outputs.unusable(ck) if outputs is not None else None
        if reason is not None:
            logger.warning("checkpoint at step %d dropped: %s", ck["sstep"], reason)
            _drop(restart)
            continue
        if good >= keep:
            _drop(restart)
            continue
        if digest_path(restart).is_file():
            good += 1
            continue
        seen = (restart, restart.stat().st_size, restart.stat().st_mtime_ns)
        if seen in judged:  # judged bad as it is now (a rewrite changes its size or time)
            continue
        judged.add(seen)
        problem = restart_problem(restart)
        if problem is not None:
            bad(f"checkpoint at step {int(ck['sstep'])} is not usable (a resume takes the previous one): {problem}")
            continue
        good += 1
        try:
            write_digest(restart)
        except OSError as err:  # the restart is whole: a resume may take it on its structure alone
            bad(f"the digest of checkpoint {restart} could not be written ({err})")
    if final:
        complete = {Path(ck["restart"]).with_suffix(".state") for ck in complete_checkpoints(ckdir, last_key)}
        left = sorted(set(Path(ckdir).glob("ckpt.*.state")) - complete, key=lambda p: int(p.name.split(".")[1]))
        if left:
            bad(f"{len(left)} checkpoint state file(s) in {ckdir} left incomplete (steps "
                f"{', '.join(p.name.split('.')[1] for p in left)})")


@contextmanager
def sealing(ckdir: Path, last_key: str, logger: logging.Logger, poll_s: float = 1.0, outputs=None):
    """Seal the checkpoints LIGGGHTS writes into ``ckdir`` while the block runs (a thread polling every
    ``poll_s``), and once more when it ends, also on an error. A checkpoint that came out incomplete (a full
    disk: LIGGGHTS does not check its writes, and the rows it prints beside it are lost too), or an output
    of ``outputs`` (see ``seal``), raises :class:`CheckpointWriteError` once the block has ended without an
    error of its own."""
    stop, judged, problems = threading.Event(), set(), []

    def watch():
        while not stop.wait(poll_s):
            seal(ckdir, last_key, logger, judged, problems, outputs=outputs)

    thread = threading.Thread(target=watch, name=f"seal {ckdir}", daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join()
        seal(ckdir, last_key, logger, judged, problems, final=True, outputs=outputs)
    if problems:
        good = latest_checkpoint(ckdir, last_key, logger, outputs.unusable if outputs is not None else None)
        raise CheckpointWriteError(
            "; ".join(problems) + f". {free_space(ckdir)}. Its outputs are not published: free space and run it "
            f"again, it resumes from " + (f"the checkpoint at step {int(good['sstep'])}" if good else "the start"))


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
          logger: logging.Logger | None = None, legacy_keys: dict[str, str] | None = None,
          usable=None) -> dict | None:
    """The newest good checkpoint of ``ckdir`` if it belongs to ``key``; else (another key, or none yet) drop
    the old checkpoints and ``partial_files`` and record ``key``, so that a re-run with other settings (or a
    recompressed sample) starts afresh instead of resuming someone else's shear.

    ``legacy_keys`` ({key: control name}, ``legacy_checkpoint_keys``): the same run under an earlier control
    text; its checkpoints are kept and re-keyed, the old key appended to ``checkpoint_key_history.txt``.
    The checkpoints after the one taken (passed over as bad, or left incomplete by a kill) are dropped: the
    resumed run writes them again, and none of their old files may stand beside a new restart. ``usable``:
    as for ``latest_checkpoint``."""
    logger = logger or logging.getLogger(__name__)
    key_file = ckdir / "checkpoint_key.txt"
    stored = key_file.read_text().strip() if key_file.is_file() else None
    if stored is not None and stored != key and stored in (legacy_keys or {}):
        history = ckdir / KEY_HISTORY
        ck = latest_checkpoint(ckdir, last_key, logger, usable)
        line = f"{stored} {legacy_keys[stored]} until shear step {int(ck['sstep']) if ck else 0}\n"
        runner.atomic_write_text(history, (history.read_text() if history.is_file() else "") + line)
        runner.atomic_write_text(key_file, key + "\n")
        logger.warning("checkpoints of %s were made under the control text %s; the run goes on under today's "
                       "from shear step %s (recorded in %s)", ckdir, legacy_keys[stored],
                       int(ck["sstep"]) if ck else 0, KEY_HISTORY)
    elif stored != key:
        for stale in list(ckdir.glob("ckpt.*")) + list(partial_files) + [ckdir / KEY_HISTORY]:
            stale.unlink(missing_ok=True)
        runner.atomic_write_text(key_file, key + "\n")
    ck = latest_checkpoint(ckdir, last_key, logger, usable)
    after = ck["sstep"] if ck else -1
    dropped = [p for p in ckdir.glob("ckpt.*") if p.name.split(".")[1].isdigit() and int(p.name.split(".")[1]) > after]
    for stale in dropped:
        stale.unlink()
    if ck is None and any(p.suffix == ".state" for p in dropped):
        logger.warning("no usable checkpoint in %s (every one passed over, see above): starting from the beginning",
                       ckdir)
    return ck
