"""A plan inside an along-track acceleration limit, near a plan of the problem without it (sequential LPs).

The exact search of ``mavplan.plan.search`` over the heading sectors of every step proves slowly when the
along-track limit binds through a long turn.  ``polish`` takes instead a plan without the per-step limit and
solves the x/y LP again with every step's heading kept within a half-width θ of the heading it had (a corridor),
the accelerations within the along-track rows of that corridor (``mavplan.plan.envelope.along_rows``: never beyond
either limit; they give away |n·a|·sin θ), the minimum speed as u_j·v ≥ r for the sector centre u_j nearest
that heading (so v stays outside the model's sector polygon), with a speed-dependent sink limit that sector's
sink row (z is kept, so it asks u_j·v for speed enough for the planned sink), the inner polygons, the arrival step and the box
faces the plan was beyond; z keeps its profile.  A homotopy moves the along-track limits from the plan's own to
the vehicle's, then the corridor narrows (8° to 1°) while the cost falls.  The result keeps the limit exactly
(d|v_xy|/dt at both ends of every step), but it is not a proof.

``search`` is the search the planner calls: without an along-track limit it is ``mavplan.plan.search.search``;
with one, the problem without the limit is searched first (``FREE_SHARE`` of the time: its lower bound bounds
every plan that keeps the minimum-speed polygon, with or without the limit), then ``_Scan`` polishes plans
arriving at several steps and keeps the cheapest, with that bound; when no corridor LP has a solution the exact
sector search gets the time left.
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
from mavplan.plan.loose import loose
from mavplan.plan.model import dynamics_rows, new_highs
from mavplan.plan.verify import along_track_m_s2

HALF_RADS = (math.radians(8.0), math.radians(15.0))
"""Half-widths of the heading corridor of the homotopy, the wide one tried first."""
NARROW_RADS = tuple(math.radians(d) for d in (8.0, 4.0, 2.0, 1.0))
"""Half-widths of the corridor at the vehicle's limits, in turn (narrower: less of the along-track budget given
away, |n·a|·sin θ: 0.20 m/s² at 4°, 0.05 at 1° for a 2.83 m/s² turn) ..."""
ROUNDS = 6
"""... each for at most this many LPs while the cost falls."""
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


class _CorridorLP:
    """The x/y LP of ``polish`` for one plan's box faces and arrival (position bounds ``lo``, ``hi`` (N+1, 2)): the
    dynamics loaded once, the polygon rows as cuts (added when a solution breaks one, and kept), the corridor's
    rows replaced at each ``solve``, which HiGHS starts from the basis of the last one."""

    def __init__(self, scenario: Scenario, lim: env.Limits, base: StepBounds, lo: np.ndarray, hi: np.ndarray,
                 vel_z_m_s: np.ndarray) -> None:
        n = self.n = scenario.planner.n_steps
        lay = self.lay = AxesLayout(n, (0, 1))
        col_lo, col_hi = np.zeros(lay.n_cols), np.zeros(lay.n_cols)
        cost = np.zeros(lay.n_cols)
        for i in (0, 1):
            for k in range(n + 1):
                col_lo[lay.pos(k, i)], col_hi[lay.pos(k, i)] = lo[k, i], max(hi[k, i], lo[k, i])
                col_lo[lay.vel(k, i)], col_hi[lay.vel(k, i)] = base.vel_lo_m_s[k, i], base.vel_hi_m_s[k, i]
            for k in range(n):
                col_hi[lay.acc_pos(k, i)] = col_hi[lay.acc_neg(k, i)] = lim.acc_max_m_s2[i]
                cost[lay.acc_pos(k, i)] = cost[lay.acc_neg(k, i)] = 1.0
        rows = Rows()
        dynamics_rows(lay, rows, (0, 1), n, scenario.planner.dt_s)
        h = self.h = new_highs()
        h.setOptionValue("threads", 1)
        col_lo[col_lo < -1e29], col_hi[col_hi > 1e29] = -math.inf, math.inf
        h.addVars(lay.n_cols, col_lo, col_hi)
        h.changeColsCost(lay.n_cols, np.arange(lay.n_cols, dtype=np.int32), cost)
        self._add(rows)
        self.n_base = h.getNumRow()
        self.r = lim.sector_radius_m_s
        self.lim = lim
        self.vel_z = vel_z_m_s  # (N+1,) the kept z profile's vertical speeds (the sink rows bound u_j·v by them)
        self.polygons: set[tuple[str, int, int]] = set()  # polygon rows loaded (as cuts: those a solution broke)

    def _add(self, rows: Rows) -> None:
        starts, idx, val = rows.csr_parts()
        self.h.addRows(len(rows), np.asarray(rows.lo, float), np.asarray(rows.hi, float), len(idx), starts, idx, val)

    def solve(self, lim: env.Limits, heading: np.ndarray, half: float) -> tuple[float, np.ndarray, np.ndarray] | None:
        """The LP in the corridor of ``heading`` (N+1,) rad and half-width ``half`` with the along-track limits of
        ``lim``: (cost, vel (N+1, 2), acc (N, 2)) or None."""
        n, lay, h = self.n, self.lay, self.h
        extra = h.getNumRow() - self.n_base
        if extra:
            h.deleteRows(extra, np.arange(self.n_base, self.n_base + extra, dtype=np.int32))
        rows = Rows()
        env.along_rows(lim, lay, rows, 0, float(heading[0]), 0.0)
        lo, hi = env.along_range(lim)
        step = 2.0 * math.pi / env.SECTORS
        for k in range(1, n + 1):
            th = float(heading[k])
            tc = step * round(th / step)  # the nearest sector centre (``env.sector_of``)
            cx, cy = lay.vel(k, 0), lay.vel(k, 1)  # u_j·v ≥ r, u_j a sector centre: v outside the sector polygon
            rows.add([cx, cy], [math.cos(tc), math.sin(tc)], self.r, math.inf)
            if lim.sink_coupled:  # the sink row of that sector with v_z kept: c·u_j·v ≥ c·V_min − s_lo − v_z
                (_, sx, sy), sink_lo = env.sink_row_parts(lim, tc)
                rows.add([cx, cy], [sx, sy], sink_lo - float(self.vel_z[k]), math.inf)
            env.cone_rows(lay, rows, k, th, half)
            ws = env.along_directions(th, half).tolist()
            for kk in (k - 1, k):  # as ``env.along_rows(lim, lay, rows, kk, th, half)``
                if kk < n:
                    cols = [lay.acc_pos(kk, 0), lay.acc_neg(kk, 0), lay.acc_pos(kk, 1), lay.acc_neg(kk, 1)]
                    for wx, wy in ws:
                        rows.add(cols, [wx, -wx, wy, -wy], lo, hi)
        self._add(rows)
        while True:
            h.run()
            if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
                h.clearSolver()  # an infeasible LP's basis is a poor start for the next
                return None
            x = np.asarray(h.getSolution().col_value, float)
            vel = np.stack([lay.unpack(x, i)[1] for i in (0, 1)], axis=1)
            acc = np.stack([lay.unpack(x, i)[2] for i in (0, 1)], axis=1)
            cuts = [c for c in env.polygon_violations(self.lim, vel, acc) if c not in self.polygons]
            if not cuts:
                break
            h.deleteRows(len(rows), np.arange(self.n_base, self.n_base + len(rows), dtype=np.int32))
            poly = Rows()
            env.polygon_rows(self.lim, lay, poly, cuts)
            self._add(poly)
            self.polygons.update(cuts)
            self.n_base = h.getNumRow()
            self._add(rows)
        return float(h.getInfo().objective_function_value), vel, acc


def polish(scenario: Scenario, acc: np.ndarray, K: int, base: StepBounds, deadline: float,
           segments: frozenset[tuple[int, int]] = frozenset()) -> np.ndarray | None:
    """Accelerations (N, 3) of a plan inside the along-track limit near the plan ``acc`` (N, 3) arriving at step
    ``K`` (its z profile kept), or None when a corridor LP has no solution before ``deadline``.

    A homotopy: the along-track limits start where the given plan is (plus what the corridor rows give away)
    and move to the vehicle's in ``STAGES`` steps, each LP in the corridor of the previous solution's headings;
    at the vehicle's limits the corridor narrows (``NARROW_RADS``) while the cost falls."""
    lim = env.limits(scenario)
    pos, vel = integrate(scenario, acc)
    lo, hi = _face_bounds(scenario, pos, base, K, segments)
    lp = _CorridorLP(scenario, lim, base, lo, hi, vel[:, 2])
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
            r = lp.solve(stage_lim, heading, half)
            if r is not None:
                break
        if r is None:
            if best is None or step < MIN_STAGE:
                return None
            step /= 2.0  # too far at once: a smaller step from the last solution
            continue
        best, f, step = r, f_try, step * 1.5
        heading = np.arctan2(r[1][:, 1], r[1][:, 0])
    for half in NARROW_RADS:  # at the vehicle's limits: narrower corridors while the cost falls
        for _ in range(ROUNDS):
            if time.monotonic() > deadline:
                break
            r = lp.solve(lim, heading, half)
            if r is None or r[0] >= best[0] * (1 - 1e-4):
                break
            best = r
            heading = np.arctan2(r[1][:, 1], r[1][:, 0])
    out = np.array(acc, float)
    out[:, :2] = best[2]
    return out


