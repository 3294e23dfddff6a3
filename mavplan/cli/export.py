"""``mavplan export PLAN.json``, and the mission-file options shared with ``mavplan plan``.

Interface used by ``cli/plan.py``:
  add_mission_arguments(parser)                     adds --waypoints/--plan/--geojson/--params/... options
  check_mission_outputs(args)                       refuses existing outputs early (before solving)
  wants_mission(args) -> bool                       any mission output requested
  mission_from_args(args, scenario, traj) -> Mission
  render_mission_outputs(args, mission, scenario, traj) -> {path: text}
  write_mission_outputs(args, mission, scenario, traj)
  plan_json_text(args, scenario, traj) -> str       the plan.json, carrying the mission options used

A mission option not given on the command line takes its default, or for ``mavplan export`` the value the
plan.json was exported with (its ``"mission_options"``), so exporting a saved plan again gives its mission.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mavplan.core.files import OutputSet, check_writable, write_atomic
from mavplan.core.scenario import Scenario
from mavplan.core.trajectory import Trajectory, plan_to_json
from mavplan.errors import InputError
from mavplan.io import geojson, parm, qgc_plan, wpl
from mavplan.mission.build import plan_mission
from mavplan.mission.home import AUTOPILOTS, has_home_row
from mavplan.mission.items import Mission
from mavplan.mission.options import END_BEHAVIOURS, MissionOptions
from mavplan.mission.params import param_notes
from mavplan.mission.saved import load_saved_plan

OUTPUTS = ("waypoints", "plan", "geojson", "params")
_DEFAULTS = MissionOptions()


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("export", help="turn a saved plan (plan.json) into mission files",
                       description="Build the MAVLink mission of a plan saved by `mavplan plan --json` and "
                       "write it as .waypoints, .plan, GeoJSON and an ArduPilot parameter file, "
                       "without solving again. Mission options not given are those the plan.json was "
                       "exported with.")
    p.add_argument("plan_json", metavar="PLAN.json", help="a plan written by `mavplan plan --json`")
    p.add_argument("--json", metavar="FILE",
                   help="write the plan again, carrying these mission options (for `validate` and `upload`)")
    p.add_argument("--quiet", action="store_true", help="no summary on stderr")
    p.add_argument("--force", action="store_true", help="overwrite existing output files")
    add_mission_arguments(p)
    p.set_defaults(func=run)


def add_mission_arguments(p: argparse.ArgumentParser) -> None:
    """The mission outputs and options; every option defaults to None = "not given" (``options_from_args``)."""
    g = p.add_argument_group("mission files")
    g.add_argument("--waypoints", metavar="FILE", help="write the mission as QGC WPL 110 (.waypoints)")
    g.add_argument("--plan", metavar="FILE", help="write the mission as a QGroundControl .plan")
    g.add_argument("--geojson", metavar="FILE", help="write path, waypoints and obstacles as GeoJSON")
    g.add_argument("--params", metavar="FILE", help="write the ArduPlane parameters the mission needs (.parm)")
    g = p.add_argument_group("mission options")
    g.add_argument("--autopilot", choices=list(AUTOPILOTS), default=None,
                   help="ardupilot (home at seq 0, default) or px4 (no home item)")
    g.add_argument("--end", choices=list(END_BEHAVIOURS), default=None,
                   help="after the goal: loiter there (default), return to launch, or land at home")
    g.add_argument("--takeoff", action="store_true", default=None,
                   help="start with NAV_TAKEOFF and a lead-in onto the start point, heading and height")
    g.add_argument("--lead-in-m", type=float, default=None, metavar="M",
                   help="lead-in length (default 400 m; with a fixed-wing envelope at least 6 turn radii at "
                        "the start speed, so the aircraft is on the line after turning back onto it)")
    g.add_argument("--takeoff-alt-m", type=float, default=None, metavar="M",
                   help="take-off climb height above home (default max(start height, 20 m))")
    g.add_argument("--tolerance-m", type=float, default=None, metavar="M",
                   help="largest distance of a leg from the planned trajectory (default: the safety margin)")
    g.add_argument("--spacing-s", type=float, default=None, metavar="S",
                   help=f"largest planned time between waypoints (default {_DEFAULTS.spacing_s:g} s, "
                   f"{_DEFAULTS.envelope_spacing_s:g} s with a fixed-wing envelope; 0: no limit, fewest waypoints)")
    g.add_argument("--acceptance-radius-m", type=float, default=None, metavar="M",
                   help="param2 of every waypoint (default: fitted to the spacing)")
    g.add_argument("--loiter-radius-m", type=float, default=None, metavar="M",
                   help="loiter radius at the goal (default: from the arrival speed at 30° bank)")
    g.add_argument("--speed-step-m-s", type=float, default=None, metavar="V",
                   help="add DO_CHANGE_SPEED where the planned speed changes by more than V")
    g.add_argument("--max-items", type=int, default=None, metavar="N",
                   help=f"refuse missions with more items than the autopilot holds (default {_DEFAULTS.max_items})")
    g.add_argument("--fence", action="store_true", default=None,
                   help="add the obstacles as exclusion fence polygons (boxes the mission flies over are left "
                   "out) and the ceiling as an altitude fence, with the FENCE_* parameters that enable them")


_OPTION_ARGS = ("autopilot", "end", "takeoff", "lead_in_m", "takeoff_alt_m", "tolerance_m", "spacing_s",
                "acceptance_radius_m", "loiter_radius_m", "speed_step_m_s", "max_items", "fence")


def options_from_args(args: argparse.Namespace, base: MissionOptions = _DEFAULTS) -> MissionOptions:
    """The ``MissionOptions`` the command line asks for, ``base``'s where it says nothing (checked)."""
    given = {name: getattr(args, name) for name in _OPTION_ARGS if getattr(args, name, None) is not None}
    if "spacing_s" in given:   # --spacing-s is the user's leg spacing, with an envelope too
        given["envelope_spacing_s"] = given["spacing_s"]
    o = MissionOptions(**{**base.to_dict(), **given})
    try:
        o.check()
    except InputError as exc:
        raise _as_option_error(exc, o) from None
    return o


