"""``mavplan plan SCENARIO``: solve, verify, and write the plan, its picture, its mission files or upload it."""

from __future__ import annotations

import argparse
import math
import sys

from mavplan.cli import export, upload
from mavplan.core.files import OutputSet
from mavplan.core.obstacles import with_solids
from mavplan.core.scenario import load_scenario
from mavplan.errors import InputError
from mavplan.io.obstacles_file import load_obstacles
from mavplan.plan import solve
from mavplan.plot.plan_plot import image_format, plot_plan
from mavplan.sweep import options as validate_options
from mavplan.sweep import until_safe


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("plan", help="plan a trajectory for a scenario file",
                       description="Solve the scenario's MILP with HiGHS, verify the plan between the steps, "
                       "and write it (--json), draw it (--plot), export it as a mission or upload it.")
    p.add_argument("scenario", help="scenario file (TOML), e.g. missions/paper-1.toml")
    p.add_argument("--json", metavar="FILE", help="write the trajectory as JSON (reusable by `mavplan export`)")
    p.add_argument("--plot", metavar="FILE", help="write a picture of the plan (PNG, SVG or PDF)")
    p.add_argument("--time-limit", type=float, default=60.0, metavar="S", help="solver time limit in seconds (default 60)")
    p.add_argument("--formulation", choices=["mavplan", "paper"], default="mavplan",
                   help="mavplan's tightened model (default) or the paper's literal one")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.add_argument("--force", action="store_true", help="overwrite existing output files")
    p.add_argument("--obstacles", metavar="FILE", help="add obstacles from a GeoJSON FeatureCollection of "
                   "Polygon/MultiPolygon footprints (z_max_m or height_m) or a QGroundControl .plan's geofence")
    p.add_argument("--fence-ceiling-m", type=float, metavar="M", help="height above home up to which a .plan's "
                   "exclusion zones are obstacles (default: the scenario's planner.ceiling_z_m)")
    export.add_mission_arguments(p)
    upload.add_upload_arguments(p)
    validate_options.add_validate_arguments(p)
    p.set_defaults(func=run)


def _check_validate_only(args: argparse.Namespace) -> None:
    """An option of --validate given without it would be ignored in silence (``--wind -1`` exit 0): refuse it."""
    if args.validate:
        return
    p = argparse.ArgumentParser()
    validate_options.add_validate_arguments(p)
    for name, default in vars(p.parse_args([])).items():
        if name != "validate" and getattr(args, name) != default:
            raise InputError(f"--{name.replace('_', '-')} is an option of --validate; add --validate or leave it out")


def _check_fence_ceiling(args: argparse.Namespace) -> None:
    """--fence-ceiling-m is the height of a --obstacles geofence: alone it would be ignored in silence."""
    top = args.fence_ceiling_m
    if top is None:
        return
    if not args.obstacles:
        raise InputError("--fence-ceiling-m is the height of an --obstacles FILE.plan's geofence; add --obstacles "
                         "or leave it out")
    if not (math.isfinite(top) and top > 0):
        raise InputError(f"--fence-ceiling-m must be a finite height > 0 m, got {top}")


def run(args: argparse.Namespace) -> int:
    if not args.time_limit > 0:
        raise InputError(f"--time-limit must be > 0 s, got {args.time_limit}")
    _check_validate_only(args)
    _check_fence_ceiling(args)
    scenario = load_scenario(args.scenario)
    if args.obstacles:  # polygons and cylinders from a map file or a QGC geofence (mavplan.io.obstacles_file)
        ceiling = args.fence_ceiling_m if args.fence_ceiling_m is not None else scenario.planner.ceiling_z_m
        scenario = with_solids(scenario, load_obstacles(args.obstacles, scenario.origin, ceiling), args.obstacles)
    # Every output is claimed before the solve (an existing file, a duplicate, a folder in the way: exit 2 now,
    # not after a minute of solving) and written together at the end (mavplan.core.files.OutputSet).
    outs = OutputSet(force=args.force)
    for out in (args.json, args.plot, *(getattr(args, n) for n in export.OUTPUTS)):
        if out:
            outs.claim(out)
    if args.plot:
        image_format(args.plot)  # an unsupported picture format is refused before the solve
    export.check_mission_outputs(args)
    link = upload.open_upload_link(args) if args.upload else None  # no vehicle: exit 6 now, not after the solve
    safe = None
    if args.validate:  # fly it before anything is written or uploaded; the scenario keeps the margins it needed
        safe = until_safe.from_args(args, scenario, lambda s, t: export.mission_from_args(args, s, t))
        scenario, traj = safe.scenario, safe.trajectory
    else:
        traj = solve.plan(scenario, time_limit_s=args.time_limit, formulation=args.formulation, quiet=args.quiet)
    print(f"{scenario.name}: {traj.status}, objective {traj.objective:.4f}, gap {traj.mip_gap:.2%}, "
          f"arrival step {traj.arrival_step}/{traj.n_steps}, {traj.solve_time_s:.2f} s")  # the result: stdout
    # Build and render everything first: a mission that cannot be made (a loiter circle that does not fit, too
    # many items, ...) must leave no plan.json or picture behind from a command that failed.
    mission = safe.mission if safe else None   # with --validate: the mission that was flown
    with outs:
        if export.wants_mission(args) or args.upload:
            mission = mission or export.mission_from_args(args, scenario, traj)
            for path, text in export.render_mission_outputs(args, mission, scenario, traj).items():
                outs.add(path, text)
        if args.json:
            outs.add(args.json, export.plan_json_text(args, scenario, traj))  # carries the mission options
        if args.plot:
            outs.add(args.plot, plot_plan(scenario, traj, args.plot, mission=mission))  # with its waypoints
        written = outs.commit()
    if written and not args.quiet:
        print("mavplan: wrote " + ", ".join(map(str, written)), file=sys.stderr)
    if args.upload:  # after the files: a failed upload keeps them, to retry with `mavplan upload` (docs/files.md)
        upload.upload_from_args(args, mission, link=link)
    return 0
