"""The flight envelope as the planner models it: per-axis bounds, the inner polygons and the heading sectors.

The fixed-wing envelope of ``Vehicle`` (``airspeed_min_m_s`` … ``bank_max_deg``) on top of the paper's per-axis
limits, as linear pieces that never allow more than the vehicle may do:

- **Climb and sink**: bounds on v_z, [−min(V_max, sink), min(V_max, climb)].
- **Maximum speed** |v_xy| ≤ V_h and **bank** |a_xy| ≤ A (g·tan(bank_max), within the weakest airframe's turn at
  ROLL_LIMIT_DEG, rolled into from the start: ``core.turning``, ``Limits.accel_xy``): the regular ``POLYGON_SIDES``-gon
  *inscribed* in each circle, as rows |u_j·v| ≤ V_h·cos(π/P) for the P/2 directions u_j = (cos 2πj/P, sin 2πj/P).
  It is inside the circle, so no limit is exceeded; it gives away at most 1 − cos(π/P) = 0.48 % (P = 32) of the
  limit, in the directions halfway between two vertices.  Rows that the per-axis box already implies are left out.
- **Minimum speed** |v_xy| ≥ V_min (non-convex): the horizontal velocity lies outside the regular
  ``SECTORS``-gon *circumscribing* the circle of radius r = V_min / cos(δ/2): in one of the sectors j of width
  2π/M it satisfies u_j·v ≥ r.  δ = 2·asin(dt·A_xy / (2·V_min)) is the largest heading change in one step at a
  speed of at least V_min (A_xy the largest horizontal acceleration), so the straight velocity change between
  two steps, v_k + t·a_k, never dips below V_min either.  The model excludes speeds of at most
  r/cos(π/M) = 1.0086·r (M = 24) in the directions of the polygon's corners.

The search (``mavplan.plan.search``) branches on the sector of a step as it branches on the faces of a box; a
sector fixed at step k, or the known heading of step 0, implies for step k ± m that the heading is within
α_m = π/M + m·δ of the sector's centre, so u_j·v ≥ V_min·cos α_m — valid rows for every plan of the model that
make a sector bind its neighbours (``sector_rows``; written while cos α_m ≥ 0.5).

- **Speed-dependent sink** (``sink_rate_at_airspeed_min_m_s``: an aircraft at idle throttle sinks no faster
  than its glide at the speed it flies): the vehicle's limit s(V) = s_lo + c·(V − V_min) rises linearly with
  V = |v_xy| from s_lo at V_min to the top ``sink_rate_max_m_s`` at V_max.  The model keeps, for step k in sector
  j, −v_z,k ≤ s_lo + c·(u_j·v_k − V_min) (``sink_row``): u_j·v ≤ |v| and c ≥ 0, so it never allows more than
  s(|v_k|).  Error: in sector j's cone u_j·v ≥ |v|·cos(π/M), so it gives away at most c·|v|·(1 − cos(π/M)) =
  0.0086·c·|v| of the limit (0.04 m/s at c = 0.2, 22 m/s).  A step whose sector is not fixed keeps the plain
  bound v_z ≥ −sink_rate_max (a relaxation); the search branches on the sector of a step beyond its sector's
  sink row as on a slow one, and solves a node that holds sink rows as one x/y/z LP; the MILP has the row per
  sector binary (big-M), the corridor the row of the nearest sector centre.  Between two steps v_z is linear in
  time and |v_xy| stays above the chord of the two speeds times cos(δ/2), so the limit is passed there by at most
  c·V·(1 − cos(δ/2)) (< 0.001 m/s at dt 0.15 s; not checked).  Without a minimum speed (no sectors) the model
  keeps s_lo at every speed.
- **Along-track acceleration** d|v_xy|/dt within [−D, A] (``decel_max_m_s2``, ``accel_max_m_s2``; they need a
  minimum speed).  Over step k the velocity v_k + t·a_k turns towards a_k, so its along-track acceleration
  v·a_k/|v| is monotonic in t: its extremes are at the two ends, headed as v_k and v_{k+1}.  The model keeps it
  for both: a_k within the along rows of step k's sector and of step k+1's (step 0's own heading is known).
  Within a sector of half-width θ = π/M about u (n the normal), a unit t at φ ≤ θ off u has t·a = u·a·cos φ +
  n·a·sin φ in [min(u·a, u·a·cos θ) − |n·a|·sin θ, max(u·a, u·a·cos θ) + |n·a|·sin θ]; four rows
  w·a ∈ [−D, A], w ∈ {u ± sin θ·n, cos θ·u ± sin θ·n} (``along_rows``) keep that interval inside [−D, A], so the
  plan never exceeds either limit.  Error: the interval is wider than the true one by at most
  |n·a|·sin θ + |u·a|·(1 − cos θ): in a turn at lateral acceleration a_n the along-track budget shrinks by up to
  a_n·sin(π/24) = 0.13·a_n (0.37 m/s² at 2.83 m/s²), the price of knowing the heading only to its sector.
- **What the deceleration limit implies** (``speed_profile``): every plan keeps |v_xy,k| ≥ floor_k =
  max(V_min, |v_xy,0| − k·dt·D) and heads at step k within reach_k (the sum of each step's largest turn at the
  floor's speed) of step 0; the sector rows and candidates use both (``Limits.radius``, ``Limits.turn``).
  ``relaxed`` keeps the limit only as this profile, without the per-step along rows: a relaxation, whose proved
  optimum bounds every plan that keeps the limit (``mavplan.plan.corridor`` uses it per arrival step).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from mavplan.core.scenario import Scenario, Vehicle
from mavplan.core.turning import planned_turn_accel_m_s2, planned_turn_steps_m_s2
from mavplan.plan.layout import Rows

POLYGON_SIDES = 32
"""Sides P of the inner polygons of the maximum horizontal speed and of the bank limit."""
SECTORS = 24
"""Heading sectors M of the minimum horizontal speed."""
TOL = 1e-7


@dataclass(frozen=True)
class Limits:
    """The planner's limits of one scenario: per-axis bounds (3,) and the coupled horizontal ones (or None)."""

    vel_lo_m_s: np.ndarray
    vel_hi_m_s: np.ndarray
    acc_max_m_s2: np.ndarray
    speed_max_xy_m_s: float | None  # V_h, kept as the inscribed polygon
    accel_max_xy_m_s2: float | None  # A, kept as the inscribed polygon
    speed_min_xy_m_s: float | None  # V_min as the scenario states it
    sector_radius_m_s: float  # r = V_min / cos(δ/2)
    heading_step_rad: float  # δ
    along_accel_max_m_s2: float | None = None  # A, the largest speed-up along the track
    along_decel_max_m_s2: float | None = None  # D, the largest slow-down along the track
    speed_floor_m_s: np.ndarray | None = None  # (N+1,) |v_xy,k| ≥ this in every plan (``speed_profile``)
    reach_rad: np.ndarray | None = None  # (N+1,) step k heads within reach[k] of step 0 (Σ of the δ_m)
    sink_at_speed_min_m_s: float | None = None  # s_lo: the sink limit at V_min of the speed-dependent line ...
    sink_per_speed: float = 0.0  # ... and its slope c (m/s of sink per m/s of speed): rows of the sectors
    accel_xy_steps_m_s2: np.ndarray | None = None  # (N,) A of step k where it is less (the roll-in), else None

    def accel_xy(self, k: int) -> float:
        """The bank limit's radius |a_xy| of step k: A, or less in the roll-in from the start."""
        steps = self.accel_xy_steps_m_s2
        return float(steps[k]) if steps is not None and k < len(steps) else float(self.accel_max_xy_m_s2)

    @property
    def sink_coupled(self) -> bool:
        """True when the sink limit rises with the speed (a row −v_z ≤ s_lo + c·(u_j·v − V_min) per sector)."""
        return self.sink_at_speed_min_m_s is not None and self.sink_per_speed > 0.0

    def floor(self, k: int) -> float:
        """The least horizontal speed of step k in every plan: V_min, or the along-track profile above it."""
        return max(self.speed_min_xy_m_s or 0.0, 0.0 if self.speed_floor_m_s is None else
                   float(self.speed_floor_m_s[k]))

    def radius(self, k: int) -> float:
        """The sector row's radius at step k: u_j·v_k ≥ this inside sector j's cone (r, or floor·cos(π/M))."""
        if self.speed_floor_m_s is None:
            return self.sector_radius_m_s
        return max(self.sector_radius_m_s, float(self.speed_floor_m_s[k]) * math.cos(math.pi / SECTORS))

    def turn(self, k1: int, k2: int) -> float:
        """How far (rad) the heading of step k2 can be from that of step k1 (|k2 − k1|·δ, or less at speed)."""
        if self.reach_rad is None:
            return abs(k2 - k1) * self.heading_step_rad
        return abs(float(self.reach_rad[k2] - self.reach_rad[k1]))

    @property
    def along(self) -> bool:
        """True with an along-track acceleration limit (rows of the heading sectors)."""
        return self.along_accel_max_m_s2 is not None or self.along_decel_max_m_s2 is not None

    @property
    def coupled(self) -> bool:
        """True when x and y share rows (a horizontal speed or bank limit): one node LP for both axes."""
        return any(v is not None for v in (self.speed_max_xy_m_s, self.accel_max_xy_m_s2, self.speed_min_xy_m_s))


