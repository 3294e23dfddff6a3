"""The node LPs of the search: the planning problem without the obstacles, over one axis or the coupled x/y.

Without the obstacles the objective Σ|a| separates by axis; with a horizontal speed or bank limit x and y share
rows and are one LP, z stays its own.  ``NodeLP`` holds such an LP for ``axes`` in a HiGHS instance that is
re-solved warm as the search changes the per-step position bounds (the goal at the arrival step, faces chosen)
and the heading sectors of the node.  Its rows: the dynamics (``mavplan.plan.model.dynamics_rows``), the z arc
cuts, and for x/y the envelope: the known heading of step 0, the inner polygons (added as cuts when a
solution breaks one: they are rows of the model, so adding them late changes nothing but the work), and the
node's sector rows.
"""

from __future__ import annotations

import highspy
import numpy as np

from mavplan.core.scenario import Scenario
from mavplan.plan import envelope as env
from mavplan.plan.bounds import StepBounds, initial_state
from mavplan.plan.layout import AxesLayout, Rows
from mavplan.plan.model import arc_cut_rows, dynamics_rows, new_highs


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
        self.xy = self.axes == (0, 1) and self.lim.coupled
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
            env.sector_rows(self.lim, self.lay, rows, k, j, self.n, self.neighbours)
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
        for _attempt in range(2):
            self.h.run()
            st = self.h.getModelStatus()
            if st == highspy.HighsModelStatus.kOptimal:
                x = np.asarray(self.h.getSolution().col_value, float)
                return float(self.h.getInfo().objective_function_value), x
            if st == highspy.HighsModelStatus.kInfeasible:  # the simplex proves it with a dual ray
                return None
            self.h.clearSolver()  # numerical trouble: retry from scratch
        return 0.0, None
