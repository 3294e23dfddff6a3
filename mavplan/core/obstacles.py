"""The scenario's polygon and cylinder obstacles: parse ``[[obstacles]]`` tables, check them, check a plan against them.

A table with ``polygon_m`` (ENU metres) or ``polygon_lat_lon_deg`` (WGS84, about the scenario's origin) is a
``PolygonPrism``; one with ``center_m`` or ``center_lat_lon_deg`` and ``radius_m`` is a ``Cylinder``.  Both take
``z_max_m`` (required), ``z_min_m`` (default 0), ``name`` and ``margin_m`` (its own safety margin, finite and
≥ 0; absent: ``planner.safety_margin_m``); a polygon may also take ``holes_m``.  Boxes
(``min_m`` / ``max_m``) stay in ``mavplan.core.scenario``.  Every problem is an ``InputError`` of one line naming
the file and the obstacle.
"""

from __future__ import annotations

import math
import unicodedata
from dataclasses import replace
from typing import Any, Iterable, Sequence

import numpy as np

from mavplan.core.geodesy import Origin, geodetic_to_enu
from mavplan.core.shapes import Cylinder, PolygonPrism, Prism, Solid, cylinder, polygon_prism
from mavplan.errors import InputError

POLYGON_KEYS = {"polygon_m", "polygon_lat_lon_deg"}
CYLINDER_KEYS = {"center_m", "center_lat_lon_deg"}
_COMMON = {"z_min_m", "z_max_m", "name", "margin_m"}
_POLYGON_ALLOWED = POLYGON_KEYS | _COMMON | {"holes_m"}
_CYLINDER_ALLOWED = CYLINDER_KEYS | _COMMON | {"radius_m"}
POS_TOL_M = 1e-4
"""Tolerance on positions against the grown pieces (the value of ``mavplan.plan.verify.POS_TOL_M``, which core
cannot import)."""


def is_solid_table(table: Any) -> bool:
    """True for an ``[[obstacles]]`` table that describes a polygon or a cylinder (not a box)."""
    return isinstance(table, dict) and bool(set(table) & (POLYGON_KEYS | CYLINDER_KEYS))


def label(where: str, name: str) -> str:
    """``obstacles[3] 'Town hall'``: the place and the name, for messages."""
    return f"{where} {name!r}" if name else where


def check_name(value: Any, where: str, *, required: bool = False) -> str:
    """A name from a file (a scenario's, an obstacle's, a map feature's): a string, non-empty when ``required``,
    without control characters or line breaks (a name is quoted in one-line messages and on stdout)."""
    if not isinstance(value, str) or (required and not value.strip()):
        raise InputError(f"{where}: expected a {'non-empty ' if required else ''}string")
    bad = next((c for c in value if unicodedata.category(c) in ("Cc", "Zl", "Zp")), None)
    if bad is not None:
        raise InputError(f"{where}: holds the control character {bad!r}; a name is one line of text")
    return value


def _shown(v: Any) -> str:
    """A bad value for a one-line message: a string quoted (a newline in it stays ``\\n``), at most 40 characters."""
    try:
        text = repr(v) if isinstance(v, str) else str(v)  # str() of a huge int: its digits, no OverflowError
    except ValueError:  # more digits than Python prints
        text = "an integer of over 4300 digits"
    return text if len(text) <= 40 else text[:37] + "..."


def _number(v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v) if isinstance(v, float)
                                                                                   or abs(v) < 1e308 else math.inf):
        raise InputError(f"{where}: expected a finite number, got {_shown(v)}")  # a huge int: no OverflowError
    return float(v)


def _pairs(v: Any, where: str) -> list[tuple[float, float]]:
    if not isinstance(v, list) or not all(isinstance(p, list) and len(p) == 2 for p in v):
        raise InputError(f"{where}: expected a list of [a, b] pairs")
    return [(_number(a, f"{where}[{i}][0]"), _number(b, f"{where}[{i}][1]")) for i, (a, b) in enumerate(v)]


