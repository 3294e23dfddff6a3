"""Lazy obstacle generation: HiGHS's MILP over a subset of the obstacles, grown until its optimum enters none.

Leaving obstacles out relaxes the problem: every safe plan keeps its steps out of every grown box and piece, so
it is a plan of the MILP written (with the rows of ``mavplan.plan.prism_rows``, the real faces) over any subset S
of them.  Hence each proved optimum over S — and HiGHS's dual bound when the time runs out — is a **lower
bound** of the full problem.  The loop (``lazy_solve``):

1. S starts with the obstacles whose grown shape the straight start→goal segment crosses and those the known plan
   passes close to (``initial``);
2. HiGHS solves the MILP over S, the known plan as its start (its cost is then the cutoff);
3. the optimum's steps, and points of the arcs between them, are checked against *all* grown obstacles; those it
   enters join S, and it is solved again;
4. an optimum that enters none is a plan of the full step-wise problem, optimal for it: the between-step checks
   against the real shapes then run as in ``mavplan.plan.prisms`` (a cut adds the common-face rule and the loop
   goes on), and a plan that passes them is verified.

Bounds are kept only from solves without between-step rules (the rules are sufficient, not necessary, so they
are not the user's problem).  The loop ends when the best verified plan meets the bound, or the time is up.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from mavplan.core.obstacles import plan_problems
from mavplan.core.scenario import Scenario
from mavplan.core.shapes import Prism
from mavplan.core.trajectory import Trajectory
from mavplan.plan import boxes as solve
from mavplan.plan import model as milp
from mavplan.plan import verify
from mavplan.plan.bounds import StepBounds, forward_bounds, initial_state
from mavplan.plan.prism_rows import add_solids, arrival_bound_row, cost_row, start_vector

POS_TOL_M = verify.POS_TOL_M
ARC_SAMPLES = (0.25, 0.5, 0.75)
"""Fractions of a step at which the arc is also checked against the grown obstacles (the arc between two steps
out of an obstacle may still cross it; adding it to S early saves a round)."""
MAX_ROUNDS = 60
"""At most this many solves of the lazy loop (obstacle rounds and between-step rounds together)."""
MAX_ADD = 4
FAST_ROUND_S = 1.0
"""Each round adds the obstacle the optimum gets deepest into; after a solve faster than ``FAST_ROUND_S`` twice as
many as last time (at most ``MAX_ADD``).  One at a time keeps each MILP small: at 1 km, HiGHS proves one piece
in about 2 s, four at once not in 40 s, while four one by one took 30 s."""
STEP_WINDOW: int | None = 2
"""A piece joins the MILP only at the steps that entered it and this many either side (more join when they
enter it too); None: at every step its reach touches.  Fewer rows relax the problem the same way fewer obstacles
do, and keep the MILPs small."""
CUTOFF_SLACK = 1e-6
"""The MILPs keep the plans that cost at most the known plan's cost times 1 + this."""