def limits(scenario: Scenario) -> Limits:
    """The ``Limits`` of ``scenario`` (the paper's point mass: per-axis bounds only)."""
    veh = scenario.vehicle
    vmax = veh.v_max_m_s
    amax = np.asarray(veh.a_max_m_s2, float)
    vlo, vhi = np.full(3, -vmax), np.full(3, vmax)
    if veh.climb_rate_max_m_s is not None:
        vhi[2] = min(vmax, veh.climb_rate_max_m_s)
    if veh.sink_rate_max_m_s is not None:
        vlo[2] = -min(vmax, veh.sink_rate_max_m_s)
    vh = veh.airspeed_max_m_s
    if vh is not None:
        vlo[:2], vhi[:2] = np.maximum(vlo[:2], -vh), np.minimum(vhi[:2], vh)
        if math.hypot(vhi[0], vhi[1]) <= vh * math.cos(math.pi / POLYGON_SIDES):
            vh = None  # the per-axis box is inside the polygon already
    acc = amax.copy()
    ah = planned_turn_accel_m_s2(scenario)
    ramp = None
    if ah is not None:
        acc[:2] = np.minimum(acc[:2], ah)
        a_top = min(ah, math.hypot(acc[0], acc[1]))
        along = max(veh.accel_max_m_s2 or 0.0, veh.decel_max_m_s2 or 0.0)
        ramp = np.array(planned_turn_steps_m_s2(scenario, a_top, along))
        if np.all(ramp >= a_top):
            ramp = None
            if math.hypot(acc[0], acc[1]) <= ah * math.cos(math.pi / POLYGON_SIDES):
                ah = None
        else:
            ah = a_top
    a_xy = min(math.hypot(acc[0], acc[1]), ah or math.inf)
    vmin = veh.airspeed_min_m_s if veh.airspeed_min_m_s else None
    delta, radius = 0.0, 0.0
    if vmin is not None:
        delta = 2.0 * math.asin(min(1.0, scenario.planner.dt_s * a_xy / (2.0 * vmin)))
        radius = vmin / math.cos(delta / 2.0)
    up, down = (veh.accel_max_m_s2, veh.decel_max_m_s2) if vmin is not None else (None, None)
    floor, reach = None, None
    if down is not None:
        floor, reach = speed_profile(scenario, down, a_xy, vmin)
    if isinstance(veh, SpeedProfileVehicle):
        up = down = None  # the relaxation: the along-track limit kept only as the profile it implies
    sink_lo, slope = None, 0.0
    low, top = veh.sink_rate_at_airspeed_min_m_s, veh.sink_rate_max_m_s
    if low is not None and top is not None and low < top:
        if vmin is None:  # no heading sectors to bound |v_xy| from below: the line's least value everywhere
            vlo[2] = max(vlo[2], -low)
        else:
            sink_lo, slope = low, (top - low) / (veh.airspeed_max_m_s - vmin)  # type: ignore[operator]
    return Limits(vlo, vhi, acc, vh, ah, vmin, radius, delta, up, down, floor, reach, sink_lo, slope, ramp)


