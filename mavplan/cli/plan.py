"""``mavplan plan SCENARIO``: solve, verify, and write the plan, its picture, its mission files or upload it."""

from __future__ import annotations

import argparse
import sys

from mavplan.cli import export, upload
from mavplan.files import check_writable, write_atomic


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
    export.add_mission_arguments(p)
    upload.add_upload_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from mavplan.errors import InputError
    from mavplan.scenario import load_scenario
    from mavplan.solve import plan
    from mavplan.trajectory import plan_to_json

    if not args.time_limit > 0:
        raise InputError(f"--time-limit must be > 0 s, got {args.time_limit}")
    scenario = load_scenario(args.scenario)
    for out in (args.json, args.plot):
        if out:
            check_writable(out, args.force)
    if args.plot:
        from mavplan.plot import image_format

        image_format(args.plot)  # an unsupported picture format is refused before the solve
    export.check_mission_outputs(args)
    traj = plan(scenario, time_limit_s=args.time_limit, formulation=args.formulation, quiet=args.quiet)
    if not args.quiet:
        print(f"{scenario.name}: {traj.status}, objective {traj.objective:.4f}, gap {traj.mip_gap:.2%}, "
              f"arrival step {traj.arrival_step}/{traj.n_steps}, {traj.solve_time_s:.2f} s", file=sys.stderr)
    if args.json:
        write_atomic(args.json, plan_to_json(scenario, traj), force=args.force)
    if args.plot:
        from mavplan.plot import plot_plan

        write_atomic(args.plot, plot_plan(scenario, traj, args.plot), force=args.force)
    if export.wants_mission(args) or args.upload:
        mission = export.mission_from_args(args, scenario, traj)
        export.write_mission_outputs(args, mission, scenario, traj)
        if args.upload:
            upload.upload_from_args(args, mission)
    return 0
