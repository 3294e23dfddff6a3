"""Planning around polygon and cylinder obstacles (``Scenario.solids``): a safe first plan, polished, then HiGHS's
MILP over the real faces with the obstacles generated lazily, each solve a proven lower bound.

1. **A first plan**, the cheaper of a receding-horizon plan (``mavplan.plan.horizon``: windows along the
   visibility-graph route, progress ``horizon k of n``; ≤ ``RECEDING_FRACTION`` of the time) and the exact box
   search on a restriction (``prism_bounds.box_plan``: each piece replaced by the box around it grown by the
   margin; ≤ ``WARM_FRACTION``): both safe for the real shapes.
2. **A lower bound** from the exact box search on relaxations (``prism_bounds.lower_bound``: axis-aligned boxes
   inside the grown pieces, a staircase of slabs or one centred box; ≤ ``BOUND_FRACTION`` of the time).  When
   the first plan meets it, it is proven optimal at once.
3. **Polish** (``prism_polish``): each step keeps the face it is farthest beyond, everything else is re-solved
   (LPs over the obstacles near the plan; one it then enters joins them).
4. **Lazy obstacle generation** (``prism_lazy``): HiGHS's MILP (rows of ``prism_rows``: per piece and step
   ``n_f · p_k >= c_f + d - M_f (1 - s_kf)``, Σ_f s_kf >= 1) over a subset S of the obstacles, the polished plan
   as its start; the obstacles its optimum enters join S and it is solved again.  Each solve over S bounds the
   full problem from below (fewer obstacles relax it); an optimum that enters none is checked between the steps
   against the real shapes (a cut adds "steps k and k+1 beyond one common face", the face moved out by
   max(d, bulge)), and one that passes is the plan.
5. **The status**: the gap of the best verified plan to the best bound proved *without* between-step rules (they
   are sufficient, not necessary: not the user's problem); ``optimal`` only when that gap is ≤ 0.01 %.  When the
   time runs out the best verified plan so far is returned with that gap; an unverified plan never is.
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Callable

from mavplan.core.scenario import Scenario, check_start_envelope
from mavplan.core.trajectory import Trajectory
from mavplan.errors import InfeasibleError, NoSolutionError, UnsafePlanError
from mavplan.plan import boxes as solve, verify
from mavplan.plan.horizon import receding_plan
from mavplan.plan.prism_bounds import box_plan, box_plan_or_proof, lower_bound
from mavplan.plan.prism_lazy import Grown, Rules, initial, lazy_solve, plan_points, subset_model
from mavplan.plan.prism_polish import polish

MAX_LAZY_ROUNDS = solve.MAX_LAZY_ROUNDS
WARM_FRACTION = 0.25
"""Share of the time limit the first plan (around boxes that hold the pieces, by the exact box search) may take ..."""
RECEDING_FRACTION = 0.15
"""Share of the time limit the receding-horizon first plan may take (``_first_plan``)."""
WARM_MAX_FRACTION = 0.6
"""... and, when it found none in that time, the share of the time it may have gone on to (``_first_plan``)."""
BOUND_FRACTION = 0.25
"""Share of the time limit the lower bound (the box search on boxes inside the pieces) may take."""
POLISH_FRACTION = 0.15
"""Share of the time limit the polishing LPs of the first plan may take (``mavplan.plan.prism_polish``)."""
RESERVE_FRACTION = 0.08
"""Share of the time limit kept back from HiGHS for loading its model and verifying its plan."""
MILP_MAX_BINARIES = 100_000
"""Above this, HiGHS is not run: at 5 km, 130k binaries ran 97-107 s on a 60 s limit (presolve did not stop)."""
NEAR_M = 1.0
"""Obstacles within this distance of the first plan's steps start in the lazy subset (the faces it slides on)."""


def _polish(scenario: Scenario, steps: tuple[int, ...], grown: Grown, chosen: set[int], warm: Trajectory,
            lower: float, time_limit_s: float) -> Trajectory:
    """``warm`` polished over the obstacles ``chosen`` (grown in place by those a polished plan enters)."""
    t_end = time.monotonic() + time_limit_s
    for _ in range(4):
        left = t_end - time.monotonic()
        if left <= 0:
            break
        try:
            sub = subset_model(scenario, grown, chosen, steps, Rules(), lower)
        except ValueError:
            break
        entered: set[int] = set()

        def safe(tr: Trajectory) -> bool:
            entered.update(grown.entered(plan_points(tr)) - chosen)
            return verify.verify(scenario, tr).ok

        polished = polish(sub.scenario, sub.model, sub.faces_of, warm, left, safe=safe)
        warm = polished if polished.objective < warm.objective else warm
        if not entered:
            break
        chosen |= entered
    return warm


