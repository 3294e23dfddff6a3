"""Trajectory → the waypoints an autopilot flies as straight legs (``select_waypoints``).

The MILP samples the path every ``dt_s`` (3–5 m apart); a fixed-wing autopilot flies *straight legs*
between waypoints.  ``select_waypoints`` keeps a subset of the samples such that every straight leg

* stays outside every inflated box (``mavplan.core.geometry.segment_intersects_box``, the exact test),
* deviates from the planned trajectory by at most ``tolerance_m`` (default: the safety margin),
* spans at most ``spacing_s`` of planned time (default 1 s: measured in ArduPlane SITL to track best; the
  mission's default is ``mavplan.mission.options.ENVELOPE_SPACING_S``, 0.5 s, when the scenario holds the aircraft to a fixed-wing
  envelope: ``MissionOptions.envelope_spacing_s``),

and ends exactly at the goal.  Among the subsets with the fewest waypoints it takes the one whose
shortest leg is longest (even spacing).  Anything that cannot be made safe raises ``UnsafePlanError``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mavplan.core.scenario import Box, Scenario
from mavplan.core.trajectory import Trajectory
from mavplan.errors import InputError, UnsafePlanError
from mavplan.mission.legs import box_label, grown_pieces, leg_hit, point_segment_distances, solid_hit
from mavplan.mission.turns import envelope_roll_limit_deg, turn_lead_m, turn_speed_m_s, unflyable_turns





@dataclass(frozen=True)
class Selection:
    """The waypoints chosen from a trajectory.

    ``path_m`` (P, 3): the planned polyline (start, samples up to arrival, exactly the goal); ``t_s`` (P,)
    its times.  ``index`` (K,): chosen rows of ``path_m``, first 0, last P-1; ``points_m`` (K, 3) those rows.
    ``deviation_m`` (K-1,): bound on each leg's distance from the continuous planned trajectory.
    ``cruise_cap_m_s``: the most the one cruise speed may be (``cruise_m_s``; inf: no cap).
    """

    path_m: np.ndarray
    t_s: np.ndarray
    index: np.ndarray
    points_m: np.ndarray
    deviation_m: np.ndarray
    cruise_cap_m_s: float = math.inf

    def __post_init__(self) -> None:
        for name in ("path_m", "t_s", "index", "points_m", "deviation_m"):  # read-only copies
            arr = np.array(getattr(self, name), dtype=int if name == "index" else float)
            arr.flags.writeable = False
            object.__setattr__(self, name, arr)


    @property
    def cruise_m_s(self) -> float:
        """The mean planned speed along ``path_m``, at most ``cruise_cap_m_s`` (0.1 m/s): the one cruise speed of
        the mission (its DO_CHANGE_SPEED and AIRSPEED_CRUISE)."""
        mean = float(np.mean(np.linalg.norm(np.diff(self.path_m, axis=0), axis=1) / np.diff(self.t_s)))
        return round(min(mean, self.cruise_cap_m_s), 1)


def planned_path(scenario: Scenario, traj: Trajectory) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(path_m (P, 3), t_s (P,), err_m (P-1,)): the plan as a polyline from the true start to exactly the goal.

    With ``predict_initial_state`` the first sample is one step ahead of the start; the constant-velocity
    step from the start to it is prepended.  The sample at ``arrival_step`` is replaced by the exact goal
    (it must already be within 1 cm of it).  Where the chord between two samples clips the corner of an
    inflated box (the planner keeps the samples outside the inflated boxes and the arcs outside the real
    ones), a point on the box's edge is inserted (``_corner_detour``).  ``err_m[k]`` bounds the distance
    of the continuous trajectory from piece k: the arc's sag |a|·dt²/8, plus the detour's offset.
    """
    a = int(traj.arrival_step)
    if not 0 < a <= traj.n_steps:
        raise InputError(f"trajectory arrival_step {a} is outside 1..{traj.n_steps}")
    pos = np.array(traj.pos_m[: a + 1], dtype=float)
    t = np.array(traj.t_s[: a + 1], dtype=float)
    acc = np.array(traj.acc_m_s2[:a], dtype=float)
    if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(t)) and np.all(np.isfinite(acc))):
        raise InputError("trajectory holds a non-finite value")
    goal = np.asarray(scenario.goal_pos_m, float)
    miss = float(np.linalg.norm(pos[-1] - goal))
    if miss > 0.01:
        raise InputError(f"trajectory ends {miss:.3f} m from the goal at its arrival step {a}")
    pos[-1] = goal
    start = np.asarray(scenario.start_pos_m, float)
    if np.linalg.norm(pos[0] - start) > 1e-6:
        pos = np.vstack([start, pos])
        t = np.concatenate([[t[0] - traj.dt_s], t])
        acc = np.vstack([np.zeros(3), acc])
    sag = np.linalg.norm(acc, axis=1) * np.diff(t) ** 2 / 8.0
    return _detour_corners(scenario, pos, t, sag)

