"""Trajectory → geodetic ``mavplan.mission.items.Mission``: the items assembled around the chosen waypoints.

``plan_mission`` takes the waypoints ``select_waypoints`` chose (``mavplan.mission.waypoints``), adds what
the aircraft needs around the plan — an optional take-off lead-in, DO_CHANGE_SPEED, the end behaviour
(loiter, RTL, landing; ``mavplan.mission.manoeuvres``), the ArduPilot home row (``mavplan.mission.home``),
the fence (``mavplan.mission.fences``) — converts ENU to WGS84 with ``pymap3d``, derives the ArduPlane
parameters (``mavplan.mission.params``) and checks every leg of the *rounded* mission against the boxes
grown by the safety margin.  Anything that cannot be made safe raises ``UnsafePlanError``; bad options
raise ``InputError``.

The names other packages use are importable from here too (``__all__``); a saved ``plan.json`` becomes a
mission in ``mavplan.mission.saved``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from mavplan.core.geodesy import deg_to_e7, enu_to_geodetic
from mavplan.core.geometry import segment_distance
from mavplan.core.scenario import Origin, Scenario
from mavplan.core.trajectory import Trajectory
from mavplan.errors import InputError, UnsafePlanError
from mavplan.mission import items as mi
from mavplan.mission.enu import flown_from_mission, mission_enu, positional_items
from mavplan.mission.fences import build_fence, fence_items
from mavplan.mission.flyability import turn_demand
from mavplan.mission.home import AUTOPILOTS, has_home_row
from mavplan.mission.items import home_item
from mavplan.mission.legs import (added_leg_blocker, box_label, grown_pieces, leg_hit, real_solid_hit,
                                  solid_clearance_m)
from mavplan.mission.manoeuvres import (LEAD_IN_M, LOITER_WIDEN, default_loiter_radius_m, landing_approach, lead_in,
                                       lead_in_length_m, loiter_band_hit, loiter_circle)
from mavplan.mission.options import END_BEHAVIOURS, MissionOptions
from mavplan.mission.params import ardupilot_params, param_notes
from mavplan.mission.saved import SavedPlan, load_checked_plan, load_saved_plan
from mavplan.mission.turns import turn_lead_m, unflyable_turns
from mavplan.mission.waypoints import Selection, planned_path, select_waypoints

__all__ = ["AUTOPILOTS", "END_BEHAVIOURS", "MissionBuild", "MissionOptions", "Selection", "ardupilot_params",
           "SavedPlan", "build_fence", "build_mission", "fence_items", "load_checked_plan", "load_saved_plan",
           "mission_enu", "mission_from_plan_file", "param_notes", "plan_mission",
           "planned_path", "positional_items", "select_waypoints", "unflyable_turns"]

ROUNDING_TOL_M = 0.01
"""Legs of the *rounded* mission (degE7, mm altitudes: ≤ 6 mm) are re-checked with boxes shrunk by this."""
TAKEOFF_MIN_PITCH_DEG = 15.0
"""NAV_TAKEOFF's param1: the minimum pitch in the climb."""


@dataclass(frozen=True)
class MissionBuild:
    """``plan_mission``'s answer: the mission and what was decided on the way.

    ``flown_m`` (F, 3): the ENU corners of the straight legs the mission flies (take-off climb, lead-in,
    plan waypoints, landing), all checked against the inflated boxes.  ``notes``: one-line remarks for the
    user (e.g. a box left out of the fence).  ``min_leg_clearance_m``: smallest distance from a flown leg
    to a *real* obstacle (box, polygon or cylinder).  ``param_notes``: why a parameter lies outside
    ArduPilot's documented range (for the ``.parm`` comment).
    """

    mission: mi.Mission
    selection: Selection
    flown_m: np.ndarray
    notes: tuple[str, ...]
    min_leg_clearance_m: float
    loiter_center_m: tuple[float, float, float] | None = None
    loiter_radius_m: float | None = None
    param_notes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        flown = np.array(self.flown_m, dtype=float)  # a read-only copy
        flown.flags.writeable = False
        object.__setattr__(self, "flown_m", flown)


