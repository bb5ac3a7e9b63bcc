"""Stage 4, conventional triaxial shear at constant σ3 (paper 3.1 / 4.1) to ``shear.target_axial_strain``
under the UFR bound, with checkpoints (template shear.in; its control loop is in the template, the lateral
servo's design in ftmodes.protocol.servo, the checkpoint logic in ftmodes.protocol.checkpoint)."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from ftmodes import solver
from ftmodes.io import binary_dump
from ftmodes.io.dumps import DumpFormatError, read_dump, read_macro
from ftmodes import cost_record
from ftmodes.protocol import capillary_inputs, checkpoint, geometry, numerics, runner, servo
from ftmodes.protocol.common import (box_dims, common_values, length_limits, servo_walls, stage_friction,
                                     stage_logger, state_summary)

MACRO_COLUMNS = ["step", "time", "axial_strain", "volumetric_strain", "sigma1", "sigma2", "sigma3", "p", "q",
                 "stress_ratio", "void_ratio", "ufr", "coordination_number", "loading",
                 "sigma2_interval_mean", "sigma3_interval_mean"]
WET_COLUMNS = ["degree_of_saturation", "n_bridges"]
# shears whose step rests on the largest overlap (numerics.shear.hertz_dt = contact_stiffness) record it
MAX_OVERLAP_COLUMN = "max_overlap"
CONTACT_COLUMNS = ["x_i", "y_i", "z_i", "x_j", "y_j", "z_j", "id_i", "id_j", "periodic", "fx", "fy", "fz",
                   "fnx", "fny", "fnz", "ftx", "fty", "ftz", "delta", "cpx", "cpy", "cpz"]
WALL_COLUMNS = ["cpx", "cpy", "cpz", "x_i", "y_i", "z_i", "mesh_id", "tri_id", "id_i", "fx", "fy", "fz",
                "fnx", "fny", "fnz", "ftx", "fty", "ftz"]
PARTICLE_COLUMNS = ["id", "type", "radius", "x", "y", "z", "fx", "fy", "fz"]


def state_step_rule(params: dict) -> bool:
    """True if this shear's step comes from its state's contact stiffness (Hertz only: a Hooke contact's
    stiffness does not depend on the state)."""
    return params["contact_model"] == "hertz" and params["numerics"]["shear"]["hertz_dt"] == "contact_stiffness"


def macro_columns(params: dict) -> list[str]:
    """The columns shear.in prints to the run's macro series."""
    wet = params.get("suction_kpa") is not None
    return MACRO_COLUMNS + (WET_COLUMNS if wet else []) + ([MAX_OVERLAP_COLUMN] if state_step_rule(params) else [])


def shear_time_step(params: dict, restart: str | Path, box: dict, values: dict, work: Path, ckdir: Path,
                    binary: Path, resumed: bool, logger, resume_step: int | None = None) -> dict:
    """The shear's time step, what it rests on and where it changed (``history``).

    The rule (``numerics.hertz_state_time_step`` on the starting state, ``numerics.hooke_shear_time_step``,
    or the Rayleigh step) is stored beside the checkpoints. A run resumed at shear step ``resume_step`` keeps
    its step while the rule gives the same one; when the rule now gives another (a changed step-size key),
    the run moves to it at that checkpoint, never silently: the log says so and ``history`` lists every
    step with the shear step it started at (the macro series' time column follows it: ``macro_time``).
    """
    if params["contact_model"] == "hooke":
        rule = numerics.hooke_shear_time_step(params)
        logger.info("shear: dt=%.4e s, %.2f x the Hooke step of the other stages (damped limit %.4e s, %s)",
                    rule["dt"], rule["hooke_dt_factor"], rule["stability_limit"], rule["limiting_mode"])
    elif not state_step_rule(params):
        rule = {"dt": float(values["dt"]), "rule": "rayleigh"}
    else:
        dump = work / "state_positions.dump"
        runner.run_input("state_positions.in", {**values, "read_restart": str(Path(restart).resolve()),
                                                "dump_out": str(dump.resolve())},
                         work, "state_positions", binary, params["numerics"]["timeout_s"])
        atoms = read_dump(dump).table
        rule = numerics.hertz_state_time_step(params, atoms["radius"].to_numpy(),
                                              atoms[["x", "y", "z"]].to_numpy(), box,
                                              float(params["numerics"]["shear"]["wall_damping_scale"]))
        rule["rule"] = "contact_stiffness"
        logger.info("shear: the rule gives dt=%.4e s from the contact stiffness (%.2f x the Rayleigh step; "
                    "stability limit %.4e s, %s mode; largest overlap %.3e m, valid up to %.3e m)", rule["dt"],
                    rule["dt"] / rule["dt_rayleigh"], rule["stability_limit"], rule["limiting_mode"],
                    rule["max_pair_overlap_m"], rule["overlap_limit_m"])
    return _settle_time_step(rule, ckdir / "time_step.json", resume_step if resumed else None, logger)


