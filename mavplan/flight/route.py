"""The route a mission makes ArduPlane fly: its positional nav items, their DO_CHANGE_SPEEDs, where flight starts/ends.

Read from ArduPilot's ``AP_Mission`` (which items are navigation commands, which run in between) and
ArduPlane's ``commands_logic.cpp`` (``verify_nav_wp``: a NAV_WAYPOINT's param2 is its acceptance radius,
stored in whole metres).  The home row of an ArduPilot mission (seq 0) is not flown.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mavplan.core.scenario import Scenario
from mavplan.errors import InputError
from mavplan.mission import items as mi
from mavplan.mission.enu import mission_enu, positional_items
from mavplan.mission.home import first_item_seq


@dataclass(frozen=True)
class Nav:
    """One positional nav item as the emulation flies it."""

    seq: int
    command: int
    pos_m: np.ndarray          # (3,) ENU
    accept_m: float            # param2 as ArduPlane stores it (whole metres, 0: use the turn distance)
    speeds_m_s: tuple[float, ...]  # DO_CHANGE_SPEED airspeeds run when this item becomes active


def route(scenario: Scenario, mission: mi.Mission) -> tuple[list[Nav], tuple[float, ...]]:
    """The mission's positional nav items in order, and the DO_CHANGE_SPEEDs before the first one."""
    pos_items = positional_items(mission)
    if not pos_items:
        raise InputError("the mission has no waypoint to fly")
    enu = mission_enu(mission, scenario.origin)
    by_seq = {it.seq: p for it, p in zip(pos_items, enu)}
    navs: list[Nav] = []
    leading: list[float] = []
    pending: list[float] = []
    for item in mission.items[first_item_seq(mission.autopilot):]:  # the home-row rule (mavplan.mission.home)
        if item.command == mi.CMD_DO_CHANGE_SPEED:
            if item.param2 > 0 and int(round(item.param1)) in (0, 1):  # airspeed (0) or groundspeed (1)
                pending.append(float(item.param2))
            continue
        if item.command == mi.CMD_NAV_TAKEOFF:
            continue  # the flight starts airborne at the start: a take-off (PX4's keeps its position) is not flown
        if item.seq in by_seq:
            if navs:
                prev = navs[-1]
                navs[-1] = Nav(prev.seq, prev.command, prev.pos_m, prev.accept_m, tuple(pending))
            else:
                leading = list(pending)
            pending = []
            radius = float(min(int(abs(item.param2)), 255)) if item.command == mi.CMD_NAV_WAYPOINT else 0.0
            navs.append(Nav(item.seq, item.command, np.asarray(by_seq[item.seq], float), radius, ()))
        elif item.command in (mi.CMD_NAV_RETURN_TO_LAUNCH, mi.CMD_NAV_LAND):
            continue
    if navs and pending:
        prev = navs[-1]
        navs[-1] = Nav(prev.seq, prev.command, prev.pos_m, prev.accept_m, tuple(pending))
    return navs, tuple(leading)


def start_and_end(scenario: Scenario, navs: list[Nav]) -> tuple[int, int]:
    """Index of the first nav item to fly to from the start, and of the goal's item (where flight ends)."""
    start = np.asarray(scenario.start_pos_m, float)
    best, best_d = 0, math.inf
    for k, nav in enumerate(navs):
        a = navs[k - 1].pos_m if k > 0 else nav.pos_m
        ab = nav.pos_m - a
        t = float(np.clip(np.dot(start - a, ab) / max(float(np.dot(ab, ab)), 1e-9), 0.0, 1.0))
        d = float(np.linalg.norm(a + t * ab - start))
        if d < best_d - 1e-6:
            best, best_d = k, d
    if np.linalg.norm(navs[best].pos_m - start) < 1.0 and best + 1 < len(navs):
        best += 1
    goal = np.asarray(scenario.goal_pos_m, float)
    end = None
    for k in range(best, len(navs)):
        if navs[k].command != mi.CMD_NAV_LOITER_UNLIM and np.linalg.norm(navs[k].pos_m - goal) < 1.0:
            end = k
            break
    if end is None:  # a foreign mission: fly to the last waypoint before a loiter, RTL or landing
        end = len(navs) - 1
        while end > best and navs[end].command in (mi.CMD_NAV_LOITER_UNLIM, mi.CMD_NAV_LAND):
            end -= 1
    return best, end
