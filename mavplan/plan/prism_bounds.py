"""Bounds and a first plan for scenarios with polygons and cylinders, from mavplan's exact box search.

- ``box_plan``: a *restriction* — each convex piece replaced by the box around it grown by the margin; a plan
  that avoids those boxes avoids the real shapes, so it is safe (used as the first plan and HiGHS's start).
- ``lower_bound``: *relaxations* — each grown piece replaced by axis-aligned boxes inside it (a staircase of
  slabs, or one centred box), and only the obstacles the relaxed optimum runs into kept; every safe plan keeps
  its steps out of those boxes, so the search's proved optimum bounds every safe plan's cost (unless it needed
  between-step rules).
- ``free_bound``: the proved optimum without any obstacle.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from shapely.geometry import LineString, Polygon
from shapely.geometry import box as shapely_box

from mavplan.core.geometry import points_inside
from mavplan.core.scenario import Box, Scenario
from mavplan.core.shapes import Prism
from mavplan.core.trajectory import Trajectory
from mavplan.errors import InfeasibleError, MavplanError
from mavplan.plan import boxes as solve


HONEST_AFTER_RULES = hasattr(solve, "_honest")
"""True when ``solve.plan`` reports, after between-step rules, its gap to the bound proved without them (the
planner's ``_honest``): then objective·(1 − gap) is a sure bound even when the relaxed search needed rules."""


def _inner_box(piece: Prism, d: float) -> Box | None:
    """An axis-aligned box inside ``piece`` grown by ``d`` (the bounding box scaled about the centroid until it
    fits, by bisection), with no margin of its own; None when it is thinner than a millimetre."""
    grown = Polygon(piece.xy_m).buffer(d, join_style="mitre", mitre_limit=1e3) if d > 0 else Polygon(piece.xy_m)
    cx, cy = grown.centroid.x, grown.centroid.y
    x0, y0, x1, y1 = grown.bounds
    hx, hy = max(cx - x0, x1 - cx), max(cy - y0, y1 - cy)
    lo, hi = 0.0, 1.0
    for _ in range(25):
        s = 0.5 * (lo + hi)
        if grown.contains(shapely_box(cx - s * hx, cy - s * hy, cx + s * hx, cy + s * hy)):
            lo = s
        else:
            hi = s
    if lo * min(hx, hy) < 5e-4:
        return None
    blo = np.array([cx - lo * hx, cy - lo * hy, piece.z_min_m - d])
    bhi = np.array([cx + lo * hx, cy + lo * hy, piece.z_max_m + d])
    return _as_inner(piece, d, blo, bhi)


STRIPS = 5
"""Boxes per axis of ``_strip_boxes``: a staircase inside a rotated piece, where one centred box covers little."""


def _as_inner(piece: Prism, d: float, blo: np.ndarray, bhi: np.ndarray) -> Box:
    """The box [blo, bhi] (3,) as an obstacle whose grown self is that box: at the steps the whole box is avoided;
    the part checked between the steps is kept small (shrunk by up to d), so the relaxed search seldom needs
    between-step rules (whose result would be no sure bound)."""
    m = min(d, 0.49 * float(np.min(bhi - blo)))
    return Box(tuple(blo + m), tuple(bhi - m), piece.name, m)


def _strip_boxes(piece: Prism, d: float, strips: int = STRIPS) -> list[Box]:
    """Axis-aligned boxes inside ``piece`` grown by ``d``: its footprint cut into ``strips`` slabs along x and
    again along y, each slab's box the widest interval inside the footprint over the whole slab (the footprint
    is convex, so its extent over a slab is the overlap of its extents at the slab's two edges)."""
    grown = Polygon(piece.xy_m).buffer(d, join_style="mitre", mitre_limit=1e3) if d > 0 else Polygon(piece.xy_m)
    bounds = np.asarray(grown.bounds, float)  # x0, y0, x1, y1
    out = []
    for axis in (0, 1):
        a0, a1 = bounds[axis], bounds[axis + 2]
        b0, b1 = bounds[1 - axis] - 1.0, bounds[3 - axis] + 1.0
        cuts = np.linspace(a0, a1, strips + 1)
        cuts[0], cuts[-1] = a0 + 1e-6 * (a1 - a0), a1 - 1e-6 * (a1 - a0)

        def extent(a: float) -> tuple[float, float] | None:
            line = LineString([(a, b0), (a, b1)] if axis == 0 else [(b0, a), (b1, a)])
            hit = grown.intersection(line)
            if hit.is_empty:
                return None
            lo_hi = np.asarray(hit.bounds, float)
            return lo_hi[1 - axis], lo_hi[3 - axis]

        for i in range(strips):
            e0, e1 = extent(cuts[i]), extent(cuts[i + 1])
            if e0 is None or e1 is None:
                continue
            lo_b, hi_b = max(e0[0], e1[0]) + 1e-6, min(e0[1], e1[1]) - 1e-6
            if hi_b - lo_b < 1e-3 or cuts[i + 1] - cuts[i] < 1e-3:
                continue
            blo, bhi = np.zeros(3), np.zeros(3)
            blo[axis], bhi[axis] = cuts[i], cuts[i + 1]
            blo[1 - axis], bhi[1 - axis] = lo_b, hi_b
            blo[2], bhi[2] = piece.z_min_m - d, piece.z_max_m + d
            out.append(_as_inner(piece, d, blo, bhi))
    return out


def lower_bound(scenario: Scenario, time_limit_s: float) -> float:
    """A lower bound on every safe plan's cost, from the exact box search of *relaxations*.

    Every safe plan keeps its steps out of the real boxes grown by their margins and out of any axis-aligned box
    inside a grown piece, and any subset of those is a relaxation.  Two of them, each grown lazily
    (``_relaxed_bound``): first the centred boxes alone (at most ``CENTRED_SHARE`` of the time: fewer boxes, it
    gets further in some cities), then the staircases of ``_strip_boxes`` with the centred box (stronger where
    it finishes); the better bound is returned (0 when neither proves one).
    """
    t_end = time.monotonic() + time_limit_s
    boxes: list[tuple[Box, Box | Prism]] = [(b, g) for b, g in zip(scenario.obstacles, scenario.inflated_obstacles)]
    pieces = _pieces_and_margins(scenario)
    centred = boxes + [(b, p.inflated(d)) for p, d in pieces if (b := _inner_box(p, d)) is not None]
    best = _relaxed_bound(scenario, centred, time.monotonic() + (CENTRED_SHARE if STRIPS else 1.0) * time_limit_s)
    if STRIPS:
        stairs = boxes + [(b, p.inflated(d)) for p, d in pieces
                          for b in [_inner_box(p, d)] + _strip_boxes(p, d) if b is not None]
        best = max(best, _relaxed_bound(scenario, stairs, t_end))
    return best


def _pieces_and_margins(scenario: Scenario) -> list[tuple[Prism, float]]:
    """(real piece, its solid's margin ``Scenario.solid_margin_of``, m) for every piece of every solid."""
    return [(p, scenario.solid_margin_of(s)) for s, solid in enumerate(scenario.solids) for p in solid.pieces]


CENTRED_SHARE = 0.5
"""Share of ``lower_bound``'s time the centred boxes may take before the staircases get the rest."""


def _relaxed_bound(scenario: Scenario, cands: list[tuple[Box, Box | Prism]], t_end: float) -> float:
    """The best bound the box search proves on the relaxation by the boxes of ``cands`` (each with the grown
    shape it lies inside): start with none (the obstacle-free problem); add those of every shape the relaxed
    optimum's steps enter; solve again, until its steps enter none or the time is up.  Each bound proved without
    between-step rules (they are sufficient, not necessary) is sure."""
    chosen: set[int] = set()
    best = 0.0
    while time.monotonic() < t_end:
        info: dict = {}
        relaxed_scn = replace(scenario, obstacles=tuple(cands[i][0] for i in sorted(chosen)), solids=())
        try:
            relaxed = solve.plan(relaxed_scn, time_limit_s=max(t_end - time.monotonic(), 0.01), quiet=True,
                                 stats=info.update)
        except MavplanError:
            break
        if info.get("lazy_rounds") and not HONEST_AFTER_RULES:
            break
        best = max(best, relaxed.objective * (1.0 - min(max(relaxed.mip_gap, 0.0), 1.0)))
        if relaxed.status != "optimal":
            break
        pos = relaxed.pos_m
        entered = {i for i, (_, g) in enumerate(cands) if i not in chosen and _enters(g, pos)}
        if not entered:
            break
        chosen |= entered
    return best


def _enters(shape: Box | Prism, pos_m: np.ndarray) -> bool:
    if isinstance(shape, Prism):
        return bool(np.any(shape.contains(pos_m, tol_m=1e-6)))
    return bool(np.any(points_inside(pos_m, shape, tol_m=1e-6)))


def free_bound(scenario: Scenario, time_limit_s: float) -> float:
    """A lower bound on every plan's cost: the proved bound of the same problem without any obstacle; 0 when the
    search does not finish."""
    try:
        free = solve.plan(replace(scenario, obstacles=(), solids=()), time_limit_s=time_limit_s, quiet=True)
    except MavplanError:
        return 0.0
    return max(0.0, free.objective * (1.0 - min(max(free.mip_gap, 0.0), 1.0)))


def box_plan(scenario: Scenario, time_limit_s: float) -> Trajectory | None:
    """A quick safe plan: every piece replaced by the box around it grown by the margin (the search of
    ``mavplan.plan.search``, which is fast on boxes).  The grown box holds the grown piece and the box it
    stands on holds the real piece, so the plan is safe for the real shapes too.  None when it finds none."""
    return box_plan_or_proof(scenario, time_limit_s)[0]


def box_plan_or_proof(scenario: Scenario, time_limit_s: float) -> tuple[Trajectory | None, bool]:
    """``box_plan`` and whether its search proved the restriction has no plan: (plan, False), (None, True), or
    (None, False) when it found none in the time."""
    boxes = []
    for s, solid in enumerate(scenario.solids):
        d = scenario.solid_margin_of(s)
        for p in solid.pieces:
            lo, hi = p.inflated(d).bounds_m
            boxes.append(Box(tuple(lo + d), tuple(hi - d), solid.name, d))
    boxed = replace(scenario, obstacles=tuple(scenario.obstacles) + tuple(boxes), solids=())
    try:
        return solve.plan(boxed, time_limit_s=time_limit_s, quiet=True), False
    except InfeasibleError:
        return None, True
    except MavplanError:
        return None, False