def step_history(stored: dict) -> list[dict]:
    """Each step a run used and the shear step it started at (a record made before steps could change holds
    only its one step)."""
    return stored.get("history") or [{"from_shear_step": 0, "dt": float(stored["dt"])}]


def _settle_time_step(rule: dict, stored: Path, resume_step: int | None, logger) -> dict:
    history = [{"from_shear_step": 0, "dt": rule["dt"]}]
    if resume_step is not None and stored.is_file():
        # steps recorded after the checkpoint resumed from belong to rows that the resume drops
        history = [h for h in step_history(json.loads(stored.read_text())) if h["from_shear_step"] <= resume_step]
        current = float(history[-1]["dt"])
        if abs(current - rule["dt"]) <= 1e-12 * rule["dt"]:
            rule = {**rule, "dt": current}
        else:
            logger.warning("shear: the time step moves from %.4e s to %.4e s (x %.3f) at the checkpoint of shear "
                           "step %d: the step rule's settings changed (numerics.shear); earlier rows keep theirs",
                           current, rule["dt"], rule["dt"] / current, resume_step)
            history.append({"from_shear_step": int(resume_step), "dt": rule["dt"]})
    rule = {**rule, "history": history}
    runner.atomic_write_json(stored, rule)
    return rule


def macro_time(steps: np.ndarray, history: list[dict], dt_rounding=lambda dt: float(f"{dt:.9e}")) -> np.ndarray:
    """Simulated shear time at each shear step under a piecewise-constant step (``step_history``), with each
    step as LIGGGHTS was given it (``dt_rounding``)."""
    steps = np.asarray(steps, dtype=float)
    time = np.zeros_like(steps)
    t_start = 0.0
    for index, segment in enumerate(history):
        start = segment["from_shear_step"]
        end = history[index + 1]["from_shear_step"] if index + 1 < len(history) else np.inf
        dt = dt_rounding(segment["dt"])
        inside = (steps >= start) & (steps < end) if index + 1 < len(history) else steps >= start
        time[inside] = t_start + (steps[inside] - start) * dt
        t_start += (end - start) * dt if np.isfinite(end) else 0.0
    return time


def publish_macro(partial: Path, out: Path, history: list[dict]) -> None:
    """The finished series as the rule's output. shear.in prints the time as shear step x the session's
    step, right for a run that kept one step; after a change of step the rows from the change on get the
    time the steps really add up to (``macro_time``)."""
    if len(history) == 1:
        runner.atomic_copy(partial, out)
        return
    first_change = history[1]["from_shear_step"]
    lines = partial.read_text().splitlines()
    later = [i for i, line in enumerate(lines) if line.split() and not line.startswith("#")
             and float(line.split()[0]) > first_change]
    times = macro_time(np.array([float(lines[i].split()[0]) for i in later]), history)
    for index, time_s in zip(later, times):
        words = lines[index].split()
        words[1] = f"{time_s:.15g}"
        lines[index] = " ".join(words)
    runner.atomic_write_text(out, "\n".join(lines) + "\n")