def _as_option_error(exc: InputError, options: MissionOptions) -> InputError:
    """"tolerance_m must be ..." -> "--tolerance-m must be ...": name the option the user typed."""
    field, _, rest = str(exc).partition(" ")
    if field in options.__dataclass_fields__:
        return InputError(f"--{field.replace('_', '-')} {rest}")
    return exc


def check_mission_outputs(args: argparse.Namespace, base: MissionOptions = _DEFAULTS) -> None:
    """Refuse bad options and outputs that exist (without --force) before any long work."""
    options = options_from_args(args, base)
    paths = [getattr(args, name) for name in OUTPUTS if getattr(args, name)]
    resolved = [Path(p).resolve() for p in paths]
    if len(set(resolved)) != len(resolved):
        raise InputError("two mission outputs name the same file")
    if args.params and not has_home_row(options.autopilot):
        raise InputError("--params writes ArduPilot parameters; it needs --autopilot ardupilot")
    for p in paths:
        check_writable(p, args.force)


def wants_mission(args: argparse.Namespace) -> bool:
    return any(getattr(args, name) for name in OUTPUTS)


def mission_from_args(args: argparse.Namespace, scenario: Scenario, traj: Trajectory,
                      base: MissionOptions = _DEFAULTS) -> Mission:
    """Build the mission; its notes (e.g. boxes left out of the fence) go to stderr."""
    options = options_from_args(args, base)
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
              f"{build.min_leg_clearance_m:.2f} m from the nearest obstacle")  # a result: stdout (notes: stderr)
    return build.mission


def render_mission_outputs(args: argparse.Namespace, mission: Mission, scenario: Scenario,
                           traj: Trajectory) -> dict[str, str]:
    """The text of every mission file asked for, by path (nothing is written)."""
    texts: dict[str, str] = {}
    if args.waypoints:
        texts[args.waypoints] = wpl.write_waypoints(mission)
    if args.plan:
        texts[args.plan] = qgc_plan.write_plan(mission)
    if args.geojson:
        texts[args.geojson] = geojson.write_geojson(mission, scenario, traj)
    if args.params:
        comment = "\n".join([f"scenario {scenario.name} ({scenario.source})", *param_notes(mission.params, scenario)])
        texts[args.params] = parm.write_params(mission, comment=comment)
    return texts


def write_mission_outputs(args: argparse.Namespace, mission: Mission, scenario: Scenario, traj: Trajectory) -> None:
    texts = render_mission_outputs(args, mission, scenario, traj)
    for path, text in texts.items():  # everything is rendered before the first file is written
        write_atomic(path, text, force=args.force)


def plan_json_text(args: argparse.Namespace, scenario: Scenario, traj: Trajectory,
                   base: MissionOptions = _DEFAULTS) -> str:
    """The ``plan.json`` of ``traj``, carrying the mission options of this command line (``mission_options``)."""
    return plan_to_json(scenario, traj, options_from_args(args, base).to_dict())


def run(args: argparse.Namespace) -> int:
    if not (wants_mission(args) or args.json):
        raise InputError("nothing to write: give at least one of --waypoints, --plan, --geojson, --params, --json")
    saved = load_saved_plan(args.plan_json)
    base = saved.options or _DEFAULTS  # a plan.json without options: the command line's (explicit) options
    check_mission_outputs(args, base)
    outs = OutputSet(force=args.force)
    for path in [getattr(args, n) for n in OUTPUTS if getattr(args, n)] + ([args.json] if args.json else []):
        outs.claim(path)  # also refuses --json naming a mission output
    scenario, traj = saved.scenario, saved.trajectory
    with outs:  # everything is rendered before the first file is written, and written together
        for path, text in render_mission_outputs(args, mission_from_args(args, scenario, traj, base),
                                                 scenario, traj).items():
            outs.add(path, text)
        if args.json:
            outs.add(args.json, plan_json_text(args, scenario, traj, base))
        outs.commit()
    return 0
