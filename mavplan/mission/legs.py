"""Legs against boxes: the exact tests every leg of a mission passes, and how messages name a box."""

from __future__ import annotations

import math

import numpy as np

from mavplan.core.geometry import points_distance, segment_intersects_box
from mavplan.core.scenario import Box, Scenario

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
    return f"obstacles[{index}]" + (f" ({name})" if name else "")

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
