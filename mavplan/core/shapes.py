"""Obstacle shapes in ENU metres: convex ``Prism`` pieces, non-convex ``PolygonPrism`` and ``Cylinder``.

The planner avoids convex pieces written as half-spaces: a point ``p`` (3,) is *beyond* face f when
``n_f · p >= c_f`` and inside the piece when it is beyond no face.  A prism of M footprint edges has M + 2
faces (the edges' outward normals, the roof ``z <= z_max_m`` and the floor ``z >= z_min_m``).  The margin d
grows a piece by d along *every* face normal (``c_f + d``): the grown polygon contains every point within d of
the real one.

- ``PolygonPrism`` (any simple polygon, holes allowed) is split into convex pieces whose union is exactly the
  polygon: shapely's constrained Delaunay triangulation, then a greedy Hertel–Mehlhorn merge (two pieces
  sharing an edge become one while their union stays convex).  Hertel–Mehlhorn uses at most 4× the minimum
  number of convex pieces.
- ``Cylinder`` is planned as the circumscribed regular polygon of ``CYLINDER_SIDES`` sides: its apothem is the
  radius r, so the real circle is never cut, and its corners lie r/cos(π/K) from the axis (K = 16: at most
  1.96 % of r beyond the circle, 0.24 m at r = 12 m).

The between-step checks use the *real* shapes: the exact pieces of a polygon, the exact circle of a cylinder
(``segment_intersects`` and ``arc_intersects``).  "Inside" is strictly inside; touching is not a collision.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from functools import cached_property
from typing import Union

import numpy as np
import shapely
from shapely.geometry import Polygon
from shapely.geometry.polygon import orient

from mavplan.errors import InputError

CYLINDER_SIDES = 16
"""Sides K of the polygon a cylinder is planned as (circumscribed: apothem = radius)."""
_EPS = 1e-9
COORD_LIMIT_M = 1e8
"""The largest coordinate, height or radius (metres) of any obstacle, start or goal: beyond the Earth (a typo), and
the planner's products of such numbers overflow."""
_SAME_POINT_M = 1e-6  # outline points closer than this are one point
MIN_RADIUS_M = 1e-3
"""The smallest cylinder radius accepted (a smaller one is a typo, and its 16-gon degenerates)."""

XY = tuple[tuple[float, float], ...]


def _below_intervals(c0: float, c1: float, c2: float, t_end: float) -> list[tuple[float, float]]:
    """Sub-intervals of [0, t_end] where c0 + c1 t + c2 t² < 0."""
    cuts = {0.0, t_end}
    roots = np.roots([c2, c1, c0]) if abs(c2) > _EPS else (np.array([-c0 / c1]) if abs(c1) > _EPS else [])
    for r in np.atleast_1d(roots):
        if abs(np.imag(r)) < 1e-12 and 0.0 < np.real(r) < t_end:
            cuts.add(float(np.real(r)))
    ts = sorted(cuts)
    return [(a, b) for a, b in zip(ts[:-1], ts[1:])
            if c0 + c1 * (m := 0.5 * (a + b)) + c2 * m * m < 0]


def _intersect(common: list[tuple[float, float]], ivs: list[tuple[float, float]]) -> list[tuple[float, float]]:
    return [(max(a, c), min(b, d)) for a, b in common for c, d in ivs if min(b, d) - max(a, c) > _EPS]


