"""A receding-horizon first plan for long missions: short windows along a visibility-graph route, joined.

``receding_plan(scenario, time_limit_s)`` returns a plan of the whole scenario (same dt, arrival at its goal
within its horizon, padded after arrival as the planner pads: the last window runs to the last step) that
passed ``mavplan.plan.verify.verify`` against every real shape and the envelope, or None.

**The route.**  ``mavplan.plan.visibility.shortest_path`` among the grown pieces, coarse (``GUIDE_SPACING_M``
between the nodes on the edges, at most ``GUIDE_MAX_NODES`` nodes: ≤ 2 s on the 200-obstacle cities); when it
climbs or sinks faster than the envelope allows, again below ``FLAT_ABOVE_M`` above the start's and the goal's
height (round tall buildings, not over them); the straight line when even the corners are too many.  No route
(the goal walled in): None.

**A window** from the current state (p, v) at step k: a sub-scenario (``dataclasses.replace``) with that start
(``predict_initial_state`` off: it is step k itself) and as goal a *waypoint* on the route about ``WINDOW_S``
of flight ahead, at max(|v|, the speed the route's rest needs in the steps left): a whole number of steps at
that speed along the route (where the route runs along the velocity, flying on reaches it at a step, at no
cost), moved within ``WAYPOINT_RANGE`` of that until it is ``WAYPOINT_CLEAR_M`` outside every grown piece's
bounding box (the route hugs the grown corners; a waypoint there makes the window pass through a corner, or
lies inside the box ``box_plan`` puts round the piece).  Its horizon: the steps to the waypoint on the schedule
(its route distance at the needed speed, at most ``WINDOW_SLACK × WINDOW_S``).  Once the route's rest is below
``FINAL_SHARE`` × the look-ahead, the goal is the real goal and the horizon every step left (so the steps after
arrival are the planner's own, checked against the obstacles).  Its obstacles: every box and solid whose grown
bounding box meets the window's reach box (``forward_bounds``: the per-axis limits from the window's start over
its horizon, padded by ``REACH_PAD_M`` + a_max·dt²/2 for what lies between the steps).  It is planned
(``solve_window``) by the restriction ``prism_bounds.box_plan``, then, when that has no plan and a ``planner`` is
given (e.g. ``solve.plan``, the whole solid pipeline with a short limit), by it (``boxes_first=False``: by it
alone), with ``WINDOW_LIMIT_S`` at most (the goal's window: the time left, at most ``FINAL_LIMIT_S`` after the
first window, half of it when a shorter window could follow), and verified again.

**Safety of the joined plan.**  A window's plan is verified against the obstacles it was given, and those are
all the obstacles any trajectory of that window can touch (at a step or between two), so the committed prefix
(the first ``COMMIT_SHARE`` of the steps to the window's waypoint) is safe against the whole scenario; the
envelope is checked at every step of every window, and the next window starts from the committed end state,
whose velocity the previous window kept inside the envelope (the window's start check would refuse it else).
The final ``verify.verify`` of the whole plan checks it all again; a plan that fails it is never returned.

**When a window has no plan** (terminal-loiter idea, Schouwenaars, How & Feron 2004): the uncommitted rest of
the previous window's plan, from the committed end state to its waypoint, is a *known safe continuation*: it
was verified against every obstacle it can reach.  So a failed window is retried once with half the look-ahead,
then the backup is committed (the vehicle flies to the previous waypoint, a point of the collision-free route)
and the window is planned again from there; when that fails too, or the time is up, the answer is None.  This
does not prove the next window feasible (the planner's goal is a point, not a loiter circle, so a fixed-wing at
the waypoint must still fly on); what it guarantees is that nothing committed is unsafe, and that one failure
costs a step back along a safe path rather than the plan.  The route is collision-free with the margin, so the
waypoints are outside every grown piece and the next window usually has the route itself to follow.

**Progress** on stderr through ``progress.say(..., force=True)`` per window: ``horizon k of n: cost C, gap G``,
n re-estimated from the route's rest and the distance committed per window so far, C the cost committed plus
the window's uncommitted rest plus the cost per route metre so far times the route beyond the waypoint, G the
gap to ``lower_bound`` when one is given (else ``-``).  The returned plan's ``mip_gap`` is its gap to
``lower_bound`` (NaN without one: nothing is proved), status ``feasible``.

**Figures** (commit 859b413; ``nice python bench/horizon.py --seeds 3``; 12 cities per row: 20/50/100/200
obstacles × seeds 1–3, ``-fw``: ``aircraft = "mpuav"``; medians; cost ratio over the cities where both planned;
the first plan is ``box_plan`` with 15 s, its share of a 60 s plan; the table with ``solve.plan``'s final plan
is in docs/world.md)::

    group     receding s (max)   first s   first >= 11 s   first none   receding none   cost rh/first (range)
    1 km         0.43 (29.4*)      0.96          1               0             0          1.17 (1.05-2.06)
    3 km         0.19 (0.62)       1.12          3               0             0          1.25 (0.48-2.67)
    1 km fw      2.25 (7.25)       6.75          6               1             0          1.09 (0.29-2.90)
    3 km fw      0.24 (0.75)       6.60          6               1             0          1.02 (0.30-2.67)

(*: before ``FINAL_LIMIT_S``; 9.7 s with it.)
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Callable

import numpy as np

from mavplan.core.scenario import Scenario
from mavplan.core.trajectory import Trajectory, integrate
from mavplan.errors import InputError, MavplanError
from mavplan.plan import verify
from mavplan.plan.boxes import Progress
from mavplan.plan.bounds import forward_bounds, initial_state
from mavplan.plan.prism_bounds import box_plan
from mavplan.plan.prism_lazy import Grown
from mavplan.plan.visibility import shortest_path

GUIDE_SPACING_M = 50.0
"""Node spacing of the route's visibility graph (metres): a guide, not a reference length."""
ROUTE_SHARE = 0.5
"""The share of the receding plan's time its route may take (then the straight line guides the windows)."""
GUIDE_MAX_NODES = 3000
"""Nodes per search round of the route's graph (its spacing doubles above)."""
FLAT_ABOVE_M = 1.0
"""A route too steep for the vehicle is sought again below this far above the higher of the start and the goal
(metres): climbing over a roof may need more than a fixed-wing's climb rate (city-corner: 55 m in 95 m at
15 m/s, every window to it failed)."""
WINDOW_S = 30.0
"""Look-ahead of a window in seconds of flight at the current (or the needed) speed."""
WINDOW_SLACK = 1.5
"""A window's horizon is at most this × ``WINDOW_S``."""
COMMIT_SHARE = 0.5
"""Share of a window's steps to its waypoint that is committed (the execution horizon)."""
FINAL_SHARE = 1.5
"""The real goal is the window's goal once the route's rest is below this × the look-ahead."""
WINDOW_LIMIT_S = 4.0
"""Time limit of one window's solve (seconds), at most; less when the time left is short."""
FINAL_LIMIT_S = 8.0
"""Time limit of the goal's window (seconds) when it is not the whole problem (city-200-1km-s2: its restriction
had no plan at once and ``solve.plan`` took the 29 s left without one; the shorter window then took 0.05 s)."""
MIN_WINDOW_LIMIT_S = 0.3
"""Least time limit given to one window's solve (seconds)."""
WAYPOINT_CLEAR_M = 3.0
"""A waypoint is moved along the route until it is this far outside every grown piece's bounding box (metres)."""
WAYPOINT_RANGE = (0.5, 1.25)
"""The share of the look-ahead a waypoint may be moved to, nearest the full look-ahead first."""
REACH_PAD_M = 1.0
"""A window keeps the obstacles within this (metres) plus a_max·dt²/2 per axis of its reach box too: the box
holds the steps' reach; an arc between two steps, or a step of a profile that reaches V_max inside a step, gets
at most a_max·dt²/2 beyond it (the continuous-time reach is convex in t, so its extremes are at the steps)."""
AUTO_BOXES_SHARE = 0.5
"""Share of a window's time limit the restriction gets first when a window ``planner`` follows it."""


