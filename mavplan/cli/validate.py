"""``mavplan validate``: fly the mission in JSBSim the way ArduPlane would, and judge the flown track.

    mavplan validate missions/paper-1.toml --report report.json --track track.csv --plot flight.png
    mavplan validate paper-1.waypoints --scenario missions/paper-1.toml --wind 4

A scenario file is planned and turned into a mission with the default options first (its parameters
are the mission's own); a ``plan.json`` is rebuilt with the options it was exported with; a ``.waypoints``
/ ``.plan`` file is flown as it is, with ``--params``, else the ``.parm`` beside it (same stem), else
ArduPlane's defaults (each said on stderr).  The verdict goes to stdout, notes to stderr.  Exit 0 when the
flight passes, 8 (ValidationFailed) when it fails, 9 (EnvelopeError) when the start state cannot be flown.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from mavplan.core.files import OutputSet
from mavplan.core.geodesy import geodetic_to_enu
from mavplan.core.scenario import load_scenario
from mavplan.errors import InputError, ValidationFailed
from mavplan.flight.fly import fly_mission
from mavplan.flight.params import params_from
from mavplan.flight.turbulence import TURBULENCE_LEVELS
from mavplan.io.mission_file import read_mission
from mavplan.io.parm import read_params
from mavplan.mission.build import load_saved_plan, plan_mission
from mavplan.plan.solve import plan
from mavplan.plot.flight_plot import plot_flight
from mavplan.validate import ValidationReport, validate_flight


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("validate", help="fly a mission in JSBSim and check clearance and accelerations",
                       description="Fly the mission in JSBSim with mavplan's small fixed-wing model and an "
                       "emulation of ArduPlane's guidance (L1, waypoint switching, TECS), then judge the "
                       "flown track: FAIL if it enters a real box or goes below the ground.")
    p.add_argument("mission", help="scenario (.toml: planned first), plan.json, .waypoints or .plan file")
    p.add_argument("--scenario", metavar="S.toml", help="the scenario the mission file flies (boxes, start, goal)")
    p.add_argument("--params", metavar="F.parm", help="ArduPilot parameter file (default: the mission's own; for "
                   "a .waypoints/.plan file the .parm beside it with the same stem, else ArduPlane's defaults)")
    p.add_argument("--report", metavar="FILE", help="write the verdict as JSON")
    p.add_argument("--track", metavar="FILE", help="write the flown track as CSV (t_s,x_m,y_m,z_m; ENU metres)")
    p.add_argument("--plot", metavar="FILE", help="picture of planned vs flown track, clearance and acceleration")
    p.add_argument("--wind", type=float, default=0.0, metavar="M_S", help="steady wind speed (default 0)")
    p.add_argument("--wind-dir-deg", type=float, default=0.0, metavar="DEG",
                   help="direction the wind blows from, degrees clockwise from north (default 0)")
    p.add_argument("--turbulence", choices=TURBULENCE_LEVELS, default="none",
                   help="Dryden turbulence (MIL-F-8785C) on top of the wind (default none)")
    p.add_argument("--seed", type=int, default=0, help="turbulence seed (default 0)")
    p.add_argument("--acc-warn-only", action="store_true",
                   help="warn, instead of failing, when calm-air path accelerations exceed 1.25 x a_max (p99)")
    p.add_argument("--strict-acc", action="store_true",
                   help="accepted for old scripts: failing on accelerations is now the default")
    p.add_argument("--time-limit", type=float, default=60.0, metavar="S",
                   help="solver time limit when planning a scenario file (default 60)")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors (the exit code is the verdict)")
    p.add_argument("--force", action="store_true", help="overwrite existing output files")
    p.set_defaults(func=run)


def _load(args: argparse.Namespace) -> tuple[Any, Any, Any]:
    """(scenario, mission, trajectory or None) from the command line."""
    path = Path(args.mission)
    suffix = path.suffix.lower()
    if suffix == ".toml":
        if args.scenario:
            raise InputError(f"{path}: is a scenario file already; --scenario is for mission files")
        if not args.time_limit > 0:
            raise InputError(f"--time-limit must be > 0 s, got {args.time_limit}")
        scenario = load_scenario(path)
        traj = plan(scenario, time_limit_s=args.time_limit, quiet=True)
        return scenario, _built(args, plan_mission(scenario, traj)), traj
    if suffix == ".json":
        saved = load_saved_plan(path)  # its mission as exported: built with the options the file carries
        planned_for, traj = saved.scenario, saved.trajectory
        mission = _built(args, plan_mission(planned_for, traj, saved.options_for()))
        scenario = load_scenario(args.scenario) if args.scenario else planned_for
        return scenario, mission, traj
    scenario = load_scenario(args.scenario)
    mission = read_mission(path)
    _check_home(path, mission, scenario)
    return scenario, mission, None


HOME_FAR_M = 1000.0
"""A mission file whose home is farther than this from the scenario's origin was made for another scenario."""


