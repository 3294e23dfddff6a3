"""The rows of the planning problem, written once, and the MILP that HiGHS solves when asked to.

The rows of the paper's problem (eqs. 6, 11, 14, 15), in the columns of a ``mavplan.plan.layout`` layout:
``dynamics_rows`` (eq. 14, also the rows of the search's node LPs), ``beyond_row`` (one big-M row "this step is
beyond that face when its binary says so", for the obstacle faces and the between-step faces alike), the
arrival rows (eq. 6 with Σβ = 1), the floor/ceiling arc cuts and the envelope rows of ``mavplan.plan.envelope``.

``build`` assembles them into a ``Model`` for HiGHS's MILP.  ``formulation="paper"`` is the literal model
(corrected as the issue says: Σβ = 1, floor/ceiling, per-axis |v| ≤ V_max and |a| ≤ a_max as bounds, boxes
inflated by d): one constant big-M for every row, β for every step 1..N and six binaries for every step and box,
φ = 1 − side with Σφ ≤ 5.  ``"mavplan"`` gets its per-step bounds from ``StepBounds`` (reachable sets); each
big-M is then the smallest valid one, faces a step cannot reach are dropped, boxes a step cannot touch have no
binaries, and a box with a single reachable face becomes a bound.  None of this removes a feasible point whose
positions lie within the bounds, so the optimum is kept.
"""

from __future__ import annotations

import math
import os
import sys
from dataclasses import dataclass

import highspy
import numpy as np
from scipy import sparse

from mavplan.core.scenario import Scenario
from mavplan.plan import envelope as env
from mavplan.plan.bounds import (StepBounds, box_bounds, force_faces, forward_bounds, initial_state, open_faces,
                                 segment_face)
from mavplan.plan.layout import FACES, Layout, Rows

FORMULATIONS = ("mavplan", "paper")


_BANNER_DONE = False


def new_highs():  # noqa: ANN201 - highspy.Highs
    """A silent ``highspy.Highs`` (log off).  HiGHS prints a banner on stdout when the first instance of a
    process is made, before any option can be set; that one construction runs with stdout sent to /dev/null."""
    global _BANNER_DONE
    if _BANNER_DONE:
        h = highspy.Highs()
    else:
        sys.stdout.flush()
        saved = os.dup(1)
        try:
            with open(os.devnull, "wb") as null:
                os.dup2(null.fileno(), 1)
                h = highspy.Highs()
        finally:
            os.dup2(saved, 1)
            os.close(saved)
        _BANNER_DONE = True
    h.setOptionValue("output_flag", False)
    return h


@dataclass
class Model:
    """A MILP min c·x, row_lo ≤ A x ≤ row_hi, col_lo ≤ x ≤ col_hi, some x integer; ``A`` is CSR (rows, n_cols)."""

    layout: Layout
    cost: np.ndarray
    col_lo: np.ndarray
    col_hi: np.ndarray
    integrality: np.ndarray
    A: sparse.csr_matrix
    row_lo: np.ndarray
    row_hi: np.ndarray
    fixed_arrival: int | None
    formulation: str
    sense_paper_phi: bool  # True: side columns hold the paper's φ = 1 - side
    intersample: frozenset[tuple[int, int]] = frozenset()  # (k, box): steps k, k+1 share a face of box

    @property
    def n_binaries(self) -> int:
        return int(np.count_nonzero(self.integrality))

    @property
    def n_rows(self) -> int:
        return int(self.A.shape[0])

    def to_highs(self, highs) -> None:  # noqa: ANN001 - highspy.Highs
        """Pass the model to a ``highspy.Highs`` instance."""
        lp = highspy.HighsLp()
        lp.num_col_ = int(self.A.shape[1])
        lp.num_row_ = int(self.A.shape[0])
        lp.col_cost_ = self.cost
        lp.col_lower_ = self.col_lo
        lp.col_upper_ = self.col_hi
        lp.row_lower_ = self.row_lo
        lp.row_upper_ = self.row_hi
        csc = self.A.tocsc()
        csc.sort_indices()
        lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
        lp.a_matrix_.start_ = csc.indptr.astype(np.int32)
        lp.a_matrix_.index_ = csc.indices.astype(np.int32)
        lp.a_matrix_.value_ = csc.data.astype(float)
        lp.integrality_ = [highspy.HighsVarType.kInteger if v else highspy.HighsVarType.kContinuous
                           for v in self.integrality]
        highs.passModel(lp)


