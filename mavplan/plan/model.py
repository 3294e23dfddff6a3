"""The MILP of the paper (eqs. 6, 11, 14, 15) as arrays for HiGHS: the one place that knows the layout.

Decision vector (``Layout`` answers "which column is x at step k"), N = ``planner.n_steps``:

- ``pos[k, i]``, ``vel[k, i]`` for k = 0..N, axis i = x, y, z (continuous, ENU metres, m/s);
- ``acc_pos[k, i]``, ``acc_neg[k, i]`` for k = 0..N-1: the acceleration held over step k is
  ``acc_pos - acc_neg``, both in [0, a_max_i]; the objective (eq. 15 read as the L1 norm it means) is
  ``Σ_k Σ_i (acc_pos + acc_neg)`` = Σ |a| (at an optimum at most one of the pair is non-zero);
- ``beta[K]`` (binary) for each candidate arrival step K: β_K = 1 puts step K on the goal (eq. 6), Σβ = 1;
- ``side[k, b, s]`` (binary) for each step k, obstacle b and face s that the model keeps: 1 when step k lies
  beyond face s of the inflated box b.  Faces s = 0..5 are x ≥ max, x ≤ min, y ≥ max, y ≤ min, z ≥ max,
  z ≤ min (the order of eq. 11).  The paper writes φ = 1 − side with Σφ ≤ 5; ``formulation="paper"`` keeps
  exactly that form, ``"mavplan"`` uses Σ side ≥ 1 (the same set).

Rows: the double-integrator dynamics (eq. 14) exactly, arrival big-M rows (eq. 6), obstacle big-M rows (eq. 11)
and their "at least one face" rows, and optional inter-sample rows (both ends of step k beyond the same face).

``formulation="paper"`` is the literal model (corrected as the issue says: Σβ = 1, floor/ceiling, per-axis
|v| ≤ V_max and |a| ≤ a_max as bounds, boxes inflated by d): one constant big-M for every row, β for every step
1..N and six binaries for every step and box.  ``"mavplan"`` gets its per-step bounds from ``StepBounds``
(reachable sets, possibly under a cost cut-off); each big-M is then the smallest valid one, faces a step cannot
reach are dropped, boxes a step cannot touch have no binaries, and a box with a single reachable face becomes a
bound.  None of this removes a feasible point whose positions lie within the bounds, so the optimum is kept.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import sparse

from mavplan.core.scenario import Box, Scenario

FACES = ((0, +1), (0, -1), (1, +1), (1, -1), (2, +1), (2, -1))  # (axis, +1: beyond max, -1: below min)
FORMULATIONS = ("mavplan", "paper")


@dataclass(frozen=True)
class StepBounds:
    """Per-step bounds valid for every solution the model must keep.

    Shapes: ``pos_lo_m``, ``pos_hi_m``, ``vel_lo_m_s``, ``vel_hi_m_s`` are (N+1, 3).
    """

    pos_lo_m: np.ndarray
    pos_hi_m: np.ndarray
    vel_lo_m_s: np.ndarray
    vel_hi_m_s: np.ndarray

    def intersect(self, other: "StepBounds") -> "StepBounds":
        return StepBounds(
            np.maximum(self.pos_lo_m, other.pos_lo_m),
            np.minimum(self.pos_hi_m, other.pos_hi_m),
            np.maximum(self.vel_lo_m_s, other.vel_lo_m_s),
            np.minimum(self.vel_hi_m_s, other.vel_hi_m_s),
        )

    @property
    def empty(self) -> bool:
        return bool(np.any(self.pos_lo_m > self.pos_hi_m + 1e-9) or np.any(self.vel_lo_m_s > self.vel_hi_m_s + 1e-9))


_BANNER_DONE = False


def new_highs():  # noqa: ANN201 - highspy.Highs
    """A silent ``highspy.Highs`` (log off).  HiGHS prints a banner on stdout when the first instance of a
    process is made, before any option can be set; that one construction runs with stdout sent to /dev/null."""
    global _BANNER_DONE
    import os
    import sys

    import highspy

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


def initial_state(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """State (pos (3,), vel (3,)) at step 0: the start, or with eq. (5) the start moved one step at constant velocity."""
    p0 = np.asarray(scenario.start_pos_m, float)
    v0 = np.asarray(scenario.start_vel_m_s, float)
    if scenario.planner.predict_initial_state:
        p0 = p0 + scenario.planner.dt_s * v0
    return p0, v0


def forward_bounds(scenario: Scenario) -> StepBounds:
    """Per-axis reachable positions and velocities from the start under |a_i| ≤ a_max_i, |v_i| ≤ V_max.

    The extreme position at step k is reached by accelerating as early as possible (to +V_max, resp. −V_max)
    and never braking, which is what the greedy profile below does.  Floor and ceiling clip z.
    """
    pl = scenario.planner
    n, dt = pl.n_steps, pl.dt_s
    vmax = scenario.vehicle.v_max_m_s
    amax = np.asarray(scenario.vehicle.a_max_m_s2, float)
    p0, v0 = initial_state(scenario)
    out = {}
    for sign in (+1.0, -1.0):
        p = np.empty((n + 1, 3))
        v = np.empty((n + 1, 3))
        p[0], v[0] = p0, v0
        for k in range(n):
            a = np.clip((sign * vmax - v[k]) / dt, -amax, amax)
            p[k + 1] = p[k] + dt * v[k] + 0.5 * dt * dt * a
            v[k + 1] = np.clip(v[k] + dt * a, -vmax, vmax)
        out[sign] = (p, v)
    lo, hi = out[-1.0][0], out[+1.0][0]
    vlo, vhi = out[-1.0][1], out[+1.0][1]
    if pl.floor_z_m is not None:
        lo[:, 2] = np.maximum(lo[:, 2], pl.floor_z_m)
    if pl.ceiling_z_m is not None:
        hi[:, 2] = np.minimum(hi[:, 2], pl.ceiling_z_m)
    return StepBounds(lo, hi, vlo, vhi)


def box_bounds(scenario: Scenario) -> StepBounds:
    """Bounds that only state the fixed limits: |v| ≤ V_max, floor/ceiling, the initial state (no reachability)."""
    pl = scenario.planner
    n = pl.n_steps
    vmax = scenario.vehicle.v_max_m_s
    big = 1e30
    lo = np.full((n + 1, 3), -big)
    hi = np.full((n + 1, 3), big)
    if pl.floor_z_m is not None:
        lo[:, 2] = pl.floor_z_m
    if pl.ceiling_z_m is not None:
        hi[:, 2] = pl.ceiling_z_m
    vlo = np.full((n + 1, 3), -vmax)
    vhi = np.full((n + 1, 3), vmax)
    p0, v0 = initial_state(scenario)
    lo[0], hi[0], vlo[0], vhi[0] = p0, p0, v0, v0
    return StepBounds(lo, hi, vlo, vhi)


@dataclass
class Layout:
    """Column layout of the decision vector; every "which column is x at step k" lives here."""

    n_steps: int
    n_boxes: int
    beta_steps: tuple[int, ...] = ()
    side_keys: list[tuple[int, int, int]] = field(default_factory=list)  # (k, box, face) per binary; face 6+s: segment k→k+1

    def __post_init__(self) -> None:
        n = self.n_steps
        self._pos0 = 0
        self._vel0 = 3 * (n + 1)
        self._ap0 = 6 * (n + 1)
        self._am0 = self._ap0 + 3 * n
        self._beta0 = self._am0 + 3 * n
        self._beta_index = {k: self._beta0 + j for j, k in enumerate(self.beta_steps)}
        self._side0 = self._beta0 + len(self.beta_steps)
        self._side_index: dict[tuple[int, int, int], int] = {}

    @property
    def n_continuous(self) -> int:
        return self._beta0

    @property
    def n_cols(self) -> int:
        return self._side0 + len(self.side_keys)

    def pos(self, k: int, i: int) -> int:
        return self._pos0 + 3 * k + i

    def vel(self, k: int, i: int) -> int:
        return self._vel0 + 3 * k + i

    def acc_pos(self, k: int, i: int) -> int:
        return self._ap0 + 3 * k + i

    def acc_neg(self, k: int, i: int) -> int:
        return self._am0 + 3 * k + i

    def beta(self, k: int) -> int:
        return self._beta_index[k]

    def add_side(self, k: int, b: int, s: int) -> int:
        col = self._side0 + len(self.side_keys)
        self.side_keys.append((k, b, s))
        self._side_index[(k, b, s)] = col
        return col

    def add_seg(self, k: int, b: int, s: int) -> int:
        """A binary "steps k and k+1 both beyond face s of box b" (inter-sample avoidance)."""
        return self.add_side(k, b, 6 + s)

    def side(self, k: int, b: int, s: int) -> int | None:
        return self._side_index.get((k, b, s))

    def unpack(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(pos (N+1, 3), vel (N+1, 3), acc (N, 3)) from a solution vector x (n_cols,)."""
        n = self.n_steps
        pos = x[self._pos0:self._pos0 + 3 * (n + 1)].reshape(n + 1, 3)
        vel = x[self._vel0:self._vel0 + 3 * (n + 1)].reshape(n + 1, 3)
        acc = (x[self._ap0:self._ap0 + 3 * n] - x[self._am0:self._am0 + 3 * n]).reshape(n, 3)
        return pos.copy(), vel.copy(), acc

    def pack(self, pos: np.ndarray, vel: np.ndarray, acc: np.ndarray, arrival_step: int,
             sides: dict[tuple[int, int, int], float] | None = None) -> np.ndarray:
        """A full solution vector (n_cols,) from a trajectory (for warm starts); sides default to "beyond"."""
        x = np.zeros(self.n_cols)
        n = self.n_steps
        x[self._pos0:self._pos0 + 3 * (n + 1)] = np.asarray(pos).ravel()
        x[self._vel0:self._vel0 + 3 * (n + 1)] = np.asarray(vel).ravel()
        a = np.asarray(acc).ravel()
        x[self._ap0:self._ap0 + 3 * n] = np.maximum(a, 0.0)
        x[self._am0:self._am0 + 3 * n] = np.maximum(-a, 0.0)
        for k, col in self._beta_index.items():
            x[col] = 1.0 if k == arrival_step else 0.0
        for key, col in self._side_index.items():
            x[col] = (sides or {}).get(key, 0.0)
        return x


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

    def to_highs(self, highs) -> None:  # noqa: ANN001 - highspy.Highs, imported by the caller
        """Pass the model to a ``highspy.Highs`` instance."""
        import highspy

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