def _check_home(path: Path, mission: Any, scenario: Any) -> None:
    """Refuse a mission file whose home is far from ``--scenario``'s origin: its waypoints would be flown in the
    wrong place among the scenario's obstacles (a wrong --scenario gave a FAIL verdict, exit 8)."""
    o = scenario.origin
    far = float(np.linalg.norm(geodetic_to_enu(o, np.array([mission.home_lat_deg]), np.array([mission.home_lon_deg]),
                                               np.array([o.alt_amsl_m]))[0]))  # the straight line, through the Earth
    if far > HOME_FAR_M:
        raise InputError(f"{path}: its home ({mission.home_lat_deg:.6f}, {mission.home_lon_deg:.6f}) is "
                         f"{far / 1000:.1f} km from the origin of {scenario.source}; is --scenario the right file?")


def _built(args: argparse.Namespace, build: Any) -> Any:
    """The mission of ``build``; its flyability note (a turn the plan asks faster than TECS lets it fly) to stderr."""
    for note in build.notes:
        if note.startswith("flyability") and not args.quiet:
            print(f"mavplan: note: {note}", file=sys.stderr)
    return build.mission


def _params(args: argparse.Namespace, mission_path: Path) -> tuple[Any, str]:
    """The parameters to fly (None: the mission's own) and where they came from, for the report and stderr."""
    source = Path(args.params) if args.params else None
    is_mission_file = mission_path.suffix.lower() not in (".toml", ".json")
    if source is None and is_mission_file:
        beside = mission_path.with_suffix(".parm")
        source = beside if beside.is_file() else None
        if source is not None and not args.quiet:
            print(f"mavplan: note: flying with {beside}, the parameter file beside the mission", file=sys.stderr)
        elif source is None and not args.quiet:
            print(f"mavplan: note: no {beside.name} beside {mission_path.name} and no --params: the verdict assumes "
                  "ArduPlane's default parameters", file=sys.stderr)
    if source is None:
        return None, "the mission's own" if not is_mission_file else "ArduPlane's defaults"
    params = read_params(source)
    try:
        params_from(params)
    except InputError as exc:
        raise InputError(f"{source}: {exc}") from None
    return params, str(source)