class _Items:
    """Accumulates mission items and their seq numbers."""

    def __init__(self, origin: Origin, home_alt_m: float) -> None:
        self.origin = origin
        self.home_alt_m = home_alt_m
        self.items: list[mi.MissionItem] = []

    def add(self, command: int, enu: np.ndarray | None = None, frame: int | None = None,
            z_alt_m: float = 0.0, **params: float) -> None:
        """Append an item at ``enu`` (relative altitude), or without a position (``z_alt_m`` in ``frame``)."""
        x = y = 0
        z = z_alt_m
        if enu is not None:
            lat, lon, alt = enu_to_geodetic(self.origin, np.asarray(enu, float)[None, :])[0]
            x, y = deg_to_e7(lat), deg_to_e7(lon)
            if x == 0 and y == 0:
                raise InputError("a mission position is at lat/lon 0,0 (the autopilots' 'no position')")
            z = round(float(alt) - self.home_alt_m, 3)
            frame = mi.FRAME_GLOBAL_RELATIVE_ALT_INT if frame is None else frame
        else:
            frame = mi.FRAME_MISSION if frame is None else frame
        for k, v in params.items():
            if not math.isfinite(v):
                raise InputError(f"mission item {command}: {k} = {v} is not finite")
        self.items.append(mi.MissionItem(seq=len(self.items), command=command, frame=frame, x_lat_e7=x,
                                         y_lon_e7=y, z_alt_m=z, **params))


def _home(origin: Origin) -> tuple[float, float, float]:
    lat_e7, lon_e7 = deg_to_e7(origin.lat_deg), deg_to_e7(origin.lon_deg)
    if lat_e7 == 0 and lon_e7 == 0:
        raise InputError("the scenario's origin is at lat/lon 0,0 (the autopilots' 'no position')")
    return lat_e7 / 1e7, lon_e7 / 1e7, origin.alt_amsl_m


def fit_radius(legs_m: np.ndarray) -> np.ndarray:
    """Acceptance radius (whole metres) per waypoint from the lengths (K-1,) of the legs around it (K,)."""
    left = np.concatenate([[np.inf], legs_m])
    right = np.concatenate([legs_m, [np.inf]])
    shorter = np.minimum(left, right)
    return np.clip(np.floor(0.25 * shorter + 0.5), 2, 50).astype(int)


def _takeoff(scenario: Scenario, o: MissionOptions, sel: Selection, out: _Items) -> tuple[np.ndarray, list[np.ndarray]]:
    """Add NAV_TAKEOFF; return the lead-in points (3, 3) and the corners flown before the lead-in.

    For ArduPilot the take-off item has no position: ArduPlane ignores its lat/lon (``Plane::do_takeoff``,
    ArduPlane/commands_logic.cpp) and climbs straight ahead from home, and QGroundControl's ArduPilot
    metadata gives NAV_TAKEOFF an altitude only (src/FirmwarePlugin/APM/APM-MavCmdInfoCommon.json).  A position at home would, for a
    start 20 m high or more, coincide with the start point, and a flight begun at the start would then fly
    out to the first lead-in point and back.  PX4 uses the position as the climb's course, so it keeps it.
    """
    pieces = grown_pieces(scenario)
    # the default length, then (when that is blocked and longer) LEAD_IN_M; a length the user gave, only that
    tries = [o] if o.lead_in_m is not None or lead_in_length_m(scenario) <= LEAD_IN_M else \
        [o, replace(o, lead_in_m=LEAD_IN_M)]
    for i, opt in enumerate(tries):
        lead, h_to = lead_in(scenario, opt)
        climb_top = np.array([0.0, 0.0, h_to])
        corners = [np.zeros(3), climb_top, *lead, sel.points_m[0]]
        hit = next(((a, b, h) for a, b in zip(corners[:-1], corners[1:])
                    if (h := added_leg_blocker(scenario, a, b, pieces)) is not None), None)
        if hit is None:
            break
        if i == len(tries) - 1:
            a, b, h = hit
            raise UnsafePlanError(f"the take-off lead-in leg {np.round(a, 1).tolist()} → {np.round(b, 1).tolist()} "
                                  f"enters {h} grown by the safety margin; change --lead-in-m or start airborne")
    if has_home_row(o.autopilot):
        out.add(mi.CMD_NAV_TAKEOFF, frame=mi.FRAME_GLOBAL_RELATIVE_ALT_INT, z_alt_m=round(float(h_to), 3),
                param1=TAKEOFF_MIN_PITCH_DEG)
    else:
        out.add(mi.CMD_NAV_TAKEOFF, climb_top, param1=TAKEOFF_MIN_PITCH_DEG)
    return lead, corners[:2]


def _plan_radii(o: MissionOptions, sel: Selection, legs: np.ndarray, margin_m: float) -> np.ndarray:
    """param2 (whole metres) of every plan waypoint (K,).

    The goal's is at most the safety margin (at least 2 m): ArduPlane completes a waypoint within its radius, and
    the goal is where the plan ends and the loiter begins, not a corner to cut (a 220 m last leg's quarter, 50 m,
    ended the flight 41 m short of it and turned onto the loiter from there).  It still sequences at the finish
    line through the goal, so a small radius costs no loop."""
    if o.acceptance_radius_m is not None:
        return np.full(len(sel.points_m), int(round(o.acceptance_radius_m)))
    radii = fit_radius(legs)
    radii[-1] = min(int(radii[-1]), max(2, int(math.floor(margin_m))))
    # where no chain of legs lets the turn fit (select_waypoints tried), accept the waypoint once the
    # turn must start, R·tan(Δψ/2) before it: ArduPlane then sequences it before flying past it
    for k in unflyable_turns(sel.path_m, sel.t_s, sel.index):
        lead_m = turn_lead_m(sel.path_m, sel.t_s, sel.index[k - 1], sel.index[k], sel.index[k + 1])
        radii[k] = max(int(radii[k]), min(int(math.ceil(lead_m)), 50))
    return radii