FREE_SHARE = 0.45
"""With an along-track limit, the share of the time the search without it may use (its lower bound bounds the
problem with the limit, its plan and arrival step start the scan) ..."""
SCAN_END, SCAN_END_NO_PLAN = 0.92, 0.7
"""... the shares of the time after which the scan over arrival steps stops (while it has no plan: the second,
after which the exact sector search gets the rest)."""
SCAN_STRIDE = 8
"""First stride (steps) of the scan over arrival steps around the best one so far; halved when neither
neighbour at that stride is cheaper."""
ALONE_S, POLISH_S = 0.4, 1.2
"""Each arrival step's own search (a relaxation) runs at most the first long, each polish of a plan the second (a
homotopy that needs longer rarely ends cheap)."""
LOOSE_S = 5.0  # the longest search of ``plan.loose`` for the scan's first plan when the sector search has none

SINK_RELAXED_SHARE = 0.6
"""With a speed-dependent sink limit, the share of the time the relaxation without the line may use first ..."""
SINK_SHARE = 0.8
"""... then the share of the time left its restriction to the line's least value may use
(``sink_restricted`` at airspeed_min: paper-2-fw with obstacle-1's margin at 10.5 m had a plan within 0.7 % in
9.6 s of 15; restricted to the start's speed 16.2 m/s none in 15 s, and the search of the line without a plan to
start from none in 60 s; at 0.6 paper-2-fw had no plan in 10 s at load 3-5) ..."""
SINK_SHARE_NO_ALONG = 0.3
"""... or without an along-track limit (no corridor scan: the search's dives find a plan early), this share."""


