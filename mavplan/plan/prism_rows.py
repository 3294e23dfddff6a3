"""The rows HiGHS's MILP needs for polygons and cylinders, written once (``mavplan.plan.prisms`` and
``mavplan.plan.prism_lazy`` build every model with them).

For every step k and every convex piece it can reach, the piece's avoidance over its half-spaces
``n_f · p >= c_f + d`` (d the solid's margin, ``Scenario.solid_margin_of``):

    n_f · p_k >= c_f + d - M_f (1 - s_kf),   Σ_f s_kf >= 1,   M_f = c_f + d - min over step k's reach of n_f · p

(``s`` binary, the reach box being the per-step position bounds of the model).  A piece that step k cannot
reach needs no row; a face step k cannot get beyond has no binary; a single reachable face is a plain row.
A between-step rule (k, solid, piece) keeps steps k and k+1 beyond one common face of the real piece moved out
by max(d, bulge), the arc's bulge ``(|n_x| a_x + |n_y| a_y + |n_z| a_z)·dt²/8``.  Also the two valid cost rows
(closed-form arrival bound, a proved lower bound) and the solution vector of a known plan (HiGHS's start).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy import sparse

from mavplan.core.obstacles import label
from mavplan.core.scenario import Scenario
from mavplan.core.shapes import Prism
from mavplan.core.trajectory import Trajectory
from mavplan.plan import model as milp
from mavplan.plan.layout import FACES


def _range(normals: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(min, max) over the box [lo, hi] (3,) of n_f · p for each normal (F, 3)."""
    pos, neg = np.clip(normals, 0, None), np.clip(normals, None, 0)
    return pos @ lo + neg @ hi, pos @ hi + neg @ lo


def _bulge(normals: np.ndarray, amax: np.ndarray, dt: float) -> np.ndarray:
    """(F,) the largest distance the arc of a step gets past its chord along each face normal."""
    return np.abs(normals) @ amax * dt * dt / 8.0 + 1e-6


def add_solids(scenario: Scenario, model: milp.Model, intersample: frozenset[tuple[int, int, int]] = frozenset(),
               pieces: dict[tuple[int, int], frozenset[int] | None] | None = None) -> tuple[milp.Model, list]:
    """``model`` with the avoidance rows of the solids' grown pieces, and the (k, solid, piece) inter-sample rows.

    ``pieces``: the (solid, piece) pairs to avoid, each at the steps given (None: at every step), None: all of
    them; leaving pieces or steps out relaxes the problem.
    Returns (the extended model, per binary added: (its steps, the face normal (3,), the offset, its group)).
    Raises ``ValueError`` when a step can reach no face of a piece it must avoid (then no plan exists within the
    bounds).
    """
    lay = model.layout
    n = scenario.planner.n_steps
    amax = np.asarray(scenario.vehicle.a_max_m_s2, float)
    cols_p = np.array([[lay.pos(k, i) for i in range(3)] for k in range(n + 1)])
    lo, hi = model.col_lo[cols_p], model.col_hi[cols_p]
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise ValueError("the per-step position bounds are not finite")
    n0 = model.A.shape[1]
    r, c, v, rlo, rhi = [], [], [], [], []
    n_new = 0
    faces_of: list[tuple[tuple[int, ...], np.ndarray, float, int]] = []  # per new binary: steps, normal, offset, group

    def row(entries: list[tuple[int, float]], low: float) -> None:
        k = len(rlo)
        for col, val in entries:
            r.append(k)
            c.append(col)
            v.append(val)
        rlo.append(low)
        rhi.append(np.inf)

    def avoid(steps: tuple[int, ...], normals: np.ndarray, offs: np.ndarray, what: str) -> None:
        nonlocal n_new
        mins = [(_range(normals, lo[k], hi[k])) for k in steps]
        if np.any(np.all([mn >= offs for mn, _ in mins], axis=0)):
            return  # every reachable point of the step(s) is beyond one face already
        ok = np.all([mx >= offs for _, mx in mins], axis=0)
        faces = np.nonzero(ok)[0]
        if not len(faces):
            raise ValueError(f"step {steps[0]} cannot get beyond any face of {what}")
        one = len(faces) == 1
        sel = []
        gid = len(rlo)  # the group: the binaries of one step (or step pair) and one piece
        for f in faces:
            col = None if one else n0 + n_new
            if not one:
                n_new += 1
                sel.append(col)
                faces_of.append((steps, normals[f], float(offs[f]), gid))
            for (mn, _), k in zip(mins, steps):
                big = offs[f] - mn[f]
                if big <= 0:
                    continue
                ent = [(int(cols_p[k, i]), float(normals[f, i])) for i in range(3) if normals[f, i] != 0.0]
                row(ent if one else ent + [(col, -big)], offs[f] if one else offs[f] - big)
        if sel:
            row([(col, 1.0) for col in sel], 1.0)

    for s, solid in enumerate(scenario.solids):
        name = label(f"obstacle {len(scenario.obstacles) + s}", solid.name)
        d = scenario.solid_margin_of(s)
        for j, piece in enumerate(solid.pieces):
            if pieces is not None and (s, j) not in pieces:
                continue
            at = None if pieces is None else pieces[(s, j)]
            normals, offs = piece.inflated(d).faces
            plo, phi = piece.inflated(d).bounds_m
            near = np.nonzero(np.all((hi > plo) & (lo < phi), axis=1))[0]
            for k in near if at is None else [k for k in near if k in at]:
                avoid((int(k),), normals, offs, name)
    for k, s, j in sorted(intersample):
        if k + 1 > n:
            continue
        real: Prism = scenario.solids[s].pieces[j]
        normals, offs = real.faces
        offs = offs + np.maximum(scenario.solid_margin_of(s), _bulge(normals, amax, scenario.planner.dt_s))
        avoid((k, k + 1), normals, offs, label(f"obstacle {len(scenario.obstacles) + s}", scenario.solids[s].name))

    ncol = n0 + n_new
    extra = sparse.csr_matrix((v, (r, c)), shape=(len(rlo), ncol))
    a = sparse.vstack([sparse.hstack([model.A, sparse.csr_matrix((model.A.shape[0], n_new))]), extra]).tocsr()
    return replace(
        model, A=a,
        cost=np.concatenate([model.cost, np.zeros(n_new)]),
        col_lo=np.concatenate([model.col_lo, np.zeros(n_new)]),
        col_hi=np.concatenate([model.col_hi, np.ones(n_new)]),
        integrality=np.concatenate([model.integrality, np.ones(n_new, dtype=bool)]),
        row_lo=np.concatenate([model.row_lo, rlo]), row_hi=np.concatenate([model.row_hi, rhi]),
    ), faces_of