@dataclass(frozen=True)
class Route:
    """A polyline ``points_m`` (K, 3) ENU metres from the start to the goal; ``cum_m`` (K,) arc length at each."""

    points_m: np.ndarray
    cum_m: np.ndarray

    @classmethod
    def through(cls, points_m: np.ndarray) -> "Route":
        pts = np.asarray(points_m, float)
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        return cls(pts, np.concatenate([[0.0], np.cumsum(seg)]))

    @property
    def length_m(self) -> float:
        return float(self.cum_m[-1])

    def at(self, s_m: float) -> np.ndarray:
        """The point (3,) at arc length ``s_m`` (clipped to the route)."""
        s = min(max(s_m, 0.0), self.length_m)
        return np.array([np.interp(s, self.cum_m, self.points_m[:, i]) for i in range(3)])

    def project(self, p_m: np.ndarray) -> float:
        """The arc length (m) of the route's point nearest ``p_m`` (3,)."""
        a, b = self.points_m[:-1], self.points_m[1:]
        d = b - a
        ll = np.maximum(np.einsum("ij,ij->i", d, d), 1e-12)
        t = np.clip(np.einsum("ij,ij->i", np.asarray(p_m, float) - a, d) / ll, 0.0, 1.0)
        near = a + t[:, None] * d
        i = int(np.argmin(np.linalg.norm(near - p_m, axis=1)))
        return float(self.cum_m[i] + t[i] * math.sqrt(ll[i]))


