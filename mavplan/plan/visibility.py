"""The 3-D visibility-graph shortest path: a reference length for planned paths among the grown obstacles.

``shortest_path(scenario)`` returns the shortest collision-free polyline from ``scenario.start_pos_m`` to
``scenario.goal_pos_m`` among the obstacles **as the planner sees them** (``prism_lazy.Grown.of``: the boxes of
``Scenario.inflated_obstacles``, each polygon's convex pieces and each cylinder's circumscribed 16-gon grown by
the margin), between ``planner.floor_z_m`` and ``planner.ceiling_z_m``, as a ``VisibilityPath``.

**The graph.**  Nodes: the start, the goal, and points on the edges of every grown piece, each piece grown by
``EPS_M`` (1 mm) more so that a node is outside its own piece:

- its **vertical edges** (corners of the footprint) at the start, goal, floor and ceiling heights and every
  ``spacing_m`` or less (uniformly) from the bottom to the roof;
- its **roof edges** (at ``z_max + EPS_M``): the corners, and points every ``spacing_m`` or less along each edge,
  so paths may go over; the same on the **bottom edges** when the bottom is above the floor (under a bridge).

Nodes inside another piece, below the floor or above the ceiling are dropped.  With no ceiling no cap is
needed: a shortest path bends only on obstacle edges, so it never climbs above the highest of the start, the
goal and the grown roofs, and no node lies above them.  An edge joins two nodes when the straight segment
misses the **open interior** of every grown piece (touching a face or sliding along an edge is allowed): per
piece, the segment is clipped to the piece's half-spaces (Cyrus–Beck on its faces ``n · p < c - SHRINK_M``,
the roof and floor clip it to (z_min, z_max), the sides test the 2-D part), after a broad phase: the
segments' 2-D bounding boxes against the footprints' in a ``shapely.STRtree``, then the height ranges and a
circle around each footprint (numpy).  (STRtree's ``intersects`` predicate on the segments cost 3× more.)

**The search.**  A* from the start with the Euclidean heuristic and *lazy* edge checks: when a node u is
popped, only the nodes v that would improve (``g(u) + |uv| < g(v)``) and could still lie on a path of length
≤ U (``g(u) + |uv| + |v goal| ≤ U``) are checked, in one vectorised batch.  U grows: 1.002, 1.004, 1.008, … × the
straight distance (×2 in the slack each time); the nodes that can be on a path ≤ U (``|s v| + |v g| ≤ U``, an
ellipsoid) are the graph of that round, so a path found with length ≤ U is the optimum of the whole graph.
Two necessary conditions of a shortest path prune the tries (``_search``, ``_wraps``): a bend must wrap
around its edge.  (They hold for the moved true path below in general position; a graph path with a bend that
does not wrap can be shorter by a little: 2 mm on city-200-5km-s1.)  When that ellipsoid holds more than
``max_nodes`` nodes the spacing is doubled (the result's ``spacing_m`` is the one used); when even the corners
alone exceed it, ``InputError``.

**Sliding.**  The graph's path is then improved: each bend point slides along its edge (a corner of a roof
stays) towards the shortest polyline through the same edges (convex in the positions: L-BFGS-B), the whole way
or the largest of 1/2, 1/4, … 1/16 of it that keeps every segment clear, so ``length_m`` ≤ ``graph_length_m`` and is still an upper bound.

**The error.**  Every edge of the graph is collision-free, so the graph's optimum L_G is a feasible path and
L_G ≥ L* (the true shortest length).  The true path bends on convex edges of the union of the pieces, which are
parts of the pieces' edges.  Move each of its k bend points q_i to the nearest node q'_i on the same edge:
|q_i − q'_i| = δ_i ≤ spacing / 2 on an edge wholly outside the other pieces (≤ spacing on one partly inside
another: the end of its exposed part is no node).  Moving along the edge the path wraps keeps the path clear of
that piece (a vertical move keeps the 2-D projection; along a roof edge the neighbours lie outside that edge's
side face), so in general position the moved polyline is in the graph and by the triangle inequality
L_G ≤ L* + Σ 2 δ_i ≤ L* + k · spacing.  That is ``error_bound_m``, k taken as the bends of the returned
path (sliding only lowers the length); a bend on an edge partly inside another piece counts double, which the
reported bound does not.  It is first order: at a bend inside an edge where the path touches nothing else the
length is stationary along the edge, so the error there is nearer Σ δ² / ℓ (ℓ the adjacent segment lengths;
centimetres for 5 m spacing and 50 m segments), and sliding removes it; where the path also grazes another
piece (around a tall one's edge just over a low one's roof: the bench cities) sliding stops part way and the
error stays first order (sliding took 0.02–0.11 m off the 200-obstacle 1 km cities).  The 1 mm growth
adds ≤ 2 mm per bend.  Exact (up to the 1 mm) where the path bends only at corners at the start/goal
heights or at roof corners.  With margin 0, two pieces that touch leave a zero-width crack a segment may slide
along (each piece's interior is open); with a margin > 0 touching pieces overlap.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import shapely
from scipy.optimize import minimize

from mavplan.core.scenario import Scenario
from mavplan.core.shapes import Prism
from mavplan.errors import InputError
from mavplan.plan.prism_lazy import Grown

EPS_M = 1e-3
"""Nodes lie on the edges of each piece grown by this much more (1 mm), so they are outside it."""
SHRINK_M = 1e-9
"""A segment is blocked when it enters a piece's interior shrunk by this (touching a face is not)."""
DEFAULT_SPACING_M = 5.0
"""Distance between nodes along a vertical or roof edge (at most: edges are cut uniformly)."""
DEFAULT_MAX_NODES = 6000
"""Nodes of one search round above which the spacing is doubled."""
SLIDE_STEPS = (1.0, 0.5, 0.25, 0.125, 0.0625)
"""Parts of the way to the slid optimum tried, in order (``_slide``)."""
_SLACK0 = 0.002
"""The first round's bound U: (1 + this) × the straight distance; the slack doubles per round."""


