"""Render LIGGGHTS inputs from the package's templates (ftmodes/protocol/templates) and run them with
blow-up detection.

The in-script loops (templates) write a ``failure.txt`` with a diagnostic and ``quit`` when they detect a
blow-up (NaN, a wall leaving the domain, an exploding sample, a UFR that never recovers); LIGGGHTS
itself stops on lost atoms (``thermo_modify lost error``). Any of these raises :class:`BlowUpError`.
"""

from __future__ import annotations

import json
import os
import shlex
import shutil
import time
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import jinja2
import numpy as np

from ftmodes import cost_record, files, solver

# package data (pyproject.toml); a Path: the shear's checkpoint key hashes two of these files
TEMPLATE_DIR = Path(str(resources.files("ftmodes.protocol") / "templates"))


class BlowUpError(RuntimeError):
    """The simulation became unphysical; the message says how."""


@dataclass(frozen=True)
class Solver:
    """The LIGGGHTS binary of a stage and the MPI ranks it runs on (solver.Launch; 1 rank = serial)."""

    binary: Path
    launch: solver.Launch = solver.SERIAL


def solver_from_inputs(inputs: dict, launch: solver.Launch | None = None) -> Solver:
    """The rule's binary (binary_from_inputs) on ``launch``'s ranks."""
    return Solver(binary_from_inputs(inputs), launch or solver.SERIAL)


def binary_from_inputs(inputs: dict) -> Path:
    """The LIGGGHTS binary: $FTMODES_LIGGGHTS, else the path in the rule's `solver` input file."""
    if os.environ.get("FTMODES_LIGGGHTS"):
        return solver.liggghts_binary()
    path_file = inputs.get("solver") if inputs else None
    if isinstance(path_file, (list, tuple)):
        path_file = path_file[0] if path_file else None
    if path_file and Path(path_file).is_file():
        text = Path(path_file).read_text().strip()
        if text:
            return Path(text.splitlines()[-1].strip())
    return solver.liggghts_binary()


class InputInjectionError(ValueError):
    """A value would bring a line or a command of its own into a LIGGGHTS input; the message names it."""


# The LIGGGHTS commands the templates (and the package's command blocks, BLOCK_VALUES) use: every command of a
# rendered input, and every command an `if` runs, is one of these. Not among them: `shell` and `python`
# (they run programs), `include` (reads another input), `log` (moves the log).
ALLOWED_COMMANDS = frozenset({
    "atom_modify", "atom_style", "boundary", "communicate", "compute", "else", "elif", "fix", "fix_modify",
    "hard_particles", "if", "jump", "label", "neigh_modify", "neighbor", "newton", "pair_coeff", "pair_style",
    "print", "quit", "read_data", "read_restart", "run", "set", "thermo", "thermo_modify", "thermo_style",
    "timestep", "units", "unfix", "variable", "velocity", "write_data", "write_dump", "write_restart"})
# template values that are whole lines of commands, written by the package from numbers (each of their lines is
# checked as a command line); every other value is one word or expression inside a line
BLOCK_VALUES = ("cohesion_fixes", "wet_measure")
# what no value inside a line may hold: a line break or other control character (a new command), a quote (ends
# the quoted command list of an `if` and starts one of its own), `#` (comments out the rest of the line), `&`
# (continues the line), `$` (expands a variable: values are literals)
_FORBIDDEN_IN_VALUE = frozenset("\"'#&$") | {chr(c) for c in range(32)} | {chr(127), "\u2028", "\u2029", "\x85"}


def _leaf_strings(value, where: str):
    """(where, text) of every string in ``value`` (dicts, lists, tuples, paths walked through)."""
    if isinstance(value, dict):
        for key, sub in value.items():
            yield from _leaf_strings(sub, f"{where}.{key}")
    elif isinstance(value, (list, tuple)):
        for index, sub in enumerate(value):
            yield from _leaf_strings(sub, f"{where}[{index}]")
    elif isinstance(value, (str, Path)):
        yield where, str(value)


