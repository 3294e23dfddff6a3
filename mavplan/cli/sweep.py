"""``mavplan sweep``: many seeded flights of one or more missions on Dask, P(enter a box) with its interval.

    mavplan sweep missions/paper-2.toml --seeds 1000 --wind 0:8 --wind-dir-deg 0:360 \\
        --turbulence none,light,moderate --out sweep/ [--workers N] [--scheduler tcp://HOST:8786]

Exit 0, or 8 (ValidationFailed) when ``--max-p-enter`` is given and a scenario/level exceeds it; 2 for bad input
(refused before anything is flown).  In full: docs/sweep.md.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from mavplan.errors import InputError, ValidationFailed
from mavplan.sweep.campaign import SweepSettings, check_threshold, load_input, run_sweep
from mavplan.sweep.draws import WIND_MAX_M_S, parse_levels, parse_range


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sweep", help="fly many seeded flights (Dask) and estimate P(enter a box)",
                       description="Fly each mission on --seeds seeded wind and turbulence draws per turbulence "
                       "level, on a local Dask cluster (one worker per core) or an existing one, and print per "
                       "scenario and level: flights, entered a box, P(enter) with its 95% Clopper-Pearson "
                       "interval, clearance p1/p5/median, goal miss p95 and the worst seed.")
    p.add_argument("inputs", nargs="+", metavar="MISSION",
                   help="scenario (.toml: planned first), plan.json, or .waypoints/.plan with --scenario")
    p.add_argument("--scenario", metavar="S.toml", help="the scenario mission files fly (boxes, start, goal)")
    p.add_argument("--params", metavar="F.parm", help="ArduPilot parameters for every input (default: the "
                   "mission's own, else ArduPlane's defaults)")
    p.add_argument("--seeds", type=int, default=100, metavar="N",
                   help="seeds 0..N-1 per input and turbulence level (default 100)")
    p.add_argument("--wind", default="0", metavar="M_S|LO:HI",
                   help="steady wind speed, a value or a range drawn uniformly per seed (default 0)")
    p.add_argument("--wind-dir-deg", default="0:360", metavar="DEG|LO:HI",
                   help="direction the wind blows from (clockwise from north), drawn uniformly per seed "
                   "(default 0:360)")
    p.add_argument("--turbulence", default="none,light,moderate", metavar="LEVELS",
                   help="comma-separated Dryden levels: none, light, moderate, severe (default none,light,moderate)")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="folder for flights.csv, summary.json, table.txt and the pictures")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="local worker processes (default one per core)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="an existing Dask scheduler, e.g. tcp://HOST:8786 (its workers need mavplan installed); "
                   "'serial' flies in this process without Dask")
    p.add_argument("--batch-size", type=int, default=None, metavar="N", help="flights per Dask task (default: "
                   "about 8 batches per worker, at most 25)")
    p.add_argument("--resume", action="store_true", help="keep the flights already in DIR/flights.csv, fly the rest")
    p.add_argument("--max-p-enter", type=float, default=None, metavar="P",
                   help="exit 8 when a scenario/level's P(enter) exceeds P (its 95%% upper bound, see --gate)")
    p.add_argument("--gate", choices=["upper", "estimate"], default="upper",
                   help="what --max-p-enter is compared with: the 95%% upper bound (default) or the estimate")
    p.add_argument("--no-plots", action="store_true", help="write no pictures")
    p.add_argument("--time-limit", type=float, default=60.0, metavar="S",
                   help="solver time limit when planning a scenario file (default 60)")
    p.add_argument("--quiet", action="store_true", help="no progress bar or table on stderr")
    p.add_argument("--force", action="store_true", help="start again over an existing DIR/flights.csv")
    p.set_defaults(func=run)


SEEDS_MAX = 1_000_000


def _check_out(out: str) -> None:
    """``--out`` must be a writable folder or one that can be made: a missing one is made now and taken away
    again, so ``/proc/x`` or a read-only disk is exit 2 before any planning, not an OSError after the flights."""
    path = Path(out)
    if path.exists():
        if not path.is_dir():
            raise InputError(f"--out {out}: is a file, not a folder")
        if not os.access(path, os.W_OK | os.X_OK):
            raise InputError(f"--out {out}: the folder is not writable")
        return
    made: list[Path] = []
    try:
        for d in [*reversed(path.parents), path]:
            if not d.exists():
                d.mkdir()
                made.append(d)
    except OSError as exc:
        raise InputError(f"--out {out}: cannot create the folder: {exc.strerror or exc}") from None
    finally:
        for d in reversed(made):
            d.rmdir()


def run(args: argparse.Namespace) -> int:
    if not 1 <= args.seeds <= SEEDS_MAX:  # 10**12 seeds spent minutes building the task list
        raise InputError(f"--seeds must be within 1..{SEEDS_MAX}, got {args.seeds}")
    if args.scenario and any(Path(i).suffix.lower() == ".toml" for i in args.inputs):
        toml = next(i for i in args.inputs if Path(i).suffix.lower() == ".toml")
        raise InputError(f"{toml}: is a scenario file already; --scenario is for mission files")
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers must be >= 1, got {args.workers}")
    if args.batch_size is not None and args.batch_size < 1:
        raise InputError(f"--batch-size must be >= 1, got {args.batch_size}")
    if args.scheduler is not None and args.scheduler != "serial" and "://" not in args.scheduler:
        raise InputError(f"--scheduler takes a Dask address such as tcp://HOST:8786, got {args.scheduler!r}")
    if args.resume and args.force:
        raise InputError("--resume keeps the flights in --out, --force discards them: give one")
    if not args.time_limit > 0:
        raise InputError(f"--time-limit must be > 0 s, got {args.time_limit}")
    check_threshold(args.max_p_enter)
    _check_out(args.out)
    settings = SweepSettings(
        seeds=args.seeds,
        wind_m_s=parse_range(args.wind, "--wind", lo_min=0.0, hi_max=WIND_MAX_M_S),
        wind_dir_deg=parse_range(args.wind_dir_deg, "--wind-dir-deg"),
        levels=parse_levels(args.turbulence),
    )
    inputs = [load_input(p, scenario_file=args.scenario, params_file=args.params, time_limit_s=args.time_limit)
              for p in args.inputs]
    outcome = run_sweep(inputs, settings, args.out, workers=args.workers, scheduler=args.scheduler,
                        batch_size=args.batch_size, resume=args.resume, force=args.force,
                        max_p_enter=args.max_p_enter, gate_on=args.gate, plots=not args.no_plots,
                        progress=not args.quiet)
    if not args.quiet:
        print(outcome.table)
    if outcome.gate_failures:
        more = f" (+{len(outcome.gate_failures) - 1} more)" if len(outcome.gate_failures) > 1 else ""
        raise ValidationFailed(outcome.gate_failures[0] + more)
    return 0