def _corner_detour(a: np.ndarray, b: np.ndarray, box: Box) -> np.ndarray | None:
    """A point c on an edge of ``box`` such that a→c and c→b both stay outside it, or None.

    The chord a→b between two samples outside a box can clip the box's corner: it enters through one
    face (axis i) and leaves through another (axis j ≠ i).  c takes the entry face's value on axis i, the
    exit face's value on axis j, and the chord's middle inside the box on the third axis; a→c then keeps
    to the outer side of the entry plane and c→b to the outer side of the exit plane.
    """
    lo, hi = np.asarray(box.min_m, float), np.asarray(box.max_m, float)
    d = b - a
    enter, leave = np.full(3, -np.inf), np.full(3, np.inf)
    for k in range(3):
        if abs(d[k]) > 1e-12:
            t_lo, t_hi = (lo[k] - a[k]) / d[k], (hi[k] - a[k]) / d[k]
            enter[k], leave[k] = min(t_lo, t_hi), max(t_lo, t_hi)
    i, j = int(np.argmax(enter)), int(np.argmin(leave))
    if i == j or not np.isfinite(enter[i]) or not np.isfinite(leave[j]):
        return None
    c = a + d * (0.5 * (max(enter[i], 0.0) + min(leave[j], 1.0)))
    c[i] = lo[i] if d[i] > 0 else hi[i]
    c[j] = hi[j] if d[j] > 0 else lo[j]
    return c


