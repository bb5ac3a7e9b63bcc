"""The study's state as part of the repository: save what a fresh clone needs, restore it into results/.

The full study runs for days, on machines whose ``results/`` may be empty when work resumes. ``save``
packs, per item of the run matrix, exactly what lets a fresh clone continue without recomputing anything
finished; ``restore`` unpacks it into an (empty or partial) results directory, never overwriting what is
there. Snakemake then plans only the unfinished work: the archives keep every file's modification time, so
an output stays newer than its inputs (and than the clone's scripts: see ``restore``), and files a finished run no longer needs (raw dumps, the shear's
LIGGGHTS output) are simply absent, which Snakemake accepts for an up-to-date downstream file.

One archive per item (``samples/<sample_id>``, ``states/<state_id>``, ``runs/<run_id>``,
``retention/<state_id>``) in ``study-state/``, with ``MANIFEST.json`` listing each archive's content, size and
digest:

- a prepared sample, a compressed or wetted state: its restart file and JSON summary;
- a look of the retention curve at a wetted state: its summary (``results/retention/<state_id>.json``);
- an unfinished shear: the newest good checkpoint (restart + loop state + its digest, if it has one: a
  checkpoint whose restart is short or damaged is never saved, ftmodes.protocol.checkpoint), the key that ties it to its
  parameters, the step it was started with, the partial macro series and snapshot log and the inputs of
  earlier sessions (their count numbers the next one); each snapshot it has written is an archive of its
  own (``runs/<run_id>.snapshots/<step>``), written once, so a later save stores only the new checkpoint
  (by ``ftmodes.io.snapshot_codec``, ``.snap.xz``; one saved before it keeps its ``.tar.xz``);
- a finished run: what the report reads (``macro.nc``, ``analysis.nc``) and the shear's own small outputs
  (``macro.txt``, ``snapshots.json``), and its snapshot archives (1-1.7 MB each, 2-4 MB in tar.xz, written
  once while it ran, so keeping them adds nothing to the repository's history), from which a re-analysis rebuilds
  ``contacts.nc`` and ``particles.nc`` without DEM; not those conversions themselves (~10-30 MB a run). A
  restore leaves such a run's ``analysis.nc`` to the DAG (``DERIVED_RUN_FILES``): a fresh clone re-analyses it
  with today's analysis, and a save keeps its archive when only re-made files differ.

An archive is rewritten only when its content (names and bytes) changed, and its bytes depend only on what
it holds (sorted members, fixed owner, the files' mtimes when it was written), so an unchanged item adds
nothing to the repository, also after a restore on a new machine (which shifts the files' mtimes).

The logs a run appends to while it goes on (``APPENDED_LOGS``: a shear's partial macro series, a radius-
expansion pass's growth log) are kept beside their item's archive as plain files
(``<archive without .tar.xz>.logs/<path in results>.<k>``, in segments of ``LOG_SEGMENT_LINES`` lines, their
digests and mtime in the manifest), not inside it: each save of a running shear then writes only the segments
that changed (its new rows and those since its last checkpoint), where a new xz archive holds the whole
series again (≈ 2 MB of a shear's archive at 30 % strain), and a whole plain copy would go whole in a push
(git's thin pack does not delta a path's largest version). Copies saved whole, and archives holding their
logs inside, restore as before.
"""

from __future__ import annotations

import argparse
import errno
import fcntl
import hashlib
import io
import json
import lzma
import os
import shutil
import subprocess
import sys
import tarfile
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from ftmodes.io.dumps import DumpFormatError, read_macro
from ftmodes import layout, snakemake_lock
from ftmodes import cost_record
from ftmodes.protocol import runner
from ftmodes.protocol.checkpoint import digest_path
from ftmodes.protocol.checkpoint import file_sha256 as _file_sha256
from ftmodes.protocol.checkpoint import free_space, key_history

ARCHIVE_SUFFIX = ".tar.xz"
# a snapshot saved since 2026-12-24: ftmodes.io.snapshot_codec (exact, ~0.43 of the tar.xz bytes); one saved
# before keeps its tar.xz archive and name, restored as before and never rewritten
SNAPSHOT_SUFFIX = ".snap.xz"
MANIFEST = "MANIFEST.json"
# a save's plan while it moves its archives in place (``recover``), and the suffix of what it has not moved yet
JOURNAL = "SAVE-JOURNAL.json"
PENDING = ".pending"
DEFAULT_DIR = "study-state"
DEFAULT_CONFIG = "config/config.yaml"
# file names of the logs a stage appends to while it runs: kept as plain files beside the archive (the cost
# record, ftmodes.cost_record: one line per LIGGGHTS run, so a run's cost travels with it)
APPENDED_LOGS = ("macro.partial", "progress.txt", cost_record.RECORD_NAME)
LOGS_SUFFIX = ".logs"
# xz preset: 6 is the default; binary restart files (doubles) compress by ~2x whatever the preset.
XZ_PRESET = 6


class StudyStateError(RuntimeError):
    """A save or restore that cannot be done safely; the message names the file."""


@dataclass(frozen=True)
class Item:
    """One unit of the study's state: what it is, where it lives in results/ and which files it keeps."""

    kind: str  # "sample", "state", "run", "snapshot", "retention"
    item_id: str  # sample, state or run id; for a snapshot "<run_id>/<step>"; for a retention look its state id
    status: str  # "prepared", "prepare-partial", "compressed", "wetted", "shear-partial", "finished", "written",
    # "looked"
    files: tuple[str, ...]  # paths relative to the results dir
    detail: dict

    @property
    def archive_name(self) -> str:
        if self.kind == "snapshot":  # beside its run: written once, never changes while the run goes on
            run_id, step = self.item_id.split("/")
            return f"runs/{run_id}.snapshots/{step}{SNAPSHOT_SUFFIX}"
        if self.kind == "retention":  # as in results/: retention/<state_id>
            return f"retention/{self.item_id}{ARCHIVE_SUFFIX}"
        return f"{self.kind}s/{self.item_id}{ARCHIVE_SUFFIX}"

    @property
    def archive_names(self) -> tuple[str, ...]:
        """Every name its archive may have: a snapshot saved before the snapshot codec has a tar.xz one."""
        if self.kind == "snapshot":
            return self.archive_name, self.archive_name[:-len(SNAPSHOT_SUFFIX)] + ARCHIVE_SUFFIX
        return (self.archive_name,)

    def saved_name(self, manifest: dict) -> str:
        """The name of its archive in ``manifest`` if it has one (an old snapshot keeps its tar.xz), else the
        name a new one gets."""
        return next((n for n in self.archive_names if n in manifest["items"]), self.archive_name)

    @property
    def archived_files(self) -> tuple[str, ...]:
        """The files inside the archive: all but the appended logs."""
        return tuple(f for f in self.files if Path(f).name not in APPENDED_LOGS)

    @property
    def logs(self) -> tuple[str, ...]:
        """The appended logs, kept beside the archive (``log_copy``)."""
        return tuple(f for f in self.files if Path(f).name in APPENDED_LOGS)


def log_copy(archive_name: str, log: str) -> str:
    """Where in the state directory the plain copy of ``log`` (a path in results) of an archive lives (its
    segments: this path and ``.<k>``, :func:`log_copies`)."""
    suffix = SNAPSHOT_SUFFIX if archive_name.endswith(SNAPSHOT_SUFFIX) else ARCHIVE_SUFFIX
    return f"{archive_name[:-len(suffix)]}{LOGS_SUFFIX}/{log}"


