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
from mavplan.mission.turns import TURN_EFFICIENCY, envelope_roll_limit_deg, held_turn_m_s2

LOITER_BANK_DEG = 30.0
"""Bank of the default loiter circle (``default_loiter_radius_m``)."""
LOITER_WIDEN = 1.1
"""The loiter's circle is checked against the grown obstacles as the whole band from its radius r to this many r:
ArduPlane 4.6.2 SITL flew a 129 m loiter (asked at ``LOITER_SHARE``) as a steady 136.6-137.3 m circle."""
LOITER_SHARE = 0.75
"""With an envelope the default loiter asks this share of the lateral acceleration the aircraft can hold: in ArduPlane
4.6.2 SITL (its plane model) a 96 m loiter asked at the roll limit was flown 102-135 m wide (median 116, bank at the
15° limit), so a circle asked at the limit is flown wider than the ring checked against the obstacles."""


def default_loiter_radius_m(v_goal_m_s: np.ndarray, options: MissionOptions, scenario: Scenario | None = None,
                           cruise_m_s: float = 0.0) -> float:
    """The loiter radius: ``options.loiter_radius_m``, else v²/(g·tan 30°) at the arrival speed, at least 20 m.

    With a fixed-wing envelope the loiter stays inside it as the plan does: the circle is flown at the faster of
    the arrival speed and the cruise speed (the loiter's airspeed), with a lateral acceleration of
    ``LOITER_SHARE`` × the least of min(a_max_x, a_max_y) (a circle turns its acceleration through every
    direction, so each axis sees all of it) and what ROLL_LIMIT_DEG lets the aircraft hold (``TURN_EFFICIENCY``
    · g · tan): a circle asked at the limit is flown wider by ArduPlane, outside the ring checked.
    """
    if options.loiter_radius_m is not None:
        return float(options.loiter_radius_m)
    v_h = float(np.hypot(v_goal_m_s[0], v_goal_m_s[1]))
    a_lat = G_M_S2 * math.tan(math.radians(LOITER_BANK_DEG))
    if scenario is not None and scenario.vehicle.has_envelope:
        v_h = max(v_h, cruise_m_s)
        held = TURN_EFFICIENCY * G_M_S2 * math.tan(math.radians(envelope_roll_limit_deg(scenario)))
        a_lat = LOITER_SHARE * min(a_lat, held, *scenario.vehicle.a_max_m_s2[:2])
    return float(max(20.0, math.ceil(v_h**2 / a_lat)))


def _horizontal_unit(v: np.ndarray, what: str) -> np.ndarray:
    h = np.array([v[0], v[1], 0.0])
    norm = float(np.linalg.norm(h))
    if norm < 1.0:
        raise InputError(f"{what}: horizontal speed {norm:.2f} m/s is too low to give a heading")
    return h / norm

LEAD_IN_M = 400.0
"""The lead-in's length without a fixed-wing envelope (and its least length with one)."""
LEAD_IN_TURN_RADII = 6.0
"""With a fixed-wing envelope the lead-in is at least this many turn radii R = v²/(0.7·g·tan ROLL_LIMIT_DEG) at the
start's horizontal speed.  After the take-off the aircraft flies out to the lead-in's far end and turns back onto
it, swinging out by up to 2R; the lead-in must be long enough to settle on the line.  Measured in ArduPlane
4.6.2 SITL (12/15, paper-1-fw, ROLL_LIMIT_DEG 15 at 13.4 m/s: R ≈ 90 m): with 400 m the swing passed the next two
lead-in waypoints 146 m off the line, and the aircraft reached the start still turning and flew 10-12 m off the plan
for its first 7 s (the emulation, which starts on the plan, 0.3 m)."""


def lead_in_length_m(scenario: Scenario) -> float:
    """The default lead-in length (m): ``LEAD_IN_M``, with a fixed-wing envelope at least ``LEAD_IN_TURN_RADII``
    turn radii at the start's horizontal speed, whole 10 m up."""
    if not scenario.vehicle.has_envelope:
        return LEAD_IN_M
    v = float(np.hypot(*np.asarray(scenario.start_vel_m_s, float)[:2]))
    radius = v * v / held_turn_m_s2(envelope_roll_limit_deg(scenario))
    return max(LEAD_IN_M, 10.0 * math.ceil(LEAD_IN_TURN_RADII * radius / 10.0))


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
    length = lead_in_length_m(scenario) if o.lead_in_m is None else float(o.lead_in_m)
    for frac in (1.0, 2.0 / 3.0, 1.0 / 3.0):
        d = length * frac
        z = start[2] + max(-slope * d, (h_to - start[2]) * frac)
        if ceiling is not None:
            z = min(z, ceiling)
        pts.append(start - u * d + np.array([0.0, 0.0, z - start[2]]))
    return np.array(pts), h_to

RUN_OUTS = (0.5, 1.0, 2.0, 3.0)
"""When no loiter circle through the goal fits, straight run-outs of these many radii along the arrival heading are
tried, each with the circles tangent at its end (the mission gets a waypoint there)."""