def sink_restricted(scenario: Scenario, speed_m_s: float) -> Scenario:
    """``scenario`` restricted to horizontal speeds ≥ ``speed_m_s`` (≥ airspeed_min) and the constant sink limit
    s(``speed_m_s``) of its speed-dependent line: every plan of it keeps the line (the sector rows put u_j·v above
    ``speed_m_s``, so the line's row at u_j·v allows at least s(``speed_m_s``)), and it is searched without the
    coupling of z to x/y: a quick first plan, whose cost bounds the problem from above."""
    veh = scenario.vehicle
    return replace(scenario, vehicle=replace(veh, airspeed_min_m_s=speed_m_s, sink_rate_at_airspeed_min_m_s=None,
                                             sink_rate_max_m_s=veh.sink_limit_m_s(speed_m_s)))


def search(scenario: Scenario, steps: tuple[int, ...], time_limit_s: float, **kw) -> branch.SearchResult:  # noqa: ANN003
    """``mavplan.plan.search.search`` (same arguments), with the corridor LPs first under an along-track limit.
    A corridor plan comes with the lower bound proved without the limit (a relaxation: the gap is honest).
    With a speed-dependent sink limit, its restriction to the line's least value (``sink_restricted`` at
    airspeed_min) is searched first, for ``SINK_SHARE`` of the time (``SINK_SHARE_NO_ALONG`` without an along-track
    limit); its plan starts the search of the model (under
    an along-track limit: of the model without it, a relaxation, for a cheaper plan that keeps the limit anyway
    and for the bound), whose own bound is the one returned (the restriction's is not one of the model)."""
    if env.limits(scenario).sink_coupled and "incumbent" not in kw:
        return _sink_search(scenario, steps, time_limit_s, **kw)
    if not env.limits(scenario).along:
        return branch.search(scenario, steps, time_limit_s, **kw)
    t0 = time.monotonic()
    free_sc = replace(scenario, vehicle=replace(scenario.vehicle, accel_max_m_s2=None, decel_max_m_s2=None))
    free = branch.search(free_sc, steps, FREE_SHARE * time_limit_s, **kw)
    if free.acc is not None and along_ok(scenario, free.acc):  # the limit does not bind
        return replace(free, time_s=time.monotonic() - t0)
    if free.proven and free.acc is None:
        return free  # infeasible without the limit: infeasible with it
    no_plan_end = SCAN_END if free.acc is None else SCAN_END_NO_PLAN   # the scan is then the only way to a plan
    scan = _Scan(scenario, free_sc, steps, kw, t0 + no_plan_end * time_limit_s, t0 + SCAN_END * time_limit_s)
    best = scan.run(free)
    if best is not None:
        cost, K, acc = best
        if kw.get("progress") is not None:
            kw["progress"].say(f"plan inside the along-track limit {cost:.4f} (arrival step {K}, "
                               f"{len(scan.tried)} arrival steps tried)", force=True)
        return branch.SearchResult(acc, K, cost, min(free.lower_bound, cost), free.proven, free.nodes + scan.nodes,
                                   time.monotonic() - t0, time.monotonic() - t0)
    rest = branch.search(scenario, steps, max(time_limit_s - (time.monotonic() - t0), 0.0), **kw)
    return replace(rest, time_s=time.monotonic() - t0, nodes=rest.nodes + free.nodes + scan.nodes,
                   lower_bound=max(rest.lower_bound, free.lower_bound))  # both bound the problem


