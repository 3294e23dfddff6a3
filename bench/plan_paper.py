"""Benchmark: the paper's three scenarios, mavplan's formulation against the paper's literal MILP.

    python bench/plan_paper.py [--time-limit 60] [--runs 3] [--scenarios 1 2 3]

Prints per scenario and formulation: N, variables, binaries, rows, time to the first feasible plan, time to
the proof of optimality (gap ≤ 0.01 %), final gap and objective (Σ|a|), as medians over the runs, and the ratio
paper / mavplan of the times.  Both run single-threaded HiGHS under the same time limit.  For mavplan the sizes
are those of its relaxation (three per-axis LPs) and the branch-and-bound node count is shown; it has no
binaries, the faces are branched on by the search.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def one_run(scenario, formulation: str, time_limit_s: float) -> dict:
    from mavplan.errors import MavplanError
    from mavplan.plan.solve import plan

    info: dict = {}
    t0 = time.monotonic()
    try:
        traj = plan(scenario, time_limit_s=time_limit_s, formulation=formulation, quiet=True, stats=info.update)
        info["wall_s"] = time.monotonic() - t0
        info["objective"] = traj.objective
        info["gap"] = traj.mip_gap
        info["proof_s"] = traj.solve_time_s if traj.status == "optimal" else None
    except MavplanError as exc:
        info.update(wall_s=time.monotonic() - t0, objective=None, gap=None, proof_s=None,
                    error=f"{type(exc).__name__}")
    return info


def med(values):
    vals = [v for v in values if v is not None and math.isfinite(v)]
    if len(vals) < len(values) / 2 or not vals:  # most runs gave nothing
        return None
    return statistics.median(vals)


def fmt_s(v, limit):
    return f"> {limit:g}" if v is None else f"{v:.2f}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument("--time-limit", type=float, default=60.0, help="seconds per solve (default 60)")
    ap.add_argument("--runs", type=int, default=3, help="runs per scenario and formulation (median; default 3)")
    ap.add_argument("--scenarios", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--formulations", nargs="+", default=["mavplan", "paper"], choices=["mavplan", "paper"])
    args = ap.parse_args(argv)

    from mavplan.core.scenario import load_scenario
    from mavplan.plan.solve import THREADS

    print(f"HiGHS threads = {THREADS}, time limit {args.time_limit:g} s, median of {args.runs} run(s)")
    head = (f"{'scenario':9} {'formulation':11} {'N':>4} {'vars':>6} {'bins':>5} {'rows':>5} {'nodes':>6} "
            f"{'first[s]':>9} {'proof[s]':>9} {'gap':>8} {'objective':>10}")
    print(head)
    print("-" * len(head))
    summary = []
    for n in args.scenarios:
        scenario = load_scenario(ROOT / "missions" / f"paper-{n}.toml")
        row = {}
        for form in args.formulations:
            runs = [one_run(scenario, form, args.time_limit) for _ in range(args.runs)]
            r0 = runs[0]
            first = med([r.get("first_feasible_s") for r in runs])
            proof = med([r.get("proof_s") for r in runs])
            gap = med([r.get("gap") for r in runs])
            obj = med([r.get("objective") for r in runs])
            nodes = r0.get("nodes")
            row[form] = (first, proof)
            print(f"paper-{n:<3} {form:11} {r0.get('n_steps', '-'):>4} {r0.get('n_cols', '-'):>6} "
                  f"{r0.get('n_binaries', '-'):>5} {r0.get('n_rows', '-'):>5} "
                  f"{('-' if nodes is None else nodes):>6} {fmt_s(first, args.time_limit):>9} "
                  f"{fmt_s(proof, args.time_limit):>9} {('-' if gap is None else f'{gap:.2%}'):>8} "
                  f"{('none' if obj is None else f'{obj:.4f}'):>10}"
                  + (f"  ({r0['error']})" if r0.get("error") else ""), flush=True)
        summary.append((n, row))
    if {"mavplan", "paper"} <= set(args.formulations):
        print()
        print("ratio paper / mavplan (a '>' means the paper's model did not get there within the limit):")
        for n, row in summary:
            parts = []
            for label, j in (("first feasible", 0), ("proof", 1)):
                ours, theirs = row["mavplan"][j], row["paper"][j]
                if ours is None:
                    parts.append(f"{label}: mavplan did not finish")
                elif theirs is None:
                    parts.append(f"{label}: > {args.time_limit / max(ours, 1e-3):.0f}x")
                else:
                    parts.append(f"{label}: {theirs / max(ours, 1e-3):.1f}x")
            print(f"  paper-{n}: " + ", ".join(parts))
    return 0


if __name__ == "__main__":
    sys.exit(main())
