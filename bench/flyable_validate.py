"""Plan until flown-safe, then fly seeds it never saw (issue Flyable §7, third bullet).

    python bench/flyable_validate.py [--seeds 20] [--unseen 100] [--wind 5] [--turbulence moderate]
                                     [--generated 3] [--time-limit 10] [--workers N] [--tail-z Z]

For paper-1-fw, paper-2-fw and ``--generated`` scenarios with flyable starts (``bench/flyable.py``'s ``generated``):
``mavplan.sweep.until_safe.plan_until_safe`` exactly as ``mavplan plan SCEN --validate --wind 5 --turbulence
moderate --seeds 20`` runs it (calm + seeds 0..19, margins grown until every flight keeps the clearance floor),
then the mission it chose flies ``--unseen`` draws of the same wind and turbulence with seeds 1000.. (never flown
by the validation).  For comparison the first-round mission (the scenario's own margins, no growth) flies the
same unseen seeds.  Per scenario and mission: rounds, the final margins, how many unseen flights enter a real box
(with its Clopper-Pearson 95 % interval), fail the verdict, the least clearance and the worst goal miss, and
whether the tail allowance (``--tail-z``) was met or the last all-clear round's mission was kept.
Goal of the issue: 0 of the 100 unseen flights enter a box.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from flyable import generated

from mavplan.core.scenario import Scenario, load_scenario, scenario_from_dict
from mavplan.errors import MavplanError
from mavplan.mission.build import build_mission
from mavplan.plan.solve import plan
from mavplan.sweep.draws import Range, draw_weather
from mavplan.sweep.engine import FlightError, FlightTask, fly_many
from mavplan.sweep.options import TAIL_Z
from mavplan.sweep.stats import clopper_pearson
from mavplan.sweep.until_safe import plan_until_safe

ROOT = Path(__file__).resolve().parents[1]
UNSEEN_FIRST_SEED = 1000


def fly_unseen(scenario: Scenario, mission, seeds: range, wind_m_s: float, turbulence: str,  # noqa: ANN001
               workers: int | None) -> dict:
    """Fly ``mission`` on the unseen draws; entries into real boxes, verdict failures, least clearance."""
    weathers = [draw_weather(s, turbulence, Range(wind_m_s, wind_m_s), Range(0.0, 360.0)) for s in seeds]
    tasks = [FlightTask(scenario.name, scenario, mission, tuple(mission.params), w) for w in weathers]
    reports = fly_many(tasks, workers=workers, progress=False)
    flown = [r for r in reports if not isinstance(r, FlightError)]
    errors = len(reports) - len(flown)
    entered = sum(r.min_clearance_m < 0 for r in flown)
    return {"flights": len(flown), "errors": errors, "entered": entered,
            "failed": sum(not r.passed for r in flown),
            "min_clear": min((r.min_clearance_m for r in flown), default=float("nan")),
            "goal_miss": max((r.goal_miss_m for r in flown), default=float("nan"))}


def row(name: str, which: str, rounds: int | str, margins: str, u: dict) -> str:
    lo, hi = clopper_pearson(u["entered"], u["flights"]) if u["flights"] else (float("nan"),) * 2
    return (f"{name:11s} {which:9s} {rounds!s:>6s} {margins:24s} {u['entered']:3d}/{u['flights']:<3d} "
            f"[{lo:.3f}, {hi:.3f}] {u['failed']:4d} {u['errors']:4d} {u['min_clear']:+7.2f} {u['goal_miss']:6.2f}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20, help="validation draws besides the calm flight (default 20)")
    ap.add_argument("--unseen", type=int, default=100, help="unseen draws flown afterwards (default 100)")
    ap.add_argument("--wind", type=float, default=5.0, help="wind speed of every draw, m/s (default 5)")
    ap.add_argument("--turbulence", default="moderate", help="turbulence level of every draw (default moderate)")
    ap.add_argument("--generated", type=int, default=3, help="generated scenarios besides paper-1-fw/paper-2-fw")
    ap.add_argument("--seed", type=int, default=0, help="first seed of the generated scenarios")
    ap.add_argument("--time-limit", type=float, default=10.0, help="seconds per solve (default 10)")
    ap.add_argument("--workers", type=int, default=None, help="flight worker processes (default one per core)")
    ap.add_argument("--tail-z", type=float, default=TAIL_Z, help=f"plan --validate's --tail-z (default {TAIL_Z:g})")
    args = ap.parse_args(argv)
    scenarios: list[tuple[str, Scenario]] = [
        (n, load_scenario(ROOT / "missions" / f"{n}.toml")) for n in ("paper-1-fw", "paper-2-fw")]
    for s in range(args.seed, args.seed + args.generated):
        try:
            scenarios.append((f"gen-{s}", scenario_from_dict(generated(s))))
        except MavplanError as exc:
            print(f"gen-{s}: refused: {exc}")
    unseen = range(UNSEEN_FIRST_SEED, UNSEEN_FIRST_SEED + args.unseen)
    print(f"--validate --wind {args.wind:g} --turbulence {args.turbulence} --seeds {args.seeds}, then seeds "
          f"{unseen.start}..{unseen.stop - 1} (unseen); solve limit {args.time_limit:g} s")
    print(f"{'scenario':11s} {'mission':9s} {'rounds':>6s} {'margins [m] (min..max)':24s} {'entered':7s} "
          f"{'95% CI':14s} {'fail':>4s} {'err':>4s} {'clear':>7s} {'goal':>6s}")
    never = 0
    for name, sc in scenarios:
        t0 = time.monotonic()
        try:
            res = plan_until_safe(sc, build_mission, wind_m_s=args.wind, turbulence=args.turbulence,
                                  seeds=args.seeds, tail_z=args.tail_z, time_limit_s=args.time_limit,
                                  workers=args.workers, quiet=True)
        except MavplanError as exc:
            print(f"{name:11s} --validate: {type(exc).__name__}: {str(exc)[:150]}", flush=True)
            continue
        first = plan(sc, time_limit_s=args.time_limit, quiet=True)
        base = fly_unseen(sc, build_mission(sc, first), unseen, args.wind, args.turbulence, args.workers)
        m0 = tuple(sc.margin_of(b) for b in range(len(sc.obstacles) + len(sc.solids)))
        print(row(name, "as given", "-", f"{min(m0):.2f}..{max(m0):.2f}", base), flush=True)
        chosen = fly_unseen(res.scenario, res.mission, unseen, args.wind, args.turbulence, args.workers)
        m = res.margins_m
        tail = "tail met" if res.tail_met else f"kept round {res.chosen % len(res.rounds) + 1}, tail unmet"
        print(row(name, "validated", len(res.rounds), f"{min(m):.2f}..{max(m):.2f}", chosen)
              + f"   ({tail}; {time.monotonic() - t0:.0f} s)", flush=True)
        never += chosen["entered"] == 0
    print(f"\nvalidated missions with 0 unseen entries: {never} of {len(scenarios)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
