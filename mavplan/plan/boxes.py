"""The planner of box scenarios: solve, map the solver's statuses to our results and errors, return a verified
``Trajectory``.  ``mavplan.plan.solve.plan`` is the public call; it sends box scenarios here and scenarios with
polygons or cylinders to ``mavplan.plan.prisms`` (which plans with the tools of this module, so neither imports
the dispatcher: no import circle).

Before solving, ``reachability_check`` refuses a goal that some axis cannot
reach within the horizon.  The default formulation is the exact search of ``mavplan.plan.search`` (HiGHS LPs), with
HiGHS's MILP on the tightened model of ``mavplan.plan.model`` as its fallback; ``formulation="paper"`` runs HiGHS's MILP
on the literal model.  HiGHS runs single-threaded (``THREADS = 1``) with its log off; progress (elapsed,
incumbent, bound, gap) goes to stderr about once a second unless ``quiet``.  HiGHS's model statuses are
translated in one table, ``STATUS``.  Every returned plan has passed ``mavplan.plan.verify``; a cut between steps adds
an inter-sample constraint for that (step, box) and the problem is solved again (at most ``MAX_LAZY_ROUNDS``).
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, replace
from typing import Callable

import highspy
import numpy as np

from mavplan.core.scenario import Scenario, check_start_envelope
from mavplan.core.trajectory import Status, Trajectory, integrate as integrate_from
from mavplan.errors import InfeasibleError, MavplanError, NoSolutionError, UnsafePlanError
from mavplan.plan import model as milp
from mavplan.plan import corridor
from mavplan.plan import verify
from mavplan.plan.bounds import StepBounds, forward_bounds, initial_state

MIP_REL_GAP = 1e-4
"""Relative gap at which HiGHS stops and calls a solution optimal (0.01 %)."""
THREADS = 1
MAX_LAZY_ROUNDS = 20

# HiGHS model status name -> what it means for us: "optimal", "feasible" (stopped with a solution),
# "infeasible", "stopped" (stopped, a solution only if one was found), "error".
STATUS = {
    "kOptimal": "optimal",
    "kInfeasible": "infeasible",
    "kUnboundedOrInfeasible": "infeasible",
    "kTimeLimit": "stopped",
    "kIterationLimit": "stopped",
    "kSolutionLimit": "stopped",
    "kInterrupt": "stopped",
    "kObjectiveBound": "stopped",
    "kObjectiveTarget": "stopped",
    "kUnbounded": "error",
    "kNotset": "error",
    "kLoadError": "error",
    "kModelError": "error",
    "kPresolveError": "error",
    "kSolveError": "error",
    "kPostsolveError": "error",
    "kModelEmpty": "error",
    "kMemoryLimit": "error",
    "kUnknown": "stopped",
}


@dataclass
class RunResult:
    """One HiGHS run: our status word, the solution (n_cols,) or None, objective, bound, gap, times."""

    status: str
    highs_status: str
    x: np.ndarray | None
    objective: float
    bound: float
    gap: float
    time_s: float
    first_feasible_s: float | None


class Progress:
    """Prints elapsed time, incumbent, bound and gap to stderr at most once per ``every_s`` seconds."""

    def __init__(self, quiet: bool, label: str = "", every_s: float = 1.0, t0: float | None = None) -> None:
        self.quiet = quiet
        self.label = label
        self.every_s = every_s
        self.t0 = time.monotonic() if t0 is None else t0
        self.last = -math.inf

    def say(self, text: str, force: bool = False) -> None:
        now = time.monotonic()
        if self.quiet or (not force and now - self.last < self.every_s):
            return
        self.last = now
        print(f"[{now - self.t0:6.1f} s] {self.label}{text}", file=sys.stderr, flush=True)


def run_highs(model: milp.Model, time_limit_s: float, progress: Progress | None = None,
              start: np.ndarray | None = None) -> RunResult:
    """Solve ``model`` with HiGHS (single thread, log off) within ``time_limit_s``; never raises on status.
    ``start`` (n_cols,): a feasible solution to begin from (HiGHS ignores it when it is not feasible)."""
    h = milp.new_highs()
    h.setOptionValue("threads", THREADS)
    h.setOptionValue("random_seed", 0)
    h.setOptionValue("mip_rel_gap", MIP_REL_GAP)
    h.setOptionValue("time_limit", float(max(time_limit_s, 0.01)))
    model.to_highs(h)
    if start is not None:  # a known plan as the first incumbent
        sol = highspy.HighsSolution()
        sol.col_value = [float(v) for v in start]
        h.setSolution(sol)
    t0 = time.monotonic()
    first: list[float] = []

    def on_solution(e) -> None:  # noqa: ANN001 - highspy callback event
        if not first:
            first.append(time.monotonic() - t0)
        if progress is not None:
            progress.say(f"new incumbent {e.data_out.objective_function_value:.4f}", force=True)

    def on_tick(e) -> None:  # noqa: ANN001
        if progress is not None:
            d = e.data_out
            inc = d.mip_primal_bound
            inc_s = f"{inc:.4f}" if math.isfinite(inc) and abs(inc) < 1e30 else "none"
            gap = d.mip_gap
            gap_s = f"{gap:.2%}" if math.isfinite(gap) and abs(gap) < 1e30 else "-"
            progress.say(f"incumbent {inc_s}, bound {d.mip_dual_bound:.4f}, gap {gap_s}, "
                         f"nodes {d.mip_node_count}")

    h.cbMipImprovingSolution.subscribe(on_solution)
    h.cbMipInterrupt.subscribe(on_tick)
    h.run()
    elapsed = time.monotonic() - t0
    ms = h.getModelStatus()
    name = h.modelStatusToString(ms)
    key = str(ms).split(".")[-1]
    ours = STATUS.get(key, "error")
    info = h.getInfo()
    x = None
    if info.primal_solution_status == 2:  # kSolutionStatusFeasible
        x = np.asarray(h.getSolution().col_value, float)
    if ours == "optimal" and x is None:
        ours = "error"
    if ours == "stopped" and x is not None:
        ours = "feasible"
    obj = float(info.objective_function_value) if x is not None else math.inf
    bound = float(info.mip_dual_bound)
    gap = float(info.mip_gap) if x is not None else math.inf
    if ours == "optimal":
        gap = max(0.0, gap) if math.isfinite(gap) else 0.0
    if x is not None and not first:
        first.append(elapsed)
    h.clearCallbacks()
    return RunResult(ours, f"{key} ({name})", x, obj, bound, gap, elapsed, first[0] if first else None)


def reachability_check(scenario: Scenario, bounds: StepBounds | None = None) -> tuple[int, ...]:
    """Steps at which every axis can be on the goal; raises ``InfeasibleError`` naming the axis that cannot.

    Uses the per-axis reachable interval from the start (|a_i| ≤ a_max_i, |v_i| ≤ V_max, floor/ceiling).
    """
    p0, _ = initial_state(scenario)
    if scenario.planner.predict_initial_state:  # eq. (5) may move step 0 into a box or under the floor
        fl, ce = scenario.planner.floor_z_m, scenario.planner.ceiling_z_m
        if (fl is not None and p0[2] < fl) or (ce is not None and p0[2] > ce):
            raise InfeasibleError(f"{scenario.name}: the predicted initial state (eq. 5) {p0.round(3).tolist()} "
                                  "is outside the floor/ceiling")
        for b, box in enumerate(scenario.inflated_obstacles):
            if box.contains(tuple(p0)):
                raise InfeasibleError(f"{scenario.name}: the predicted initial state (eq. 5) "
                                      f"{p0.round(3).tolist()} is inside obstacles[{b}] grown by the margin")
    sb = forward_bounds(scenario) if bounds is None else bounds
    goal = np.asarray(scenario.goal_pos_m, float)
    n = scenario.planner.n_steps
    empty = sb.pos_lo_m[:, 2] > sb.pos_hi_m[:, 2] + 1e-9
    if np.any(empty):  # only the floor/ceiling can clip the reachable interval
        k = int(np.argmax(empty))
        raise InfeasibleError(
            f"{scenario.name}: starting at z = {p0[2]} m with v_z = {scenario.start_vel_m_s[2]} m/s the vehicle "
            f"cannot stay within the floor/ceiling: at {k * scenario.planner.dt_s:.2f} s (step {k}) even the "
            f"strongest a_z = ±{scenario.vehicle.a_max_m_s2[2]} m/s² leaves it outside")
    ok = (sb.pos_lo_m <= goal + 1e-9) & (sb.pos_hi_m >= goal - 1e-9)  # (N+1, 3)
    ok[0] = False
    for i, axis in enumerate("xyz"):
        if not np.any(ok[:, i]):
            t = n * scenario.planner.dt_s
            reach = (sb.pos_lo_m[n, i], sb.pos_hi_m[n, i])
            raise InfeasibleError(
                f"{scenario.name}: goal {axis} = {goal[i]} m cannot be reached within the horizon {t:.2f} s "
                f"(axis {axis} reaches only [{reach[0]:.1f}, {reach[1]:.1f}] m at the end, given "
                f"a_max {scenario.vehicle.a_max_m_s2[i]} m/s² and V_max {scenario.vehicle.v_max_m_s} m/s)")
    steps = tuple(int(k) for k in np.nonzero(np.all(ok, axis=1))[0])
    if not steps:
        raise InfeasibleError(f"{scenario.name}: no step of the horizon has every axis able to reach the goal "
                              "at the same time")
    return steps


def to_trajectory(scenario: Scenario, model: milp.Model, res: RunResult, status: Status,
                  solve_time_s: float) -> Trajectory:
    """The ``Trajectory`` of a solution; the arrival step is the fixed one or the β that is 1."""
    assert res.x is not None
    lay = model.layout
    _, _, acc = lay.unpack(res.x)
    if model.fixed_arrival is not None:
        arrival = model.fixed_arrival
    else:
        arrival = max(lay.beta_steps, key=lambda k: res.x[lay.beta(k)])
    # snap the tiny LP noise: the arrival step is exactly on the goal, and re-integrate the dynamics from the
    # start so that pos/vel/acc are exactly consistent
    pos, vel = integrate(scenario, acc)
    n = scenario.planner.n_steps
    dt = scenario.planner.dt_s
    t = dt * np.arange(n + 1)
    objective = float(np.sum(np.abs(acc)))
    return Trajectory(t, pos, vel, acc, int(arrival), dt, objective, float(res.gap), float(solve_time_s), status)


def integrate(scenario: Scenario, acc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Positions and velocities (N+1, 3) of the double integrator (eq. 14) from the initial state under ``acc``."""
    p0, v0 = initial_state(scenario)
    return integrate_from(p0, v0, acc, scenario.planner.dt_s)


