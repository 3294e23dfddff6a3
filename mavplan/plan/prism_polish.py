"""Polish a safe plan among polygons and cylinders: keep its choice of face, move everything else (one LP).

For each step and each piece the plan must avoid, fix the one face the plan is farthest beyond (and likewise
for each box): the MILP of ``mavplan.plan.prisms`` with every binary fixed is a linear program whose optimum
costs at most the plan's own cost (the plan satisfies it), and usually much less: a first plan around the boxes
that hold the pieces keeps away from the pieces' corners; the polished plan slides along their faces.  Repeated
with the faces the polished plan picks, while it gets cheaper and stays safe between the steps.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from mavplan.core.scenario import Scenario
from mavplan.core.trajectory import Trajectory
from mavplan.plan import model as milp
from mavplan.plan import boxes as solve  # the box planner: importing the dispatcher (solve) would be a circle
from mavplan.plan.layout import FACES


def one_face_each(scenario: Scenario, model: milp.Model, faces_of: list, traj: Trajectory) -> np.ndarray | None:
    """(n_binaries_total,) 0/1 for the binary columns after the continuous ones: per group, the face ``traj`` is
    farthest beyond; None when the model has binaries this does not know (sectors, between-step faces)."""
    lay = model.layout
    if getattr(lay, "sector_keys", None) or any(s >= 6 for _, _, s in lay.side_keys):
        return None
    pos = traj.pos_m
    boxes = scenario.inflated_obstacles
    best: dict[tuple, tuple[float, int]] = {}
    values = np.zeros(model.A.shape[1])
    for k, b, s in lay.side_keys:
        i, sg = FACES[s]
        slack = pos[k, i] - boxes[b].max_m[i] if sg > 0 else boxes[b].min_m[i] - pos[k, i]
        col = lay.side(k, b, s)
        if ("box", k, b) not in best or slack > best[("box", k, b)][0]:
            best[("box", k, b)] = (slack, col)
    n0 = lay.n_cols
    for j, (steps, nrm, off, gid) in enumerate(faces_of):
        slack = min(float(nrm @ pos[k]) - off for k in steps)
        if ("piece", gid) not in best or slack > best[("piece", gid)][0]:
            best[("piece", gid)] = (slack, n0 + j)
    if any(slack < -1e-6 for slack, _ in best.values()):
        return None
    for _, col in best.values():
        values[col] = 1.0
    return values


def polish(scenario: Scenario, model: milp.Model, faces_of: list, traj: Trajectory, time_limit_s: float,
           safe) -> Trajectory:  # noqa: ANN001 - safe: Trajectory -> bool (verified against the real shapes)
    """The cheapest safe plan found by fixing faces from ``traj`` and re-solving (at most 4 times)."""
    t_end = time.monotonic() + time_limit_s
    lay = model.layout
    ints = np.flatnonzero(model.integrality)
    for _ in range(4):
        left = t_end - time.monotonic()
        if left <= 0:
            break
        hot = one_face_each(scenario, model, faces_of, traj)
        if hot is None:
            break
        lo, hi = model.col_lo.copy(), model.col_hi.copy()
        beta_cols = {lay.beta(k) for k in getattr(lay, "beta_steps", ())}
        fix = np.array([c for c in ints if c not in beta_cols], int)  # the arrival step stays free
        lo[fix] = hi[fix] = hot[fix]
        res = solve.run_highs(replace(model, col_lo=lo, col_hi=hi), left)
        if res.x is None:
            break
        new = solve.to_trajectory(scenario, model, res, "feasible", traj.solve_time_s)
        if not new.objective < traj.objective * (1 - 1e-3) or not safe(new):
            break
        traj = new
    return traj
