"""Calm-air flights of missions planned inside the fixed-wing envelope (issue Flyable §7, second bullet).

    python bench/flyable_flight.py [--generated 5] [--seed 0] [--time-limit 10]

Plans paper-1-fw, paper-2-fw and ``--generated`` scenarios with flyable starts (``bench/flyable.py``'s
``generated``: the bundled aircraft's envelope, 2-4 boxes), builds each mission with the default options and its own
parameter file (``Mission.params``), flies it once in calm air (``mavplan.flight.fly``) and judges it with the
default verdict (``mavplan.validate``).  Per scenario: the smallest clearance to a real box, the goal miss against
the safety margin, p99 of |a| per axis against 1.25 x a_max, p99 of |a_xy| against 1.25 x g·tan(bank_max), p99
bank, the envelope checks, and the verdict.  The goal of the issue: within 1.25 x every limit and within the margin
of the goal, clear of every box.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from flyable import generated

from mavplan.core.scenario import Scenario, load_scenario, scenario_from_dict
from mavplan.errors import MavplanError
from mavplan.mission.build import build_mission
from mavplan.plan.solve import plan
from mavplan.validate import ValidationReport, fly_and_judge

ROOT = Path(__file__).resolve().parents[1]
HEADER = (f"{'scenario':11s} {'plan':8s} {'clear[m]':>8s} {'goal[m]':>8s} {'p99 |a| x,y,z / lim [m/s2]':>27s} "
          f"{'a_xy/lim':>10s} {'bank':>5s} {'vmin':>5s} {'verdict':7s} failures")


def one(scenario: Scenario, time_limit_s: float) -> tuple[str, ValidationReport | None]:
    """Plan, build and fly ``scenario`` calm; the plan's status and the report (None when it was not planned)."""
    try:
        traj = plan(scenario, time_limit_s=time_limit_s, quiet=True)
        mission = build_mission(scenario, traj)
        return traj.status, fly_and_judge(scenario, mission)
    except MavplanError as exc:
        return f"refused: {str(exc)[:90]}", None


def line(name: str, status: str, r: ValidationReport | None) -> str:
    if r is None:
        return f"{name:11s} {status}"
    lim = r.acc_tolerance * max(r.a_max_m_s2)
    env = {c.name: c for c in r.envelope}
    axy = env.get("bank_max_deg (|a_xy| m/s²)")
    vmin = env.get("airspeed_min_m_s")
    short = "; ".join(f.split(" (")[0][:60] for f in r.failures)
    return (f"{name:11s} {status:8s} {r.min_clearance_m:+8.2f} {r.goal_miss_m:5.2f}/{r.safety_margin_m:<2g} "
            f"{', '.join(f'{v:.2f}' for v in r.p99_abs_acc_m_s2):>19s} / {lim:.2f} "
            f"{'' if axy is None else f'{axy.measured:.2f}/{r.acc_tolerance * axy.limit:.2f}':>10s} "
            f"{r.p99_bank_deg:5.1f} {'' if vmin is None else f'{vmin.measured:5.1f}':>5s} "
            f"{'PASS' if r.passed else 'FAIL':7s} {short}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--generated", type=int, default=5, help="generated scenarios (default 5)")
    ap.add_argument("--seed", type=int, default=0, help="first seed of the generated scenarios")
    ap.add_argument("--time-limit", type=float, default=10.0, help="seconds per solve (default 10)")
    args = ap.parse_args(argv)
    print(f"calm air, default mission options and parameters, solve limit {args.time_limit:g} s\n{HEADER}")
    scenarios: list[tuple[str, Scenario | str]] = [
        (n, load_scenario(ROOT / "missions" / f"{n}.toml")) for n in ("paper-1-fw", "paper-2-fw")]
    for seed in range(args.seed, args.seed + args.generated):
        try:
            scenarios.append((f"gen-{seed}", scenario_from_dict(generated(seed))))
        except MavplanError as exc:
            scenarios.append((f"gen-{seed}", f"refused: {exc}"))
    passed = flown = 0
    for name, sc in scenarios:
        if isinstance(sc, str):
            print(f"{name:11s} {sc}")
            continue
        status, r = one(sc, args.time_limit)
        print(line(name, status, r), flush=True)
        flown += r is not None
        passed += r is not None and r.passed
    print(f"\n{passed} of {flown} flown missions pass the default verdict")
    return 0


if __name__ == "__main__":
    sys.exit(main())