# A log kept beside its archive is cut into segments of this many lines (the last holds the rest), each a file:
# an earlier segment of a log that grows stays byte for byte as it was, so a save writes only the segments
# that changed (a running shear's rows since its checkpoint and the new ones), whatever git's delta search
# finds (a thin pack sends a path's largest version whole, and a growing log's newest version is its largest).
LOG_SEGMENT_LINES = 2000


def log_segments(data: bytes) -> list[bytes]:
    """``data`` cut after every LOG_SEGMENT_LINES-th line (their concatenation is ``data``)."""
    lines = data.splitlines(keepends=True)
    return [b"".join(lines[k:k + LOG_SEGMENT_LINES]) for k in range(0, len(lines), LOG_SEGMENT_LINES)] or [b""]


def log_copies(archive_name: str, log: str, saved: dict) -> list[tuple[str, str]]:
    """The files (paths in the state directory) holding ``log`` of an archive, in order, each with its sha256,
    from the log's manifest record ``saved``: its segments, or one whole copy for a save before the segments."""
    base = log_copy(archive_name, log)
    if "segments" not in saved:
        return [(base, saved["sha256"])]
    return [(f"{base}.{k:04d}", sha256) for k, sha256 in enumerate(saved["segments"])]


def read_log_copy(state_dir: str | Path, archive_name: str, log: str, saved: dict) -> bytes:
    """The bytes of ``log`` as its copies beside the archive hold them."""
    return b"".join((Path(state_dir) / copy).read_bytes() for copy, _ in log_copies(archive_name, log, saved))


def listed_files(manifest: dict) -> set[str]:
    """Every file of a state directory that ``manifest`` names: the archives and their logs' copies."""
    return {name for name in manifest["items"]} | {
        copy for name, entry in manifest["items"].items() for log, saved in entry.get("logs", {}).items()
        for copy, _ in log_copies(name, log, saved)}


def _rel(results: Path, path: Path) -> str:
    return path.relative_to(results).as_posix()


def _sample_items(results: Path) -> list[Item]:
    items = []
    for sample_dir in sorted(p for p in (results / "samples").glob("*") if p.is_dir()):
        restart, summary = sample_dir / "prepared.restart", sample_dir / "prepared.json"
        if restart.is_file() and summary.is_file():
            items.append(Item("sample", sample_dir.name, "prepared",
                              (_rel(results, restart), _rel(results, summary)), {}))
        else:
            items += _partial_preparation(results, sample_dir)
    return items


def _prepare_progress(pass_dirs: list[Path]) -> tuple[list[Path], tuple[int, int] | None]:
    """The files that carry a preparation in progress (finished passes whole, the running one's newest
    checkpoint) and how far it got: (pass, step), or None if no pass has a checkpoint yet."""
    from ftmodes.protocol.prepare import latest_pass_checkpoint

    keep, progress = [], None
    for index, pass_dir in enumerate(pass_dirs, start=1):
        if (pass_dir / "pass.json").is_file():
            keep += [pass_dir / n for n in ("pass.json", "jammed.txt", "jammed.dump", "progress.txt")]
            progress = (index, int(runner.read_keyvalues(pass_dir / "jammed.txt")["step"]))
            continue
        ck = latest_pass_checkpoint(pass_dir)
        if ck is not None:
            restart = Path(ck["restart"])
            keep += [restart, restart.with_suffix(".state"), digest_path(restart),
                     pass_dir / "checkpoints" / "checkpoint_key.txt", pass_dir / "progress.txt"]
            progress = (index, int(ck["sstep"]))
        break
    return [p for p in keep if p.is_file()], progress


def _pass_dirs(results: Path, sample_id: str) -> list[Path]:
    from ftmodes.protocol.prepare import pass_dirs

    return pass_dirs(Path(layout.work_dir(layout.prepared_summary(results, sample_id), "prepare")))


def _partial_preparation(results: Path, sample_dir: Path) -> list[Item]:
    """A preparation in progress: its finished passes and the running pass's newest checkpoint."""
    keep, progress = _prepare_progress(_pass_dirs(results, sample_dir.name))
    if progress is None:
        return []
    return [Item("sample", sample_dir.name, "prepare-partial", tuple(_rel(results, p) for p in keep),
                 {"prepare_pass": progress[0], "prepare_step": progress[1]})]


def _state_items(results: Path) -> list[Item]:
    items = []
    for state_dir in sorted(p for p in (results / "states").glob("*") if p.is_dir()):
        for stage in ("wetted", "compressed"):
            restart, summary = state_dir / f"{stage}.restart", state_dir / f"{stage}.json"
            if restart.is_file() and summary.is_file():
                items.append(Item("state", state_dir.name, stage,
                                  (_rel(results, restart), _rel(results, summary)), {}))
                break
    return items


def _retention_items(results: Path) -> list[Item]:
    """The retention curve's looks at its wetted states (rule retention_state: LIGGGHTS reads each state's
    bridges without a step): their summaries, a few hundred bytes each, so that a fresh clone's report runs no
    LIGGGHTS for them. An archive of its own per look: the wetted state's archive (2.5-3 MB) stays as it was."""
    return [Item("retention", path.stem, "looked", (_rel(results, path),), {})
            for path in sorted((results / "retention").glob("*.json")) if path.is_file()]


FINISHED_RUN_FILES = ("macro.nc", "analysis.nc", "shear/macro.txt", "shear/snapshots.json")
# what the DAG re-makes of a finished run from its snapshots and shear outputs without DEM (convert_run,
# analyse_run). Where the state holds the run's snapshots, a restore leaves analysis.nc out, so that a fresh
# clone's `make report` re-analyses the run with today's analysis (a statistic added since reaches it), and a
# save does not rewrite the run's archive for re-made ones alone (the DEM outputs are what it keeps).
DERIVED_RUN_FILES = ("macro.nc", "analysis.nc")
REANALYSED_RUN_FILE = "analysis.nc"
# the shear's cost record (ftmodes.cost_record), saved with the run where it has one: a run
# finished before the record existed has none, so its archive stays as it was
SHEAR_COST_RECORD = f"shear/{cost_record.RECORD_NAME}"


def _run_items(results: Path, run_dir: Path) -> list[Item]:
    """A finished run, or an unfinished shear's checkpoint plus one item per snapshot it has written."""
    from ftmodes.protocol.stages import latest_checkpoint

    run_id = run_dir.name
    shear = run_dir / "shear"
    # finished: its shear outputs and conversion are there, and its analysis, unless the DAG is to re-make it
    # from the run's snapshots (as after a restore)
    has_snapshots = any(p.is_file() for p in (shear / "snapshots").glob("*.*.*"))
    required = [n for n in FINISHED_RUN_FILES if not (has_snapshots and n == REANALYSED_RUN_FILE
                                                       and not (run_dir / n).is_file())]
    if all((run_dir / name).is_file() for name in required):
        files = tuple(_rel(results, run_dir / name) for name in required)
        if (run_dir / SHEAR_COST_RECORD).is_file():
            files += (_rel(results, run_dir / SHEAR_COST_RECORD),)
        # its snapshots stay: a new statistic of a finished run needs them, not the run again
        return [Item("run", run_id, "finished", files, {})] + _snapshot_items(results, run_id, shear, None)
    ckdir = run_dir / "checkpoints"
    ck = latest_checkpoint(ckdir) if ckdir.is_dir() else None
    if ck is None:
        return []
    restart = Path(ck["restart"])
    keep = [restart, restart.with_suffix(".state")]
    if digest_path(restart).is_file():  # checkpoints written before digests have none
        keep.append(digest_path(restart))
    keep += [ckdir / name for name in ("checkpoint_key.txt", "macro.partial", "snapshots.log")]
    missing = [p for p in keep if not p.is_file()]
    if missing:
        raise StudyStateError(f"checkpoint of run {run_id} is incomplete: {missing[0]} is missing")
    for name in ("time_step.json", "checkpoint_key_history.txt"):  # its steps; its keys before a migration
        if (ckdir / name).is_file():
            keep.append(ckdir / name)
    keep += sorted((shear / "work").glob("shear_*.in"))
    if (run_dir / SHEAR_COST_RECORD).is_file():
        keep.append(run_dir / SHEAR_COST_RECORD)
    strain = _last_strain(ckdir / "macro.partial", int(ck["sstep"]))
    key = (ckdir / "checkpoint_key.txt").read_text().strip()
    detail = {"shear_step": int(ck["sstep"]), "axial_strain": strain, "checkpoint_key": key}
    earlier = key_history(ckdir)
    if earlier:
        detail["earlier_checkpoint_keys"] = earlier
    items = [Item("run", run_id, "shear-partial", tuple(_rel(results, p) for p in keep), detail)]
    return items + _snapshot_items(results, run_id, shear, int(ck["sstep"]))


