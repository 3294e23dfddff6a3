"""Turns a fixed-wing can make at a waypoint at the planned speed (ArduPlane's bank limit), and the bank limit
(ROLL_LIMIT_DEG) and turn speed of a mission held to a fixed-wing envelope."""

from __future__ import annotations

import math

import numpy as np

from mavplan.core.scenario import Scenario
from mavplan.core.trajectory import Trajectory
from mavplan.mission.legs import G_M_S2

TURN_BANK_DEG = 45.0
"""ArduPlane's default ROLL_LIMIT_DEG: the tightest turn the mission may ask for (``unflyable_turns``)."""
VERDICT_ACC_TOLERANCE = 1.25
"""The verdict's tolerance on a limit (``mavplan.validate.ACC_TOLERANCE``: p99 of |a| per axis <= 1.25 x a_max)."""
TURN_EFFICIENCY = 0.88
"""Turn acceleration flown per g·tan(bank) by the bundled airframe in the flight emulation (mpuav has no rudder:
its sideslip's side force): 2.54 m/s² at a held 16.3° bank, 2.37 at 15.5° (``bench/flyable_flight.py``, calm)."""
ROLL_OVERSHOOT_DEG = 0.7
"""How far the flown bank's p99 exceeds ROLL_LIMIT_DEG while a turn is held at the limit (15.3-15.7° at 15°)."""


def a_xy_max_m_s2(scenario: Scenario) -> float:
    """The largest horizontal acceleration the plan may use: the per-axis a_max box's |a_xy|, within
    g·tan(bank_max)."""
    ax, ay = scenario.vehicle.a_max_m_s2[0], scenario.vehicle.a_max_m_s2[1]
    a_xy = math.hypot(ax, ay)
    turn = scenario.vehicle.turn_accel_max_m_s2
    return a_xy if turn is None else min(a_xy, turn)


def axis_roll_deg(scenario: Scenario) -> float:
    """The largest bank whose turn, held at the limit with the track along x or y, flies at most the verdict's
    1.25 x a_max on the other axis: atan(1.25 · min(a_max_x, a_max_y) / (TURN_EFFICIENCY · g)) - ROLL_OVERSHOOT_DEG.

    ArduPlane's L1 catches up with a plan it fell behind at ROLL_LIMIT_DEG, and a turn there is the same lateral
    acceleration whatever the heading: along an axis all of it is on the other one (measured: a 16° limit flew
    p99 2.5-2.9 m/s² there against 2.5; 15° flew 2.3-2.5).
    """
    a_axis = min(float(scenario.vehicle.a_max_m_s2[0]), float(scenario.vehicle.a_max_m_s2[1]))
    return math.degrees(math.atan(VERDICT_ACC_TOLERANCE * a_axis / (TURN_EFFICIENCY * G_M_S2))) - ROLL_OVERSHOOT_DEG


def envelope_roll_limit_deg(scenario: Scenario) -> float:
    """ROLL_LIMIT_DEG of a mission held to an envelope: min(bank_max, atan(|a_max_xy| / g), ``axis_roll_deg``),
    whole degrees down, at least 5."""
    roll = min(math.degrees(math.atan(a_xy_max_m_s2(scenario) / G_M_S2)), axis_roll_deg(scenario))
    if scenario.vehicle.bank_max_deg is not None:
        roll = min(roll, scenario.vehicle.bank_max_deg)
    return float(max(math.floor(roll + 1e-9), 5))


def turn_speed_m_s(traj: Trajectory, roll_limit_deg: float) -> float:
    """The horizontal speed at which the plan's tightest turn (largest curvature |v_xy × a_xy| / |v_xy|³ of a step)
    is flown at ``roll_limit_deg``: √(TURN_EFFICIENCY · g · tan(bank) / κ_max) (inf for a plan without a turn).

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
    return math.sqrt(TURN_EFFICIENCY * G_M_S2 * math.tan(math.radians(roll_limit_deg)) / k_max)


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
