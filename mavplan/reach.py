"""Per-axis reachable sets and bound tightening for a fixed arrival step, exact in each axis.

The objective Σ|a| is a sum over the three axes, and without the obstacles each axis is its own small LP
(the double integrator of that axis, |a_i| ≤ a_max_i, |v_i| ≤ V_max, floor/ceiling for z, on the goal at the
arrival step K).  ``AxisLP`` holds that LP for one axis and answers, by warm-started re-solves:

- ``min_cost()``: the least Σ_k |a_{k,i}| of axis i alone (a lower bound of that axis' share of any plan);
- ``extent(k, budget)``: the least and greatest position at step k over all axis-i profiles costing ≤ budget.

``tighten`` combines them: a plan of cost ≤ UB spends at most ``UB − Σ_{j≠i} LB_j`` on axis i, so each
step's position lies in the axis-wise extents under that budget.  A box face no such step can reach is dropped;
when only one face of a box remains it becomes a bound, which raises the LBs, which shrinks the budgets...
repeated to a fixpoint.  Every bound holds for every plan of cost ≤ UB that arrives at K, so a MILP built on
them keeps every such plan, and with it the optimum (the incumbent of cost UB included).
"""

from __future__ import annotations

import math

import numpy as np

from mavplan import milp
from mavplan.scenario import Scenario

_BIG = 1e30