def route(scenario: Scenario, deadline: float | None = None) -> Route | None:
    """The route guiding the windows (module docstring): the visibility graph's shortest path, or, when that
    climbs or sinks faster than the vehicle can (``_too_steep``), the one within the height band of the start and
    the goal (the ceiling lowered to ``FLAT_ABOVE_M`` above the higher) when there is one; None when the graph has
    no path at all."""
    start, goal = np.asarray(scenario.start_pos_m, float), np.asarray(scenario.goal_pos_m, float)
    pl = scenario.planner
    top = max(start[2], goal[2]) + FLAT_ABOVE_M
    flat = replace(scenario, planner=replace(pl, ceiling_z_m=top if pl.ceiling_z_m is None else min(pl.ceiling_z_m,
                                                                                                     top)))
    best = None
    for scn in (scenario, flat):
        try:
            path = shortest_path(scn, spacing_m=GUIDE_SPACING_M, max_nodes=GUIDE_MAX_NODES, deadline=deadline)
        except (InputError, TimeoutError):  # too many corners for the cap, or no time: the straight line (the
            return best or Route.through(np.vstack([start, goal]))  # windows go round what is on it)
        if path is None:
            return best
        best = Route.through(path.points_m)
        if not _too_steep(scenario, best):
            return best
    return best


def _too_steep(scenario: Scenario, guide: Route) -> bool:
    """True when a leg of ``guide`` climbs faster than ``vehicle.climb_rate_max_m_s`` or sinks faster than
    ``sink_rate_max_m_s`` flown at the start's horizontal speed (at least ``airspeed_min_m_s``)."""
    veh = scenario.vehicle
    if veh.climb_rate_max_m_s is None and veh.sink_rate_max_m_s is None:
        return False
    speed = max(float(np.hypot(*scenario.start_vel_m_s[:2])), veh.airspeed_min_m_s or 0.0, 1e-3)
    d = np.diff(guide.points_m, axis=0)
    rate = d[:, 2] * speed / np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-9)
    return bool((veh.climb_rate_max_m_s is not None and np.any(rate > veh.climb_rate_max_m_s)) or
                (veh.sink_rate_max_m_s is not None and np.any(-rate > veh.sink_rate_max_m_s)))


def waypoint(guide: Route, grown: Grown, from_m: float, step_m: float, steps: int) -> float:
    """The arc length (m) of the window's waypoint: ``from_m`` plus a whole number m of steps of ``step_m``
    (metres per step at the window's speed), m from ``WAYPOINT_RANGE`` × ``steps``, the nearest ``steps``
    first, the first that is ``WAYPOINT_CLEAR_M`` outside the bounding box of every grown piece (``grown``),
    else the clearest of them.  A whole number of steps: where the route runs along the velocity, flying on
    reaches the waypoint at a step, at no cost.  Clear: the route hugs the grown corners, and a waypoint there
    would make the window pass through a corner, or lie inside the box ``box_plan`` puts round a piece."""
    lo, hi = max(1, math.ceil(WAYPOINT_RANGE[0] * steps)), max(1, math.floor(WAYPOINT_RANGE[1] * steps))
    arcs = [from_m + m * step_m for m in sorted(range(lo, hi + 1), key=lambda m: abs(m - steps))]
    out = _outside(grown, np.array([guide.at(a) for a in arcs]))
    ok = np.nonzero(out >= WAYPOINT_CLEAR_M)[0]
    return arcs[int(ok[0]) if len(ok) else int(np.argmax(out))]


def _outside(grown: Grown, pts_m: np.ndarray) -> np.ndarray:
    """Per point (M, 3): how far (m) it is outside the nearest grown piece's bounding box (< 0: inside one)."""
    if not len(grown.keys):
        return np.full(len(pts_m), np.inf)
    return np.maximum(grown.lo[None] - pts_m[:, None], pts_m[:, None] - grown.hi[None]).max(axis=2).min(axis=1)