def check_values(values: dict) -> None:
    """Refuse template values that could add a line or a command to the input, naming the value."""
    for key, value in values.items():
        if key in BLOCK_VALUES and isinstance(value, str):
            for number, line in enumerate(value.splitlines(), start=1):
                check_script(line, f"template value {key!r} line {number}")
            continue
        for where, text in _leaf_strings(value, key):
            bad = sorted({c for c in text if c in _FORBIDDEN_IN_VALUE})
            if bad:
                raise InputInjectionError(
                    f"template value {where!r} = {text!r} holds {', '.join(repr(c) for c in bad)}: a value of a "
                    "LIGGGHTS input must not bring a line, a quote, a comment or a variable of its own")


def _commands_of(line: str) -> list[list[str]]:
    """The commands (as words) a line of a LIGGGHTS input runs: its own, and for `if` each quoted command
    it may run (after `then`, `else`, and an `elif`'s condition)."""
    words = shlex.split(line, comments=False, posix=True)
    if not words:
        return []
    commands = [words]
    if words[0] == "if":
        state = "condition"
        for word in words[2:]:
            if word in ("then", "else"):
                state = "commands"
            elif word == "elif":
                state = "condition"
            elif state == "condition":
                state = "commands"
            else:
                commands += _commands_of(word)
    return commands


def check_script(text: str, where: str = "input") -> None:
    """Refuse a rendered LIGGGHTS input with a line or a command no template writes: a control character
    other than a tab, a command outside ALLOWED_COMMANDS (also inside an `if`), a `jump` to another file."""
    lines, pending = [], None  # (first line number, text), a trailing `&` continuing onto the next line
    for number, line in enumerate(text.split("\n"), start=1):
        bad = sorted({c for c in line if (ord(c) < 32 and c != "\t") or c in "\x7f\x85\u2028\u2029"})
        if bad:
            raise InputInjectionError(f"{where} line {number} holds {', '.join(repr(c) for c in bad)}: {line!r}")
        start, joined = pending if pending else (number, "")
        joined += line
        if joined.rstrip().endswith("&"):
            pending = (start, joined.rstrip()[:-1] + " ")
            continue
        pending = None
        lines.append((start, joined))
    if pending:
        lines.append(pending)
    for number, line in lines:
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        try:
            commands = _commands_of(stripped)
        except ValueError as err:  # an unbalanced quote
            raise InputInjectionError(f"{where} line {number}: {err}: {line!r}") from None
        for command in commands:
            if command[0] not in ALLOWED_COMMANDS:
                raise InputInjectionError(f"{where} line {number} runs {command[0]!r}, which no template of the "
                                          f"protocol uses: {line!r}")
            if command[0] == "jump" and command[1:2] != ["SELF"]:
                raise InputInjectionError(f"{where} line {number} jumps to another file: {line!r}")


def render(template: str, values: dict) -> str:
    """``template`` rendered with ``values``, both checked (:func:`check_values`, :func:`check_script`)."""
    check_values(values)
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(str(TEMPLATE_DIR)),
                             undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True,
                             keep_trailing_newline=True)
    text = env.get_template(template).render(**values)
    check_script(text, f"{template} rendered")
    return text


def run_input(template: str, values: dict, workdir: Path, name: str, binary: Path | Solver,
              timeout_s: float, cost_record: Path | None = None) -> float:
    """Render ``template`` into ``workdir/name.in`` and run it (a Solver: on its ranks); return the wall
    time (s). The rendered input does not depend on the ranks. ``cost_record``: the stage's record
    (``cost_record``) the run appends its CPU seconds, steps, machine and date to, also when it fails."""
    workdir.mkdir(parents=True, exist_ok=True)
    failure = workdir / "failure.txt"
    failure.unlink(missing_ok=True)
    input_path = workdir / f"{name}.in"
    input_path.write_text(render(template, {**values, "workdir": str(workdir.resolve())}))
    start = time.monotonic()
    ended = "error"
    try:
        _run(input_path, workdir, workdir / f"{name}.log", workdir / f"{name}.screen", timeout_s, binary)
        ended = "ok"
    except solver.SolverError as err:
        text = str(err)
        if "Lost atoms" in text or "lost atoms" in text.lower():
            raise BlowUpError(f"LIGGGHTS lost atoms (particles left the walls): {text}") from err
        if failure.is_file():
            raise BlowUpError(failure.read_text().strip() + "\n" + text) from err
        raise
    finally:
        if cost_record is not None:
            _record_cost(cost_record, workdir / f"{name}.log", name, time.monotonic() - start, binary, ended)
    if failure.is_file():
        raise BlowUpError(f"{name}: {failure.read_text().strip()} (log {workdir / (name + '.log')})")
    return time.monotonic() - start