def local_snapshot(snapdir: Path, kind: str, step: int) -> str:
    """A `dump local` snapshot's path in snapshots.json: shear.in writes binary (.bin, patch 0005); a
    session run before that wrote "%g" text (.dump), which the converter still reads."""
    binary = f"{kind}.{step}.bin"
    if (snapdir / binary).is_file() or not (snapdir / f"{kind}.{step}.dump").is_file():
        return f"snapshots/{binary}"
    return f"snapshots/{kind}.{step}.dump"


def lateral_deviation(macro, sigma3: float, suffix: str = "") -> float:
    """The largest |σ2/σ3_target − 1|, |σ3/σ3_target − 1| of the series."""
    lateral = macro[[f"sigma2{suffix}", f"sigma3{suffix}"]].to_numpy()
    return float(np.max(np.abs(lateral / sigma3 - 1.0)))


def check_macro(path: Path, columns: list[str], target_strain: float):
    """The finished shear's macro series, checked: expected columns, steps increasing, target strain reached."""
    try:  # the shared reader checks the header, the row widths and finiteness, naming file and line
        macro = read_macro(path)
    except DumpFormatError as err:
        raise runner.BlowUpError(f"{path}: unusable macro series: {err}") from err
    if list(macro.columns) != columns:
        raise runner.BlowUpError(f"{path}: columns {list(macro.columns)} differ from the expected {columns}")
    if np.any(np.diff(macro["step"].to_numpy()) <= 0):
        raise runner.BlowUpError(f"{path}: steps not strictly increasing (duplicate rows after a resume?)")
    if macro["axial_strain"].iloc[-1] < target_strain - 1e-9:
        raise runner.BlowUpError(f"{path}: axial strain {macro['axial_strain'].iloc[-1]} < target {target_strain}")
    return macro


def _folders(outputs: dict, extra: dict) -> dict:
    shear_dir = Path(outputs["macro"]).parent
    shear_dir.mkdir(parents=True, exist_ok=True)
    folders = {"work": shear_dir / "work", "snapdir": shear_dir / "snapshots",
               "ckdir": Path(extra.get("checkpoint_dir") or shear_dir / "checkpoints")}
    for folder in folders.values():
        folder.mkdir(parents=True, exist_ok=True)
    folders.update(macro_part=folders["ckdir"] / "macro.partial", snaplog=folders["ckdir"] / "snapshots.log",
                   cost=shear_dir / cost_record.RECORD_NAME)
    return folders


def _start(params: dict, ck: dict | None, folders: dict, state0: dict, rate_cap0: float, snaps: list[float],
           restart0, logger) -> tuple[dict, dict, str | Path]:
    """The loop state shear.in starts from, its box and restart: fresh from the compressed state, or the
    checkpoint's (the partial series cut back to it)."""
    sh = params["numerics"]["shear"]
    macro_part, snaplog = folders["macro_part"], folders["snaplog"]
    if ck is None:
        for stale in (macro_part, snaplog):
            stale.unlink(missing_ok=True)
        runner.atomic_write_text(macro_part, "# " + " ".join(macro_columns(params)) + "\n")
        fraction = sh["initial_rate_fraction"] if sh["adaptive"] else sh["fixed_rate_fraction"]
        box0 = state0["box"]
        loop = {"rate": fraction * rate_cap0, "loading": 1, "npaused": 0, "snap_index": 0,
                "next_snap": snaps[0] if snaps else 1e9, "next_ckpt": sh["checkpoint_every"],
                "pos_zlo": box0["zlo"], "pos_zhi": box0["zhi"], "step_start": None}
        logger.info("shear: fresh start from %s, sigma3=%.4e Pa", restart0, float(
            state0.get("target_stress_pa", state0.get("stress_reached_pa"))))
        return loop, dict(box0), restart0
    sstep = ck["sstep"]
    checkpoint.truncate_rows(macro_part, lambda ln: float(ln.split()[0]) <= sstep + 0.5)
    checkpoint.truncate_rows(snaplog, lambda ln: runner.parse_keyvalues(ln)["step"] < sstep - 0.5)
    loop = {k: ck[k] for k in ("rate", "loading", "npaused", "snap_index", "next_snap", "pos_zlo", "pos_zhi")}
    loop.update(next_ckpt=sstep + sh["checkpoint_every"], step_start=int(ck["step_start"]))
    box = {"xlo": ck["xlo"], "xhi": ck["xhi"], "ylo": ck["ylo"], "yhi": ck["yhi"],
           "zlo": ck["pos_zlo"], "zhi": ck["pos_zhi"]}
    logger.info("shear: resuming from checkpoint %s (shear step %d)", ck["restart"], sstep)
    return loop, box, ck["restart"]


