"""Benchmark (issue Flyable §7, planner figures): the fixed-wing envelope against the paper's point mass.

    python bench/flyable.py [--time-limit 10] [--runs 3] [--generated 10] [--seed 0]

Part 1: paper-1 and paper-2 planned with the bundled aircraft's envelope (``missions/paper-N-fw.toml``, with its
along-track limit and its speed-dependent sink line), with that envelope but the constant sink limit 1.8 m/s it
had before the line (``sink 1.8``), with no along-track limit (``no along``), and as the paper's point mass
(``missions/paper-N.toml``), alternately in the same run: median time to the proof (``> limit`` when not
proven), median proven gap, search nodes, objective Σ|a|, the smallest and largest horizontal speed, the largest
sink, the largest along-track deceleration and acceleration of the plan (d|v_xy|/dt), and the ratios of the times.
Part 2: ``--generated`` random scenarios with flyable starts (speed and climb inside the envelope), boxes
between start and goal, ``aircraft = "mpuav"``, each solved once per model.
Goal of the issue: each paper scenario proven optimal or within 1 % in ≤ 10 s.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mavplan.core.scenario import load_scenario, scenario_from_dict  # noqa: E402
from mavplan.errors import MavplanError  # noqa: E402
from mavplan.plan.solve import plan  # noqa: E402
from mavplan.plan.verify import along_track_m_s2  # noqa: E402

MISSIONS = ROOT / "missions"


def one_run(scenario, time_limit_s: float) -> dict:  # noqa: ANN001
    info: dict = {}
    t0 = time.monotonic()
    try:
        traj = plan(scenario, time_limit_s=time_limit_s, quiet=True, stats=info.update)
    except MavplanError as exc:
        return {"wall_s": time.monotonic() - t0, "error": type(exc).__name__}
    v = traj.vel_m_s
    h = np.hypot(v[:, 0], v[:, 1])
    along = along_track_m_s2(v, traj.acc_m_s2)
    info.update(dec_max=float(max(0.0, -along.min())), acc_max=float(max(0.0, along.max())),
                wall_s=time.monotonic() - t0, objective=traj.objective, gap=traj.mip_gap, status=traj.status,
                proof_s=traj.solve_time_s if traj.status == "optimal" else None,
                vh_min=float(h.min()), vh_max=float(h.max()), sink_max=float(max(0.0, -v[:, 2].min())))
    return info


def med(values: list) -> float | None:
    vals = [x for x in values if x is not None and math.isfinite(x)]
    return statistics.median(vals) if vals and len(vals) >= len(values) / 2 else None


def row(label: str, model: str, runs: list[dict], limit: float) -> str:
    ok = [r for r in runs if "error" not in r]
    if not ok:
        return f"{label:12s} {model:11s} {runs[0]['error']}"
    proof = med([r.get("proof_s") for r in runs])
    r0 = ok[0]
    return (f"{label:12s} {model:11s} {('> %g' % limit) if proof is None else f'{proof:.2f}':>9s} "
            f"{med([r['gap'] for r in ok]):8.2%} {int(med([r.get('nodes', 0) for r in ok])):6d} "
            f"{med([r['objective'] for r in ok]):10.4f} {r0['vh_min']:6.2f} {r0['vh_max']:6.2f} {r0['sink_max']:5.2f}"
            f" {r0['dec_max']:5.2f} {r0['acc_max']:5.2f}")


HEADER = f"{'scenario':12s} {'model':11s} {'proof[s]':>9s} {'gap':>8s} {'nodes':>6s} {'objective':>10s} " \
         f"{'vh_min':>6s} {'vh_max':>6s} {'sink':>5s} {'dec':>5s} {'acc':>5s}"


def generated(seed: int) -> dict:
    """A random scenario with a flyable start for the bundled aircraft: 2–4 boxes between start and goal."""
    rng = np.random.default_rng(seed)
    d = load_scenario(MISSIONS / "paper-1-fw.toml").to_dict()
    dist = rng.uniform(150.0, 250.0)
    bearing = rng.uniform(-math.pi, math.pi)
    goal = np.array([dist * math.cos(bearing), dist * math.sin(bearing), rng.uniform(10.0, 40.0)])
    heading = bearing + rng.uniform(-1.2, 1.2)  # up to 69° off the goal: a turn the bank limit shapes
    speed = rng.uniform(13.0, 20.0)
    start_z = rng.uniform(10.0, 30.0)
    d["start"] = {"pos_m": [0.0, 0.0, float(start_z)],
                  "vel_m_s": [speed * math.cos(heading), speed * math.sin(heading), float(rng.uniform(-1.0, 1.5))]}
    d["goal"] = {"pos_m": [float(c) for c in goal]}
    d["planner"].update(horizon_s=float(round(dist / 11.0, 1)), dt_s=0.25, safety_margin_m=2.0)
    boxes = []
    for _ in range(int(rng.integers(2, 5))):
        f = rng.uniform(0.3, 0.7)
        c = f * goal[:2] + rng.normal(0.0, 10.0, 2)
        half = rng.uniform(8.0, 22.0, 2)
        top = float(rng.uniform(20.0, 60.0))
        lo, hi = c - half, c + half
        if np.all(np.abs(c - 0.0) > half + 5) and np.any(np.abs(c - goal[:2]) > half + 5):
            boxes.append({"min_m": [float(lo[0]), float(lo[1]), -10.0], "max_m": [float(hi[0]), float(hi[1]), top]})
    d["obstacles"] = boxes
    d["name"] = f"gen-{seed}"
    return d


def point_mass(d: dict) -> dict:
    d = {**d, "vehicle": {k: d["vehicle"][k] for k in ("v_max_m_s", "a_max_m_s2")}}
    return d


def constant_sink(d: dict) -> dict:
    """The scenario's envelope with the constant sink limit 1.8 m/s of mpuav before its sink line (no aircraft
    name, which would bring the line back)."""
    veh = {k: v for k, v in d["vehicle"].items() if k not in ("aircraft", "sink_rate_at_airspeed_min_m_s")}
    return {**d, "vehicle": {**veh, "sink_rate_max_m_s": 1.8}}


def no_along(d: dict) -> dict:
    """The scenario's envelope without its along-track limit (the envelope before it had one)."""
    keep = ("v_max_m_s", "a_max_m_s2", "airspeed_min_m_s", "airspeed_max_m_s", "climb_rate_max_m_s",
            "sink_rate_max_m_s", "bank_max_deg", "sink_rate_at_airspeed_min_m_s")
    return {**d, "vehicle": {k: d["vehicle"][k] for k in keep if k in d["vehicle"]}}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument("--time-limit", type=float, default=10.0, help="seconds per solve (default 10)")
    ap.add_argument("--runs", type=int, default=3, help="runs per paper scenario and model (median; default 3)")
    ap.add_argument("--generated", type=int, default=10, help="generated scenarios (default 10)")
    ap.add_argument("--seed", type=int, default=0, help="first seed of the generated scenarios")
    args = ap.parse_args(argv)
    lim = args.time_limit
    print(f"time limit {lim:g} s per solve, single-threaded HiGHS; medians of {args.runs} runs\n")
    print(HEADER)
    models = (("envelope", lambda d: d), ("sink 1.8", constant_sink), ("no along", no_along),
              ("point mass", point_mass))
    for n in (1, 2):
        d = load_scenario(MISSIONS / f"paper-{n}-fw.toml").to_dict()
        scenarios = [scenario_from_dict(f(d)) for _, f in models[:3]] + [load_scenario(MISSIONS / f"paper-{n}.toml")]
        runs: list[list[dict]] = [[] for _ in models]
        for _ in range(args.runs):  # alternate, so that the load of the machine hits every model alike
            for m, sc in enumerate(scenarios):
                runs[m].append(one_run(sc, lim))
        for (name, _), rs in zip(models, runs):
            print(row(f"paper-{n}", name, rs, lim))
        walls = [med([r["wall_s"] for r in rs]) for rs in runs]
        print(f"{'':12s} ratio of times: envelope / point mass {walls[0] / walls[3]:.2f}x, "
              f"envelope / no along {walls[0] / walls[2]:.2f}x, envelope / sink 1.8 {walls[0] / walls[1]:.2f}x")
    print(f"\n{args.generated} generated scenarios (aircraft mpuav, dt 0.25 s), one run each")
    print(HEADER)
    proven = within = planned = 0
    for seed in range(args.seed, args.seed + args.generated):
        d = generated(seed)
        try:
            scs = [scenario_from_dict(f(d)) for _, f in models]
        except MavplanError as exc:
            print(f"gen-{seed}: {exc}")
            continue
        for (name, _), sc in zip(models, scs):
            r = one_run(sc, lim)
            print(row(sc.name, name, [r], lim))
            if name == "envelope":
                planned += "error" not in r
                proven += r.get("status") == "optimal"
                within += "gap" in r and r["gap"] <= 0.01
    print(f"\nenvelope: {planned} of {args.generated} planned, {proven} proven optimal, {within} within 1 % "
          f"in {lim:g} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
