"""The ``mavplan`` command: a thin argparse layer over the package.

Each subcommand lives in its own module with ``register(subparsers)``; errors from ``mavplan.errors``
become one line on stderr and their documented exit code (see ``mavplan.errors``), never a traceback.
Set ``MAVPLAN_DEBUG=1`` to see the traceback of an unexpected error.
"""

from __future__ import annotations

import argparse
import os
import sys
from typing import NoReturn

from mavplan import __version__
from mavplan.cli import export, fake_vehicle, plan, sweep, upload, validate
from mavplan.errors import MavplanError


class _Parser(argparse.ArgumentParser):
    """argparse whose errors are one line, as every other error (the usage block of a subcommand runs to twenty
    lines; ``--help`` still shows it).  Subparsers are made of the same class."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="mavplan",
        description="Plan obstacle-avoiding fixed-wing trajectories (MILP/HiGHS), export or upload them as "
        "MAVLink missions, and validate them in JSBSim.",
        epilog="exit codes: 0 ok, 1 internal error, 2 bad input, 3 infeasible, 4 no solution in time, "
        "5 plan failed verification, 6 link/autopilot error, 7 vehicle holds a different mission, "
        "8 validation failed, 9 outside the flight envelope",
    )
    parser.add_argument("--version", action="version", version=f"mavplan {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    plan.register(sub)
    export.register(sub)
    upload.register(sub)
    validate.register(sub)
    sweep.register(sub)
    fake_vehicle.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except MavplanError as exc:
        print(f"mavplan: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("mavplan: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug: still one line, unless debugging
        if os.environ.get("MAVPLAN_DEBUG"):
            raise
        print(f"mavplan: internal error: {type(exc).__name__}: {exc} (MAVPLAN_DEBUG=1 shows the traceback)",
              file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
