"""The fence a mission carries: the obstacles as exclusion polygons, the ceiling as an altitude fence, and
the ArduPlane parameters without which ArduPlane ignores both (``FENCE_ENABLE``, ``FENCE_TYPE``,
``FENCE_ACTION``, ``FENCE_ALT_MAX``; names, bits and values from ArduPilot's ``libraries/AC_Fence/AC_Fence.cpp``
and ``AC_Fence.h``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import shapely

from mavplan.core.geodesy import deg_to_e7, enu_to_geodetic
from mavplan.core.geometry import segment_intersects_box
from mavplan.core.scenario import Box, Scenario
from mavplan.core.shapes import Cylinder, PolygonPrism, Prism
from mavplan.mission import items as mi
from mavplan.mission.items import fence_polygon_items
from mavplan.mission.legs import box_label, solid_hit, solid_label
from mavplan.mission.manoeuvres import loiter_band_hit

# AC_Fence.h: FENCE_TYPE bits
FENCE_TYPE_ALT_MAX = 1
FENCE_TYPE_POLYGON = 4
FENCE_ACTION_RTL = 1
"""Plane's FENCE_ACTION 1 (RTL), also ArduPilot's default: the breach action of the fences mavplan writes."""
FENCE_ALT_MAX_RANGE_M = (10.0, 1000.0)
"""FENCE_ALT_MAX's documented range (AC_Fence.cpp)."""


@dataclass(frozen=True)
class Fence:
    """``items``: MISSION_TYPE_FENCE items; ``params``: the ArduPlane parameters that make them act (empty when
    nothing is fenced); ``notes``: one line per box left out, and one when the fence protects nothing."""

    items: tuple[mi.MissionItem, ...]
    params: tuple[tuple[str, float], ...]
    notes: tuple[str, ...]


def build_fence(scenario: Scenario, flown_m: np.ndarray, loiter_center_m: np.ndarray | None = None,
                loiter_radius_m: float | None = None, loiter_disc: bool = False) -> Fence:
    """The fence for a mission flying the legs ``flown_m`` (F, 3) (and the loiter circle, if any).

    Polygons: ``fence_items``.  Altitude: the scenario's ``ceiling_z_m`` (metres above home, as FENCE_ALT_MAX
    is) when it has one inside FENCE_ALT_MAX's range.  FENCE_TYPE holds the bits of what is there,
    FENCE_ENABLE 1 turns it on, FENCE_ACTION 1 returns to launch on a breach.
    """
    items, left_out = fence_items(scenario, flown_m, loiter_center_m, loiter_radius_m, loiter_disc)
    notes = [f"fence: {label} left out: the mission crosses its footprint grown by the safety margin (over it, "
             f"inside it or close by), and a fence is 2-D" for label in left_out]
    fence_type = FENCE_TYPE_POLYGON if items else 0
    params: list[tuple[str, float]] = []
    ceiling = scenario.planner.ceiling_z_m
    if ceiling is not None:
        lo, hi = FENCE_ALT_MAX_RANGE_M
        if lo <= ceiling <= hi:
            fence_type |= FENCE_TYPE_ALT_MAX
            params.append(("FENCE_ALT_MAX", float(ceiling)))
        else:
            notes.append(f"fence: the ceiling {ceiling:g} m is outside FENCE_ALT_MAX's {lo:g}-{hi:g} m: no altitude fence")
    if fence_type == 0:
        why = "every obstacle is left out" if scenario.obstacles or scenario.solids else "the scenario has no obstacle"
        notes.append(f"fence: protects nothing ({why} and there is no ceiling): no fence parameters written")
        return Fence(items=items, params=(), notes=tuple(notes))
    params = [("FENCE_ENABLE", 1.0), ("FENCE_TYPE", float(fence_type)), ("FENCE_ACTION", float(FENCE_ACTION_RTL)),
              *params]
    return Fence(items=items, params=tuple(params), notes=tuple(notes))