def sink_ok(scenario: Scenario, acc: np.ndarray) -> bool:
    """True when the plan of accelerations (N, 3) sinks at no step faster than the vehicle's line allows at that
    step's horizontal speed (``Vehicle.sink_limit_m_s``)."""
    _, vel = integrate(scenario, acc)
    veh = scenario.vehicle
    return all(-float(v[2]) <= veh.sink_limit_m_s(float(np.hypot(v[0], v[1]))) * (1 + 1e-6) + 1e-9 for v in vel[1:])


def _sink_search(scenario: Scenario, steps: tuple[int, ...], time_limit_s: float, **kw) -> branch.SearchResult:  # noqa: ANN003
    """``search`` with a speed-dependent sink limit: first the relaxation without the line (the constant top
    sink_rate_max): when its plan keeps the line it solves the problem, with its bound (the line does not bind:
    paper-1-fw / paper-2-fw sink at most 0.36 m/s); else the restriction, then the model from its plan, the
    relaxation's bound kept (it bounds the problem)."""
    t0 = time.monotonic()
    loose_sc = replace(scenario, vehicle=replace(scenario.vehicle, sink_rate_at_airspeed_min_m_s=None))
    loose = search(loose_sc, steps, SINK_RELAXED_SHARE * time_limit_s, **kw)
    if loose.acc is not None and sink_ok(scenario, loose.acc):
        left = time_limit_s - (time.monotonic() - t0)
        if loose.proven or left <= 0:
            return replace(loose, time_s=time.monotonic() - t0)
        more = search(loose_sc, steps, left, **{**kw, "incumbent": (loose.acc, int(loose.arrival_step))})
        best = more if more.acc is not None and more.objective < loose.objective and sink_ok(scenario, more.acc) \
            else loose
        proven = more.proven and (best is more or more.objective >= loose.objective * (1 - 1e-9))
        return replace(best, lower_bound=max(loose.lower_bound, more.lower_bound), proven=proven,
                       nodes=loose.nodes + more.nodes, time_s=time.monotonic() - t0)
    if loose.proven and loose.acc is None:
        return loose  # infeasible without the line: infeasible with it
    rest = _sink_restricted_search(scenario, steps, max(time_limit_s - (time.monotonic() - t0), 0.0), **kw)
    return replace(rest, time_s=time.monotonic() - t0, nodes=rest.nodes + loose.nodes,
                   lower_bound=max(rest.lower_bound, loose.lower_bound))  # both bound the problem


