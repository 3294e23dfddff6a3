"""Pure checks of a flown track (``FlightLog``) against its scenario → a frozen ``ValidationReport``.

The verdict FAILS when the flown track, at its full rate (100 Hz),

* enters a real (not inflated) box (a sample inside it, or the straight piece between two samples through a
  box thinner than one step), goes below the ground (z < 0, the home's height) or below the scenario's floor;
* does not reach the goal's waypoint, misses the goal by more than the safety margin, or stalls;
* in calm air (no turbulence; a steady wind is allowed), exceeds an acceleration limit or an envelope limit
  by more than the tolerance: the 99th percentile of the quantity above ``acc_tolerance`` (1.25) × its
  upper limit, or the 1st percentile of the horizontal airspeed below airspeed_min / 1.25.  ``acc_warn_only``
  turns the per-axis acceleration rule into a warning.  Under turbulence the accelerations are the air's:
  they are reported, and the flight is judged for clearance and goal only.

Accelerations are measured on the *path*: the ENU ground velocity differentiated over the plan's step T (a
centred difference over T, i.e. the mean acceleration over T), never the body-axis ``udot`` (a steady 3 m/s²
turn reads zero there).  The envelope (when the scenario's ``[vehicle]`` gives one: ``airspeed_min_m_s``,
``airspeed_max_m_s``, ``climb_rate_max_m_s``, ``sink_rate_max_m_s``, ``bank_max_deg``) is judged on the
horizontal airspeed ``|v_xy − wind_xy|``, the vertical speed, and the bank through ``|a_xy| ≤ g·tan(bank)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mavplan.core.clearance import first_crossing, solid_signed_distance
from mavplan.core.geometry import points_signed_distance, segment_intersects_box
from mavplan.core.scenario import Scenario
from mavplan.flight.fly import EndReason, FlightLog, fly_mission
from mavplan.flight.jsbsim_model import G, STALL_SPEED_M_S
from mavplan.flight.params import ParamPairs
from mavplan.flight.turbulence import Turbulence
from mavplan.mission.items import Mission

ACC_TOLERANCE = 1.25
ENTERS = "the flown track enters "
"""How the failure of a track entering a real box or solid begins (``mavplan.sweep.until_safe`` tells it apart)."""
ACC_PERCENTILE = 99.0
GOAL_COAST_S = 0.5
"""How far past the goal's acceptance the goal miss looks (straight on: ArduPlane's bank takes ~0.5 s to build)."""
ENVELOPE_KEYS = ("airspeed_min_m_s", "airspeed_max_m_s", "climb_rate_max_m_s", "sink_rate_max_m_s", "bank_max_deg")
"""The optional ``[vehicle]`` envelope keys the verdict judges (read with ``getattr``: absent → None)."""


@dataclass(frozen=True)
class ObstacleClearance:
    """Closest approach of the flown track to one real box.

    ``min_clearance_m``: signed (negative: depth inside the box).  ``margin_used``: the share of the
    safety margin d eaten into, ``(d - clearance) / d`` clipped below at 0 (1 = touching the box,
    above 1 = inside).  ``t_s``: when the closest approach (the deepest point) happened.  ``entry_pos_m`` (3,) and
    ``entry_t_s``: where and when the track first entered the box, or None.
    """

    name: str
    min_clearance_m: float
    margin_used: float
    t_s: float
    entry_pos_m: tuple[float, float, float] | None = None
    entry_t_s: float | None = None


@dataclass(frozen=True)
class EnvelopeCheck:
    """One envelope limit against the flown track (calm air).  ``measured`` is p99 (p1 for a lower limit)."""

    name: str
    limit: float
    measured: float
    lower: bool
    passed: bool


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class ValidationReport:
    """The verdict on one flight.  Acceleration arrays are ``(3,)`` per ENU axis (x, y, z).

    ``t_s`` / ``clearance_m`` (M,) and ``acc_m_s2`` (M, 3): the read-only time series behind the figures (for
    plots); they are left out of ``to_dict``.  ``acc_judged``: False under turbulence.
    """

    passed: bool
    failures: tuple[str, ...]
    warnings: tuple[str, ...]
    acc_within_tolerance: bool
    scenario: str
    end_reason: EndReason
    obstacles: tuple[ObstacleClearance, ...]
    min_clearance_m: float
    safety_margin_m: float
    min_height_m: float
    goal_miss_m: float
    max_abs_acc_m_s2: tuple[float, float, float]
    p99_abs_acc_m_s2: tuple[float, float, float]
    a_max_m_s2: tuple[float, float, float]
    acc_tolerance: float
    acc_window_s: float
    airspeed_min_m_s: float
    airspeed_max_m_s: float
    stall_speed_m_s: float
    v_max_m_s: float
    sim_time_s: float
    wall_time_s: float
    real_time_factor: float
    sample_rate_hz: float
    wind_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    turbulence: Turbulence = "none"
    seed: int = 0
    acc_judged: bool = True
    acc_warn_only: bool = False
    envelope: tuple[EnvelopeCheck, ...] = ()
    p99_bank_deg: float = 0.0
    t_s: np.ndarray = field(default_factory=lambda: _readonly(np.zeros(0)), repr=False)
    clearance_m: np.ndarray = field(default_factory=lambda: _readonly(np.zeros(0)), repr=False)
    acc_m_s2: np.ndarray = field(default_factory=lambda: _readonly(np.zeros((0, 3))), repr=False)

    @property
    def max_margin_used(self) -> float:
        return max((o.margin_used for o in self.obstacles), default=0.0)

    def to_dict(self) -> dict[str, Any]:
        """The report as JSON-ready data (the ``--report`` file)."""
        def num(x: float) -> float | None:
            return float(x) if math.isfinite(x) else None

        return {
            "passed": self.passed,
            "failures": list(self.failures),
            "warnings": list(self.warnings),
            "acc_within_tolerance": self.acc_within_tolerance,
            "acc_judged": self.acc_judged,
            "acc_warn_only": self.acc_warn_only,
            "scenario": self.scenario,
            "end_reason": self.end_reason,
            "min_clearance_m": num(self.min_clearance_m),
            "safety_margin_m": self.safety_margin_m,
            "max_margin_used": num(self.max_margin_used),
            "obstacles": [{"name": o.name, "min_clearance_m": num(o.min_clearance_m),
                           "margin_used": num(o.margin_used), "t_s": o.t_s, "entry_t_s": o.entry_t_s,
                           "entry_pos_m": list(o.entry_pos_m) if o.entry_pos_m else None} for o in self.obstacles],
            "min_height_m": num(self.min_height_m),
            "goal_miss_m": num(self.goal_miss_m),
            "max_abs_acc_m_s2": [float(v) for v in self.max_abs_acc_m_s2],
            "p99_abs_acc_m_s2": [float(v) for v in self.p99_abs_acc_m_s2],
            "a_max_m_s2": [float(v) for v in self.a_max_m_s2],
            "acc_rule": f"p{ACC_PERCENTILE:g} of |a| per axis <= {self.acc_tolerance:g} x a_max, "
                        f"a = ENU ground velocity differentiated over T = {self.acc_window_s:g} s"
                        + ("" if self.acc_judged else " (not judged under turbulence)"),
            "envelope": {c.name: {"limit": c.limit, "measured": num(c.measured),
                                  "statistic": "p1" if c.lower else "p99", "passed": c.passed}
                         for c in self.envelope},
            "p99_bank_deg": num(self.p99_bank_deg),
            "airspeed_range_m_s": [num(self.airspeed_min_m_s), num(self.airspeed_max_m_s)],
            "stall_speed_m_s": self.stall_speed_m_s,
            "v_max_m_s": self.v_max_m_s,
            "sim_time_s": self.sim_time_s,
            "wall_time_s": self.wall_time_s,
            "real_time_factor": num(self.real_time_factor),
            "sample_rate_hz": self.sample_rate_hz,
            "wind_m_s": list(self.wind_m_s),
            "turbulence": self.turbulence,
            "seed": self.seed,
        }


def scenario_envelope(scenario: Scenario) -> dict[str, float]:
    """The envelope limits the scenario's vehicle states (the ``ENVELOPE_KEYS`` that are not None)."""
    out = {}
    for key in ENVELOPE_KEYS:
        v = getattr(scenario.vehicle, key, None)
        if v is not None:
            out[key] = float(v)
    return out


