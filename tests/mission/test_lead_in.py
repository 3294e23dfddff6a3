"""The take-off lead-in of a mission held to a fixed-wing envelope (``manoeuvres.lead_in_length_m``): long enough to
settle on the line after turning back onto it (at least 6 turn radii at the start speed), the length a user gives
kept exactly, and the 400 m lead-in when the long one is blocked."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from conftest import fw_plan_json
from mavplan.core.aircraft import G_M_S2
from mavplan.core.scenario import Box
from mavplan.errors import UnsafePlanError

from mavplan.mission.build import build_mission, load_saved_plan, mission_enu
from mavplan.mission.manoeuvres import LEAD_IN_M, LEAD_IN_TURN_RADII, lead_in_length_m
from mavplan.mission.options import MissionOptions

def _lead(mission, scenario) -> np.ndarray:  # noqa: ANN001
    """The three lead-in points (ENU) of a take-off mission: the positional items before the start point."""
    enu = mission_enu(mission, scenario.origin)
    start = np.asarray(scenario.start_pos_m, float)
    k = int(np.argmin(np.linalg.norm(enu - start, axis=1)))
    return enu[k - 3:k], start

@pytest.fixture(scope="module")
def paper_1_fw():
    saved = load_saved_plan(fw_plan_json("paper-1-fw"))
    return saved.scenario, saved.trajectory

@pytest.mark.slow
def test_an_envelope_lead_in_is_six_turn_radii_at_the_start_speed(paper_1_fw):
    scenario, traj = paper_1_fw
    v = math.hypot(*scenario.start_vel_m_s[:2])
    radius = v * v / (0.7 * G_M_S2 * math.tan(math.radians(15.0)))
    length = lead_in_length_m(scenario)
    assert length >= LEAD_IN_TURN_RADII * radius and length > LEAD_IN_M
    lead, start = _lead(build_mission(scenario, traj, MissionOptions(takeoff=True)), scenario)
    assert float(np.linalg.norm((start - lead[0])[:2])) == pytest.approx(length, abs=0.05)
    given = build_mission(scenario, traj, MissionOptions(takeoff=True, lead_in_m=300.0))   # the user's length, exactly
    lead, _ = _lead(given, scenario)
    assert float(np.linalg.norm((start - lead[0])[:2])) == pytest.approx(300.0, abs=0.05)

@pytest.mark.slow
def test_a_blocked_long_lead_in_falls_back_to_400_m_and_a_blocked_short_one_is_refused(paper_1_fw):
    scenario, traj = paper_1_fw
    u = np.asarray(scenario.start_vel_m_s[:2], float)
    u = u / np.linalg.norm(u)
    far = -(LEAD_IN_M + 150.0) * u    # on the long lead-in, beyond the 400 m one
    box = Box((float(far[0]) - 10, float(far[1]) - 10, 0.0), (float(far[0]) + 10, float(far[1]) + 10, 60.0))
    behind = dataclasses.replace(scenario, obstacles=scenario.obstacles + (box,))
    lead, start = _lead(build_mission(behind, traj, MissionOptions(takeoff=True)), behind)
    assert float(np.linalg.norm((start - lead[0])[:2])) == pytest.approx(LEAD_IN_M, abs=0.05)
    near = -200.0 * u
    box = Box((float(near[0]) - 10, float(near[1]) - 10, 0.0), (float(near[0]) + 10, float(near[1]) + 10, 60.0))
    with pytest.raises(UnsafePlanError, match="lead-in"):
        build_mission(dataclasses.replace(scenario, obstacles=scenario.obstacles + (box,)), traj,
                      MissionOptions(takeoff=True))

def test_a_point_mass_keeps_the_400_m_lead_in(paper_plan_of):
    scenario, _ = paper_plan_of(1)
    assert lead_in_length_m(scenario) == LEAD_IN_M

