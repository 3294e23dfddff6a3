"""A plan inside an along-track acceleration limit, near a plan of the problem without it (sequential LPs).

The exact search of ``mavplan.plan.search`` over the heading sectors of every step proves slowly when the
along-track limit binds through a long turn.  ``polish`` takes instead a plan of the problem *without* the limit
(which the search proves quickly, and whose lower bound is a lower bound of the problem with it) and solves the
x/y LP again with every step's heading kept within ``HALF_RAD`` of the heading it had (a corridor), the
accelerations within the along-track rows of that corridor (``mavplan.plan.envelope.along_rows``: never beyond
either limit), the minimum speed as u·v ≥ r along that heading, the inner polygons, the arrival step and the
box faces the plan was beyond; z keeps its profile.  The headings are moved to the new solution's and the LP
solved again until its cost stops falling.  The result is a plan of the stated envelope, not a proof: its gap is
to the bound proved without the limit.

``search`` is the search the planner calls: without an along-track limit it is ``mavplan.plan.search.search``;
with one, the problem without the limit is searched first (``CORRIDOR_SHARE`` of the time), its plan polished
(until ``CORRIDOR_END``), and when no corridor LP has a solution the exact sector search gets the time left.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import highspy
import numpy as np

from mavplan.core.scenario import Scenario
from mavplan.plan import envelope as env
from mavplan.plan import search as branch
from mavplan.plan.bounds import StepBounds, box_bounds, forward_bounds, initial_state, segment_face
from mavplan.plan.layout import FACES, AxesLayout, Rows
from mavplan.plan.model import dynamics_rows, new_highs
from mavplan.plan.verify import along_track_m_s2

HALF_RADS = (math.radians(8.0), math.radians(15.0))
"""Half-widths of the heading corridor tried in turn (narrower: less of the along-track budget given away)."""
ROUNDS = 6
"""At most this many LPs in the narrow corridor at the end."""
STAGES = 8
"""First step (1/STAGES of the way) of the homotopy from the given plan's along-track accelerations to the
vehicle's limits; a step that leaves no solution is halved, down to ``MIN_STAGE``."""
MIN_STAGE = 1.0 / 32


def along_ok(scenario: Scenario, acc: np.ndarray) -> bool:
    """True when the plan of accelerations (N, 3) keeps d|v_xy|/dt within the vehicle's along-track limits."""
    veh = scenario.vehicle
    _, vel = integrate(scenario, acc)
    along = along_track_m_s2(vel, acc)
    return ((veh.accel_max_m_s2 is None or float(np.max(along)) <= veh.accel_max_m_s2 * (1 + 1e-6))
            and (veh.decel_max_m_s2 is None or float(-np.min(along)) <= veh.decel_max_m_s2 * (1 + 1e-6)))