def _raise_for(scenario: Scenario, res: RunResult, time_limit_s: float) -> None:
    if res.status == "infeasible":
        raise InfeasibleError(f"{scenario.name}: HiGHS proved the planning problem infeasible (no plan avoids "
                              "the boxes and keeps the limits, the floor/ceiling and the arrival within the horizon)")
    if res.status == "stopped":
        raise NoSolutionError(f"{scenario.name}: no feasible plan found within the time limit of {time_limit_s:g} s")
    if res.status == "error":
        raise MavplanError(f"{scenario.name}: HiGHS failed: {res.highs_status}")


def plan(scenario: Scenario, time_limit_s: float = 60.0, formulation: str = "mavplan", quiet: bool = False,
         *, stats: Callable[[dict], None] | None = None) -> Trajectory:
    """Plan, verify and return the trajectory of ``scenario``.

    ``formulation="mavplan"``: the exact branch and bound of ``mavplan.plan.search`` (per-axis LP relaxations,
    branching on arrival step and box faces), falling back to HiGHS's MILP on the tightened model when it has no
    plan after ``FALLBACK_FRACTION`` of the time; ``"paper"``: the literal MILP solved by HiGHS.
    Raises ``InfeasibleError`` (goal out of reach, or infeasibility proved), ``NoSolutionError`` (no
    feasible point within ``time_limit_s``) or ``UnsafePlanError`` (a plan failed verification).  ``stats``
    receives a dict of model sizes and times (for the benchmark).
    """
    if formulation not in milp.FORMULATIONS:
        raise MavplanError(f"unknown formulation {formulation!r}")
    if not time_limit_s > 0:
        raise MavplanError(f"time limit must be > 0 s, got {time_limit_s}")
    if scenario.solids:
        raise MavplanError(f"{scenario.name}: mavplan.plan.boxes plans boxes only; mavplan.plan.solve.plan "
                           "dispatches polygons and cylinders to mavplan.plan.prisms")
    t0 = time.monotonic()
    deadline = t0 + time_limit_s
    progress = Progress(quiet, f"{scenario.name}: ", t0=t0)
    check_start_envelope(scenario)
    steps = reachability_check(scenario)
    intersample: set[tuple[int, int]] = set()  # (k, box): steps k, k+1 beyond one common face
    arc_cuts: set[tuple[int, float, int]] = set()  # (k, t, ±1): the arc of step k at t within floor/ceiling
    info: dict = {"formulation": formulation, "n_steps": scenario.planner.n_steps, "lazy_rounds": 0}
    last_problem = ""
    bound_without_rule = 0.0  # a lower bound proved without any inter-sample rule (it is not in the problem)
    for _round in range(MAX_LAZY_ROUNDS + 1):
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            raise NoSolutionError(f"{scenario.name}: no feasible plan found within the time limit of {time_limit_s:g} s")
        lazy = (frozenset(intersample), frozenset(arc_cuts))
        try:
            if formulation == "paper":
                traj = _solve_milp(scenario, "paper", steps, lazy, remaining, progress, info, t0, time_limit_s)
            else:
                traj = _solve_search(scenario, steps, lazy, remaining, progress, info, t0, time_limit_s)
        except InfeasibleError:
            if not intersample:  # arc cuts hold for every safe plan: then it really is infeasible
                raise
            # the common-face rows are sufficient, not necessary: refuse rather than claim infeasibility
            raise UnsafePlanError(f"{scenario.name}: every plan found cuts a box between steps and none keeps "
                                  f"both ends of the cut steps beyond one face (last: {last_problem}); "
                                  "try a smaller dt_s or a larger safety_margin_m") from None
        if not intersample:
            bound_without_rule = _lower_bound(traj)
        rep = verify.verify(scenario, traj)
        if rep.ok:
            traj = _honest(traj, bound_without_rule, bool(intersample))
            info.update(objective=traj.objective, gap=traj.mip_gap, status=traj.status,
                        solve_time_s=traj.solve_time_s,
                        proof_s=traj.solve_time_s if traj.status == "optimal" else None)
            if stats is not None:
                stats(info)
            return traj
        new_cuts = set(rep.cuts) - intersample
        new_arcs = set(rep.arc_cuts) - arc_cuts
        if not rep.only_between_steps or not (new_cuts or new_arcs):
            raise UnsafePlanError(f"{scenario.name}: plan fails the safety verification: {rep.problems[0]}")
        last_problem = rep.problems[0]
        progress.say(f"{len(new_cuts) + len(new_arcs)} step(s) cut a box or the floor/ceiling between samples; "
                     "adding inter-sample constraints and solving again", force=True)
        intersample |= new_cuts
        arc_cuts |= new_arcs
        info["lazy_rounds"] += 1
    raise UnsafePlanError(f"{scenario.name}: plan still cuts a box between steps after {MAX_LAZY_ROUNDS} rounds")