@dataclass(frozen=True)
class Prism:
    """A convex polygon (counter-clockwise ``xy_m``, ENU metres) extruded from ``z_min_m`` to ``z_max_m``.

    ``margin_m`` is how far every face has been moved out (``inflated``); the vertices stay the real ones.
    """

    xy_m: XY
    z_min_m: float
    z_max_m: float
    margin_m: float = 0.0
    name: str = ""

    @classmethod
    def from_box(cls, lo_m, hi_m, name: str = "") -> "Prism":  # noqa: ANN001 - two (3,) sequences
        """The prism of an axis-aligned box (its footprint a rectangle): a box is a Prism too."""
        (x0, y0, z0), (x1, y1, z1) = (tuple(float(v) for v in lo_m), tuple(float(v) for v in hi_m))
        return cls(((x0, y0), (x1, y0), (x1, y1), (x0, y1)), z0, z1, 0.0, name)

    def inflated(self, margin_m: float) -> "Prism":
        """The same piece with every face moved out by ``margin_m`` more."""
        return Prism(self.xy_m, self.z_min_m, self.z_max_m, self.margin_m + margin_m, self.name)

    @cached_property
    def faces(self) -> tuple[np.ndarray, np.ndarray]:
        """(normals (F, 3) unit outward, offsets (F,)): beyond face f when ``normals[f] · p >= offsets[f]``."""
        v = np.asarray(self.xy_m, float)
        e = np.roll(v, -1, axis=0) - v
        n2 = np.column_stack([e[:, 1], -e[:, 0]]) / np.linalg.norm(e, axis=1)[:, None]
        normals = np.vstack([np.column_stack([n2, np.zeros(len(v))]), [[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]]])
        offsets = np.concatenate([np.einsum("ij,ij->i", n2, v), [self.z_max_m, -self.z_min_m]]) + self.margin_m
        return normals, offsets

    @cached_property
    def bounds_m(self) -> tuple[np.ndarray, np.ndarray]:
        """(lo (3,), hi (3,)): the axis-aligned bounding box of the (grown) piece."""
        v = np.asarray(self.xy_m, float)
        if self.margin_m:  # each corner moves to the meeting point of its two moved edges
            n, _ = self.faces
            n1, n0 = n[:len(v), :2], np.roll(n[:len(v), :2], 1, axis=0)  # edge after / before each vertex
            v = v + self.margin_m * (n0 + n1) / (1.0 + np.einsum("ij,ij->i", n0, n1))[:, None]
        d = self.margin_m
        return (np.array([*v.min(axis=0), self.z_min_m - d]), np.array([*v.max(axis=0), self.z_max_m + d]))

    def contains(self, p_m: np.ndarray, tol_m: float = 1e-6) -> np.ndarray:
        """Boolean mask (M,) of the points (M, 3) strictly inside the piece by more than ``tol_m``."""
        n, c = self.faces
        return np.all(np.atleast_2d(p_m) @ n.T < c - tol_m, axis=1)

    def depth(self, p_m: np.ndarray) -> np.ndarray:
        """(M,) the least ``c_f - n_f · p`` over the faces: > 0 inside (how far past the nearest face)."""
        n, c = self.faces
        return np.min(c - np.atleast_2d(p_m) @ n.T, axis=1)

    def segment_intersects(self, a_m: np.ndarray, b_m: np.ndarray, tol_m: float = 1e-6) -> bool:
        """True when the straight segment a→b passes through the interior (shrunk by ``tol_m``)."""
        return bool(self.arc_intersects(a_m, np.asarray(b_m, float) - np.asarray(a_m, float), np.zeros(3), 1.0,
                                        tol_m))

    def arc_intersects(self, p0_m: np.ndarray, v0_m_s: np.ndarray, a_m_s2: np.ndarray, duration_s: float,
                       tol_m: float = 1e-6) -> bool:
        """True when the arc p0 + v0 t + a t²/2, 0 ≤ t ≤ duration, enters the interior (exact, per face)."""
        n, c = self.faces
        c0, c1, c2 = n @ np.asarray(p0_m, float) - c + tol_m, n @ np.asarray(v0_m_s, float), \
            0.5 * (n @ np.asarray(a_m_s2, float))
        common = [(0.0, float(duration_s))]
        for f in np.argsort(c0)[::-1]:  # the faces the start is farthest beyond first: early exit
            common = _intersect(common, _below_intervals(c0[f], c1[f], c2[f], duration_s))
            if not common:
                return False
        return True


