"""World figures: generated cities of polygons, cylinders and boxes; time to plan, gap, path length, verification.

    python bench/world.py [--sizes 20,50,100,200] [--spans-km 1,3,5] [--seeds 3] [--time-limit 60] [--fly]
                          [--geojson-city] [--vis-spacing 5]

Each city: obstacles in a corridor between a start at (-L/2, 0, 30 m) heading east at 15 m/s and a goal at
(+L/2, 0, 30 m), a third each polygons (L, U, courtyard-free random convex and non-convex), cylinders (masts,
r 3–15 m) and boxes, 20–80 m tall, no two overlapping; margin 5 m, dt 1 s, horizon 1.25·L / 18 m/s, ceiling
120 m.  Per city: the time to the first plan and to the final one, its status and proven gap, the path length
(the polyline through the planned steps to arrival) against the 3-D visibility-graph shortest path among the
grown obstacles (``mavplan.plan.visibility``: its nodes, spacing h, error bound and run time), the
verification result, and with ``--fly`` the clearance flown in JSBSim by ``mavplan.validate``.  ``--geojson-city`` adds the city of ``bench/city_geojson.py``.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np
from shapely.geometry import Point, Polygon

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mavplan.core.scenario import Box, scenario_from_dict  # noqa: E402
from mavplan.core.shapes import cylinder, polygon_prism  # noqa: E402
from mavplan.errors import MavplanError  # noqa: E402
from mavplan.plan.visibility import shortest_path  # noqa: E402

Z_FLY_M = 30.0
MARGIN_M = 5.0


def _shape(rng: np.random.Generator, cx: float, cy: float) -> tuple[str, list | float]:
    kind = rng.choice(["L", "U", "convex", "star"])
    s = float(rng.uniform(15, 45))
    if kind == "L":
        t = s * 0.35
        xy = [(0, 0), (s, 0), (s, t), (t, t), (t, s), (0, s)]
    elif kind == "U":
        t = s * 0.3
        xy = [(0, 0), (s, 0), (s, s), (s - t, s), (s - t, t), (t, t), (t, s), (0, s)]
    else:
        m = int(rng.integers(5, 9))
        ang = (np.arange(m) + rng.uniform(0, 0.7, m)) * 2 * np.pi / m
        rad = s / 2 * (np.ones(m) if kind == "convex" else rng.uniform(0.45, 1.0, m))
        xy = list(zip(rad * np.cos(ang) + s / 2, rad * np.sin(ang) + s / 2))
    th = float(rng.uniform(0, np.pi))
    c, sn = math.cos(th), math.sin(th)
    return "polygon", [(cx + c * (x - s / 2) - sn * (y - s / 2), cy + sn * (x - s / 2) + c * (y - s / 2))
                       for x, y in xy]


def make_city(n: int, span_m: float, seed: int) -> dict:
    """The scenario mapping of a generated city (see the module docstring)."""
    rng = np.random.default_rng(seed)
    half = span_m / 2
    start, goal = (-half, 0.0), (half, 0.0)
    taken: list[Polygon] = [Point(start).buffer(60), Point(goal).buffer(60)]
    obstacles: list[dict] = []
    tries = 0
    while len(obstacles) < n and tries < 50 * n:
        tries += 1
        cx, cy = float(rng.uniform(-half + 40, half - 40)), float(rng.normal(0, span_m / 10))
        z_max = float(rng.uniform(20, 80))
        kind = ("polygon", "cylinder", "box")[len(obstacles) % 3]
        if kind == "polygon":
            _, xy = _shape(rng, cx, cy)
            foot = Polygon(xy)
            table = {"polygon_m": [list(p) for p in xy], "z_min_m": 0.0, "z_max_m": z_max}
        elif kind == "cylinder":
            r = float(rng.uniform(3, 15))
            foot = Point(cx, cy).buffer(r / math.cos(math.pi / 16))
            table = {"center_m": [cx, cy], "radius_m": r, "z_min_m": 0.0, "z_max_m": z_max}
        else:
            w, d = float(rng.uniform(10, 40)), float(rng.uniform(10, 40))
            foot = Polygon([(cx, cy), (cx + w, cy), (cx + w, cy + d), (cx, cy + d)])
            table = {"min_m": [cx, cy, 0.0], "max_m": [cx + w, cy + d, z_max]}
        grown = foot.buffer(MARGIN_M + 2.0, join_style="mitre")
        if any(grown.intersects(t) for t in taken):
            continue
        taken.append(grown)
        obstacles.append({**table, "name": f"{kind}-{len(obstacles)}"})
    horizon = math.ceil(1.25 * span_m / 18.0)
    return {
        "name": f"city-{n}-{span_m / 1000:g}km-s{seed}",
        "origin": {"lat_deg": 47.397742, "lon_deg": 8.545594, "alt_amsl_m": 488.0},
        "vehicle": {"v_max_m_s": 20.0, "a_max_m_s2": [3.0, 3.0, 1.5]},
        "start": {"pos_m": [start[0], start[1], Z_FLY_M], "vel_m_s": [15.0, 0.0, 0.0]},
        "goal": {"pos_m": [goal[0], goal[1], Z_FLY_M]},
        "planner": {"horizon_s": float(horizon), "dt_s": 1.0, "safety_margin_m": MARGIN_M, "ceiling_z_m": 120.0},
        "obstacles": obstacles,
    }


def run_case(data: dict, time_limit_s: float, fly: bool, extra_solids=(),  # noqa: ANN001
             vis_spacing_m: float = 5.0) -> dict:
    from mavplan.core.obstacles import with_solids
    from mavplan.plan import verify
    from mavplan.plan.solve import plan

    scen = scenario_from_dict(data, source=data["name"])
    if extra_solids:
        scen = with_solids(scen, extra_solids, data["name"])
    row: dict = {"name": scen.name, "n_obst": len(scen.obstacles) + len(scen.solids),
                 "pieces": len(scen.obstacles) + sum(len(s.pieces) for s in scen.solids), "N": scen.planner.n_steps}
    t_vis = time.monotonic()
    vis = shortest_path(scen, spacing_m=vis_spacing_m)
    row.update(vis_s=time.monotonic() - t_vis, vis_m=vis.length_m if vis else None,
               vis_nodes=vis.nodes if vis else None, vis_spacing_m=vis.spacing_m if vis else None,
               vis_bound_m=vis.error_bound_m if vis else None)
    t0 = time.monotonic()
    info: dict = {}
    try:
        traj = plan(scen, time_limit_s=time_limit_s, quiet=True, stats=info.update)
    except MavplanError as exc:
        row.update(result=type(exc).__name__, wall_s=time.monotonic() - t0 - 0.0, binaries=info.get("n_binaries"))
        return row
    k = traj.arrival_step
    length = float(np.sum(np.linalg.norm(np.diff(traj.pos_m[:k + 1], axis=0), axis=1)))
    row.update(result=traj.status, first_s=info.get("first_feasible_s"), final_s=traj.solve_time_s,
               gap=traj.mip_gap, objective=traj.objective, length_m=length, binaries=info.get("n_binaries"),
               verified=verify.verify(scen, traj).ok, rounds=info.get("lazy_rounds"),
               lazy=f"{info['obstacle_rounds']}/{info['obstacles_chosen']}" if "obstacle_rounds" in info else None)
    if fly:
        try:
            from mavplan.mission.build import build_mission
            from mavplan.validate import fly_and_judge

            rep = fly_and_judge(scen, build_mission(scen, traj))
            row["flown_clear_m"] = rep.min_clearance_m
        except Exception as exc:  # noqa: BLE001 - a bench row, not a product path: say what failed
            row["flown_clear_m"] = f"{type(exc).__name__}"
            print(f"  {scen.name}: no flight: {exc}", file=sys.stderr)
    return row


def compare_with_boxes(n: int, span_m: float, seed: int, time_limit_s: float) -> None:
    """A city of boxes only, planned by the exact box search and again with every box given as a polygon
    (the prisms path): the same problem, so the same optimum; prints both."""
    from mavplan.plan.solve import plan

    data = make_city(3 * n, span_m, seed)
    data["obstacles"] = [o for o in data["obstacles"] if "min_m" in o][:n]
    as_poly = dict(data, obstacles=[{"polygon_m": [[o["min_m"][0], o["min_m"][1]], [o["max_m"][0], o["min_m"][1]],
                                                   [o["max_m"][0], o["max_m"][1]], [o["min_m"][0], o["max_m"][1]]],
                                     "z_min_m": o["min_m"][2], "z_max_m": o["max_m"][2]} for o in data["obstacles"]])
    out = []
    for label, d in (("boxes (search)", data), ("polygons (prisms)", as_poly)):
        t0 = time.monotonic()
        try:
            tr = plan(scenario_from_dict(d, source=d["name"]), time_limit_s=time_limit_s, quiet=True)
            out.append((label, tr.status, tr.objective, tr.mip_gap, time.monotonic() - t0))
        except MavplanError as exc:
            out.append((label, type(exc).__name__, math.nan, math.nan, time.monotonic() - t0))
    for label, st, obj, gap, secs in out:
        print(f"{data['name']:<22} {n:>3} boxes as {label:<18} {st:<9} objective {obj:9.4f} gap {gap:7.2%} "
              f"{secs:6.2f} s", flush=True)


def _fmt(v, spec: str) -> str:  # noqa: ANN001
    if v is None:
        return "-"
    if isinstance(v, str):
        return v
    if isinstance(v, float) and not math.isfinite(v):
        return "inf"
    return format(v, spec)


def print_row(r: dict) -> None:
    ratio = r["length_m"] / r["vis_m"] if r.get("length_m") and r.get("vis_m") else None
    bound = r["objective"] * (1 - min(r["gap"], 1.0)) if r.get("objective") is not None else None
    print(f"{r['name']:<22} {r['n_obst']:>4} {r['pieces']:>5} {r['N']:>4} {_fmt(r.get('binaries'), 'd'):>7} "
          f"{r['result']:<16} {_fmt(r.get('first_s'), '.2f'):>7} {_fmt(r.get('final_s'), '.2f'):>7} "
          f"{_fmt(r.get('gap'), '.2%'):>7} {_fmt(r.get('objective'), '.3f'):>7} {_fmt(bound, '.3f'):>7} "
          f"{_fmt(r.get('length_m'), '.1f'):>7} {_fmt(r.get('vis_m'), '.1f'):>7} {_fmt(ratio, '.4f'):>9} "
          f"{_fmt(r.get('vis_nodes'), 'd'):>5} {_fmt(r.get('vis_spacing_m'), 'g'):>3} "
          f"{_fmt(r.get('vis_bound_m'), '.0f'):>4} {_fmt(r.get('vis_s'), '.1f'):>5} "
          f"{_fmt(r.get('verified'), ''):>5} {_fmt(r.get('flown_clear_m'), '.2f'):>6} {_fmt(r.get('lazy'), ''):>6}",
          flush=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="20,50,100,200")
    ap.add_argument("--spans-km", default="1,3,5")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--fly", action="store_true", help="fly each plan in JSBSim and report the flown clearance")
    ap.add_argument("--vis-spacing", type=float, default=5.0,
                    help="node spacing (m) of the 3-D visibility graph along the obstacles' edges")
    ap.add_argument("--geojson-city", action="store_true", help="add the GeoJSON city of bench/city_geojson.py")
    ap.add_argument("--compare-boxes", action="store_true",
                    help="only: cities of boxes planned by the box search and as polygons by the prisms path")
    a = ap.parse_args(argv)
    if a.compare_boxes:
        for n in (int(x) for x in a.sizes.split(",")):
            for seed in range(1, a.seeds + 1):
                compare_with_boxes(n, float(a.spans_km.split(",")[0]) * 1000, seed, a.time_limit)
        return 0
    print(f"{'city':<22} {'obst':>4} {'piece':>5} {'N':>4} {'bins':>7} {'result':<16} {'first':>7} {'final':>7} "
          f"{'gap':>7} {'cost':>7} {'bound':>7} {'len':>7} {'vis3d':>7} {'len/vis3d':>9} {'nodes':>5} {'h':>3} "
          f"{'err':>4} {'vis_s':>5} {'ok':>5} {'flown':>6} {'lazy':>6}")
    rows = []
    for span in (float(s) * 1000 for s in a.spans_km.split(",")):
        for n in (int(x) for x in a.sizes.split(",")):
            for seed in range(1, a.seeds + 1):
                rows.append(run_case(make_city(n, span, seed), a.time_limit, a.fly, vis_spacing_m=a.vis_spacing))
                print_row(rows[-1])
    if a.geojson_city:
        from bench.city_geojson import city
        from mavplan.io.obstacles_file import geojson_obstacles
        from mavplan.core.scenario import Origin

        data = make_city(0, 1000.0, 1)
        data["name"] = "geojson-city-1km"
        o = data["origin"]
        solids = geojson_obstacles(city(1000.0, 60, 1), Origin(o["lat_deg"], o["lon_deg"], o["alt_amsl_m"]), "city")
        rows.append(run_case(data, a.time_limit, a.fly, solids, a.vis_spacing))
        print_row(rows[-1])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