def _lower_bound(traj: Trajectory) -> float:
    """The lower bound the solve proved: objective · (1 − gap)."""
    gap = traj.mip_gap if math.isfinite(traj.mip_gap) else 1.0
    return max(0.0, traj.objective * (1.0 - min(gap, 1.0)))


def _honest(traj: Trajectory, bound: float, ruled: bool) -> Trajectory:
    """With inter-sample rules the plan is optimal only for the problem with those rules, which the user did not
    ask for (they are sufficient, not necessary): its gap is then to ``bound``, proved without them."""
    if not ruled or traj.objective <= 1e-9:
        return traj
    gap = max(traj.mip_gap, (traj.objective - bound) / traj.objective)
    status: Status = "optimal" if gap <= MIP_REL_GAP else "feasible"
    return replace(traj, mip_gap=float(gap), status=status)


FALLBACK_FRACTION = 0.4
"""Share of the time limit after which a search with no plan yet hands over to HiGHS's MILP."""


def _solve_milp(scenario: Scenario, formulation: str, steps: tuple[int, ...], lazy: tuple[frozenset, frozenset],
                remaining: float, progress: Progress, info: dict, t0: float, time_limit_s: float) -> Trajectory:
    try:
        model = milp.build(scenario, formulation, arrival_steps=None if formulation == "paper" else steps,
                           intersample=lazy[0], arc_cuts=lazy[1])
    except ValueError as exc:
        raise InfeasibleError(f"{scenario.name}: infeasible before solving: {exc}") from None
    info.update(n_cols=model.layout.n_cols, n_binaries=model.n_binaries, n_rows=model.n_rows)
    started = time.monotonic()
    res = run_highs(model, remaining, progress)
    if res.first_feasible_s is not None and info.get("first_feasible_s") is None:
        info["first_feasible_s"] = started - t0 + res.first_feasible_s
    _raise_for(scenario, res, time_limit_s)
    return to_trajectory(scenario, model, res, "optimal" if res.status == "optimal" else "feasible",
                         time.monotonic() - t0)


