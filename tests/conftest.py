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


def tower_leg_toml(name: str, tower_x_m: tuple[float, float], horizon_s: float, dt_s: float) -> str:
    """A scenario TOML: a straight 400 m leg north at 40 m and 17 m/s past a 20 m tower (y 190-210, 60 m tall)
    spanning x ``tower_x_m`` (CMAC origin, a_max 2, margin 2 m)."""
    return f"""
name = "{name}"
[origin]
lat_deg = -35.363261
lon_deg = 149.165230
alt_amsl_m = 584.0
[vehicle]
v_max_m_s = 36.0
a_max_m_s2 = [2.0, 2.0, 2.0]
[start]
pos_m = [0.0, 0.0, 40.0]
vel_m_s = [0.0, 17.0, 0.0]
[goal]
pos_m = [0.0, 400.0, 40.0]
[planner]
horizon_s = {horizon_s}
dt_s = {dt_s}
safety_margin_m = 2.0
[[obstacles]]
name = "tower"
min_m = [{tower_x_m[0]}, 190.0, 0.0]
max_m = [{tower_x_m[1]}, 210.0, 60.0]
"""


@functools.lru_cache(maxsize=None)
def refly_clear(out: Path, scenario: Path, wind_m_s: float, turbulence: str, seeds: int, floor_m: float) -> None:
    """The mission ``plan --validate`` wrote (``out``/m.waypoints, m.parm), flown again by ``mavplan validate`` in
    every validation weather (an independent check of the loop's answer), keeps the clearance floor."""
    import json

    from mavplan.cli import main
    from mavplan.sweep.until_safe import validation_weathers

    for w in validation_weathers(wind_m_s, turbulence, seeds):
        report = out / f"r{w.seed}{w.turbulence}.json"
        assert main(["validate", str(out / "m.waypoints"), "--scenario", str(scenario), "--params", str(out / "m.parm"),
                     "--wind", f"{w.wind_m_s:g}", "--wind-dir-deg", f"{w.wind_from_deg:g}", "--turbulence",
                     w.turbulence, "--seed", str(w.seed), "--report", str(report), "--quiet"]) == 0
        assert json.loads(report.read_text())["min_clearance_m"] >= floor_m


def _paper(n: int):
    from mavplan.core.scenario import load_scenario
    from mavplan.plan.solve import plan

    scenario = load_scenario(MISSIONS / f"paper-{n}.toml")
    return scenario, plan(scenario, time_limit_s=60.0, quiet=True)


@functools.lru_cache(maxsize=None)
def fw_plan_json(name: str) -> Path:
    """plan.json of ``missions/{name}.toml`` (a fixed-wing one: its first plan can take tens of seconds on a loaded
    2-core machine) planned once per test session with the default 60 s, written by ``mavplan plan --json``."""
    import tempfile

    from mavplan.cli import main

    path = Path(tempfile.mkdtemp(prefix="mavplan-fw-")) / f"{name}.json"
    assert main(["plan", str(MISSIONS / f"{name}.toml"), "--json", str(path), "--quiet"]) == 0
    return path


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
