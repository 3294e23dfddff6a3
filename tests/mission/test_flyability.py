"""The flyability prediction: a turn flown at the airspeed ArduPlane's TECS lets the aircraft have."""

from __future__ import annotations

import math

import numpy as np

from mavplan.core.aircraft import G_M_S2
from mavplan.mission.flyability import turn_demand

from synthetic_mission import integrate

DT = 0.15


def _turn(v0, n_brake, brake_m_s2, n_turn, lateral_m_s2):
    """A plan east at ``v0`` m/s: braking along its track for ``n_brake`` steps, then a left turn of constant speed."""
    acc = [[-brake_m_s2, 0.0, 0.0]] * n_brake
    v = np.array([v0 - brake_m_s2 * DT * n_brake, 0.0])
    for _ in range(n_turn):  # the acceleration stays square to the velocity, so the speed holds
        u = v / np.linalg.norm(v)
        a = lateral_m_s2 * np.array([-u[1], u[0]])
        acc.append([a[0], a[1], 0.0])
        v = v + a * DT
    traj = integrate([0.0, 0.0, 30.0], [v0, 0.0, 0.0], np.array(acc), DT)
    return traj


def test_a_turn_at_the_cruise_speed_is_flyable_and_needs_what_the_plan_needs():
    traj = _turn(14.0, 0, 0.0, 60, 1.8)
    d = turn_demand(traj, cruise_m_s=14.0, roll_limit_deg=16.0, clmb_max_m_s=4.0)
    assert d.flyable
    assert abs(d.lateral_m_s2 - 1.8) < 0.1
    assert abs(d.flown_speed_m_s - d.plan_speed_m_s) < 0.05
    assert d.brake_m_s2 < 0.05
    # what the weakest airframe measured (ArduPlane SITL's plane) holds at the limit: 0.7 g tan
    assert math.isclose(d.bank_limit_m_s2, 0.7 * G_M_S2 * math.tan(math.radians(16.0)))
    assert not turn_demand(_turn(14.0, 0, 0.0, 60, 2.2), 14.0, 16.0, 4.0).flyable


def test_a_plan_braking_into_its_turn_is_flown_faster_than_planned():
    # 18 → 12 m/s in 3 s (2 m/s²), then a 1.8 m/s² turn: TECS slows by at most 0.5 g TECS_SINK_MIN / V (~0.55 m/s²)
    traj = _turn(18.0, 20, 2.0, 60, 1.8)
    d = turn_demand(traj, cruise_m_s=12.0, roll_limit_deg=16.0, clmb_max_m_s=4.0)
    assert abs(d.plan_speed_m_s - 12.0) < 0.1
    v, dt_brake = 18.0, 0.0
    while dt_brake < d.t_s - 1e-9:   # the speed TECS can have reached, integrated independently
        v -= 0.5 * G_M_S2 * 2.0 / v * DT
        dt_brake += DT
    assert abs(d.flown_speed_m_s - v) < 0.2 and d.flown_speed_m_s > 15.5
    assert abs(d.lateral_m_s2 - 1.8 * (d.flown_speed_m_s / 12.0) ** 2) < 0.1
    assert not d.flyable and abs(d.brake_m_s2 - 2.0) < 0.01
    assert "flies wide" in d.note() and f"{d.lateral_m_s2:.1f}" in d.note()
    # a TECS allowed to slow faster (a larger TECS_SINK_MIN) would have caught the plan up
    assert turn_demand(traj, 12.0, 16.0, 4.0, sink_min_m_s=20.0).flyable