def loiter_band_hit(center: np.ndarray, radius_m: float, z: float, boxes: tuple, pieces: tuple,
                    disc: bool = False) -> bool:
    """True when the band of radii r .. ``LOITER_WIDEN`` r about ``center`` at height z (with ``disc``: the whole
    disc out to ``LOITER_WIDEN`` r) meets a grown box or piece; the band is tested as rings at most 1 m apart."""
    outer = LOITER_WIDEN * radius_m
    radii = np.append(np.arange(radius_m, outer, 1.0), outer)
    if disc:
        return ring_conflict(center, outer, z, boxes, True) is not None or \
            ring_solid_hit(center, outer, z, pieces, disc=True) is not None
    return any(ring_conflict(center, float(r), z, boxes, False) is not None or
               ring_solid_hit(center, float(r), z, pieces) is not None for r in radii)


def _fitting(scenario: Scenario, point: np.ndarray, u: np.ndarray | None, radius_m: float, z: float,
             boxes: tuple, pieces: tuple) -> tuple[np.ndarray, float] | None:
    """The clearest circle of ``radius_m`` through ``point`` tangent to ``u`` that meets no grown obstacle."""
    if u is None:
        return None
    right = np.array([u[1], -u[0], 0.0])
    best = None
    for center, signed in ((point + right * radius_m, radius_m), (point - right * radius_m, -radius_m)):
        if not loiter_band_hit(center, radius_m, z, boxes, pieces):
            clearance = ring_clearance(center, radius_m, z, scenario.obstacles)
            if best is None or clearance > best[2]:
                best = (center, signed, clearance)
    return None if best is None else (best[0], best[1])


def loiter_circle(scenario: Scenario, goal: np.ndarray, v_goal: np.ndarray,
                  radius_m: float) -> tuple[np.ndarray, float, np.ndarray | None]:
    """Loiter centre (3,), signed radius (+ clockwise) and the run-out waypoint before it (or None).

    Each circle's band out to ``LOITER_WIDEN`` r clears the grown obstacles.  In order: a circle through the
    goal tangent to the arrival (the clearer side); one centred on the goal
    (its whole disc clear: the aircraft flies out to it); a straight run-out of ``RUN_OUTS`` radii along the
    arrival heading, clear of every grown obstacle, and a circle tangent at its end.
    """
    boxes = scenario.inflated_obstacles
    pieces = grown_pieces(scenario)
    z = goal[2]
    try:
        u = _horizontal_unit(v_goal, "loiter at the goal")
    except InputError:
        u = None
    found = _fitting(scenario, goal, u, radius_m, z, boxes, pieces)
    if found is not None:
        return found[0], found[1], None
    if not loiter_band_hit(goal, radius_m, z, boxes, pieces, disc=True):
        return goal.copy(), radius_m, None  # no tangent circle fits: centred on the goal, whose disc is clear
    for k in RUN_OUTS if u is not None else ():
        end = goal + u * (k * radius_m)
        if added_leg_blocker(scenario, goal, end, pieces) is not None:
            break  # a longer run-out passes the same obstacle
        found = _fitting(scenario, end, u, radius_m, z, boxes, pieces)
        if found is not None:
            return found[0], found[1], end
    raise UnsafePlanError(
        f"no loiter circle of radius {radius_m:.0f} m at the goal (or after a straight run-out of up to "
        f"{RUN_OUTS[-1]:g} radii) clears the obstacles grown by the safety margin; give a smaller "
        f"--loiter-radius-m or another --end")

def landing_approach(scenario: Scenario, goal: np.ndarray, o: MissionOptions) -> tuple[np.ndarray, np.ndarray]:
    """Approach point and landing point (ENU, each (3,)): landing at home, heading chosen to clear the boxes.

    The approach point is ``land_approach_m`` out on the ``land_glide_deg`` glide, nearer on the same glide when
    that height is above the scenario's ceiling (FENCE_ALT_MAX with ``--fence``: a breach is an RTL).

    Every heading in 10° steps is tried; legs goal→approach→touchdown must clear the inflated boxes and
    the turn onto final at the approach point must be at most 150°.  The cost is the path length plus
    50 m per radian of that turn (a turn is flown wide); the cheapest heading is taken.
    """
    pieces = grown_pieces(scenario)
    land = np.zeros(3)
    slope = math.tan(math.radians(o.land_glide_deg))
    h_app = o.land_approach_m * slope
    ceiling = scenario.planner.ceiling_z_m
    if ceiling is not None and 0.0 < ceiling < h_app:   # on the same glide, nearer: above the ceiling is its fence
        h_app = float(ceiling)
    approach_m = h_app / slope
    best = None
    for deg in range(0, 360, 10):
        u = np.array([math.cos(math.radians(deg)), math.sin(math.radians(deg)), 0.0])
        app = land - u * approach_m + np.array([0.0, 0.0, h_app])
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
        cost = float(np.linalg.norm(inbound)) + approach_m + 50.0 * turn
        if best is None or cost < best[0]:
            best = (cost, app)
    if best is None:
        raise UnsafePlanError("no straight landing approach to home clears the boxes grown by the safety margin")
    return best[1], land
