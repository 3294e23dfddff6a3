"""Planning around polygon and cylinder obstacles (``Scenario.solids``) with HiGHS's MILP.

The exact search of ``mavplan.plan.search`` branches on axis-aligned faces, one axis per node LP; a prism's
faces couple x and y, so scenarios with solids are solved here: HiGHS's MILP on the tightened model of
``mavplan.plan.model`` (dynamics, limits, floor/ceiling, arrival, boxes), plus, for every step k and every
convex piece it can reach, the piece's avoidance written over its half-spaces ``n_f · p >= c_f + d``:

    n_f · p_k >= c_f + d - M_f (1 - s_kf),   Σ_f s_kf >= 1,   M_f = c_f + d - min over step k's reach of n_f · p

(``s`` binary, the reach box being the per-step position bounds of the model).  A piece that step k cannot
reach needs no row; a face step k cannot get beyond has no binary; a single reachable face is a plain row.
After each solve the plan is checked against the *real* shapes (``mavplan.core.obstacles.plan_problems``: the
exact circle of a cylinder, the exact pieces of a polygon); a segment or arc that cuts one adds, for that step
and piece, "steps k and k+1 both beyond one common face", the face moved out by max(d, bulge) with the arc's
bulge ``(|n_x| a_x + |n_y| a_y + |n_z| a_z)·dt²/8`` (so the arc between two such steps misses the real piece),
and the MILP is solved again, at most ``MAX_LAZY_ROUNDS`` times.  Like the box rule this is sufficient, not
necessary, so a plan it cannot find is ``UnsafePlanError``, not a claim of infeasibility.
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Callable

import numpy as np
from scipy import sparse

from mavplan.core.obstacles import label, plan_problems
from mavplan.core.scenario import Scenario, check_start_envelope
from mavplan.core.shapes import Prism
from mavplan.core.trajectory import Trajectory
from mavplan.errors import InfeasibleError, NoSolutionError, UnsafePlanError
from mavplan.plan import model as milp
from mavplan.plan import boxes as solve, verify
from mavplan.plan.layout import FACES
from mavplan.plan.prism_bounds import box_plan, lower_bound
from mavplan.plan.prism_polish import polish

MAX_LAZY_ROUNDS = solve.MAX_LAZY_ROUNDS
WARM_FRACTION = 0.25
"""Share of the time limit the first plan (around boxes that hold the pieces, by the exact box search) may take."""
BOUND_FRACTION = 0.15
RESERVE_FRACTION = 0.08
"""Share of the time limit kept back from HiGHS for loading its model and verifying its plan."""
POLISH_FRACTION = 0.15
"""Share of the time limit the polishing LPs of the first plan may take (``mavplan.plan.prism_polish``)."""
MILP_MAX_BINARIES = 100_000
"""Above this, HiGHS is not run after the polish: at 5 km, 130k binaries ran 97-107 s on a 60 s limit."""
"""Share of the time limit the polishing LPs of the first plan may take (``mavplan.plan.prism_polish``)."""
"""Share of the time limit kept back from HiGHS for loading its model and verifying its plan."""
"""Share of the time limit the lower bound (the box search on boxes inside the pieces) may take."""
"""Share of the time limit the first plan (around boxes that hold the pieces, by the exact box search) may take."""


def _range(normals: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(min, max) over the box [lo, hi] (3,) of n_f · p for each normal (F, 3)."""
    pos, neg = np.clip(normals, 0, None), np.clip(normals, None, 0)
    return pos @ lo + neg @ hi, pos @ hi + neg @ lo


def _bulge(normals: np.ndarray, amax: np.ndarray, dt: float) -> np.ndarray:
    """(F,) the largest distance the arc of a step gets past its chord along each face normal."""
    return np.abs(normals) @ amax * dt * dt / 8.0 + 1e-6


def add_solids(scenario: Scenario, model: milp.Model, intersample: frozenset[tuple[int, int, int]] = frozenset()
               ) -> tuple[milp.Model, list]:
    """``model`` with the avoidance rows of every solid's grown pieces, and the (k, solid, piece) inter-sample rows.

    Returns (the extended model, per binary added: (its steps, the face normal (3,), the offset, its group)).
    Raises ``ValueError`` when a step can reach no face of a piece it must avoid (then no plan exists within the
    bounds).
    """
    lay = model.layout
    n = scenario.planner.n_steps
    d = scenario.planner.safety_margin_m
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
        for j, piece in enumerate(solid.pieces):
            normals, offs = piece.inflated(d).faces
            plo, phi = piece.inflated(d).bounds_m
            near = np.nonzero(np.all((hi > plo) & (lo < phi), axis=1))[0]
            for k in near:
                avoid((int(k),), normals, offs, name)
    for k, s, j in sorted(intersample):
        if k + 1 > n:
            continue
        real: Prism = scenario.solids[s].pieces[j]
        normals, offs = real.faces
        offs = offs + np.maximum(d, _bulge(normals, amax, scenario.planner.dt_s))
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