def latlon_to_xy(origin: Origin, lat_lon_deg: Iterable[tuple[float, float]], where: str) -> list[tuple[float, float]]:
    """WGS84 [lat, lon] pairs → ENU (x east, y north) metres about ``origin`` at the origin's altitude."""
    ll = np.asarray(list(lat_lon_deg), float).reshape(-1, 2)
    if not np.all(np.isfinite(ll)):
        raise InputError(f"{where}: latitude and longitude must be finite numbers")
    if np.any(np.abs(ll[:, 0]) > 90.0) or np.any(np.abs(ll[:, 1]) > 180.0):
        raise InputError(f"{where}: latitude must be within [-90, 90] and longitude within [-180, 180]")
    enu = geodetic_to_enu(origin, ll[:, 0], ll[:, 1], np.full(len(ll), origin.alt_amsl_m))
    return [(float(e), float(n)) for e, n in enu[:, :2]]


def parse_solid(table: dict[str, Any], where: str, origin: Origin, source: str = "<scenario>") -> Solid:
    """One ``[[obstacles]]`` polygon or cylinder table → a checked ``PolygonPrism`` or ``Cylinder``."""
    prefix = f"{source}: {where}"
    name = check_name(table.get("name", ""), f"{prefix}.name")
    is_poly = bool(set(table) & POLYGON_KEYS)
    allowed = _POLYGON_ALLOWED if is_poly else _CYLINDER_ALLOWED
    kinds = POLYGON_KEYS if is_poly else CYLINDER_KEYS
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise InputError(f"{prefix}.{unknown[0]}: unknown key for a {'polygon' if is_poly else 'cylinder'} "
                         "obstacle (a typo, or box and polygon keys mixed?)")
    given = sorted(set(table) & kinds)
    if len(given) != 1:
        raise InputError(f"{prefix}: give exactly one of {' or '.join(sorted(kinds))}, got {' and '.join(given)}")
    for req in ("z_max_m",) + (() if is_poly else ("radius_m",)):
        if req not in table:
            raise InputError(f"{prefix}.{req}: missing required key")
    z_min = _number(table.get("z_min_m", 0.0), f"{prefix}.z_min_m")
    z_max = _number(table["z_max_m"], f"{prefix}.z_max_m")
    margin = _number(table["margin_m"], f"{prefix}.margin_m") if "margin_m" in table else None
    if margin is not None and margin < 0:
        raise InputError(f"{prefix}.margin_m: must be >= 0, got {table['margin_m']}")
    return replace(_shape(table, prefix, given[0], is_poly, z_min, z_max, name, f"{source}: {label(where, name)}",
                          origin), margin_m=margin)


def _shape(table: dict[str, Any], prefix: str, key: str, is_poly: bool, z_min: float, z_max: float, name: str,
           where_named: str, origin: Origin) -> Solid:
    """The polygon or cylinder of a table whose keys ``parse_solid`` has checked (``key``: its outline's)."""
    if is_poly:
        pts = _pairs(table[key], f"{prefix}.{key}")
        if key == "polygon_lat_lon_deg":
            pts = latlon_to_xy(origin, pts, f"{prefix}.{key}")
        raw_holes = table.get("holes_m", [])
        if not isinstance(raw_holes, list):
            raise InputError(f"{prefix}.holes_m: expected a list of polygons")
        holes = [_pairs(h, f"{prefix}.holes_m[{i}]") for i, h in enumerate(raw_holes)]
        return polygon_prism(pts, z_min, z_max, holes, name, where=where_named)
    c = table[key]
    if not (isinstance(c, list) and len(c) == 2):
        raise InputError(f"{prefix}.{key}: expected a pair [a, b]")
    centre = (_number(c[0], f"{prefix}.{key}[0]"), _number(c[1], f"{prefix}.{key}[1]"))
    if key == "center_lat_lon_deg":
        centre = latlon_to_xy(origin, [centre], f"{prefix}.{key}")[0]
    return cylinder(centre, _number(table["radius_m"], f"{prefix}.radius_m"), z_min, z_max, name, where=where_named)


def own_margin(solid: Solid, margin_m: float) -> float:
    """The solid's own ``margin_m``, else ``margin_m`` (the scenario's ``planner.safety_margin_m``)."""
    return margin_m if solid.margin_m is None else solid.margin_m