@dataclass(frozen=True)
class PolygonPrism:
    """A simple polygon footprint (``outline_m`` counter-clockwise, ``holes_m`` clockwise; ENU metres), any shape,
    from ``z_min_m`` to ``z_max_m``.  Build it with ``polygon_prism`` (which checks it)."""

    outline_m: XY
    z_min_m: float
    z_max_m: float
    holes_m: tuple[XY, ...] = ()
    name: str = ""
    margin_m: float | None = None
    """This obstacle's own safety margin (m); ``None``: the scenario's ``planner.safety_margin_m``."""

    @cached_property
    def footprint(self) -> Polygon:
        return Polygon(self.outline_m, self.holes_m)

    @cached_property
    def pieces(self) -> tuple[Prism, ...]:
        """Convex pieces whose union is the footprint exactly (see the module docstring)."""
        return tuple(Prism(xy, self.z_min_m, self.z_max_m, 0.0, self.name) for xy in convex_pieces(self.footprint))

    def segment_intersects(self, a_m: np.ndarray, b_m: np.ndarray, tol_m: float = 1e-6) -> bool:
        return any(p.segment_intersects(a_m, b_m, tol_m) for p in self.pieces)

    def arc_intersects(self, p0_m, v0_m_s, a_m_s2, duration_s: float, tol_m: float = 1e-6) -> bool:  # noqa: ANN001
        return any(p.arc_intersects(p0_m, v0_m_s, a_m_s2, duration_s, tol_m) for p in self.pieces)

    def contains(self, p_m: np.ndarray, tol_m: float = 1e-6) -> np.ndarray:
        return np.any([p.contains(p_m, tol_m) for p in self.pieces], axis=0)

    def to_dict(self) -> dict:
        d: dict = {"polygon_m": [list(v) for v in self.outline_m], "z_min_m": self.z_min_m, "z_max_m": self.z_max_m}
        if self.holes_m:
            d["holes_m"] = [[list(v) for v in h] for h in self.holes_m]
        return {**d, **_name_and_margin(self)}


@dataclass(frozen=True)
class Cylinder:
    """A vertical cylinder: ``center_m`` (x, y) ENU metres, ``radius_m``, from ``z_min_m`` to ``z_max_m``."""

    center_m: tuple[float, float]
    radius_m: float
    z_min_m: float
    z_max_m: float
    name: str = ""
    sides: int = field(default=CYLINDER_SIDES)
    margin_m: float | None = None
    """This obstacle's own safety margin (m); ``None``: the scenario's ``planner.safety_margin_m``."""

    @cached_property
    def pieces(self) -> tuple[Prism, ...]:
        """One piece: the circumscribed regular polygon (apothem ``radius_m``, corners r/cos(π/K) out)."""
        k = self.sides
        big_r = self.radius_m / math.cos(math.pi / k)
        cx, cy = self.center_m
        xy = tuple((cx + big_r * math.cos((2 * j + 1) * math.pi / k), cy + big_r * math.sin((2 * j + 1) * math.pi / k))
                   for j in range(k))
        return (Prism(xy, self.z_min_m, self.z_max_m, 0.0, self.name),)

    def _quartic(self, p0, v0, a, r: float):  # noqa: ANN001, ANN202 - (3,) arrays -> coefficient list
        """Coefficients (highest first) of |xy(t) - centre|² - r² for xy(t) = p0 + v0 t + a t²/2."""
        q0 = np.asarray(p0[:2], float) - np.asarray(self.center_m, float)
        q1, q2 = np.asarray(v0[:2], float), 0.5 * np.asarray(a[:2], float)
        return [q2 @ q2, 2 * q1 @ q2, q1 @ q1 + 2 * q0 @ q2, 2 * q0 @ q1, q0 @ q0 - r * r]

    def arc_intersects(self, p0_m, v0_m_s, a_m_s2, duration_s: float, tol_m: float = 1e-6) -> bool:  # noqa: ANN001
        """Exact: the horizontal distance to the axis is a quartic in t, the height a quadratic."""
        p0, v0, a = (np.asarray(x, float) for x in (p0_m, v0_m_s, a_m_s2))
        common = _intersect(_below_intervals(p0[2] - self.z_max_m + tol_m, v0[2], 0.5 * a[2], duration_s),
                            _below_intervals(self.z_min_m + tol_m - p0[2], -v0[2], -0.5 * a[2], duration_s))
        if not common:
            return False
        coef = np.asarray(self._quartic(p0, v0, a, self.radius_m - tol_m), float)
        while len(coef) > 1 and abs(coef[0]) < 1e-14:
            coef = coef[1:]
        cuts = {0.0, float(duration_s)}
        if len(coef) > 1:
            cuts |= {float(np.real(r)) for r in np.roots(coef)
                     if abs(np.imag(r)) < 1e-9 and 0.0 < np.real(r) < duration_s}
        ts = sorted(cuts)
        inside = [(s, e) for s, e in zip(ts[:-1], ts[1:]) if np.polyval(coef, 0.5 * (s + e)) < 0]
        return bool(_intersect(common, inside))

    def segment_intersects(self, a_m: np.ndarray, b_m: np.ndarray, tol_m: float = 1e-6) -> bool:
        a = np.asarray(a_m, float)
        return self.arc_intersects(a, np.asarray(b_m, float) - a, np.zeros(3), 1.0, tol_m)

    def contains(self, p_m: np.ndarray, tol_m: float = 1e-6) -> np.ndarray:
        p = np.atleast_2d(p_m)
        r = np.hypot(p[:, 0] - self.center_m[0], p[:, 1] - self.center_m[1])
        return (r < self.radius_m - tol_m) & (p[:, 2] > self.z_min_m + tol_m) & (p[:, 2] < self.z_max_m - tol_m)

    def to_dict(self) -> dict:
        d = {"center_m": list(self.center_m), "radius_m": self.radius_m, "z_min_m": self.z_min_m,
             "z_max_m": self.z_max_m}
        return {**d, **_name_and_margin(self)}