def _end(scenario: Scenario, o: MissionOptions, goal: np.ndarray, v_goal: np.ndarray, out: _Items,
         flown: list[np.ndarray], notes: list[str], cruise_m_s: float) -> tuple[np.ndarray | None, float | None]:
    """Add the end behaviour's items (and its corners to ``flown``); return the loiter centre and radius."""
    boxes = scenario.inflated_obstacles
    loiter_r = default_loiter_radius_m(v_goal, o, scenario, cruise_m_s) if o.end in ("loiter", "rtl") else None
    if loiter_r is not None:  # whole metres, as written (param3, WP_LOITER_RAD) and flown: the circle checked is that one
        loiter_r = float(max(1, round(loiter_r)))
    if o.end == "loiter":
        center, signed, run_out = loiter_circle(scenario, goal, v_goal, loiter_r)
        if run_out is not None:   # the circle is tangent at the end of a straight leg on from the goal
            out.add(mi.CMD_NAV_WAYPOINT, run_out, param2=float(fit_radius(np.array([loiter_r]))[0]))
            flown.append(run_out)
            notes.append(f"no loiter circle of radius {loiter_r:.0f} m fits at the goal: the aircraft flies "
                         f"{float(np.linalg.norm(run_out - goal)):.0f} m on, then loiters")
        out.add(mi.CMD_NAV_LOITER_UNLIM, center, param3=float(round(signed)))
        return center, loiter_r
    if o.end == "rtl":
        home_at_goal_height = np.array([0.0, 0.0, goal[2]])
        pieces = grown_pieces(scenario)
        hit = added_leg_blocker(scenario, goal, home_at_goal_height, pieces)
        if hit is not None:
            raise UnsafePlanError(f"RTL from the goal flies straight home at {goal[2]:.1f} m through "
                                  f"{hit} grown by the safety margin; use --end loiter or land")
        if loiter_band_hit(np.zeros(3), loiter_r, goal[2], boxes, pieces):
            raise UnsafePlanError(f"after RTL the loiter of radius {loiter_r:.0f} m about home (flown up to "
                                  f"{LOITER_WIDEN:g}× wider) meets an obstacle grown by the safety margin; give a "
                                  f"smaller --loiter-radius-m or --end land")
        flown.append(home_at_goal_height)
        out.add(mi.CMD_NAV_RETURN_TO_LAUNCH)
        notes.append(f"RTL returns at the goal's height {goal[2]:.1f} m (RTL_ALTITUDE -1 in the parameter file)")
        return None, loiter_r
    app, land = landing_approach(scenario, goal, o)
    out.add(mi.CMD_DO_LAND_START, land)
    out.add(mi.CMD_NAV_WAYPOINT, app, param2=float(fit_radius(np.array([np.linalg.norm(app[:2] - land[:2])]))[0]))
    out.add(mi.CMD_NAV_LAND, land)
    flown += [app, land]
    return None, None