def path_accelerations(t_s: np.ndarray, vel_m_s: np.ndarray, window_s: float) -> np.ndarray:
    """Accelerations (M, 3) on the path: ``(v(t + T/2) - v(t - T/2)) / T`` from ground velocities (M, 3).

    This is the mean acceleration over a window T centred on each sample (shrunk at the ends).
    """
    t = np.asarray(t_s, float)
    v = np.asarray(vel_m_s, float)
    if len(t) < 2:
        return np.zeros_like(v)
    half = 0.5 * max(window_s, float(np.median(np.diff(t))))
    hi = np.searchsorted(t, t + half, side="right") - 1
    lo = np.searchsorted(t, t - half, side="left")
    hi = np.clip(hi, 0, len(t) - 1)
    lo = np.clip(lo, 0, len(t) - 1)
    span = t[hi] - t[lo]
    span = np.where(span > 0, span, np.inf)
    return (v[hi] - v[lo]) / span[:, None]


def obstacle_names(scenario: Scenario) -> list[str]:
    """The name of each obstacle in a report's ``obstacles`` (boxes, then solids: ``Scenario.margin_of``'s
    numbering): its own name, else ``obstacles[i]`` with i its index in the file (``Scenario.place_of``)."""
    shapes = list(scenario.obstacles) + list(scenario.solids)
    return [o.name or scenario.place_of(b) for b, o in enumerate(shapes)]