def servo_velocity_expressions(ids: dict) -> dict:
    """The lateral walls' velocities along their axes as shear.in reads them: the stress servo's vector holds
    the stress module's force, torque and reference point (1-9; the wall position in _measure.in), the servo's
    xcm (10-12) and, LIGGGHTS patch 0007, its velocity vcm (13-15)."""
    return {w: f"f_{ids[w]}[{13 + geometry.AXIS_OF[w[0]]}]" for w in geometry.WALLS if w[0] in "xy"}


def servo_resume(ck: dict | None, ckdir: Path, history: list[dict], ids: dict, logger) -> list[dict]:
    """The lateral servos' velocities a resumed session starts from (``fix_modify ...
    servo/integral_from_velocity``, LIGGGHTS patch 0007): the PI integral is in no restart file, and from
    zero the lateral stress swung 13-18 % off target after every resume while it rebuilt the wall speed the
    dilating sample needs.

    A checkpoint written since 2026-12-18 records each wall's velocity (``vel_<wall>``). One written before
    does not: the walls' mean velocity since the checkpoint before it (the two newest are kept) stands in,
    at the step that interval ran at (``history``). Without either, the servos start from rest, as before."""
    if ck is None:
        return []
    lateral = [w for w in geometry.WALLS if w[0] in "xy"]
    velocity, source = {}, None
    if all(f"vel_{w}" in ck for w in lateral):
        velocity = {w: float(ck[f"vel_{w}"]) for w in lateral}
        source = f"the wall velocities recorded at shear step {int(ck['sstep'])}"
    else:
        earlier = [c for c in checkpoint.complete_checkpoints(ckdir) if c["sstep"] < ck["sstep"]]
        if earlier:
            prev = earlier[0]
            dt = float([h for h in history if h["from_shear_step"] <= prev["sstep"]][-1]["dt"])
            span = (ck["sstep"] - prev["sstep"]) * float(f"{dt:.9e}")
            velocity = {w: (float(ck[w]) - float(prev[w])) / span for w in lateral}
            source = (f"the walls' mean velocities between the checkpoints of shear steps {int(prev['sstep'])} and "
                      f"{int(ck['sstep'])} (a checkpoint from before the servo state was recorded)")
    if not velocity:
        logger.warning("shear: no wall velocities at the checkpoint of shear step %d and no earlier checkpoint: the "
                       "lateral servos start from rest", int(ck["sstep"]))
        return []
    logger.info("lateral servo: resumed from %s: %s m/s", source,
                " ".join(f"{w} {v:.4e}" for w, v in velocity.items()))
    resume = []
    for w in lateral:
        vector = ["0", "0", "0"]
        vector[geometry.AXIS_OF[w[0]]] = f"{velocity[w]:.15g}"
        resume.append({"id": ids[w], "velocity": vector})
    return resume


def resumed_cohesion(cohesion: str) -> str:
    """The cohesion model of a resumed wet session: its bridges are in the checkpoint's contact history, so
    none may form at the re-issued pair style (``form_initial_bridges`` is on by default, for wetting). Before
    2026-12-18 a resume re-wetted every pair within its rupture distance (the loose wet 10 kPa shear: +424
    bridges, +1.4 %, at 5.59 %), the UFR rose above its bound and loading paused for seven checks."""
    return f"{cohesion} form_initial_bridges off"


