"""The one-axis LP: the relaxation that ``mavplan.plan.search`` bounds its nodes with.

The objective Σ|a| is a sum over the three axes, and without the obstacles each axis is its own small LP:
the double integrator of that axis, |a_i| ≤ a_max_i, |v_i| ≤ V_max, floor/ceiling for z, and per-step position
bounds (the goal at the arrival step, faces chosen by the search).  ``AxisLP`` holds that LP for one axis in a
HiGHS instance that is re-solved warm as the bounds change; ``relax`` returns the least Σ_k |a_{k,i}| of the
axis within given bounds, its profile and its basis.
"""

from __future__ import annotations

import numpy as np

from mavplan.plan import model as milp
from mavplan.core.scenario import Scenario


class AxisLP:
    """The one-axis LP of axis ``i``: columns p_0..p_N, v_0..v_N (offsets ``P``, ``V``), a+_0..a+_{N-1},
    a−_0..a−_{N-1} (offsets ``AP``, ``AM``); rows: the dynamics (2N equalities); cost Σ (a+ + a−)."""

    def __init__(self, scenario: Scenario, i: int, bounds: milp.StepBounds,
                 arc_cuts: frozenset[tuple[int, float, int]] = frozenset()) -> None:
        """``arc_cuts``: rows of ``milp.build`` keeping z arcs within the floor/ceiling (axis z only)."""
        import highspy

        pl = scenario.planner
        n, dt = pl.n_steps, pl.dt_s
        self.n = n
        self.i = i
        amax = scenario.vehicle.a_max_m_s2[i]
        lo = bounds.pos_lo_m[:, i]
        hi = np.maximum(bounds.pos_hi_m[:, i], lo)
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
        h.addVars(ncol, col_lo, col_hi)
        cost = np.concatenate([np.zeros(2 * n + 2), np.ones(2 * n)])
        h.changeColsCost(ncol, np.arange(ncol, dtype=np.int32), cost)
        h2 = 0.5 * dt * dt
        starts, idx, val = [], [], []
        for k in range(n):
            starts.append(len(idx))
            idx += [self.P + k + 1, self.P + k, self.V + k, self.AP + k, self.AM + k]
            val += [1.0, -1.0, -dt, -h2, h2]
            starts.append(len(idx))
            idx += [self.V + k + 1, self.V + k, self.AP + k, self.AM + k]
            val += [1.0, -1.0, -dt, dt]
        rlo, rhi = [0.0] * (2 * n), [0.0] * (2 * n)
        for k, t, sign in (sorted(arc_cuts) if i == 2 else []):
            bound = pl.floor_z_m if sign > 0 else pl.ceiling_z_m
            if bound is None:
                continue
            starts.append(len(idx))
            idx += [self.P + k, self.V + k, self.AP + k, self.AM + k]
            val += [1.0, t, 0.5 * t * t, -0.5 * t * t]
            rlo.append(bound if sign > 0 else -inf)
            rhi.append(inf if sign > 0 else bound)
        nrow = len(rlo)
        h.addRows(nrow, np.asarray(rlo), np.asarray(rhi), len(idx), np.asarray(starts, np.int32),
                  np.asarray(idx, np.int32), np.asarray(val, float))
        self.h = h
        self._pos_cols = np.arange(self.P, self.P + n + 1, dtype=np.int32)

    def relax(self, lo: np.ndarray, hi: np.ndarray, basis=None):  # noqa: ANN001, ANN201
        """Least cost of this axis within position bounds lo, hi (N+1,): (cost, solution x (4N+2,), basis).

        Returns None when HiGHS proves it infeasible; (0, None, None) when HiGHS could not decide, even from
        scratch.  ``basis`` (a ``highspy.HighsBasis``, the
        parent node's) is a warm start; the returned basis warm-starts the children.
        """
        import highspy

        if np.any(lo > hi + 1e-9):
            return None
        self.h.changeColsBounds(len(self._pos_cols), self._pos_cols, np.asarray(lo, float),
                                np.asarray(np.maximum(hi, lo), float))
        if basis is not None:
            self.h.setBasis(basis)
        for _attempt in range(2):
            self.h.run()
            st = self.h.getModelStatus()
            if st == highspy.HighsModelStatus.kOptimal:
                x = np.asarray(self.h.getSolution().col_value, float)
                return float(self.h.getInfo().objective_function_value), x, self.h.getBasis()
            if st == highspy.HighsModelStatus.kInfeasible:  # the simplex proves it with a dual ray
                return None
            self.h.clearSolver()  # numerical trouble: retry from scratch
        return 0.0, None, None