def speed_profile(scenario: Scenario, decel: float, a_xy: float, vmin: float) -> tuple[np.ndarray, np.ndarray]:
    """(floor (N+1,), reach (N+1,)): every plan keeps |v_xy,k| ≥ floor[k] = max(V_min, |v_xy,0| − k·dt·D), since
    d|v_xy|/dt ≥ −D all along every step (the along-track acceleration is monotonic in a step and its ends are
    within the limit); and step k heads within reach[k] = Σ_{m<k} δ_m of step 0, δ_m = 2·asin(dt·A_xy / (2·s))
    the largest turn of step m between speeds ≥ s = floor[m+1] (the floor never rises)."""
    n, dt = scenario.planner.n_steps, scenario.planner.dt_s
    v0 = np.asarray(scenario.start_vel_m_s, float)[:2]
    floor = np.maximum(vmin, float(np.hypot(*v0)) - dt * decel * np.arange(n + 1))
    delta = 2.0 * np.arcsin(np.minimum(1.0, dt * a_xy / (2.0 * floor[1:])))
    return floor, np.concatenate([[0.0], np.cumsum(delta)])


@dataclass(frozen=True)
class SpeedProfileVehicle(Vehicle):
    """A ``Vehicle`` whose along-track limit the planner keeps only as the speed profile it implies
    (``Limits.speed_floor_m_s``, ``reach_rad``), without the per-step along rows: a relaxation of the limit
    (every plan inside it keeps the profile), searched for a lower bound (``relaxed``)."""


