"""Fuzz every reader with mutated files: each must read the file or refuse it in one line naming it.

    python bench/fuzz.py [--cases N] [--seed S] [--keep DIR]

Seeds are files as mavplan writes them (paper-1 solved once: its scenario TOML, plan.json, .plan with a
fence, .waypoints, .parm) plus the QGroundControl-saved .plan of tests/data and the bundled scenarios
(tests/data/solids.toml: polygon prisms and a cylinder), and the --obstacles reader on
tests/data/obstacles.geojson and the QGC .plan.
Each case applies one or two mutations (``mavplan.io.fuzzing.mutate``) and reads the result.  Printed per
reader: iterations, rate, how many were read / refused, the most common refusals, and every ``bug``
(another exception, or a message that is not one line naming the file); ``--keep`` saves bug cases.
Exit 1 when a bug was found.
"""

from __future__ import annotations

import argparse
import collections
import random
import shutil
import sys
import time
from pathlib import Path

from mavplan.core.scenario import Origin, load_scenario
from mavplan.core.trajectory import load_plan, plan_to_json
from mavplan.io.fuzzing import mutate, run_case
from mavplan.io.obstacles_file import load_obstacles
from mavplan.io.parm import read_params, write_params
from mavplan.io.qgc_plan import read_plan, write_plan
from mavplan.io.wpl import read_waypoints, write_waypoints
from mavplan.mission.build import build_mission
from mavplan.mission.options import MissionOptions
from mavplan.plan.solve import plan

ROOT = Path(__file__).resolve().parents[1]


def seeds() -> dict[str, list[tuple[str, str, object]]]:
    scenario = load_scenario(ROOT / "missions" / "paper-1.toml")
    traj = plan(scenario, time_limit_s=60.0, quiet=True)
    m = build_mission(scenario, traj, MissionOptions(fence=True, end="land", takeoff=True))
    tomls = sorted((ROOT / "missions").glob("*.toml")) + sorted((ROOT / "tests" / "data").glob("*.toml"))
    return {
        "scenario (TOML)": [(".toml", p.read_text(), load_scenario) for p in tomls],
        "plan.json": [(".json", plan_to_json(scenario, traj), load_plan)],
        ".plan": [(".plan", write_plan(m), read_plan),
                  (".plan", (ROOT / "tests" / "data" / "qgc-saved-hku-uas.plan").read_text(), read_plan)],
        ".waypoints": [(".waypoints", write_waypoints(m), read_waypoints)],
        ".parm": [(".parm", write_params(m), read_params)],
        "--obstacles": [(".geojson", (ROOT / "tests" / "data" / "obstacles.geojson").read_text(), _obstacles),
                        (".plan", (ROOT / "tests" / "data" / "qgc-saved-hku-uas.plan").read_text(), _obstacles)],
    }


def _obstacles(path: Path) -> object:
    return load_obstacles(path, Origin(38.1448, -76.4277, 10.0), fence_ceiling_m=60.0)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=2000, help="cases per reader (default 2000)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--keep", type=Path, help="save every bug case in this folder")
    args = ap.parse_args()
    rng = random.Random(args.seed)
    work = Path(".fuzz-work")
    work.mkdir(exist_ok=True)
    total_bugs = 0
    try:
        all_seeds = seeds()
        print(f"{'reader':<16} {'cases':>6} {'cases/s':>8} {'read':>6} {'refused':>8} {'bugs':>5}")
        for name, files in all_seeds.items():
            counts: collections.Counter[str] = collections.Counter()
            refusals: collections.Counter[str] = collections.Counter()
            bugs: list[str] = []
            t0 = time.perf_counter()
            for i in range(args.cases):
                suffix, text, reader = files[i % len(files)]
                mutated = text
                for _ in range(rng.randrange(1, 3)):
                    mutated = mutate(mutated, rng)
                f = work / f"case{suffix}"
                f.write_text(mutated, encoding="utf-8", errors="surrogatepass")
                outcome = run_case(reader, f)  # type: ignore[arg-type]
                counts[outcome.kind] += 1
                if outcome.kind == "input_error":
                    refusals[outcome.detail.split(":")[1].strip()[:40] if ":" in outcome.detail else "?"] += 1
                elif outcome.kind == "bug":
                    bugs.append(outcome.detail)
                    if args.keep:
                        args.keep.mkdir(parents=True, exist_ok=True)
                        shutil.copy(f, args.keep / f"{name.split()[0].strip('.')}-{i}{suffix}")
            rate = args.cases / (time.perf_counter() - t0)
            print(f"{name:<16} {args.cases:>6} {rate:>8.0f} {counts['ok']:>6} {counts['input_error']:>8} "
                  f"{len(bugs):>5}")
            print("    most common refusals: " + "; ".join(f"{k} ({n})" for k, n in refusals.most_common(4)))
            for b in sorted(set(bugs))[:10]:
                print(f"    BUG: {b}")
            total_bugs += len(bugs)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    print(f"found {total_bugs} bug(s)")
    return 1 if total_bugs else 0


if __name__ == "__main__":
    sys.exit(main())
