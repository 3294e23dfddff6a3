"""Post-solve safety verification of a ``Trajectory`` against its ``Scenario``.

Checked, with small numerical tolerances (HiGHS's feasibility tolerance is 1e-6 relative to the row size):

- every step is outside every *inflated* box (the MILP's own constraint);
- between consecutive steps, the straight segment *and* the constant-acceleration arc are outside every
  *real* box (exact tests of ``mavplan.core.geometry``);
- the dynamics (eq. 14) reproduce ``pos_m`` and ``vel_m_s`` from the start state and ``acc_m_s2``;
- |v_i| ≤ V_max, |a_i| ≤ a_max_i per axis; floor and ceiling at the steps and along the arcs;
- with an envelope, every step's velocity inside it (|v_xy| within the airspeeds, v_z within climb/sink) and
  every |a_xy| ≤ the planned turn limit (g·tan(bank), within what the least efficient airframe turns at the
  mission's ROLL_LIMIT_DEG: ``mavplan.core.turning.planned_turn_accel_m_s2``, reached over ROLL_IN_S from the
  start), and the along-track acceleration d|v_xy|/dt within [−decel, accel];
- step ``arrival_step`` is on the goal.

``verify`` returns a ``Report`` listing the problems (empty: safe); ``check`` raises ``UnsafePlanError``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mavplan.errors import UnsafePlanError
from mavplan.core.geometry import arc_intersects_box, points_inside, segment_intersects_box
from mavplan.core.obstacles import plan_problems
from mavplan.core.scenario import Scenario, envelope_problem
from mavplan.core.trajectory import Trajectory
from mavplan.core.turning import planned_turn_accel_m_s2, planned_turn_steps_m_s2
from mavplan.plan.bounds import initial_state

POS_TOL_M = 1e-4
"""Tolerance on positions (dynamics residual, goal, faces of the inflated boxes, floor)."""
LIMIT_TOL = 1e-6
"""Relative tolerance on |v| and |a| limits."""


@dataclass(frozen=True)
class Report:
    """The problems found (one line each), the (step, box) pairs whose segment or arc cuts a real box, and the
    arcs that cross the floor or the ceiling between two steps that are within."""

    problems: tuple[str, ...] = ()
    cuts: tuple[tuple[int, int], ...] = field(default_factory=tuple)
    arc_cuts: tuple[tuple[int, float, int], ...] = field(default_factory=tuple)
    """(k, t_s, +1 floor / −1 ceiling): the arc from step k is beyond the floor/ceiling at t_s into the step."""

    @property
    def only_between_steps(self) -> bool:
        """True when every problem is a cut between steps (fixable by inter-sample constraints)."""
        return bool(self.problems) and len(self.problems) == len(self.cuts) + len(self.arc_cuts)

    @property
    def ok(self) -> bool:
        return not self.problems


def _arc_z_extremes(p0: float, v0: float, a: float, dt: float) -> tuple[tuple[float, float], tuple[float, float]]:
    """((z_min, t_min), (z_max, t_max)) of z(t) = p0 + v0 t + a t²/2 on [0, dt]."""
    pts = [(p0, 0.0), (p0 + v0 * dt + 0.5 * a * dt * dt, dt)]
    if abs(a) > 1e-12:
        t = -v0 / a
        if 0.0 < t < dt:
            pts.append((p0 + v0 * t + 0.5 * a * t * t, t))
    return min(pts), max(pts)


def envelope_problems(scenario: Scenario, vel: np.ndarray, acc: np.ndarray) -> list[str]:
    """The first step at which velocities (N+1, 3) leave the vehicle's envelope, and the first acceleration
    (N, 3) beyond its bank limit (``envelope_problem`` of ``mavplan.core.scenario``, the start's check)."""
    veh = scenario.vehicle
    out = []
    if not veh.has_envelope:
        return out
    for k in range(vel.shape[0]):
        why = envelope_problem(veh, vel[k])
        if why is not None:
            out.append(f"step {k}: {why}")
            break
    cap = planned_turn_accel_m_s2(scenario)
    if cap is not None and acc.shape[0]:
        amax = np.array(planned_turn_steps_m_s2(scenario, cap, max(veh.accel_max_m_s2 or 0.0,
                                                                   veh.decel_max_m_s2 or 0.0)))[:acc.shape[0]]
        ah = np.hypot(acc[:, 0], acc[:, 1])
        k = int(np.argmax(ah - amax * (1 + LIMIT_TOL)))
        if ah[k] > amax[k] * (1 + LIMIT_TOL) + 1e-9:
            out.append(f"step {k}: horizontal acceleration {ah[k]:.4f} m/s² exceeds the planned turn limit "
                       f"{amax[k]:.4f} (g·tan(bank_max_deg), within the turn at ROLL_LIMIT_DEG, rolled into from the "
                       "start)")
    if acc.shape[0] and (veh.accel_max_m_s2 is not None or veh.decel_max_m_s2 is not None):
        along = along_track_m_s2(vel, acc)
        for name, sign, lim in (("accel_max_m_s2", 1.0, veh.accel_max_m_s2), ("decel_max_m_s2", -1.0,
                                                                             veh.decel_max_m_s2)):
            if lim is None:
                continue
            k = int(np.argmax(sign * along)) // 2
            worst = float(np.max(sign * along))
            if worst > lim * (1 + LIMIT_TOL) + 1e-6:
                out.append(f"step {k}: along-track acceleration {sign * worst:.4f} m/s² beyond vehicle.{name} {lim:g}")
    return out


def along_track_m_s2(vel: np.ndarray, acc: np.ndarray) -> np.ndarray:
    """d|v_xy|/dt (N, 2) at the start and the end of each step, velocities (N+1, 3), accelerations (N, 3).
    Within a step v turns towards a, so the along-track acceleration v·a/|v| is monotonic: these are its extremes."""
    a = acc[:, :2]
    out = []
    for v in (vel[:-1, :2], vel[1:, :2]):
        out.append(np.einsum("ij,ij->i", v, a) / np.maximum(np.hypot(v[:, 0], v[:, 1]), 1e-9))
    return np.stack(out, axis=1)


def verify(scenario: Scenario, traj: Trajectory) -> Report:
    """Check ``traj`` against ``scenario``; see the module docstring for what is checked."""
    pl = scenario.planner
    problems: list[str] = []
    cuts: list[tuple[int, int]] = []
    pos, vel, acc = traj.pos_m, traj.vel_m_s, traj.acc_m_s2
    n = acc.shape[0]
    dt = traj.dt_s
    if pos.shape != (n + 1, 3) or vel.shape != (n + 1, 3) or acc.shape != (n, 3):
        return Report((f"inconsistent shapes pos {pos.shape}, vel {vel.shape}, acc {acc.shape}",))
    if n != pl.n_steps or abs(dt - pl.dt_s) > 1e-12:
        problems.append(f"{n} steps of {dt} s, the scenario asks for {pl.n_steps} of {pl.dt_s} s")
    if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(vel)) and np.all(np.isfinite(acc))):
        return Report(("non-finite values in the trajectory",))

    p0, v0 = initial_state(scenario)
    if np.max(np.abs(pos[0] - p0)) > POS_TOL_M or np.max(np.abs(vel[0] - v0)) > POS_TOL_M:
        problems.append(f"step 0 is {pos[0].tolist()} at {vel[0].tolist()} m/s, not the start state")
    p_next = pos[:-1] + dt * vel[:-1] + 0.5 * dt * dt * acc
    v_next = vel[:-1] + dt * acc
    res_p = np.max(np.abs(p_next - pos[1:])) if n else 0.0
    res_v = np.max(np.abs(v_next - vel[1:])) if n else 0.0
    if res_p > POS_TOL_M or res_v > POS_TOL_M:
        problems.append(f"dynamics broken: position residual {res_p:.3g} m, velocity residual {res_v:.3g} m/s")

    vmax = scenario.vehicle.v_max_m_s
    amax = np.asarray(scenario.vehicle.a_max_m_s2, float)
    if np.any(np.abs(vel) > vmax * (1 + LIMIT_TOL) + 1e-9):
        k, i = np.unravel_index(np.argmax(np.abs(vel)), vel.shape)
        problems.append(f"speed {vel[k, i]:.4f} m/s on axis {'xyz'[i]} at step {k} exceeds V_max {vmax}")
    over = np.abs(acc) - amax * (1 + LIMIT_TOL) - 1e-9
    if np.any(over > 0):
        k, i = np.unravel_index(np.argmax(over), acc.shape)
        problems.append(f"acceleration {acc[k, i]:.4f} m/s² on axis {'xyz'[i]} at step {k} exceeds {amax[i]}")
    problems += envelope_problems(scenario, vel, acc)

    arc_cuts: list[tuple[int, float, int]] = []
    fl, ce = pl.floor_z_m, pl.ceiling_z_m
    for k in range(n + 1):
        if fl is not None and pos[k, 2] < fl - POS_TOL_M:
            problems.append(f"step {k} is below the floor {fl} m (z = {pos[k, 2]:.4f} m)")
        if ce is not None and pos[k, 2] > ce + POS_TOL_M:
            problems.append(f"step {k} is above the ceiling {ce} m (z = {pos[k, 2]:.4f} m)")
    for k in range(n):
        (zlo, tlo), (zhi, thi) = _arc_z_extremes(pos[k, 2], vel[k, 2], acc[k, 2], dt)
        ends_ok = all((fl is None or pos[j, 2] >= fl - POS_TOL_M) and (ce is None or pos[j, 2] <= ce + POS_TOL_M)
                      for j in (k, k + 1))
        if ends_ok and fl is not None and zlo < fl - POS_TOL_M:
            problems.append(f"below the floor {fl} m between steps {k} and {k + 1} (z = {zlo:.4f} m)")
            arc_cuts.append((k, tlo, +1))
        elif ends_ok and ce is not None and zhi > ce + POS_TOL_M:
            problems.append(f"above the ceiling {ce} m between steps {k} and {k + 1} (z = {zhi:.4f} m)")
            arc_cuts.append((k, thi, -1))

    a = traj.arrival_step
    if not 0 <= a <= n:
        problems.append(f"arrival step {a} is outside 0..{n}")
    else:
        miss = float(np.max(np.abs(pos[a] - np.asarray(scenario.goal_pos_m, float))))
        if miss > POS_TOL_M:
            problems.append(f"step {a} misses the goal by {miss:.4f} m")

    for b, (real, infl) in enumerate(zip(scenario.obstacles, scenario.inflated_obstacles)):
        inside = points_inside(pos, infl, tol_m=POS_TOL_M)
        if np.any(inside):
            k = int(np.argmax(inside))
            problems.append(f"step {k} at {np.round(pos[k], 3).tolist()} is inside obstacle {b} grown by the margin")
        lo, hi = np.asarray(real.min_m), np.asarray(real.max_m)
        # only steps whose bounding box of the arc meets the real box need the exact tests
        seg_lo = np.minimum(pos[:-1], pos[1:]) - 0.125 * np.abs(acc) * dt * dt - 1e-6
        seg_hi = np.maximum(pos[:-1], pos[1:]) + 0.125 * np.abs(acc) * dt * dt + 1e-6
        near = np.nonzero(np.all((seg_hi > lo) & (seg_lo < hi), axis=1))[0]
        for k in near:
            k = int(k)
            seg = segment_intersects_box(pos[k], pos[k + 1], real)
            arc = arc_intersects_box(pos[k], vel[k], acc[k], dt, real)
            if seg or arc:
                what = "segment and arc" if seg and arc else "segment" if seg else "arc"
                problems.append(f"the {what} from step {k} to {k + 1} cuts obstacle {b}")
                cuts.append((k, b))
    if scenario.solids:  # polygons and cylinders: grown pieces at the steps, the real shapes between them
        margins = [scenario.solid_margin_of(s) for s in range(len(scenario.solids))]
        problems += plan_problems(scenario.solids, margins, pos, vel, acc, dt,
                                  first_index=len(scenario.obstacles))[0]
    return Report(tuple(problems), tuple(cuts), tuple(arc_cuts))


def check(scenario: Scenario, traj: Trajectory) -> None:
    """Raise ``UnsafePlanError`` (first problem, and how many more) unless ``traj`` passes ``verify``."""
    rep = verify(scenario, traj)
    if not rep.ok:
        more = f" (and {len(rep.problems) - 1} more problems)" if len(rep.problems) > 1 else ""
        raise UnsafePlanError(f"{scenario.name}: plan fails the safety verification: {rep.problems[0]}{more}")