def run(args: argparse.Namespace) -> int:
    if not (math.isfinite(args.wind) and args.wind >= 0):
        raise InputError(f"--wind must be a speed >= 0 m/s, got {args.wind}")
    if args.seed < 0:  # numpy's seeding refuses it (a ValueError after the planning)
        raise InputError(f"--seed must be >= 0, got {args.seed}")
    outs = OutputSet(force=args.force)  # claimed before the flight, written together after it (docs/files.md)
    for out in (args.report, args.track, args.plot):
        if out:
            outs.claim(out)  # an existing file without --force, or two options naming one file: exit 2 now
    if args.plot and Path(args.plot).suffix.lower() not in (".png", ".svg", ".pdf"):
        raise InputError(f"{args.plot}: --plot writes .png, .svg or .pdf")
    path = Path(args.mission)
    if path.suffix.lower() not in (".toml", ".json") and not args.scenario:
        raise InputError(f"{path}: a mission file needs --scenario S.toml (the boxes, start and goal it flies)")
    params, params_source = _params(args, path)
    scenario, mission, traj = _load(args)
    log = fly_mission(scenario, mission, params, wind_m_s=args.wind, wind_from_deg=args.wind_dir_deg,
                      turbulence=args.turbulence, seed=args.seed)
    report = validate_flight(scenario, log, acc_warn_only=args.acc_warn_only)

    if args.report:
        doc = report.to_dict()
        doc["params"] = log.params.to_dict()
        doc["params_source"] = params_source
        outs.add(args.report, json.dumps(doc, indent=1) + "\n")
    if args.track:
        rows = ["t_s,x_m,y_m,z_m"] + [f"{t:.3f},{p[0]:.4f},{p[1]:.4f},{p[2]:.4f}"
                                      for t, p in zip(log.t_s, log.pos_m)]
        outs.add(args.track, "\n".join(rows) + "\n")
    if args.plot:
        outs.add(args.plot, plot_flight(scenario, mission, traj, log, report, args.plot))
    outs.commit()  # also on a FAIL verdict: a FAIL report is a result, not an error
    if not args.quiet:
        print(summary(report))
    if not report.passed:
        more = f" (+{len(report.failures) - 1} more)" if len(report.failures) > 1 else ""
        raise ValidationFailed(f"{scenario.name}: {report.failures[0]}{more}")
    return 0


def summary(r: ValidationReport) -> str:
    """The verdict as lines of text (stdout)."""
    wind = math.hypot(r.wind_m_s[0], r.wind_m_s[1])
    lines = [f"{r.scenario}: {'PASS' if r.passed else 'FAIL'} — flew {r.sim_time_s:.1f} s in {r.wall_time_s:.2f} s "
             f"({r.real_time_factor:.0f}x real time), ended: {r.end_reason}; wind {wind:.1f} m/s, turbulence "
             f"{r.turbulence}, seed {r.seed}"]
    for o in r.obstacles:
        lines.append(f"  {o.name}: min clearance {o.min_clearance_m:+.2f} m, {100 * o.margin_used:.0f}% of its "
                     f"safety margin used (t = {o.t_s:.2f} s)")
    lines.append(f"  goal miss {r.goal_miss_m:.2f} m (margin {r.safety_margin_m:g}); lowest point {r.min_height_m:.2f} m; "
                 f"airspeed {r.airspeed_min_m_s:.1f}–{r.airspeed_max_m_s:.1f} m/s (stall {r.stall_speed_m_s:g}, "
                 f"V_max {r.v_max_m_s:g}); bank p99 {r.p99_bank_deg:.0f}°")
    judged = "" if r.acc_judged else " (not judged: turbulence)"
    lines.append(f"  |a| on the path (over T = {r.acc_window_s:g} s): p99 "
                 f"[{', '.join(f'{v:.2f}' for v in r.p99_abs_acc_m_s2)}], max "
                 f"[{', '.join(f'{v:.2f}' for v in r.max_abs_acc_m_s2)}] m/s²; limit {r.acc_tolerance:g} × a_max = "
                 f"[{', '.join(f'{r.acc_tolerance * v:.2f}' for v in r.a_max_m_s2)}]{judged}")
    for c in r.envelope:
        stat = "p1" if c.lower else "p99"
        lines.append(f"  envelope {c.name}: {stat} {c.measured:.2f} against {c.limit:.2f} "
                     f"({'ok' if c.passed else 'beyond the tolerance'})")
    lines += [f"  note: {w}" for w in r.warnings]
    lines += [f"  FAIL: {f}" for f in r.failures]
    return "\n".join(lines)