Solid = Union[PolygonPrism, Cylinder]


def _name_and_margin(solid: Solid) -> dict:
    """The optional keys of a solid's table: ``name`` and its own ``margin_m`` when it has them."""
    return {**({"name": solid.name} if solid.name else {}),
            **({"margin_m": solid.margin_m} if solid.margin_m is not None else {})}


# ------------------------------------------------------------------------------------- checked builders

def _points(pts, where: str, what: str) -> XY:  # noqa: ANN001 - a sequence of (x, y)
    out = []
    for v in pts:
        x, y = (float(c) for c in v)
        if not (math.isfinite(x) and math.isfinite(y)):
            raise InputError(f"{where}: {what} holds a non-finite point {[x, y]}")
        if max(abs(x), abs(y)) > COORD_LIMIT_M:
            raise InputError(f"{where}: {what} holds the point {[x, y]}, beyond ±{COORD_LIMIT_M:g} m (a typo?)")
        if not out or math.dist((x, y), out[-1]) > _SAME_POINT_M:  # within 1 µm: one point, no sliver edge
            out.append((x, y))
    if len(out) > 1 and math.dist(out[0], out[-1]) <= _SAME_POINT_M:
        out.pop()  # a closed ring (GeoJSON, QGC) repeats its first point
    if len(out) < 3:
        raise InputError(f"{where}: {what} has {len(out)} distinct points; a polygon needs at least 3")
    return tuple(out)


def _heights(z_min_m: float, z_max_m: float, where: str) -> None:
    if not (math.isfinite(z_min_m) and math.isfinite(z_max_m)):
        raise InputError(f"{where}: z_min_m {z_min_m} / z_max_m {z_max_m} must be finite")
    if max(abs(z_min_m), abs(z_max_m)) > COORD_LIMIT_M:
        raise InputError(f"{where}: z_min_m {z_min_m:g} / z_max_m {z_max_m:g} beyond ±{COORD_LIMIT_M:g} m (a typo?)")
    if not z_max_m > z_min_m:
        raise InputError(f"{where}: zero or negative height: z_max_m {z_max_m:g} is not above z_min_m {z_min_m:g}")


def polygon_prism(outline_m, z_min_m: float, z_max_m: float, holes_m=(), name: str = "",  # noqa: ANN001
                  where: str = "obstacle") -> PolygonPrism:
    """A checked ``PolygonPrism``; ``InputError`` naming ``where`` for fewer than 3 points, a self-intersecting
    or zero-area outline, a hole outside it, or a zero height.  Orientation is fixed here (any is accepted)."""
    _heights(z_min_m, z_max_m, where)
    ring = _points(outline_m, where, "the polygon")
    holes = [_points(h, where, f"hole {i}") for i, h in enumerate(holes_m)]
    poly = Polygon(ring, holes)
    rel = np.asarray(ring) - ring[0]
    if np.linalg.matrix_rank(rel, tol=1e-6 * max(1.0, float(np.abs(rel).max()))) < 2:
        raise InputError(f"{where}: the polygon has no area (its points are on one line)")
    if not poly.is_valid:
        reason = shapely.is_valid_reason(poly)
        m = re.match(r"([^\[]+)\[([-\d.e+]+) ([-\d.e+]+)\]", reason)
        text = f"{m.group(1).strip().lower()} near ({float(m.group(2)):.2f}, {float(m.group(3)):.2f})" if m else reason
        raise InputError(f"{where}: the polygon is not simple: {text}")
    poly = orient(poly, 1.0)
    return PolygonPrism(tuple(poly.exterior.coords[:-1]), float(z_min_m), float(z_max_m),
                        tuple(tuple(h.coords[:-1]) for h in poly.interiors), name)


