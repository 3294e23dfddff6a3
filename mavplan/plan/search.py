"""Exact branch and bound over the arrival step, the box faces and the heading sectors, on LP relaxations.

Why it works: Σ|a| is a sum over the axes, and once the obstacles are dropped each axis is an independent
small LP (``mavplan.plan.relax.NodeLP``); with a horizontal envelope x and y are one coupled LP and z its own.
A node of the search is (arrival step K, per-step position bounds, heading sectors); its relaxation is those
LPs within the node's bounds, whose optimal costs add up to a lower bound of every plan in the node.
If the three optimal profiles together keep every step outside every inflated box, they *are* a plan of the
paper's problem and that node is solved.  Otherwise some step k lies inside inflated box b, and every plan of
the node has step k beyond one of b's faces: one child per face, with that face as a bound of step k (the
children cover the node, so nothing is lost).  A child differs from its parent on one axis only, so it costs
one small LP.  With a minimum speed, a relaxation whose step k is too slow branches on the heading sector of
step k (``mavplan.plan.envelope``): one child per sector that step k can still be in, which again covers the
node.  A speed-dependent sink limit couples z to x/y through each sector's sink row: a node is solved as the x/y
LP and the z LP apart (the plain sink bound: a relaxation) until its solution breaks the sink row of a step,
then that step is branched on (or, its sector fixed already, the node is solved again as one x/y/z LP holding the
sink rows of its sectors; its children stay so).  Best-first order by lower bound; the search stops when the best open bound reaches the incumbent
within the relative gap, which proves the incumbent optimal for the paper's problem (eqs. 6, 11, 14, 15 with
Σβ = 1), arrival at any step 1..N.

Roots (one per arrival step) are first bounded in closed form and get their LPs only when reached; the search
dives now and then (follows the best child, siblings stay open) to find good plans early.

Inter-sample pairs (k, b) (added after a verification found a cut) demand that steps k and k+1 both lie
beyond one common face of box b (``bounds.segment_face``); they are branched on in the same way.  Arc cuts keep
z arcs within the floor/ceiling; they are rows of the z axis LP.
"""

from __future__ import annotations

import heapq
import math
import time
from dataclasses import dataclass, field

import numpy as np

from mavplan.core.scenario import Scenario
from mavplan.plan import envelope as env
from mavplan.plan.bounds import box_bounds, force_faces, forward_bounds, initial_state, segment_face
from mavplan.plan.layout import FACES
from mavplan.plan.relax import AxisLP, NodeLP

TOL_M = 1e-6
DIVE_EVERY = 25
"""Without a plan, every this many nodes the search dives (follows the best child) ..."""
DIVE_DEPTH = 400
"""... at most this deep."""
REDIVE_EVERY = 200
"""With a plan, the search still dives every this many nodes, for a better plan (more pruning)."""
ROUND_SHARE = 0.3
"""With an along-track limit, a node that branches on a sector first tries the sector rounding heuristic while it
has used at most this share of the time so far ..."""
ROUND_BATCH = 4
"""... fixing this many more steps in their sectors per x/y LP."""
MAX_OPEN_BYTES = 1.5e9
"""The search stops (unproved, keeping its best plan) before its open nodes would hold more memory than this."""


@dataclass(order=True)
class _Node:
    lb: float
    tiebreak: float
    K: int = field(compare=False)
    lo: np.ndarray = field(compare=False)
    hi: np.ndarray = field(compare=False)
    sectors: tuple = field(compare=False)
    costs: list = field(compare=False)
    xs: list = field(compare=False)
    xy: tuple | None = field(compare=False, default=None)  # the coupled x/y LP's (cost, x), when needed
    zc: bool = field(compare=False, default=False)  # True: ``xy`` is the x/y/z LP's, with the sectors' sink rows


