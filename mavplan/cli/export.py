"""``mavplan export PLAN.json``, and the mission-file options shared with ``mavplan plan``.

Interface used by ``cli/plan.py``:
  add_mission_arguments(parser)                     adds --waypoints/--plan/--geojson/--params/... options
  check_mission_outputs(args)                       refuses existing outputs early (before solving)
  wants_mission(args) -> bool                       any mission output requested
  mission_from_args(args, scenario, traj) -> Mission
  render_mission_outputs(args, mission, scenario, traj) -> {path: text}
  write_mission_outputs(args, mission, scenario, traj)
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mavplan.errors import InputError
from mavplan.core.files import check_writable, write_atomic

OUTPUTS = ("waypoints", "plan", "geojson", "params")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("export", help="turn a saved plan (plan.json) into mission files",
                       description="Build the MAVLink mission of a plan saved by `mavplan plan --json` and "
                       "write it as .waypoints, .plan, GeoJSON and an ArduPilot parameter file, "
                       "without solving again.")
    p.add_argument("plan_json", metavar="PLAN.json", help="a plan written by `mavplan plan --json`")
    p.add_argument("--quiet", action="store_true", help="no summary on stderr")
    p.add_argument("--force", action="store_true", help="overwrite existing output files")
    add_mission_arguments(p)
    p.set_defaults(func=run)


def add_mission_arguments(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("mission files")
    g.add_argument("--waypoints", metavar="FILE", help="write the mission as QGC WPL 110 (.waypoints)")
    g.add_argument("--plan", metavar="FILE", help="write the mission as a QGroundControl .plan")
    g.add_argument("--geojson", metavar="FILE", help="write path, waypoints and obstacles as GeoJSON")
    g.add_argument("--params", metavar="FILE", help="write the ArduPlane parameters the mission needs (.parm)")
    g = p.add_argument_group("mission options")
    g.add_argument("--autopilot", choices=["ardupilot", "px4"], default="ardupilot",
                   help="ardupilot (home at seq 0, default) or px4 (no home item)")
    g.add_argument("--end", choices=["loiter", "rtl", "land"], default="loiter",
                   help="after the goal: loiter there (default), return to launch, or land at home")
    g.add_argument("--takeoff", action="store_true",
                   help="start with NAV_TAKEOFF and a lead-in onto the start point, heading and height")
    g.add_argument("--lead-in-m", type=float, default=400.0, metavar="M", help="lead-in length (default 400 m)")
    g.add_argument("--takeoff-alt-m", type=float, default=None, metavar="M",
                   help="take-off climb height above home (default max(start height, 20 m))")
    g.add_argument("--tolerance-m", type=float, default=None, metavar="M",
                   help="largest distance of a leg from the planned trajectory (default: the safety margin)")
    g.add_argument("--spacing-s", type=float, default=1.0, metavar="S",
                   help="largest planned time between waypoints (default 1 s; 0: no limit, fewest waypoints)")
    g.add_argument("--acceptance-radius-m", type=float, default=None, metavar="M",
                   help="param2 of every waypoint (default: fitted to the spacing)")
    g.add_argument("--loiter-radius-m", type=float, default=None, metavar="M",
                   help="loiter radius at the goal (default: from the arrival speed at 30° bank)")
    g.add_argument("--speed-step-m-s", type=float, default=None, metavar="V",
                   help="add DO_CHANGE_SPEED where the planned speed changes by more than V")
    g.add_argument("--max-items", type=int, default=650, metavar="N",
                   help="refuse missions with more items than the autopilot holds (default 650)")
    g.add_argument("--fence", action="store_true",
                   help="add the obstacles as exclusion fence polygons (boxes the mission flies over are left out)")


def options_from_args(args: argparse.Namespace):
    """The ``MissionOptions`` the command line asks for (checked: raises ``InputError``)."""
    from mavplan.mission.build import MissionOptions

    o = MissionOptions(
        autopilot=args.autopilot, end=args.end, takeoff=args.takeoff, lead_in_m=args.lead_in_m,
        takeoff_alt_m=args.takeoff_alt_m, tolerance_m=args.tolerance_m, spacing_s=args.spacing_s,
        acceptance_radius_m=args.acceptance_radius_m, loiter_radius_m=args.loiter_radius_m,
        speed_step_m_s=args.speed_step_m_s, max_items=args.max_items, fence=args.fence,
    )
    try:
        o.check()
    except InputError as exc:
        raise _as_option_error(exc, o) from None
    return o


def _as_option_error(exc: InputError, options) -> InputError:
    """"tolerance_m must be ..." -> "--tolerance-m must be ...": name the option the user typed."""
    field, _, rest = str(exc).partition(" ")
    if field in options.__dataclass_fields__:
        return InputError(f"--{field.replace('_', '-')} {rest}")
    return exc


def check_mission_outputs(args: argparse.Namespace) -> None:
    """Refuse bad options and outputs that exist (without --force) before any long work."""
    options_from_args(args)
    paths = [getattr(args, name) for name in OUTPUTS if getattr(args, name)]
    resolved = [Path(p).resolve() for p in paths]
    if len(set(resolved)) != len(resolved):
        raise InputError("two mission outputs name the same file")
    if args.params and args.autopilot != "ardupilot":
        raise InputError("--params writes ArduPilot parameters; it needs --autopilot ardupilot")
    for p in paths:
        check_writable(p, args.force)


def wants_mission(args: argparse.Namespace) -> bool:
    return any(getattr(args, name) for name in OUTPUTS)


def mission_from_args(args: argparse.Namespace, scenario, traj):
    """Build the mission; its notes (e.g. boxes left out of the fence) go to stderr."""
    from mavplan.mission.build import plan_mission

    options = options_from_args(args)
    try:
        build = plan_mission(scenario, traj, options)
    except InputError as exc:  # an option that does not fit this scenario (e.g. a take-off above its ceiling)
        raise _as_option_error(exc, options) from None
    for note in build.notes:
        print(f"mavplan: note: {note}", file=sys.stderr)
    if not getattr(args, "quiet", False):
        sel = build.selection
        print(f"{scenario.name}: mission of {len(build.mission.items)} items, {len(sel.index)} plan waypoints, "
              f"legs within {float(sel.deviation_m.max()):.2f} m of the plan, "
              f"{build.min_leg_clearance_m:.2f} m from the nearest box", file=sys.stderr)
    return build.mission


def render_mission_outputs(args: argparse.Namespace, mission, scenario, traj) -> dict[str, str]:
    """The text of every mission file asked for, by path (nothing is written)."""
    from mavplan.io import formats

    texts: dict[str, str] = {}
    if args.waypoints:
        texts[args.waypoints] = formats.write_waypoints(mission)
    if args.plan:
        texts[args.plan] = formats.write_plan(mission)
    if args.geojson:
        texts[args.geojson] = formats.write_geojson(mission, scenario, traj)
    if args.params:
        texts[args.params] = formats.write_params(mission, comment=f"scenario {scenario.name} ({scenario.source})")
    return texts


def write_mission_outputs(args: argparse.Namespace, mission, scenario, traj) -> None:
    texts = render_mission_outputs(args, mission, scenario, traj)
    for path, text in texts.items():  # everything is rendered before the first file is written
        write_atomic(path, text, force=args.force)


def run(args: argparse.Namespace) -> int:
    from mavplan.mission.build import load_checked_plan

    if not wants_mission(args):
        raise InputError("nothing to write: give at least one of --waypoints, --plan, --geojson, --params")
    check_mission_outputs(args)
    scenario, traj = load_checked_plan(args.plan_json)
    mission = mission_from_args(args, scenario, traj)
    write_mission_outputs(args, mission, scenario, traj)
    return 0
