"""``mavplan plan SCEN --validate``: fly before writing, grow the margin of the box a flight came too close to."""

from __future__ import annotations

import json
import math
import statistics
from dataclasses import replace

import pytest

from conftest import refly_clear, tower_leg_toml
from mavplan.cli import main
from mavplan.core.scenario import load_scenario
from mavplan.mission.build import build_mission
from mavplan.plan.solve import plan
from mavplan.sweep.draws import Weather
from mavplan.sweep.until_safe import _blocking, _tail
from mavplan.validate import ENTERS, fly_and_judge

pytestmark = [pytest.mark.slow, pytest.mark.sim]
# A straight 400 m leg passing 3 m beside a tower: it flies by with about 2.7 m to spare, under the 3 m floor
SIDE_BOX = tower_leg_toml("side-box", (3.0, 23.0), horizon_s=24.0, dt_s=0.3)
FLOOR = 3.0


@pytest.fixture
def side_box(tmp_path):
    path = tmp_path / "side-box.toml"
    path.write_text(SIDE_BOX)
    out = tmp_path / "out"
    out.mkdir()
    return path, out


def _plan(scenario, out, *extra):
    return main(["plan", str(scenario), "--validate", "--wind", "4", "--turbulence", "light", "--seeds", "4",
                 "--clearance-floor-m", f"{FLOOR:g}", "--scheduler", "serial", "--waypoints", str(out / "m.waypoints"),
                 "--params", str(out / "m.parm"), "--json", str(out / "plan.json"), *extra])


def test_validate_grows_the_margin_until_every_flight_keeps_the_floor(side_box, capsys):
    scenario, out = side_box
    assert _plan(scenario, out) == 0
    err = capsys.readouterr().err
    rounds = [line for line in err.splitlines() if "validation round" in line]
    assert len(rounds) >= 2 and "tower 2.00 m" in rounds[0] and "tower 2.00 m" not in rounds[-1]
    assert "flown-safe after" in err
    saved = json.loads((out / "plan.json").read_text())
    assert saved["scenario"]["obstacles"][0]["margin_m"] > 2.0
    # an independent check: the written mission, flown again by `mavplan validate` in every validation weather,
    # keeps the floor
    refly_clear(out, scenario, 4.0, "light", 4, FLOOR)


def test_no_mission_passes_in_the_rounds_given_exits_8_and_writes_nothing(side_box, capsys):
    scenario, out = side_box
    assert _plan(scenario, out, "--validate-rounds", "1") == 8
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.startswith("mavplan: error: side-box: no mission passes its validation flights in 1 rounds")
    assert "tower 2.00 m" in err and "floor 3 m" in err
    assert list(out.iterdir()) == []


@pytest.mark.parametrize("extra, message", [
    (["--seeds", "-1"], "--seeds"), (["--wind", "40"], "--wind"), (["--validate-rounds", "0"], "--validate-rounds"),
    (["--clearance-floor-m", "-1"], "--clearance-floor-m"), (["--tail-z", "nan"], "--tail-z"),
])
def test_bad_validate_options(side_box, capsys, extra, message):
    scenario, out = side_box
    assert _plan(scenario, out, *extra) == 2
    err = capsys.readouterr().err
    assert message in err.splitlines()[-1]
    assert list(out.iterdir()) == []


def test_wind_flights_are_judged_for_what_a_margin_cures(side_box):
    """The calm flight answers for the whole verdict; a flight in wind for the ground and reaching the goal, and
    its goal miss is reported, not failed (no margin cures it)."""
    path, _ = side_box
    scenario = load_scenario(path)
    flown = fly_and_judge(scenario, build_mission(scenario, plan(scenario, time_limit_s=20, quiet=True)))
    assert flown.passed
    calm, windy = Weather(0.0, 0.0, "none", 0), Weather(5.0, 90.0, "moderate", 3)
    missed = replace(flown, passed=False, goal_miss_m=4.3,
                     failures=("the flown track misses the goal by 4.3 m, more than the 2 m safety margin",))
    assert _blocking(scenario, calm, missed).startswith("the flown track misses the goal")
    assert _blocking(scenario, windy, missed) is None
    entered = replace(flown, passed=False, failures=(f"{ENTERS}tower (0.40 m deep at t = 11.00 s; entered at …)",))
    assert _blocking(scenario, calm, entered) is None      # the clearance floor grows the margin for it
    low = replace(flown, passed=False, min_height_m=-0.3, failures=("the flown track goes below the ground …",))
    assert "below the ground" in _blocking(scenario, windy, low)
    lost = replace(flown, passed=False, end_reason="timeout",
                   failures=("the flight did not reach the goal's waypoint (timeout after 60.0 s; …)",))
    assert "did not reach" in _blocking(scenario, windy, lost)


def test_the_tail_of_the_seeded_clearances_stands_for_the_unseen_flights():
    """A box's tail clearance is median − z·1.4826·MAD of the seeded flights (z 2.33: a normal fit's 1-in-100
    flight): twenty flights that all kept 1.6–3.4 m from it do not show the unseen one that comes within 0.5 m
    (more cases in tests/sweep/test_tail_rule.py)."""
    from types import SimpleNamespace

    def flights(values):
        return [SimpleNamespace(obstacles=(SimpleNamespace(min_clearance_m=v),)) for v in values]

    spread = [2.5 + 0.9 * math.sin(k) for k in range(20)]
    median = statistics.median(spread)
    mad = statistics.median(abs(v - median) for v in spread)
    assert min(spread) > 1.5 and _tail(flights(spread), 0, 2.33) == pytest.approx(median - 2.33 * 1.4826 * mad)
    assert _tail(flights(spread), 0, 2.33) < 1.2 < min(spread)
    assert _tail(flights(spread), 0, 0.0) == math.inf            # z 0: the least flown clearance alone
    assert _tail(flights([1.0, 2.0]), 0, 2.33) == math.inf        # too few flights for a spread


def test_tail_z_grows_the_margin_at_least_as_far_as_the_least_flown_clearance(side_box, capsys):
    scenario, out = side_box
    assert _plan(scenario, out, "--force", "--tail-z", "0") == 0
    plain = json.loads((out / "plan.json").read_text())["scenario"]["obstacles"][0]["margin_m"]
    capsys.readouterr()
    assert _plan(scenario, out, "--force") == 0    # the default --tail-z 2.33
    assert "judged with the tail" in capsys.readouterr().err
    assert json.loads((out / "plan.json").read_text())["scenario"]["obstacles"][0]["margin_m"] >= plain