def _sink_restricted_search(scenario: Scenario, steps: tuple[int, ...], time_limit_s: float,
                            **kw) -> branch.SearchResult:  # noqa: ANN003
    """The restriction to the line's least value first, then the model from its plan."""
    t0 = time.monotonic()
    share = SINK_SHARE if env.limits(scenario).along else SINK_SHARE_NO_ALONG
    first = search(sink_restricted(scenario, float(scenario.vehicle.airspeed_min_m_s)), steps,
                   share * time_limit_s, **kw)
    left = max(time_limit_s - (time.monotonic() - t0), 0.0)
    if first.acc is None:
        return search(scenario, steps, left, incumbent=None, **kw)
    start = (first.acc, int(first.arrival_step))
    if not env.limits(scenario).along:
        rest = branch.search(scenario, steps, left, incumbent=start, **kw)
    else:
        free_sc = replace(scenario, vehicle=replace(scenario.vehicle, accel_max_m_s2=None, decel_max_m_s2=None))
        rest = branch.search(free_sc, steps, left, incumbent=start, **kw)
        if rest.acc is None or not along_ok(scenario, rest.acc):  # the restriction's plan, with the bound
            rest = branch.SearchResult(first.acc, first.arrival_step, first.objective,
                                       min(rest.lower_bound, first.objective), rest.proven, rest.nodes,
                                       first.first_feasible_s, 0.0)
    return replace(rest, time_s=time.monotonic() - t0, nodes=rest.nodes + first.nodes,
                   first_feasible_s=first.first_feasible_s)