def _snapshot_items(results: Path, run_id: str, shear: Path, up_to_step: int | None) -> list[Item]:
    """One item per snapshot step of a shear (of an unfinished one: up to its checkpoint; later ones are
    taken again on resume)."""
    by_step: dict[int, list[Path]] = {}
    for path in sorted(p for p in (shear / "snapshots").glob("*.*.*") if p.is_file()):
        step = path.name.split(".")[1]
        if step.isdigit() and (up_to_step is None or int(step) <= up_to_step):
            by_step.setdefault(int(step), []).append(path)
    return [Item("snapshot", f"{run_id}/{step}", "written", tuple(_rel(results, p) for p in paths), {})
            for step, paths in sorted(by_step.items())]


def _last_strain(macro_partial: Path, up_to_step: int) -> float | None:
    """Axial strain of the partial macro series at its checkpoint (rows after it are dropped on resume)."""
    try:
        macro = read_macro(macro_partial, complete_rows_only=True)
    except DumpFormatError:  # no complete row yet
        return None
    rows = macro[macro["step"] <= up_to_step + 0.5]
    if rows.empty or "axial_strain" not in rows:
        return None
    return float(rows["axial_strain"].iloc[-1])


def collect(results: str | Path) -> list[Item]:
    """Every item of ``results`` worth keeping, in a stable order (samples, states, runs, retention looks)."""
    results = Path(results)
    items = _sample_items(results) + _state_items(results)
    for run_dir in sorted(p for p in (results / "runs").glob("*") if p.is_dir()):
        items += _run_items(results, run_dir)
    return items + _retention_items(results)


def _read_item(results: Path, files: tuple[str, ...]) -> dict[str, tuple[bytes, os.stat_result]]:
    """Each file's bytes and stat, read once: the digest, the archive and the log copies of a save are all
    made from these bytes, so a log a running shear appends to between them cannot make them disagree."""
    contents = {}
    for name in files:
        with open(results / name, "rb") as handle:
            contents[name] = (handle.read(), os.fstat(handle.fileno()))
    return contents


def _content_digest(contents: dict[str, tuple[bytes, os.stat_result]]) -> str:
    """Hash of the files' names and bytes: what decides whether an archive must be rewritten.

    Not their mtimes: restore shifts those, and a restore followed by a save must rewrite nothing. An
    unchanged item keeps its archive and so its saved mtimes, which stay older than anything made from it
    after the restore (Snakemake's order holds)."""
    digest = hashlib.sha256()
    for name in sorted(contents):
        _name_and_bytes_into(digest, name, io.BytesIO(contents[name][0]))
    return digest.hexdigest()


def _name_and_bytes_into(digest, name: str, handle) -> None:
    digest.update(name.encode() + b"\0")
    for block in iter(lambda: handle.read(1 << 20), b""):
        digest.update(block)
    digest.update(b"\0")


def _archive_content_digest(state_dir: Path, name: str, entry: dict) -> str:
    """``_content_digest`` of what the archive ``name`` and its logs hold, read from themselves."""
    digest = hashlib.sha256()
    if name.endswith(SNAPSHOT_SUFFIX):
        members = {member: data for member, (data, _) in _decode_snapshot(state_dir / name).items()}
        for member in sorted(members):
            _name_and_bytes_into(digest, member, io.BytesIO(members[member]))
        return digest.hexdigest()
    with tarfile.open(state_dir / name, mode="r:xz") as tar:
        sources = {m.name: m for m in tar.getmembers() if m.isfile()}
        sources.update({log: io.BytesIO(read_log_copy(state_dir, name, log, saved))
                        for log, saved in entry.get("logs", {}).items()})
        for member in sorted(sources):
            source = sources[member]
            with (source if isinstance(source, io.BytesIO) else tar.extractfile(source)) as handle:
                _name_and_bytes_into(digest, member, handle)
    return digest.hexdigest()


def _decode_snapshot(archive: Path) -> dict[str, tuple[bytes, float]]:
    """The files (bytes, mtime) of a snapshot archive of ``ftmodes.io.snapshot_codec``."""
    from ftmodes.io import snapshot_codec
    try:
        return snapshot_codec.decode(archive.read_bytes())
    except snapshot_codec.SnapshotCodecError as err:
        raise StudyStateError(f"{archive}: {err}") from None


def _upgrade_content_digests(state_dir: Path, manifest: dict) -> None:
    """Manifests written before content digests left out mtimes carry ``content_sha256`` (names, bytes and
    mtimes); give each entry its ``content_digest`` from its archive, so that no archive is rewritten only
    because the digest changed its definition."""
    for name, entry in manifest["items"].items():
        if "content_digest" in entry:
            continue
        archive = state_dir / name
        if archive.is_file() and _file_sha256(archive) == entry.get("archive_sha256"):
            entry["content_digest"] = _archive_content_digest(state_dir, name, entry)
        entry.pop("content_sha256", None)


def archive_bytes(files: dict[str, tuple[bytes, float]], snapshot: bool = False) -> bytes:
    """The archive of ``files`` (name -> (bytes, mtime)): a tar.xz (sorted members, fixed owner and mode, so its
    bytes depend on the content only), or for a ``snapshot`` ``ftmodes.io.snapshot_codec``'s (exact, checked)."""
    if snapshot:
        from ftmodes.io import snapshot_codec
        return snapshot_codec.encode(files)
    buffer = io.BytesIO()
    with tarfile.open(fileobj=buffer, mode="w", format=tarfile.PAX_FORMAT) as tar:
        for name in sorted(files):
            data, mtime = files[name]
            info = tarfile.TarInfo(name)
            info.size, info.mtime, info.mode = len(data), mtime, 0o644
            tar.addfile(info, io.BytesIO(data))
    return lzma.compress(buffer.getvalue(), preset=XZ_PRESET)


def _write_archive(contents: dict[str, tuple[bytes, os.stat_result]], files: tuple[str, ...], target: Path,
                   snapshot: bool = False) -> None:
    """The archive of ``files`` (``archive_bytes``) into ``target``."""
    _write_synced(target, archive_bytes({name: (contents[name][0], contents[name][1].st_mtime) for name in files},
                                        snapshot))