@dataclass(frozen=True)
class VisibilityPath:
    """The shortest path of the visibility graph, its bend points then slid along their edges.

    ``length_m``: its length (metres), an upper bound on the true shortest length L* (a collision-free path),
    at most ``error_bound_m`` above it (see the module docstring); ``graph_length_m``: the graph's optimum before
    sliding (≥ ``length_m``); ``points_m`` (K, 3) ENU metres: start, bend points, goal; ``nodes``: graph nodes in
    the last search round; ``spacing_m``: the node spacing along the edges used; ``bends``: K − 2.
    """

    length_m: float
    points_m: np.ndarray
    nodes: int
    spacing_m: float
    error_bound_m: float
    graph_length_m: float

    @property
    def bends(self) -> int:
        return int(len(self.points_m)) - 2


@dataclass(frozen=True)
class Pieces:
    """Grown convex pieces as padded arrays: ``normals`` (P, F, 3), ``offsets`` (P, F) (beyond face f when
    ``n · p >= c``; padded faces have n = 0, c = 1), ``corners`` (list of (M_p, 2) footprint corners grown by
    ``EPS_M`` more), ``z_lo`` / ``z_hi`` (P,) the bottom and roof, ``tree`` a 2-D STRtree of the footprints,
    ``centre`` (P, 2) / ``radius2`` (P,) a circle holding each footprint (its corners' mean, squared radius)."""

    normals: np.ndarray
    offsets: np.ndarray
    corners: list[np.ndarray]
    z_lo: np.ndarray
    z_hi: np.ndarray
    tree: shapely.STRtree
    centre: np.ndarray
    radius2: np.ndarray

    @classmethod
    def of(cls, shapes: list[Prism]) -> "Pieces":
        f_max = max((len(p.xy_m) + 2 for p in shapes), default=2)
        normals = np.zeros((len(shapes), f_max, 3))
        offsets = np.ones((len(shapes), f_max))
        corners = []
        for i, p in enumerate(shapes):
            n, c = p.faces
            normals[i, :len(c)], offsets[i, :len(c)] = n, c
            corners.append(_corners(n[:-2, :2], c[:-2] + EPS_M))
        z_hi = np.array([p.faces[1][-2] for p in shapes])
        z_lo = np.array([-p.faces[1][-1] for p in shapes])
        tree = shapely.STRtree([shapely.Polygon(c) for c in corners])
        centre = np.array([c.mean(axis=0) for c in corners]).reshape(-1, 2)
        radius2 = np.array([np.max(np.sum((c - m) ** 2, axis=1)) for c, m in zip(corners, centre)]) + 1e-6
        return cls(normals, offsets, corners, z_lo, z_hi, tree, centre, radius2)

    def inside(self, pts_m: np.ndarray) -> np.ndarray:
        """(M,) bool: the points (M, 3) in the open interior of a piece (shrunk by ``SHRINK_M``)."""
        pts = np.atleast_2d(pts_m)
        out = np.zeros(len(pts), bool)
        if not len(self.corners) or not len(pts):
            return out
        i, j = self.tree.query(shapely.points(pts[:, :2]), predicate="intersects")
        ok = np.all(np.einsum("kfd,kd->kf", self.normals[j], pts[i]) < self.offsets[j] - SHRINK_M, axis=1)
        out[i[ok]] = True
        return out

    def blocked_pairs(self, a_m: np.ndarray, b_m: np.ndarray) -> np.ndarray:
        """(M,) bool: the segments a_m[i] → b_m[i] (M, 3) that meet a piece's open interior."""
        return np.array([self.blocked(a, b[None])[0] for a, b in zip(np.atleast_2d(a_m), np.atleast_2d(b_m))], bool)

    def blocked(self, a_m: np.ndarray, b_m: np.ndarray) -> np.ndarray:
        """(M,) bool: the segments from ``a_m`` (3,) to each of ``b_m`` (M, 3) that meet a piece's open interior."""
        b = np.atleast_2d(b_m)
        out = np.zeros(len(b), bool)
        if not len(self.corners) or not len(b):
            return out
        a = np.asarray(a_m, float)
        boxes = shapely.linestrings(np.stack([np.broadcast_to(a[:2], (len(b), 2)), b[:, :2]], axis=1))
        i, j = self.tree.query(boxes)  # bounding boxes overlap: the exact test below decides
        keep = (np.maximum(a[2], b[i, 2]) > self.z_lo[j]) & (np.minimum(a[2], b[i, 2]) < self.z_hi[j])
        i, j = i[keep], j[keep]
        d = b[i, :2] - a[:2]  # the 2-D segment against each piece's circumscribed circle
        t = np.clip(np.einsum("kd,kd->k", self.centre[j] - a[:2], d) / np.maximum(np.einsum("kd,kd->k", d, d),
                                                                                  1e-18), 0.0, 1.0)
        keep = np.sum((a[:2] + t[:, None] * d - self.centre[j]) ** 2, axis=1) < self.radius2[j]
        i, j = i[keep], j[keep]
        n = self.normals[j]
        num = (self.offsets - SHRINK_M - self.normals @ a)[j]
        den = np.einsum("kfd,kd->kf", n, b[i] - a)
        with np.errstate(divide="ignore", invalid="ignore"):
            r = num / den
        enter = np.max(np.where(den < 0, r, -np.inf), axis=1)
        leave = np.min(np.where(den > 0, r, np.inf), axis=1)
        parallel_out = np.any((den == 0) & (num <= 0), axis=1)
        hit = ~parallel_out & (np.maximum(enter, 0.0) < np.minimum(leave, 1.0))
        out[i[hit]] = True
        return out