@dataclass
class SearchResult:
    """The best plan found (acc (N, 3), arrival step) or None, its cost, the proved lower bound and counters.

    ``proven``: the search was complete, so the plan is optimal (within the gap), or, with no plan, none exists.
    """

    acc: np.ndarray | None
    arrival_step: int | None
    objective: float
    lower_bound: float
    proven: bool
    nodes: int
    first_feasible_s: float | None
    time_s: float

    @property
    def gap(self) -> float:
        if self.acc is None or not math.isfinite(self.objective):
            return math.inf
        if self.objective <= 1e-9:
            return 0.0
        return max(0.0, (self.objective - self.lower_bound) / self.objective)


def _root_bound(p0: np.ndarray, v0: np.ndarray, goal: np.ndarray, K: int, dt: float) -> float:
    """A lower bound of Σ|a| for arriving at step K, in closed form.

    p_K = p_0 + K·dt·v_0 + dt²·Σ_j (K − j − ½)·a_j, and every weight K − j − ½ is at most K − ½, so each axis
    needs Σ_j |a_j| ≥ |g − p_0 − K·dt·v_0| / (dt²·(K − ½)).
    """
    miss = np.abs(goal - p0 - K * dt * v0)
    return float(np.sum(miss) / (dt * dt * (K - 0.5)))


