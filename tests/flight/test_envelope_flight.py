"""Missions held to the envelope (the .parm of mavplan.mission.params), flown calm in the emulation and judged by
the default verdict: a plan that keeps its speed through its turn passes; one that brakes into the turn faster than
ArduPlane's TECS can slow is predicted unflyable (mavplan.mission.flyability) and indeed fails."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from mavplan.core.aircraft import aircraft_envelope
from mavplan.core.scenario import Box
from mavplan.mission.build import plan_mission
from mavplan.validate import fly_and_judge

from synthetic_mission import integrate, swerve

DT = 0.15


def _turning(v0_m_s: float, brake_m_s2: float, brake_s: float, lateral_m_s2: float, turn_deg: float = 90.0):
    """(Scenario, Trajectory): east at 25 m, braking along the track, then a constant-speed left turn and 3 s on;
    climbing 0.5 m/s throughout; a box 6 m outside the plan's arc beyond the turn's exit (the mpuav envelope)."""
    acc = [[-brake_m_s2, 0.0, 0.0]] * round(brake_s / DT) + [[0.0, 0.0, 0.0]] * round(2.0 / DT)
    v = np.array([v0_m_s - brake_m_s2 * brake_s, 0.0])
    heading = 0.0
    while heading < np.radians(turn_deg):
        u = v / np.linalg.norm(v)
        a = lateral_m_s2 * np.array([-u[1], u[0]])
        acc.append([a[0], a[1], 0.0])
        v_next = v + a * DT
        heading += abs(np.arctan2(v[0] * v_next[1] - v[1] * v_next[0], v @ v_next))
        v = v_next
    acc += [[0.0, 0.0, 0.0]] * round(3.0 / DT)
    traj = integrate([0.0, 0.0, 25.0], [v0_m_s, 0.0, 0.5], np.array(acc), DT)
    base, _ = swerve()
    env = aircraft_envelope("mpuav")
    vehicle = dataclasses.replace(base.vehicle, a_max_m_s2=(2.0, 2.0, 2.0), aircraft="mpuav",
                                  **{k: getattr(env, k) for k in ("airspeed_min_m_s", "airspeed_max_m_s",
                                                                  "climb_rate_max_m_s", "sink_rate_max_m_s",
                                                                  "bank_max_deg", "sink_rate_at_airspeed_min_m_s")})
    exit_ = traj.pos_m[-round(3.0 / DT) - 1]
    box = Box((float(exit_[0]) + 6.0, float(exit_[1]) - 10.0, -10.0), (float(exit_[0]) + 26.0, float(exit_[1]) + 30.0,
                                                                       60.0), "outside")
    planner = dataclasses.replace(base.planner, horizon_s=float(traj.t_s[-1]), dt_s=DT)
    scenario = dataclasses.replace(base, name="turning", vehicle=vehicle, obstacles=(box,), planner=planner,
                                   start_pos_m=(0.0, 0.0, 25.0), start_vel_m_s=(v0_m_s, 0.0, 0.5),
                                   goal_pos_m=tuple(float(c) for c in traj.pos_m[-1]))
    return scenario, traj


@pytest.mark.slow
@pytest.mark.sim
def test_a_plan_that_keeps_its_speed_through_the_turn_flies_calm_within_every_limit():
    # L1 meets the turn late and catches up at ROLL_LIMIT_DEG (16°, 2.8 m/s²): the p99 on the turn's entry axis
    # measured 2.14 m/s² for this 1.2 m/s² turn, 2.41 for 1.5 and 2.63 for 1.8 (which fails the 2.5 limit)
    scenario, traj = _turning(14.0, 0.0, 0.0, 1.2)
    build = plan_mission(scenario, traj)
    assert not any(n.startswith("flyability") for n in build.notes)
    r = fly_and_judge(scenario, build.mission)
    assert r.passed, r.failures
    assert r.end_reason == "goal" and r.goal_miss_m <= r.safety_margin_m and r.min_clearance_m > 0
    assert max(r.p99_abs_acc_m_s2) <= 1.25 * 2.0 and r.envelope and all(c.passed for c in r.envelope)
    assert r.p99_bank_deg < dict(build.mission.params)["ROLL_LIMIT_DEG"] + 2.0


@pytest.mark.slow
@pytest.mark.sim
def test_a_plan_braking_into_its_turn_is_predicted_unflyable_and_fails_the_verdict():
    scenario, traj = _turning(18.0, 2.0, 3.0, 2.0)   # 18 → 12 m/s in 3 s, then a 2 m/s² turn at 12 m/s
    build = plan_mission(scenario, traj)
    assert any(n.startswith("flyability") for n in build.notes)
    r = fly_and_judge(scenario, build.mission)
    assert not r.passed
    assert any("acceleration" in f or "misses the goal" in f or "enters" in f for f in r.failures), r.failures