def relaxed(scenario: Scenario) -> Scenario:
    """``scenario`` with its along-track limit relaxed to the speed profile (``SpeedProfileVehicle``)."""
    veh = scenario.vehicle
    fields = {f: getattr(veh, f) for f in veh.__dataclass_fields__}
    return replace(scenario, vehicle=SpeedProfileVehicle(**fields))


def _directions(count: int, half: bool) -> np.ndarray:
    """Unit vectors (count or count/2, 2) at angles 2πj/count."""
    m = count // 2 if half else count
    th = 2.0 * math.pi * np.arange(m) / count
    return np.stack([np.cos(th), np.sin(th)], axis=1)


def polygon_violations(lim: Limits, vel: np.ndarray, acc: np.ndarray) -> list[tuple[str, int, int]]:
    """Polygon rows broken by horizontal velocities (N+1, 2) and accelerations (N, 2): ("v" | "a", k, j)."""
    out = []
    u = _directions(POLYGON_SIDES, half=True)
    c = math.cos(math.pi / POLYGON_SIDES)
    for kind, radius, w in (("v", lim.speed_max_xy_m_s, vel), ("a", lim.accel_max_xy_m_s2, acc)):
        if radius is None:
            continue
        if kind == "a" and lim.accel_xy_steps_m_s2 is not None:
            radius = np.array([lim.accel_xy(k) for k in range(w.shape[0])])[:, None]
        over = np.abs(w @ u.T) - radius * c  # (steps, P/2)
        if kind == "v":
            over[0] = 0.0  # step 0 is the given start, checked against V_h itself
        for k, j in zip(*np.nonzero(over > TOL * np.maximum(radius, 1.0))):
            out.append((kind, int(k), int(j)))
    return out


def polygon_rows(lim: Limits, layout, rows: Rows, which: list[tuple[str, int, int]]) -> None:  # noqa: ANN001
    """Add the polygon rows ``which`` (("v" | "a", k, j)) to ``rows``; ``layout`` is a ``Layout``/``AxesLayout``."""
    u = _directions(POLYGON_SIDES, half=True)
    c = math.cos(math.pi / POLYGON_SIDES)
    for kind, k, j in which:
        ux, uy = float(u[j, 0]), float(u[j, 1])
        if kind == "v":
            r = lim.speed_max_xy_m_s * c
            rows.add([layout.vel(k, 0), layout.vel(k, 1)], [ux, uy], -r, r)
        else:
            r = lim.accel_xy(k) * c
            rows.add([layout.acc_pos(k, 0), layout.acc_neg(k, 0), layout.acc_pos(k, 1), layout.acc_neg(k, 1)],
                     [ux, -ux, uy, -uy], -r, r)