def _write_synced(path: Path, payload: bytes) -> None:
    """``payload`` into ``path``, on the disk before this returns (a later rename must not expose less)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        with open(path, "wb") as handle:
            handle.write(payload)
            handle.flush()
            os.fsync(handle.fileno())
    except OSError as err:  # a failed write does not name its file
        raise OSError(err.errno, err.strerror, str(path)) from err


def _sync_dir(folder: Path) -> None:
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextmanager
def _locked(folder: Path, what: str, create: bool = True):
    """Hold an exclusive lock on the directory ``folder`` (flock: released when the process dies, so a killed
    save leaves no stale lock); a second save, restore or show of it stops at once, naming it. A folder
    that does not exist and is not to be created has nothing to guard."""
    if not folder.is_dir() and not create:
        yield
        return
    folder.mkdir(parents=True, exist_ok=True)
    fd = os.open(folder, os.O_RDONLY)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise StudyStateError(f"{folder} is in use by another study_state save, restore or show ({what} "
                                  "not started; nothing was touched)") from None
        yield
    finally:
        os.close(fd)


def recover(state_dir: str | Path) -> list[str]:
    """Finish or undo a save that was interrupted (its journal says which); returns what was done.

    A save writes its archives and its manifest under pending names, then the journal, then renames the new
    manifest over the old one: the commit point. Before it, the old state stands and the pending files are
    dropped (rolled back); after it, the pending archives are moved in place and the removed ones deleted
    (rolled forward). Either way the state directory ends as one consistent state."""
    state_dir = Path(state_dir)
    journal, lines = state_dir / JOURNAL, []
    if not state_dir.is_dir():
        return lines
    if journal.is_file():
        plan = json.loads(journal.read_text())
        manifest = state_dir / MANIFEST
        if manifest.is_file() and _file_sha256(manifest) == plan["manifest_sha256"]:
            for pending, final in plan["moves"]:
                if (state_dir / pending).is_file():
                    os.replace(state_dir / pending, state_dir / final)
            for name in plan["removals"]:
                (state_dir / name).unlink(missing_ok=True)
            lines.append(f"recovered an interrupted save: rolled forward ({len(plan['moves'])} archives moved in place)")
        else:
            lines.append("recovered an interrupted save: rolled back (its manifest was not committed)")
        _sync_dir(state_dir)
        journal.unlink()
    # pending files of a save killed before its journal: no manifest names them
    # (and the journal's own temporary file, of a save killed while it wrote the journal)
    for stray in [p for pattern in ("*" + PENDING, f"*{ARCHIVE_SUFFIX}.tmp", f"*{SNAPSHOT_SUFFIX}.tmp")
                  for p in sorted(state_dir.rglob(pattern))] + runner.leftover_temporaries(journal):
        stray.unlink()
        lines.append(f"dropped   {stray.relative_to(state_dir).as_posix()} (left by an interrupted save)")
    return lines


def _commit(state_dir: Path, manifest: dict, moves: list[tuple[str, str]], removals: list[str]) -> None:
    """Make the new state current: manifest, journal, the manifest's rename (the commit), then the archives."""
    text = (json.dumps(manifest, indent=1, sort_keys=True) + "\n").encode()
    _write_synced(state_dir / (MANIFEST + PENDING), text)
    runner.atomic_write_text(state_dir / JOURNAL, json.dumps(
        {"manifest_sha256": hashlib.sha256(text).hexdigest(), "moves": moves, "removals": removals}) + "\n")
    os.replace(state_dir / (MANIFEST + PENDING), state_dir / MANIFEST)
    _sync_dir(state_dir)
    recover(state_dir)


# what every entry of the manifest holds, and of which type (a hand-edited manifest is refused naming the entry)
ENTRY_FIELDS = {"kind": str, "id": str, "status": str, "files": list, "archive_bytes": int, "archive_sha256": str,
                "newest_mtime": (int, float)}
ENTRY_KINDS = ("sample", "state", "run", "snapshot", "retention")


def _manifest_problem(manifest) -> str | None:
    """What in a manifest no save writes (a hand edit), naming the entry and the field, or None."""
    if not isinstance(manifest, dict) or not isinstance(manifest.get("items"), dict):
        return "no 'items' object at its top"
    for name, entry in manifest["items"].items():
        if not isinstance(entry, dict):
            return f"entry {name!r} is not an object"
        for field, kind in ENTRY_FIELDS.items():
            if field not in entry:
                return f"entry {name!r} has no field {field!r}"
            if not isinstance(entry[field], kind) or isinstance(entry[field], bool):
                return f"entry {name!r}: field {field!r} is {entry[field]!r}, not of the type a save writes"
        if entry["kind"] not in ENTRY_KINDS:
            return f"entry {name!r}: field 'kind' is {entry['kind']!r}, not one of {', '.join(ENTRY_KINDS)}"
        if not all(isinstance(f, str) for f in entry["files"]):
            return f"entry {name!r}: field 'files' holds a value that is not a path"
        logs = entry.get("logs", {})
        if not isinstance(logs, dict) or not all(
                log in entry["files"] and isinstance(v, dict) and isinstance(v.get("sha256"), str)
                and isinstance(v.get("mtime"), (int, float))
                and (isinstance(v.get("segments", []), list) and v.get("segments", [""])
                     and all(isinstance(d, str) for d in v.get("segments", [])))
                for log, v in logs.items()):
            return (f"entry {name!r}: field 'logs' is not what a save writes (a file of the entry: sha256, mtime, "
                    "the segments' sha256)")
        if entry["kind"] == "snapshot" and entry["id"].count("/") != 1:
            return f"entry {name!r}: field 'id' is {entry['id']!r}, not '<run_id>/<step>'"
        names = Item(entry["kind"], entry["id"], entry["status"], (), {}).archive_names
        if name not in names:
            return f"entry {name!r}: its kind and id ({entry['kind']} {entry['id']}) make the archive {names[0]!r}"
    return None


def read_manifest(state_dir: str | Path) -> dict:
    path = Path(state_dir) / MANIFEST
    if not path.is_file():
        return {"items": {}}
    try:
        manifest = json.loads(path.read_text())
    except json.JSONDecodeError as err:
        raise StudyStateError(f"{path}: not valid JSON ({err})") from err
    problem = _manifest_problem(manifest)
    if problem is not None:
        raise StudyStateError(f"{path}: {problem} (edited by hand? check it out again from the repository); "
                              "nothing was done")
    return manifest


def item_parameters(config: dict | None, kind: str, item_id: str) -> dict | None:
    """The parameters the workflow gives the stage that makes this item under ``config`` (a validated
    config; the params of its rule, as JSON reads them back), or None (no config, a snapshot, or an item
    the config's matrix does not hold)."""
    from ftmodes import config as ftconfig
    if config is None:
        return None
    params = None
    if kind == "sample" and item_id in (samples := ftconfig.sample_table(config)):
        params = ftconfig.prepare_parameters(config, samples[item_id])
    elif kind == "state" and item_id in (states := ftconfig.state_table(config)):
        state = states[item_id]
        params = (ftconfig.compress_parameters if state.suction_kpa is None else ftconfig.wet_parameters)(config, state)
    elif kind == "run" and item_id in (runs := ftconfig.run_table(config)):
        params = ftconfig.shear_parameters(config, runs[item_id])
    return None if params is None else json.loads(json.dumps(params, sort_keys=True, default=str))


