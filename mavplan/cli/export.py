"""``mavplan export PLAN.json``, and the mission-file options shared with ``mavplan plan``.

PLACEHOLDER: the Mission issue (#3) implements this module.
Interface used by ``cli/plan.py``:
  add_mission_arguments(parser)                     adds --waypoints/--plan/--geojson/--params/... options
  check_mission_outputs(args)                       refuses existing outputs early (before solving)
  wants_mission(args) -> bool                       any mission output requested
  mission_from_args(args, scenario, traj) -> Mission
  write_mission_outputs(args, mission, scenario, traj)
"""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    pass


def add_mission_arguments(p: argparse.ArgumentParser) -> None:
    pass


def check_mission_outputs(args: argparse.Namespace) -> None:
    pass


def wants_mission(args: argparse.Namespace) -> bool:
    return False


def mission_from_args(args, scenario, traj):
    raise NotImplementedError


def write_mission_outputs(args, mission, scenario, traj) -> None:
    raise NotImplementedError