def dynamics_rows(layout, rows: Rows, axes: tuple[int, ...], n: int, dt: float) -> None:  # noqa: ANN001
    """Eq. (14) for ``axes``: p_{k+1} = p_k + dt·v_k + dt²/2·a_k and v_{k+1} = v_k + dt·a_k, k = 0..N−1."""
    h2 = 0.5 * dt * dt
    for k in range(n):
        for i in axes:
            rows.add([layout.pos(k + 1, i), layout.pos(k, i), layout.vel(k, i), layout.acc_pos(k, i),
                      layout.acc_neg(k, i)], [1.0, -1.0, -dt, -h2, h2], 0.0, 0.0)
            rows.add([layout.vel(k + 1, i), layout.vel(k, i), layout.acc_pos(k, i), layout.acc_neg(k, i)],
                     [1.0, -1.0, -dt, dt], 0.0, 0.0)


def arc_cut_rows(layout, rows: Rows, scenario: Scenario, arc_cuts) -> None:  # noqa: ANN001
    """Keep the z arc of step k at time t within the floor (+1) / ceiling (−1): z_k + t·v_k + t²/2·a_k."""
    pl = scenario.planner
    for k, t, sign in sorted(arc_cuts):
        cols = [layout.pos(k, 2), layout.vel(k, 2), layout.acc_pos(k, 2), layout.acc_neg(k, 2)]
        vals = [1.0, t, 0.5 * t * t, -0.5 * t * t]
        if sign > 0 and pl.floor_z_m is not None:
            rows.add(cols, vals, pl.floor_z_m, math.inf)
        elif sign < 0 and pl.ceiling_z_m is not None:
            rows.add(cols, vals, -math.inf, pl.ceiling_z_m)


def beyond_row(rows: Rows, pos_col: int, bin_col: int, face: float, sg: int, big_m: float,
               inverted: bool = False) -> None:
    """The big-M row "position ``pos_col`` is beyond ``face`` (sg +1: ≥, −1: ≤) when binary ``bin_col`` is 1"
    (``inverted``: when it is 0, the paper's φ).  ``big_m`` ≤ 0: the bound already keeps it there, no row."""
    if big_m <= 0:
        return
    if not inverted:  # x ≥ face − M(1 − b)  /  x ≤ face + M(1 − b)
        if sg > 0:
            rows.add([pos_col, bin_col], [1.0, -big_m], face - big_m, math.inf)
        else:
            rows.add([pos_col, bin_col], [1.0, big_m], -math.inf, face + big_m)
    elif sg > 0:  # x ≥ face − M φ  /  x ≤ face + M φ
        rows.add([pos_col, bin_col], [1.0, big_m], face, math.inf)
    else:
        rows.add([pos_col, bin_col], [1.0, -big_m], -math.inf, face)


def _paper_big_m(scenario: Scenario) -> float:
    """The literal model's one big constant (M = D): ten times the size of the scene, at least 1000 m."""
    pts = [scenario.start_pos_m, scenario.goal_pos_m]
    for b in scenario.obstacles:
        pts += [b.min_m, b.max_m]
    p = np.asarray(pts, float)
    span = float(np.max(p.max(axis=0) - p.min(axis=0)))
    reach = scenario.vehicle.v_max_m_s * scenario.planner.n_steps * scenario.planner.dt_s
    return max(1000.0, 10.0 * (span + reach))