def _first_plan(scenario: Scenario, time_limit_s: float, t0: float, progress: solve.Progress,
                info: dict) -> Trajectory | None:
    """The first safe plan, the cheaper of two: the receding-horizon plan (``mavplan.plan.horizon``, windows along
    the visibility-graph route, ≤ ``RECEDING_FRACTION`` of the time: ≤ 0.75 s on every 3 km city of
    ``bench/horizon.py``, a plan in 48 of 48) and ``box_plan`` within ``WARM_FRACTION`` of the time (cheaper in
    sparse cities, whose optimum drifts early, but 11-15 s on a third of them and no plan in 2).  When neither has
    a plan (and the restriction was not proved to have none), ``box_plan`` once more until ``WARM_MAX_FRACTION``
    of the time has gone: without a plan the bound and the lazy MILP have nothing to return."""
    try:
        rh = receding_plan(scenario, RECEDING_FRACTION * time_limit_s, progress)
    except Exception as exc:  # noqa: BLE001 - an optional first plan: its failure must not end the planning
        progress.say(f"no receding-horizon plan ({type(exc).__name__}: {exc})", force=True)
        rh = None
    if rh is not None:
        info["first_feasible_s"] = time.monotonic() - t0  # the first plan there is (``stats``)
    warm, proved_none = box_plan_or_proof(scenario, WARM_FRACTION * time_limit_s)
    left = t0 + WARM_MAX_FRACTION * time_limit_s - time.monotonic()
    if warm is None and rh is None and not proved_none and left > 0:
        progress.say(f"no plan around the boxes that hold the pieces yet; {left:.1f} s more", force=True)
        warm, _ = box_plan_or_proof(scenario, left)
    if rh is not None:
        progress.say(f"receding-horizon plan {rh.objective:.4f}", force=True)
        if warm is None or rh.objective < warm.objective:
            return rh
    return warm


def plan_with_solids(scenario: Scenario, time_limit_s: float = 60.0, quiet: bool = False, *,
                     stats: Callable[[dict], None] | None = None) -> Trajectory:
    """Plan ``scenario`` (which has solids), verified against the real shapes; see the module docstring."""
    t0 = time.monotonic()
    deadline = t0 + time_limit_s
    progress = solve.Progress(quiet, f"{scenario.name}: ", t0=t0)
    check_start_envelope(scenario)  # exit 9 before solving, as for boxes
    steps = solve.reachability_check(scenario)
    info: dict = {"formulation": "mavplan", "method": "HiGHS MILP (prisms, lazy obstacles)",
                  "n_steps": scenario.planner.n_steps, "lazy_rounds": 0}

    def done(traj: Trajectory) -> Trajectory:
        info.update(objective=traj.objective, gap=traj.mip_gap, status=traj.status, solve_time_s=traj.solve_time_s,
                    proof_s=traj.solve_time_s if traj.status == "optimal" else None)
        if stats is not None:
            stats(info)
        return traj

    warm = _first_plan(scenario, time_limit_s, t0, progress, info)
    if warm is not None:
        info.setdefault("first_feasible_s", time.monotonic() - t0)
        progress.say(f"first plan {warm.objective:.4f}", force=True)
    lower = lower_bound(scenario, min(BOUND_FRACTION * time_limit_s, max(deadline - time.monotonic(), 0.01)))
    progress.say(f"lower bound {lower:.4f} (boxes inside the pieces)", force=True)
    if warm is not None and warm.objective <= lower * (1 + solve.MIP_REL_GAP) + 1e-9:
        traj = replace(warm, mip_gap=max(0.0, (warm.objective - lower) / max(warm.objective, 1e-9)),
                       status="optimal", solve_time_s=time.monotonic() - t0)
        if verify.verify(scenario, traj).ok:  # the first plan meets the lower bound: proven, no MILP needed
            progress.say(f"the first plan meets the lower bound {lower:.4f}: optimal", force=True)
            info["method"] = "box search (first plan = lower bound)"
            return done(traj)
    grown = Grown.of(scenario)
    chosen = initial(scenario, grown, [warm] if warm is not None else [], NEAR_M)
    if warm is not None:
        left = min(POLISH_FRACTION * time_limit_s, deadline - time.monotonic() - RESERVE_FRACTION * time_limit_s)
        polished = _polish(scenario, steps, grown, chosen, warm, lower, max(left, 0.0))
        if polished.objective < warm.objective:
            progress.say(f"first plan polished: {warm.objective:.4f} -> {polished.objective:.4f}", force=True)
            warm = polished
        chosen |= grown.near(plan_points(warm), NEAR_M)
    lazy = lazy_solve(scenario, steps, grown, set(), warm, lower, deadline - RESERVE_FRACTION * time_limit_s,
                      progress, MILP_MAX_BINARIES, quiet=quiet)
    info.update(n_binaries=lazy.n_binaries, lazy_rounds=lazy.rule_rounds, obstacle_rounds=lazy.rounds,
                obstacles_chosen=lazy.chosen, obstacles=len(grown.keys), lazy_end=lazy.why)
    if lazy.found_at is not None and info.get("first_feasible_s") is None:
        info["first_feasible_s"] = lazy.found_at - t0
    if lazy.plan is None:
        if lazy.infeasible:
            raise InfeasibleError(f"{scenario.name}: no plan avoids the obstacles nearest the path within the "
                                  f"limits and the horizon ({lazy.why}), so none avoids them all")
        if lazy.unsafe:
            raise UnsafePlanError(f"{scenario.name}: {lazy.unsafe}; try a smaller dt_s")
        raise NoSolutionError(f"{scenario.name}: no feasible plan found within the time limit of {time_limit_s:g} s")
    bound = max(lazy.bound, lower)
    traj = lazy.plan
    gap = max(0.0, (traj.objective - bound) / traj.objective) if traj.objective > 1e-9 else 0.0
    traj = replace(traj, mip_gap=float(gap), status="optimal" if gap <= solve.MIP_REL_GAP else "feasible",
                   solve_time_s=time.monotonic() - t0)
    verify.check(scenario, traj)
    if lazy.found_at is None:
        info["method"] = "first plan (receding horizon or box search), polished"
    progress.say(f"{traj.status}: cost {traj.objective:.4f}, bound {bound:.4f}, gap {gap:.2%} ({lazy.why})",
                 force=True)
    return done(traj)
