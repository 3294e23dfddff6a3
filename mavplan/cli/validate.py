"""``mavplan validate``: fly the mission in JSBSim the way ArduPlane would, and judge the flown track.

    mavplan validate missions/paper-1.toml --report report.json --track track.csv --plot flight.png
    mavplan validate paper-1.waypoints --scenario missions/paper-1.toml --params paper-1.parm --wind 4

A scenario file is planned and turned into a mission with the default options first (its parameters
are the mission's own); a ``.waypoints`` / ``.plan`` file is flown as it is, with ``--params`` or
ArduPlane's defaults; a ``plan.json`` carries its scenario.  Exit 0 when the flight passes,
8 (ValidationFailed) when it fails, 9 (EnvelopeError) when the start state cannot be flown.
"""

from __future__ import annotations

import argparse
import io
import json
import math
import sys
from pathlib import Path
from typing import Any

from mavplan.core.files import check_writable, write_atomic


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("validate", help="fly a mission in JSBSim and check clearance and accelerations",
                       description="Fly the mission in JSBSim with mavplan's small fixed-wing model and an "
                       "emulation of ArduPlane's guidance (L1, waypoint switching, TECS), then judge the "
                       "flown track: FAIL if it enters a real box or goes below the ground.")
    p.add_argument("mission", help="scenario (.toml: planned first), plan.json, .waypoints or .plan file")
    p.add_argument("--scenario", metavar="S.toml", help="the scenario the mission file flies (boxes, start, goal)")
    p.add_argument("--params", metavar="F.parm", help="ArduPilot parameter file (default: the mission's own, "
                   "else ArduPlane's defaults)")
    p.add_argument("--report", metavar="FILE", help="write the verdict as JSON")
    p.add_argument("--track", metavar="FILE", help="write the flown track as CSV (t_s,x_m,y_m,z_m; ENU metres)")
    p.add_argument("--plot", metavar="FILE", help="picture of planned vs flown track, clearance and acceleration")
    p.add_argument("--wind", type=float, default=0.0, metavar="M_S", help="steady wind speed (default 0)")
    p.add_argument("--wind-dir-deg", type=float, default=0.0, metavar="DEG",
                   help="direction the wind blows from, degrees clockwise from north (default 0)")
    p.add_argument("--turbulence", choices=["none", "light", "moderate", "severe"], default="none",
                   help="Dryden turbulence (MIL-F-8785C) on top of the wind (default none)")
    p.add_argument("--seed", type=int, default=0, help="turbulence seed (default 0)")
    p.add_argument("--strict-acc", action="store_true",
                   help="fail when the path accelerations exceed 1.25 x a_max (p99), instead of warning")
    p.add_argument("--time-limit", type=float, default=60.0, metavar="S",
                   help="solver time limit when planning a scenario file (default 60)")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    p.add_argument("--force", action="store_true", help="overwrite existing output files")
    p.set_defaults(func=run)


def _load(args: argparse.Namespace) -> tuple[Any, Any, Any]:
    """(scenario, mission, trajectory or None) from the command line."""
    from mavplan.errors import InputError
    from mavplan.core.scenario import load_scenario

    path = Path(args.mission)
    suffix = path.suffix.lower()
    if suffix == ".toml":
        if args.scenario:
            raise InputError(f"{path}: is a scenario file already; --scenario is for mission files")
        from mavplan.mission.build import build_mission
        from mavplan.plan.solve import plan

        if not args.time_limit > 0:
            raise InputError(f"--time-limit must be > 0 s, got {args.time_limit}")
        scenario = load_scenario(path)
        traj = plan(scenario, time_limit_s=args.time_limit, quiet=True)
        return scenario, build_mission(scenario, traj), traj
    if suffix == ".json":
        from mavplan.mission.build import build_mission, load_saved_plan

        saved = load_saved_plan(path)  # its mission as exported: built with the options the file carries
        planned_for, traj = saved.scenario, saved.trajectory
        mission = build_mission(planned_for, traj, saved.options_for())
        scenario = load_scenario(args.scenario) if args.scenario else planned_for
        return scenario, mission, traj
    if not args.scenario:
        raise InputError(f"{path}: a mission file needs --scenario S.toml (the boxes, start and goal it flies)")
    from mavplan.io.mission_file import read_mission

    scenario = load_scenario(args.scenario)
    return scenario, read_mission(path), None


