"""Turns a fixed-wing can make at a waypoint at the planned speed (ArduPlane's bank limit)."""

from __future__ import annotations

import math

import numpy as np

from mavplan.mission.legs import G_M_S2

TURN_BANK_DEG = 45.0
"""ArduPlane's default ROLL_LIMIT_DEG: the tightest turn the mission may ask for (``unflyable_turns``)."""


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