class _Rows:
    def __init__(self) -> None:
        self.r: list[int] = []
        self.c: list[int] = []
        self.v: list[float] = []
        self.lo: list[float] = []
        self.hi: list[float] = []

    def add(self, cols: list[int], vals: list[float], lo: float, hi: float) -> None:
        row = len(self.lo)
        self.r.extend([row] * len(cols))
        self.c.extend(cols)
        self.v.extend(vals)
        self.lo.append(lo)
        self.hi.append(hi)


def open_faces(box: Box, lo: np.ndarray, hi: np.ndarray) -> list[int] | None:
    """Faces of ``box`` that a point of the bound box [lo, hi] (3,) can be beyond; None when every point of
    it is beyond one face already (the box needs no constraint there).  An empty list: it cannot avoid the box."""
    faces = []
    for s, (i, sg) in enumerate(FACES):
        face = box.max_m[i] if sg > 0 else box.min_m[i]
        if (sg > 0 and lo[i] >= face) or (sg < 0 and hi[i] <= face):
            return None
        if (sg > 0 and hi[i] >= face) or (sg < 0 and lo[i] <= face):
            faces.append(s)
    return faces


def force_faces(scenario: Scenario, lo: np.ndarray, hi: np.ndarray) -> bool | None:
    """Turn each (step, inflated box) with a single reachable face into a bound, in place on lo, hi (N+1, 3).

    True: some bound changed; False: none did; None: some step cannot avoid some box (or the bounds are empty).
    """
    changed = False
    boxes = scenario.inflated_obstacles
    for k in range(lo.shape[0]):
        for box in boxes:
            faces = open_faces(box, lo[k], hi[k])
            if faces is None:
                continue
            if not faces:
                return None
            if len(faces) == 1:
                i, sg = FACES[faces[0]]
                if sg > 0:
                    lo[k, i] = box.max_m[i]
                else:
                    hi[k, i] = box.min_m[i]
                changed = True
    if np.any(lo > hi + 1e-9):
        return None
    return changed