def _differences(saved, now, prefix: str = "") -> list[str]:
    """The dotted keys whose values differ, with both values."""
    if isinstance(saved, dict) and isinstance(now, dict):
        found = []
        for key in sorted(set(saved) | set(now)):
            name = f"{prefix}.{key}" if prefix else str(key)
            if key not in saved or key not in now:
                found.append(f"{name} {'absent' if key not in saved else json.dumps(saved[key])} -> "
                             f"{'absent' if key not in now else json.dumps(now[key])}")
            else:
                found += _differences(saved[key], now[key], name)
        return found
    return [] if saved == now else [f"{prefix} {json.dumps(saved)} -> {json.dumps(now)}"]


def save(results: str | Path, state_dir: str | Path = DEFAULT_DIR, config: dict | None = None) -> list[str]:
    """Pack every item of ``results`` into ``state_dir``; returns one line per item saying what changed.

    ``config`` (validated): each archive written records the parameters its stage had (``item_parameters``),
    against which ``restore`` checks the config it restores for.

    Items no longer in ``results`` keep their archive (a partial results dir must not erase the study);
    an item that moved on (a shear that finished, a new checkpoint) replaces its own archive. Atomic: an
    interruption at any instant leaves the old state or the new one (``recover``, run first by every
    command).
    """
    results, state_dir = Path(results), Path(state_dir)
    if not results.is_dir():
        raise StudyStateError(f"results directory {results} does not exist")
    with _locked(state_dir, "save"):
        try:
            return _save(results, state_dir, config)
        except OSError as err:
            if err.errno != errno.ENOSPC:
                raise
            recover(state_dir)  # undo what was not committed; drops the pending archives
            raise StudyStateError(f"no space left for the save into {state_dir} ({err.filename}; "
                                  f"{free_space(state_dir)}): nothing was committed, the saved state is the "
                                  "one before; free space and run the save again") from err


def _save(results: Path, state_dir: Path, config: dict | None = None) -> list[str]:
    lines = recover(state_dir)
    manifest = read_manifest(state_dir)
    _upgrade_content_digests(state_dir, manifest)
    items = collect(results)
    moves, removals = [], []
    for item in items:
        if item.kind == "run" and item.status == "shear-partial":
            lines += _drop_superseded_snapshots(state_dir, manifest, item, removals)
    with_snapshots = _runs_with_saved_snapshots(manifest, items)
    for item in items:
        contents = _read_item(results, item.files)
        digest = _content_digest(contents)
        name = item.saved_name(manifest)
        entry = manifest["items"].get(name, {})
        if (entry.get("content_digest") == digest and (state_dir / name).is_file()
                and all((state_dir / copy).is_file() for log, saved in entry.get("logs", {}).items()
                        for copy, _ in log_copies(name, log, saved))):
            lines.append(f"unchanged {name} ({item.status})")
            continue
        if _only_derived_files_changed(state_dir, name, entry, item, contents, with_snapshots):
            lines.append(f"unchanged {name} ({item.status}; its re-made {', '.join(DERIVED_RUN_FILES)} not saved: "
                         f"a restore re-makes them from its snapshots)")
            continue
        pending = name + PENDING
        _write_archive(contents, item.archived_files, state_dir / pending, snapshot=name.endswith(SNAPSHOT_SUFFIX))
        moves.append((pending, name))
        size = (state_dir / pending).stat().st_size
        logs = {}
        for log in item.logs:
            segments = [(f"{log_copy(name, log)}.{k:04d}", data) for k, data in enumerate(log_segments(contents[log][0]))]
            for copy, data in segments:  # a segment already there as it is stays untouched
                if not ((state_dir / copy).is_file() and (state_dir / copy).read_bytes() == data):
                    _write_synced(state_dir / (copy + PENDING), data)
                    moves.append((copy + PENDING, copy))
            logs[log] = {"sha256": hashlib.sha256(contents[log][0]).hexdigest(), "mtime": contents[log][1].st_mtime,
                         "segments": [hashlib.sha256(data).hexdigest() for _, data in segments]}
        kept = {copy for log, saved in logs.items() for copy, _ in log_copies(name, log, saved)}
        removals += [copy for log, saved in entry.get("logs", {}).items()
                     for copy, _ in log_copies(name, log, saved) if copy not in kept]
        manifest["items"][name] = {
            "kind": item.kind, "id": item.item_id, "status": item.status, "files": list(item.files),
            "content_digest": digest, "archive_bytes": size, "archive_sha256": _file_sha256(state_dir / pending),
            "content_bytes": sum(len(data) for data, _ in contents.values()),
            "newest_mtime": max(stat.st_mtime for _, stat in contents.values()), **item.detail}
        if logs:
            manifest["items"][name]["logs"] = logs
        params = item_parameters(config, item.kind, item.item_id)
        if params is not None:
            manifest["items"][name]["params"] = params
        lines.append(f"saved     {name} ({item.status}, {size / 1e6:.2f} MB)")
    manifest["items"] = dict(sorted(manifest["items"].items()))
    _commit(state_dir, manifest, moves, removals)
    return lines


def _runs_with_saved_snapshots(manifest: dict, items: list[Item] = ()) -> set[str]:
    """The runs of which the state holds (or this save writes) snapshots: their analysis can be re-made."""
    return ({e["id"].split("/")[0] for e in manifest["items"].values() if e["kind"] == "snapshot"}
            | {i.item_id.split("/")[0] for i in items if i.kind == "snapshot"})


def _only_derived_files_changed(state_dir: Path, name: str, entry: dict, item: Item, contents: dict,
                                with_snapshots: set[str]) -> bool:
    """A finished run saved before, with snapshots in the state, whose files other than DERIVED_RUN_FILES
    are byte for byte those of its archive: only a re-made conversion or analysis differs."""
    if not (item.kind == "run" and item.status == "finished" and entry.get("status") == "finished"
            and name.endswith(ARCHIVE_SUFFIX) and (state_dir / name).is_file()
            and item.item_id in with_snapshots):
        return False
    kept = {f for f in item.files if Path(f).name not in DERIVED_RUN_FILES}
    if kept != {f for f in entry.get("files", []) if Path(f).name not in DERIVED_RUN_FILES}:
        return False
    logs = entry.get("logs", {})
    archived = kept - set(logs)
    with tarfile.open(state_dir / name, mode="r:xz") as tar:
        saved = {m.name: tar.extractfile(m).read() for m in tar.getmembers() if m.name in archived and m.isfile()}
    if set(saved) != archived or any(saved[f] != contents[f][0] for f in archived):
        return False
    return all(hashlib.sha256(contents[log][0]).hexdigest() == logs[log]["sha256"] for log in kept & set(logs))


def _saved_checkpoint_key(state_dir: Path, entry: dict) -> str | None:
    """The checkpoint key of a saved partial shear (recorded in the manifest, or read from its archive)."""
    if "checkpoint_key" in entry:
        return entry["checkpoint_key"]
    name = next((f for f in entry["files"] if f.endswith("/checkpoint_key.txt")), None)
    archive = state_dir / f"runs/{entry['id']}{ARCHIVE_SUFFIX}"
    if name is None or not archive.is_file():
        return None
    with tarfile.open(archive, mode="r:xz") as tar:
        return tar.extractfile(name).read().decode().strip()


def _drop_superseded_snapshots(state_dir: Path, manifest: dict, item: Item, removals: list[str]) -> list[str]:
    """A shear that started afresh (new parameters or a re-made input state: another checkpoint key) makes
    the snapshots saved from its old start meaningless: their archives go (into ``removals``) with the save."""
    entry = manifest["items"].get(item.archive_name)
    if entry is None or entry["status"] != "shear-partial":
        return []
    old_key = _saved_checkpoint_key(state_dir, entry)
    same_run = {item.detail["checkpoint_key"], *item.detail.get("earlier_checkpoint_keys", ())}
    if old_key is None or old_key in same_run:  # the same run (re-keyed by a legacy migration at most)
        return []
    lines = []
    for name in [n for n, e in manifest["items"].items() if e["kind"] == "snapshot"
                 and e["id"].split("/")[0] == item.item_id]:
        removals.append(name)
        del manifest["items"][name]
        lines.append(f"removed   {name} (its run started afresh under another checkpoint key)")
    return lines




