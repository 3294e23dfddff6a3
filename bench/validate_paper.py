"""Fly the paper's missions (and their fixed-wing-envelope variants) in JSBSim and print what the verdict measures.

    python bench/validate_paper.py [--scenarios paper-1,paper-2,paper-1-fw,paper-2-fw,paper-3] [--time-limit S]
                                   [--wind M_S] [--wind-dir-deg DEG] [--turbulence LEVEL] [--seed N] [--repeat K]

Per scenario: the mission built with default options and its own parameter file (``Mission.params``), then the
same items with ArduPlane's default parameters, and with the mission's parameters but the default
TECS_HDEM_TCONST (3 s): the verdict (default rules: calm-air accelerations and envelope fail), clearance per box,
path accelerations (p99 and max per axis, against 1.25 x a_max), bank, goal miss, the envelope checks, and the
real-time factor (the median of ``--repeat`` flights of the same mission; the machine is shared).
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

from mavplan.core.scenario import load_scenario
from mavplan.errors import EnvelopeError, MavplanError
from mavplan.flight.fly import fly_mission
from mavplan.mission.build import build_mission
from mavplan.plan.solve import plan
from mavplan.validate import validate_flight

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--wind", type=float, default=0.0)
    ap.add_argument("--wind-dir-deg", type=float, default=0.0)
    ap.add_argument("--turbulence", default="none")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--scenarios", default="paper-1,paper-2,paper-1-fw,paper-2-fw,paper-3")
    a = ap.parse_args()

    for name in a.scenarios.split(","):
        sc = load_scenario(ROOT / "missions" / f"{name}.toml")
        try:
            traj = plan(sc, time_limit_s=a.time_limit, quiet=True)
        except MavplanError as exc:
            print(f"== {name}: not planned: {exc}")
            continue
        mission = build_mission(sc, traj)
        print(f"== {sc.name}: plan {traj.status}, {len(mission.items)} items, params "
              + " ".join(f"{k}={v:g}" for k, v in mission.params))
        hdem = [(k, v) for k, v in mission.params if k != "TECS_HDEM_TCONST"] + [("TECS_HDEM_TCONST", 3.0)]
        for label, params in (("mission params", None), ("ArduPlane defaults", []),
                              ("mission params, TECS_HDEM_TCONST 3", hdem)):
            try:
                logs = [fly_mission(sc, mission, params, wind_m_s=a.wind, wind_from_deg=a.wind_dir_deg,
                                    turbulence=a.turbulence, seed=a.seed) for _ in range(max(1, a.repeat))]
            except EnvelopeError as exc:
                print(f"  {label:36s} OUTSIDE THE ENVELOPE: {exc}")
                break
            r = validate_flight(sc, logs[0])
            rtf = statistics.median(log.real_time_factor for log in logs)
            boxes = ", ".join(f"{o.name} {o.min_clearance_m:+.2f} m ({100 * o.margin_used:.0f}% of d)"
                              for o in r.obstacles)
            print(f"  {label:36s} {'PASS' if r.passed else 'FAIL'}  min clearance {r.min_clearance_m:+.2f} m, "
                  f"goal miss {r.goal_miss_m:.2f} m, t {r.sim_time_s:.1f} s, RTF {rtf:.0f}x (median of {len(logs)})")
            print(f"  {'':36s} boxes: {boxes}")
            print(f"  {'':36s} |a| p99 [{', '.join(f'{v:.2f}' for v in r.p99_abs_acc_m_s2)}] "
                  f"max [{', '.join(f'{v:.2f}' for v in r.max_abs_acc_m_s2)}] m/s² vs "
                  f"{r.acc_tolerance:g} x a_max {[round(r.acc_tolerance * v, 2) for v in r.a_max_m_s2]}; bank p99 "
                  f"{r.p99_bank_deg:.0f}°; airspeed {r.airspeed_min_m_s:.1f}-{r.airspeed_max_m_s:.1f} m/s")
            for c in r.envelope:
                print(f"  {'':36s} envelope {c.name}: {'p1' if c.lower else 'p99'} {c.measured:.2f} vs "
                      f"{c.limit:.2f} {'ok' if c.passed else 'BEYOND'}")
            for f in r.failures:
                print(f"  {'':36s} FAIL: {f}")
            for w in r.warnings:
                print(f"  {'':36s} note: {w}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
