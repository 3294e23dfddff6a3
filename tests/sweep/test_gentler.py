"""``plan --validate``'s cure for a calm flight over an acceleration or envelope limit (``until_safe._gentler``):
the bank limit one degree under the mission's ROLL_LIMIT_DEG, and the turns planned within it; nothing else is
cured that way."""

from __future__ import annotations

from pathlib import Path

import pytest

from mavplan.core.scenario import load_scenario, scenario_from_dict
from mavplan.core.turning import envelope_roll_limit_deg, planned_turn_accel_m_s2
from mavplan.sweep.draws import Weather
from mavplan.sweep.until_safe import _gentler

MISSIONS = Path(__file__).resolve().parents[2] / "missions"
CALM = Weather(0.0, 0.0, "none", 0)
ACC = "x acceleration p99 2.56 m/s² exceeds 1.25 × a_max = 2.50 m/s²"


def test_a_calm_acceleration_failure_lowers_the_bank_and_the_planned_turn():
    s = load_scenario(MISSIONS / "paper-2-fw.toml")
    g = _gentler(s, CALM, ACC)
    assert g is not None and g.vehicle.bank_max_deg == envelope_roll_limit_deg(s) - 1 == 14.0
    assert envelope_roll_limit_deg(g) == 14.0 and planned_turn_accel_m_s2(g) < planned_turn_accel_m_s2(s)
    assert scenario_from_dict(g.to_dict()).vehicle.bank_max_deg == 14.0   # plan.json keeps it for export
    env = "the flown track leaves the envelope: airspeed_min_m_s p1 11.20 under 12.00"
    assert _gentler(s, CALM, env) is not None


@pytest.mark.parametrize("weather, why", [
    (Weather(5.0, 90.0, "moderate", 3), ACC),                     # in wind the accelerations are the air's
    (CALM, "the flown track misses the goal by 4.1 m, more than the 2 m safety margin"),
    (CALM, "the flown track goes below the ground (-0.20 m at t = 3.00 s)"),
])
def test_other_failures_are_not_cured_by_a_lower_bank(weather, why):
    assert _gentler(load_scenario(MISSIONS / "paper-2-fw.toml"), weather, why) is None


def test_a_point_mass_has_no_bank_to_lower():
    assert _gentler(load_scenario(MISSIONS / "paper-2.toml"), CALM, ACC) is None