class AxisLP:
    """The one-axis LP of axis ``i`` with the arrival at step ``K`` (columns p_0..p_N, v_0..v_N, a+, a−)."""

    def __init__(self, scenario: Scenario, i: int, K: int | None, bounds: milp.StepBounds) -> None:
        import highspy

        pl = scenario.planner
        n, dt = pl.n_steps, pl.dt_s
        self.n = n
        self.i = i
        amax = scenario.vehicle.a_max_m_s2[i]
        g = scenario.goal_pos_m[i]
        lo = bounds.pos_lo_m[:, i].copy()
        hi = bounds.pos_hi_m[:, i].copy()
        if K is not None:
            lo[K], hi[K] = max(lo[K], g), min(hi[K], g)
        self.feasible_bounds = bool(np.all(lo <= hi + 1e-9))
        hi = np.maximum(hi, lo)
        h = milp.new_highs()
        h.setOptionValue("threads", 1)
        h.setOptionValue("presolve", "off")  # tiny LPs re-solved from a warm basis: presolve only costs time
        inf = highspy.kHighsInf
        ncol = 4 * n + 2
        self.P, self.V, self.AP, self.AM = 0, n + 1, 2 * n + 2, 3 * n + 2
        col_lo = np.concatenate([lo, bounds.vel_lo_m_s[:, i], np.zeros(2 * n)])
        col_hi = np.concatenate([hi, bounds.vel_hi_m_s[:, i], np.full(2 * n, amax)])
        col_lo[col_lo < -1e29] = -inf
        col_hi[col_hi > 1e29] = inf
        self.cost = np.concatenate([np.zeros(2 * n + 2), np.ones(2 * n)])
        h.addVars(ncol, col_lo, col_hi)
        h2 = 0.5 * dt * dt
        starts, idx, val = [], [], []
        for k in range(n):
            starts.append(len(idx))
            idx += [self.P + k + 1, self.P + k, self.V + k, self.AP + k, self.AM + k]
            val += [1.0, -1.0, -dt, -h2, h2]
            starts.append(len(idx))
            idx += [self.V + k + 1, self.V + k, self.AP + k, self.AM + k]
            val += [1.0, -1.0, -dt, dt]
        starts.append(len(idx))
        idx += list(range(self.AP, self.AP + 2 * n))
        val += [1.0] * (2 * n)
        nrow = 2 * n + 1
        rlo = np.zeros(nrow)
        rhi = np.zeros(nrow)
        rlo[-1], rhi[-1] = 0.0, inf
        h.addRows(nrow, rlo, rhi, len(idx), np.asarray(starts, np.int32), np.asarray(idx, np.int32),
                  np.asarray(val, float))
        self.budget_row = nrow - 1
        self._cost_is_min = False
        self._budget_free = False
        self.h = h
        self._all_cols = np.arange(ncol, dtype=np.int32)

    def _solve(self, cost: np.ndarray | None, basis=None) -> float | None | str:  # noqa: ANN001
        """Optimal value, None when proved infeasible (twice, the second time from scratch), "unknown" else.

        ``cost`` None keeps the current objective; ``basis`` (a ``highspy.HighsBasis``) is a warm start.
        """
        import highspy

        if cost is not None:
            self.h.changeColsCost(len(cost), self._all_cols, cost)
            self._cost_is_min = cost is self.cost
        if basis is not None:
            self.h.setBasis(basis)
        for attempt in range(2):
            self.h.run()
            st = self.h.getModelStatus()
            if st == highspy.HighsModelStatus.kOptimal:
                return float(self.h.getInfo().objective_function_value)
            self.h.clearSolver()  # numerical trouble or a doubtful infeasibility: retry from scratch
        return None if st == highspy.HighsModelStatus.kInfeasible else "unknown"

    def min_cost(self) -> float:
        """Least Σ|a| of this axis alone (inf when the axis cannot arrive at K within its bounds)."""
        if not self.feasible_bounds:
            return math.inf
        self.h.changeRowBounds(self.budget_row, 0.0, _BIG)
        self._budget_free = True
        v = self._solve(self.cost)
        if v == "unknown":
            return 0.0  # a valid (weak) lower bound
        return math.inf if v is None else float(v)

    def set_budget(self, budget: float) -> None:
        self.h.changeRowBounds(self.budget_row, 0.0, float(budget))
        self._budget_free = False

    def extent(self, k: int) -> tuple[float, float] | None:
        """(min, max) position at step k under the current budget (±inf where unknown); None when infeasible."""
        c = np.zeros_like(self.cost)
        c[self.P + k] = 1.0
        lo = self._solve(c)
        if lo is None:
            return None
        c[self.P + k] = -1.0
        hi = self._solve(c)
        if hi is None:
            return None
        return (-math.inf if lo == "unknown" else float(lo)), (math.inf if hi == "unknown" else -float(hi))

    def relax(self, lo: np.ndarray, hi: np.ndarray, basis=None):  # noqa: ANN001, ANN201
        """Least cost of this axis within position bounds lo, hi (N+1,): (cost, solution x (4N+2,), basis).

        Returns None when proved infeasible; (0, None, None) when HiGHS could not decide.  ``basis`` is a warm
        start (the parent node's), the returned basis warm-starts the children.
        """
        if np.any(lo > hi + 1e-9):
            return None
        if not self._budget_free:
            self.h.changeRowBounds(self.budget_row, 0.0, _BIG)
            self._budget_free = True
        self.set_pos_bounds(lo, hi)
        v = self._solve(None if self._cost_is_min else self.cost, basis)
        if v is None:
            return None
        if v == "unknown":
            return 0.0, None, None
        x = np.asarray(self.h.getSolution().col_value, float)
        return float(v), x, self.h.getBasis()

    def set_pos_bounds(self, lo: np.ndarray, hi: np.ndarray) -> None:
        """Replace the position bounds (N+1,) of this axis."""
        cols = np.arange(self.P, self.P + self.n + 1, dtype=np.int32)
        self.h.changeColsBounds(len(cols), cols, np.asarray(lo, float), np.asarray(np.maximum(hi, lo), float))


def steps_near_boxes(scenario: Scenario, lo: np.ndarray, hi: np.ndarray) -> list[int]:
    """Steps whose bound box (lo, hi rows) meets the interior of some inflated box."""
    out = []
    boxes = scenario.inflated_obstacles
    for k in range(lo.shape[0]):
        for box in boxes:
            if all(lo[k, i] < box.max_m[i] and hi[k, i] > box.min_m[i] for i in range(3)):
                out.append(k)
                break
    return out