def all_polygon_rows(lim: Limits, layout, rows: Rows, n_steps: int) -> None:  # noqa: ANN001
    """Every polygon row of every step (the MILP's form)."""
    m = POLYGON_SIDES // 2
    which = []
    if lim.speed_max_xy_m_s is not None:
        which += [("v", k, j) for k in range(1, n_steps + 1) for j in range(m)]
    if lim.accel_max_xy_m_s2 is not None:
        which += [("a", k, j) for k in range(n_steps) for j in range(m)]
    polygon_rows(lim, layout, rows, which)


def radii(lim: Limits, count: int) -> np.ndarray:
    """``lim.radius(k)`` (count,) for the steps k < count."""
    if lim.speed_floor_m_s is None:
        return np.full(count, lim.sector_radius_m_s)
    return np.maximum(lim.sector_radius_m_s, lim.speed_floor_m_s[:count] * math.cos(math.pi / SECTORS))


def sector_of(vel_xy: np.ndarray) -> int:
    """The sector j (0..M−1) whose centre 2πj/M is nearest the heading of a horizontal velocity (2,)."""
    th = math.atan2(float(vel_xy[1]), float(vel_xy[0]))
    return int(round(th / (2.0 * math.pi / SECTORS))) % SECTORS


def speed_shortfall(lim: Limits, vel_xy: np.ndarray) -> np.ndarray:
    """How far (N+1,) each step's horizontal velocity (N+1, 2) is inside the sector polygon (> 0: too slow).
    Step 0 is the given start (checked against V_min itself): 0."""
    u = _directions(SECTORS, half=False)
    out = radii(lim, vel_xy.shape[0]) - np.max(vel_xy @ u.T, axis=1)
    out[0] = 0.0
    return out


def sector_distance(j1: int, j2: int) -> int:
    d = abs(j1 - j2) % SECTORS
    return min(d, SECTORS - d)


NEIGHBOUR_COS_MIN = 0.5
"""Rows for the neighbours of a heading are written while cos α_m ≥ this (weaker rows cost more than they cut)."""


def heading_rows(lim: Limits, layout, rows: Rows, k: int, theta: float, half_rad: float, n_steps: int,  # noqa: ANN001
                 speed_m_s: float, neighbours: bool = True) -> None:
    """Rows for the steps around k implied by "step k heads within ``half_rad`` of ``theta`` at ≥ ``speed_m_s``":
    at step k itself u·v ≥ ``speed_m_s`` inside the cone of half-width ``half_rad`` (when ``speed_m_s`` is
    finite); step k' heads within α = half + ``lim.turn(k, k')`` (|k' − k|·δ, less at speed), so
    u·v ≥ floor(k')·cos α (while cos α ≥ ``NEIGHBOUR_COS_MIN``; floor: ``Limits.floor``).  Valid for every plan of
    the model."""
    u = (math.cos(theta), math.sin(theta))
    if math.isfinite(speed_m_s):
        cone_rows(layout, rows, k, theta, half_rad)
        rows.add([layout.vel(k, 0), layout.vel(k, 1)], [u[0], u[1]], speed_m_s, math.inf)
    if not neighbours:
        return
    for side in (-1, 1):
        kk = k + side
        while 0 <= kk <= n_steps:
            alpha = half_rad + lim.turn(k, kk)
            if alpha >= 0.5 * math.pi or math.cos(alpha) < NEIGHBOUR_COS_MIN:
                break
            rows.add([layout.vel(kk, 0), layout.vel(kk, 1)], [u[0], u[1]], lim.floor(kk) * math.cos(alpha),
                     math.inf)
            kk += side


def cone_rows(layout, rows: Rows, k: int, theta: float, half_rad: float) -> None:  # noqa: ANN001
    """Step k's horizontal velocity heads within ``half_rad`` (< π/2) of ``theta``: two rows."""
    cx, cy = layout.vel(k, 0), layout.vel(k, 1)
    a, b = theta - half_rad, theta + half_rad  # heading within [a, b]
    rows.add([cx, cy], [-math.sin(a), math.cos(a)], 0.0, math.inf)
    rows.add([cx, cy], [math.sin(b), -math.cos(b)], 0.0, math.inf)