def segment_face(scenario: Scenario, b: int, s: int) -> float:
    """The face of box b that both ends of a step must be beyond for the step's arc to miss the real box.

    The inflated face, unless the margin is thinner than the arc's largest bulge a_max_i·dt²/8 off its chord:
    then the real face moved out by that bulge.
    """
    i, sg = FACES[s]
    real = scenario.obstacles[b]
    d = scenario.planner.safety_margin_m
    bulge = scenario.vehicle.a_max_m_s2[i] * scenario.planner.dt_s ** 2 / 8.0 + 1e-6
    off = max(d, bulge)
    return real.max_m[i] + off if sg > 0 else real.min_m[i] - off


def _paper_big_m(scenario: Scenario) -> float:
    """The literal model's one big constant (M = D): ten times the size of the scene, at least 1000 m."""
    pts = [scenario.start_pos_m, scenario.goal_pos_m]
    for b in scenario.obstacles:
        pts += [b.min_m, b.max_m]
    p = np.asarray(pts, float)
    span = float(np.max(p.max(axis=0) - p.min(axis=0)))
    reach = scenario.vehicle.v_max_m_s * scenario.planner.n_steps * scenario.planner.dt_s
    return max(1000.0, 10.0 * (span + reach))


def build(scenario: Scenario, formulation: str = "mavplan", *, bounds: StepBounds | None = None,
          arrival_steps: tuple[int, ...] | None = None,
          intersample: frozenset[tuple[int, int]] = frozenset(),
          arc_cuts: frozenset[tuple[int, float, int]] = frozenset()) -> Model:
    """Build the MILP for ``scenario``.

    ``bounds`` (mavplan only) are valid per-step bounds; default: ``forward_bounds``.  ``arrival_steps`` are the
    candidate arrival steps (default 1..N); a single one fixes the arrival without a binary.  ``intersample``
    holds (k, box) pairs whose segment k→k+1 must stay beyond one face of the inflated box at both ends;
    ``arc_cuts`` (k, t, ±1) keep the arc of step k above the floor (+1) / below the ceiling (−1) at time t into
    the step: z_k + t·v_k + t²/2·a_k, a linear row that every plan whose arcs respect the floor satisfies.
    Raises ``ValueError`` when the bounds leave no arrival step.
    """
    if formulation not in FORMULATIONS:
        raise ValueError(f"unknown formulation {formulation!r}")
    pl = scenario.planner
    n, dt = pl.n_steps, pl.dt_s
    paper = formulation == "paper"
    amax = np.asarray(scenario.vehicle.a_max_m_s2, float)
    goal = np.asarray(scenario.goal_pos_m, float)
    boxes = scenario.inflated_obstacles
    if paper:
        sb = box_bounds(scenario)
        big = _paper_big_m(scenario)
    else:
        sb = forward_bounds(scenario).intersect(box_bounds(scenario)) if bounds is None else \
            bounds.intersect(box_bounds(scenario))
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
    seg_pairs: list[tuple[int, int]] = []
    seg_cols: dict[tuple[int, int], list[tuple[int, int]]] = {}
    for k, b in sorted(intersample):
        if k + 1 > n:
            continue
        box = boxes[b]
        faces = []
        free = False
        for s, (i, sg) in enumerate(FACES):
            face = segment_face(scenario, b, s)
            both_lo, both_hi = min(lo[k, i], lo[k + 1, i]), max(hi[k, i], hi[k + 1, i])
            if not paper and ((sg > 0 and both_lo >= face) or (sg < 0 and both_hi <= face)):
                free = True
                break
            if paper or (sg > 0 and min(hi[k, i], hi[k + 1, i]) >= face) or \
                    (sg < 0 and max(lo[k, i], lo[k + 1, i]) <= face):
                faces.append(s)
        if free:
            continue
        if not faces:
            raise ValueError(f"segment {k}->{k + 1} cannot stay beyond one face of obstacle {b}")
        seg_pairs.append((k, b))
        seg_cols[(k, b)] = [(s, layout.add_seg(k, b, s)) for s in faces]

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
                col_hi[col] = amax[i]
    integ[layout.n_continuous:] = True
    col_lo[col_lo < -1e29] = -np.inf
    col_hi[col_hi > 1e29] = np.inf

    rows = _Rows()
    h2 = 0.5 * dt * dt
    for k in range(n):  # eq. (14)
        for i in range(3):
            rows.add([layout.pos(k + 1, i), layout.pos(k, i), layout.vel(k, i), layout.acc_pos(k, i),
                      layout.acc_neg(k, i)], [1.0, -1.0, -dt, -h2, h2], 0.0, 0.0)
            rows.add([layout.vel(k + 1, i), layout.vel(k, i), layout.acc_pos(k, i), layout.acc_neg(k, i)],
                     [1.0, -1.0, -dt, dt], 0.0, 0.0)
    if beta_steps:  # eq. (6) with Σβ = 1
        for k in beta_steps:
            bc = layout.beta(k)
            for i in range(3):
                pc = layout.pos(k, i)
                d_up = big if paper else max(hi[k, i] - goal[i], 0.0)
                d_dn = big if paper else max(goal[i] - lo[k, i], 0.0)
                rows.add([pc, bc], [1.0, d_up], -np.inf, goal[i] + d_up)   # p - g ≤ D(1 - β)
                rows.add([pc, bc], [1.0, -d_dn], goal[i] - d_dn, np.inf)   # p - g ≥ -D(1 - β)
        rows.add([layout.beta(k) for k in beta_steps], [1.0] * len(beta_steps), 1.0, 1.0)

    def face_rows(k: int, b: int, faces: list[int], pos_step: int) -> None:
        box = boxes[b]
        for s in faces:
            i, sg = FACES[s]
            sc = layout.side(k, b, s)
            pc = layout.pos(pos_step, i)
            face = box.max_m[i] if sg > 0 else box.min_m[i]
            if paper:  # x - face ≥ -M φ  (φ = column)
                if sg > 0:
                    rows.add([pc, sc], [1.0, big], face, np.inf)
                else:
                    rows.add([pc, sc], [1.0, -big], -np.inf, face)
            elif sg > 0:  # x ≥ face - M (1 - side)
                m = face - lo[pos_step, i]
                if m > 0:
                    rows.add([pc, sc], [1.0, -m], face - m, np.inf)
            else:  # x ≤ face + M (1 - side)
                m = hi[pos_step, i] - face
                if m > 0:
                    rows.add([pc, sc], [1.0, m], -np.inf, face + m)

    for k, b, faces in plan_sides:  # eq. (11)
        face_rows(k, b, faces, k)
        cols = [layout.side(k, b, s) for s in faces]
        if paper:
            rows.add(cols, [1.0] * len(cols), -np.inf, len(cols) - 1.0)  # Σφ ≤ 5
        else:
            rows.add(cols, [1.0] * len(cols), 1.0, np.inf)  # Σ side ≥ 1
    for k, b in seg_pairs:  # inter-sample: both ends of step k beyond one common face of box b
        box = boxes[b]
        cols = []
        for s, col in seg_cols[(k, b)]:
            i, sg = FACES[s]
            face = segment_face(scenario, b, s)
            for step in (k, k + 1):
                pc = layout.pos(step, i)
                if paper:
                    if sg > 0:
                        rows.add([pc, col], [1.0, -big], face - big, np.inf)
                    else:
                        rows.add([pc, col], [1.0, big], -np.inf, face + big)
                elif sg > 0:
                    m = face - lo[step, i]
                    if m > 0:
                        rows.add([pc, col], [1.0, -m], face - m, np.inf)
                else:
                    m = hi[step, i] - face
                    if m > 0:
                        rows.add([pc, col], [1.0, m], -np.inf, face + m)
            cols.append(col)
        rows.add(cols, [1.0] * len(cols), 1.0, np.inf)

    for k, t, sign in sorted(arc_cuts):
        cols = [layout.pos(k, 2), layout.vel(k, 2), layout.acc_pos(k, 2), layout.acc_neg(k, 2)]
        vals = [1.0, t, 0.5 * t * t, -0.5 * t * t]
        if sign > 0 and pl.floor_z_m is not None:
            rows.add(cols, vals, pl.floor_z_m, np.inf)
        elif sign < 0 and pl.ceiling_z_m is not None:
            rows.add(cols, vals, -np.inf, pl.ceiling_z_m)

    A = sparse.csr_matrix((rows.v, (rows.r, rows.c)), shape=(len(rows.lo), ncol))
    return Model(layout, cost, col_lo, col_hi, integ, A, np.asarray(rows.lo, float), np.asarray(rows.hi, float),
                 fixed, formulation, paper, frozenset(intersample))