def run(args: argparse.Namespace) -> int:
    from mavplan.errors import InputError, ValidationFailed
    from mavplan.flight.fly import fly_mission
    from mavplan.validate import validate_flight

    if not (math.isfinite(args.wind) and args.wind >= 0):
        raise InputError(f"--wind must be a speed >= 0 m/s, got {args.wind}")
    outs = [o for o in (args.report, args.track, args.plot) if o]
    for out in outs:
        check_writable(out, args.force)
    if len(set(map(str, outs))) != len(outs):
        raise InputError("--report, --track and --plot must name different files")
    if args.plot and Path(args.plot).suffix.lower() not in (".png", ".svg", ".pdf"):
        raise InputError(f"{args.plot}: --plot writes .png, .svg or .pdf")
    params = None
    if args.params:
        from mavplan.flight.fly import params_from
        from mavplan.io.parm import read_params

        params = read_params(args.params)
        try:
            params_from(params)
        except InputError as exc:
            raise InputError(f"{args.params}: {exc}") from None
    scenario, mission, traj = _load(args)
    log = fly_mission(scenario, mission, params, wind_m_s=args.wind, wind_from_deg=args.wind_dir_deg,
                      turbulence=args.turbulence, seed=args.seed)
    report = validate_flight(scenario, log, strict_acc=args.strict_acc)

    if args.report:
        doc = report.to_dict()
        doc["params"] = log.params.to_dict()
        write_atomic(args.report, json.dumps(doc, indent=1) + "\n", force=args.force)
    if args.track:
        rows = ["t_s,x_m,y_m,z_m"] + [f"{t:.3f},{p[0]:.4f},{p[1]:.4f},{p[2]:.4f}"
                                      for t, p in zip(log.t_s, log.pos_m)]
        write_atomic(args.track, "\n".join(rows) + "\n", force=args.force)
    if args.plot:
        write_atomic(args.plot, plot_flight(scenario, mission, traj, log, report, args.plot), force=args.force)
    if not args.quiet:
        _print_summary(report)
    if not report.passed:
        more = f" (+{len(report.failures) - 1} more)" if len(report.failures) > 1 else ""
        raise ValidationFailed(f"{scenario.name}: {report.failures[0]}{more}")
    return 0


def _print_summary(r: Any) -> None:
    err = sys.stderr
    print(f"{r.scenario}: {'PASS' if r.passed else 'FAIL'} — flew {r.sim_time_s:.1f} s in {r.wall_time_s:.2f} s "
          f"({r.real_time_factor:.0f}x real time), ended: {r.end_reason}", file=err)
    for o in r.obstacles:
        print(f"  {o.name}: min clearance {o.min_clearance_m:+.2f} m, {100 * o.margin_used:.0f}% of the "
              f"{r.safety_margin_m:g} m safety margin used (t = {o.t_s:.2f} s)", file=err)
    print(f"  goal miss {r.goal_miss_m:.2f} m; lowest point {r.min_height_m:.2f} m; airspeed "
          f"{r.airspeed_min_m_s:.1f}–{r.airspeed_max_m_s:.1f} m/s (stall {r.stall_speed_m_s:g}, V_max {r.v_max_m_s:g})",
          file=err)
    print(f"  |a| on the path (over T = {r.acc_window_s:g} s): p99 "
          f"[{', '.join(f'{v:.2f}' for v in r.p99_abs_acc_m_s2)}], max "
          f"[{', '.join(f'{v:.2f}' for v in r.max_abs_acc_m_s2)}] m/s²; limit {r.acc_tolerance:g} × a_max = "
          f"[{', '.join(f'{r.acc_tolerance * v:.2f}' for v in r.a_max_m_s2)}]", file=err)
    for w in r.warnings:
        print(f"  note: {w}", file=err)
    for f in r.failures:
        print(f"  FAIL: {f}", file=err)