def plan_mission(scenario: Scenario, traj: Trajectory, options: MissionOptions = MissionOptions()) -> MissionBuild:
    """Build the mission for ``traj`` and report how; see ``MissionOptions``.  Raises InputError/UnsafePlanError."""
    o = options
    o.check()
    notes: list[str] = []
    sel = select_waypoints(scenario, traj, o.tolerance_m, o.leg_spacing_s(scenario.vehicle.has_envelope))
    goal = sel.points_m[-1]
    v_goal = np.asarray(traj.vel_m_s[int(traj.arrival_step)], float)

    home_lat, home_lon, home_alt = _home(scenario.origin)
    out = _Items(scenario.origin, home_alt)
    if has_home_row(o.autopilot):
        out.items.append(home_item(home_lat, home_lon, home_alt))

    flown: list[np.ndarray] = []
    lead = np.zeros((0, 3))
    if o.takeoff:
        lead, climb = _takeoff(scenario, o, sel, out)
        flown += climb + list(lead)
    legs = np.linalg.norm(np.diff(sel.points_m, axis=0), axis=1)
    speeds = legs / np.diff(sel.t_s[sel.index])
    cruise = sel.cruise_m_s
    out.add(mi.CMD_DO_CHANGE_SPEED, param1=0.0, param2=cruise, param3=-1.0)  # airspeed, m/s, throttle unchanged
    if len(lead):
        lead_legs = np.linalg.norm(np.diff(np.vstack([lead, sel.points_m[:1]]), axis=0), axis=1)
        for p, radius in zip(lead, fit_radius(lead_legs)[:-1]):
            out.add(mi.CMD_NAV_WAYPOINT, p, param2=float(radius))
    radii = _plan_radii(o, sel, legs, scenario.planner.safety_margin_m)
    commanded = cruise
    for k, (p, radius) in enumerate(zip(sel.points_m, radii)):
        out.add(mi.CMD_NAV_WAYPOINT, p, param2=float(radius))
        if o.speed_step_m_s is not None and k < len(speeds) and abs(speeds[k] - commanded) > o.speed_step_m_s:
            commanded = round(float(speeds[k]), 1)
            out.add(mi.CMD_DO_CHANGE_SPEED, param1=0.0, param2=commanded, param3=-1.0)
    flown += list(sel.points_m)
    loiter_center, loiter_r = _end(scenario, o, goal, v_goal, out, flown, notes, cruise)

    n_items = len(out.items)
    if n_items > o.max_items:
        raise InputError(f"the mission has {n_items} items, more than the limit of {o.max_items} "
                         f"(--max-items); allow longer legs with a larger --spacing-s or --tolerance-m")

    fence_rows: tuple[mi.MissionItem, ...] = ()
    params: tuple[tuple[str, float], ...] = ()
    if has_home_row(o.autopilot):  # ArduPilot: the parameters the mission needs (PX4 missions carry none)
        params = ardupilot_params(scenario, sel, int(np.floor(np.median(radii) + 0.5)), loiter_r, o.end)
    held = dict(params)
    if "ROLL_LIMIT_DEG" in held:  # held to an envelope: say where the plan's turns cannot be flown as planned
        demand = turn_demand(traj, held["AIRSPEED_CRUISE"], held["ROLL_LIMIT_DEG"], held["TECS_CLMB_MAX"])
        if not demand.flyable:
            notes.append(demand.note())
    if o.fence:
        circle = np.array([0.0, 0.0, goal[2]]) if o.end == "rtl" else loiter_center   # RTL loiters about home
        centred = loiter_center is not None and bool(np.allclose(loiter_center[:2], goal[:2]))
        fence = build_fence(scenario, np.array(flown), circle, loiter_r, loiter_disc=centred)
        fence_rows, notes = fence.items, notes + list(fence.notes)
        if params:
            params += fence.params
    mission = mi.Mission(items=tuple(out.items), home_lat_deg=home_lat, home_lon_deg=home_lon,
                         home_alt_amsl_m=home_alt, autopilot=o.autopilot, fence=fence_rows, params=params)

    # Verify what will be flown: the rounded mission's legs, not the ENU points they came from.
    flown_m = np.array(flown)
    rounded = flown_from_mission(mission, scenario.origin)
    for a, b in zip(rounded[:-1], rounded[1:]):
        box = leg_hit(a, b, scenario.inflated_obstacles, tol_m=ROUNDING_TOL_M)
        if box is not None:
            raise UnsafePlanError(f"mission leg {np.round(a, 2).tolist()} → {np.round(b, 2).tolist()} enters "
                                  f"{box_label(scenario, box)} grown by the safety margin")
        solid = real_solid_hit(scenario, a, b)
        if solid is not None:
            raise UnsafePlanError(f"mission leg {np.round(a, 2).tolist()} → {np.round(b, 2).tolist()} enters {solid}")
    clearance = min(min((segment_distance(a, b, box) for a, b in zip(flown_m[:-1], flown_m[1:])
                         for box in scenario.obstacles), default=math.inf), solid_clearance_m(scenario, flown_m))
    return MissionBuild(mission=mission, selection=sel, flown_m=flown_m, notes=tuple(notes),
                        min_leg_clearance_m=clearance,
                        loiter_center_m=None if loiter_center is None else tuple(float(v) for v in loiter_center),
                        loiter_radius_m=loiter_r if o.end == "loiter" else None, param_notes=param_notes(params, scenario))


def build_mission(scenario: Scenario, traj: Trajectory, options: MissionOptions = MissionOptions()) -> mi.Mission:
    """The mission for ``traj`` (see ``plan_mission``, which also returns the notes and the selection)."""
    return plan_mission(scenario, traj, options).mission


def mission_from_plan_file(path: str | Path, options: MissionOptions | None = None, *,
                           autopilot: str | None = None) -> mi.Mission:
    """The mission of a ``plan.json``, verified again: built with ``options`` when given, else with the
    options the file was exported with (``autopilot`` overriding theirs); see ``mavplan.mission.saved``."""
    saved = load_saved_plan(path)
    return build_mission(saved.scenario, saved.trajectory, saved.options_for(options, autopilot=autopilot))