def _detour_corners(scenario: Scenario, path: np.ndarray, t: np.ndarray,
                    err: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Insert ``_corner_detour`` points where a step's chord clips an inflated box; raises UnsafePlanError.

    ``err`` (P-1,) bounds each piece's distance to the continuous trajectory; an inserted point c adds
    its distance from the chord it replaces to both new pieces.
    """
    boxes = scenario.inflated_obstacles
    out_p, out_t, out_e = [path[0]], [t[0]], []
    for k in range(len(path) - 1):
        a, b = path[k], path[k + 1]
        hit = leg_hit(a, b, boxes)
        if hit is not None:
            c = _corner_detour(a, b, boxes[hit])
            if c is None or leg_hit(a, c, boxes) is not None or leg_hit(c, b, boxes) is not None:
                raise UnsafePlanError(
                    f"the planned trajectory's own step {k}→{k + 1} (t = {t[k]:.2f}–{t[k + 1]:.2f} s) cuts "
                    f"{box_label(scenario, hit)} grown by the safety margin, and no corner point avoids it")
            h = float(point_segment_distances(c[None, :], a, b)[0])
            out_p.append(c)
            out_t.append(0.5 * (t[k] + t[k + 1]))
            out_e += [err[k] + h, err[k] + h]
        else:
            out_e.append(err[k])
        out_p.append(b)
        out_t.append(t[k + 1])
    return np.array(out_p), np.array(out_t), np.array(out_e)


def select_waypoints(scenario: Scenario, traj: Trajectory, tolerance_m: float | None = None,
                     spacing_s: float | None = 1.0) -> Selection:
    """Choose the waypoints (see the module docstring for the rule); raises ``UnsafePlanError``.

    A leg i→j is allowed when it enters no inflated box, ``t_j - t_i ≤ spacing_s`` (no limit for None/0)
    and its deviation bound ≤ ``tolerance_m``.  The bound is the largest distance of the path points between
    i and j from the leg plus the largest ``err_m`` of the pieces between them (see ``planned_path``: the
    continuous trajectory stays that close to its polyline, and by convexity the polyline stays within its
    vertices' largest distance of the leg).  Consecutive path points are always allowed (they clear the
    boxes by construction).  The answer has the fewest legs; among those, the longest shortest leg.
    """
    path, t, err = planned_path(scenario, traj)
    tol = scenario.planner.safety_margin_m if tolerance_m is None else float(tolerance_m)
    spacing = None if not spacing_s else float(spacing_s)
    boxes = scenario.inflated_obstacles
    pieces = grown_pieces(scenario)
    n = len(path)

    # allowed[i] = list of (j, length, deviation)
    allowed: list[list[tuple[int, float, float]]] = [[] for _ in range(n)]
    for i in range(n - 1):
        for j in range(i + 1, n):
            if spacing is not None and j > i + 1 and t[j] - t[i] > spacing + 1e-9:
                break
            inner = path[i + 1 : j]
            dev = float(np.max(point_segment_distances(inner, path[i], path[j]))) if len(inner) else 0.0
            dev += float(np.max(err[i:j]))
            if j > i + 1 and dev > tol:
                continue
            if leg_hit(path[i], path[j], boxes) is not None:
                continue  # (consecutive points always clear: planned_path made sure)
            if j > i + 1 and solid_hit(path[i], path[j], pieces) is not None:
                continue  # (consecutive points: the planner kept that segment out of the real solid)
            allowed[i].append((j, float(np.linalg.norm(path[j] - path[i])), dev))

    index = _fewest_legs(allowed, n)
    # A waypoint whose turn the aircraft cannot make between its legs makes ArduPlane loop (see
    # ``unflyable_turns``): drop the too-short legs there and choose again, while a chain remains.
    for _ in range(n):
        bad = unflyable_turns(path, t, index)
        if not bad:
            break
        drop = set()
        for k in bad:
            lead = turn_lead_m(path, t, index[k - 1], index[k], index[k + 1])
            for a, b in ((index[k - 1], index[k]), (index[k], index[k + 1])):
                if float(np.hypot(*(path[b, :2] - path[a, :2]))) < lead:
                    drop.add((int(a), int(b)))
        trial = [[e for e in allowed[i] if (i, e[0]) not in drop] for i in range(n)]
        try:
            candidate = _fewest_legs(trial, n)
        except UnsafePlanError:
            break  # no chain avoids it: keep the last one (the validator shows what is flown)
        allowed, index = trial, candidate
    devs = np.array([next(d for j, _, d in allowed[i] if j == k) for i, k in zip(index[:-1], index[1:])])
    return Selection(path_m=path, t_s=t, index=index, points_m=path[index], deviation_m=devs,
                     cruise_cap_m_s=cruise_cap_m_s(scenario, traj))


def cruise_cap_m_s(scenario: Scenario, traj: Trajectory) -> float:
    """The most a fixed-wing's one cruise speed may be (inf without an envelope): the speed at which the plan's
    tightest turn is flown at the mission's ROLL_LIMIT_DEG (``turn_speed_m_s``), at least the envelope's
    airspeed_min (the plan flies no slower)."""
    v = scenario.vehicle
    if not v.has_envelope:
        return math.inf
    cap = turn_speed_m_s(traj, envelope_roll_limit_deg(scenario))
    return max(cap, v.airspeed_min_m_s) if v.airspeed_min_m_s is not None else cap

def _fewest_legs(allowed: list[list[tuple[int, float, float]]], n: int) -> np.ndarray:
    """Rows (K,) of the chain 0 → n-1 with the fewest allowed legs, then the longest shortest leg."""
    # Layered DP: layer c holds, per node, the best shortest-leg length over paths of c legs from node 0.
    best = np.full(n, -np.inf)
    best[0] = np.inf
    parents: list[np.ndarray] = []
    while True:
        nxt = np.full(n, -np.inf)
        par = np.full(n, -1, dtype=int)
        for i in np.flatnonzero(best > -np.inf):
            for j, length, _ in allowed[i]:
                v = min(best[i], length)
                if v > nxt[j]:
                    nxt[j], par[j] = v, i
        parents.append(par)
        if nxt[n - 1] > -np.inf:
            break
        if not np.any(nxt > -np.inf) or len(parents) > n:
            raise UnsafePlanError("no chain of safe straight legs follows the planned trajectory to the goal")
        best = nxt
    index = [n - 1]
    for par in reversed(parents):
        index.append(int(par[index[-1]]))
    return np.array(index[::-1])