def _servo_speed_limit(params: dict, rate_cap0: float, lz0: float, values: dict, dt: float) -> float:
    """The lateral walls' speed limit, checked against what LIGGGHTS' servo accepts (skin / 2 dt)."""
    sh = params["numerics"]["shear"]
    vel_max = sh["servo_speed_factor"] * rate_cap0 * 0.5 * lz0
    skin = float(values["skin"])
    if vel_max >= skin / (2.0 * dt):  # LIGGGHTS' servo refuses this; say which keys make it so, before running
        raise numerics.NumericsError(
            f"lateral servo speed limit {vel_max:.3g} m/s >= skin/(2 dt) = {skin / (2 * dt):.3g} m/s: lower "
            f"numerics.shear.servo_speed_factor ({sh['servo_speed_factor']}) or numerics.shear.inertial_number_max "
            f"({sh['inertial_number_max']}), or raise numerics.skin_diameters")
    return vel_max


def _loop_values(params: dict, loop: dict, folders: dict, sigma3: float, box0: dict, snaps: list[float],
                 step_rule: dict, dt: float) -> dict:
    """shear.in's values for the control loop, the measurements, snapshots and checkpoints."""
    sh = params["numerics"]["shear"]
    dims0 = box_dims(box0)
    lz0, vbox0 = float(dims0[2]), float(np.prod(dims0))
    target_strain = float(params["shear"]["target_axial_strain"])
    ufr_limit = float(params["shear"]["ufr_limit"])
    wet = params.get("suction_kpa") is not None
    max_len, min_len = length_limits(box0, params)
    fmt = lambda v: f"{v:.15g}"  # noqa: E731
    # lateral_tolerance 0 switches the lateral rate cut off: a threshold no deviation reaches
    lateral_tolerance = sh["lateral_tolerance"] if sh["lateral_tolerance"] > 0 else 1e9
    return dict(
        wet=wet, wet_measure=capillary_inputs.measure_lines(params) if wet else "",
        step_start=loop["step_start"], dt=fmt(dt), sigma3=fmt(sigma3), lz0=fmt(lz0), vbox0=fmt(vbox0),
        inertial_max=fmt(sh["inertial_number_max"]), rho=fmt(params["material"]["particle_density_kg_m3"]),
        d_mean=fmt(params["material"]["mean_diameter_m"]), rate=fmt(loop["rate"]),
        loading=int(loop["loading"]), npaused=int(loop["npaused"]), snap_index=int(loop["snap_index"]),
        next_snap=fmt(loop["next_snap"]), next_ckpt=int(loop["next_ckpt"]), pos_zlo=fmt(loop["pos_zlo"]),
        pos_zhi=fmt(loop["pos_zhi"]), check_every=sh["check_every"], target_strain=fmt(target_strain),
        macro=str(folders["macro_part"].resolve()), max_len=fmt(max_len), min_len=fmt(min_len),
        max_evol=fmt(sh["max_volumetric_strain"]), ufr_limit=fmt(ufr_limit),
        resume_ufr=fmt(sh["resume_below"] * ufr_limit), up_ufr=fmt(sh["rate_up_below"] * ufr_limit),
        rate_up=fmt(sh["rate_up"]), rate_min_fraction=fmt(sh["rate_min_fraction"]), rate_down=fmt(sh["rate_down"]),
        lateral_rate_down=fmt(sh["lateral_rate_down"]), adaptive=bool(sh["adaptive"]),
        max_paused=sh["max_paused_checks"], snapdir=str(folders["snapdir"].resolve()),
        snaplog=str(folders["snaplog"].resolve()), snapshot_strains=[fmt(s) for s in snaps],
        ckdir=str(folders["ckdir"].resolve()), checkpoint_every=sh["checkpoint_every"],
        lateral_tolerance=fmt(lateral_tolerance), up_lateral=fmt(sh["rate_up_below"] * lateral_tolerance),
        overlap_limit=fmt(step_rule["overlap_limit_m"]) if step_rule.get("overlap_limit_m") else None)


