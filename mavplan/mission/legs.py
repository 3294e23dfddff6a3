"""Legs against obstacles: the exact tests every leg of a mission passes, and how messages name an obstacle.

Boxes (``scenario.obstacles``) are tested with ``leg_hit`` against the boxes grown by their margin.  Polygon
prisms and cylinders (``scenario.solids``) are tested piece by piece (``grown_pieces``, ``solid_hit``): a
leg the mission adds must miss every piece grown by the safety margin; a leg between two consecutive planned
samples (which the planner keeps outside the grown pieces, its segment outside the real shape) must miss the
real shape (``real_solid_hit``), as ``mavplan.core.obstacles.plan_problems`` requires of the plan itself.
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from shapely.ops import unary_union

from mavplan.core.geometry import points_distance, segment_intersects_box
from mavplan.core.scenario import Box, Scenario
from mavplan.core.shapes import Prism

G_M_S2 = 9.80665
FACE_TOL_M = 1e-4
"""A leg this close inside a face still touches it (the planner's solver tolerance; as ``mavplan.plan.verify``)."""


def point_segment_distances(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distances (M,) from points (M, 3) to the segment a→b."""
    d = b - a
    dd = float(d @ d)
    if dd < 1e-18:
        return np.linalg.norm(p - a, axis=1)
    s = np.clip((p - a) @ d / dd, 0.0, 1.0)
    return np.linalg.norm(p - (a + s[:, None] * d), axis=1)


def leg_hit(a: np.ndarray, b: np.ndarray, boxes: tuple[Box, ...], tol_m: float = FACE_TOL_M) -> int | None:
    """Index of the first box the segment a→b enters (boxes shrunk by ``tol_m``), or None."""
    lo_ab, hi_ab = np.minimum(a, b), np.maximum(a, b)
    for k, box in enumerate(boxes):
        if np.any(hi_ab <= np.asarray(box.min_m)) or np.any(lo_ab >= np.asarray(box.max_m)):
            continue  # bounding boxes apart: cannot meet
        if segment_intersects_box(a, b, box, tol_m=tol_m):
            return k
    return None


def box_label(scenario: Scenario, index: int) -> str:
    """``obstacles[i] (name)``: how messages name a box."""
    name = scenario.obstacles[index].name
    return scenario.place_of(index) + (f" ({name})" if name else "")

def ring_conflict(center: np.ndarray, r: float, z: float, boxes: tuple[Box, ...], disc: bool) -> int | None:
    """Index of the first box a horizontal circle (with ``disc``: the whole disc) of radius r at height z meets."""
    for k, box in enumerate(boxes):
        if not box.min_m[2] < z < box.max_m[2]:
            continue
        lo, hi = np.asarray(box.min_m[:2]), np.asarray(box.max_m[:2])
        c = center[:2]
        dmin = float(np.linalg.norm(np.maximum(np.maximum(lo - c, c - hi), 0.0)))
        dmax = float(np.linalg.norm(np.maximum(np.abs(c - lo), np.abs(c - hi))))
        if dmin < r and (disc or r < dmax):
            return k
    return None

def ring_clearance(center: np.ndarray, r: float, z: float, boxes: tuple[Box, ...]) -> float:
    ang = np.linspace(0.0, 2 * np.pi, 721)
    ring = np.column_stack([center[0] + r * np.cos(ang), center[1] + r * np.sin(ang), np.full_like(ang, z)])
    return min((float(np.min(points_distance(ring, b))) for b in boxes), default=math.inf)


def added_leg_blocker(scenario: Scenario, a: np.ndarray, b: np.ndarray,
                      pieces: tuple[tuple[str, Prism], ...]) -> str | None:
    """Label of the first obstacle grown by its margin (a box, or a piece of a solid) the leg a→b enters."""
    k = leg_hit(a, b, scenario.inflated_obstacles)
    return box_label(scenario, k) if k is not None else solid_hit(a, b, pieces)


def grown_pieces(scenario: Scenario) -> tuple[tuple[str, Prism], ...]:
    """(label, piece grown by its solid's safety margin) for every convex piece of every solid of ``scenario``."""
    return tuple((solid_label(scenario, s), piece.inflated(scenario.solid_margin_of(s)))
                 for s, solid in enumerate(scenario.solids) for piece in solid.pieces)


def solid_label(scenario: Scenario, s: int) -> str:
    """``obstacles[i] (name)`` for solid ``s``, numbered after the boxes (as ``mavplan.plan.verify`` does)."""
    name = scenario.solids[s].name
    return scenario.place_of(len(scenario.obstacles) + s) + (f" ({name})" if name else "")


def solid_hit(a: np.ndarray, b: np.ndarray, pieces: tuple[tuple[str, Prism], ...],
              tol_m: float = FACE_TOL_M) -> str | None:
    """Label of the first piece (``grown_pieces``) the segment a→b enters (shrunk by ``tol_m``), or None."""
    lo_ab, hi_ab = np.minimum(a, b), np.maximum(a, b)
    for name, piece in pieces:
        lo, hi = piece.bounds_m
        if np.any(hi_ab <= lo) or np.any(lo_ab >= hi):
            continue  # bounding boxes apart: cannot meet
        if piece.segment_intersects(a, b, tol_m=tol_m):
            return name
    return None


def real_solid_hit(scenario: Scenario, a: np.ndarray, b: np.ndarray) -> str | None:
    """Label of the first real solid of ``scenario`` the segment a→b passes through, or None."""
    for s, solid in enumerate(scenario.solids):
        if solid.segment_intersects(a, b):
            return solid_label(scenario, s)
    return None


def ring_solid_hit(center: np.ndarray, r: float, z: float, pieces: tuple[tuple[str, Prism], ...],
                   disc: bool = False, sides: int = 72) -> str | None:
    """Label of the first piece a horizontal circle (radius r at height z, as a ``sides``-gon circumscribing it;
    with ``disc`` also its ``sides`` radii) crosses, or None."""
    if not pieces:
        return None
    ang = np.linspace(0.0, 2 * np.pi, sides + 1)
    big_r = r / math.cos(math.pi / sides)
    ring = np.column_stack([center[0] + big_r * np.cos(ang), center[1] + big_r * np.sin(ang), np.full_like(ang, z)])
    legs = list(zip(ring[:-1], ring[1:]))
    if disc:
        legs += [(np.array([center[0], center[1], z]), p) for p in ring[:-1]]
    for a, b in legs:
        hit = solid_hit(a, b, pieces)
        if hit is not None:
            return hit
    return None


def solid_clearance_m(scenario: Scenario, flown_m: np.ndarray, step_m: float = 0.25) -> float:
    """Smallest distance from the legs through ``flown_m`` (F, 3) to a real solid of ``scenario`` (inf: none).

    Exact per point (the horizontal distance to the footprint and the height above or below it, combined),
    at points every ``step_m`` along the legs: within ``step_m / 2`` of the exact smallest distance.
    """
    if not scenario.solids or len(flown_m) < 2:
        return math.inf
    pts = [flown_m[:1]]
    for a, b in zip(flown_m[:-1], flown_m[1:]):
        n = max(1, int(math.ceil(float(np.linalg.norm(b - a)) / step_m)))
        pts.append(a + (b - a) * (np.arange(1, n + 1) / n)[:, None])
    p = np.vstack(pts)
    best = math.inf
    for solid in scenario.solids:
        foot = unary_union([shapely.Polygon(piece.xy_m) for piece in solid.pieces])
        dh = shapely.distance(foot, shapely.points(p[:, :2]))
        dz = np.maximum(np.maximum(solid.z_min_m - p[:, 2], p[:, 2] - solid.z_max_m), 0.0)
        best = min(best, float(np.min(np.hypot(dh, dz))))
    return best