def cylinder(center_m, radius_m: float, z_min_m: float, z_max_m: float, name: str = "",  # noqa: ANN001
             where: str = "obstacle") -> Cylinder:
    """A checked ``Cylinder``; ``InputError`` naming ``where`` for a radius below ``MIN_RADIUS_M`` or a zero height."""
    _heights(z_min_m, z_max_m, where)
    cx, cy = (float(c) for c in center_m)
    if not (math.isfinite(cx) and math.isfinite(cy) and math.isfinite(radius_m)):
        raise InputError(f"{where}: the centre and radius must be finite")
    if not radius_m > 0:
        raise InputError(f"{where}: radius_m must be > 0, got {radius_m:g}")
    if max(radius_m, abs(cx), abs(cy)) > COORD_LIMIT_M:
        raise InputError(f"{where}: radius {radius_m:g} m at {[cx, cy]} is beyond ±{COORD_LIMIT_M:g} m (a typo?)")
    least = max(MIN_RADIUS_M, 1e-9 * max(abs(cx), abs(cy)))  # below it the 16-gon's corners coincide
    if radius_m < least:
        raise InputError(f"{where}: radius_m {radius_m:g} is too small to plan around (at least {least:g} m)")
    return Cylinder((cx, cy), float(radius_m), float(z_min_m), float(z_max_m), name)


# ------------------------------------------------------------------------------------- decomposition

def _is_convex(poly: Polygon) -> bool:
    return not poly.interiors and poly.convex_hull.area - poly.area <= 1e-9 * max(poly.area, 1.0)


def _ring(poly: Polygon) -> XY:
    """The counter-clockwise exterior ring without its closing point and without collinear vertices."""
    v = np.asarray(orient(poly, 1.0).exterior.coords, float)[:-1]
    keep = []
    for i in range(len(v)):
        a, b, c = v[i - 1], v[i], v[(i + 1) % len(v)]
        cross = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0])
        if abs(cross) > 1e-9 * max(1.0, np.linalg.norm(c - a) ** 2):
            keep.append((float(b[0]), float(b[1])))
    return tuple(keep)


def convex_pieces(poly: Polygon) -> list[XY]:
    """Convex pieces (counter-clockwise rings) whose union is ``poly`` and whose interiors do not overlap.

    Constrained Delaunay triangles (they respect every edge of the outline and of the holes), then greedy
    Hertel–Mehlhorn: merge two pieces across a shared edge whenever the union is convex, until none can be.
    """
    if _is_convex(poly):
        return [_ring(poly)]
    tris = [Polygon(t.exterior.coords) for t in shapely.constrained_delaunay_triangles(poly).geoms if t.area > 1e-12]
    pieces: dict[int, Polygon] = dict(enumerate(tris))
    edge_owner: dict[tuple, set[int]] = {}

    def edges(p: Polygon) -> list[tuple]:
        c = [tuple(np.round(x, 9)) for x in p.exterior.coords[:-1]]
        return [tuple(sorted((c[i], c[(i + 1) % len(c)]))) for i in range(len(c))]

    for i, p in pieces.items():
        for e in edges(p):
            edge_owner.setdefault(e, set()).add(i)
    merged = True
    while merged:
        merged = False
        for e, owners in list(edge_owner.items()):
            if len(owners) != 2:
                continue
            i, j = sorted(owners)
            union = pieces[i].union(pieces[j])
            if union.geom_type != "Polygon" or not _is_convex(union):
                continue
            union = orient(union, 1.0)
            for k in (i, j):
                for ek in edges(pieces[k]):
                    edge_owner[ek].discard(k)
            del pieces[j]
            pieces[i] = union
            for ek in edges(union):
                edge_owner.setdefault(ek, set()).add(i)
            merged = True
    return [r for r in map(_ring, pieces.values()) if len(r) >= 3]  # a sliver of collinear points is no piece