def _snapshots(snaplog: Path, snapdir: Path, snaps: list[float]) -> list[dict]:
    """The snapshots shear.in logged, as snapshots.json lists them."""
    snapshots = []
    for line in snaplog.read_text().splitlines() if snaplog.is_file() else []:
        kv = runner.parse_keyvalues(line)
        step = int(kv["step"])
        snapshots.append({"target_strain": snaps[int(kv["index"])], "axial_strain": kv["axial_strain"],
                          "step": step, "contacts": local_snapshot(snapdir, "contacts", step),
                          "walls": local_snapshot(snapdir, "walls", step),
                          "particles": f"snapshots/particles.{step}.dump",
                          "box": {w: kv[w] for w in geometry.WALLS}})
    return snapshots


class SnapshotWatch:
    """The snapshots shear.in writes, checked as they appear (LIGGGHTS does not check its writes: on a full
    disk a snapshot comes out short and the run goes on). Each snapshot logged in ``snaplog`` is read back
    once (a binary `dump local` file's header against its size, the particle dump in full): one that is
    not whole is named with the free space of its folder (``report``), and a checkpoint written after it
    must not be resumed from, since a resume from there would not take that snapshot again (``unusable``:
    also a checkpoint whose loop state counts more snapshots taken than the log holds, one whose line was
    lost). ``checkpoint.seal`` drops such checkpoints as they are written, so that the good ones before
    the snapshot are kept; the resumed run takes the snapshot again."""

    def __init__(self, snaplog: Path, snapdir: Path, snaps: list[float]):
        self.snaplog, self.snapdir, self.snaps = Path(snaplog), Path(snapdir), snaps
        self._judged: dict[tuple, str | None] = {}
        self._reported: set[int] = set()

    def _logged(self) -> list[dict]:
        if not self.snaplog.is_file():
            return []
        logged = []
        for line in self.snaplog.read_text().splitlines():
            try:
                kv = runner.parse_keyvalues(line)
                logged.append({"index": int(kv["index"]), "step": int(kv["step"]),
                               "axial_strain": float(kv["axial_strain"])})
            except (KeyError, ValueError):  # a line cut by a full disk: that snapshot counts as not logged
                continue
        return logged

    def files(self, step: int) -> list[Path]:
        return [self.snapdir.parent / local_snapshot(self.snapdir, "contacts", step),
                self.snapdir.parent / local_snapshot(self.snapdir, "walls", step),
                self.snapdir / f"particles.{step}.dump"]

    def damage(self, step: int) -> str | None:
        """Why the snapshot of shear step ``step`` is not whole (naming the file), or None."""
        for path in self.files(step):
            if not path.is_file():
                return f"{path}: missing"
            stat = path.stat()
            seen = (str(path), stat.st_size, stat.st_mtime_ns)
            if seen not in self._judged:
                try:
                    if binary_dump.is_binary(path):
                        binary_dump.read_header(path)
                    else:
                        read_dump(path)
                    self._judged[seen] = None
                except DumpFormatError as err:
                    self._judged[seen] = str(err)
            if self._judged[seen] is not None:
                return self._judged[seen]
        return None

    def report(self, problems: list[str], logger) -> None:
        """Name each logged snapshot that is not whole, once (``problems`` and ``logger``)."""
        for snap in self._logged():
            if snap["step"] in self._reported:
                continue
            problem = self.damage(snap["step"])
            if problem is not None:
                self._reported.add(snap["step"])
                message = (f"snapshot {snap['index']} (target strain {self.snaps[snap['index']]}, shear step "
                           f"{snap['step']}) is not whole: {problem} ({checkpoint.free_space(self.snapdir)})")
                problems.append(message)
                logger.warning("%s", message)

    def unusable(self, ck: dict) -> str | None:
        """Why a resume must not start from checkpoint ``ck`` (a snapshot taken before it is not whole or
        not logged), or None. The snapshot of a checkpoint's own step is taken after it."""
        before = {s["index"]: s for s in self._logged() if s["step"] < ck["sstep"] - 0.5}
        for index in range(int(round(float(ck["snap_index"])))):
            if index not in before:
                return (f"snapshot {index} (target strain {self.snaps[index]}) was taken before it but is not "
                        f"in {self.snaplog}")
            problem = self.damage(before[index]["step"])
            if problem is not None:
                return f"snapshot {index} (shear step {before[index]['step']}) before it is not whole: {problem}"
        return None