def _already_there(results: Path, entry: dict, interrupted: bool = False, reanalysed: bool = False) -> bool:
    """True if ``results`` holds this item as far as or further than the archive does. ``interrupted``: a
    restore of this item was killed, some of its files may be missing: only a shear that has gone further
    since counts as there. ``reanalysed``: a finished run whose analysis the DAG re-makes (it is there
    without its analysis.nc)."""
    run_dir = results / "runs" / entry["id"].split("/")[0]
    if interrupted:
        if entry["kind"] != "run" or entry["status"] == "finished":
            return False
        from ftmodes.protocol.stages import latest_checkpoint
        ck = latest_checkpoint(run_dir / "checkpoints") if (run_dir / "checkpoints").is_dir() else None
        return ck is not None and int(ck["sstep"]) > int(entry.get("shear_step", 0))
    if entry["kind"] == "snapshot":
        return all((results / f).is_file() for f in entry["files"])
    if entry["kind"] == "run" and all((run_dir / n).is_file() for n in FINISHED_RUN_FILES
                                      if not (reanalysed and n == REANALYSED_RUN_FILE)):
        return True
    if entry["kind"] == "sample" and entry["status"] == "prepare-partial":
        sample_dir = results / "samples" / entry["id"]
        if (sample_dir / "prepared.restart").is_file():
            return True
        progress = _prepare_progress(_pass_dirs(results, entry["id"]))[1]
        return progress is not None and progress >= (entry["prepare_pass"], entry["prepare_step"])
    if entry["kind"] != "run":
        return all((results / f).is_file() for f in entry["files"])
    if entry["status"] == "finished":
        return False
    from ftmodes.protocol.stages import latest_checkpoint
    ck = latest_checkpoint(run_dir / "checkpoints") if (run_dir / "checkpoints").is_dir() else None
    return ck is not None and int(ck["sstep"]) >= int(entry.get("shear_step", 0))


class RestoreRefused(StudyStateError):
    """Some archives could not be restored (named); every other one was. ``lines`` says what was done."""

    def __init__(self, message: str, lines: list[str]):
        super().__init__(message)
        self.lines = lines


def _archive_problem(state_dir: Path, name: str, entry: dict) -> str | None:
    """Why the archive ``name`` must not be restored (naming it), or None."""
    archive = state_dir / name
    if not archive.is_file():
        return f"{state_dir / MANIFEST} lists {name}, but {archive} is missing"
    copies = [(state_dir / copy, sha256) for log, saved in entry.get("logs", {}).items()
              for copy, sha256 in log_copies(name, log, saved)]
    for path, sha256 in [(archive, entry["archive_sha256"]), *copies]:
        if not path.is_file():
            return f"{state_dir / MANIFEST} lists {path.relative_to(state_dir)} for {name}, but {path} is missing"
        if _file_sha256(path) != sha256:
            return (f"{path}: digest differs from {state_dir / MANIFEST} (damaged or replaced by hand; re-save "
                    "or check it out again)")
    return None


# in results/ while a restore unpacks an item: its name (a restore killed there left that item incomplete)
RESTORING = ".study-state-restoring"
# in results/: the mtime shift of its first restore, reused by every later one (see restore)
RESTORE_SHIFT = ".study-state-shift.json"


def _restore_shift(results: Path, newest_mtime: float) -> float:
    """The seconds restored mtimes move forward: the newest saved file to now at the first restore into
    ``results``, the same shift at every later one. A later restore of an upstream item alone (its folder
    deleted, a sample restored again) then gives it the mtimes it had, older than the states already made
    from it; a new shift would make it the newest file and Snakemake would re-run all that depends on it.
    Never so far that a file would land in the future (an item saved after the first restore)."""
    now = time.time()
    record = results / RESTORE_SHIFT
    # a restore killed while it wrote the record left its temporary file
    for stale in runner.leftover_temporaries(record):
        stale.unlink(missing_ok=True)
    fresh = max(0.0, now - newest_mtime)
    try:
        return min(float(json.loads(record.read_text())["shift_s"]), fresh)
    except (OSError, ValueError, KeyError, TypeError):  # the first restore (or an unreadable record)
        runner.atomic_write_json(record, {"shift_s": fresh})
        return fresh


def _extract(state_dir: Path, name: str, entry: dict, results: Path, shift: float,
             left_out: set[str] = frozenset()) -> None:
    """Unpack the archive ``name`` of ``state_dir`` (and its logs beside it) into ``results`` file by file, each under a temporary
    name renamed into place (a killed restore leaves no partial file under a real name), with its saved
    mtime moved by ``shift``; the members ``left_out`` are not unpacked."""
    archive, root = state_dir / name, results.resolve()

    def place(member: str, source, mtime: float) -> None:
        target = results / member
        if not target.resolve().is_relative_to(root):
            raise StudyStateError(f"{archive}: member {member} points outside {results}")
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = target.with_name(f".{target.name}.restoring")
        with open(tmp, "wb") as handle:
            shutil.copyfileobj(source, handle)
        os.utime(tmp, (mtime + shift, mtime + shift))
        os.replace(tmp, target)

    logs = entry.get("logs", {})
    if name.endswith(SNAPSHOT_SUFFIX):
        members = _decode_snapshot(archive)
        bad = [m for m in members if m not in entry["files"] or m in logs]
        if bad:
            raise StudyStateError(f"{archive}: member {bad[0]} is not a file of its entry in {MANIFEST}")
        for member, (data, mtime) in members.items():
            place(member, io.BytesIO(data), mtime)
    else:
        with tarfile.open(archive, mode="r:xz") as tar:
            members = tar.getmembers()
            bad = [m.name for m in members if m.name not in entry["files"] or m.name in logs or not m.isfile()]
            if bad:
                raise StudyStateError(f"{archive}: member {bad[0]} is not a file of its entry in {MANIFEST}")
            for member in members:
                if member.name in left_out:
                    continue
                with tar.extractfile(member) as source:
                    place(member.name, source, member.mtime)
    for log, saved in logs.items():
        place(log, io.BytesIO(read_log_copy(state_dir, name, log, saved)), saved["mtime"])


def _parameter_problem(state_dir: Path, name: str, entry: dict, config: dict | None, config_name: str) -> str | None:
    """Why the archive ``name``, saved with other parameters than ``config`` gives its stage now (a state
    from another commit), must not be restored, naming the keys; None if they agree or cannot be compared
    (an entry saved without them, an item the config does not hold)."""
    from ftmodes.config import with_caps_held
    now = item_parameters(config, entry["kind"], entry["id"])
    if "params" not in entry or now is None:
        return None
    saved, now = with_caps_held(entry["params"]), with_caps_held(now)  # a step cap changes nothing computed
    if saved == now:
        return None
    differ = _differences(saved, now)
    what = (f"{state_dir / name}: saved with other parameters than {config_name} gives {entry['id']} now "
            f"({'; '.join(differ[:6])}{'; ...' if len(differ) > 6 else ''}): a state of another commit or config")
    if entry["kind"] == "run":
        return what + "; restored: the shear's checkpoint key decides whether it goes on or starts afresh"
    return what + ("; not restored, so its stage runs again under today's parameters (or check out the commit "
                   "the state belongs to)")


