"""The node LPs of the search: the planning problem without the obstacles, over one axis or the coupled x/y.

``AxisLP`` is the LP of one axis alone (no envelope couples it): its columns are the accelerations only
(a+_j, a−_j), positions and velocities are their sums, and of the per-step rows it holds only those the node
makes binding (the arrival step, the faces chosen) plus the ones a solution was found to break; see its
docstring.  It is the same LP as ``NodeLP`` over that axis, solved ~5x faster at N = 400.

Without the obstacles the objective Σ|a| separates by axis; with a horizontal speed or bank limit x and y share
rows and are one LP, z stays its own.  ``NodeLP`` holds such an LP for ``axes`` in a HiGHS instance that is
re-solved warm as the search changes the per-step position bounds (the goal at the arrival step, faces chosen)
and the heading sectors of the node.  Its rows: the dynamics (``mavplan.plan.model.dynamics_rows``), the z arc
cuts, and for x/y the envelope: the known heading of step 0, the inner polygons (added as cuts when a
solution breaks one: they are rows of the model, so adding them late changes nothing but the work), and the
node's sector rows; over x, y and z also each sector's sink row (a speed-dependent sink limit couples z to x/y).
"""

from __future__ import annotations

import math

import highspy
import numpy as np

from mavplan.core.scenario import Scenario
from mavplan.plan import envelope as env
from mavplan.plan.bounds import StepBounds, initial_state
from mavplan.plan.layout import AxesLayout, Rows
from mavplan.plan.model import arc_cut_rows, dynamics_rows, new_highs

ABOVE = "above"
"""``_solve``'s answer when the dual simplex proved the least cost above the objective bound set."""
MEMO_BYTES = 5e7
"""``AxisLP`` remembers its answers (an LP is fixed by the bounds the node tightened: nodes in different subtrees
share an axis's bounds often) up to about this many bytes of solutions."""
LAZY_TOL = 1e-7
"""A position or velocity bound of ``AxisLP`` broken by more than this (HiGHS's primal feasibility tolerance)
becomes a row of its LP."""