@dataclass
class Grown:
    """Every obstacle of a scenario as a grown convex piece: ``keys[i]`` is ("box", b) or ("piece", s, j),
    ``shapes[i]`` the grown piece (a box as its prism), ``lo``/``hi`` (M, 3) their bounding boxes."""

    keys: list[tuple]
    shapes: list[Prism]
    lo: np.ndarray
    hi: np.ndarray

    @classmethod
    def of(cls, scenario: Scenario) -> "Grown":
        keys: list[tuple] = [("box", b) for b in range(len(scenario.obstacles))]
        shapes = [Prism.from_box(g.min_m, g.max_m) for g in scenario.inflated_obstacles]
        for s, solid in enumerate(scenario.solids):
            for j, piece in enumerate(solid.pieces):
                keys.append(("piece", s, j))
                shapes.append(piece.inflated(scenario.solid_margin_of(s)))
        lo = np.array([p.bounds_m[0] for p in shapes]).reshape(-1, 3)
        hi = np.array([p.bounds_m[1] for p in shapes]).reshape(-1, 3)
        return cls(keys, shapes, lo, hi)

    def index(self, key: tuple) -> int:
        return self.keys.index(key)

    def entered(self, pts_m: np.ndarray, tol_m: float = POS_TOL_M) -> set[int]:
        """The obstacles holding one of the points (M, 3) by more than ``tol_m``."""
        pts = np.atleast_2d(pts_m)
        out = set()
        cand = np.any(np.all((pts[:, None, :] > self.lo[None]) & (pts[:, None, :] < self.hi[None]), axis=2), axis=0)
        for i in np.nonzero(cand)[0]:
            if np.any(self.shapes[i].contains(pts, tol_m=tol_m)):
                out.add(int(i))
        return out

    def entered_steps(self, traj: Trajectory, tol_m: float = POS_TOL_M, arcs: bool = True) -> dict[int, set[int]]:
        """Per obstacle entered, the steps that enter it: a step itself, or (``arcs``) the arc after it (the
        points of ``plan_points``: both its steps)."""
        n = traj.acc_m_s2.shape[0]
        pts = plan_points(traj) if arcs else traj.pos_m
        step_of = [[k] for k in range(n + 1)] + [[k, k + 1] for _ in ARC_SAMPLES for k in range(n)]
        out: dict[int, set[int]] = {}
        for i in self.entered(pts, tol_m):
            inside = np.nonzero(self.shapes[i].contains(pts, tol_m=tol_m))[0]
            out[i] = {k for p in inside for k in step_of[p]}
        return out

    def deepest(self, idx: set[int], pts_m: np.ndarray, count: int) -> set[int]:
        """The ``count`` obstacles of ``idx`` the points (M, 3) get deepest into."""
        pts = np.atleast_2d(pts_m)
        depth = {i: float(np.max(self.shapes[i].depth(pts))) for i in idx}
        return set(sorted(idx, key=lambda i: -depth[i])[:count])

    def near(self, pts_m: np.ndarray, dist_m: float) -> set[int]:
        """The obstacles within ``dist_m`` (beyond every face by less) of one of the points (M, 3)."""
        pts = np.atleast_2d(pts_m)
        out = set()
        cand = np.any(np.all((pts[:, None, :] > self.lo[None] - dist_m) & (pts[:, None, :] < self.hi[None] + dist_m),
                             axis=2), axis=0)
        for i in np.nonzero(cand)[0]:
            if np.any(self.shapes[i].depth(pts) > -dist_m):
                out.add(int(i))
        return out

    def crossed(self, a_m: np.ndarray, b_m: np.ndarray) -> set[int]:
        """The obstacles the straight segment a→b passes through."""
        a, b = np.asarray(a_m, float), np.asarray(b_m, float)
        slo, shi = np.minimum(a, b), np.maximum(a, b)
        cand = np.nonzero(np.all((shi > self.lo) & (slo < self.hi), axis=1))[0]
        return {int(i) for i in cand if self.shapes[i].segment_intersects(a, b)}


def plan_points(traj: Trajectory) -> np.ndarray:
    """(M, 3) the plan's steps and the points of its arcs at ``ARC_SAMPLES`` of each step."""
    pos, vel, acc, dt = traj.pos_m, traj.vel_m_s, traj.acc_m_s2, traj.dt_s
    pts = [pos]
    for f in ARC_SAMPLES:
        t = f * dt
        pts.append(pos[:-1] + t * vel[:-1] + 0.5 * t * t * acc)
    return np.vstack(pts)


def initial(scenario: Scenario, grown: Grown, plans: list[Trajectory], near_m: float) -> set[int]:
    """The obstacles the straight start→goal segment crosses, and those within ``near_m`` of a plan's points."""
    chosen = grown.crossed(scenario.start_pos_m, scenario.goal_pos_m)
    for tr in plans:
        chosen |= grown.near(plan_points(tr), near_m) | grown.entered(plan_points(tr))
    return chosen


