"""Waypoint selection on the paper's scenarios: spacing and tolerance against legs, items, deviation, clearance.

    python bench/mission.py [--time-limit S] [--repeat N] [--fly]

Per scenario and per (spacing_s, tolerance_m): plan waypoints, mission items, the deviation bound and the
deviation measured on the continuous trajectory (sampled 20× per step), the smallest distance from a leg
to a real box, the fitted WP_RADIUS / NAVL1_PERIOD, and the median build time of N runs.  With ``--fly``
each mission is also flown in JSBSim (``mavplan.flight.fly``) with its own parameters and judged by
``mavplan.validate``: the flown minimum clearance shows what the spacing does to the tracking.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path


ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from synthetic_mission import dense_trajectory, distance_to_polyline  # noqa: E402  (tests/ on the path above)

from mavplan.core.scenario import load_scenario  # noqa: E402
from mavplan.errors import MavplanError  # noqa: E402
from mavplan.flight.fly import fly_mission  # noqa: E402
from mavplan.mission.build import MissionOptions, plan_mission  # noqa: E402
from mavplan.plan.solve import plan  # noqa: E402
from mavplan.validate import validate_flight  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--fly", action="store_true")
    ap.add_argument("--scenarios", default="1,2,3")
    a = ap.parse_args()

    for n in (int(s) for s in a.scenarios.split(",")):
        sc = load_scenario(ROOT / "missions" / f"paper-{n}.toml")
        traj = plan(sc, time_limit_s=a.time_limit, quiet=True)
        dense = dense_trajectory(traj)
        print(f"== {sc.name}: plan {traj.status}, arrival step {traj.arrival_step}, margin "
              f"{sc.planner.safety_margin_m:g} m")
        print(f"  {'spacing':>7s} {'tol':>5s} {'wps':>4s} {'items':>5s} {'dev bound':>9s} {'dev meas':>8s} "
              f"{'clear':>6s} {'WP_RAD':>6s} {'L1 T':>5s} {'build ms':>8s}" + ("  flown min clearance" if a.fly else ""))
        for spacing, tol in ((0.5, None), (1.0, None), (2.0, None), (0.0, None), (0.0, 0.5), (0.0, 1.0)):
            o = MissionOptions(spacing_s=spacing, tolerance_m=tol)
            times = []
            for _ in range(a.repeat):
                t0 = time.perf_counter()
                b = plan_mission(sc, traj, o)
                times.append(time.perf_counter() - t0)
            p = dict(b.mission.params)
            meas = float(distance_to_polyline(dense, b.selection.points_m).max())
            line = (f"  {spacing:7.1f} {sc.planner.safety_margin_m if tol is None else tol:5.1f} "
                    f"{len(b.selection.index):4d} {len(b.mission.items):5d} {float(b.selection.deviation_m.max()):9.3f} "
                    f"{meas:8.3f} {b.min_leg_clearance_m:6.2f} {p['WP_RADIUS']:6g} {p['NAVL1_PERIOD']:5g} "
                    f"{1000 * statistics.median(times):8.1f}")
            if a.fly:
                try:
                    r = validate_flight(sc, fly_mission(sc, b.mission, None))
                    line += f"  {r.min_clearance_m:+.2f} m {'PASS' if r.passed else 'FAIL'}"
                except MavplanError as exc:
                    line += f"  {type(exc).__name__}: {exc}"
            print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