def window_scenario(scenario: Scenario, grown: Grown, pos_m: np.ndarray, vel_m_s: np.ndarray,
                    goal_m: np.ndarray, n_steps: int, name: str) -> Scenario:
    """The sub-scenario of one window: start (pos (3,), vel (3,)), goal (3,), ``n_steps`` of the scenario's dt,
    every box and solid whose grown bounding box (``grown``: ``Grown.of(scenario)``) meets its reach box."""
    pl = scenario.planner
    sub = replace(scenario, name=name, start_pos_m=tuple(map(float, pos_m)), start_vel_m_s=tuple(map(float, vel_m_s)),
                  goal_pos_m=tuple(map(float, goal_m)),
                  planner=replace(pl, horizon_s=n_steps * pl.dt_s, predict_initial_state=False))
    reach = forward_bounds(sub)
    pad = REACH_PAD_M + 0.5 * np.asarray(scenario.vehicle.a_max_m_s2, float) * pl.dt_s ** 2
    lo = np.min(reach.pos_lo_m, axis=0) - pad
    hi = np.max(reach.pos_hi_m, axis=0) + pad
    meets = np.all((grown.hi > lo) & (grown.lo < hi), axis=1)
    boxes = sorted({key[1] for key, m in zip(grown.keys, meets) if m and key[0] == "box"})
    solids = sorted({key[1] for key, m in zip(grown.keys, meets) if m and key[0] == "piece"})
    return replace(sub, obstacles=tuple(scenario.obstacles[b] for b in boxes),
                   solids=tuple(scenario.solids[s] for s in solids))


WindowPlanner = Callable[[Scenario, float], Trajectory]
"""A planner of one window: (sub-scenario, time limit s) → a plan, raising ``MavplanError`` when it has none;
e.g. ``lambda s, t: solve.plan(s, t, quiet=True)`` (passed in: this module is below ``solve`` and ``prisms``)."""


def solve_window(sub: Scenario, time_limit_s: float, planner: WindowPlanner | None = None,
                 boxes_first: bool = True) -> Trajectory | None:
    """A verified plan of the window ``sub`` within ``time_limit_s``, or None when it has none in time: the
    restriction ``box_plan`` (``boxes_first``; all the time without ``planner``, else ``AUTO_BOXES_SHARE`` of
    it), then, when it has no plan, ``planner`` with the time left."""
    t_end = time.monotonic() + time_limit_s
    traj = None
    if boxes_first or planner is None:
        traj = box_plan(sub, time_limit_s * (AUTO_BOXES_SHARE if planner is not None else 1.0))
    if traj is None and planner is not None and t_end - time.monotonic() > 0.05:
        try:
            traj = planner(sub, t_end - time.monotonic())
        except MavplanError:
            return None
    return traj if traj is not None and verify.verify(sub, traj).ok else None


@dataclass(frozen=True)
class _Window:
    """A solved window: its plan, its start step in the scenario, the arc length of its waypoint."""

    traj: Trajectory
    step: int
    route_s_m: float


