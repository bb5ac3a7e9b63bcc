"""How far two shears that differ only in round-off end apart: the bound of the resumed and 2-rank
comparisons (tests/test_protocol_restart.py, tests/test_mpi_shear.py) measured, not guessed.

The tests' case (edge 5 d̄, Hertz narrow dense, σ* = 0.001, shear to 4 % with a checkpoint every 1500 steps)
is sheared once without a break, then, once per twin, killed at a step spread evenly between 1.2 checkpoint
intervals and 90 % of the unbroken run's steps (the kills of test_a_shear_killed_at_a_random_point_...) and
resumed from its newest checkpoint. A resume is that run's twin: the state it restarts from is the same bits, but LIGGGHTS rebuilds its
neighbour lists and sums forces anew there, so the trajectories part at round-off and then grow apart as two
runs of a granular packing do. Printed per twin: the end q/p (mean of the last 10 checks), the end void ratio
and the contacts of the final snapshot, and their differences from the unbroken run; then the largest.

    python bench/bench_twin_divergence.py [--twins 4] [--workdir DIR] [--compressed RESTART]

``--compressed``: a compressed state of the tests' case to start from (else it is prepared and compressed).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))

from ftmodes import config as ftconfig  # noqa: E402
from ftmodes.io.dumps import read_dump, read_macro  # noqa: E402
from ftmodes.protocol import stages  # noqa: E402
from ftmodes.solver import liggghts_binary  # noqa: E402

STRAIN = 0.04  # as tests/test_protocol_restart.py
BASE = {"studies": {"dry": {}, "wet": {}}, "rve": {"edge_diameters": 5},
        "shear": {"target_axial_strain": STRAIN, "snapshot_strains": [0.0, STRAIN]},
        "numerics": {"shear": {"checkpoint_every": 1500}}}
SAMPLE = ftconfig.Sample("hertz", "narrow", "dense", 1)
DRIVER = """
import json, sys
from ftmodes.protocol import stages
params, restart, out, ck = json.loads(sys.argv[1]), sys.argv[2], sys.argv[3], sys.argv[4]
stages.shear(params, {"restart": restart}, {"macro": out + "/macro.txt", "snapshots": out + "/s.json"},
             out + "/log", {"checkpoint_dir": ck})
"""


def _params() -> dict:
    cfg = ftconfig.validate_config(json.loads(json.dumps(BASE)))
    run = ftconfig.Run(ftconfig.State(SAMPLE, "dimensionless", 0.001), "dry")
    return {**ftconfig.sample_parameters(cfg, SAMPLE), "run": run.describe(), "stress_kind": "dimensionless",
            "stress_value": 0.001, "shear": cfg["shear"]}


def _compressed(work: Path) -> Path:
    return stages.prepare_and_compress(ftconfig.sample_parameters(ftconfig.validate_config(BASE), SAMPLE), work)


def _end(out: Path) -> dict:
    macro = read_macro(out / "macro.txt")
    snaps = json.loads((out / "s.json").read_text())["snapshots"]
    return {"q_p": float(macro["stress_ratio"].iloc[-10:].mean()), "e": float(macro["void_ratio"].iloc[-1]),
            "contacts": read_dump(out / snaps[-1]["contacts"]).n_rows, "steps": int(macro["step"].iloc[-1])}


def _last_step(partial: Path) -> int:
    try:
        rows = [line.split() for line in partial.read_text().splitlines() if line and not line.startswith("#")]
    except OSError:
        return -1
    return int(float(rows[-2][0])) if len(rows) > 1 else -1  # the last row may be half written


def _twin(params: dict, compressed: Path, out: Path, kill_at: int) -> dict | None:
    """The shear killed once its macro series passes step ``kill_at``, then resumed; None when it ended
    first."""
    ck = out / "ck"
    out.mkdir(parents=True)
    proc = subprocess.Popen([sys.executable, "-c", DRIVER, json.dumps(params), str(compressed), str(out), str(ck)],
                            start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    while proc.poll() is None and _last_step(ck / "macro.partial") < kill_at:
        time.sleep(0.05)
    if proc.poll() is not None:
        return None
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    meta = stages.shear(params, {"restart": compressed}, {"macro": out / "macro.txt", "snapshots": out / "s.json"},
                        out / "log", {"checkpoint_dir": ck})
    assert meta["sessions"] == 2, meta
    return _end(out)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--twins", type=int, default=4)
    parser.add_argument("--workdir")
    parser.add_argument("--compressed")
    args = parser.parse_args()
    os.environ.setdefault("FTMODES_LIGGGHTS", str(liggghts_binary()))
    work = Path(args.workdir or tempfile.mkdtemp(prefix="bench_twin_divergence_"))
    work.mkdir(parents=True, exist_ok=True)
    compressed = Path(args.compressed) if args.compressed else _compressed(work)
    params = _params()
    start = time.monotonic()
    plain = work / "plain"
    stages.shear(params, {"restart": compressed}, {"macro": plain / "macro.txt", "snapshots": plain / "s.json"},
                 plain / "log", {"checkpoint_dir": plain / "ck"})
    ref = _end(plain)
    print(f"unbroken: q/p {ref['q_p']:.4f}, e {ref['e']:.5f}, contacts {ref['contacts']}, {ref['steps']} steps "
          f"({time.monotonic() - start:.0f} s)", flush=True)
    diffs, seen = [], set()
    every = params["numerics"]["shear"]["checkpoint_every"]
    for n, kill_at in enumerate(np.linspace(1.2 * every, 0.9 * ref["steps"], args.twins).astype(int), 1):
        end = _twin(params, compressed, work / f"twin{n}", kill_at)
        if end is None:
            print(f"twin {n}: the shear ended before step {kill_at}")
            continue
        d = {k: end[k] - ref[k] for k in ("q_p", "e", "contacts")}
        # a resume from one checkpoint is deterministic: kills that resume from the same one are one twin;
        # the bound uses the twins killed within the first 75 % (a late kill leaves no time to part)
        key = tuple(end[k] for k in ("q_p", "e", "contacts"))
        if key not in seen and kill_at <= 0.75 * ref["steps"]:
            diffs.append(d)
        seen.add(key)
        print(f"twin {n} (killed at step {kill_at}): q/p {end['q_p']:.4f} (Δ {d['q_p']:+.4f}), e {end['e']:.5f} "
              f"(Δ {d['e']:+.5f}), contacts {end['contacts']} (Δ {d['contacts']:+d}, "
              f"{100 * d['contacts'] / ref['contacts']:+.1f} %)", flush=True)
    if diffs:
        spread = {k: float(np.sqrt(np.mean([d[k] ** 2 for d in diffs]))) for k in ("q_p", "e", "contacts")}
        print(f"largest |Δ| over {len(diffs)} distinct twins killed within 75 % of the run: q/p {max(abs(d['q_p']) for d in diffs):.4f}, "
              f"e {max(abs(d['e']) for d in diffs):.5f}, contacts "
              f"{100 * max(abs(d['contacts']) for d in diffs) / ref['contacts']:.1f} %; rms: q/p {spread['q_p']:.4f}, "
              f"e {spread['e']:.5f}, contacts {100 * spread['contacts'] / ref['contacts']:.1f} %")
        print(f"4 x rms (the tests' bounds): q/p {4 * spread['q_p']:.3f}, e {4 * spread['e']:.4f}, contacts "
              f"{400 * spread['contacts'] / ref['contacts']:.0f} %")
    return 0


if __name__ == "__main__":
    sys.exit(main())