def restore(state_dir: str | Path = DEFAULT_DIR, results: str | Path = "results", config: dict | None = None,
            config_name: str = "the config") -> list[str]:
    """Unpack every archive whose item ``results`` lacks (or holds less far); returns one line per item.

    Nothing in ``results`` is overwritten by an older state: an item already there, or a shear that got
    further than its archive, is left alone. Restored files get their saved mtimes shifted to end at now, by
    the shift of the first restore into ``results`` at every later one (:func:`_restore_shift`), so that an
    upstream item restored again under the outputs made from it stays older than they are. An archive that
    is missing or does not match the manifest is refused, and so is one saved with other parameters than ``config`` (validated; named
    ``config_name`` in messages) gives its stage; the others are restored, then :class:`RestoreRefused`
    names the refused ones. A restored file that a killed Snakemake had marked incomplete (it was running
    that stage) loses the mark, so that the next Snakemake keeps it (:mod:`ftmodes.snakemake_lock`).
    """
    state_dir, results = Path(state_dir), Path(results)
    with _locked(state_dir, "restore", create=False), _locked(results, "restore"):
        lines = recover(state_dir)
        manifest = read_manifest(state_dir)
        # Snakemake re-runs a job whose script is newer than its outputs, and a fresh clone's scripts are as
        # new as the checkout: restored files are moved forward in time together, the newest to now (at the
        # first restore into results), which keeps their order (every output stays newer than its inputs).
        newest = max((entry["newest_mtime"] for entry in manifest["items"].values()), default=0.0)
        shift = _restore_shift(results, newest)
        refused = []
        # the item a killed restore was unpacking: some of its files may be there, others not
        marker = results / RESTORING
        interrupted = marker.read_text().strip() if marker.is_file() else None
        placed: list[Path] = []
        with_snapshots = _runs_with_saved_snapshots(manifest)
        for name, entry in manifest["items"].items():
            problem = _archive_problem(state_dir, name, entry)
            other = _parameter_problem(state_dir, name, entry, config, config_name) if problem is None else None
            if other is not None and entry["kind"] == "run":
                # a shear keeps its checkpoints across changes that do not change its key (its step size)
                lines.append(f"WARNING   {other}")
            elif other is not None:
                problem = other
            if problem is not None:
                refused.append(problem)
                lines.append(f"REFUSED   {name} (see below)")
                continue
            reanalysed = (entry["kind"] == "run" and entry["status"] == "finished"
                          and entry["id"] in with_snapshots)
            if _already_there(results, entry, interrupted=name == interrupted, reanalysed=reanalysed):
                lines.append(f"kept      {name} (results already hold it)")
                continue
            marker.write_text(name + "\n")
            if entry["kind"] == "run":
                # a stale partial shear of another checkpoint must not mix with the restored one
                for stale in (results / "runs" / entry["id"] / "checkpoints").glob("ckpt.*"):
                    stale.unlink()
            if entry["status"] == "prepare-partial":  # the same for a preparation's passes
                for pass_folder in _pass_dirs(results, entry["id"]):
                    for stale in (pass_folder / "checkpoints").glob("ckpt.*"):
                        stale.unlink()
            left_out = {f for f in entry["files"] if reanalysed and Path(f).name == REANALYSED_RUN_FILE}
            _extract(state_dir, name, entry, results, shift, left_out)
            placed += [results / f for f in entry["files"] if f not in left_out]
            lines.append(f"restored  {name} ({entry['status']}" + (
                f"; {REANALYSED_RUN_FILE} left to the DAG, which re-makes it from the run's snapshots)"
                if left_out else ")"))
        marker.unlink(missing_ok=True)
        # a Snakemake killed while it ran the stage of a file restored here marked that file incomplete
        cleared = snakemake_lock.clear_incomplete_marks(placed)
        if cleared is not None:
            lines.append(("WARNING   " if "left alone" in cleared else "cleared   ") + cleared)
    if refused:
        raise RestoreRefused(f"{len(refused)} archive(s) refused, the rest restored:\n" + "\n".join(refused), lines)
    return lines


# the repository's size budget (README, "The study's state travels with the repository"): its history included,
# a clone stays below this after the next results part
BUDGET_BYTES = 500_000_000


def _stored_bytes(state_dir: Path, name: str, entry: dict) -> int:
    """Bytes an entry takes in the state directory: its archive and its logs' plain copies."""
    logs = [state_dir / copy for log, saved in entry.get("logs", {}).items() for copy, _ in log_copies(name, log, saved)]
    return entry["archive_bytes"] + sum(p.stat().st_size for p in logs if p.is_file())


def _stage_of(entry: dict) -> str:
    return {"sample": "samples", "state": "states", "run": "runs", "snapshot": "snapshots",
            "retention": "retention"}[entry["kind"]]


def size_table(state_dir: str | Path, config: dict | None = None) -> dict:
    """Bytes per stage and per run (its archive, its log copies and its snapshots), and, for ``config``
    (validated), the projected size of the state of its whole matrix: the saved bytes of each item it holds
    that is done (a prepared sample, a state, a finished run), and for each one not done yet (missing or in
    progress) the mean of the done ones of its stage and PSD (else of its stage)."""
    state_dir = Path(state_dir)
    manifest = read_manifest(state_dir)
    per_stage: dict[str, int] = {}
    per_run: dict[str, dict] = {}
    for name, entry in manifest["items"].items():
        size = _stored_bytes(state_dir, name, entry)
        per_stage[_stage_of(entry)] = per_stage.get(_stage_of(entry), 0) + size
        if entry["kind"] in ("run", "snapshot"):
            run = per_run.setdefault(entry["id"].split("/")[0], {"bytes": 0, "snapshots": 0, "status": "snapshots only"})
            run["bytes"] += size
            if entry["kind"] == "snapshot":
                run["snapshots"] += 1
            else:
                run["status"] = entry["status"]
    table = {"per_stage": per_stage, "per_run": per_run, "total": sum(per_stage.values())}
    if config is None:
        return table
    from ftmodes import config as ftconfig

    done_status = {"prepared", "compressed", "wetted", "finished"}
    saved: dict[tuple[str, str], int] = {}  # (stage, id) -> bytes of a done item
    for name, entry in manifest["items"].items():
        if entry["kind"] in ("sample", "state") and entry["status"] in done_status:
            saved[(_stage_of(entry), entry["id"])] = _stored_bytes(state_dir, name, entry)
    # a finished run's bytes less its snapshots: a run not done is estimated as that plus the config's snapshot
    # count at the mean snapshot of the newest way (the snapshot codec's where any is saved: 0.4 of a tar.xz)
    snapshot_bytes: dict[str, int] = {}
    for name, entry in manifest["items"].items():
        if entry["kind"] == "snapshot":
            run_id = entry["id"].split("/")[0]
            snapshot_bytes[run_id] = snapshot_bytes.get(run_id, 0) + _stored_bytes(state_dir, name, entry)
    for run_id, run in per_run.items():
        if run["status"] == "finished":
            saved[("runs", run_id)] = run["bytes"]
    snapshots = [_stored_bytes(state_dir, n, e) for n, e in manifest["items"].items() if e["kind"] == "snapshot"]
    codec_snapshots = [_stored_bytes(state_dir, n, e) for n, e in manifest["items"].items()
                       if e["kind"] == "snapshot" and n.endswith(SNAPSHOT_SUFFIX)]
    mean_snapshot = (sum(codec_snapshots) / len(codec_snapshots) if codec_snapshots
                     else sum(snapshots) / len(snapshots) if snapshots else 0.0)
    snapshots_per_run = len(config.get("shear", {}).get("snapshot_strains", []))
    wanted = ([("samples", i) for i in ftconfig.sample_table(config)]
              + [("states", i) for i in ftconfig.state_table(config)]
              + [("states", i) for i in ftconfig.compressed_table(config) if i not in ftconfig.state_table(config)]
              + [("runs", i) for i in ftconfig.run_table(config)])
    wanted = list(dict.fromkeys(wanted))

    def psd_of(item_id: str) -> str:  # every id starts <model>-<psd>- (layout; names hold no '-')
        return item_id.split("-")[1]

    def estimate(stage: str, item_id: str) -> int | None:
        def own(i: str, b: int) -> int:  # a run's bytes without its snapshots
            return b - snapshot_bytes.get(i, 0) if stage == "runs" else b
        alike = [own(i, b) for (s, i), b in saved.items() if s == stage and psd_of(i) == psd_of(item_id)]
        alike = alike or [own(i, b) for (s, i), b in saved.items() if s == stage]
        if not alike:
            return None
        return int(sum(alike) / len(alike) + (snapshots_per_run * mean_snapshot if stage == "runs" else 0))

    known = sum(saved.get(w, 0) for w in wanted)
    missing = [w for w in wanted if w not in saved]
    guesses = [estimate(*w) for w in missing]
    table["projected"] = {"items": len(wanted), "done": len(wanted) - len(missing), "done_bytes": known,
                          "estimated_items": len(missing), "estimated_bytes": sum(g for g in guesses if g),
                          "unestimated_items": sum(g is None for g in guesses)}
    table["projected"]["total"] = known + table["projected"]["estimated_bytes"]
    table["projected"]["mean_snapshot_bytes"] = mean_snapshot
    repository = _git_pack_bytes(state_dir)
    if repository is not None:  # what is saved is in history already: what is not done comes on top
        table["projected"]["repository_now"] = repository
        table["projected"]["repository"] = repository + table["projected"]["estimated_bytes"]
    return table


