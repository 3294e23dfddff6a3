"""Turns a fixed-wing can make at a waypoint at the planned speed (ArduPlane's bank limit), and the bank limit
(ROLL_LIMIT_DEG) and turn speed of a mission held to a fixed-wing envelope."""

from __future__ import annotations

import math

import numpy as np

from mavplan.core.scenario import Scenario
from mavplan.core.trajectory import Trajectory
from mavplan.core.turning import (ROLL_OVERSHOOT_DEG, TURN_EFFICIENCY, TURN_EFFICIENCY_MIN,  # noqa: F401
                                  VERDICT_ACC_TOLERANCE, a_xy_max_m_s2, axis_roll_deg, envelope_roll_limit_deg,
                                  held_turn_m_s2)
from mavplan.mission.legs import G_M_S2

TURN_BANK_DEG = 45.0
"""ArduPlane's default ROLL_LIMIT_DEG: the tightest turn the mission may ask for (``unflyable_turns``)."""


def turn_speed_m_s(traj: Trajectory, roll_limit_deg: float) -> float:
    """The horizontal speed at which the plan's tightest turn (largest curvature |v_xy × a_xy| / |v_xy|³ of a step)
    is flown at ``roll_limit_deg`` by the least efficient airframe: √(``held_turn_m_s2`` / κ_max) (inf for a plan
    without a turn).  The plan's turns are held to that turn (``planned_turn_accel_m_s2``), so this is never
    slower than the plan at its tightest turn.

    ArduPlane flies one airspeed (AIRSPEED_CRUISE); a plan that turns hardest where it is slow is flown faster
    there, needs V²κ beyond the bank limit, falls behind and catches up at the limit (gen-1: 15.6 m/s where the
    plan turned at 13.4, 15 m wide of it).
    """
    n = int(traj.arrival_step)
    v = np.asarray(traj.vel_m_s, float)[:n, :2]
    a = np.asarray(traj.acc_m_s2, float)[:n, :2]
    speed = np.maximum(np.hypot(v[:, 0], v[:, 1]), 1.0)
    kappa = np.abs(v[:, 0] * a[:, 1] - v[:, 1] * a[:, 0]) / speed**3
    k_max = float(np.max(kappa)) if len(kappa) else 0.0
    if k_max <= 1e-9:
        return math.inf
    return math.sqrt(held_turn_m_s2(roll_limit_deg) / k_max)


def turn_lead_m(path: np.ndarray, t: np.ndarray, a: int, c: int, b: int) -> float:
    """Distance before waypoint ``c`` where a turn from leg a→c onto c→b must start: R·tan(Δψ/2).

    R = v²/(g·tan TURN_BANK_DEG) at the faster of the two legs' planned horizontal speeds; Δψ is the
    horizontal heading change at c.  Rows of ``path`` (P, 3), times ``t`` (P,).
    """
    u, w = path[c, :2] - path[a, :2], path[b, :2] - path[c, :2]
    lu, lw = float(np.hypot(*u)), float(np.hypot(*w))
    if lu < 1e-9 or lw < 1e-9:
        return 0.0
    turn = abs(math.atan2(u[0] * w[1] - u[1] * w[0], float(u @ w)))
    v = max(lu / max(t[c] - t[a], 1e-9), lw / max(t[b] - t[c], 1e-9))
    radius = v * v / (G_M_S2 * math.tan(math.radians(TURN_BANK_DEG)))
    return radius * math.tan(min(turn, math.radians(179.0)) / 2.0)

def unflyable_turns(path: np.ndarray, t: np.ndarray, index: np.ndarray) -> list[int]:
    """Positions k (into ``index`` (K,)) of waypoints whose turn does not fit between their legs.

    At the planned speed and a bank of TURN_BANK_DEG the aircraft needs R·tan(Δψ/2) before and after
    the waypoint to turn onto the next leg; when a leg is shorter the aircraft is already past the
    *next* waypoint when it completes this one, and ArduPlane's ``Plane::set_next_WP`` then restarts
    the leg from where the aircraft is ("are we already past the waypoint?") — it turns back and flies
    a full circle.  (Measured: a corner detour 4 m and 6 m from its neighbours at 16 m/s.)
    """
    out = []
    for k in range(1, len(index) - 1):
        a, c, b = int(index[k - 1]), int(index[k]), int(index[k + 1])
        lead = turn_lead_m(path, t, a, c, b)
        shortest = min(float(np.hypot(*(path[c, :2] - path[a, :2]))), float(np.hypot(*(path[b, :2] - path[c, :2]))))
        if lead > shortest:
            out.append(k)
    return out