def _states(scenario: Scenario, acc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(pos (N+1, 3), vel (N+1, 3)) of accelerations (N, 3) from the initial state (eq. 14)."""
    dt = scenario.planner.dt_s
    p0, v0 = initial_state(scenario)
    vel = v0 + dt * np.vstack([np.zeros(3), np.cumsum(acc, axis=0)])
    pos = p0 + np.vstack([np.zeros(3), np.cumsum(dt * vel[:-1] + 0.5 * dt * dt * acc, axis=0)])
    return pos, vel


def _violation(scenario: Scenario, boxes_lohi: list[tuple[np.ndarray, np.ndarray]], pos: np.ndarray,
               segments: frozenset[tuple[int, int]], lim: env.Limits,
               vel: np.ndarray, acc: np.ndarray, sectors: tuple = (), zc: bool = False) -> tuple[str, int, int] | None:
    """The worst offence of positions and velocities (N+1, 3), accelerations (N, 3): ("step", k, b) inside an
    inflated box, ("seg", k, b) a segment not beyond one common face, ("speed", k, ±1) in no heading sector of
    the model (too slow, beyond the along-track limit or the sink row of the sector it heads in; +1: the sink
    row only), ("sink", k, −1) beyond the sink row of the sector ``sectors`` fixes for step k in a node whose LP
    does not hold the sink rows (``zc`` False)."""
    if boxes_lohi:  # the box whose deepest step is deepest (the first such box, its first such step)
        lo_b = np.array([lo for lo, _ in boxes_lohi])[:, None, :]  # (B, 1, 3)
        hi_b = np.array([hi for _, hi in boxes_lohi])[:, None, :]
        depth = np.min(np.minimum(pos[None] - lo_b, hi_b - pos[None]), axis=2)  # (B, N+1) > 0 inside
        k_b = np.argmax(depth, axis=1)
        deep = depth[np.arange(len(boxes_lohi)), k_b]
        b = int(np.argmax(deep))
        if deep[b] > TOL_M:
            return ("step", int(k_b[b]), b)
    for k, b in sorted(segments):
        if k + 1 >= pos.shape[0]:
            continue
        ok = False
        for s, (i, sg) in enumerate(FACES):
            face = segment_face(scenario, b, s)
            if sg > 0:
                ok = pos[k, i] >= face - TOL_M and pos[k + 1, i] >= face - TOL_M
            else:
                ok = pos[k, i] <= face + TOL_M and pos[k + 1, i] <= face + TOL_M
            if ok:
                break
        if not ok:
            return ("seg", k, b)
    if lim.speed_min_xy_m_s is not None:
        short = env.sector_shortfall(lim, vel[:, :2], acc[:, :2], vel[:, 2])
        slow = np.nonzero(short > 1e-6)[0]
        if slow.size and lim.sink_coupled:
            fixed = dict(sectors)
            held = [int(k) for k in slow if int(k) in fixed]
            if held and not zc:  # a fixed sector's sink row, not yet in the node's LP: one child that holds it
                return ("sink", max(held, key=lambda k: short[k]), -1)
            slow = np.array([k for k in slow if int(k) not in fixed], int)  # (zc: held within the LP's tolerance)
        if slow.size:  # the slow step with the fewest sectors left (the cheapest branching), then the slowest
            counts = env.sector_counts(lim, vel[0, :2], sectors, slow)
            k = int(slow[np.lexsort((-short[slow], counts))[0]])
            only_sink = lim.sink_coupled and env.sector_shortfall(lim, vel[:, :2], acc[:, :2])[k] <= 1e-6
            return ("speed", k, 1 if only_sink else -1)
    return None


def search(scenario: Scenario, steps: tuple[int, ...], time_limit_s: float, *, rel_gap: float = 1e-4,
           segments: frozenset[tuple[int, int]] = frozenset(),
           arc_cuts: frozenset[tuple[int, float, int]] = frozenset(), progress=None,  # noqa: ANN001
           max_nodes: int = 2_000_000, give_up_without_plan_s: float = math.inf,
           incumbent: tuple[np.ndarray, int] | None = None) -> SearchResult:
    """Best-first search of the planning problem over arrival steps ``steps``; see the module docstring.
    (With an along-track limit ``mavplan.plan.corridor.search`` tries corridor LPs first.)  ``incumbent``
    (accelerations (N, 3), arrival step): a plan to start from, kept when it is a plan of the model."""
    t0 = time.monotonic()
    deadline = t0 + time_limit_s
    base = forward_bounds(scenario).intersect(box_bounds(scenario))
    goal = np.asarray(scenario.goal_pos_m, float)
    lim = env.limits(scenario)
    lps = [AxisLP(scenario, i, base, arc_cuts) for i in range(3)]
    xy_lp = NodeLP(scenario, (0, 1), base, arc_cuts) if lim.coupled else None
    xyz_lp = NodeLP(scenario, (0, 1, 2), base, arc_cuts) if lim.sink_coupled else None
    round_axes = (0, 1, 2) if lim.sink_coupled else (0, 1)  # with the sink rows: z rounds with x/y
    round_lp = NodeLP(scenario, round_axes, base, arc_cuts, neighbours=False) if lim.along or lim.sink_coupled \
        else None
    boxes = scenario.inflated_obstacles
    boxes_lohi = [(np.asarray(bx.min_m, float), np.asarray(bx.max_m, float)) for bx in boxes]
    n = scenario.planner.n_steps
    p0, v0 = initial_state(scenario)
    ub = math.inf
    best_acc: np.ndarray | None = None
    best_K: int | None = None
    first: float | None = None
    heap: list[_Node] = []
    counter = 0
    unknown = False

    def unpack(xs: list, xy: tuple | None, zc: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(pos (N+1, 3), vel (N+1, 3), acc (N, 3)) of a node's solutions (``zc``: all three in ``xy``)."""
        if zc:
            parts = [xyz_lp.lay.unpack(xy[1], i) for i in range(3)]
        else:
            parts = [xy_lp.lay.unpack(xy[1], i) if xy is not None and i < 2 else lps[i].lay.unpack(xs[i], i)
                     for i in range(3)]
        return tuple(np.stack([p[j] for p in parts], axis=1) for j in range(3))  # type: ignore[return-value]

    def coupling_holds(xs: list) -> bool:
        """True when the separate x and y optima keep the horizontal envelope (then they solve the x/y LP)."""
        _, vel, acc = unpack(xs, None)
        if env.polygon_violations(lim, vel[:, :2], acc[:, :2]):
            return False
        return (lim.speed_min_xy_m_s is None
                or float(np.max(env.sector_shortfall(lim, vel[:, :2], acc[:, :2]))) <= 1e-6)

    def decided(r: tuple | None) -> tuple | None:
        """A coupled LP's answer (cost, x), or None when it prunes the node: infeasible, or undecided by HiGHS
        (then the search can no longer prove anything: ``unknown``)."""
        nonlocal unknown
        if r is not None and r[1] is None:
            unknown = True
            return None
        return r

    def evaluate(K: int, lo: np.ndarray, hi: np.ndarray, sectors: tuple, parent: _Node | None,
                 redo: tuple[int, ...], new_sector: bool = False, zc: bool = False) -> _Node | None:
        """Solve the LPs of the axes ``redo`` (and the x/y LP when it is needed) of a node; None when pruned.

        With a horizontal envelope the x and y LPs are solved apart first (a relaxation of the coupled LP); if
        their optima keep the envelope they are the coupled optimum, else (or with sectors) the x/y LP is solved.
        ``zc``: the node's LP is the x/y/z LP with the sink rows of its sectors (it replaces all three).
        """
        nonlocal counter, unknown
        if parent is None:
            costs, xs, xy = [0.0] * 3, [None] * 3, None
        else:
            costs, xs, xy = list(parent.costs), list(parent.xs), parent.xy
        sep = [i for i in redo if not (sectors and i < 2) and not zc]  # with sectors only the x/y LP knows the node
        cut = ub - rel_gap * max(abs(ub), 1e-9)  # a node whose bound reaches this is pruned
        for i in sep:
            r = lps[i].relax(lo[:, i], hi[:, i], cutoff=cut - sum(costs[j] for j in range(3) if j != i))
            if r is None:
                return None
            costs[i], xs[i] = r
            if xs[i] is None:
                unknown = True
                return None
        if zc:
            xy = decided(xyz_lp.relax(lo, hi, sectors))
            if xy is None:
                return None
        elif xy_lp is not None and (new_sector or any(i < 2 for i in redo)):
            if not sectors and costs[0] + costs[1] + costs[2] >= ub - rel_gap * max(abs(ub), 1e-9):
                return None  # the separate optima bound the coupled one already
            if not sectors and coupling_holds(xs):
                xy = None
            else:
                xy = decided(xy_lp.relax(lo[:, :2], hi[:, :2], sectors))
                if xy is None:
                    return None
        lb = float(xy[0] if zc else costs[2] + (xy[0] if xy is not None else costs[0] + costs[1]))
        if lb >= ub - rel_gap * max(abs(ub), 1e-9):
            return None
        counter += 1
        return _Node(lb, -counter, K, lo, hi, sectors, costs, xs, xy, zc)  # ties: newest (deepest) first

    # One root per arrival step, evaluated lazily: first with the closed-form bound of ``_root_bound``, and
    # with its LPs only when the search reaches it, so steps whose bound exceeds the incumbent cost nothing.
    dt = scenario.planner.dt_s
    for K in steps:
        if np.any(goal < base.pos_lo_m[K] - 1e-9) or np.any(goal > base.pos_hi_m[K] + 1e-9):
            continue
        counter += 1
        heapq.heappush(heap, _Node(_root_bound(p0, v0, goal, K, dt), -counter, K, None, None, (), [], None))
        # (xs None: a root not yet evaluated)

    def evaluate_root(K: int) -> _Node | None:
        lo, hi = base.pos_lo_m.copy(), base.pos_hi_m.copy()
        lo[K], hi[K] = goal, goal
        if force_faces(scenario, lo, hi) is None:
            return None
        return evaluate(K, lo, hi, (), None, (0, 1, 2))

    def offer(acc: np.ndarray, K: int) -> None:
        """A plan of the model (accelerations (N, 3), arrival step K): the incumbent when it is cheaper."""
        nonlocal ub, best_acc, best_K, first
        cost = float(np.sum(np.abs(acc)))
        if cost < ub:
            ub, best_acc, best_K = cost, acc, K
            if first is None:
                first = time.monotonic() - t0
            if progress is not None:
                progress.say(f"new incumbent {ub:.4f} (arrival step {best_K})", force=True)

    if incumbent is not None and int(incumbent[1]) in steps:
        pos_i, vel_i = _states(scenario, incumbent[0])
        if (abs(pos_i[int(incumbent[1])] - goal).max() <= 1e-4
                and _violation(scenario, boxes_lohi, pos_i, segments, lim, vel_i, incumbent[0]) is None):
            offer(np.asarray(incumbent[0], float), int(incumbent[1]))

    def round_sectors(node: _Node, pos: np.ndarray, vel: np.ndarray, acc: np.ndarray) -> None:
        """Primal heuristic (it only offers plans, it prunes nothing): the x/y LP of the node (x/y/z with a
        speed-dependent sink limit), solved again and again with the first ``ROUND_BATCH`` steps outside the model
        (all of them without an along-track limit) kept in the sector they head in; a solution that keeps every
        box and segment is a plan of the model."""
        fixed = dict(node.sectors)
        v, a = vel, acc
        with_z = len(round_axes) == 3
        z_part, z_cost = (pos[:, 2], vel[:, 2], acc[:, 2]), float(np.sum(np.abs(acc[:, 2])))  # z is kept (x/y)
        for _ in range(n):
            short = env.sector_shortfall(lim, v[:, :2], a[:, :2], v[:, 2])
            bad = [int(k) for k in np.nonzero(short > 1e-6)[0] if k >= 1 and k not in fixed]
            if not bad or time.monotonic() > deadline:
                return
            for k in bad[:ROUND_BATCH]:
                fixed[k] = env.sector_of(v[k, :2])
            cols = slice(None) if with_z else slice(0, 2)
            r = round_lp.relax(node.lo[:, cols], node.hi[:, cols], tuple(sorted(fixed.items())))
            if r is None or r[1] is None or r[0] + (0.0 if with_z else z_cost) >= ub:
                return
            parts = [round_lp.lay.unpack(r[1], i) for i in round_axes] + ([] if with_z else [z_part])
            pos, v, a = (np.stack([p[j] for p in parts], axis=1) for j in range(3))
            bad_now = _violation(scenario, boxes_lohi, pos, segments, lim, v, a)
            if bad_now is None:
                offer(a, node.K)
                return
            if bad_now[0] != "speed":
                return

    def expand(node: _Node) -> list[_Node] | None:
        """The children of ``node``, or None when its relaxation is a plan (then the incumbent is updated)."""
        pos, vel, acc = unpack(node.xs, node.xy, node.zc)
        bad = _violation(scenario, boxes_lohi, pos, segments, lim, vel, acc, node.sectors, node.zc)
        if bad is None:
            offer(acc, node.K)
            return None
        kind, k, b = bad
        children = []
        if kind == "speed" and round_lp is not None and round_s[0] <= ROUND_SHARE * (time.monotonic() - t0):
            t_round = time.monotonic()
            round_sectors(node, pos, vel, acc)
            round_s[0] += time.monotonic() - t_round
        if kind == "sink":  # the node again, its LP the x/y/z LP with the sink rows of its sectors
            child = evaluate(node.K, node.lo, node.hi, node.sectors, node, (), new_sector=True, zc=True)
            return [] if child is None else [child]
        if kind == "speed":
            zc = node.zc or b > 0  # a step beyond its sink row only: its children hold the sink rows at once
            for j in env.sector_candidates(lim, v0[:2], node.sectors, k):
                child = evaluate(node.K, node.lo, node.hi, node.sectors + ((k, j),), node, (), new_sector=True,
                                 zc=zc)
                if child is not None:
                    children.append(child)
            return children
        box = boxes[b]
        if kind == "step" and xy_lp is None:  # disjoint children: the faces of an axis, then those of the next
            # with the step kept within the box's extent on the axes before (the parent's step is inside it, so
            # those axes' LPs keep their optima and the children still cover the node).  Not with a coupled x/y
            # LP: its node may keep separate x and y optima whose step k is not the one found inside the box.
            lo_in, hi_in = node.lo.copy(), node.hi.copy()
            for i in range(3):  # (measured: any other order of the axes gave more nodes)
                for sg in (1, -1):
                    lo, hi = lo_in.copy(), hi_in.copy()
                    if sg > 0:
                        lo[k, i] = max(lo[k, i], box.max_m[i])
                    else:
                        hi[k, i] = min(hi[k, i], box.min_m[i])
                    if lo[k, i] > hi[k, i] + 1e-9:
                        continue
                    child = evaluate(node.K, lo, hi, node.sectors, node, (i,), zc=node.zc)
                    if child is not None:
                        children.append(child)
                lo_in[k, i] = max(lo_in[k, i], box.min_m[i])
                hi_in[k, i] = min(hi_in[k, i], box.max_m[i])
            return children
        ks = (k,) if kind == "step" else (k, k + 1)
        for s, (i, sg) in enumerate(FACES):
            lo, hi = node.lo.copy(), node.hi.copy()
            face = (box.max_m[i] if sg > 0 else box.min_m[i]) if kind == "step" else segment_face(scenario, b, s)
            for kk in ks:
                if sg > 0:
                    lo[kk, i] = max(lo[kk, i], face)
                else:
                    hi[kk, i] = min(hi[kk, i], face)
            if any(lo[kk, i] > hi[kk, i] + 1e-9 for kk in ks):
                continue
            child = evaluate(node.K, lo, hi, node.sectors, node, (i,), zc=node.zc)
            if child is not None:
                children.append(child)
        return children

    def prunable(node: _Node) -> bool:
        return node.lb >= ub - rel_gap * max(abs(ub), 1e-9)

    nodes = 0
    round_s = [0.0]  # time spent in round_sectors
    node_bytes = 8 * (2 * 3 * (n + 1) + 5 * (4 * n + 2))  # bounds, solutions (per axis and x/y)
    since_dive = DIVE_EVERY
    stopped = False
    last_report = -math.inf
    while heap:
        now = time.monotonic()
        if (nodes >= max_nodes or now > deadline or len(heap) * node_bytes > MAX_OPEN_BYTES
                or (best_acc is None and now - t0 > give_up_without_plan_s)):
            stopped = True
            break
        node = heapq.heappop(heap)
        if prunable(node):
            heap.clear()
            break
        if node.xs is None:  # a root not yet evaluated
            root = evaluate_root(node.K)
            if root is not None:
                heapq.heappush(heap, root)
            continue
        # Without a plan yet, dive now and then: follow the best child down (its siblings stay open), which
        # finds a first plan early; it changes the order of the search only, not what it proves.
        dive = DIVE_DEPTH if since_dive >= (DIVE_EVERY if best_acc is None else REDIVE_EVERY) else 0
        since_dive = 0 if dive else since_dive + 1
        while node is not None:
            nodes += 1
            children = expand(node)
            node = None
            if not children:
                break
            if dive > 0:
                dive -= 1
                children.sort()
                node, rest = children[0], children[1:]
            else:
                rest = children
            for c in rest:
                if not prunable(c):
                    heapq.heappush(heap, c)
            if node is not None and (prunable(node) or time.monotonic() > deadline):
                if not prunable(node):
                    heapq.heappush(heap, node)
                node = None
        now = time.monotonic()
        if progress is not None and now - last_report >= 1.0:
            last_report = now
            lb = heap[0].lb if heap else ub
            inc = f"{ub:.4f}" if math.isfinite(ub) else "none"
            gap = f"{(ub - lb) / ub:.2%}" if math.isfinite(ub) and ub > 0 else "-"
            progress.say(f"incumbent {inc}, bound {lb:.4f}, gap {gap}, nodes {nodes}, open {len(heap)}")
    open_lb = min((nd.lb for nd in heap), default=math.inf)
    proven = not heap and not unknown and not stopped
    lower = min(open_lb, ub) if not unknown else 0.0
    return SearchResult(best_acc, best_K, ub, lower, proven, nodes, first,
                        time.monotonic() - t0)