def session_values(params: dict, ck: dict | None, folders: dict, start_restart, binary, session: int,
                   snaps: list[float], logger) -> tuple[dict, dict, dict]:
    """What shear.in is rendered with for session ``session`` of a shear (fresh, or resumed from checkpoint
    ``ck`` of ``folders['ckdir']``; its walls are written into ``folders['work']``): the template values,
    the time-step rule and the lateral servo's design. The shear stage and the benchmarks that continue a
    run's checkpoint (bench/bench_wall_patch.py) render the same input from it."""
    sh = params["numerics"]["shear"]
    work, ckdir = folders["work"], folders["ckdir"]
    state0 = state_summary(start_restart)
    wet = params.get("suction_kpa") is not None
    sigma3 = float(state0.get("target_stress_pa", state0.get("stress_reached_pa")))
    box0 = state0["box"]
    dims0 = box_dims(box0)
    rate_cap0 = numerics.inertial_rate(sh["inertial_number_max"], sigma3, params)
    loop, box, restart = _start(params, ck, folders, state0, rate_cap0, snaps, start_restart, logger)
    values = common_values(params, stage_friction(params), numerics.size_classes(params),
                           wall_damping_scale=float(sh["wall_damping_scale"]))
    step_rule = shear_time_step(params, start_restart, box0, values, work, ckdir, binary,
                                resumed=ck is not None, logger=logger,
                                resume_step=int(ck["sstep"]) if ck is not None else None)
    values["dt"] = f"{step_rule['dt']:.9e}"
    if wet and ck is not None:  # (after the step rule's look at the starting state)
        values["cohesion"] = resumed_cohesion(values["cohesion"])
    dt = float(values["dt"])
    vel_max = _servo_speed_limit(params, rate_cap0, float(dims0[2]), values, dt)
    design, servo_kp, servo_ki = servo.lateral_servo(params, state0, sigma3, float(dims0[0]), dt, vel_max)
    logger.info("lateral servo: %s, kp=%.4g ki=%.4g 1/s, vel_max=%.4g m/s", design, servo_kp, servo_ki, vel_max)
    kinds = {w: ("moving" if w.startswith("z") else "servo") for w in geometry.WALLS}
    walls, pos, ids = servo_walls(box, work, f"{session}", params, vel_max, servo_kp, {"x": "tx", "y": "ty"},
                                  kinds=kinds, velocity={"zlo": "vzlo", "zhi": "vzhi"}, ki=servo_ki)
    servo_state = solver.supports_servo_resume(binary.binary)
    if not servo_state:
        logger.warning("shear: %s has no LIGGGHTS patch 0007 (envs/liggghts/README.md): the lateral servos' "
                       "velocities are not recorded and a resumed session starts them from rest; `make liggghts` "
                       "builds the current recipe", binary.binary)
    values.update(read_restart=str(Path(restart).resolve()), walls=walls, pos=pos, ids=ids,
                  servo_velocity=servo_velocity_expressions(ids) if servo_state else {},
                  servo_resume=servo_resume(ck, ckdir, step_rule["history"], ids, logger) if servo_state else [],
                  **_loop_values(params, loop, folders, sigma3, box0, snaps, step_rule, dt))
    return values, step_rule, design