def sector_rows(lim: Limits, layout, rows: Rows, k: int, j: int, n_steps: int,  # noqa: ANN001
                neighbours: bool = True, sink: bool = False) -> None:
    """The rows of "step k in sector j": u_j·v_k ≥ r in the sector's cone, its along-track rows, (when ``sink``,
    for a layout with z) its sink row, and (when ``neighbours``) what it implies for its neighbours."""
    theta = 2.0 * math.pi * j / SECTORS
    heading_rows(lim, layout, rows, k, theta, math.pi / SECTORS, n_steps, lim.radius(k), neighbours)
    if lim.along:
        for kk in (k - 1, k):  # the acceleration arriving at step k and the one leaving it
            if 0 <= kk < n_steps:
                along_rows(lim, layout, rows, kk, theta, math.pi / SECTORS)
    if sink and lim.sink_coupled:
        sink_row(lim, layout, rows, k, theta)


def sink_row_parts(lim: Limits, theta: float) -> tuple[tuple[float, float, float], float]:
    """((coef v_z, coef v_x, coef v_y), lower bound) of the sink row of a sector centred on ``theta``:
    −v_z ≤ s_lo + c·(u·v_xy − V_min), written v_z + c·u·v_xy ≥ c·V_min − s_lo."""
    c = lim.sink_per_speed
    return (1.0, c * math.cos(theta), c * math.sin(theta)), c * lim.speed_min_xy_m_s - lim.sink_at_speed_min_m_s


def sink_row(lim: Limits, layout, rows: Rows, k: int, theta: float) -> None:  # noqa: ANN001
    """Step k sinks no faster than the sink line at u·v_k, u the unit vector at ``theta`` (``sink_row_parts``)."""
    (cz, cx, cy), lo = sink_row_parts(lim, theta)
    rows.add([layout.vel(k, 2), layout.vel(k, 0), layout.vel(k, 1)], [cz, cx, cy], lo, math.inf)


def start_rows(lim: Limits, layout, rows: Rows, v0_xy: np.ndarray, n_steps: int) -> None:  # noqa: ANN001
    """Rows implied by the known heading of step 0 (valid when its speed is at least V_min)."""
    theta = math.atan2(float(v0_xy[1]), float(v0_xy[0]))
    heading_rows(lim, layout, rows, 0, theta, 0.0, n_steps, -math.inf)
    if lim.along and n_steps > 0:
        along_rows(lim, layout, rows, 0, theta, 0.0)


def along_directions(theta: float, half_rad: float) -> np.ndarray:
    """The directions w (4, 2) of the along-track rows of a heading within ``half_rad`` of ``theta`` (one (1, 2),
    the heading itself, when ``half_rad`` is 0)."""
    u = np.array([math.cos(theta), math.sin(theta)])
    if half_rad == 0.0:
        return u[None, :]
    nrm = np.array([-u[1], u[0]])
    c, s = math.cos(half_rad), math.sin(half_rad)
    return np.stack([u + s * nrm, u - s * nrm, c * u + s * nrm, c * u - s * nrm])


def along_range(lim: Limits) -> tuple[float, float]:
    """[−D, A] (−inf / inf where a limit is absent)."""
    a, d = lim.along_accel_max_m_s2, lim.along_decel_max_m_s2
    return (-math.inf if d is None else -d), (math.inf if a is None else a)


def along_rows(lim: Limits, layout, rows: Rows, k: int, theta: float, half_rad: float) -> None:  # noqa: ANN001
    """The along-track limit of step k's acceleration for a heading within ``half_rad`` of ``theta``."""
    lo, hi = along_range(lim)
    for wx, wy in along_directions(theta, half_rad):
        rows.add([layout.acc_pos(k, 0), layout.acc_neg(k, 0), layout.acc_pos(k, 1), layout.acc_neg(k, 1)],
                 [float(wx), -float(wx), float(wy), -float(wy)], lo, hi)