def receding_plan(scenario: Scenario, time_limit_s: float, progress: Progress | None = None,
                  lower_bound: float | None = None, *, planner: WindowPlanner | None = None,
                  boxes_first: bool = True) -> Trajectory | None:
    """A verified plan of ``scenario`` from receding windows (module docstring), or None; ``progress`` prints
    ``horizon k of n: cost …, gap …`` per window; ``lower_bound`` (Σ|a|) is what the gap is measured to;
    ``planner`` and ``boxes_first``: how a window is planned (``solve_window``)."""
    t0 = time.monotonic()
    deadline = t0 + time_limit_s
    pl = scenario.planner
    n, dt = pl.n_steps, pl.dt_s
    guide = route(scenario, t0 + ROUTE_SHARE * time_limit_s)
    if guide is None:
        return None
    grown = Grown.of(scenario)
    p, v = initial_state(scenario)
    parts: list[np.ndarray] = []  # committed accelerations, (E_i, 3) each
    k, s_m, count = 0, 0.0, 0
    backup: _Window | None = None  # the last window, whose uncommitted rest is a safe continuation
    while k < n:
        rest_m = max(guide.length_m - s_m, 0.0)
        need = rest_m / max((n - k) * dt, 1e-9)
        speed = max(float(np.linalg.norm(v)), need, 1e-3)
        ahead = WINDOW_S * speed
        done = None
        for shrink in (1.0, 0.5):
            final = rest_m <= FINAL_SHARE * ahead * shrink
            m = max(1, round(WINDOW_S * shrink / dt))
            if final:
                goal_s, goal = guide.length_m, np.asarray(scenario.goal_pos_m, float)
            else:
                goal_s = waypoint(guide, grown, s_m, speed * dt, m)
                goal = guide.at(goal_s)
            steps = n - k if final else min(n - k, max(1, math.ceil((goal_s - s_m) / max(need, 1e-3) / dt)),
                                            math.ceil(WINDOW_SLACK * WINDOW_S * shrink / dt))
            if final and shrink < 1.0:
                break  # the goal's window again: it had its time
            left = deadline - time.monotonic()
            windows_left = max(1, math.ceil(rest_m / max(COMMIT_SHARE * ahead, 1e-3)))
            if final:  # the last window: the time left (at most FINAL_LIMIT_S after the first window), half of
                limit = left * (0.5 if rest_m > FINAL_SHARE * ahead * 0.5 else 1.0)  # it when a shorter one can follow
                limit = limit if k == 0 else min(limit, FINAL_LIMIT_S)
            else:
                limit = min(WINDOW_LIMIT_S, max(MIN_WINDOW_LIMIT_S, left / (windows_left + 1)), left)
            if limit <= 0:
                return None
            sub = window_scenario(scenario, grown, p, v, goal, steps, f"{scenario.name} window {count + 1}")
            traj = solve_window(sub, limit, planner, boxes_first)
            if traj is not None:
                done = _Window(traj, k, goal_s)
                break
        if done is None:
            if backup is None:
                return None
            tail = backup.traj.acc_m_s2[k - backup.step:backup.traj.arrival_step]
            if not len(tail):
                return None
            parts.append(tail)  # fly the previous window to its waypoint: verified, so safe
            k = backup.step + backup.traj.arrival_step
            p, v = backup.traj.pos_m[backup.traj.arrival_step], backup.traj.vel_m_s[backup.traj.arrival_step]
            s_m, backup = max(s_m, backup.route_s_m), None
            continue
        count += 1
        tr = done.traj
        commit = tr.n_steps if final else max(1, round(COMMIT_SHARE * tr.arrival_step))
        so_far = float(sum(np.sum(np.abs(a)) for a in parts))
        parts.append(tr.acc_m_s2[:commit])
        k += commit
        p, v = tr.pos_m[commit], tr.vel_m_s[commit]
        s_m = max(s_m, guide.project(p)) if not final else guide.length_m
        _report(progress, count, guide, s_m, done, so_far, lower_bound, final)
        if final:
            arrival = done.step + tr.arrival_step
            break
        backup = done
    else:
        return None  # every step committed before the goal's window
    acc = np.vstack(parts)
    pos, vel = integrate(*initial_state(scenario), acc, dt)
    cost = float(np.sum(np.abs(acc)))
    gap = float("nan") if lower_bound is None else _gap(cost, lower_bound)
    traj = Trajectory(dt * np.arange(n + 1), pos, vel, acc, int(arrival), dt, cost, gap,
                      time.monotonic() - t0, "feasible")
    return traj if acc.shape[0] == n and verify.verify(scenario, traj).ok else None


def _gap(cost: float, bound: float) -> float:
    """The relative gap of ``cost`` to ``bound`` (0 for a zero cost), as the planner states it."""
    return max(0.0, (cost - bound) / cost) if cost > 1e-9 else 0.0


def _report(progress: Progress | None, count: int, guide: Route, s_m: float, win: _Window, so_far: float,
            lower_bound: float | None, final: bool) -> None:
    """``horizon k of n: cost C, gap G`` (module docstring) for window ``count`` (``so_far``: Σ|a| committed
    before it; ``s_m``: the route's arc length reached after its commit)."""
    if progress is None:
        return
    window_cost = win.traj.objective
    per_m = (so_far + window_cost) / max(win.route_s_m, 1.0)
    est = so_far + window_cost + per_m * max(guide.length_m - win.route_s_m, 0.0)
    per_window = s_m / count
    total = count if final else count + max(1, math.ceil((guide.length_m - s_m) / max(per_window, 1e-3)))
    gap = "-" if lower_bound is None else f"{_gap(est, lower_bound):.2%}"
    progress.say(f"horizon {count} of {total}: cost {est:.4f}, gap {gap}", force=True)
