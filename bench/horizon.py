"""Receding-horizon first plan against the current first plan and the final plan, on bench/world.py's cities.

    nice python bench/horizon.py [--sizes 20,50,100,200] [--spans-km 1,3] [--seeds 1] [--time-limit 60]
                                 [--first-limit 15] [--final] [--envelope both|no|only] [--window auto|boxes|plan]

Per city (``world.make_city``; with the envelope: ``aircraft = "mpuav"`` in ``[vehicle]``), in one run: the
time to the receding plan (``mavplan.plan.horizon.receding_plan`` with ``--time-limit``) and its cost Σ|a|, the
current first plan (``prism_bounds.box_plan`` with ``--first-limit``, 15 s = its 25 % share of a 60 s plan), and
with ``--final`` the final plan of ``solve.plan(time_limit_s=--time-limit)``; the ratios receding / first and
receding / final (cost, time).  Every plan shown passed ``verify.verify``; ``-``: no plan.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from world import make_city  # noqa: E402

from mavplan.core.scenario import scenario_from_dict  # noqa: E402
from mavplan.errors import MavplanError  # noqa: E402
from mavplan.plan import verify  # noqa: E402
from mavplan.plan.horizon import receding_plan  # noqa: E402
from mavplan.plan.prism_bounds import box_plan  # noqa: E402
from mavplan.plan.solve import plan  # noqa: E402


def _timed(fn, scen) -> tuple[float, float | None]:  # noqa: ANN001 - a planner call
    """(seconds, cost of the verified plan or None)."""
    t0 = time.monotonic()
    try:
        traj = fn(scen)
    except MavplanError:
        traj = None
    wall = time.monotonic() - t0
    return wall, (traj.objective if traj is not None and verify.verify(scen, traj).ok else None)


def _window_plan(scen, time_limit_s: float):  # noqa: ANN001, ANN202 - a window's Scenario -> Trajectory
    return plan(scen, time_limit_s=time_limit_s, quiet=True)


def _ratio(a: float | None, b: float | None) -> str:
    return "-" if a is None or b is None or b <= 1e-9 else f"{a / b:.2f}"


def _cost(c: float | None) -> str:
    return "-" if c is None else f"{c:.3f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="20,50,100,200")
    ap.add_argument("--spans-km", default="1,3")
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--first-limit", type=float, default=15.0)
    ap.add_argument("--final", action="store_true", help="also solve.plan (the whole pipeline), without envelope")
    ap.add_argument("--envelope", choices=("both", "no", "only"), default="both")
    ap.add_argument("--window", choices=("auto", "boxes", "plan"), default="auto",
                    help="a window: box_plan then solve.plan (auto), box_plan alone, solve.plan alone")
    args = ap.parse_args()
    envs = {"both": (False, True), "no": (False,), "only": (True,)}[args.envelope]
    print(f"{'city':24} {'N':>4} | {'rh s':>6} {'rh cost':>8} | {'first s':>7} {'cost':>8} {'c/1st':>6} "
          f"{'t/1st':>6} | {'final s':>7} {'cost':>8} {'c/fin':>6} {'t/fin':>6}", flush=True)
    for env in envs:
        for span in (float(x) * 1000 for x in args.spans_km.split(",")):
            for n in (int(x) for x in args.sizes.split(",")):
                for seed in range(1, args.seeds + 1):
                    data = make_city(n, span, seed)
                    if env:
                        data["vehicle"]["aircraft"] = "mpuav"
                        data["name"] += "-fw"
                    scen = scenario_from_dict(data, source=data["name"])
                    rh_s, rh = _timed(lambda s: receding_plan(s, args.time_limit, planner=None if args.window == "boxes"
                                                              else _window_plan, boxes_first=args.window != "plan"),
                                      scen)
                    first_s, first = _timed(lambda s: box_plan(s, args.first_limit), scen)
                    fin_s, fin = None, None
                    if args.final and not env:
                        fin_s, fin = _timed(lambda s: plan(s, time_limit_s=args.time_limit, quiet=True), scen)
                    fin_cols = (f"{fin_s:7.2f} {_cost(fin):>8} {_ratio(rh, fin):>6} {_ratio(rh_s, fin_s):>6}"
                                if fin_s is not None else f"{'-':>7} {'-':>8} {'-':>6} {'-':>6}")
                    print(f"{scen.name:24} {scen.planner.n_steps:4d} | {rh_s:6.2f} {_cost(rh):>8} | {first_s:7.2f} "
                          f"{_cost(first):>8} {_ratio(rh, first):>6} {_ratio(rh_s, first_s):>6} | {fin_cols}",
                          flush=True)


if __name__ == "__main__":
    main()
