"""Shared fixtures: the paper's scenarios and their plans, solved once per test session."""

from __future__ import annotations

import functools
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MISSIONS = ROOT / "missions"
# Test modules live in folders that mirror the package; the shared helpers (this file, synthetic_mission.py)
# are imported by name from tests/.
sys.path.insert(0, str(Path(__file__).resolve().parent))


@functools.lru_cache(maxsize=None)
def _paper(n: int):
    from mavplan.core.scenario import load_scenario
    from mavplan.plan.solve import plan

    scenario = load_scenario(MISSIONS / f"paper-{n}.toml")
    return scenario, plan(scenario, time_limit_s=60.0, quiet=True)


@pytest.fixture(params=[1, 2, 3], ids=["paper-1", "paper-2", "paper-3"])
def paper_plan(request):
    """(Scenario, Trajectory) for each of the paper's three scenarios (solved once, cached)."""
    return _paper(request.param)


@pytest.fixture
def paper_plan_of():
    """Function n -> (Scenario, Trajectory) for paper scenario n (solved once, cached)."""
    return _paper


@pytest.fixture(scope="session")
def missions():
    """A synthetic plan's missions for ArduPilot, PX4 and a take-off and landing (the io tests' inputs)."""
    from mavplan.mission.build import build_mission
    from mavplan.mission.options import MissionOptions
    from synthetic_mission import swerve

    scenario, traj = swerve()
    return {
        "ardupilot": build_mission(scenario, traj),
        "px4": build_mission(scenario, traj, MissionOptions(autopilot="px4")),
        "land": build_mission(scenario, traj, MissionOptions(end="land", takeoff=True)),
    }