def _clearances(scenario: Scenario, pos: np.ndarray, t: np.ndarray, failures: list[str]
                ) -> tuple[list[ObstacleClearance], np.ndarray]:
    """Per real box and solid: the closest approach (and where the track entered it); the clearance series (M,).
    The margin used is against the obstacle's own safety margin (``Scenario.margin_of``, boxes then solids)."""
    obstacles = []
    clearance = np.full(len(t), np.inf)
    shapes = [(scenario.margin_of(i), points_signed_distance(pos, box),
               lambda a, b, box=box: segment_intersects_box(a, b, box)) for i, box in enumerate(scenario.obstacles)]
    shapes += [(scenario.solid_margin_of(i), solid_signed_distance(pos, s), s.segment_intersects)
               for i, s in enumerate(scenario.solids)]
    for name, (d, sd, crosses) in zip(obstacle_names(scenario), shapes):
        clearance = np.minimum(clearance, sd)
        j = int(np.argmin(sd))
        c = float(sd[j])
        entry, entry_t = None, None
        cross = first_crossing(pos, sd, crosses) if c >= 0 else None
        if c < 0:
            first = int(np.flatnonzero(sd < 0)[0])
            entry, entry_t = tuple(float(v) for v in pos[first]), float(t[first])
            failures.append(f"{ENTERS}{name} ({-c:.2f} m deep at t = {t[j]:.2f} s; entered at "
                            f"t = {t[first]:.2f} s)")
        elif cross is not None:
            c, j = 0.0, cross   # through the box between two samples: no sample inside to measure a depth
            clearance[j] = min(clearance[j], 0.0)
            entry, entry_t = tuple(float(v) for v in 0.5 * (pos[j] + pos[j + 1])), float(t[j])
            failures.append(f"the flown track crosses {name} between the samples at t = {t[j]:.2f} and "
                            f"{t[j + 1]:.2f} s (the box is thinner than the "
                            f"{np.linalg.norm(pos[j + 1] - pos[j]):.2f} m flown between them)")
        used = max(0.0, (d - c) / d) if d > 0 else (math.inf if c <= 0 else 0.0)
        obstacles.append(ObstacleClearance(name, c, used, float(t[j]), entry, entry_t))  # type: ignore[arg-type]
    return obstacles, clearance


def _envelope_checks(limits: dict[str, float], log: FlightLog, acc: np.ndarray, tol: float) -> list[EnvelopeCheck]:
    """The flown track against the scenario's envelope: p99 of each upper quantity ≤ tol × its limit, p1 of the
    horizontal airspeed ≥ airspeed_min / tol."""
    vel = np.asarray(log.vel_m_s, float)
    if not len(vel):
        return []
    air_xy = np.hypot(vel[:, 0] - log.wind_m_s[0], vel[:, 1] - log.wind_m_s[1])
    a_xy = np.hypot(acc[:, 0], acc[:, 1])
    hi = float(ACC_PERCENTILE)
    lo = 100.0 - hi
    measured = {
        "airspeed_min_m_s": (float(np.percentile(air_xy, lo)), True),
        "airspeed_max_m_s": (float(np.percentile(air_xy, hi)), False),
        "climb_rate_max_m_s": (float(np.percentile(vel[:, 2], hi)), False),
        "sink_rate_max_m_s": (float(np.percentile(-vel[:, 2], hi)), False),
        "bank_max_deg": (float(np.percentile(a_xy, hi)), False),
    }
    checks = []
    for key, limit in limits.items():
        value, lower = measured[key]
        if key == "bank_max_deg":   # judged through the horizontal acceleration it allows, g·tan(bank)
            bound = G * math.tan(math.radians(limit))
            checks.append(EnvelopeCheck("bank_max_deg (|a_xy| m/s²)", bound, value, False, value <= tol * bound))
            continue
        ok = value >= limit / tol if lower else value <= tol * max(limit, 0.0)
        checks.append(EnvelopeCheck(key, limit, value, lower, ok))
    return checks


