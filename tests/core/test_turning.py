"""The turn a plan held to a fixed-wing envelope may ask for (``mavplan.core.turning``): what the least efficient
airframe measured (ArduPlane SITL's ``plane``) turns at the mission's ROLL_LIMIT_DEG, rolled into from the start;
the planner keeps it, ``verify`` names a plan that does not, and the cruise speed flies the tightest turn within it."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from mavplan.core.aircraft import G_M_S2
from mavplan.core.scenario import load_scenario, scenario_from_dict
from mavplan.core.turning import (ROLL_IN_S, TURN_EFFICIENCY_MIN, envelope_roll_limit_deg, planned_turn_accel_m_s2,
                                  planned_turn_steps_m_s2)
from mavplan.mission.build import build_mission
from mavplan.plan import envelope as env
from mavplan.plan import verify
from mavplan.plan.solve import plan

from plan.test_envelope import FW, small  # noqa: E402  (tests/ is on sys.path under pytest)

MISSIONS = Path(__file__).resolve().parents[2] / "missions"


def test_the_planned_turn_is_what_the_weakest_airframe_holds_at_the_roll_limit():
    s = load_scenario(MISSIONS / "paper-2-fw.toml")
    roll = envelope_roll_limit_deg(s)
    assert roll == 15.0
    cap = planned_turn_accel_m_s2(s)
    assert cap == pytest.approx(TURN_EFFICIENCY_MIN * G_M_S2 * math.tan(math.radians(roll)))
    assert cap < s.vehicle.turn_accel_max_m_s2 and cap < math.hypot(*s.vehicle.a_max_m_s2[:2])
    assert planned_turn_accel_m_s2(load_scenario(MISSIONS / "paper-2.toml")) is None   # the paper's point mass
    lim = env.limits(s)
    assert lim.accel_max_xy_m_s2 == pytest.approx(cap)
    steps = planned_turn_steps_m_s2(s, cap, 0.8)
    dt = s.planner.dt_s
    assert steps[0] == pytest.approx(0.8)   # a change of speed needs no bank
    k_full = math.ceil(ROLL_IN_S / dt) - 1
    assert steps[k_full] == pytest.approx(cap) and all(b <= c + 1e-12 for b, c in zip(steps, steps[1:]))
    assert lim.accel_xy(2) == pytest.approx(steps[2]) and lim.accel_xy(len(steps) - 1) == pytest.approx(cap)


@pytest.mark.parametrize("seed", [2, 3])
def test_plans_keep_the_rolled_in_turn_and_verify_names_one_that_does_not(seed):
    s = scenario_from_dict(small(seed, **FW))
    traj = plan(s, time_limit_s=30, quiet=True)
    assert verify.verify(s, traj).ok
    a = np.hypot(traj.acc_m_s2[:, 0], traj.acc_m_s2[:, 1])
    steps = np.array(planned_turn_steps_m_s2(s, planned_turn_accel_m_s2(s), 0.0))
    assert np.all(a <= steps + 1e-6)
    # the same plan turning at the full limit from the first step is not what the aircraft can roll into
    acc = np.array(traj.acc_m_s2, float)
    acc[0, :2] = planned_turn_accel_m_s2(s) * np.array([0.0, 1.0])
    probs = verify.envelope_problems(s, np.asarray(traj.vel_m_s), acc)
    assert any("step 0" in p and "planned turn limit" in p for p in probs)


def test_the_cruise_speed_flies_the_tightest_turn_within_what_the_weakest_airframe_holds():
    s = scenario_from_dict(small(3, **FW))
    traj = plan(s, time_limit_s=30, quiet=True)
    mission = build_mission(s, traj)
    p = dict(mission.params)
    n = traj.arrival_step
    v, a = traj.vel_m_s[:n, :2], traj.acc_m_s2[:n, :2]
    speed = np.hypot(v[:, 0], v[:, 1])
    kappa = np.abs(v[:, 0] * a[:, 1] - v[:, 1] * a[:, 0]) / speed**3
    held = TURN_EFFICIENCY_MIN * G_M_S2 * math.tan(math.radians(p["ROLL_LIMIT_DEG"]))
    cruise = p["AIRSPEED_CRUISE"]
    assert cruise >= s.vehicle.airspeed_min_m_s - 1e-9
    if cruise > s.vehicle.airspeed_min_m_s:   # at airspeed_min the turn speed is not what binds
        assert cruise**2 * kappa.max() <= held * (1 + 0.02)