def _git_pack_bytes(state_dir: Path) -> int | None:
    """The bytes of the git repository holding ``state_dir`` (packed and loose objects, ``git count-objects``),
    or None outside one (or without git)."""
    try:
        out = subprocess.run(["git", "-C", str(state_dir), "count-objects", "-v"], capture_output=True, text=True,
                             timeout=60, check=True).stdout
    except (OSError, subprocess.SubprocessError):
        return None
    counts = dict(line.split(": ", 1) for line in out.splitlines() if ": " in line)
    return 1024 * (int(counts.get("size", 0)) + int(counts.get("size-pack", 0)))


def describe(state_dir: str | Path = DEFAULT_DIR, config: dict | None = None, config_name: str = "the config") -> list[str]:
    """One line per saved item, then the bytes per stage and per run, and (with ``config``) the projected
    size of the state of its whole matrix against the repository's budget."""
    with _locked(Path(state_dir), "show", create=False):
        lines = recover(state_dir)
        manifest = read_manifest(state_dir)
        table = size_table(state_dir, config) if Path(state_dir).is_dir() else {
            "per_stage": {}, "per_run": {}, "total": 0}
    total = 0
    for name, entry in manifest["items"].items():
        total += entry["archive_bytes"]
        extra = ""
        if entry["status"] == "shear-partial":
            strain = entry.get("axial_strain")
            extra = f", shear step {entry['shear_step']}" + (f", axial strain {strain:.4f}" if strain else "")
        if entry["status"] == "prepare-partial":
            extra = f", pass {entry['prepare_pass']} at step {entry['prepare_step']}"
        lines.append(f"{name}: {entry['status']}{extra}, {entry['archive_bytes'] / 1e6:.2f} MB")
    lines.append(f"total {total / 1e6:.1f} MB in {len(manifest['items'])} archives")
    lines.append("bytes per stage (archives and their plain log copies):")
    for stage in ("samples", "states", "runs", "snapshots"):
        if stage in table["per_stage"]:
            lines.append(f"  {stage:10s} {table['per_stage'][stage] / 1e6:8.1f} MB")
    lines.append(f"  {'all':10s} {table['total'] / 1e6:8.1f} MB")
    if table["per_run"]:
        lines.append("bytes per run (its archive, log copies and snapshots):")
        for run_id, run in sorted(table["per_run"].items()):
            lines.append(f"  {run_id}: {run['bytes'] / 1e6:.1f} MB ({run['status']}, {run['snapshots']} snapshots)")
    projected = table.get("projected")
    if projected:
        lines.append(f"projected for {config_name}: {projected['total'] / 1e6:.1f} MB of state for its "
                     f"{projected['items']} samples, states and runs ({projected['done']} done: "
                     f"{projected['done_bytes'] / 1e6:.1f} MB; {projected['estimated_items']} not done, estimated "
                     f"{projected['estimated_bytes'] / 1e6:.1f} MB from the done ones of their stage and PSD"
                     + (f"; {projected['unestimated_items']} with nothing to estimate from" if projected["unestimated_items"] else "")
                     + f"; snapshots at {projected['mean_snapshot_bytes'] / 1e6:.2f} MB each)")
        if "repository" in projected:
            lines.append(f"the repository (git count-objects, history included): {projected['repository_now'] / 1e6:.1f} MB "
                         f"now, projected {projected['repository'] / 1e6:.1f} MB with the items not done; budget "
                         f"{BUDGET_BYTES / 1e6:.0f} MB" + (" (over)" if projected["repository"] > BUDGET_BYTES else ""))
        else:
            lines.append(f"budget of the repository, history included: {BUDGET_BYTES / 1e6:.0f} MB")
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m ftmodes.study_state", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for name, text in (("save", "pack results into the state directory"),
                       ("restore", "unpack the state directory into results"),
                       ("show", "list the saved items")):
        cmd = sub.add_parser(name, help=text)
        cmd.add_argument("--results", default="results", help="results directory (default: results)")
        cmd.add_argument("--state-dir", default=DEFAULT_DIR, help=f"state directory (default: {DEFAULT_DIR})")
        if name == "show":
            cmd.add_argument("--configfile", nargs="+", default=[DEFAULT_CONFIG],
                             help=f"the study whose state's size is projected, a config and its overlays "
                                  f"(default: {DEFAULT_CONFIG}; 'none': no projection)")
        else:
            cmd.add_argument("--configfile", nargs="+", default=[DEFAULT_CONFIG],
                             help=f"the study's config: save records each item's parameters under it, restore "
                                  f"refuses an item saved under others; several are laid over each other, as "
                                  f"snakemake --configfile does (default: {DEFAULT_CONFIG}; 'none': "
                                  "no parameters)")
    args = parser.parse_args(argv)
    try:
        config = None
        if args.configfile != ["none"]:
            from ftmodes import config as ftconfig
            try:
                config = ftconfig.load_config(*args.configfile)
            except (OSError, ftconfig.ConfigError) as err:
                raise StudyStateError(f"{' '.join(args.configfile)}: {err}") from err
        if args.command == "save":
            lines = save(args.results, args.state_dir, config)
        elif args.command == "restore":
            lines = restore(args.state_dir, args.results, config, " ".join(args.configfile))
        else:
            lines = describe(args.state_dir, config, " ".join(args.configfile))
    except StudyStateError as err:
        if isinstance(err, RestoreRefused):
            print("\n".join(err.lines))
        print(f"study_state: ERROR: {err}", file=sys.stderr)
        return 1
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
