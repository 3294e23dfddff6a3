"""Benchmark: how fast the exact search proves (issue 13 §2, last bullet).

    python bench/exact_speed.py [--runs 3] [--time-limit 60] [--cases paper corridor] [--boxes 5 10 20]
                                [--seeds 0 1 2] [--before DIR]

Cases: the paper's three scenarios at dt 0.05 s (N = 400), and generated corridors of 5, 10 and 20 boxes at
N = 133 (horizon 40 s, dt 0.3 s, margin 3 m; see ``corridor``).  Prints per case the time to the proof, the
nodes, the gap and the objective, medians of ``--runs`` runs.  ``--before DIR`` runs the same cases with the
mavplan of another checkout too (e.g. ``git worktree add /tmp/wt-before <rev>``), each solve in its own process,
the two alternating so that the machine's load falls on both alike.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CORRIDOR_LENGTH_M = 500.0
CORRIDOR_HALF_WIDTH_M = 30.0


def corridor(n_boxes: int, seed: int) -> dict:
    """The scenario mapping of a corridor: start (0, 0, 30 m) flying east at 15 m/s, goal (500, 0, 30 m);
    ``n_boxes`` boxes, 12–40 m wide and 40–100 m tall from the ground, centred on x in [60, 440] m and within 30 m
    of the straight path, none overlapping another (grown by the margin); a 2 m/s², 36 m/s vehicle as the
    paper's, horizon 40 s, dt 0.3 s (N = 133), margin 3 m, floor 0, ceiling 120 m."""
    import numpy as np

    rng = np.random.default_rng(seed)
    boxes: list[tuple[list[float], list[float]]] = []
    tries = 0
    while len(boxes) < n_boxes and tries < 10_000:
        tries += 1
        c = [rng.uniform(60.0, CORRIDOR_LENGTH_M - 60.0), rng.uniform(-CORRIDOR_HALF_WIDTH_M, CORRIDOR_HALF_WIDTH_M)]
        half = rng.uniform(6.0, 20.0, 2)
        lo = [c[0] - half[0], c[1] - half[1], 0.0]
        hi = [c[0] + half[0], c[1] + half[1], float(rng.uniform(40.0, 100.0))]
        if any(lo[0] < h2[0] + 6 and l2[0] < hi[0] + 6 and lo[1] < h2[1] + 6 and l2[1] < hi[1] + 6
               for l2, h2 in boxes):
            continue
        boxes.append((lo, hi))
    return {
        "name": f"corridor-{n_boxes}-s{seed}",
        "origin": {"lat_deg": -35.363261, "lon_deg": 149.165230, "alt_amsl_m": 584.0},
        "vehicle": {"v_max_m_s": 36.0, "a_max_m_s2": [2.0, 2.0, 2.0]},
        "start": {"pos_m": [0.0, 0.0, 30.0], "vel_m_s": [15.0, 0.0, 0.0]},
        "goal": {"pos_m": [CORRIDOR_LENGTH_M, 0.0, 30.0]},
        "planner": {"horizon_s": 40.0, "dt_s": 0.3, "safety_margin_m": 3.0, "floor_z_m": 0.0,
                    "ceiling_z_m": 120.0},
        "obstacles": [{"name": f"box-{b}", "min_m": lo, "max_m": hi} for b, (lo, hi) in enumerate(boxes)],
    }


def scenario_of(case: str):  # noqa: ANN201
    """``paper-1``..``paper-3`` (at dt 0.05 s) or ``corridor-<boxes>-s<seed>``."""
    from mavplan.core.scenario import load_scenario, scenario_from_dict

    if case.startswith("paper-"):
        d = load_scenario(ROOT / "missions" / f"{case}.toml").to_dict()
        d["planner"]["dt_s"] = 0.05
        return scenario_from_dict(d)
    _, boxes, seed = case.split("-")
    return scenario_from_dict(corridor(int(boxes), int(seed[1:])))


def one(case: str, time_limit_s: float) -> dict:
    """Plan ``case`` once with the mavplan importable here: proof time (None: not proved), nodes, gap, objective."""
    from mavplan.errors import MavplanError
    from mavplan.plan.boxes import plan

    scenario = scenario_of(case)
    info: dict = {}
    t0 = time.monotonic()
    try:
        traj = plan(scenario, time_limit_s=time_limit_s, quiet=True, stats=info.update)
    except MavplanError as exc:
        return {"case": case, "n": scenario.planner.n_steps, "wall_s": time.monotonic() - t0, "proof_s": None,
                "nodes": info.get("nodes"), "gap": None, "objective": None, "error": type(exc).__name__}
    return {"case": case, "n": scenario.planner.n_steps, "wall_s": time.monotonic() - t0,
            "proof_s": traj.solve_time_s if traj.status == "optimal" else None, "nodes": info.get("nodes"),
            "gap": traj.mip_gap, "objective": traj.objective}


def run_in(root: Path, case: str, time_limit_s: float) -> dict:
    """``one`` in a fresh process whose ``mavplan`` is the one of checkout ``root``."""
    code = (f"import sys, json; sys.path.insert(0, {str(root)!r}); sys.path.insert(1, {str(ROOT / 'bench')!r}); "
            f"import exact_speed; print(json.dumps(exact_speed.one({case!r}, {time_limit_s!r})))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=root, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def med(values: list) -> float | None:
    vals = [v for v in values if v is not None and math.isfinite(v)]
    return statistics.median(vals) if len(vals) > len(values) / 2 else None


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--cases", nargs="+", default=["paper", "corridor"], choices=["paper", "corridor"])
    ap.add_argument("--papers", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--boxes", type=int, nargs="+", default=[5, 10, 20])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--before", type=Path, help="another checkout to run the same cases with")
    args = ap.parse_args(argv)
    cases = ([f"paper-{p}" for p in args.papers] if "paper" in args.cases else []) + (
        [f"corridor-{b}-s{s}" for b in args.boxes for s in args.seeds] if "corridor" in args.cases else [])
    trees = [("after", ROOT)] + ([("before", args.before.resolve())] if args.before else [])
    print(f"time limit {args.time_limit:g} s, median of {args.runs} run(s); proof '>' = not proved in the limit")
    head = f"{'case':18} {'code':6} {'N':>4} {'proof[s]':>9} {'nodes':>8} {'gap':>8} {'objective':>10}"
    print(head)
    print("-" * len(head), flush=True)
    for case in cases:
        res: dict[str, list[dict]] = {label: [] for label, _ in trees}
        for _ in range(args.runs):
            for label, root in trees:
                res[label].append(run_in(root, case, args.time_limit))
        for label, _ in trees:
            rs = res[label]
            proof, gap, obj = (med([r[key] for r in rs]) for key in ("proof_s", "gap", "objective"))
            nodes = med([r["nodes"] for r in rs])
            print(f"{case:18} {label:6} {rs[0]['n']:>4} "
                  f"{('> %g' % args.time_limit) if proof is None else f'{proof:.2f}':>9} "
                  f"{'-' if nodes is None else f'{nodes:.0f}':>8} {'-' if gap is None else f'{gap:.2%}':>8} "
                  f"{'none' if obj is None else f'{obj:.4f}':>10}" + (f"  ({rs[0]['error']})" if rs[0].get("error")
                                                                      else ""), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