def _corners(n_xy: np.ndarray, c: np.ndarray) -> np.ndarray:
    """(M, 2) corners of the convex polygon {n_f · p <= c_f} whose side faces (M, 2) / (M,) are in ring order:
    corner i is where face i − 1 meets face i."""
    a = np.stack([np.roll(n_xy, 1, axis=0), n_xy], axis=1)
    rhs = np.stack([np.roll(c, 1), c], axis=1)
    return np.linalg.solve(a, rhs[..., None])[..., 0]


def _cuts(lo: float, hi: float, spacing_m: float) -> np.ndarray:
    """Points from lo to hi, both included, at most ``spacing_m`` apart (uniform)."""
    n = max(1, math.ceil((hi - lo) / spacing_m - 1e-9))
    return lo + (hi - lo) * np.arange(n + 1) / n


def _ring_nodes(xy: np.ndarray, sides: np.ndarray, cap: np.ndarray, z_m: float, spacing_m: float
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The corners of ring ``xy`` (M, 2) at height ``z_m`` and points along its edges every ``spacing_m`` or
    less: (n, 3) points, (n, 3, 3) their faces (``sides`` (M, 3) the side normals, ``cap`` the roof's or
    floor's; a corner has its two sides and the cap, an edge point its side and the cap, repeated) and (n, 2, 3)
    the ends of the edge each lies on (a corner: itself twice)."""
    pts, faces, edges = [], [], []
    for k, (p, q) in enumerate(zip(xy, np.roll(xy, -1, axis=0))):
        t = _cuts(0.0, 1.0, spacing_m / max(float(np.linalg.norm(q - p)), 1e-12))[:-1]
        pts.append(np.column_stack([p + t[:, None] * (q - p), np.full(len(t), z_m)]))
        f = np.repeat(np.stack([sides[k], cap, cap])[None], len(t), axis=0)
        f[0, 0] = sides[k - 1]
        faces.append(f)
        e = np.repeat(np.array([[*p, z_m], [*q, z_m]])[None], len(t), axis=0)
        e[0] = pts[-1][0]
        edges.append(e)
    return np.vstack(pts), np.vstack(faces), np.vstack(edges)


def graph_nodes(pieces: Pieces, spacing_m: float, heights_m: list[float], floor_m: float | None,
                ceiling_m: float | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The nodes on the pieces' edges (see the module docstring), before dropping those inside others:
    (n, 3) points, (n, 3, 3) the outward normals of the faces each lies on (repeated to 3; ``_search``) and
    (n, 2, 3) the ends of the edge it may slide along (``_slide``; a corner of a ring: itself twice).

    ``heights_m``: heights every vertical edge gets a node at (start, goal, floor, ceiling) when it spans them."""
    lo_lim = -math.inf if floor_m is None else floor_m
    hi_lim = math.inf if ceiling_m is None else ceiling_m
    pts, faces, edges = [np.zeros((0, 3))], [np.zeros((0, 3, 3))], [np.zeros((0, 2, 3))]
    for i, (xy, z0, z1) in enumerate(zip(pieces.corners, pieces.z_lo - EPS_M, pieces.z_hi + EPS_M)):
        lo, hi = max(z0, lo_lim), min(z1, hi_lim)
        if lo > hi:
            continue
        sides = pieces.normals[i, :len(xy)]
        zs = np.unique(np.concatenate([_cuts(lo, hi, spacing_m), [h for h in heights_m if lo <= h <= hi]]))
        for z, cap in ((z1, np.array([0.0, 0.0, 1.0])), (z0, np.array([0.0, 0.0, -1.0]))):
            if lo_lim <= z <= hi_lim:  # the roof (bottom) ring holds the vertical edges' ends
                zs = zs[zs != z]
                for out, new in zip((pts, faces, edges), _ring_nodes(xy, sides, cap, z, spacing_m)):
                    out.append(new)
        pts.append(np.column_stack([np.repeat(xy, len(zs), axis=0), np.tile(zs, len(xy))]))
        faces.append(np.repeat(np.stack([np.roll(sides, 1, axis=0), sides, sides], axis=1), len(zs), axis=0))
        ends = np.stack([np.column_stack([xy, np.full(len(xy), lo)]), np.column_stack([xy, np.full(len(xy), hi)])],
                        axis=1)
        edges.append(np.repeat(ends, len(zs), axis=0))
    return np.vstack(pts), np.vstack(faces), np.vstack(edges)


def _wraps(normals: np.ndarray, d_in: np.ndarray, d_out: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """(M,) bool: a path arriving at a node along the unit ``d_in`` (3,) and leaving along ``d_out`` (M, 3) bends
    around the piece there: the chord from u − ε d_in to u + ε d_out / |d_out| meets the open cone
    {x: n_i · x < 0} of the node's face normals ``normals`` (3, 3) (so a shortcut near u is blocked).  Per face,
    n_i · ((1 − s)(−d_in) + s d_out) < tol is an interval of s; the chord meets the cone when the intervals
    overlap within [0, 1]."""
    a = -(normals @ d_in)
    c = (d_out / np.maximum(np.linalg.norm(d_out, axis=1, keepdims=True), 1e-18)) @ normals.T - a
    with np.errstate(divide="ignore", invalid="ignore"):
        r = (tol - a) / c
    lo = np.max(np.where(c < 0, r, -np.inf), axis=1)
    hi = np.min(np.where(c > 0, r, np.inf), axis=1)
    never = np.any((c == 0) & (a >= tol), axis=1)
    return ~never & (np.maximum(lo, 0.0) < np.minimum(hi, 1.0))


def _search(pts: np.ndarray, faces: np.ndarray, pieces: Pieces, bound_m: float) -> list[int] | None:
    """A* from node 0 to node 1 over the visibility graph of ``pts`` (n, 3), lazily checked, pruned at
    ``bound_m``: the node indices of a shortest path of length ≤ ``bound_m``, or None when there is none.

    ``faces`` (n, 3, 3): the outward normals of the faces each node lies on (zero for the start and goal).  A
    segment u→v is not tried when u is strictly in front of every face at v: the segment continued past v
    enters the piece, so any turn at v turns away from it and a chord just around v is shorter (not taut).
    Likewise from u (reached from its parent) only the v for which the path bends *around* u are tried
    (``_wraps``).  Both hold for the moved true path of the module docstring in general position."""
    h = np.linalg.norm(pts - pts[1], axis=1)
    g = np.full(len(pts), np.inf)
    g[0] = 0.0
    parent = np.full(len(pts), -1)
    closed = np.zeros(len(pts), bool)
    while True:
        f = np.where(closed, np.inf, g + h)
        u = int(np.argmin(f))
        if not f[u] <= bound_m:
            return None
        if u == 1:
            break
        closed[u] = True
        ng = g[u] + np.linalg.norm(pts - pts[u], axis=1)
        taut = ~np.all(np.einsum("nfd,nd->nf", faces, pts[u] - pts) > 1e-6, axis=1)
        cand = np.nonzero(~closed & (ng < g - 1e-9) & (ng + h <= bound_m) & taut)[0]
        if len(cand) and u != 0:
            d_in = pts[u] - pts[parent[u]]
            cand = cand[_wraps(faces[u], d_in / np.linalg.norm(d_in), pts[cand] - pts[u])]
        if len(cand):
            c = cand[~pieces.blocked(pts[u], pts[cand])]
            g[c], parent[c] = ng[c], u
    path = [1]
    while path[-1] != 0:
        path.append(int(parent[path[-1]]))
    return path[::-1]


def _length(pts_m: np.ndarray) -> float:
    return float(np.sum(np.linalg.norm(np.diff(pts_m, axis=0), axis=1)))


def _slide(pts_m: np.ndarray, edges_m: np.ndarray, pieces: Pieces) -> np.ndarray:
    """The path ``pts_m`` (K, 3) with each point moved along its edge ``edges_m`` (K, 2, 3) towards the shortest
    polyline through those edges (the length is convex in the positions along the edges: L-BFGS-B), the whole
    way or the first of ``SLIDE_STEPS`` of it whose segments are all clear (another piece the path passes, not
    in that problem, can stop it); ``pts_m`` when none is."""
    p0, d = edges_m[:, 0], edges_m[:, 1] - edges_m[:, 0]
    dd = np.einsum("kd,kd->k", d, d)
    movable = dd > 1e-18
    t0 = np.where(movable, np.einsum("kd,kd->k", pts_m - p0, d) / np.maximum(dd, 1e-18), 0.0)

    def length(t: np.ndarray) -> tuple[float, np.ndarray]:
        seg = np.diff(p0 + t[:, None] * d, axis=0)
        norm = np.maximum(np.linalg.norm(seg, axis=1), 1e-12)
        unit = seg / norm[:, None]
        pull = np.zeros_like(p0)
        pull[:-1] -= unit
        pull[1:] += unit
        return float(np.sum(norm)), np.einsum("kd,kd->k", pull, d)

    bounds = [(0.0, 1.0) if m else (t, t) for m, t in zip(movable, t0)]
    res = minimize(length, np.clip(t0, 0.0, 1.0), jac=True, method="L-BFGS-B", bounds=bounds,
                   options={"ftol": 1e-13, "gtol": 1e-9})
    best = np.where(movable[:, None], p0 + res.x[:, None] * d, pts_m)
    for step in SLIDE_STEPS:  # the length is convex: any part of the way is shorter, the first clear one is kept
        q = pts_m + step * (best - pts_m)
        if _length(q) < _length(pts_m) and not np.any(pieces.blocked_pairs(q[:-1], q[1:])):
            return q
    return pts_m


def grown_pieces(scenario: Scenario) -> list[Prism]:
    """Every obstacle of ``scenario`` as the grown convex pieces the planner avoids (``Grown.of``)."""
    return list(Grown.of(scenario).shapes)


def shortest_path(scenario: Scenario, spacing_m: float = DEFAULT_SPACING_M,
                  max_nodes: int = DEFAULT_MAX_NODES, deadline: float | None = None) -> VisibilityPath | None:
    """The shortest start→goal polyline of the 3-D visibility graph among the grown obstacles (module docstring).

    ``spacing_m``: node spacing along the pieces' edges (metres, > 0); ``max_nodes``: nodes per search round
    above which the spacing doubles.  None when the start or goal is inside a grown piece or the graph holds no
    path (e.g. the goal walled in); ``InputError`` when even the corners alone exceed ``max_nodes``.  ``TimeoutError`` past
    ``deadline`` (``time.monotonic()``; a 2000-vertex polygon took 5.5 s in 13 rounds of spacing)."""
    if not spacing_m > 0:
        raise InputError(f"{scenario.source}: visibility spacing_m must be > 0, got {spacing_m!r}")
    pl = scenario.planner
    start, goal = np.asarray(scenario.start_pos_m, float), np.asarray(scenario.goal_pos_m, float)
    pieces = Pieces.of(grown_pieces(scenario))
    if np.any(pieces.inside(np.vstack([start, goal]))):
        return None
    dist = float(np.linalg.norm(goal - start))
    if not pieces.blocked(start, goal[None])[0]:
        return VisibilityPath(dist, np.vstack([start, goal]), 2, spacing_m, 0.0, dist)
    heights = [float(start[2]), float(goal[2])] + [z for z in (pl.floor_z_m, pl.ceiling_z_m) if z is not None]

    def nodes_at(spacing: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if deadline is not None and time.monotonic() > deadline:
            raise TimeoutError(f"{scenario.name}: no visibility path within its time")
        pts, faces, edges = graph_nodes(pieces, spacing, heights, pl.floor_z_m, pl.ceiling_z_m)
        out = ~pieces.inside(pts)
        return (np.vstack([start, goal, pts[out]]), np.concatenate([np.zeros((2, 3, 3)), faces[out]]),
                np.concatenate([np.stack([start, start])[None], np.stack([goal, goal])[None], edges[out]]))

    spacing = float(spacing_m)
    pts, faces, edges = nodes_at(spacing)
    via = np.linalg.norm(pts - start, axis=1) + np.linalg.norm(pts - goal, axis=1)
    slack = _SLACK0
    while True:
        bound = dist + slack * max(dist, 1.0)
        inner = via <= bound
        while np.count_nonzero(inner) > max_nodes:
            if math.isinf(spacing):
                raise InputError(f"{scenario.source}: the visibility graph's corners alone are more than "
                                 f"{max_nodes} nodes within {bound:.0f} m; raise max_nodes")
            spacing = 2 * spacing if spacing < 1e5 else math.inf
            pts, faces, edges = nodes_at(spacing)
            via = np.linalg.norm(pts - start, axis=1) + np.linalg.norm(pts - goal, axis=1)
            inner = via <= bound
        idx = np.nonzero(inner)[0]
        path = _search(pts[idx], faces[idx], pieces, bound)
        if path is not None:
            p = pts[idx[path]]
            graph_m = _length(p)
            slid = _slide(p, edges[idx[path]], pieces)
            return VisibilityPath(_length(slid), slid, len(idx), spacing, (len(p) - 2) * (spacing + 2 * EPS_M),
                                  graph_m)
        if np.all(inner):
            return None
        slack *= 2.0