def sector_shortfall(lim: Limits, vel_xy: np.ndarray, acc_xy: np.ndarray,
                     vel_z: np.ndarray | None = None) -> np.ndarray:
    """How far (N+1,) each step of velocities (N+1, 2) and accelerations (N, 2) is from the sector model
    (> 0: no sector holds it): for step k ≥ 1 the least, over the sectors whose cone holds v_k, of the shortfall
    of u_j·v_k below r, (with an along-track limit) of a_{k−1} and a_k in the sector's along rows and (with
    ``vel_z`` (N+1,) and a speed-dependent sink limit) of v_z,k above the sector's sink row; step 0: a_0 along
    its known heading."""
    out = speed_shortfall(lim, vel_xy)
    sink = vel_z is not None and lim.sink_coupled
    if not lim.along and not sink:
        return out
    lo, hi = along_range(lim)
    n = acc_xy.shape[0]
    step = 2.0 * math.pi / SECTORS
    half = step / 2.0
    heading = np.arctan2(vel_xy[:, 1], vel_xy[:, 0])
    u = _directions(SECTORS, half=False)
    radius = radii(lim, vel_xy.shape[0])
    worst = np.full(n + 1, math.inf)
    for j in range(SECTORS):
        inside = np.abs((heading - j * step + math.pi) % (2.0 * math.pi) - math.pi) <= half + 1e-6  # closed cone
        uv = vel_xy @ u[j]
        over = radius - uv
        if lim.along:
            wa = acc_xy @ along_directions(j * step, half).T  # (N, 4)
            over_a = np.max(np.maximum(wa - hi, lo - wa), axis=1)  # (N,)
            over[1:] = np.maximum(over[1:], over_a)  # a_{k-1} arrives at step k
            over[:-1] = np.maximum(over[:-1], np.concatenate([[-math.inf], over_a[1:]]))  # a_k leaves it (k ≥ 1)
        if sink:
            (_, cx, cy), row_lo = sink_row_parts(lim, j * step)
            over = np.maximum(over, row_lo - vel_z - vel_xy @ np.array([cx, cy]))  # type: ignore[operator]
        worst = np.where(inside, np.minimum(worst, over), worst)
    if lim.along and n:
        wa0 = along_directions(float(heading[0]), 0.0) @ acc_xy[0]
        worst[0] = float(np.max(np.maximum(wa0 - hi, lo - wa0)))
    else:
        worst[0] = 0.0  # the given start, checked against the envelope itself
    return np.maximum(worst, out)


def sector_counts(lim: Limits, v0_xy: np.ndarray, fixed: tuple[tuple[int, int], ...], ks: np.ndarray) -> np.ndarray:
    """``len(sector_candidates(lim, v0_xy, fixed, k))`` for each step of ``ks`` (S,), vectorised."""
    step = 2.0 * math.pi / SECTORS
    th0 = math.atan2(float(v0_xy[1]), float(v0_xy[0]))
    j = np.arange(SECTORS)
    d0 = np.abs((j * step - th0 + math.pi) % (2 * math.pi) - math.pi)  # (M,)
    ks = np.asarray(ks, int)
    reach = np.array([lim.turn(0, int(k)) for k in ks])[:, None]
    ok = d0[None, :] <= math.pi / SECTORS + reach + 1e-9  # (S, M)
    for kk, jj in fixed:
        d = np.abs(j - jj) % SECTORS
        dist = np.minimum(d, SECTORS - d) * step
        turn = np.array([lim.turn(int(kk), int(k)) for k in ks])[:, None]
        ok &= dist[None, :] <= 2 * math.pi / SECTORS + turn + 1e-9
    return ok.sum(axis=1)


def sector_candidates(lim: Limits, v0_xy: np.ndarray, fixed: tuple[tuple[int, int], ...], k: int) -> list[int]:
    """Sectors step k can lie in given step 0's heading and the sectors ``fixed`` ((k', j')) of a node."""
    step = 2.0 * math.pi / SECTORS
    th0 = math.atan2(float(v0_xy[1]), float(v0_xy[0]))
    out = []
    for j in range(SECTORS):
        d0 = abs((j * step - th0 + math.pi) % (2 * math.pi) - math.pi)
        if d0 > math.pi / SECTORS + lim.turn(0, k) + 1e-9:
            continue
        if any(sector_distance(j, jj) * step > 2 * math.pi / SECTORS + lim.turn(kk, k) + 1e-9
               for kk, jj in fixed):
            continue
        out.append(j)
    return out