class NodeLP:
    """The LP of ``axes`` (e.g. (2,) or (0, 1)); ``relax`` returns its least Σ|a| within bounds and sectors."""

    def __init__(self, scenario: Scenario, axes: tuple[int, ...], bounds: StepBounds,
                 arc_cuts: frozenset[tuple[int, float, int]] = frozenset(), neighbours: bool = True) -> None:
        pl = scenario.planner
        n = pl.n_steps
        self.n = n
        self.axes = tuple(axes)
        self.neighbours = neighbours  # False: a sector's rows without those it implies for the other steps
        self.lay = AxesLayout(n, self.axes)
        self.lim = env.limits(scenario)
        self.xy = self.axes[:2] == (0, 1) and self.lim.coupled  # x/y (and z: the sink rows of the sectors)
        h = new_highs()
        h.setOptionValue("threads", 1)
        h.setOptionValue("presolve", "off")  # small LPs re-solved from a warm basis: presolve only costs time
        inf = highspy.kHighsInf
        col_lo = np.zeros(self.lay.n_cols)
        col_hi = np.zeros(self.lay.n_cols)
        for i in self.axes:
            lo = bounds.pos_lo_m[:, i]
            for k in range(n + 1):
                col_lo[self.lay.pos(k, i)], col_hi[self.lay.pos(k, i)] = lo[k], max(bounds.pos_hi_m[k, i], lo[k])
                col_lo[self.lay.vel(k, i)], col_hi[self.lay.vel(k, i)] = bounds.vel_lo_m_s[k, i], bounds.vel_hi_m_s[k, i]
            for k in range(n):
                col_hi[self.lay.acc_pos(k, i)] = col_hi[self.lay.acc_neg(k, i)] = self.lim.acc_max_m_s2[i]
        col_lo[col_lo < -1e29] = -inf
        col_hi[col_hi > 1e29] = inf
        h.addVars(self.lay.n_cols, col_lo, col_hi)
        cost = np.zeros(self.lay.n_cols)
        for i in self.axes:
            for k in range(n):
                cost[self.lay.acc_pos(k, i)] = cost[self.lay.acc_neg(k, i)] = 1.0
        h.changeColsCost(self.lay.n_cols, np.arange(self.lay.n_cols, dtype=np.int32), cost)
        rows = Rows()
        dynamics_rows(self.lay, rows, self.axes, n, pl.dt_s)
        if 2 in self.axes:
            arc_cut_rows(self.lay, rows, scenario, arc_cuts)
        if self.xy and self.lim.speed_min_xy_m_s is not None:
            env.start_rows(self.lim, self.lay, rows, initial_state(scenario)[1][:2], n)
        self.h = h
        self._add(rows)
        self.n_base = h.getNumRow()
        self._node_sectors: tuple[tuple[int, int], ...] = ()
        self._polygon_done: set[tuple[str, int, int]] = set()
        self._sector_n_rows: dict[tuple[int, int], int] = {}

    def _add(self, rows: Rows) -> None:
        if len(rows):
            starts, idx, val = rows.csr_parts()
            self.h.addRows(len(rows), np.asarray(rows.lo, float), np.asarray(rows.hi, float), len(idx),
                           starts, idx, val)

    def _set_sectors(self, sectors: tuple[tuple[int, int], ...]) -> None:
        """Load the node's sector rows after the base rows: keep the loaded ones the node shares (a child
        extends its parent's sectors, siblings share all but the last), delete the rest, add the missing."""
        if sectors == self._node_sectors:
            return
        keep = 0
        while keep < min(len(sectors), len(self._node_sectors)) and sectors[keep] == self._node_sectors[keep]:
            keep += 1
        first = self.n_base + sum(self._sector_n_rows[s] for s in self._node_sectors[:keep])
        extra = self.h.getNumRow() - first
        if extra:
            self.h.deleteRows(extra, np.arange(first, first + extra, dtype=np.int32))
        rows = Rows()
        for k, j in sectors[keep:]:
            before = len(rows)
            env.sector_rows(self.lim, self.lay, rows, k, j, self.n, self.neighbours, sink=2 in self.axes)
            self._sector_n_rows[(k, j)] = len(rows) - before
        self._add(rows)
        self._node_sectors = sectors

    def _add_polygon_cuts(self, which: list[tuple[str, int, int]]) -> None:
        """Add polygon rows to the base rows (the node's sector rows are re-added after them)."""
        sectors = self._node_sectors
        self._set_sectors(())
        rows = Rows()
        env.polygon_rows(self.lim, self.lay, rows, which)
        self._add(rows)
        self._polygon_done.update(which)
        self.n_base = self.h.getNumRow()
        self._set_sectors(sectors)

    def relax(self, lo: np.ndarray, hi: np.ndarray, sectors: tuple[tuple[int, int], ...] = ()):  # noqa: ANN201
        """Least cost within position bounds lo, hi (N+1, len(axes)) and ``sectors`` ((k, j): step k in heading
        sector j): (cost, solution x (n_cols,)), or None when HiGHS proves it infeasible; (0, None) when HiGHS
        could not decide, even from scratch.  HiGHS starts from the basis of the LP it solved last (a sibling or
        the parent, in the search's order): measured twice as fast as setting the parent's stored basis, whose
        new factorisation costs more than the iterations it saves."""
        if np.any(lo > hi + 1e-9):
            return None
        lo = np.asarray(lo, float).reshape(self.n + 1, len(self.axes))
        hi = np.maximum(np.asarray(hi, float).reshape(self.n + 1, len(self.axes)), lo)
        for b, i in enumerate(self.axes):
            cols = self.lay.pos_cols(i)
            self.h.changeColsBounds(len(cols), cols, lo[:, b], hi[:, b])
        self._set_sectors(tuple(sectors))
        while True:
            r = self._run()
            if r is None or r[1] is None or not self.xy:
                return r
            vel = np.stack([self.lay.unpack(r[1], i)[1] for i in (0, 1)], axis=1)
            acc = np.stack([self.lay.unpack(r[1], i)[2] for i in (0, 1)], axis=1)
            cuts = [c for c in env.polygon_violations(self.lim, vel, acc) if c not in self._polygon_done]
            if not cuts:
                return r
            self._add_polygon_cuts(cuts)

    def _run(self):  # noqa: ANN202
        return _solve(self.h)