def _segment_faces(scenario: Scenario, b: int, k: int, lo: np.ndarray, hi: np.ndarray,
                   paper: bool) -> list[int] | None:
    """Faces both ends of step k can be beyond for the arc to miss box b; None when the bounds keep it there."""
    faces = []
    for s, (i, sg) in enumerate(FACES):
        face = segment_face(scenario, b, s)
        both_lo, both_hi = min(lo[k, i], lo[k + 1, i]), max(hi[k, i], hi[k + 1, i])
        if not paper and ((sg > 0 and both_lo >= face) or (sg < 0 and both_hi <= face)):
            return None
        if paper or (sg > 0 and min(hi[k, i], hi[k + 1, i]) >= face) or \
                (sg < 0 and max(lo[k, i], lo[k + 1, i]) <= face):
            faces.append(s)
    if not faces:
        raise ValueError(f"segment {k}->{k + 1} cannot stay beyond one face of obstacle {b}")
    return faces


def _along_sector_rows(lim: env.Limits, layout: Layout, rows: Rows, sectors: list[tuple[int, int, int]], n: int,
                       vb: float, v0_xy: np.ndarray) -> None:
    """The along-track limit in the MILP: step 0's rows (its heading is known), and for σ_kj = 1 the velocity
    of step k in sector j's cone and the accelerations arriving at and leaving step k within sector j's along
    rows (big-M rows otherwise)."""
    env.along_rows(lim, layout, rows, 0, math.atan2(float(v0_xy[1]), float(v0_xy[0])), 0.0)
    lo, hi = env.along_range(lim)
    half = math.pi / env.SECTORS
    a_xy = float(np.hypot(lim.acc_max_m_s2[0], lim.acc_max_m_s2[1]))
    for k, j, col in sectors:
        theta = 2.0 * math.pi * j / env.SECTORS
        vx, vy = layout.vel(k, 0), layout.vel(k, 1)
        for edge, sg in ((theta - half, 1.0), (theta + half, -1.0)):  # heading within [θ − half, θ + half]
            wx, wy = -sg * math.sin(edge), sg * math.cos(edge)
            rows.add([vx, vy, col], [wx, wy, -2.0 * vb], -2.0 * vb, np.inf)
        for kk in (k - 1, k):  # the acceleration arriving at step k and the one leaving it
            if 0 <= kk < n:
                _along_big_m(layout, rows, kk, col, env.along_directions(theta, half), lo, hi, a_xy)


def _along_big_m(layout: Layout, rows: Rows, k: int, col: int, dirs: np.ndarray, lo: float, hi: float,
                 a_xy: float) -> None:
    """w·a_k within [lo, hi] for each direction w of ``dirs`` (W, 2) when binary ``col`` is 1."""
    cols = [layout.acc_pos(k, 0), layout.acc_neg(k, 0), layout.acc_pos(k, 1), layout.acc_neg(k, 1)]
    for wx, wy in dirs:
        big = math.hypot(wx, wy) * a_xy + max(-lo if math.isfinite(lo) else 0.0, hi if math.isfinite(hi) else 0.0)
        vals = [float(wx), -float(wx), float(wy), -float(wy)]
        if math.isfinite(hi):  # w·a ≤ A + M(1 − σ)
            rows.add(cols + [col], vals + [big], -np.inf, hi + big)
        if math.isfinite(lo):  # w·a ≥ −D − M(1 − σ)
            rows.add(cols + [col], vals + [-big], lo - big, np.inf)


def _sink_sector_rows(lim: env.Limits, layout: Layout, rows: Rows, sectors: list[tuple[int, int, int]], vb: float,
                      vz_lo: float) -> None:
    """The speed-dependent sink limit in the MILP: for σ_kj = 1, −v_z,k ≤ s_lo + c·(u_j·v_k − V_min)
    (``env.sink_row_parts``), relaxed by M' = c·V_min − s_lo − min v_z + c·|v_xy|max otherwise."""
    for k, j, col in sectors:
        (cz, cx, cy), lo = env.sink_row_parts(lim, 2.0 * math.pi * j / env.SECTORS)
        big = max(lo - vz_lo + lim.sink_per_speed * vb, 0.0)
        rows.add([layout.vel(k, 2), layout.vel(k, 0), layout.vel(k, 1), col], [cz, cx, cy, -big], lo - big, np.inf)


