"""Exact geometry against axis-aligned boxes: points, straight segments and constant-acceleration arcs.

Boxes are given as ``(lo, hi)`` arrays of shape (3,).  "Inside" means strictly inside: touching a face
is not a collision (the planner's inflated boxes are closed constraints ``x >= max + d``).
"""

from __future__ import annotations

import numpy as np

from mavplan.core.scenario import Box

_EPS = 1e-9


def _lohi(box: Box) -> tuple[np.ndarray, np.ndarray]:
    return np.asarray(box.min_m, float), np.asarray(box.max_m, float)


def points_inside(points_m: np.ndarray, box: Box, tol_m: float = 1e-6) -> np.ndarray:
    """Boolean mask (M,) of the points (M, 3) lying inside ``box`` by more than ``tol_m``."""
    lo, hi = _lohi(box)
    p = np.atleast_2d(points_m)
    return np.all((p > lo + tol_m) & (p < hi - tol_m), axis=1)


def points_distance(points_m: np.ndarray, box: Box) -> np.ndarray:
    """Euclidean distance (M,) from each point (M, 3) to the box; 0 inside."""
    lo, hi = _lohi(box)
    p = np.atleast_2d(points_m)
    d = np.maximum(np.maximum(lo - p, p - hi), 0.0)
    return np.linalg.norm(d, axis=1)


def points_signed_distance(points_m: np.ndarray, box: Box) -> np.ndarray:
    """Signed distance (M,): positive outside (Euclidean), negative inside (depth to the nearest face)."""
    lo, hi = _lohi(box)
    p = np.atleast_2d(points_m)
    outside = points_distance(p, box)
    depth = np.min(np.minimum(p - lo, hi - p), axis=1)
    return np.where(outside > 0, outside, -np.maximum(depth, 0.0))


def segment_intersects_box(a_m: np.ndarray, b_m: np.ndarray, box: Box, tol_m: float = 1e-6) -> bool:
    """True when the straight segment a→b passes through the interior of ``box`` (shrunk by ``tol_m``)."""
    lo, hi = _lohi(box)
    lo, hi = lo + tol_m, hi - tol_m
    a = np.asarray(a_m, float)
    d = np.asarray(b_m, float) - a
    t0, t1 = 0.0, 1.0
    for i in range(3):
        if abs(d[i]) < _EPS:
            if not lo[i] < a[i] < hi[i]:
                return False
            continue
        ta, tb = (lo[i] - a[i]) / d[i], (hi[i] - a[i]) / d[i]
        if ta > tb:
            ta, tb = tb, ta
        t0, t1 = max(t0, ta), min(t1, tb)
        if t0 >= t1:
            return False
    return t1 - t0 > _EPS


def segment_distance(a_m: np.ndarray, b_m: np.ndarray, box: Box) -> float:
    """Exact minimum Euclidean distance between the segment a→b and the box (0 when they meet)."""
    if segment_intersects_box(a_m, b_m, box, tol_m=0.0):
        return 0.0
    lo, hi = _lohi(box)
    a = np.asarray(a_m, float)
    d = np.asarray(b_m, float) - a
    # dist²(t) is a sum of per-axis piecewise quadratics; it is convex, with breaks where a coordinate
    # crosses a face.  Minimise exactly on every piece.
    breaks = {0.0, 1.0}
    for i in range(3):
        if abs(d[i]) > _EPS:
            for bound in (lo[i], hi[i]):
                t = (bound - a[i]) / d[i]
                if 0.0 < t < 1.0:
                    breaks.add(t)
    ts = sorted(breaks)
    best = np.inf
    for t_lo, t_hi in zip(ts[:-1], ts[1:]):
        mid = a + d * (0.5 * (t_lo + t_hi))
        # On this piece each axis is below lo, above hi, or within (contributing nothing).
        num, den = 0.0, 0.0
        for i in range(3):
            ref = lo[i] if mid[i] < lo[i] else hi[i] if mid[i] > hi[i] else None
            if ref is not None:  # minimise Σ (a_i + t d_i - ref)²
                num += (ref - a[i]) * d[i]
                den += d[i] * d[i]
        t = num / den if den > _EPS else t_lo
        for cand in (min(max(t, t_lo), t_hi), t_lo, t_hi):
            best = min(best, float(points_distance(a + d * cand, box)[0]))
    return best


def _inside_intervals_1d(c0: float, c1: float, c2: float, lo: float, hi: float, t_end: float) -> list[tuple[float, float]]:
    """Sub-intervals of [0, t_end] where lo < c0 + c1 t + c2 t² < hi."""
    cuts = {0.0, t_end}
    for bound in (lo, hi):
        roots = np.roots([c2, c1, c0 - bound]) if abs(c2) > _EPS else (
            np.array([(bound - c0) / c1]) if abs(c1) > _EPS else np.array([])
        )
        for r in np.atleast_1d(roots):
            if abs(r.imag) < 1e-12 and 0.0 < r.real < t_end:
                cuts.add(float(r.real))
    ts = sorted(cuts)
    out = []
    for a, b in zip(ts[:-1], ts[1:]):
        m = 0.5 * (a + b)
        if lo < c0 + c1 * m + c2 * m * m < hi:
            out.append((a, b))
    return out


def arc_intersects_box(p0_m: np.ndarray, v0_m_s: np.ndarray, a_m_s2: np.ndarray, duration_s: float,
                       box: Box, tol_m: float = 1e-6) -> bool:
    """True when the constant-acceleration arc p0 + v0 t + a t²/2, 0 ≤ t ≤ duration, enters ``box``."""
    lo, hi = _lohi(box)
    common = [(0.0, duration_s)]
    for i in range(3):
        ivs = _inside_intervals_1d(p0_m[i], v0_m_s[i], 0.5 * a_m_s2[i], lo[i] + tol_m, hi[i] - tol_m, duration_s)
        common = [
            (max(a, c), min(b, d)) for a, b in common for c, d in ivs if min(b, d) - max(a, c) > _EPS
        ]
        if not common:
            return False
    return True