@dataclass
class Subset:
    """The MILP over the obstacles ``chosen`` (indices of a ``Grown``) with the between-step rules: ``model``,
    its solid binaries ``faces_of`` and ``scenario`` (the boxes chosen only: the model's box indices)."""

    model: milp.Model
    faces_of: list
    scenario: Scenario


def cost_bounds(scenario: Scenario, cost: float) -> StepBounds:
    """The reach of the plans that cost at most ``cost`` (Σ|a|), within the per-axis reach (``forward_bounds``).

    p_k = p_0 + k·T·v_0 + T²·Σ_{j<k} (k−j−½)·a_j and v_k = v_0 + T·Σ_{j<k} a_j, so on each axis
    |p_k − p_0 − k·T·v_0| ≤ T²·(k−½)·cost and |v_k − v_0| ≤ T·cost: far tighter than the a_max reach once a
    plan of that cost is known, so the big-M shrink and obstacles out of reach need no row.
    """
    sb = forward_bounds(scenario)
    if not np.isfinite(cost):
        return sb
    n, dt = scenario.planner.n_steps, scenario.planner.dt_s
    p0, v0 = initial_state(scenario)
    k = np.arange(n + 1, dtype=float)[:, None]
    centre = p0 + k * dt * v0
    reach = dt * dt * np.maximum(k - 0.5, 0.0) * cost
    vreach = np.where(k > 0, dt * cost, 0.0) + 0.0 * v0
    return sb.intersect(StepBounds(centre - reach, centre + reach, v0 - vreach, v0 + vreach))


def subset_model(scenario: Scenario, grown: Grown, chosen: set[int], steps: tuple[int, ...],
                 cuts: "Rules", lower: float, cost: float = np.inf, windows: dict[int, set[int]] | None = None
                 ) -> Subset:
    """The tightened MILP of ``mavplan.plan.model`` over the boxes in ``chosen``, the rows of the pieces in
    ``chosen`` (``add_solids``), the between-step rules of ``cuts`` and the two valid cost rows (``lower``: a
    bound proved for the full problem).  ``cost``: only plans that cost at most this are kept (``cost_bounds``).
    ``windows``: a piece's steps, when only those must avoid it (a box is avoided at every step).
    Raises ``ValueError`` as ``milp.build`` / ``add_solids`` do (with ``cost``: no such plan costs that little)."""
    keys = [grown.keys[i] for i in sorted(chosen)]
    boxes = [k[1] for k in keys if k[0] == "box"]
    where = {b: i for i, b in enumerate(boxes)}
    win = windows or {}
    pieces = {(grown.keys[i][1], grown.keys[i][2]): (frozenset(win[i]) if i in win else None)
              for i in sorted(chosen) if grown.keys[i][0] == "piece"}
    sub = replace(scenario, obstacles=tuple(scenario.obstacles[b] for b in boxes), solids=())
    model = milp.build(sub, "mavplan", bounds=cost_bounds(scenario, cost), arrival_steps=steps, intersample=frozenset((k, where[b]) for k, b in cuts.box),
                       arc_cuts=frozenset(cuts.arc))
    model, faces_of = add_solids(scenario, model, frozenset(cuts.solid), pieces=pieces)
    return Subset(cost_row(arrival_bound_row(scenario, model), lower), faces_of, sub)


@dataclass
class Rules:
    """Between-step rules: (k, box) and (k, solid, piece) common faces (not the user's problem), and (k, t, ±1)
    floor/ceiling arc cuts (which every safe plan keeps)."""

    box: set = field(default_factory=set)
    solid: set = field(default_factory=set)
    arc: set = field(default_factory=set)

    @property
    def ruled(self) -> bool:
        return bool(self.box or self.solid)


@dataclass
class LazyResult:
    """The best verified plan (the one given, when nothing better was found; None when neither), the best lower
    bound proved without between-step rules, and what happened."""

    plan: Trajectory | None
    bound: float
    rounds: int = 0
    rule_rounds: int = 0
    chosen: int = 0
    n_binaries: int = 0
    why: str = ""
    infeasible: bool = False
    unsafe: str = ""
    found_at: float | None = None
    """When (monotonic seconds) the loop found its plan; None when it kept the one given."""