class _Scan:
    """Corridor plans at several arrival steps K, the cheapest kept: the arrival step of the plan without the
    limit (or of ``plan.loose``), the step its path reaches at the start speed and the one halfway, then a local
    search over K around the cheapest.  At each K the start plan is the best plan arriving at K of the relaxed
    problem (the limit kept as the speed profile it implies, ``envelope.relaxed``), else of the problem without
    the limit, else of ``plan.loose``; when a relaxation proves that nothing arriving at K costs less than the best
    plan so far, K is skipped (nothing is lost)."""

    def __init__(self, scenario: Scenario, free_sc: Scenario, steps: tuple[int, ...], kw: dict,
                 stop_no_plan: float, stop: float) -> None:
        self.scenario, self.free_sc, self.relaxed_sc = scenario, free_sc, env.relaxed(scenario)
        self.loose_sc, self.sectors_idle = loose(scenario), 0
        self.steps = set(steps)
        self.kw = {k: v for k, v in kw.items() if k in ("rel_gap", "segments", "arc_cuts")}
        self.segments = kw.get("segments", frozenset())
        self.stop_no_plan, self.stop = stop_no_plan, stop
        self.base = forward_bounds(scenario).intersect(box_bounds(scenario))
        self.boxes = [(np.asarray(bx.min_m, float), np.asarray(bx.max_m, float)) for bx in scenario.inflated_obstacles]
        self.free_lim = env.limits(free_sc)
        self.tried: dict[int, float] = {}
        self.best: tuple[float, int, np.ndarray] | None = None
        self.nodes = 0

    def deadline(self) -> float:
        return self.stop if self.best is not None else self.stop_no_plan

    def run(self, free: branch.SearchResult) -> tuple[float, int, np.ndarray] | None:
        """The cheapest (cost, K, acc (N, 3)) found, or None."""
        seed = free
        if free.acc is None:   # no plan of the sector search yet: one of the loosest relaxation (plan.loose)
            left = max(min(LOOSE_S, self.deadline() - time.monotonic()), 0.0)
            seed = branch.search(self.loose_sc, tuple(sorted(self.steps)), left, **self.kw)
            self.nodes += seed.nodes
            if seed.acc is None:
                return None
        centre = int(seed.arrival_step)
        self.try_step(centre, seed.acc)
        pos, vel = integrate(self.scenario, seed.acc)  # the step the plan's path reaches at the start speed
        length = float(np.sum(np.hypot(*np.diff(pos[:centre + 1, :2], axis=0).T)))
        k_est = length / max(float(np.hypot(*vel[0, :2])), 1e-6) / self.scenario.planner.dt_s
        for f in (1.0, 0.5):
            self.try_step(min(self.steps, key=lambda k: abs(k - (centre + f * (k_est - centre)))))
        centre = min(self.tried, key=lambda k: (self.tried[k], abs(k - centre)))
        stride = SCAN_STRIDE
        while stride >= 1 and time.monotonic() < self.deadline():
            for K in (centre - stride, centre + stride):
                self.try_step(K)
            new = min(self.tried, key=lambda k: (self.tried[k], abs(k - centre)))
            if new == centre or not math.isfinite(self.tried[new]):
                stride //= 2
            centre = new
        return self.best

    def try_step(self, K: int, start: np.ndarray | None = None) -> None:
        """Corridor plans arriving at step K from the start plans of K (and ``start``)."""
        if K in self.tried or K not in self.steps:
            return
        self.tried[K] = math.inf
        starts = []
        for sc in (self.relaxed_sc, self.free_sc, self.loose_sc):   # relaxations, the loosest last
            left = self.deadline() - time.monotonic()
            if left <= 0:
                return
            if sc is not self.loose_sc and self.sectors_idle >= 2:
                continue   # the sector searches had no plan at two steps: the loosest relaxation only
            alone = branch.search(sc, (K,), min(ALONE_S, left), **self.kw)
            self.nodes += alone.nodes
            self.sectors_idle += sc is not self.loose_sc and alone.acc is None and not alone.proven
            if alone.proven and (alone.acc is None or (self.best is not None and alone.lower_bound >= self.best[0])):
                return  # nothing arriving at K is cheaper than the best plan
            if alone.acc is not None:
                starts.append(alone.acc)
                break
        for acc0 in starts + ([] if start is None else [start]):
            acc = polish(self.scenario, acc0, K, self.base, min(self.deadline(), time.monotonic() + POLISH_S),
                         self.segments)
            if acc is None or not self.valid(acc):
                continue
            cost = float(np.sum(np.abs(acc)))
            self.tried[K] = min(self.tried[K], cost)
            if self.best is None or cost < self.best[0]:
                self.best = (cost, K, acc)

    def valid(self, acc: np.ndarray) -> bool:
        """The plan keeps the boxes, the segments, the minimum-speed polygon and the along-track limit (the other
        polygons are rows of every corridor LP)."""
        pos, vel = integrate(self.scenario, acc)
        return (branch._violation(self.free_sc, self.boxes, pos, self.segments, self.free_lim, vel, acc) is None
                and along_ok(self.scenario, acc))
