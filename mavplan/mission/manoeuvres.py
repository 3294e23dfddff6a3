"""What the aircraft flies around the plan: the take-off lead-in, the loiter at the goal, the landing.

Each piece is checked against the boxes grown by the safety margin; one that cannot be made safe raises
``UnsafePlanError``, an option that does not fit the scenario ``InputError``.
"""

from __future__ import annotations

import math

import numpy as np

from mavplan.core.scenario import Scenario
from mavplan.errors import InputError, UnsafePlanError
from mavplan.mission.legs import G_M_S2, added_leg_blocker, grown_pieces, ring_clearance, ring_conflict, ring_solid_hit
from mavplan.mission.options import MissionOptions

LOITER_BANK_DEG = 30.0
"""Bank of the default loiter circle (``default_loiter_radius_m``)."""


def default_loiter_radius_m(v_goal_m_s: np.ndarray, options: MissionOptions) -> float:
    """The loiter radius: ``options.loiter_radius_m``, else v²/(g·tan 30°) at the arrival speed, at least 20 m."""
    if options.loiter_radius_m is not None:
        return float(options.loiter_radius_m)
    v_h = float(np.hypot(v_goal_m_s[0], v_goal_m_s[1]))
    return float(max(20.0, math.ceil(v_h**2 / (G_M_S2 * math.tan(math.radians(LOITER_BANK_DEG))))))


def _horizontal_unit(v: np.ndarray, what: str) -> np.ndarray:
    h = np.array([v[0], v[1], 0.0])
    norm = float(np.linalg.norm(h))
    if norm < 1.0:
        raise InputError(f"{what}: horizontal speed {norm:.2f} m/s is too low to give a heading")
    return h / norm

def lead_in(scenario: Scenario, o: MissionOptions) -> tuple[np.ndarray, float]:
    """ENU points (3, 3) of the lead-in, farthest first, and the take-off altitude (m above home)."""
    start = np.asarray(scenario.start_pos_m, float)
    vel = np.asarray(scenario.start_vel_m_s, float)
    u = _horizontal_unit(vel, "take-off lead-in")
    slope = vel[2] / float(np.hypot(vel[0], vel[1]))
    ceiling = scenario.planner.ceiling_z_m
    if o.takeoff_alt_m is None:
        h_to = max(start[2], 20.0) if ceiling is None else min(max(start[2], 20.0), ceiling)
    else:
        h_to = float(o.takeoff_alt_m)
        if ceiling is not None and h_to > ceiling:
            raise InputError(f"takeoff_alt_m {h_to:g} m is above the scenario's ceiling_z_m {ceiling:g} m")
    pts = []
    for frac in (1.0, 2.0 / 3.0, 1.0 / 3.0):
        d = o.lead_in_m * frac
        z = start[2] + max(-slope * d, (h_to - start[2]) * frac)
        if ceiling is not None:
            z = min(z, ceiling)
        pts.append(start - u * d + np.array([0.0, 0.0, z - start[2]]))
    return np.array(pts), h_to

def loiter_circle(scenario: Scenario, goal: np.ndarray, v_goal: np.ndarray, radius_m: float) -> tuple[np.ndarray, float]:
    """Loiter centre (3,) and signed radius (+ clockwise): a circle through the goal, tangent to the arrival."""
    boxes = scenario.inflated_obstacles
    pieces = grown_pieces(scenario)
    try:
        u = _horizontal_unit(v_goal, "loiter at the goal")
    except InputError:
        u = None
    candidates: list[tuple[np.ndarray, float, bool]] = []
    if u is not None:
        right = np.array([u[1], -u[0], 0.0])
        candidates += [(goal + right * radius_m, radius_m, False), (goal - right * radius_m, -radius_m, False)]
    best = None
    for center, signed, disc in candidates:
        if ring_conflict(center, radius_m, goal[2], boxes, disc) is None and \
                ring_solid_hit(center, radius_m, goal[2], pieces) is None:
            clearance = ring_clearance(center, radius_m, goal[2], scenario.obstacles)
            if best is None or clearance > best[2]:
                best = (center, signed, clearance)
    if best is None and ring_conflict(goal, radius_m, goal[2], boxes, disc=True) is None and \
            ring_solid_hit(goal, radius_m, goal[2], pieces, disc=True) is None:
        best = (goal.copy(), radius_m, 0.0)  # no tangent circle fits: centred on the goal, whose disc is clear
    if best is None:
        raise UnsafePlanError(
            f"no loiter circle of radius {radius_m:.0f} m at the goal clears the boxes grown by the safety "
            f"margin; give a smaller --loiter-radius-m or another --end")
    return best[0], best[1]

def landing_approach(scenario: Scenario, goal: np.ndarray, o: MissionOptions) -> tuple[np.ndarray, np.ndarray]:
    """Approach point and landing point (ENU, each (3,)): landing at home, heading chosen to clear the boxes.

    Every heading in 10° steps is tried; legs goal→approach→touchdown must clear the inflated boxes and
    the turn onto final at the approach point must be at most 150°.  The cost is the path length plus
    50 m per radian of that turn (a turn is flown wide); the cheapest heading is taken.
    """
    pieces = grown_pieces(scenario)
    land = np.zeros(3)
    h_app = o.land_approach_m * math.tan(math.radians(o.land_glide_deg))
    best = None
    for deg in range(0, 360, 10):
        u = np.array([math.cos(math.radians(deg)), math.sin(math.radians(deg)), 0.0])
        app = land - u * o.land_approach_m + np.array([0.0, 0.0, h_app])
        inbound = app - goal
        turn = 0.0
        if np.linalg.norm(inbound[:2]) > 1e-6:
            cos_turn = float(inbound[:2] @ u[:2]) / float(np.linalg.norm(inbound[:2]))
            turn = math.acos(min(max(cos_turn, -1.0), 1.0))
            if turn > math.radians(150.0):
                continue
        if added_leg_blocker(scenario, goal, app, pieces) is not None or \
                added_leg_blocker(scenario, app, land, pieces) is not None:
            continue
        cost = float(np.linalg.norm(inbound)) + o.land_approach_m + 50.0 * turn
        if best is None or cost < best[0]:
            best = (cost, app)
    if best is None:
        raise UnsafePlanError("no straight landing approach to home clears the boxes grown by the safety margin")
    return best[1], land