def lazy_solve(scenario: Scenario, steps: tuple[int, ...], grown: Grown, chosen: set[int],
               best: Trajectory | None, lower: float, deadline: float, progress: solve.Progress,
               max_binaries: int, quiet: bool = True) -> LazyResult:
    """The loop of the module docstring, until ``deadline`` (monotonic seconds); ``best`` a verified plan or None,
    ``lower`` a bound proved for the full problem.  Never returns an unverified plan.

    With a plan of cost C known, each MILP keeps only plans that cost at most C·(1 + 1e-6) (``cost_bounds``):
    every plan of the full problem that costs that little is one of the MILP's, so the full optimum is at least
    min(C, the MILP's bound), and C itself when the MILP has no plan at all."""
    chosen = set(chosen)
    windows: dict[int, set[int]] = {}  # the steps at which a chosen piece is avoided (absent: every step)
    rules = Rules()
    out = LazyResult(best, lower)
    boxes_only = replace(scenario, solids=())
    margins = [scenario.solid_margin_of(s) for s in range(len(scenario.solids))]
    add = 1
    for rnd in range(1, MAX_ROUNDS + 1):
        if out.plan is not None and out.plan.objective <= out.bound * (1 + solve.MIP_REL_GAP) + 1e-9:
            out.why = "the plan meets the bound"
            break
        if deadline - time.monotonic() <= 0.02:
            out.why = "time is up"
            break
        cutoff = np.inf if out.plan is None else out.plan.objective * (1 + CUTOFF_SLACK) + 1e-9
        try:
            sub = subset_model(scenario, grown, chosen, steps, rules, out.bound, cutoff,
                               windows if STEP_WINDOW is not None else None)
        except ValueError as exc:
            _no_plan(out, rules, str(exc))
            break
        out.n_binaries = max(out.n_binaries, sub.model.n_binaries)
        if sub.model.n_binaries > max_binaries:
            out.why = f"the MILP over {len(chosen)} obstacles has {sub.model.n_binaries} binaries, too many"
            break
        x0 = None if out.plan is None else start_vector(sub.scenario, sub.model, sub.faces_of, out.plan)
        left = deadline - time.monotonic()
        if left <= 0.02:
            out.why = "time is up"
            break
        inner = solve.Progress(quiet or progress.quiet, f"{progress.label}lazy round {rnd}, MILP over "
                               f"{len(chosen)} of {len(grown.keys)} obstacles: ", t0=progress.t0)
        res = solve.run_highs(sub.model, left, inner, start=x0)
        out.rounds, out.chosen = rnd, len(chosen)
        if not rules.ruled and np.isfinite(res.bound) and res.status in ("optimal", "feasible", "stopped"):
            cap = np.inf if out.plan is None else out.plan.objective
            out.bound = max(out.bound, min(float(res.bound), cap))
        if res.status == "infeasible":
            _no_plan(out, rules, "the MILP has no plan")
            break
        if res.x is None:
            out.why = "time is up" if res.status == "stopped" else f"HiGHS: {res.highs_status}"
            break
        traj = solve.to_trajectory(scenario, sub.model, res, "feasible", 0.0)
        pts = plan_points(traj)
        missing = _missing(grown.entered_steps(traj), chosen, windows)
        at_steps = _missing(grown.entered_steps(traj, arcs=False), chosen, windows)
        if not at_steps:  # a plan of the full step-wise problem: check between steps
            rep = verify.verify(boxes_only, traj)
            problems, cuts = plan_problems(scenario.solids, margins, traj.pos_m, traj.vel_m_s, traj.acc_m_s2, traj.dt_s,
                                           first_index=len(scenario.obstacles))
            if rep.ok and not problems:
                if verify.verify(scenario, traj).ok and (out.plan is None or traj.objective < out.plan.objective):
                    out.plan = traj
                    out.found_at = time.monotonic()
                if res.status == "optimal":  # optimal over a relaxation and safe: optimal (under the rules)
                    out.why = "the MILP's optimum enters no obstacle and passes the checks"
                    _say(progress, rnd, out, len(chosen), len(grown.keys))
                    break
            elif res.status == "optimal":
                fresh = (set(rep.cuts) - rules.box, set(rep.arc_cuts) - rules.arc, set(cuts) - rules.solid)
                only_between = (not rep.problems or rep.only_between_steps) and \
                    len(problems) == len({(k, s) for k, s, _ in cuts})
                if not only_between or not any(fresh):
                    out.unsafe = f"plan fails the safety verification: {(list(rep.problems) + problems)[0]}"
                    out.why = out.unsafe
                    break
                rules.box |= fresh[0]
                rules.arc |= fresh[1]
                rules.solid |= fresh[2]
                out.rule_rounds += 1
                chosen |= {grown.index(("box", b)) for _, b in fresh[0]}
                for k, s, j in fresh[2]:
                    i = grown.index(("piece", s, j))
                    _widen(grown, windows, chosen, i, {k, k + 1}, scenario.planner.n_steps)
        if res.status != "optimal":
            out.why = "time is up"
            _say(progress, rnd, out, len(chosen), len(grown.keys))
            break
        add = min(2 * add, MAX_ADD) if res.time_s < FAST_ROUND_S else 1
        fresh_obst = {i for i in missing if i not in chosen}
        picked = grown.deepest(fresh_obst, pts, add)
        for i, ks in missing.items():  # steps of chosen pieces that entered them, and the new pieces
            if i in chosen or i in picked:
                _widen(grown, windows, chosen, i, ks, scenario.planner.n_steps)
        _say(progress, rnd, out, len(chosen), len(grown.keys), added=len(picked))
    else:
        out.why = f"{MAX_ROUNDS} rounds"
    return out