def fence_items(scenario: Scenario, flown_m: np.ndarray,
                loiter_center_m: np.ndarray | None = None,
                loiter_radius_m: float | None = None,
                disc: bool = False) -> tuple[tuple[mi.MissionItem, ...], tuple[str, ...]]:
    """Exclusion polygons and circles (MISSION_TYPE_FENCE items) of the real obstacle footprints — boxes and
    polygon prisms as polygons, cylinders as circles — and the obstacles left out.

    A fence is 2-D: an obstacle whose inflated footprint any flown leg (F, 3) or the loiter circle crosses in
    plan view would be "breached" by the mission itself (it flies over it), so it is left out; ArduPlane answers
    a breach with an RTL, a leg nobody checked.  The loiter is its band out to ``LOITER_WIDEN`` r, as the
    obstacle checks take it (ArduPlane flies it wide), and with ``disc`` (a circle centred on the goal, flown out
    to from its centre) the whole disc; after an RTL it is the circle about home.
    """
    polygons = []
    left_out = []
    legs = list(zip(flown_m[:-1], flown_m[1:]))
    for i, box in enumerate(scenario.obstacles):
        m = scenario.margin_of(i)
        tall = Box((box.min_m[0] - m, box.min_m[1] - m, -1e9), (box.max_m[0] + m, box.max_m[1] + m, 1e9))
        crossed = any(segment_intersects_box(a, b, tall) for a, b in legs)
        if not crossed and loiter_center_m is not None and loiter_radius_m is not None:
            crossed = loiter_band_hit(np.asarray(loiter_center_m), loiter_radius_m, 0.0, (tall,), (), disc=disc)
        if crossed:
            left_out.append(box_label(scenario, i))
            continue
        polygons.append(_geo(scenario, [(box.min_m[0], box.min_m[1]), (box.max_m[0], box.min_m[1]),
                                        (box.max_m[0], box.max_m[1]), (box.min_m[0], box.max_m[1])]))
    circles: list[mi.MissionItem] = []
    for s, solid in enumerate(scenario.solids):
        m = scenario.solid_margin_of(s)
        tall = tuple((solid_label(scenario, s), Prism(p.xy_m, -1e9, 1e9, p.margin_m + m)) for p in solid.pieces)
        crossed = any(solid_hit(a, b, tall) is not None for a, b in legs)
        if not crossed and loiter_center_m is not None and loiter_radius_m is not None:
            crossed = loiter_band_hit(np.asarray(loiter_center_m), loiter_radius_m, 0.0, (), tall, disc=disc)
        if not crossed and isinstance(solid, PolygonPrism) and solid.holes_m and len(flown_m):
            # its outline is fenced, holes and all: a mission flown inside a hole (a courtyard) crosses no piece
            crossed = bool(np.any(shapely.contains_xy(shapely.Polygon(solid.outline_m), flown_m[:, 0], flown_m[:, 1])))
        if crossed:
            left_out.append(solid_label(scenario, s))
        elif isinstance(solid, Cylinder):  # an exclusion circle: NAV_FENCE_CIRCLE_EXCLUSION, param1 = radius
            lat_e7, lon_e7 = _geo(scenario, [solid.center_m])[0]
            circles.append(mi.MissionItem(seq=0, command=mi.CMD_NAV_FENCE_CIRCLE_EXCLUSION, frame=mi.FRAME_GLOBAL,
                                          param1=float(solid.radius_m), x_lat_e7=lat_e7, y_lon_e7=lon_e7,
                                          mission_type=mi.MISSION_TYPE_FENCE))
        elif isinstance(solid, PolygonPrism):  # its outline (a hole in it is fenced off too)
            polygons.append(_geo(scenario, list(solid.outline_m)))
    items = fence_polygon_items(polygons) + tuple(circles)
    return tuple(dataclasses.replace(it, seq=k) for k, it in enumerate(items)), tuple(left_out)


def _geo(scenario: Scenario, xy_m: list[tuple[float, float]]) -> list[tuple[int, int]]:
    """(lat_e7, lon_e7) of ENU points (x, y) on the ground about the scenario's origin."""
    enu = np.array([[x, y, 0.0] for x, y in xy_m])
    return [(deg_to_e7(lat), deg_to_e7(lon)) for lat, lon, _ in enu_to_geodetic(scenario.origin, enu)]