def build(scenario: Scenario, formulation: str = "mavplan", *, bounds: StepBounds | None = None,
          arrival_steps: tuple[int, ...] | None = None,
          intersample: frozenset[tuple[int, int]] = frozenset(),
          arc_cuts: frozenset[tuple[int, float, int]] = frozenset()) -> Model:
    """Build the MILP for ``scenario``.

    ``bounds`` (mavplan only) are valid per-step bounds; default: ``forward_bounds``.  ``arrival_steps`` are the
    candidate arrival steps (default 1..N); a single one fixes the arrival without a binary.  ``intersample``
    holds (k, box) pairs whose segment k→k+1 must stay beyond one face of box b at both ends
    (``segment_face``); ``arc_cuts`` (k, t, ±1) keep the arc of step k above the floor (+1) / below the ceiling
    (−1) at time t into the step.  With an envelope, its polygons and (minimum speed) sector binaries are rows too,
    and a speed-dependent sink limit one big-M row per sector binary.
    Raises ``ValueError`` when the bounds leave no arrival step.
    """
    if formulation not in FORMULATIONS:
        raise ValueError(f"unknown formulation {formulation!r}")
    pl = scenario.planner
    n, dt = pl.n_steps, pl.dt_s
    paper = formulation == "paper"
    lim = env.limits(scenario)
    goal = np.asarray(scenario.goal_pos_m, float)
    boxes = scenario.inflated_obstacles
    if paper:
        sb = box_bounds(scenario)
        big = _paper_big_m(scenario)
    else:
        sb = (forward_bounds(scenario) if bounds is None else bounds).intersect(box_bounds(scenario))
        big = 0.0
    lo, hi = sb.pos_lo_m.copy(), sb.pos_hi_m.copy()
    cand = tuple(range(1, n + 1)) if arrival_steps is None else tuple(sorted(set(arrival_steps)))
    if not paper:  # drop arrival steps whose bounds exclude the goal
        cand = tuple(k for k in cand if np.all(lo[k] <= goal + 1e-9) and np.all(hi[k] >= goal - 1e-9))
    if not cand:
        raise ValueError("no arrival step is reachable within the bounds")
    fixed = cand[0] if len(cand) == 1 else None
    if fixed is not None:
        lo[fixed] = np.maximum(lo[fixed], goal)
        hi[fixed] = np.minimum(hi[fixed], goal)
    beta_steps = () if fixed is not None else cand

    # --- which (step, box, face) need a binary; forced faces become bounds
    if paper:
        plan_sides = [(k, b, list(range(6))) for k in range(n + 1) for b in range(len(boxes))]
    else:
        while True:  # a forced face tightens a bound, which may force another box's face
            forced = force_faces(scenario, lo, hi)
            if forced is None:
                raise ValueError("some step cannot avoid an obstacle within the bounds")
            if not forced:
                break
        plan_sides = [(k, b, faces) for k in range(n + 1) for b in range(len(boxes))
                      if (faces := open_faces(boxes[b], lo[k], hi[k])) is not None]
    layout = Layout(n, len(boxes), beta_steps)
    for k, b, faces in plan_sides:
        for s in faces:
            layout.add_side(k, b, s)
    seg_cols: dict[tuple[int, int], list[tuple[int, int]]] = {}
    for k, b in sorted(intersample):
        if k + 1 <= n and (faces := _segment_faces(scenario, b, k, lo, hi, paper)) is not None:
            seg_cols[(k, b)] = [(s, layout.add_seg(k, b, s)) for s in faces]
    p0, v0 = initial_state(scenario)
    sectors = [] if lim.speed_min_xy_m_s is None else \
        [(k, j, layout.add_sector(k, j)) for k in range(1, n + 1) for j in env.sector_candidates(lim, v0[:2], (), k)]

    ncol = layout.n_cols
    cost = np.zeros(ncol)
    col_lo = np.zeros(ncol)
    col_hi = np.ones(ncol)
    integ = np.zeros(ncol, dtype=bool)
    for k in range(n + 1):
        for i in range(3):
            col_lo[layout.pos(k, i)], col_hi[layout.pos(k, i)] = lo[k, i], hi[k, i]
            col_lo[layout.vel(k, i)], col_hi[layout.vel(k, i)] = sb.vel_lo_m_s[k, i], sb.vel_hi_m_s[k, i]
    for k in range(n):
        for i in range(3):
            for col in (layout.acc_pos(k, i), layout.acc_neg(k, i)):
                cost[col] = 1.0
                col_hi[col] = lim.acc_max_m_s2[i]
    integ[layout.n_continuous:] = True
    col_lo[col_lo < -1e29] = -np.inf
    col_hi[col_hi > 1e29] = np.inf

    rows = Rows()
    dynamics_rows(layout, rows, (0, 1, 2), n, dt)
    if beta_steps:  # eq. (6) with Σβ = 1
        for k in beta_steps:
            for i in range(3):
                d_up = big if paper else max(hi[k, i] - goal[i], 0.0)
                d_dn = big if paper else max(goal[i] - lo[k, i], 0.0)
                beyond_row(rows, layout.pos(k, i), layout.beta(k), goal[i], -1, d_up)  # p − g ≤ D(1 − β)
                beyond_row(rows, layout.pos(k, i), layout.beta(k), goal[i], +1, d_dn)  # p − g ≥ −D(1 − β)
        rows.add([layout.beta(k) for k in beta_steps], [1.0] * len(beta_steps), 1.0, 1.0)

    def m_of(step: int, i: int, sg: int, face: float) -> float:
        return big if paper else (face - lo[step, i] if sg > 0 else hi[step, i] - face)

    for k, b, faces in plan_sides:  # eq. (11)
        for s in faces:
            i, sg = FACES[s]
            face = boxes[b].max_m[i] if sg > 0 else boxes[b].min_m[i]
            beyond_row(rows, layout.pos(k, i), layout.side(k, b, s), face, sg, m_of(k, i, sg, face), inverted=paper)
        cols = [layout.side(k, b, s) for s in faces]
        if paper:
            rows.add(cols, [1.0] * len(cols), -np.inf, len(cols) - 1.0)  # Σφ ≤ 5
        else:
            rows.add(cols, [1.0] * len(cols), 1.0, np.inf)  # Σ side ≥ 1
    for (k, b), pairs in seg_cols.items():  # inter-sample: both ends of step k beyond one common face of box b
        for s, col in pairs:
            i, sg = FACES[s]
            face = segment_face(scenario, b, s)
            for step in (k, k + 1):
                beyond_row(rows, layout.pos(step, i), col, face, sg, m_of(step, i, sg, face))
        rows.add([col for _, col in pairs], [1.0] * len(pairs), 1.0, np.inf)
    arc_cut_rows(layout, rows, scenario, arc_cuts)
    env.all_polygon_rows(lim, layout, rows, n)
    if sectors:  # minimum speed: u_j·v_k ≥ r − M(1 − σ_kj), Σ_j σ_kj ≥ 1
        u = np.stack([np.cos(2 * np.pi * np.arange(env.SECTORS) / env.SECTORS),
                      np.sin(2 * np.pi * np.arange(env.SECTORS) / env.SECTORS)], axis=1)
        r = lim.sector_radius_m_s
        vb = float(np.hypot(np.max(np.abs(sb.vel_lo_m_s[:, :2])), np.max(np.abs(sb.vel_hi_m_s[:, :2]))))
        per_step: dict[int, list[int]] = {}
        for k, j, col in sectors:
            rows.add([layout.vel(k, 0), layout.vel(k, 1), col], [u[j, 0], u[j, 1], -(r + vb)], -vb, np.inf)
            per_step.setdefault(k, []).append(col)
        if lim.sink_coupled:
            _sink_sector_rows(lim, layout, rows, sectors, vb, float(np.min(sb.vel_lo_m_s[1:, 2])))
        for k, cols in per_step.items():
            rows.add(cols, [1.0] * len(cols), 1.0, np.inf)
        if lim.along:
            _along_sector_rows(lim, layout, rows, sectors, n, vb, v0[:2])


    A = sparse.csr_matrix((rows.v, (rows.r, rows.c)), shape=(len(rows.lo), ncol))
    return Model(layout, cost, col_lo, col_hi, integ, A, np.asarray(rows.lo, float), np.asarray(rows.hi, float),
                 fixed, formulation, paper, frozenset(intersample))