def arrival_bound_row(scenario: Scenario, model: milp.Model) -> milp.Model:
    """``model`` plus the valid row  Σ|a| >= Σ_K β_K · LB_K, LB_K the closed-form bound of arriving at step K.

    p_K = p_0 + K·T·v_0 + T²·Σ_j (K−j−½)·a_j with every weight at most K−½, so each axis needs
    Σ|a_i| >= |g_i − p_0,i − K·T·v_0,i| / (T²·(K−½)).  Without it the relaxation spreads β over the arrival
    steps and HiGHS's bound stays near 0; with it the root bound is at least min_K LB_K.
    """
    lay = model.layout
    steps = tuple(getattr(lay, "beta_steps", ()))
    if not steps:
        return model
    n, dt = lay.n_steps, scenario.planner.dt_s
    p0 = np.array([model.col_lo[lay.pos(0, i)] for i in range(3)])  # step 0 is fixed: its bounds are the state
    v0 = np.array([model.col_lo[lay.vel(0, i)] for i in range(3)])
    g = np.asarray(scenario.goal_pos_m, float)
    lbs = [float(np.sum(np.abs(g - p0 - k * dt * v0))) / (dt * dt * (k - 0.5)) for k in steps]
    cols = [lay.acc_pos(k, i) for k in range(n) for i in range(3)] + \
        [lay.acc_neg(k, i) for k in range(n) for i in range(3)] + [lay.beta(k) for k in steps]
    vals = [1.0] * (6 * n) + [-lb for lb in lbs]
    row = sparse.csr_matrix((vals, ([0] * len(cols), cols)), shape=(1, model.A.shape[1]))
    return replace(model, A=sparse.vstack([model.A, row]).tocsr(), row_lo=np.append(model.row_lo, 0.0),
                   row_hi=np.append(model.row_hi, np.inf))


def cost_row(model: milp.Model, lower: float) -> milp.Model:
    """``model`` plus the row Σ|a| >= ``lower`` (valid when ``lower`` bounds every plan's cost)."""
    lay = model.layout
    n = lay.n_steps
    cols = [lay.acc_pos(k, i) for k in range(n) for i in range(3)] + \
        [lay.acc_neg(k, i) for k in range(n) for i in range(3)]
    row = sparse.csr_matrix(([1.0] * len(cols), ([0] * len(cols), cols)), shape=(1, model.A.shape[1]))
    return replace(model, A=sparse.vstack([model.A, row]).tocsr(), row_lo=np.append(model.row_lo, lower),
                   row_hi=np.append(model.row_hi, np.inf))


def start_vector(scenario: Scenario, model: milp.Model, faces_of: list, traj: Trajectory) -> np.ndarray | None:
    """The solution vector (n_cols,) of ``traj`` in ``model`` (binaries: the faces each step is beyond)."""
    lay = model.layout
    if getattr(lay, "sector_keys", None) or traj.arrival_step not in (tuple(lay.beta_steps) or
                                                                        (model.fixed_arrival,)):
        return None
    pos = traj.pos_m
    boxes = scenario.inflated_obstacles
    sides = {}
    for k, b, s in lay.side_keys:
        if s < 6:
            i, sg = FACES[s]
            face = boxes[b].max_m[i] if sg > 0 else boxes[b].min_m[i]
            sides[(k, b, s)] = float(pos[k, i] >= face - 1e-7 if sg > 0 else pos[k, i] <= face + 1e-7)
    x = lay.pack(pos, traj.vel_m_s, traj.acc_m_s2, traj.arrival_step, sides)[:lay.n_cols]
    extra = [float(all(nrm @ pos[k] >= off - 1e-7 for k in steps)) for steps, nrm, off, _ in faces_of]
    x = np.concatenate([x, extra])
    return x if len(x) == model.A.shape[1] else None