def plot_flight(scenario: Any, mission: Any, traj: Any, log: Any, report: Any, path: str | Path) -> bytes:
    """Planned vs flown track among the boxes (top and side views), clearance and acceleration over time."""
    import numpy as np
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle

    from mavplan.mission.build import mission_enu

    fig = Figure(figsize=(12, 8.5))
    FigureCanvasAgg(fig)
    ax_top = fig.add_subplot(2, 2, 1)
    ax_side = fig.add_subplot(2, 2, 2)
    ax_clr = fig.add_subplot(2, 2, 3)
    ax_acc = fig.add_subplot(2, 2, 4)
    d = scenario.planner.safety_margin_m
    for i, b in enumerate(scenario.obstacles):
        for grow, style in ((0.0, dict(facecolor="0.6", edgecolor="k", alpha=0.6)),
                            (d, dict(facecolor="none", edgecolor="0.4", linestyle="--"))):
            ax_top.add_patch(Rectangle((b.min_m[0] - grow, b.min_m[1] - grow), b.max_m[0] - b.min_m[0] + 2 * grow,
                                       b.max_m[1] - b.min_m[1] + 2 * grow, **style))
        ax_top.annotate(f"{b.name or i} (top {b.max_m[2]:g} m)", (b.min_m[0], b.max_m[1]), fontsize=7)
    wps = mission_enu(mission, scenario.origin)
    if traj is not None:
        ax_top.plot(traj.pos_m[:, 0], traj.pos_m[:, 1], "b-", lw=1, label="planned")
        ax_side.plot(traj.t_s, traj.pos_m[:, 2], "b-", lw=1, label="planned height")
    ax_top.plot(wps[:, 0], wps[:, 1], "g.", ms=4, label="waypoints")
    ax_top.plot(log.pos_m[:, 0], log.pos_m[:, 1], "r-", lw=1.2, label="flown")
    ax_top.plot(*scenario.start_pos_m[:2], "ko")
    ax_top.plot(*scenario.goal_pos_m[:2], "k*", ms=10)
    ax_top.set_aspect("equal", adjustable="datalim")
    ax_top.set_xlabel("x east (m)")
    ax_top.set_ylabel("y north (m)")
    ax_top.legend(fontsize=7, loc="lower right")
    ax_top.set_title(f"{scenario.name}: {'PASS' if report.passed else 'FAIL'}, min clearance "
                     f"{report.min_clearance_m:+.2f} m", fontsize=9)
    ax_side.plot(log.t_s, log.pos_m[:, 2], "r-", lw=1.2, label="flown height")
    ax_side.plot(log.t_s, log.height_demand_m, "m:", lw=1, label="TECS height demand")
    ax_side.set_xlabel("t (s)")
    ax_side.set_ylabel("z (m)")
    ax_side.legend(fontsize=7)
    ax_clr.plot(report.t_s, report.clearance_m, "r-", lw=1)
    ax_clr.axhline(d, color="0.4", ls="--", lw=1, label=f"safety margin {d:g} m")
    ax_clr.axhline(0.0, color="k", lw=1)
    ax_clr.set_ylim(min(-1.0, float(np.min(report.clearance_m)) - 1.0), max(4 * d, 10.0))
    ax_clr.set_xlabel("t (s)")
    ax_clr.set_ylabel("clearance to the nearest real box (m)")
    ax_clr.legend(fontsize=7)
    for axis, color in enumerate("rgb"):
        ax_acc.plot(report.t_s, report.acc_m_s2[:, axis], color=color, lw=0.8, label="axyz"[0] + "xyz"[axis])
        lim = report.acc_tolerance * report.a_max_m_s2[axis]
        ax_acc.axhline(lim, color=color, ls=":", lw=0.8)
        ax_acc.axhline(-lim, color=color, ls=":", lw=0.8)
    ax_acc.set_xlabel("t (s)")
    ax_acc.set_ylabel(f"path acceleration over T = {report.acc_window_s:g} s (m/s²)")
    ax_acc.legend(fontsize=7, ncol=3)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format=Path(path).suffix.lower().lstrip("."), dpi=110)
    return buf.getvalue()