def integrate(scenario: Scenario, acc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(pos (N+1, 3), vel (N+1, 3)) of accelerations ``acc`` (N, 3) from the initial state (eq. 14)."""
    dt = scenario.planner.dt_s
    p, v = initial_state(scenario)
    pos, vel = [np.asarray(p, float)], [np.asarray(v, float)]
    for a in acc:
        pos.append(pos[-1] + dt * vel[-1] + 0.5 * dt * dt * a)
        vel.append(vel[-1] + dt * a)
    return np.array(pos), np.array(vel)


def _face_bounds(scenario: Scenario, pos: np.ndarray, base: StepBounds, K: int,
                 segments: frozenset[tuple[int, int]]) -> tuple[np.ndarray, np.ndarray]:
    """x/y position bounds (N+1, 2): the base bounds, the goal at step K, and for every step and box the face
    the plan ``pos`` (N+1, 3) is furthest beyond (its x or y face; a z face needs nothing, z is kept)."""
    lo, hi = base.pos_lo_m[:, :2].copy(), base.pos_hi_m[:, :2].copy()
    lo[K] = hi[K] = np.asarray(scenario.goal_pos_m, float)[:2]

    def bound(steps: tuple[int, ...], faces: list[tuple[int, float]]) -> None:
        s = max(range(6), key=lambda s: min(FACES[s][1] * (pos[k, FACES[s][0]] - faces[s][1]) for k in steps))
        i, sg = FACES[s]
        if i < 2:
            for k in steps:
                if sg > 0:
                    lo[k, i] = max(lo[k, i], faces[s][1])
                else:
                    hi[k, i] = min(hi[k, i], faces[s][1])

    for b, box in enumerate(scenario.inflated_obstacles):
        faces = [(s, box.max_m[i] if sg > 0 else box.min_m[i]) for s, (i, sg) in enumerate(FACES)]
        for k in range(pos.shape[0]):
            bound((k,), faces)
    for k, b in sorted(segments):
        if k + 1 < pos.shape[0]:
            bound((k, k + 1), [(s, segment_face(scenario, b, s)) for s in range(6)])
    return lo, hi


def _solve(scenario: Scenario, lim: env.Limits, base: StepBounds, lo: np.ndarray, hi: np.ndarray,
           heading: np.ndarray, half: float) -> tuple[float, np.ndarray, np.ndarray] | None:
    """The x/y LP in the corridor of ``heading`` (N+1,) rad: (cost, vel (N+1, 2), acc (N, 2)) or None."""
    n, dt = scenario.planner.n_steps, scenario.planner.dt_s
    lay = AxesLayout(n, (0, 1))
    col_lo, col_hi = np.zeros(lay.n_cols), np.zeros(lay.n_cols)
    for i in (0, 1):
        for k in range(n + 1):
            col_lo[lay.pos(k, i)], col_hi[lay.pos(k, i)] = lo[k, i], max(hi[k, i], lo[k, i])
            col_lo[lay.vel(k, i)], col_hi[lay.vel(k, i)] = base.vel_lo_m_s[k, i], base.vel_hi_m_s[k, i]
        for k in range(n):
            col_hi[lay.acc_pos(k, i)] = col_hi[lay.acc_neg(k, i)] = lim.acc_max_m_s2[i]
    cost = np.zeros(lay.n_cols)
    for i in (0, 1):
        for k in range(n):
            cost[lay.acc_pos(k, i)] = cost[lay.acc_neg(k, i)] = 1.0
    rows = Rows()
    dynamics_rows(lay, rows, (0, 1), n, dt)
    env.all_polygon_rows(lim, lay, rows, n)
    env.along_rows(lim, lay, rows, 0, float(heading[0]), 0.0)
    for k in range(1, n + 1):
        th = float(heading[k])
        u = (math.cos(th), math.sin(th))
        cx, cy = lay.vel(k, 0), lay.vel(k, 1)
        rows.add([cx, cy], [u[0], u[1]], lim.sector_radius_m_s, math.inf)
        rows.add([cx, cy], [-math.sin(th - half), math.cos(th - half)], 0.0, math.inf)
        rows.add([cx, cy], [math.sin(th + half), -math.cos(th + half)], 0.0, math.inf)
        for kk in (k - 1, k):
            if kk < n:
                env.along_rows(lim, lay, rows, kk, th, half)
    h = new_highs()
    h.setOptionValue("threads", 1)
    col_lo[col_lo < -1e29], col_hi[col_hi > 1e29] = -math.inf, math.inf
    h.addVars(lay.n_cols, col_lo, col_hi)
    h.changeColsCost(lay.n_cols, np.arange(lay.n_cols, dtype=np.int32), cost)
    starts, idx, val = rows.csr_parts()
    h.addRows(len(rows), np.asarray(rows.lo, float), np.asarray(rows.hi, float), len(idx), starts, idx, val)
    h.run()
    if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
        return None
    x = np.asarray(h.getSolution().col_value, float)
    vel = np.stack([lay.unpack(x, i)[1] for i in (0, 1)], axis=1)
    acc = np.stack([lay.unpack(x, i)[2] for i in (0, 1)], axis=1)
    return float(h.getInfo().objective_function_value), vel, acc


def polish(scenario: Scenario, acc: np.ndarray, K: int, base: StepBounds, deadline: float,
           segments: frozenset[tuple[int, int]] = frozenset()) -> np.ndarray | None:
    """Accelerations (N, 3) of a plan inside the along-track limit near the plan ``acc`` (N, 3) arriving at step
    ``K`` (its z profile kept), or None when a corridor LP has no solution before ``deadline``.

    A homotopy: the along-track limits start where the given plan is (plus what the corridor rows give away)
    and move to the vehicle's in ``STAGES`` steps, each LP in the corridor of the previous solution's headings;
    at the vehicle's limits the corridor narrows to ``HALF_RADS[0]`` while the cost falls."""
    lim = env.limits(scenario)
    pos, vel = integrate(scenario, acc)
    lo, hi = _face_bounds(scenario, pos, base, K, segments)
    heading = np.arctan2(vel[:, 1], vel[:, 0])
    ah = float(np.max(np.hypot(acc[:, 0], acc[:, 1]), initial=0.0))
    along = np.concatenate([[0.0], [float(np.dot(vel[k, :2], acc[k, :2]) / max(np.hypot(*vel[k, :2]), 1e-9))
                                    for k in range(acc.shape[0])]])
    wide = HALF_RADS[-1]
    a_end, d_end = lim.along_accel_max_m_s2, lim.along_decel_max_m_s2
    a0 = max(float(np.max(along)), 0.0, a_end or 0.0) + math.sin(wide) * ah + 0.05
    d0 = max(float(-np.min(along)), 0.0, d_end or 0.0) + math.sin(wide) * ah + 0.05
    best, f, step = None, 0.0, 1.0 / STAGES
    while best is None or f < 1.0:
        f_try = 0.0 if best is None else min(1.0, f + step)
        stage_lim = replace(lim, along_accel_max_m_s2=None if a_end is None else a0 + f_try * (a_end - a0),
                            along_decel_max_m_s2=None if d_end is None else d0 + f_try * (d_end - d0))
        r = None
        for half in reversed(HALF_RADS):
            if time.monotonic() > deadline:
                return None
            r = _solve(scenario, stage_lim, base, lo, hi, heading, half)
            if r is not None:
                break
        if r is None:
            if best is None or step < MIN_STAGE:
                return None
            step /= 2.0  # too far at once: a smaller step from the last solution
            continue
        best, f, step = r, f_try, step * 1.5
        heading = np.arctan2(r[1][:, 1], r[1][:, 0])
    for _ in range(ROUNDS):  # at the vehicle's limits: the narrow corridor while the cost falls
        if time.monotonic() > deadline:
            break
        r = _solve(scenario, lim, base, lo, hi, heading, HALF_RADS[0])
        if r is None or r[0] >= best[0] * (1 - 1e-4):
            break
        best = r
        heading = np.arctan2(r[1][:, 1], r[1][:, 0])
    out = np.array(acc, float)
    out[:, :2] = best[2]
    return out


CORRIDOR_SHARE = 0.25
"""With an along-track limit, the share of the time the search without it may use before the corridor LPs ..."""
CORRIDOR_END = 0.7
"""... and the share of the time after which the corridor LPs stop (the sector search gets the rest)."""
CORRIDOR_ARRIVALS = 4
"""Arrival steps the corridor LPs try: the plan's without the limit, then steps nearer the one its path length
takes at the start speed (a plan that cannot brake arrives sooner)."""


def search(scenario: Scenario, steps: tuple[int, ...], time_limit_s: float, **kw) -> branch.SearchResult:  # noqa: ANN003
    """``mavplan.plan.search.search`` (same arguments), with the corridor LPs first under an along-track limit.
    A corridor plan comes with the lower bound proved without the limit (a relaxation: the gap is honest)."""
    if not env.limits(scenario).along:
        return branch.search(scenario, steps, time_limit_s, **kw)
    t0 = time.monotonic()
    segments = kw.get("segments", frozenset())
    free_sc = replace(scenario, vehicle=replace(scenario.vehicle, accel_max_m_s2=None, decel_max_m_s2=None))
    free = branch.search(free_sc, steps, CORRIDOR_SHARE * time_limit_s, **kw)
    best = None
    if free.acc is not None and along_ok(scenario, free.acc):
        best = (int(free.arrival_step), free.acc)  # the limit does not bind
    base = forward_bounds(scenario).intersect(box_bounds(scenario))
    boxes_lohi = [(np.asarray(bx.min_m, float), np.asarray(bx.max_m, float)) for bx in scenario.inflated_obstacles]
    stop = t0 + CORRIDOR_END * time_limit_s
    for K, acc0 in [] if best else _arrivals(scenario, free, steps, stop, free_sc, kw):
        acc = polish(scenario, acc0, K, base, stop, segments)
        if acc is None:
            continue
        pos, vel = integrate(scenario, acc)
        if branch._violation(free_sc, boxes_lohi, pos, segments, env.limits(free_sc), vel, acc) is None:
            best = (K, acc)
            break
    if best is not None:
        cost = float(np.sum(np.abs(best[1])))
        if kw.get("progress") is not None:
            kw["progress"].say(f"plan inside the along-track limit {cost:.4f} (arrival step {best[0]})", force=True)
        return branch.SearchResult(best[1], best[0], cost, free.lower_bound, free.proven, free.nodes,
                                   time.monotonic() - t0, time.monotonic() - t0)
    if free.proven and free.acc is None:
        return free  # infeasible without the limit: infeasible with it
    rest = branch.search(scenario, steps, max(time_limit_s - (time.monotonic() - t0), 0.0), **kw)
    return replace(rest, time_s=time.monotonic() - t0, nodes=rest.nodes + free.nodes,
                   lower_bound=max(rest.lower_bound, free.lower_bound))  # both bound the problem


def _arrivals(scenario: Scenario, free: branch.SearchResult, steps: tuple[int, ...], deadline: float,
              free_sc: Scenario, kw: dict):  # noqa: ANN202 - yields (K, acc (N, 3))
    """Plans without the along-track limit to start the corridor LPs from: the search's own, then the best
    plans arriving at other steps (each searched alone, at most 0.5 s each, within the time left)."""
    if free.acc is None:
        return
    yield int(free.arrival_step), free.acc
    pos, vel = integrate(scenario, free.acc)
    k0 = int(free.arrival_step)
    length = float(np.sum(np.hypot(*np.diff(pos[:k0 + 1, :2], axis=0).T)))
    k_est = round(length / max(float(np.hypot(*vel[0, :2])), 1e-6) / scenario.planner.dt_s)
    tried = {k0}
    for f in np.linspace(0.0, 1.0, CORRIDOR_ARRIVALS)[1:]:
        K = min(steps, key=lambda k: abs(k - (k0 + f * (k_est - k0))))
        if K in tried or time.monotonic() > deadline:
            continue
        tried.add(K)
        alone = branch.search(free_sc, (K,), max(0.0, min(0.5, deadline - time.monotonic())), **kw)
        if alone.acc is not None:
            yield K, alone.acc
