"""Cost per wet step of the capillary/exact cohesion model against capillary/toroidal, on a full-size state.

    .venv/bin/python bench/bench_capillary_exact.py --restart results/states/hertz-narrow-dense-seed1-p10kPa/compressed.restart
        [--steps 1000] [--repeats 5] [--workdir DIR]

The compressed (dry, 10 kPa) state of the study's wet runs is wetted as the wet stage wets it
(ftmodes.protocol.compress: the restart written as a data file, read back under the wet pair style, so every
pair within its rupture distance gets a bridge at the first step), with the study's contact law, suction,
surface tension and the stage's time step, from the project's own templates (_setup.in, _contact.in) and
the params of config/config.yaml with capillary.model [toroidal, exact]. In ONE LIGGGHTS process, rounds
interleave the two laws (each: `clear`, the same data file, 100 untimed steps, then `--steps` timed ones;
no walls, so the sample only relaxes a little). Prints the best per-step loop time of each law, the ratio
exact/toroidal (goal <= 1.05) and the bridge counts and water volumes at the end of the last round.
Timings are wall-clock times of one core on a shared machine: use the ratio of one run.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))
sys.path.insert(0, str(REPO / "bench"))

from bench_capillary import TIMED_RUN, parse_log  # noqa: E402
from ftmodes import config as ftconfig  # noqa: E402
from ftmodes.protocol import numerics, runner  # noqa: E402
from ftmodes.protocol.common import common_values, stage_friction  # noqa: E402
from ftmodes.solver import liggghts_binary, run_liggghts  # noqa: E402

STATE = "hertz-narrow-dense-seed1-p10kPa-s20kPa"
WARMUP = 100
LAWS = ("toroidal", "exact")

ROUND = """
clear
{setup}
compute         nb all reduce sum f_capillaryBridges
compute         vw all reduce sum f_capillaryVolume
thermo_style    custom step atoms ke c_nb c_vw
""" + TIMED_RUN


def stage_params() -> dict:
    """The wet stage's params of the study's dense state, per law."""
    raw = ftconfig.load_config(REPO / "config" / "config.yaml")
    raw["capillary"]["model"] = list(LAWS)
    config = ftconfig.validate_config(raw)
    states = ftconfig.state_table(config)
    return {law: ftconfig.wet_parameters(config, states[STATE + ("" if law == "toroidal" else "-exact")])
            for law in LAWS}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--restart", type=Path, required=True, help="the compressed state's restart (read only)")
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--repeats", type=int, default=5)
    cache = Path(os.environ.get("FTMODES_CACHE", Path.home() / ".cache" / "ftmodes"))
    parser.add_argument("--workdir", type=Path, default=cache / "bench-capillary-exact")
    args = parser.parse_args()

    binary = liggghts_binary()
    args.workdir.mkdir(parents=True, exist_ok=True)
    restart = args.workdir / "compressed.restart"
    shutil.copyfile(args.restart, restart)
    params = stage_params()
    classes = numerics.size_classes(params["toroidal"])
    dry_params = {k: v for k, v in params["toroidal"].items() if k != "suction_kpa"}
    dry = common_values(dry_params, stage_friction(dry_params), classes)
    data = args.workdir / "state.data"
    dry.update(read_restart=str(restart.resolve()), data_out=str(data.resolve()))
    runner.run_input("to_data.in", dry, args.workdir, "to_data", binary, 600)

    setups, dt = {}, None
    for law in LAWS:
        values = common_values(params[law], stage_friction(params[law]), classes)
        values.update(data_file=str(data.resolve()))
        setups[law], dt = runner.render("_setup.in", values), values["dt"]
    text = ""
    for _ in range(args.repeats):
        for law in LAWS:
            text += ROUND.format(setup=setups[law], name=law, warmup=WARMUP, steps=args.steps)
    inp = args.workdir / "in.bench"
    inp.write_text(text)
    log = args.workdir / "log.bench"
    start = time.monotonic()
    run_liggghts(inp, args.workdir, log, timeout_s=3000, binary=binary)
    wall = time.monotonic() - start

    loops, last_row = parse_log(log)
    best = {law: min(t / n for t, n, _, _ in loops[law]) for law in LAWS}
    print(f"binary: {binary}")
    print(f"state: {args.restart} ({STATE} before wetting), dt {float(dt):.4e} s")
    print(f"steps per run: {args.steps}, rounds: {args.repeats}, wall {wall:.0f} s")
    for law in LAWS:
        runs = ", ".join(f"{t / n * 1e3:.3f}" for t, n, _, _ in loops[law])
        row = last_row.get(law, {})
        print(f"{law:8s} best {best[law] * 1e3:.3f} ms/step; all rounds [{runs}] ms/step; "
              f"{row.get('nb', float('nan')) / 2:.0f} bridges, water {row.get('vw', float('nan')):.4e} m^3 "
              f"of {row.get('Atoms', float('nan')):.0f} spheres")
    report = re.search(r"^capillary/exact: table .*$", log.read_text(), re.MULTILINE)
    print(report.group(0) if report else "capillary/exact: no table report in the log")
    print(f"ratio exact/toroidal = {best['exact'] / best['toroidal']:.3f} (goal <= 1.05)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