class AxisLP:
    """The node LP of one axis i, in the accelerations only: min Σ (a+_j + a−_j) with 0 ≤ a± ≤ a_max_i, and
    per step k = 1..N the position p_k = p_0 + k·dt·v_0 + dt²·Σ_{j<k} (k − j − ½)·(a+_j − a−_j) within the
    node's bounds, the velocity v_k = v_0 + dt·Σ_{j<k} (a+_j − a−_j) within the base bounds, the z arc cuts.

    Only some of the per-step rows are in HiGHS's model: the steps whose bounds the node tightened beyond the
    base bounds (the arrival step, the faces branched on), and any row a solution broke (added, then solved
    again).  The solution returned keeps every row, and it is optimal for a relaxation of the LP (a subset of its
    rows), so it is optimal for the LP; "infeasible" from the subset is infeasible for the whole.  Rows of steps
    the node no longer tightens are deleted (a dense row costs every iteration); velocity rows stay.
    ``relax`` answers like ``NodeLP.relax``, the solution in ``lay``'s columns (p, v, a+, a−).
    """

    def __init__(self, scenario: Scenario, axis: int, bounds: StepBounds,
                 arc_cuts: frozenset[tuple[int, float, int]] = frozenset()) -> None:
        pl = scenario.planner
        n, dt = pl.n_steps, pl.dt_s
        self.n, self.dt, self.axis = n, dt, axis
        self.axes = (axis,)
        self.lay = AxesLayout(n, self.axes)
        p0, v0 = initial_state(scenario)
        self.v0 = float(v0[axis])
        self.cp = float(p0[axis]) + dt * self.v0 * np.arange(n + 1)  # (N+1,) the position at zero acceleration
        self.base_lo = np.asarray(bounds.pos_lo_m[:, axis], float)
        self.base_hi = np.asarray(bounds.pos_hi_m[:, axis], float)
        self.dv_lo = np.asarray(bounds.vel_lo_m_s[:, axis], float) - self.v0
        self.dv_hi = np.asarray(bounds.vel_hi_m_s[:, axis], float) - self.v0
        h = new_highs()
        h.setOptionValue("threads", 1)
        h.setOptionValue("presolve", "off")
        a_max = float(env.limits(scenario).acc_max_m_s2[axis])
        h.addVars(2 * n, np.zeros(2 * n), np.full(2 * n, a_max))
        h.changeColsCost(2 * n, np.arange(2 * n, dtype=np.int32), np.ones(2 * n))
        self.h = h
        self.keys: list[tuple[str, int]] = []  # per row of the model: ("p", k), ("v", k) or ("arc", index)
        self._cutoff = math.inf
        self._ar = np.arange(2 * n, dtype=np.int32)
        self._dt2j = dt * dt * np.arange(n)
        self._memo: dict[tuple[bytes, bytes, bytes], tuple] = {}  # the tight bounds -> the answer, oldest first
        self._memo_max = max(1000, int(MEMO_BYTES / (8 * (4 * n + 2))))
        if axis == 2:
            for c, (k, t, sign) in enumerate(sorted(arc_cuts)):
                bound = pl.floor_z_m if sign > 0 else pl.ceiling_z_m
                if bound is None or k >= n:
                    continue
                coef = self._pos_coef(k) + t * self._vel_coef(k)
                coef[k] += 0.5 * t * t
                off = self.cp[k] + t * self.v0
                self._add(("arc", c), coef, bound - off if sign > 0 else -highspy.kHighsInf,
                          bound - off if sign < 0 else highspy.kHighsInf)

    def _pos_coef(self, k: int) -> np.ndarray:
        """p_k − cp_k as coefficients of a_0..a_{N−1} (N,)."""
        j = np.arange(self.n)
        return np.where(j < k, self.dt * self.dt * (k - j - 0.5), 0.0)

    def _add_pos(self, ks: list[int], lo_r: np.ndarray, hi_r: np.ndarray) -> None:
        """Add the position rows of steps ``ks`` (bounds lo_r, hi_r (N+1,) of p − cp) in one call."""
        if not ks:
            return
        dt2, n = self.dt * self.dt, self.n
        ar = self._ar
        idx = [np.concatenate([ar[:k], ar[n:n + k]]) for k in ks]
        vals = [np.concatenate([w := dt2 * (k - 0.5) - self._dt2j[:k], -w]) for k in ks]
        starts = np.cumsum([0] + [len(i) for i in idx[:-1]]).astype(np.int32)
        self.h.addRows(len(ks), lo_r[ks], hi_r[ks], int(sum(len(i) for i in idx)), starts,
                       np.concatenate(idx).astype(np.int32), np.concatenate(vals))
        self.keys.extend(("p", k) for k in ks)

    def _vel_coef(self, k: int) -> np.ndarray:
        return np.where(np.arange(self.n) < k, self.dt, 0.0)

    def _add(self, key: tuple[str, int], coef: np.ndarray, lo: float, hi: float) -> None:
        idx = np.nonzero(coef)[0].astype(np.int32)
        vals = coef[idx]
        self.h.addRow(lo, hi, 2 * len(idx), np.concatenate([idx, idx + self.n]), np.concatenate([vals, -vals]))
        self.keys.append(key)

    def _states(self, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(p − cp (N+1,), v − v_0 (N+1,)) of accelerations a (N,)."""
        dv = np.zeros(self.n + 1)
        np.cumsum(a, out=dv[1:])
        dv *= self.dt
        dp = np.zeros(self.n + 1)
        np.cumsum(self.dt * dv[:-1] + 0.5 * self.dt * self.dt * a, out=dp[1:])
        return dp, dv

    def relax(self, lo: np.ndarray, hi: np.ndarray, sectors: tuple = (), cutoff: float = math.inf):  # noqa: ANN201
        """Least cost within position bounds lo, hi (N+1,) or (N+1, 1): (cost, solution x (n_cols,)), None when
        infeasible or when its least cost is above ``cutoff`` (the dual simplex stops as soon as it proves that:
        the search prunes such a node anyway), (0, None) when HiGHS could not decide (as ``NodeLP.relax``;
        ``sectors`` must be empty)."""
        assert not sectors, "AxisLP has no heading sectors"
        if cutoff != self._cutoff:
            self.h.setOptionValue("objective_bound", float(cutoff) if math.isfinite(cutoff) else math.inf)
            self._cutoff = cutoff
        inf = highspy.kHighsInf
        lo = np.asarray(lo, float).reshape(-1)
        hi = np.maximum(np.asarray(hi, float).reshape(-1), lo)
        if np.any(lo > hi + 1e-9) or not lo[0] - LAZY_TOL <= self.cp[0] <= hi[0] + LAZY_TOL:
            return None
        lo_r, hi_r = lo - self.cp, hi - self.cp
        lo_r[lo < -1e29] = -inf
        hi_r[hi > 1e29] = inf
        tight_idx = np.nonzero((lo[1:] > self.base_lo[1:] + 1e-9) | (hi[1:] < self.base_hi[1:] - 1e-9))[0] + 1
        key = (tight_idx.tobytes(), lo[tight_idx].tobytes(), hi[tight_idx].tobytes())
        known = self._memo.get(key)
        if known is not None:
            if known[0] == "optimal":
                return known[1]
            if known[0] == "infeasible" or cutoff <= known[1]:
                return None
        r = self._relax(lo, hi, lo_r, hi_r, set(tight_idx.tolist()), cutoff)
        if len(self._memo) >= self._memo_max:
            self._memo.pop(next(iter(self._memo)))
        if r is ABOVE:
            self._memo[key] = ("above", cutoff)
            return None
        if r is None:
            self._memo[key] = ("infeasible", None)
        elif r[1] is not None:
            self._memo[key] = ("optimal", r)
        return r

    def _relax(self, lo: np.ndarray, hi: np.ndarray, lo_r: np.ndarray, hi_r: np.ndarray, tight: set[int],
               cutoff: float):  # noqa: ANN202
        """``relax`` with HiGHS: ``ABOVE`` when the least cost is above ``cutoff``."""
        keep = [key[0] != "p" or key[1] in tight for key in self.keys]
        if not all(keep):
            drop = np.asarray([r for r, kp in enumerate(keep) if not kp], np.int32)
            self.h.deleteRows(len(drop), drop)
            self.keys = [key for key, kp in zip(self.keys, keep) if kp]
        have = {key[1] for key in self.keys if key[0] == "p"}
        self._add_pos(sorted(tight - have), lo_r, hi_r)
        rows = [(r, key[1]) for r, key in enumerate(self.keys) if key[0] == "p"]
        if rows:
            rs = np.asarray([r for r, _ in rows], np.int32)
            ks = np.asarray([k for _, k in rows], int)
            self.h.changeRowsBounds(len(rs), rs, lo_r[ks], hi_r[ks])
        while True:
            r = _solve(self.h)
            if r is None or r is ABOVE or r[1] is None:
                return r
            x = r[1]
            a = x[:self.n] - x[self.n:]
            dp, dv = self._states(a)
            bad_p = np.nonzero((dp < lo_r - LAZY_TOL) | (dp > hi_r + LAZY_TOL))[0]
            bad_v = np.nonzero((dv < self.dv_lo - LAZY_TOL) | (dv > self.dv_hi + LAZY_TOL))[0]
            if not bad_p.size and not bad_v.size:
                return r[0], np.concatenate([self.cp + dp, self.v0 + dv, x])
            self._add_pos(bad_p.tolist(), lo_r, hi_r)
            for k in bad_v.tolist():
                self._add(("v", k), self._vel_coef(k), self.dv_lo[k], self.dv_hi[k])


def _solve(h):  # noqa: ANN001, ANN202
    """Run HiGHS warm: (cost, x) when optimal, None when infeasible, ``ABOVE`` when its objective bound stopped
    it, (0, None) when it cannot decide, even from scratch."""
    for _attempt in range(2):
        h.run()
        st = h.getModelStatus()
        if st == highspy.HighsModelStatus.kOptimal:
            return float(h.getInfo().objective_function_value), np.asarray(h.getSolution().col_value, float)
        if st == highspy.HighsModelStatus.kInfeasible:  # the simplex proves it with a dual ray
            return None
        if st == highspy.HighsModelStatus.kObjectiveBound:  # a dual objective above the bound set
            return ABOVE
        h.clearSolver()  # numerical trouble: retry from scratch
    return 0.0, None