def _solve_search(scenario: Scenario, steps: tuple[int, ...], lazy: tuple[frozenset, frozenset], remaining: float,
                  progress: Progress, info: dict, t0: float, time_limit_s: float) -> Trajectory:
    n = scenario.planner.n_steps
    started = time.monotonic()
    res = corridor.search(scenario, steps, remaining, rel_gap=MIP_REL_GAP, segments=lazy[0], arc_cuts=lazy[1],
                        progress=progress, give_up_without_plan_s=FALLBACK_FRACTION * time_limit_s)
    info.update(n_cols=3 * (4 * n + 2), n_binaries=0, n_rows=3 * 2 * n, nodes=res.nodes,
                method="branch-and-bound on per-axis LPs")
    if res.first_feasible_s is not None and info.get("first_feasible_s") is None:
        info["first_feasible_s"] = started - t0 + res.first_feasible_s
    if res.acc is None:
        if res.proven:
            raise InfeasibleError(f"{scenario.name}: proved infeasible: no plan avoids the boxes and keeps the "
                                  "limits, the floor/ceiling and the arrival within the horizon")
        left = time_limit_s - (time.monotonic() - t0)
        if left > 0.05 * time_limit_s:
            progress.say("no plan from the search yet; handing over to HiGHS's MILP", force=True)
            info["method"] = "HiGHS MILP (fallback)"
            return _solve_milp(scenario, "mavplan", steps, lazy, left, progress, info, t0, time_limit_s)
        raise NoSolutionError(f"{scenario.name}: no feasible plan found within the time limit of {time_limit_s:g} s")
    pos, vel = integrate(scenario, res.acc)
    dt = scenario.planner.dt_s
    status = "optimal" if res.proven and res.gap <= MIP_REL_GAP else "feasible"
    return Trajectory(dt * np.arange(n + 1), pos, vel, res.acc, int(res.arrival_step), dt,
                      float(np.sum(np.abs(res.acc))), float(res.gap), float(time.monotonic() - t0), status)