def plan_with_solids(scenario: Scenario, time_limit_s: float = 60.0, quiet: bool = False, *,
                     stats: Callable[[dict], None] | None = None) -> Trajectory:
    """Plan ``scenario`` (which has solids) with HiGHS's MILP, verified against the real shapes; see the module."""
    t0 = time.monotonic()
    deadline = t0 + time_limit_s
    progress = solve.Progress(quiet, f"{scenario.name}: ", t0=t0)
    check_start_envelope(scenario)  # exit 9 before solving, as for boxes
    steps = solve.reachability_check(scenario)
    boxes_only = replace(scenario, solids=())
    box_cuts: set[tuple[int, int]] = set()
    arc_cuts: set[tuple[int, float, int]] = set()
    solid_cuts: set[tuple[int, int, int]] = set()
    info: dict = {"formulation": "mavplan", "method": "HiGHS MILP (prisms)", "n_steps": scenario.planner.n_steps,
                  "lazy_rounds": 0}
    last = ""
    warm = box_plan(scenario, WARM_FRACTION * time_limit_s)
    if warm is not None:
        info["first_feasible_s"] = time.monotonic() - t0
        progress.say(f"first plan {warm.objective:.4f}: around the boxes that hold the pieces", force=True)
    lower = lower_bound(scenario, min(BOUND_FRACTION * time_limit_s, max(deadline - time.monotonic(), 0.01)))
    progress.say(f"lower bound {lower:.4f}", force=True)
    bound0 = 0.0  # the bound proved before any inter-sample rule (the rules are not in the user's problem)

    def done(traj: Trajectory) -> Trajectory:
        info.update(objective=traj.objective, gap=traj.mip_gap, status=traj.status, solve_time_s=traj.solve_time_s,
                    proof_s=traj.solve_time_s if traj.status == "optimal" else None)
        if stats is not None:
            stats(info)
        return traj

    def fallback(why: str) -> Trajectory:
        """The first plan (safe by construction, verified here), with its gap to the best bound proved."""
        assert warm is not None
        bound = max(bound0, lower)
        gap = max(0.0, (warm.objective - bound) / max(warm.objective, 1e-9))
        traj = replace(warm, mip_gap=gap, status="optimal" if gap <= solve.MIP_REL_GAP else "feasible",
                       solve_time_s=time.monotonic() - t0)
        verify.check(scenario, traj)
        progress.say(f"{why}: the first plan, gap {traj.mip_gap:.2%} to the bound", force=True)
        info["method"] = "box search (first plan)"
        return done(traj)

    if warm is not None and warm.objective <= lower * (1 + solve.MIP_REL_GAP) + 1e-9:
        traj = replace(warm, mip_gap=max(0.0, (warm.objective - lower) / max(warm.objective, 1e-9)),
                       status="optimal", solve_time_s=time.monotonic() - t0)
        if verify.verify(scenario, traj).ok:  # the first plan meets the lower bound: proven, no MILP needed
            progress.say(f"the first plan meets the lower bound {lower:.4f}: optimal", force=True)
            info["method"] = "box search (first plan = lower bound)"
            return done(traj)
    for _round in range(MAX_LAZY_ROUNDS + 1):
        remaining = deadline - time.monotonic()
        if remaining <= 0.05 * time_limit_s and warm is not None:
            return fallback("time is up")
        if remaining <= 0:
            raise NoSolutionError(f"{scenario.name}: no feasible plan found within the time limit of "
                                  f"{time_limit_s:g} s")
        try:
            model = milp.build(scenario, "mavplan", arrival_steps=steps, intersample=frozenset(box_cuts),
                               arc_cuts=frozenset(arc_cuts))
            model, faces_of = add_solids(scenario, model, frozenset(solid_cuts))
            model = cost_row(arrival_bound_row(scenario, model), lower)
        except ValueError as exc:
            if warm is not None:
                return fallback("no plan keeps the cut steps beyond one common face")
            if box_cuts or solid_cuts:
                raise UnsafePlanError(f"{scenario.name}: no plan keeps both ends of the cut steps beyond one face "
                                      f"(last: {last}); try a smaller dt_s") from None
            raise InfeasibleError(f"{scenario.name}: infeasible before solving: {exc}") from None
        info.update(n_cols=int(model.A.shape[1]), n_binaries=model.n_binaries, n_rows=model.n_rows,
                    solid_binaries=len(faces_of))
        started = time.monotonic()
        if _round == 0 and warm is not None:  # slide the first plan along the faces it chose (LPs)
            polished = polish(scenario, model, faces_of, warm, POLISH_FRACTION * time_limit_s,
                              safe=lambda tr: verify.verify(scenario, tr).ok)
            if polished.objective < warm.objective:
                progress.say(f"first plan polished: {warm.objective:.4f} -> {polished.objective:.4f}", force=True)
                warm = polished
        if warm is not None and model.n_binaries > MILP_MAX_BINARIES:  # HiGHS's presolve alone would overrun
            return fallback(f"the MILP has {model.n_binaries} binaries, too many to improve on it in time")
        x0 = None if warm is None else start_vector(scenario, model, faces_of, warm)
        # building the rows took some of the time; passing the model to HiGHS and checking its plan take more
        remaining = deadline - time.monotonic() - RESERVE_FRACTION * time_limit_s
        if remaining <= 0.05 * time_limit_s and warm is not None:
            remaining = 0.01  # no time left for HiGHS: the first plan, with the gap to the lower bound
        res = solve.run_highs(model, max(remaining, 0.01), progress, start=x0)
        bound = max(res.bound if np.isfinite(res.bound) else 0.0, lower)
        if _round == 0:
            bound0 = bound
        if res.first_feasible_s is not None and info.get("first_feasible_s") is None:
            info["first_feasible_s"] = started - t0 + res.first_feasible_s
        if res.status == "infeasible" and (box_cuts or solid_cuts) and warm is not None:
            return fallback("no plan keeps the cut steps beyond one common face")
        if res.status == "infeasible" and (box_cuts or solid_cuts):
            raise UnsafePlanError(f"{scenario.name}: every plan found cuts an obstacle between steps and none keeps "
                                  f"both ends of the cut steps beyond one face (last: {last}); try a smaller dt_s")
        if res.x is None and res.status == "stopped" and warm is not None:  # time is up: the box plan, gap to the bound
            traj = replace(warm, mip_gap=(warm.objective - bound) / max(warm.objective, 1e-9), status="feasible",
                           solve_time_s=time.monotonic() - t0)
        else:
            solve._raise_for(scenario, res, time_limit_s)
            traj = solve.to_trajectory(scenario, model, res, "optimal" if res.status == "optimal" else "feasible",
                                       time.monotonic() - t0)
        if traj.objective > 1e-9:  # the gap to the best bound known (HiGHS's, or the relaxation's)
            traj = replace(traj, mip_gap=float(min(traj.mip_gap if np.isfinite(traj.mip_gap) else 1.0,
                                                   max(0.0, (traj.objective - bound) / traj.objective))))
        if _round == 0 and traj.mip_gap <= solve.MIP_REL_GAP:
            traj = replace(traj, status="optimal")
        if _round > 0 and traj.objective > 1e-9:  # optimal only under the rules added: the gap is to bound0
            gap = max(traj.mip_gap, (traj.objective - bound0) / traj.objective)
            traj = replace(traj, mip_gap=float(gap), status="optimal" if gap <= solve.MIP_REL_GAP else "feasible")
        rep = verify.verify(boxes_only, traj)
        problems, cuts = plan_problems(scenario.solids, scenario.planner.safety_margin_m, traj.pos_m, traj.vel_m_s,
                                       traj.acc_m_s2, traj.dt_s, first_index=len(scenario.obstacles))
        if rep.ok and not problems:
            if warm is not None and warm.objective < traj.objective:  # the rules added cost more than it
                return fallback("the first plan is cheaper than the plan under the between-step rules")
            return done(traj)
        solid_only_cuts = len(problems) == len({(k, s) for k, s, _ in cuts})
        new = (set(rep.cuts) - box_cuts, set(rep.arc_cuts) - arc_cuts, set(cuts) - solid_cuts)
        if (rep.problems and not rep.only_between_steps) or not solid_only_cuts or not any(new):
            raise UnsafePlanError(f"{scenario.name}: plan fails the safety verification: "
                                  f"{(list(rep.problems) + problems)[0]}")
        last = (list(rep.problems) + problems)[0]
        progress.say(f"{sum(map(len, new))} step(s) cut an obstacle or the floor/ceiling between samples; "
                     "adding inter-sample constraints and solving again", force=True)
        box_cuts |= new[0]
        arc_cuts |= new[1]
        solid_cuts |= new[2]
        info["lazy_rounds"] += 1
    raise UnsafePlanError(f"{scenario.name}: plan still cuts an obstacle between steps after {MAX_LAZY_ROUNDS} rounds")