def check_clear(solids: Iterable[tuple[str, Solid]], margin_m: float, points: dict[str, tuple[float, float, float]],
                source: str) -> None:
    """``InputError`` when a point (start, goal) lies inside a solid grown by its margin (its own, else
    ``margin_m``); names both.

    ``solids``: (where, solid) pairs, ``where`` as the file has it (``obstacles[3]``)."""
    for where, solid in solids:
        d = own_margin(solid, margin_m)
        for what, pt in points.items():
            if any(p.inflated(d).contains(np.asarray(pt, float), tol_m=0.0)[0] for p in solid.pieces):
                raise InputError(f"{source}: {what} {list(pt)} is inside {label(where, solid.name)} "
                                 "grown by the safety margin")


def with_solids(scenario: Any, solids: Iterable[Solid], source: str) -> Any:
    """``scenario`` (a ``Scenario``) with ``solids`` added, e.g. from ``--obstacles FILE`` (``source``); refuses a
    start or goal inside one of them grown by the margin, naming the file and the obstacle."""
    new = tuple(solids)
    check_clear([(f"obstacle {i}", s) for i, s in enumerate(new)], scenario.planner.safety_margin_m,
                {"start.pos_m": scenario.start_pos_m, "goal.pos_m": scenario.goal_pos_m}, source)
    return replace(scenario, solids=tuple(scenario.solids) + new)


def plan_problems(solids: tuple[Solid, ...], margins_m: float | Sequence[float], pos_m: np.ndarray,
                  vel_m_s: np.ndarray, acc_m_s2: np.ndarray, dt_s: float, first_index: int = 0
                  ) -> tuple[list[str], list[tuple[int, int, int]]]:
    """Check a plan (pos, vel (N+1, 3), acc (N, 3)) against the solids, each grown by its margin: ``margins_m[s]``
    (metres; ``Scenario.solid_margin_of``), or one number for all.

    Returns (problems, cuts): every step must be outside every grown piece; the segment and the exact arc
    between two steps must miss every *real* solid (the exact circle of a cylinder).  ``cuts`` holds
    (k, solid, piece) for each step whose segment or arc cuts a solid, with the piece(s) it cuts (for a
    cylinder, its one polygon piece).
    """
    problems: list[str] = []
    cuts: list[tuple[int, int, int]] = []
    pos, vel, acc = (np.asarray(x, float) for x in (pos_m, vel_m_s, acc_m_s2))
    bulge = 0.125 * np.abs(acc) * dt_s * dt_s + 1e-6
    seg_lo = np.minimum(pos[:-1], pos[1:]) - bulge
    seg_hi = np.maximum(pos[:-1], pos[1:]) + bulge
    margins = [float(margins_m)] * len(solids) if isinstance(margins_m, (int, float)) else list(margins_m)
    for s, solid in enumerate(solids):
        name = label(f"obstacle {first_index + s}", solid.name)
        for piece in solid.pieces:
            inside = piece.inflated(margins[s]).contains(pos, tol_m=POS_TOL_M)
            if np.any(inside):
                k = int(np.argmax(inside))
                problems.append(f"step {k} at {np.round(pos[k], 3).tolist()} is inside {name} grown by the margin")
                break
        lo = np.min([p.bounds_m[0] for p in solid.pieces], axis=0)
        hi = np.max([p.bounds_m[1] for p in solid.pieces], axis=0)
        for k in np.nonzero(np.all((seg_hi > lo) & (seg_lo < hi), axis=1))[0]:
            k = int(k)
            seg = solid.segment_intersects(pos[k], pos[k + 1])
            arc = solid.arc_intersects(pos[k], vel[k], acc[k], dt_s)
            if not (seg or arc):
                continue
            what = "segment and arc" if seg and arc else "segment" if seg else "arc"
            problems.append(f"the {what} from step {k} to {k + 1} cuts {name}")
            if isinstance(solid, Cylinder):
                cuts.append((k, s, 0))
            else:
                cuts += [(k, s, j) for j, p in enumerate(solid.pieces)
                         if p.segment_intersects(pos[k], pos[k + 1]) or p.arc_intersects(pos[k], vel[k], acc[k], dt_s)]
    return problems, cuts


def solid_to_dict(solid: Solid) -> dict[str, Any]:
    """The ``[[obstacles]]`` table of a solid (``parse_solid`` reads it back; lat/lon become metres)."""
    return solid.to_dict()


__all__ = ["Cylinder", "PolygonPrism", "Prism", "Solid", "check_clear", "check_name", "is_solid_table", "own_margin", "parse_solid",
           "plan_problems", "solid_to_dict", "with_solids"]