def _goal_miss(pos: np.ndarray, vel: np.ndarray, goal: np.ndarray, reached: bool) -> float:
    """Closest approach (m) of the track (M, 3) to the goal.  When the goal's waypoint was reached the log ends at
    ArduPlane's acceptance (param2 or the turn distance, a few metres short): the track is then coasted straight
    on from its last sample for up to ``GOAL_COAST_S``, less time than the aircraft needs to bank away."""
    miss = float(np.min(np.linalg.norm(pos - goal, axis=1))) if len(pos) else math.inf
    if reached and len(pos):
        ahead = np.clip(np.dot(goal - pos[-1], vel[-1]) / max(float(np.dot(vel[-1], vel[-1])), 1e-9), 0.0, GOAL_COAST_S)
        miss = min(miss, float(np.linalg.norm(pos[-1] + ahead * vel[-1] - goal)))
    return miss


def validate_flight(scenario: Scenario, log: FlightLog, *, acc_tolerance: float = ACC_TOLERANCE,
                    acc_window_s: float | None = None, stall_speed_m_s: float | None = None,
                    acc_warn_only: bool = False) -> ValidationReport:
    """Judge the flown track ``log`` against ``scenario`` (the rules are in this module's docstring).

    ``acc_window_s``: the differentiation window (default the plan's step T).  ``acc_warn_only``: an
    acceleration beyond ``acc_tolerance`` × a_max (p99, per axis) warns instead of failing the verdict.
    """
    stall = STALL_SPEED_M_S if stall_speed_m_s is None else stall_speed_m_s
    window = scenario.planner.dt_s if acc_window_s is None else acc_window_s
    pos = np.asarray(log.pos_m, float)
    t = np.asarray(log.t_s, float)
    failures: list[str] = []
    warnings: list[str] = []
    d = scenario.planner.safety_margin_m

    obstacles, clearance = _clearances(scenario, pos, t, failures)
    min_clear = min((o.min_clearance_m for o in obstacles), default=math.inf)

    k = int(np.argmin(pos[:, 2]))
    min_h = float(pos[k, 2])
    if min_h < 0.0:
        failures.append(f"the flown track goes below the ground ({min_h:.2f} m at t = {t[k]:.2f} s)")
    floor = scenario.planner.floor_z_m
    if floor is not None and floor > 0.0 and min_h < floor:
        failures.append(f"the flown track goes below the floor {floor:g} m ({min_h:.2f} m at t = {t[k]:.2f} s)")

    goal_miss = _goal_miss(pos, np.asarray(log.vel_m_s, float), np.asarray(scenario.goal_pos_m, float),
                           log.end_reason == "goal")
    if log.end_reason != "goal":
        failures.append(f"the flight did not reach the goal's waypoint ({log.end_reason} after "
                        f"{log.sim_time_s:.1f} s; closest approach {goal_miss:.1f} m)")
    elif goal_miss > d:
        failures.append(f"the flown track misses the goal by {goal_miss:.1f} m, more than the {d:g} m safety margin")

    acc = path_accelerations(t, log.vel_m_s, window)
    a_abs = np.abs(acc)
    a_max = np.asarray(scenario.vehicle.a_max_m_s2, float)
    p99 = np.percentile(a_abs, ACC_PERCENTILE, axis=0) if len(t) else np.zeros(3)
    peak = a_abs.max(axis=0) if len(t) else np.zeros(3)
    judged = log.turbulence == "none"
    acc_ok = True
    for axis, name in enumerate("xyz"):
        if p99[axis] > acc_tolerance * a_max[axis]:
            acc_ok = False
            if judged:
                (warnings if acc_warn_only else failures).append(
                    f"{name} acceleration p{ACC_PERCENTILE:g} {p99[axis]:.2f} m/s² exceeds "
                    f"{acc_tolerance:g} × a_max = {acc_tolerance * a_max[axis]:.2f} m/s²")
    checks: list[EnvelopeCheck] = []
    if judged:
        checks = _envelope_checks(scenario_envelope(scenario), log, acc, acc_tolerance)
        for c in checks:
            if not c.passed:
                rule = f"p1 {c.measured:.2f} is below {c.limit:g} / {acc_tolerance:g}" if c.lower else \
                    f"p{ACC_PERCENTILE:g} {c.measured:.2f} exceeds {acc_tolerance:g} × {c.limit:.2f}"
                failures.append(f"the flown track leaves the envelope: {c.name} {rule}")
    elif not acc_ok or scenario_envelope(scenario):
        warnings.append(f"accelerations and the envelope are not judged under {log.turbulence} turbulence "
                        "(they are the air's); clearance and goal are")

    tas = np.asarray(log.airspeed_m_s, float)
    v_max = scenario.vehicle.v_max_m_s
    if len(tas) and tas.min() < stall:
        failures.append(f"the airspeed fell to {tas.min():.1f} m/s, below the stall speed {stall:g} m/s")
    speed_axis = np.abs(np.asarray(log.vel_m_s, float)).max(axis=0) if len(t) else np.zeros(3)
    if np.any(speed_axis > v_max * 1.0 + 1e-9):
        axis = int(np.argmax(speed_axis))
        failures.append(f"{'xyz'[axis]} speed {speed_axis[axis]:.1f} m/s exceeds V_max {v_max:g} m/s")
    roll = np.abs(np.asarray(log.roll_rad, float))
    rate = float(1.0 / np.median(np.diff(t))) if len(t) > 1 else 0.0
    return ValidationReport(
        passed=not failures, failures=tuple(failures), warnings=tuple(warnings), acc_within_tolerance=acc_ok,
        scenario=scenario.name, end_reason=log.end_reason, obstacles=tuple(obstacles), min_clearance_m=min_clear,
        safety_margin_m=d, min_height_m=min_h, goal_miss_m=goal_miss,
        max_abs_acc_m_s2=tuple(float(v) for v in peak),  # type: ignore[arg-type]
        p99_abs_acc_m_s2=tuple(float(v) for v in p99),  # type: ignore[arg-type]
        a_max_m_s2=tuple(float(v) for v in a_max),  # type: ignore[arg-type]
        acc_tolerance=acc_tolerance, acc_window_s=window,
        airspeed_min_m_s=float(tas.min()) if len(tas) else math.nan,
        airspeed_max_m_s=float(tas.max()) if len(tas) else math.nan,
        stall_speed_m_s=stall, v_max_m_s=v_max, sim_time_s=log.sim_time_s, wall_time_s=log.wall_time_s,
        real_time_factor=log.real_time_factor, sample_rate_hz=rate, wind_m_s=tuple(log.wind_m_s),
        turbulence=log.turbulence, seed=log.seed, acc_judged=judged, acc_warn_only=acc_warn_only,
        envelope=tuple(checks),
        p99_bank_deg=float(np.degrees(np.percentile(roll, ACC_PERCENTILE))) if len(roll) else 0.0,
        t_s=_readonly(t), clearance_m=_readonly(clearance), acc_m_s2=_readonly(acc),
    )


def fly_and_judge(scenario: Scenario, mission: Mission, params: ParamPairs | None = None, *,
                  wind_m_s: float = 0.0, wind_from_deg: float = 0.0, turbulence: Turbulence = "none",
                  seed: int = 0, acc_warn_only: bool = False) -> ValidationReport:
    """Fly ``mission`` once in JSBSim (``mavplan.flight.fly.fly_mission``) and judge it (``validate_flight``).

    Top-level and picklable (for process pools and Dask).  ``params``: the ArduPlane parameters flown
    (default ``mission.params``).  Raises ``EnvelopeError`` when the start cannot be trimmed.
    """
    log = fly_mission(scenario, mission, params, wind_m_s=wind_m_s, wind_from_deg=wind_from_deg,
                      turbulence=turbulence, seed=seed)
    return validate_flight(scenario, log, acc_warn_only=acc_warn_only)