def force_faces(scenario: Scenario, lo: np.ndarray, hi: np.ndarray) -> bool | None:
    """Turn boxes with a single reachable face into bounds (in place); False: no change, None: infeasible."""
    changed = False
    for k in range(lo.shape[0]):
        for box in scenario.inflated_obstacles:
            faces = []
            free = False
            for s, (i, sg) in enumerate(milp.FACES):
                face = box.max_m[i] if sg > 0 else box.min_m[i]
                if (sg > 0 and lo[k, i] >= face) or (sg < 0 and hi[k, i] <= face):
                    free = True
                    break
                if (sg > 0 and hi[k, i] >= face) or (sg < 0 and lo[k, i] <= face):
                    faces.append(s)
            if free:
                continue
            if not faces:
                return None
            if len(faces) == 1:
                i, sg = milp.FACES[faces[0]]
                if sg > 0:
                    lo[k, i] = box.max_m[i]
                else:
                    hi[k, i] = box.min_m[i]
                changed = True
    return changed


def tighten(scenario: Scenario, K: int, ub: float, bounds: milp.StepBounds | None = None,
            max_rounds: int = 4) -> tuple[milp.StepBounds, float] | None:
    """Bounds valid for every plan arriving at step K with cost ≤ ``ub``, and a lower bound of their cost.

    Returns None when no such plan exists (the per-axis least costs already exceed ``ub``, or the bounds empty).
    """
    sb = milp.forward_bounds(scenario).intersect(milp.box_bounds(scenario)) if bounds is None else bounds
    lo, hi = sb.pos_lo_m.copy(), sb.pos_hi_m.copy()
    goal = np.asarray(scenario.goal_pos_m, float)
    if np.any(goal < lo[K] - 1e-9) or np.any(goal > hi[K] + 1e-9):
        return None
    lo[K], hi[K] = goal, goal
    if force_faces(scenario, lo, hi) is None:
        return None
    cur = milp.StepBounds(lo, hi, sb.vel_lo_m_s, sb.vel_hi_m_s)
    axes = [AxisLP(scenario, i, K, cur) for i in range(3)]
    tol = 1e-6 * max(1.0, abs(ub))
    lb = math.inf
    for _ in range(max_rounds):
        costs = [ax.min_cost() for ax in axes]
        lb = sum(costs)
        if not lb <= ub + tol:
            return None
        near = steps_near_boxes(scenario, lo, hi)
        before = (lo.copy(), hi.copy())
        for i, ax in enumerate(axes):
            ax.set_budget(ub - (lb - costs[i]) + tol)
            for k in near:
                if k == 0 or k == K:
                    continue
                e = ax.extent(k)
                if e is None:
                    return None
                lo[k, i] = max(lo[k, i], e[0] - 1e-6)
                hi[k, i] = min(hi[k, i], e[1] + 1e-6)
        forced = force_faces(scenario, lo, hi)
        if forced is None or np.any(lo > hi + 1e-9):
            return None
        for i, ax in enumerate(axes):
            ax.set_pos_bounds(lo[:, i], hi[:, i])
        shrink = float(np.max((before[1] - before[0]) - (hi - lo)))
        if not forced and shrink < 0.5:
            break
    costs = [ax.min_cost() for ax in axes]
    lb = sum(costs)
    if not lb <= ub + tol:
        return None
    return milp.StepBounds(lo, np.maximum(hi, lo), sb.vel_lo_m_s, sb.vel_hi_m_s), lb


def arrival_lower_bounds(scenario: Scenario, steps: tuple[int, ...],
                         bounds: milp.StepBounds | None = None) -> dict[int, float]:
    """Obstacle-free least cost Σ_i LB_i(K) for each candidate arrival step K (inf: the axes cannot arrive)."""
    sb = milp.forward_bounds(scenario).intersect(milp.box_bounds(scenario)) if bounds is None else bounds
    out = {}
    axes = [AxisLP(scenario, i, None, sb) for i in range(3)]
    goal = scenario.goal_pos_m
    for K in steps:
        tot = 0.0
        for i, ax in enumerate(axes):
            lo = sb.pos_lo_m[:, i].copy()
            hi = sb.pos_hi_m[:, i].copy()
            if not lo[K] - 1e-9 <= goal[i] <= hi[K] + 1e-9:
                tot = math.inf
                break
            lo[K] = hi[K] = goal[i]
            ax.set_pos_bounds(lo, hi)
            tot += ax.min_cost()
            if not math.isfinite(tot):
                break
        out[K] = tot
    return out
