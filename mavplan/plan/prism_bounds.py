"""Bounds and a first plan for scenarios with polygons and cylinders, from mavplan's exact box search.

- ``box_plan``: a *restriction* — each convex piece replaced by the box around it grown by the margin; a plan
  that avoids those boxes avoids the real shapes, so it is safe (used as the first plan and HiGHS's start).
- ``lower_bound``: a *relaxation* — each grown piece replaced by an axis-aligned box inside it; every safe plan
  keeps its steps out of those boxes, so the search's proved optimum bounds every safe plan's cost.  When
  that search needed between-step rules (sufficient, not necessary) only ``free_bound`` is sure.
- ``free_bound``: the proved optimum without any obstacle.
"""

from __future__ import annotations

from dataclasses import replace

from shapely.geometry import Polygon
from shapely.geometry import box as shapely_box

from mavplan.core.scenario import Box, Scenario
from mavplan.core.shapes import Prism
from mavplan.core.trajectory import Trajectory
from mavplan.errors import MavplanError
from mavplan.plan import solve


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
    return Box((cx - lo * hx, cy - lo * hy, piece.z_min_m - d), (cx + lo * hx, cy + lo * hy, piece.z_max_m + d),
               piece.name, 0.0)


def lower_bound(scenario: Scenario, time_limit_s: float) -> float:
    """A lower bound on every safe plan's cost, from the exact box search of a *relaxation*: each grown piece
    replaced by an axis-aligned box inside it (every safe plan keeps its steps out of those).  The search's
    bound proved without inter-sample rules is used; 0 when it finds nothing."""
    d = scenario.planner.safety_margin_m
    inner = [b for solid in scenario.solids for p in solid.pieces if (b := _inner_box(p, d)) is not None]
    info: dict = {}
    try:
        relaxed = solve.plan(replace(scenario, obstacles=tuple(scenario.obstacles) + tuple(inner), solids=()),
                             time_limit_s=time_limit_s, quiet=True, stats=info.update)
    except MavplanError:
        return free_bound(scenario, time_limit_s)
    if info.get("lazy_rounds"):  # optimal under rules between the steps: only the obstacle-free bound is sure
        return free_bound(scenario, time_limit_s)
    return max(0.0, relaxed.objective * (1.0 - min(max(relaxed.mip_gap, 0.0), 1.0)))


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
    d = scenario.planner.safety_margin_m
    boxes = []
    for solid in scenario.solids:
        for p in solid.pieces:
            lo, hi = p.inflated(d).bounds_m
            boxes.append(Box(tuple(lo + d), tuple(hi - d), solid.name))
    boxed = replace(scenario, obstacles=tuple(scenario.obstacles) + tuple(boxes), solids=())
    try:
        return solve.plan(boxed, time_limit_s=time_limit_s, quiet=True)
    except MavplanError:
        return None