def _missing(entered: dict[int, set[int]], chosen: set[int], windows: dict[int, set[int]]) -> dict[int, set[int]]:
    """Of the obstacles and steps that entered them, those the MILP did not keep out."""
    out = {}
    for i, ks in entered.items():
        miss = ks if i not in chosen else (ks - windows[i] if i in windows else set())
        if miss:
            out[i] = miss
    return out


def _widen(grown: Grown, windows: dict[int, set[int]], chosen: set[int], i: int, steps: set[int], n: int) -> None:
    """Keep obstacle ``i`` out at ``steps`` and ``STEP_WINDOW`` steps either side (a box, at every step)."""
    if STEP_WINDOW is None or grown.keys[i][0] == "box" or (i in chosen and i not in windows):
        chosen.add(i)
        return
    chosen.add(i)
    w = windows.setdefault(i, set())
    for k in steps:
        w.update(range(max(0, k - STEP_WINDOW), min(n, k + STEP_WINDOW) + 1))


def _no_plan(out: LazyResult, rules: Rules, why: str) -> None:
    """The MILP over the subset has no plan: with a plan of cost C known and no between-step rule, none of the
    full problem costs less than C (proven optimal); without one, none exists (infeasible)."""
    out.why = why
    if out.plan is not None:
        if not rules.ruled:
            out.bound = max(out.bound, out.plan.objective)
            out.why = f"no plan over the obstacles costs less than the plan ({why})"
    elif rules.ruled:
        out.unsafe = f"no plan keeps the cut steps beyond one common face ({why})"
    else:
        out.infeasible = True


def _say(progress: solve.Progress, rnd: int, out: LazyResult, n_chosen: int, n_all: int,
         added: int | None = None) -> None:
    """The progress line of a round: the obstacles in the MILP, the best plan's cost, the bound and the gap."""
    cost = out.plan.objective if out.plan is not None else float("nan")
    gap = (cost - out.bound) / cost if out.plan is not None and cost > 1e-9 else 0.0
    more = f"; {added} obstacle(s) it entered added" if added else ""
    progress.say(f"lazy round {rnd}: {n_chosen} of {n_all} obstacles, cost {cost:.4f}, bound {out.bound:.4f}, "
                 f"gap {gap:.2%}{more}", force=True)
