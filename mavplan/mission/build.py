"""Trajectory → waypoints an autopilot can fly safely → geodetic ``mavplan.mission.items.Mission``.

The MILP samples the path every ``dt_s`` (3–5 m apart); a fixed-wing autopilot flies *straight legs*
between waypoints.  ``select_waypoints`` keeps a subset of the samples such that every straight leg

* stays outside every inflated box (``mavplan.core.geometry.segment_intersects_box``, the exact test),
* deviates from the planned trajectory by at most ``tolerance_m`` (default: the safety margin),
* spans at most ``spacing_s`` of planned time (default 1 s: measured in ArduPlane SITL to track best),

and ends exactly at the goal.  Among the subsets with the fewest waypoints it takes the one whose
shortest leg is longest (even spacing).  ``plan_mission`` then adds what the aircraft needs around the
plan — an optional take-off lead-in, DO_CHANGE_SPEED, the end behaviour (loiter, RTL, landing), the
ArduPilot home row — checks every leg it adds against the inflated boxes too, converts ENU to WGS84
with ``pymap3d`` and derives the ArduPlane parameters the mission needs (``ardupilot_params``).

Anything that cannot be made safe raises ``UnsafePlanError``; bad options raise ``InputError``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mavplan.mission import items as mi
from mavplan.errors import InputError, UnsafePlanError
from mavplan.core.geodesy import deg_to_e7, enu_to_geodetic, geodetic_to_enu
from mavplan.core.geometry import points_distance, segment_distance, segment_intersects_box
from mavplan.core.scenario import Box, Origin, Scenario
from mavplan.core.trajectory import Trajectory

G_M_S2 = 9.80665
AUTOPILOTS = ("ardupilot", "px4")
END_BEHAVIOURS = ("loiter", "rtl", "land")
ROUNDING_TOL_M = 0.01
"""Legs of the *rounded* mission (degE7, mm altitudes: ≤ 6 mm) are re-checked with boxes shrunk by this."""
FACE_TOL_M = 1e-4
"""A leg this close inside a face still touches it (the planner's solver tolerance; as ``mavplan.plan.verify``)."""
L1_DAMPING = 0.75
"""ArduPlane's default NAVL1_DAMPING, which the NAVL1_PERIOD rule assumes (and leaves unchanged)."""


@dataclass(frozen=True)
class MissionOptions:
    """How a trajectory becomes a mission.  ``None`` means "derive it from the plan".

    ``autopilot``: ``"ardupilot"`` (home row at seq 0) or ``"px4"`` (no home row).
    ``end``: after the goal, ``"loiter"`` (NAV_LOITER_UNLIM on a circle through the goal), ``"rtl"`` or
    ``"land"`` (DO_LAND_START → approach waypoint → NAV_LAND at home).
    ``takeoff``: start with NAV_TAKEOFF and a lead-in of ``lead_in_m`` along the start heading that
    brings the aircraft onto the start point, heading and height (climbing first to ``takeoff_alt_m``,
    default max(start height, 20 m), never above the ceiling).
    ``tolerance_m``: largest allowed distance between a leg and the planned trajectory (default: the
    scenario's safety margin).  ``spacing_s``: largest planned time between waypoints; ``None`` or 0
    means no limit (fewest waypoints: long chords, which SITL tracked worse).
    ``acceptance_radius_m``: param2 of every plan waypoint (default: a quarter of the shorter adjacent
    leg, 2–50 m, whole metres as ArduPlane stores it).  ``loiter_radius_m``: default v²/(g·tan 30°).
    ``speed_step_m_s``: when set, a DO_CHANGE_SPEED is added wherever a leg's planned speed differs from
    the last commanded one by more than this (default: one DO_CHANGE_SPEED with the mean planned speed).
    ``max_items``: refuse missions longer than the autopilot can hold.  ``fence``: add the obstacles as
    exclusion polygons (boxes the mission flies over are left out, with a note).
    """

    autopilot: str = "ardupilot"
    end: str = "loiter"
    takeoff: bool = False
    lead_in_m: float = 400.0
    takeoff_alt_m: float | None = None
    tolerance_m: float | None = None
    spacing_s: float | None = 1.0
    acceptance_radius_m: float | None = None
    loiter_radius_m: float | None = None
    land_approach_m: float = 300.0
    land_glide_deg: float = 5.0
    speed_step_m_s: float | None = None
    max_items: int = 650
    fence: bool = False

    def check(self) -> None:
        """Raise ``InputError`` naming the first bad option."""
        if self.autopilot not in AUTOPILOTS:
            raise InputError(f"autopilot must be one of {', '.join(AUTOPILOTS)}, got {self.autopilot!r}")
        if self.end not in END_BEHAVIOURS:
            raise InputError(f"end behaviour must be one of {', '.join(END_BEHAVIOURS)}, got {self.end!r}")
        positive = {"lead_in_m": self.lead_in_m, "land_approach_m": self.land_approach_m,
                    "land_glide_deg": self.land_glide_deg}
        optional_positive = {"takeoff_alt_m": self.takeoff_alt_m, "acceptance_radius_m": self.acceptance_radius_m,
                             "loiter_radius_m": self.loiter_radius_m, "speed_step_m_s": self.speed_step_m_s}
        for name, v in {**positive, **{k: v for k, v in optional_positive.items() if v is not None}}.items():
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InputError(f"{name} must be a finite number > 0, got {v}")
        for name, v in (("tolerance_m", self.tolerance_m), ("spacing_s", self.spacing_s)):
            if v is not None and not (math.isfinite(v) and v >= 0):
                raise InputError(f"{name} must be a finite number >= 0, got {v}")
        if not self.land_glide_deg < 45:
            raise InputError(f"land_glide_deg must be below 45°, got {self.land_glide_deg}")
        if self.acceptance_radius_m is not None and not 1 <= self.acceptance_radius_m <= 255:
            raise InputError(f"acceptance_radius_m must be within 1–255 m (ArduPlane stores a byte), "
                             f"got {self.acceptance_radius_m}")
        if isinstance(self.max_items, bool) or not isinstance(self.max_items, int) or self.max_items < 2:
            raise InputError(f"max_items must be an integer >= 2, got {self.max_items}")


@dataclass(frozen=True)
class Selection:
    """The waypoints chosen from a trajectory.

    ``path_m`` (P, 3): the planned polyline (start, samples up to arrival, exactly the goal); ``t_s`` (P,)
    its times.  ``index`` (K,): chosen rows of ``path_m``, first 0, last P-1; ``points_m`` (K, 3) those rows.
    ``deviation_m`` (K-1,): bound on each leg's distance from the continuous planned trajectory.
    """

    path_m: np.ndarray
    t_s: np.ndarray
    index: np.ndarray
    points_m: np.ndarray
    deviation_m: np.ndarray


@dataclass(frozen=True)
class MissionBuild:
    """``plan_mission``'s answer: the mission and what was decided on the way.

    ``flown_m`` (F, 3): the ENU corners of the straight legs the mission flies (take-off climb, lead-in,
    plan waypoints, landing), all checked against the inflated boxes.  ``notes``: one-line remarks for the
    user (e.g. a box left out of the fence).  ``min_leg_clearance_m``: smallest distance from a flown leg
    to a *real* box.
    """

    mission: mi.Mission
    selection: Selection
    flown_m: np.ndarray
    notes: tuple[str, ...]
    min_leg_clearance_m: float
    loiter_center_m: tuple[float, float, float] | None = None
    loiter_radius_m: float | None = None


# ------------------------------------------------------------------------------------------- selection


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
        hit = _leg_hit(a, b, boxes)
        if hit is not None:
            c = _corner_detour(a, b, boxes[hit])
            if c is None or _leg_hit(a, c, boxes) is not None or _leg_hit(c, b, boxes) is not None:
                raise UnsafePlanError(
                    f"the planned trajectory's own step {k}→{k + 1} (t = {t[k]:.2f}–{t[k + 1]:.2f} s) cuts "
                    f"{_box_label(scenario, hit)} grown by the safety margin, and no corner point avoids it")
            h = float(_point_segment_distances(c[None, :], a, b)[0])
            out_p.append(c)
            out_t.append(0.5 * (t[k] + t[k + 1]))
            out_e += [err[k] + h, err[k] + h]
        else:
            out_e.append(err[k])
        out_p.append(b)
        out_t.append(t[k + 1])
    return np.array(out_p), np.array(out_t), np.array(out_e)


def _point_segment_distances(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distances (M,) from points (M, 3) to the segment a→b."""
    d = b - a
    dd = float(d @ d)
    if dd < 1e-18:
        return np.linalg.norm(p - a, axis=1)
    s = np.clip((p - a) @ d / dd, 0.0, 1.0)
    return np.linalg.norm(p - (a + s[:, None] * d), axis=1)


def _leg_hit(a: np.ndarray, b: np.ndarray, boxes: tuple[Box, ...], tol_m: float = FACE_TOL_M) -> int | None:
    """Index of the first box the segment a→b enters (boxes shrunk by ``tol_m``), or None."""
    lo_ab, hi_ab = np.minimum(a, b), np.maximum(a, b)
    for k, box in enumerate(boxes):
        if np.any(hi_ab <= np.asarray(box.min_m)) or np.any(lo_ab >= np.asarray(box.max_m)):
            continue  # bounding boxes apart: cannot meet
        if segment_intersects_box(a, b, box, tol_m=tol_m):
            return k
    return None


def select_waypoints(scenario: Scenario, traj: Trajectory, tolerance_m: float | None = None,
                     spacing_s: float | None = 1.0) -> Selection:
    """Choose the waypoints (see the module docstring for the rule); raises ``UnsafePlanError``.

    A leg i→j is allowed when it enters no inflated box, ``t_j - t_i ≤ spacing_s`` (no limit for None/0),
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
    n = len(path)

    # allowed[i] = list of (j, length, deviation)
    allowed: list[list[tuple[int, float, float]]] = [[] for _ in range(n)]
    for i in range(n - 1):
        for j in range(i + 1, n):
            if spacing is not None and j > i + 1 and t[j] - t[i] > spacing + 1e-9:
                break
            inner = path[i + 1 : j]
            dev = float(np.max(_point_segment_distances(inner, path[i], path[j]))) if len(inner) else 0.0
            dev += float(np.max(err[i:j]))
            if j > i + 1 and dev > tol:
                continue
            if _leg_hit(path[i], path[j], boxes) is not None:
                continue  # (consecutive points always clear: planned_path made sure)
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
            lead = _turn_lead_m(path, t, index[k - 1], index[k], index[k + 1])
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
    return Selection(path_m=path, t_s=t, index=index, points_m=path[index], deviation_m=devs)


def _steepest_climb_deg(path: np.ndarray, t: np.ndarray, window_s: float = 1.0) -> float:
    """Steepest climb angle (deg) of the polyline ``path`` (P, 3) over chords spanning ≥ ``window_s`` of ``t`` (P,).

    A window rather than each piece: a corner-detour point splits a step into two short pieces whose
    slopes say nothing about what the aircraft must climb.
    """
    best = 0.0
    j = 0
    for i in range(len(path)):
        j = max(j, i + 1)
        while j < len(path) - 1 and t[j] - t[i] < window_s - 1e-9:
            j += 1
        if j >= len(path):
            break
        d = path[j] - path[i]
        best = max(best, math.degrees(math.atan2(float(d[2]), float(np.hypot(d[0], d[1])))))
    return best


PITCH_HEADROOM_DEG = 7.0
"""TECS_PITCH_MAX above the steepest planned flight-path angle (``ardupilot_params``)."""
TURN_BANK_DEG = 45.0
"""ArduPlane's default ROLL_LIMIT_DEG: the tightest turn the mission may ask for (``unflyable_turns``)."""


def _turn_lead_m(path: np.ndarray, t: np.ndarray, a: int, c: int, b: int) -> float:
    """Distance before waypoint ``c`` where a turn from leg a→c onto c→b must start: R·tan(Δψ/2).

    R = v²/(g·tan TURN_BANK_DEG) at the faster of the two legs' planned horizontal speeds; Δψ is the
    horizontal heading change at c.  Rows of ``path`` (P, 3), times ``t`` (P,).
    """
    u, w = path[c, :2] - path[a, :2], path[b, :2] - path[c, :2]
    lu, lw = float(np.hypot(*u)), float(np.hypot(*w))
    if lu < 1e-9 or lw < 1e-9:
        return 0.0
    turn = abs(math.atan2(u[0] * w[1] - u[1] * w[0], float(u @ w)))
    v = max(lu / max(t[c] - t[a], 1e-9), lw / max(t[b] - t[c], 1e-9))
    radius = v * v / (G_M_S2 * math.tan(math.radians(TURN_BANK_DEG)))
    return radius * math.tan(min(turn, math.radians(179.0)) / 2.0)


def unflyable_turns(path: np.ndarray, t: np.ndarray, index: np.ndarray) -> list[int]:
    """Positions k (into ``index`` (K,)) of waypoints whose turn does not fit between their legs.

    At the planned speed and a bank of TURN_BANK_DEG the aircraft needs R·tan(Δψ/2) before and after
    the waypoint to turn onto the next leg; when a leg is shorter the aircraft is already past the
    *next* waypoint when it completes this one, and ArduPlane's ``Plane::set_next_WP`` then restarts
    the leg from where the aircraft is ("are we already past the waypoint?") — it turns back and flies
    a full circle.  (Measured: a corner detour 4 m and 6 m from its neighbours at 16 m/s.)
    """
    out = []
    for k in range(1, len(index) - 1):
        a, c, b = int(index[k - 1]), int(index[k]), int(index[k + 1])
        lead = _turn_lead_m(path, t, a, c, b)
        shortest = min(float(np.hypot(*(path[c, :2] - path[a, :2]))), float(np.hypot(*(path[b, :2] - path[c, :2]))))
        if lead > shortest:
            out.append(k)
    return out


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


def _box_label(scenario: Scenario, index: int) -> str:
    """``obstacles[i] (name)``: how messages name a box."""
    name = scenario.obstacles[index].name
    return f"obstacles[{index}]" + (f" ({name})" if name else "")


# ------------------------------------------------------------------------------------- mission pieces


def _horizontal_unit(v: np.ndarray, what: str) -> np.ndarray:
    h = np.array([v[0], v[1], 0.0])
    norm = float(np.linalg.norm(h))
    if norm < 1.0:
        raise InputError(f"{what}: horizontal speed {norm:.2f} m/s is too low to give a heading")
    return h / norm


def _lead_in(scenario: Scenario, o: MissionOptions) -> tuple[np.ndarray, float]:
    """ENU points (3, 3) of the lead-in, farthest first, and the take-off altitude (m above home)."""
    start = np.asarray(scenario.start_pos_m, float)
    vel = np.asarray(scenario.start_vel_m_s, float)
    u = _horizontal_unit(vel, "take-off lead-in")
    slope = vel[2] / float(np.hypot(vel[0], vel[1]))
    ceiling = scenario.planner.ceiling_z_m
    if o.takeoff_alt_m is None:
        h_to = max(start[2], 20.0) if ceiling is None else min(max(start[2], 20.0), ceiling)
    else:
        h_to = float(o.takeoff_alt_m)
        if ceiling is not None and h_to > ceiling:
            raise InputError(f"takeoff_alt_m {h_to:g} m is above the scenario's ceiling_z_m {ceiling:g} m")
    pts = []
    for frac in (1.0, 2.0 / 3.0, 1.0 / 3.0):
        d = o.lead_in_m * frac
        z = start[2] + max(-slope * d, (h_to - start[2]) * frac)
        if ceiling is not None:
            z = min(z, ceiling)
        pts.append(start - u * d + np.array([0.0, 0.0, z - start[2]]))
    return np.array(pts), h_to


def _ring_conflict(center: np.ndarray, r: float, z: float, boxes: tuple[Box, ...], disc: bool) -> int | None:
    """Index of the first box a horizontal circle (with ``disc``: the whole disc) of radius r at height z meets."""
    for k, box in enumerate(boxes):
        if not box.min_m[2] < z < box.max_m[2]:
            continue
        lo, hi = np.asarray(box.min_m[:2]), np.asarray(box.max_m[:2])
        c = center[:2]
        dmin = float(np.linalg.norm(np.maximum(np.maximum(lo - c, c - hi), 0.0)))
        dmax = float(np.linalg.norm(np.maximum(np.abs(c - lo), np.abs(c - hi))))
        if dmin < r and (disc or r < dmax):
            return k
    return None


def _loiter(scenario: Scenario, goal: np.ndarray, v_goal: np.ndarray, radius_m: float) -> tuple[np.ndarray, float]:
    """Loiter centre (3,) and signed radius (+ clockwise): a circle through the goal, tangent to the arrival."""
    boxes = scenario.inflated_obstacles
    try:
        u = _horizontal_unit(v_goal, "loiter at the goal")
    except InputError:
        u = None
    candidates: list[tuple[np.ndarray, float, bool]] = []
    if u is not None:
        right = np.array([u[1], -u[0], 0.0])
        candidates += [(goal + right * radius_m, radius_m, False), (goal - right * radius_m, -radius_m, False)]
    best = None
    for center, signed, disc in candidates:
        if _ring_conflict(center, radius_m, goal[2], boxes, disc) is None:
            clearance = _ring_clearance(center, radius_m, goal[2], scenario.obstacles)
            if best is None or clearance > best[2]:
                best = (center, signed, clearance)
    if best is None and _ring_conflict(goal, radius_m, goal[2], boxes, disc=True) is None:
        best = (goal.copy(), radius_m, 0.0)  # no tangent circle fits: centred on the goal, whose disc is clear
    if best is None:
        raise UnsafePlanError(
            f"no loiter circle of radius {radius_m:.0f} m at the goal clears the boxes grown by the safety "
            f"margin; give a smaller --loiter-radius-m or another --end")
    return best[0], best[1]


def _ring_clearance(center: np.ndarray, r: float, z: float, boxes: tuple[Box, ...]) -> float:
    ang = np.linspace(0.0, 2 * np.pi, 721)
    ring = np.column_stack([center[0] + r * np.cos(ang), center[1] + r * np.sin(ang), np.full_like(ang, z)])
    return min((float(np.min(points_distance(ring, b))) for b in boxes), default=math.inf)


def _landing(scenario: Scenario, goal: np.ndarray, o: MissionOptions) -> tuple[np.ndarray, np.ndarray]:
    """Approach point and landing point (ENU, each (3,)): landing at home, heading chosen to clear the boxes.

    Every heading in 10° steps is tried; legs goal→approach→touchdown must clear the inflated boxes and
    the turn onto final at the approach point must be at most 150°.  The cost is the path length plus
    50 m per radian of that turn (a turn is flown wide); the cheapest heading is taken.
    """
    boxes = scenario.inflated_obstacles
    land = np.zeros(3)
    h_app = o.land_approach_m * math.tan(math.radians(o.land_glide_deg))
    best = None
    for deg in range(0, 360, 10):
        u = np.array([math.cos(math.radians(deg)), math.sin(math.radians(deg)), 0.0])
        app = land - u * o.land_approach_m + np.array([0.0, 0.0, h_app])
        inbound = app - goal
        turn = 0.0
        if np.linalg.norm(inbound[:2]) > 1e-6:
            cos_turn = float(inbound[:2] @ u[:2]) / float(np.linalg.norm(inbound[:2]))
            turn = math.acos(min(max(cos_turn, -1.0), 1.0))
            if turn > math.radians(150.0):
                continue
        if _leg_hit(goal, app, boxes) is not None or _leg_hit(app, land, boxes) is not None:
            continue
        cost = float(np.linalg.norm(inbound)) + o.land_approach_m + 50.0 * turn
        if best is None or cost < best[0]:
            best = (cost, app)
    if best is None:
        raise UnsafePlanError("no straight landing approach to home clears the boxes grown by the safety margin")
    return best[1], land


# --------------------------------------------------------------------------------------- parameters


def _round_up(x: float, step: float) -> float:
    return math.ceil(x / step - 1e-9) * step


def ardupilot_params(scenario: Scenario, sel: Selection, wp_radius_m: int, loiter_radius_m: float | None,
                     end: str) -> tuple[tuple[str, float], ...]:
    """ArduPlane parameters the mission needs, derived from the plan (names of ArduPlane 4.5 and later).

    Fitted to ArduPlane 4.5/4.6 (AIRSPEED_CRUISE and RTL_ALTITUDE are the 4.5 names of TRIM_ARSPD_CM and
    ALT_HOLD_RTL).  In SITL on paper scenario 2 ArduPlane's defaults (AIRSPEED_CRUISE 22, WP_RADIUS 50,
    NAVL1_PERIOD 15, TECS_HDEM_TCONST 3) flew 4.3 m inside a real box; AIRSPEED_CRUISE = the mean planned
    speed, WP_RADIUS 5, NAVL1_PERIOD 6, TECS_HDEM_TCONST 0.5, TECS_SPDWEIGHT 0.5 stayed 2.3 m clear.
    The rules below reproduce those values for 1 s waypoint spacing and scale them with the plan:

    * AIRSPEED_CRUISE: mean planned speed (TECS holds it; the plan has no wind).
    * AIRSPEED_MAX: at least the fastest planned speed, so ArduPlane does not clamp the cruise speed.
    * WP_RADIUS: the median fitted acceptance radius (it also caps the L1 turn anticipation, so corners
      are not cut).
    * NAVL1_PERIOD: proportional to the median leg time, 6 s per second of leg (L1 distance ≈ 1.4 legs at
      NAVL1_DAMPING 0.75), within 5–20 s.
    * TECS_HDEM_TCONST: the height-demand filter lags a climb of rate w by w·τ; τ is chosen so the lag at
      the steepest planned climb or sink is at most a quarter of the safety margin, within 0.5–3 s
      (ArduPilot documents 1–5 s; 0.5 s was flown in SITL without trouble).
    * TECS_SPDWEIGHT 0.5: favour height over airspeed (the boxes' tops make height the critical axis).
    * TECS_CLMB_MAX / TECS_SINK_MAX: at least 1.2 × the steepest planned climb / sink (default 5 m/s),
      so TECS does not clip the planned height profile.  The airframe must be able to do it.
    * TECS_PITCH_MAX: the steepest planned flight-path angle + PITCH_HEADROOM_DEG (the angle of attack and
      room to catch up), at least ArduPlane's 15°, at most 45°; PTCH_LIM_MAX_DEG is raised to it when above
      its default 20° (TECS takes the smaller of the two).  With 15° a 14° planned climb was flown
      pitch-limited and ran 8 m low into a box; the aircraft itself climbs 14° at 14 m/s on 32 % throttle.
    * WP_LOITER_RAD: the loiter radius (loiter end, and the loiter at home after RTL).
    * RTL_ALTITUDE -1 (RTL end): return at the current height, the leg that was checked against the boxes.
    """
    path, t = sel.path_m, sel.t_s
    vel = np.diff(path, axis=0) / np.diff(t)[:, None]
    speed = np.linalg.norm(vel, axis=1)
    cruise = round(float(np.mean(speed)), 1)
    leg_t = float(np.median(np.diff(t[sel.index])))
    climb = max(float(np.max(vel[:, 2])), 0.0)
    sink = max(float(-np.min(vel[:, 2])), 0.0)
    steep = max(climb, sink, 1e-6)
    margin = scenario.planner.safety_margin_m
    tconst = min(max(0.25 * margin / steep, 0.5), 3.0)
    params: list[tuple[str, float]] = [
        ("AIRSPEED_CRUISE", cruise),
        ("AIRSPEED_MAX", float(max(math.ceil(float(np.max(speed))), math.ceil(cruise)))),
        ("WP_RADIUS", float(wp_radius_m)),
        ("NAVL1_PERIOD", min(max(round(2 * 6.0 * leg_t) / 2, 5.0), 20.0)),
        ("TECS_HDEM_TCONST", math.floor(tconst * 10) / 10),
        ("TECS_SPDWEIGHT", 0.5),
        ("TECS_CLMB_MAX", max(5.0, _round_up(1.2 * climb, 0.5))),
        ("TECS_SINK_MAX", max(5.0, _round_up(1.2 * sink, 0.5))),
    ]
    gamma_deg = _steepest_climb_deg(path, t)
    pitch_max = float(min(max(math.ceil(gamma_deg + PITCH_HEADROOM_DEG), 15), 45))
    params.append(("TECS_PITCH_MAX", pitch_max))
    if pitch_max > 20.0:
        params.append(("PTCH_LIM_MAX_DEG", pitch_max))
    if loiter_radius_m is not None:
        params.append(("WP_LOITER_RAD", float(round(abs(loiter_radius_m)))))
    if end == "rtl":
        params.append(("RTL_ALTITUDE", -1.0))
    return tuple(params)


# ------------------------------------------------------------------------------------------ building


def _fit_radius(legs_m: np.ndarray) -> np.ndarray:
    """Acceptance radius (whole metres) per waypoint from the lengths (K-1,) of the legs around it (K,)."""
    left = np.concatenate([[np.inf], legs_m])
    right = np.concatenate([legs_m, [np.inf]])
    shorter = np.minimum(left, right)
    return np.clip(np.floor(0.25 * shorter + 0.5), 2, 50).astype(int)


class _Items:
    """Accumulates mission items and their seq numbers."""

    def __init__(self, origin: Origin, home_alt_m: float) -> None:
        self.origin = origin
        self.home_alt_m = home_alt_m
        self.items: list[mi.MissionItem] = []

    def add(self, command: int, enu: np.ndarray | None = None, frame: int | None = None,
            **params: float) -> None:
        x = y = 0
        z = 0.0
        if enu is not None:
            lat, lon, alt = enu_to_geodetic(self.origin, np.asarray(enu, float)[None, :])[0]
            x, y = deg_to_e7(lat), deg_to_e7(lon)
            if x == 0 and y == 0:
                raise InputError("a mission position is at lat/lon 0,0 (the autopilots' 'no position')")
            z = round(float(alt) - self.home_alt_m, 3)
            frame = mi.FRAME_GLOBAL_RELATIVE_ALT_INT if frame is None else frame
        else:
            frame = mi.FRAME_MISSION if frame is None else frame
        for k, v in params.items():
            if not math.isfinite(v):
                raise InputError(f"mission item {command}: {k} = {v} is not finite")
        self.items.append(mi.MissionItem(seq=len(self.items), command=command, frame=frame, x_lat_e7=x,
                                         y_lon_e7=y, z_alt_m=z, **params))


def _home(origin: Origin) -> tuple[float, float, float]:
    lat_e7, lon_e7 = deg_to_e7(origin.lat_deg), deg_to_e7(origin.lon_deg)
    if lat_e7 == 0 and lon_e7 == 0:
        raise InputError("the scenario's origin is at lat/lon 0,0 (the autopilots' 'no position')")
    return lat_e7 / 1e7, lon_e7 / 1e7, origin.alt_amsl_m


def plan_mission(scenario: Scenario, traj: Trajectory, options: MissionOptions = MissionOptions()) -> MissionBuild:
    """Build the mission for ``traj`` and report how; see ``MissionOptions``.  Raises InputError/UnsafePlanError."""
    from mavplan.mission.items import home_item

    o = options
    o.check()
    notes: list[str] = []
    sel = select_waypoints(scenario, traj, o.tolerance_m, o.spacing_s)
    boxes = scenario.inflated_obstacles
    goal = sel.points_m[-1]
    arrival = int(traj.arrival_step)
    v_goal = np.asarray(traj.vel_m_s[arrival], float)

    home_lat, home_lon, home_alt = _home(scenario.origin)
    out = _Items(scenario.origin, home_alt)
    if o.autopilot == "ardupilot":
        out.items.append(home_item(home_lat, home_lon, home_alt))

    flown: list[np.ndarray] = []
    if o.takeoff:
        lead, h_to = _lead_in(scenario, o)
        climb_top = np.array([0.0, 0.0, h_to])
        corners = [np.zeros(3), climb_top, *lead, sel.points_m[0]]
        for a, b in zip(corners[:-1], corners[1:]):
            hit = _leg_hit(a, b, boxes)
            if hit is not None:
                raise UnsafePlanError(f"the take-off lead-in leg {np.round(a, 1).tolist()} → {np.round(b, 1).tolist()} "
                                      f"enters {_box_label(scenario, hit)} grown by the safety margin; "
                                      f"change --lead-in-m or start airborne")
        out.add(mi.CMD_NAV_TAKEOFF, climb_top, param1=15.0)  # param1: minimum pitch (deg) in the climb
        flown += corners[:-1]
    legs = np.linalg.norm(np.diff(sel.points_m, axis=0), axis=1)
    speeds = legs / np.diff(sel.t_s[sel.index])
    cruise = round(float(np.mean(np.linalg.norm(np.diff(sel.path_m, axis=0), axis=1) / np.diff(sel.t_s))), 1)
    out.add(mi.CMD_DO_CHANGE_SPEED, param1=0.0, param2=cruise, param3=-1.0)  # airspeed, m/s, throttle unchanged
    if o.takeoff:
        lead_legs = np.linalg.norm(np.diff(np.vstack([lead, sel.points_m[:1]]), axis=0), axis=1)
        for p, radius in zip(lead, _fit_radius(lead_legs)[:-1]):
            out.add(mi.CMD_NAV_WAYPOINT, p, param2=float(radius))
    if o.acceptance_radius_m is not None:
        radii = np.full(len(sel.points_m), int(round(o.acceptance_radius_m)))
    else:
        radii = _fit_radius(legs)
        # where no chain of legs lets the turn fit (select_waypoints tried), accept the waypoint once the
        # turn must start, R·tan(Δψ/2) before it: ArduPlane then sequences it before flying past it
        for k in unflyable_turns(sel.path_m, sel.t_s, sel.index):
            lead_m = _turn_lead_m(sel.path_m, sel.t_s, sel.index[k - 1], sel.index[k], sel.index[k + 1])
            radii[k] = max(int(radii[k]), min(int(math.ceil(lead_m)), 50))
    commanded = cruise
    for k, (p, radius) in enumerate(zip(sel.points_m, radii)):
        out.add(mi.CMD_NAV_WAYPOINT, p, param2=float(radius))
        if o.speed_step_m_s is not None and k < len(speeds) and abs(speeds[k] - commanded) > o.speed_step_m_s:
            commanded = round(float(speeds[k]), 1)
            out.add(mi.CMD_DO_CHANGE_SPEED, param1=0.0, param2=commanded, param3=-1.0)
    flown += list(sel.points_m)

    loiter_center = None
    loiter_r = None
    if o.end in ("loiter", "rtl"):
        v_h = float(np.hypot(v_goal[0], v_goal[1]))
        loiter_r = float(o.loiter_radius_m) if o.loiter_radius_m is not None else \
            float(max(20.0, math.ceil(v_h**2 / (G_M_S2 * math.tan(math.radians(30.0))))))
    if o.end == "loiter":
        loiter_center, signed = _loiter(scenario, goal, v_goal, loiter_r)
        out.add(mi.CMD_NAV_LOITER_UNLIM, loiter_center, param3=float(round(signed)))
    elif o.end == "rtl":
        home_at_goal_height = np.array([0.0, 0.0, goal[2]])
        box = _leg_hit(goal, home_at_goal_height, boxes)
        if box is not None:
            raise UnsafePlanError(f"RTL from the goal flies straight home at {goal[2]:.1f} m through "
                                  f"{_box_label(scenario, box)} grown by the safety margin; use --end loiter or land")
        box = _ring_conflict(np.zeros(3), loiter_r, goal[2], boxes, disc=False)
        if box is not None:
            raise UnsafePlanError(f"after RTL the loiter of radius {loiter_r:.0f} m about home meets "
                                  f"{_box_label(scenario, box)}; give a smaller --loiter-radius-m or --end land")
        flown.append(home_at_goal_height)
        out.add(mi.CMD_NAV_RETURN_TO_LAUNCH)
        notes.append(f"RTL returns at the goal's height {goal[2]:.1f} m (RTL_ALTITUDE -1 in the parameter file)")
    else:
        app, land = _landing(scenario, goal, o)
        out.add(mi.CMD_DO_LAND_START, land)
        out.add(mi.CMD_NAV_WAYPOINT, app, param2=float(_fit_radius(np.array([o.land_approach_m]))[0]))
        out.add(mi.CMD_NAV_LAND, land)
        flown += [app, land]

    n_items = len(out.items)
    if n_items > o.max_items:
        raise InputError(f"the mission has {n_items} items, more than the limit of {o.max_items} "
                         f"(--max-items); allow longer legs with a larger --spacing-s or --tolerance-m")

    fence: tuple[mi.MissionItem, ...] = ()
    if o.fence:
        fence, left_out = fence_items(scenario, np.array(flown), home_alt, loiter_center, loiter_r)
        notes += [f"fence: {label} left out: the mission flies over it, and a fence is 2-D" for label in left_out]

    params: tuple[tuple[str, float], ...] = ()
    if o.autopilot == "ardupilot":
        params = ardupilot_params(scenario, sel, int(np.floor(np.median(radii) + 0.5)), loiter_r, o.end)
    mission = mi.Mission(items=tuple(out.items), home_lat_deg=home_lat, home_lon_deg=home_lon,
                         home_alt_amsl_m=home_alt, autopilot=o.autopilot, fence=fence, params=params)

    # Verify what will be flown: the rounded mission's legs, not the ENU points they came from.
    flown_m = np.array(flown)
    rounded = _flown_from_mission(mission, scenario.origin, takeoff=o.takeoff)
    for a, b in zip(rounded[:-1], rounded[1:]):
        box = _leg_hit(a, b, boxes, tol_m=ROUNDING_TOL_M)
        if box is not None:
            raise UnsafePlanError(f"mission leg {np.round(a, 2).tolist()} → {np.round(b, 2).tolist()} enters "
                                  f"{_box_label(scenario, box)} grown by the safety margin")
    clearance = min((segment_distance(a, b, box) for a, b in zip(flown_m[:-1], flown_m[1:])
                     for box in scenario.obstacles), default=math.inf)
    return MissionBuild(mission=mission, selection=sel, flown_m=flown_m, notes=tuple(notes),
                        min_leg_clearance_m=clearance,
                        loiter_center_m=None if loiter_center is None else tuple(float(v) for v in loiter_center),
                        loiter_radius_m=loiter_r if o.end == "loiter" else None)


def _flown_from_mission(mission: mi.Mission, origin: Origin, takeoff: bool) -> np.ndarray:
    """ENU corners (F, 3) of the legs the mission flies, from its rounded items (loiter centre excluded)."""
    pts = []
    if takeoff:
        pts.append(np.zeros(3))
    for item, p in zip(positional_items(mission), mission_enu(mission, origin)):
        if item.command != mi.CMD_NAV_LOITER_UNLIM:
            pts.append(p)
    if mission.items and mission.items[-1].command == mi.CMD_NAV_RETURN_TO_LAUNCH:
        pts.append(np.array([0.0, 0.0, pts[-1][2]]))
    return np.array(pts)


def build_mission(scenario: Scenario, traj: Trajectory, options: MissionOptions = MissionOptions()) -> mi.Mission:
    """The mission for ``traj`` (see ``plan_mission``, which also returns the notes and the selection)."""
    return plan_mission(scenario, traj, options).mission


def load_checked_plan(path: str | Path) -> tuple[Scenario, Trajectory]:
    """Read a ``plan.json`` and run the post-solve safety verification on it again.

    A saved plan is a file anyone can edit (or that an older mavplan wrote): a moved point, a zeroed
    acceleration or an added box must not become a mission.  Raises ``InputError`` (unreadable) or
    ``UnsafePlanError`` naming the file and the first problem.
    """
    from mavplan.core.trajectory import load_plan
    from mavplan.plan.verify import check

    scenario, traj = load_plan(path)
    try:
        check(scenario, traj)
    except UnsafePlanError as exc:
        raise UnsafePlanError(f"{path}: {exc}") from None
    return scenario, traj


def mission_from_plan_file(path: str | Path, options: MissionOptions = MissionOptions()) -> mi.Mission:
    """Read a ``plan.json`` (``mavplan plan --json``), verify it again and build its mission with ``options``."""
    scenario, traj = load_checked_plan(path)
    return build_mission(scenario, traj, options)


# ------------------------------------------------------------------------------------------- fence


def fence_items(scenario: Scenario, flown_m: np.ndarray, home_alt_m: float,
                loiter_center_m: np.ndarray | None = None,
                loiter_radius_m: float | None = None) -> tuple[tuple[mi.MissionItem, ...], tuple[str, ...]]:
    """Exclusion polygons (MISSION_TYPE_FENCE items) of the real box footprints, and the boxes left out.

    A fence is 2-D: a box whose inflated footprint any flown leg (F, 3) or the loiter circle crosses in
    plan view would be "breached" by the mission itself (it flies over the box), so it is left out.
    """
    from mavplan.mission.items import fence_polygon_items

    polygons = []
    left_out = []
    m = scenario.planner.safety_margin_m
    for i, box in enumerate(scenario.obstacles):
        tall = Box((box.min_m[0] - m, box.min_m[1] - m, -1e9), (box.max_m[0] + m, box.max_m[1] + m, 1e9))
        crossed = any(segment_intersects_box(a, b, tall) for a, b in zip(flown_m[:-1], flown_m[1:]))
        if not crossed and loiter_center_m is not None and loiter_radius_m is not None:
            crossed = _ring_conflict(np.asarray(loiter_center_m), loiter_radius_m, 0.0, (tall,), disc=False) is not None
        if crossed:
            left_out.append(f"obstacles[{i}]" + (f" ({box.name})" if box.name else ""))
            continue
        corners = np.array([[box.min_m[0], box.min_m[1], 0.0], [box.max_m[0], box.min_m[1], 0.0],
                            [box.max_m[0], box.max_m[1], 0.0], [box.min_m[0], box.max_m[1], 0.0]])
        geo = enu_to_geodetic(scenario.origin, corners)
        polygons.append([(deg_to_e7(lat), deg_to_e7(lon)) for lat, lon, _ in geo])
    return fence_polygon_items(polygons), tuple(left_out)


# --------------------------------------------------------------------------------------- ENU helpers


def positional_items(mission: mi.Mission) -> tuple[mi.MissionItem, ...]:
    """The items with a position the aircraft flies to, in order (ArduPilot's home row and 0,0 excluded)."""
    out = []
    for k, item in enumerate(mission.items):
        if mission.autopilot == "ardupilot" and k == 0:
            continue  # the home row
        if item.command not in mi.NAV_COMMANDS_WITH_POSITION:
            continue
        if item.x_lat_e7 == 0 and item.y_lon_e7 == 0:
            continue  # "here" (e.g. a take-off or landing without a position)
        if mi.FRAME_CANONICAL.get(item.frame, item.frame) not in (mi.FRAME_GLOBAL, mi.FRAME_GLOBAL_RELATIVE_ALT):
            raise InputError(f"mission item {item.seq}: frame {item.frame} is not a global frame mavplan handles")
        out.append(item)
    return tuple(out)


def mission_enu(mission: mi.Mission, origin: Origin | None = None) -> np.ndarray:
    """ENU positions (M, 3) about ``origin`` (default: the mission's home) of ``positional_items(mission)``.

    Relative-altitude items are above ``mission.home_alt_amsl_m``; MAV_FRAME_GLOBAL items are AMSL.
    """
    if origin is None:
        origin = Origin(mission.home_lat_deg, mission.home_lon_deg, mission.home_alt_amsl_m)
    pos = positional_items(mission)
    if not pos:
        return np.zeros((0, 3))
    lat = np.array([it.lat_deg for it in pos])
    lon = np.array([it.lon_deg for it in pos])
    alt = np.array([it.z_alt_m + (mission.home_alt_amsl_m if mi.FRAME_CANONICAL.get(it.frame, it.frame)
                                  == mi.FRAME_GLOBAL_RELATIVE_ALT else 0.0) for it in pos])
    return geodetic_to_enu(origin, lat, lon, alt)