def shear(params, inputs, outputs, log=None, extra=None, launch=None):
    """Triaxial shear at constant σ3 to ``shear.target_axial_strain`` with UFR control and checkpoints.

    Resumes from the newest checkpoint in ``extra['checkpoint_dir']`` when one exists.
    """
    logger = stage_logger(log)
    sh = params["numerics"]["shear"]
    binary = runner.solver_from_inputs(inputs, launch)
    folders = _folders(outputs, extra or {})
    work, ckdir = folders["work"], folders["ckdir"]
    state0 = state_summary(inputs["restart"])
    wet = params.get("suction_kpa") is not None
    sigma3 = float(state0.get("target_stress_pa", state0.get("stress_reached_pa")))
    snaps = sorted(float(s) for s in params["shear"]["snapshot_strains"])
    t_start = time.monotonic()

    key = checkpoint.checkpoint_key(params, inputs["restart"], wet)
    watch = SnapshotWatch(folders["snaplog"], folders["snapdir"], snaps)
    ck = checkpoint.claim(ckdir, key, (folders["macro_part"], folders["snaplog"]),
                          legacy_keys=checkpoint.legacy_checkpoint_keys(params, inputs["restart"], wet), logger=logger,
                          usable=watch.unusable)
    session = len(list(work.glob("shear_*.in")))
    values, step_rule, design = session_values(params, ck, folders, inputs["restart"], binary, session, snaps, logger)
    dt = float(values["dt"])
    (work / "finished.txt").unlink(missing_ok=True)
    try:  # sessions of before the record, or whose driver was killed before it could append
        cost_record.backfill(folders["cost"], work, "shear_", logger)
    except OSError as err:  # the record is information: the shear goes on
        logger.warning("cost record %s not updated: %s", folders["cost"], err)
    with checkpoint.sealing(ckdir, "yhi", logger, outputs=watch):
        wall_time = runner.run_input("shear.in", values, work, f"shear_{session}", binary,
                                     params["numerics"]["timeout_s"], cost_record=folders["cost"])
    if not (work / "finished.txt").is_file():
        raise runner.BlowUpError(f"shear ended without reaching the target strain (log {work})")
    target = float(params["shear"]["target_axial_strain"])
    missing = watch.unusable({"sstep": float("inf"), "snap_index": sum(s <= target + 1e-12 for s in snaps)})
    if missing is not None:  # every snapshot up to the target strain, each whole (a lost line of the log)
        good = checkpoint.latest_checkpoint(ckdir, "yhi", logger, watch.unusable)
        raise checkpoint.CheckpointWriteError(
            f"the shear ended, but {missing}. {checkpoint.free_space(folders['snapdir'])}. Its outputs are not "
            "published: free space and run it again, it resumes from "
            + (f"the checkpoint at step {int(good['sstep'])}" if good else "the start"))
    macro = check_macro(folders["macro_part"], macro_columns(params), float(params["shear"]["target_axial_strain"]))
    snapshots = _snapshots(folders["snaplog"], folders["snapdir"], snaps)
    meta = {"snapshots": snapshots, "contact_columns": CONTACT_COLUMNS, "wall_columns": WALL_COLUMNS,
            "particle_columns": PARTICLE_COLUMNS,
            "moisture": "wet" if wet else "dry", "box_at_snapshot": [s["box"] for s in snapshots],
            "run": params.get("run", {}), "sigma3_target_pa": sigma3, "timestep_s": dt,
            "steps": int(macro["step"].iloc[-1]), "wall_time_s_last_session": wall_time,
            "sessions": session + 1, "lateral_stress_max_deviation": lateral_deviation(macro, sigma3),
            "lateral_stress_max_deviation_interval_mean": lateral_deviation(macro, sigma3, "_interval_mean"),
            "lateral_servo": design, "lateral_tolerance": float(sh["lateral_tolerance"]), "time_step": step_rule,
            "control_history": [line for line in ((ckdir / checkpoint.KEY_HISTORY).read_text().splitlines()
                                                  if (ckdir / checkpoint.KEY_HISTORY).is_file() else []) if line],
            "ufr_limit": float(params["shear"]["ufr_limit"])}
    publish_macro(folders["macro_part"], Path(outputs["macro"]), step_rule["history"])
    runner.atomic_write_json(Path(outputs["snapshots"]), meta)
    logger.info("shear done: %d steps, %.1f s (this session), max |s3/target-1|=%.4f", meta["steps"],
                time.monotonic() - t_start, meta["lateral_stress_max_deviation"])
    return meta