def _record_cost(record: Path, log: Path, name: str, wall_s: float, binary: Path | Solver, ended: str) -> None:
    """Append the run's line to its cost record; a record that cannot be written (a full disk) does not fail
    the run: the next run's backfill takes it from the log."""

    ranks = binary.launch.ranks if isinstance(binary, Solver) else 1
    try:
        cost_record.append(record, cost_record.entry(log, name, wall_s, ranks, ended, "measured"))
    except OSError:
        pass


def _run(input_path: Path, workdir: Path, log_path: Path, screen_path: Path, timeout_s: float,
         binary: Path | Solver) -> None:
    """Like ftmodes.solver.run_liggghts but with the screen going to a file: LIGGGHTS 3.8.0 writes
    mesh-reading messages with an unguarded fprintf(screen), so `-screen none` segfaults on STL walls."""
    run = binary if isinstance(binary, Solver) else Solver(Path(binary))
    cmd = run.launch.command(run.binary, ["-in", str(input_path.resolve()), "-log", str(log_path.resolve()),
                                          "-echo", "none", "-screen", str(screen_path.resolve())])
    proc = solver.run_hard_limited(cmd, workdir, timeout_s, own_group=run.launch.ranks > 1,
                                   cpu_record=solver.cpu_record_path(log_path.resolve()))
    if proc.returncode in (137, -9):
        raise solver.SolverError(f"LIGGGHTS killed after {timeout_s:.0f} s (input {input_path}); "
                                 f"log {log_path}:\n{solver.log_tail(log_path)}")
    if proc.returncode != 0:
        raise solver.SolverError(f"LIGGGHTS failed with exit code {proc.returncode} (input {input_path}); "
                                 f"log {log_path}:\n{solver.log_tail(log_path)}\n"
                                 f"{solver.log_tail(screen_path, 10)}\n{proc.stderr[-2000:]}")
    if run.launch.ranks > 1:
        solver.check_ranks(log_path, run.launch.ranks)


def parse_keyvalues(text: str) -> dict[str, float]:
    """The `key=value` tokens of a line (or text) printed by LIGGGHTS `print`: numbers as floats."""
    out: dict[str, float] = {}
    for token in text.split():
        if "=" in token:
            key, value = token.split("=", 1)
            try:
                out[key] = float(value)
            except ValueError:
                out[key] = value
    return out


def read_keyvalues(path: Path) -> dict[str, float]:
    """`key=value` tokens written by LIGGGHTS `print` to a file."""
    return parse_keyvalues(Path(path).read_text())


def _temporary_affixes(path: Path) -> tuple[str, str]:
    """The prefix and suffix of the temporary file an atomic write of ``path`` goes through."""
    return f".{path.name}.", ".tmp"


def leftover_temporaries(path: Path) -> list[Path]:
    """The temporary files that atomic writes of ``path`` killed before their rename left behind."""
    path = Path(path)
    prefix, suffix = _temporary_affixes(path)
    return sorted(path.parent.glob(f"{prefix}*{suffix}"))


def atomic_write_text(path: Path, text: str) -> None:
    path = Path(path)
    tmp = files.temporary_beside(path, *_temporary_affixes(path))
    try:
        with open(tmp, "w") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:  # a failed write (a full disk) leaves no temporary behind; a kill may
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_copy(src: Path, dst: Path) -> None:
    dst = Path(dst)
    tmp = files.temporary_beside(dst, *_temporary_affixes(dst))
    try:
        shutil.copyfile(src, tmp)
        os.replace(tmp, dst)
    except BaseException:  # as atomic_write_text
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_json(path: Path, data: dict) -> None:
    atomic_write_text(path, json.dumps(data, indent=2, sort_keys=True, default=_json_default) + "\n")


def _json_default(obj):
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj)}")
