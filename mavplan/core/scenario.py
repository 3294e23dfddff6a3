"""Scenario files: ``Box``, ``Vehicle``, ``Scenario`` in SI units, loaded from TOML and validated.

A scenario: the ENU frame's geodetic origin, the vehicle's limits, the start, the goal, the planner settings and
the obstacles (boxes, polygon prisms, cylinders).  ``load_scenario`` reads a file, ``scenario_from_dict`` checks a
mapping (a ``plan.json``'s scenario); every problem is an ``InputError`` naming the file and the field.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from mavplan.errors import EnvelopeError, InputError
from mavplan.core.aircraft import AIRCRAFT, G_M_S2
from mavplan.core.files import read_text
from mavplan.core.geodesy import Origin  # re-exported here
from mavplan.core.shapes import COORD_LIMIT_M
from mavplan.core.obstacles import Solid, check_clear, check_name, is_solid_table, parse_solid, solid_to_dict

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class Box:
    """An axis-aligned box obstacle in ENU metres; ``min_m < max_m`` on every axis."""

    min_m: Vec3
    max_m: Vec3
    name: str = ""
    margin_m: float | None = None
    """This box's own safety margin; ``None``: the scenario's ``planner.safety_margin_m``."""

    def inflated(self, margin_m: float) -> "Box":
        """The same box grown by ``margin_m`` on every side (the grown box carries no margin of its own)."""
        return Box(
            tuple(v - margin_m for v in self.min_m),  # type: ignore[arg-type]
            tuple(v + margin_m for v in self.max_m),  # type: ignore[arg-type]
            self.name,
        )

    def contains(self, p: Vec3, tol_m: float = 0.0) -> bool:
        """True when ``p`` is strictly inside the box shrunk by ``tol_m``."""
        return all(lo + tol_m < c < hi - tol_m for lo, c, hi in zip(self.min_m, p, self.max_m))


@dataclass(frozen=True)
class Vehicle:
    """Vehicle limits: the paper's per-axis speed and acceleration bounds, and the optional fixed-wing envelope.

    Envelope fields (``None``: no such limit; all ``None``: the paper's point mass): the horizontal speed
    ``|v_xy|`` within [``airspeed_min_m_s``, ``airspeed_max_m_s``] (still air), ``v_z`` within
    [−``sink_rate_max_m_s``, ``climb_rate_max_m_s``], ``|a_xy| ≤ g·tan(bank_max_deg)``, and the along-track
    acceleration d|v_xy|/dt within [−``decel_max_m_s2``, ``accel_max_m_s2``].  ``aircraft`` names the
    bundled aircraft (``mavplan.core.aircraft``) the values were taken from.

    ``sink_rate_at_airspeed_min_m_s`` (optional) makes the sink limit depend on the speed, as an aircraft at idle
    throttle glides: ``sink_limit_m_s(V)`` rises linearly from it at ``airspeed_min_m_s`` to ``sink_rate_max_m_s``
    at ``airspeed_max_m_s`` (``sink_limit_m_s``).
    """

    v_max_m_s: float
    a_max_m_s2: Vec3
    airspeed_min_m_s: float | None = None
    airspeed_max_m_s: float | None = None
    climb_rate_max_m_s: float | None = None
    sink_rate_max_m_s: float | None = None
    bank_max_deg: float | None = None
    accel_max_m_s2: float | None = None
    decel_max_m_s2: float | None = None
    sink_rate_at_airspeed_min_m_s: float | None = None
    aircraft: str | None = None

    @property
    def has_envelope(self) -> bool:
        return any(v is not None for v in (self.airspeed_min_m_s, self.airspeed_max_m_s, self.climb_rate_max_m_s,
                                           self.sink_rate_max_m_s, self.bank_max_deg, self.accel_max_m_s2,
                                           self.decel_max_m_s2))

    @property
    def turn_accel_max_m_s2(self) -> float | None:
        """g·tan(bank_max_deg), the largest horizontal acceleration, or ``None`` without a bank limit."""
        return None if self.bank_max_deg is None else G_M_S2 * math.tan(math.radians(self.bank_max_deg))

    def sink_limit_m_s(self, speed_xy_m_s: float) -> float | None:
        """The largest sink rate at horizontal speed ``speed_xy_m_s`` (m/s, clipped to the airspeed band): the line
        from ``sink_rate_at_airspeed_min_m_s`` at ``airspeed_min_m_s`` to ``sink_rate_max_m_s`` at
        ``airspeed_max_m_s``, or the constant ``sink_rate_max_m_s`` without the first (``None``: no sink limit)."""
        top, low = self.sink_rate_max_m_s, self.sink_rate_at_airspeed_min_m_s
        if top is None or low is None:
            return top
        lo, hi = self.airspeed_min_m_s, self.airspeed_max_m_s
        share = min(max((speed_xy_m_s - lo) / (hi - lo), 0.0), 1.0)  # type: ignore[operator]
        return low + (top - low) * share


@dataclass(frozen=True)
class Planner:
    """Planner settings: ``n_steps`` = round(horizon_s / dt_s); ``floor_z_m`` the lowest height (``None``: no
    floor), ``ceiling_z_m`` the highest; ``predict_initial_state``: the paper's eq. (5), step 0 is the known state
    propagated by one ``dt_s`` at constant velocity."""

    horizon_s: float
    dt_s: float
    safety_margin_m: float
    floor_z_m: float | None = 0.0
    ceiling_z_m: float | None = None
    predict_initial_state: bool = False

    @property
    def n_steps(self) -> int:
        return max(1, round(self.horizon_s / self.dt_s))


@dataclass(frozen=True)
class Scenario:
    """A whole planning problem in the ENU frame about ``origin``."""

    name: str
    origin: Origin
    vehicle: Vehicle
    start_pos_m: Vec3
    start_vel_m_s: Vec3
    goal_pos_m: Vec3
    planner: Planner
    obstacles: tuple[Box, ...] = field(default_factory=tuple)
    source: str = "<scenario>"
    solids: tuple[Solid, ...] = field(default_factory=tuple)
    """Polygon and cylinder obstacles (``mavplan.core.obstacles``), each grown by ``solid_margin_of``."""
    places: tuple[int, ...] = field(default=(), compare=False)  # file index of each obstacle (``place_of``)

    def place_of(self, b: int) -> str:
        """``obstacles[i]``, i the file's index of obstacle ``b`` (numbered as in ``margin_of``), else ``b``."""
        return f"obstacles[{self.places[b] if len(self.places) == len(self.obstacles) + len(self.solids) else b}]"

    def margin_of(self, b: int) -> float:
        """The safety margin of obstacle ``b`` (boxes first, then solid s as ``len(obstacles) + s``, as
        ``mavplan.plan.verify`` numbers them): its own ``margin_m``, else ``planner.safety_margin_m``."""
        nb = len(self.obstacles)
        m = self.obstacles[b].margin_m if b < nb else self.solids[b - nb].margin_m
        return self.planner.safety_margin_m if m is None else m

    def solid_margin_of(self, s: int) -> float:
        """The safety margin of ``solids[s]``: its own ``margin_m``, else ``planner.safety_margin_m``."""
        return self.margin_of(len(self.obstacles) + s)

    @property
    def inflated_obstacles(self) -> tuple[Box, ...]:
        return tuple(box.inflated(self.margin_of(b)) for b, box in enumerate(self.obstacles))

    def with_margins(self, margins_m: dict[int, float]) -> "Scenario":
        """A new scenario whose obstacles ``b`` (numbered as in ``margin_of``) have their own safety margin
        ``margins_m[b]`` (metres, ≥ 0)."""
        shapes: list[Any] = list(self.obstacles) + list(self.solids)
        nb = len(self.obstacles)
        for b, m in margins_m.items():
            if not 0 <= b < len(shapes):
                raise InputError(f"{self.source}: with_margins: no obstacle {b} (the scenario has {len(shapes)})")
            if not (isinstance(m, (int, float)) and math.isfinite(m) and m >= 0):
                where = f"obstacles[{b}]" if b < nb else f"solids[{b - nb}]"
                raise InputError(f"{self.source}: with_margins: {where} margin must be >= 0 m, got {m!r}")
            shapes[b] = replace(shapes[b], margin_m=float(m))
        return replace(self, obstacles=tuple(shapes[:nb]), solids=tuple(shapes[nb:]))

    def to_dict(self) -> dict[str, Any]:
        """The scenario as the mapping its TOML file holds (``scenario_from_dict`` reads it back)."""
        p = self.planner
        planner: dict[str, Any] = {
            "horizon_s": p.horizon_s,
            "dt_s": p.dt_s,
            "safety_margin_m": p.safety_margin_m,
            "predict_initial_state": p.predict_initial_state,
        }
        planner["floor_z_m"] = p.floor_z_m if p.floor_z_m is not None else "none"
        if p.ceiling_z_m is not None:
            planner["ceiling_z_m"] = p.ceiling_z_m
        return {
            "name": self.name,
            "origin": {
                "lat_deg": self.origin.lat_deg,
                "lon_deg": self.origin.lon_deg,
                "alt_amsl_m": self.origin.alt_amsl_m,
            },
            "vehicle": {"v_max_m_s": self.vehicle.v_max_m_s, "a_max_m_s2": list(self.vehicle.a_max_m_s2),
                        **{k: getattr(self.vehicle, k) for k in _ENVELOPE_KEYS + ("aircraft",)
                           if getattr(self.vehicle, k) is not None}},
            "start": {"pos_m": list(self.start_pos_m), "vel_m_s": list(self.start_vel_m_s)},
            "goal": {"pos_m": list(self.goal_pos_m)},
            "planner": planner,
            "obstacles": [
                {"min_m": list(b.min_m), "max_m": list(b.max_m), **({"name": b.name} if b.name else {}),
                 **({"margin_m": b.margin_m} if b.margin_m is not None else {})}
                for b in self.obstacles
            ] + [solid_to_dict(s) for s in self.solids],
        }


# ---------------------------------------------------------------------------------------------- loading

_ENVELOPE_KEYS = ("airspeed_min_m_s", "airspeed_max_m_s", "climb_rate_max_m_s", "sink_rate_max_m_s", "bank_max_deg",
                  "accel_max_m_s2", "decel_max_m_s2", "sink_rate_at_airspeed_min_m_s")
_TOP = {"name", "origin", "vehicle", "start", "goal", "planner", "obstacles"}
_SECTIONS: dict[str, tuple[set[str], set[str]]] = {  # section: (required keys, optional keys)
    "origin": ({"lat_deg", "lon_deg", "alt_amsl_m"}, set()),
    "vehicle": ({"v_max_m_s", "a_max_m_s2"}, set(_ENVELOPE_KEYS) | {"aircraft"}),
    "start": ({"pos_m", "vel_m_s"}, set()),
    "goal": ({"pos_m"}, set()),
    "planner": (
        {"horizon_s", "dt_s", "safety_margin_m"},
        {"floor_z_m", "ceiling_z_m", "predict_initial_state"},
    ),
}
_BOX_KEYS = ({"min_m", "max_m"}, {"name", "margin_m"})
_ALT_LIMIT_M = 10_000.0  # home altitude AMSL is refused below -10 km or above 100 km


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a TOML scenario file; raises ``InputError`` naming the file and field."""
    path = Path(path)
    text = read_text(path, "scenario")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: malformed TOML: {exc}") from None
    except RecursionError:  # arrays or inline tables nested thousands deep
        raise InputError(f"{path}: malformed TOML: nested too deeply") from None
    except ValueError as exc:  # an integer of more than 4,300 digits (Python's int() limit)
        raise InputError(f"{path}: malformed TOML: {str(exc).split(';')[0]}") from None
    return scenario_from_dict(data, source=str(path))


class _Checker:
    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, where: str, what: str) -> InputError:
        return InputError(f"{self.source}: {where}: {what}")

    def keys(self, table: Any, where: str, required: set[str], optional: set[str]) -> dict[str, Any]:
        if not isinstance(table, dict):
            raise self.fail(where, f"expected a table, got {_typename(table)}")
        unknown = sorted(set(table) - required - optional)
        if unknown:
            raise self.fail(f"{where}.{unknown[0]}" if where else unknown[0], "unknown key (a typo?)")
        missing = sorted(required - set(table))
        if missing:
            raise self.fail(f"{where}.{missing[0]}" if where else missing[0], "missing required key")
        return table

    def number(self, value: Any, where: str, *, positive: bool = False, nonneg: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(where, f"expected a number, got {_typename(value)}")
        try:
            x = float(value)
        except OverflowError:  # an integer too large for a float
            raise self.fail(where, f"must be finite, got an integer of {len(str(abs(value)))} digits") from None
        if not math.isfinite(x):
            raise self.fail(where, f"must be finite, got {value}")
        if positive and not x > 0:
            raise self.fail(where, f"must be > 0, got {value}")
        if nonneg and x < 0:
            raise self.fail(where, f"must be >= 0, got {value}")
        return x

    def vec3(self, value: Any, where: str, *, positive: bool = False) -> Vec3:
        if not isinstance(value, list):
            raise self.fail(where, f"expected a list of 3 numbers, got {_typename(value)}")
        if len(value) != 3:
            raise self.fail(where, f"expected 3 numbers [x, y, z], got {len(value)}")
        a, b, c = (self.number(v, f"{where}[{i}]", positive=positive) for i, v in enumerate(value))
        if max(abs(a), abs(b), abs(c)) > COORD_LIMIT_M:  # beyond the Earth: the planner's numbers overflow
            raise self.fail(where, f"{[a, b, c]} is beyond ±{COORD_LIMIT_M:g} (a typo?)")
        return (a, b, c)


def _typename(value: Any) -> str:
    return {dict: "a table", list: "a list", str: "a string", bool: "a boolean"}.get(
        type(value), type(value).__name__
    )


def scenario_from_dict(data: Any, source: str = "<scenario>") -> Scenario:
    """Validate a parsed scenario mapping and build a ``Scenario``; raises ``InputError``."""
    ck = _Checker(source)
    top = ck.keys(data, "", _TOP - {"obstacles"}, {"obstacles"})
    name = check_name(top["name"], f"{source}: name", required=True)
    sec = {s: ck.keys(top[s], s, *_SECTIONS[s]) for s in _SECTIONS}

    o = sec["origin"]
    lat = ck.number(o["lat_deg"], "origin.lat_deg")
    lon = ck.number(o["lon_deg"], "origin.lon_deg")
    if not -90.0 <= lat <= 90.0:
        raise ck.fail("origin.lat_deg", f"latitude must be within [-90, 90], got {lat}")
    if not -180.0 <= lon <= 180.0:
        raise ck.fail("origin.lon_deg", f"longitude must be within [-180, 180], got {lon}")
    if lat == 0.0 and lon == 0.0:
        raise ck.fail("origin", "lat/lon 0,0 is the 'no position' value of autopilots; give the real home")
    alt = ck.number(o["alt_amsl_m"], "origin.alt_amsl_m")
    if not -_ALT_LIMIT_M <= alt <= 10 * _ALT_LIMIT_M:  # beyond this the WGS84 conversion of the mission is meaningless
        raise ck.fail("origin.alt_amsl_m", f"home altitude must be within [{-_ALT_LIMIT_M:g}, {10 * _ALT_LIMIT_M:g}] m, "
                      f"got {alt:g}")
    origin = Origin(lat, lon, alt)

    vehicle = _vehicle(ck, sec["vehicle"])

    p = sec["planner"]
    floor: float | None = 0.0
    if "floor_z_m" in p:
        floor = None if p["floor_z_m"] == "none" else ck.number(p["floor_z_m"], "planner.floor_z_m")
    ceiling = ck.number(p["ceiling_z_m"], "planner.ceiling_z_m") if "ceiling_z_m" in p else None
    predict = p.get("predict_initial_state", False)
    if not isinstance(predict, bool):
        raise ck.fail("planner.predict_initial_state", f"expected true or false, got {_typename(predict)}")
    planner = Planner(
        horizon_s=ck.number(p["horizon_s"], "planner.horizon_s", positive=True),
        dt_s=ck.number(p["dt_s"], "planner.dt_s", positive=True),
        safety_margin_m=ck.number(p["safety_margin_m"], "planner.safety_margin_m", nonneg=True),
        floor_z_m=floor,
        ceiling_z_m=ceiling,
        predict_initial_state=predict,
    )
    if planner.dt_s > planner.horizon_s:
        raise ck.fail("planner.dt_s", f"step {planner.dt_s} s is longer than the horizon {planner.horizon_s} s")
    steps = planner.horizon_s / planner.dt_s  # compared before round(): a huge ratio is inf, which round() rejects
    if not steps < 2000.5:
        raise ck.fail("planner.dt_s", f"horizon {planner.horizon_s:g} s / dt {planner.dt_s:g} s is {steps:.4g} steps, "
                      "too many (at most 2000); use a larger dt_s")
    if floor is not None and ceiling is not None and ceiling <= floor:
        raise ck.fail("planner.ceiling_z_m", f"ceiling {ceiling} m must be above the floor {floor} m")

    raw_boxes = top.get("obstacles", [])
    if not isinstance(raw_boxes, list):
        raise ck.fail("obstacles", "expected an array of tables [[obstacles]]")
    boxes = []
    solids: list[tuple[str, Solid]] = []
    box_at, solid_at = [], []   # the file's index of each box and each solid (``Scenario.places``)
    for i, rb in enumerate(raw_boxes):
        where = f"obstacles[{i}]"
        if is_solid_table(rb):  # a polygon or a cylinder
            solids.append((where, parse_solid(rb, where, origin, source)))
            solid_at.append(i)
            continue
        box_at.append(i)
        rb = ck.keys(rb, where, *_BOX_KEYS)
        lo = ck.vec3(rb["min_m"], f"{where}.min_m")
        hi = ck.vec3(rb["max_m"], f"{where}.max_m")
        for axis, a, b in zip("xyz", lo, hi):
            if not a < b:
                raise ck.fail(where, f"inverted or empty box: min_m {axis}={a} is not below max_m {axis}={b}")
        bname = check_name(rb.get("name", ""), f"{source}: {where}.name")
        margin = ck.number(rb["margin_m"], f"{where}.margin_m", nonneg=True) if "margin_m" in rb else None
        boxes.append(Box(lo, hi, bname, margin))

    s = sec["start"]
    start_pos = ck.vec3(s["pos_m"], "start.pos_m")
    start_vel = ck.vec3(s["vel_m_s"], "start.vel_m_s")
    goal_pos = ck.vec3(sec["goal"]["pos_m"], "goal.pos_m")
    for axis, vv in zip("xyz", start_vel):
        if abs(vv) > vehicle.v_max_m_s:
            raise ck.fail("start.vel_m_s", f"{axis} speed {vv} m/s exceeds vehicle.v_max_m_s {vehicle.v_max_m_s}")
    for label, pt in (("start.pos_m", start_pos), ("goal.pos_m", goal_pos)):
        if floor is not None and pt[2] < floor:
            raise ck.fail(label, f"height {pt[2]} m is below planner.floor_z_m {floor} m")
        if ceiling is not None and pt[2] > ceiling:
            raise ck.fail(label, f"height {pt[2]} m is above planner.ceiling_z_m {ceiling} m")
        for i, b in zip(box_at, boxes):
            if b.inflated(planner.safety_margin_m if b.margin_m is None else b.margin_m).contains(pt):
                raise ck.fail(label, f"{list(pt)} is inside obstacles[{i}] grown by the safety margin")

    check_clear(solids, planner.safety_margin_m, {"start.pos_m": start_pos, "goal.pos_m": goal_pos}, source)
    return Scenario(
        name=name.strip(),
        origin=origin,
        vehicle=vehicle,
        start_pos_m=start_pos,
        start_vel_m_s=start_vel,
        goal_pos_m=goal_pos,
        planner=planner,
        obstacles=tuple(boxes),
        source=source,
        solids=tuple(s for _, s in solids),
        places=tuple(box_at + solid_at),
    )


def _vehicle(ck: _Checker, v: dict[str, Any]) -> Vehicle:
    """``[vehicle]``: the per-axis limits, then the envelope: the bundled ``aircraft``'s values, each overridden
    by an explicit key."""
    env: dict[str, float] = {}
    name = v.get("aircraft")
    if name is not None:
        if not isinstance(name, str) or name not in AIRCRAFT:
            raise ck.fail("vehicle.aircraft", f"unknown aircraft {name!r}; bundled: {', '.join(sorted(AIRCRAFT))}")
        env = {k: val for k in _ENVELOPE_KEYS if (val := getattr(AIRCRAFT[name], k)) is not None}
    for k in _ENVELOPE_KEYS:
        if k in v:
            env[k] = ck.number(v[k], f"vehicle.{k}", positive=k != "airspeed_min_m_s", nonneg=True)
    lo, hi = env.get("airspeed_min_m_s"), env.get("airspeed_max_m_s")
    if lo is not None and hi is not None and not lo < hi:
        raise ck.fail("vehicle.airspeed_min_m_s", f"{lo} m/s must be below airspeed_max_m_s {hi} m/s")
    if "bank_max_deg" in env and not env["bank_max_deg"] < 89.0:
        raise ck.fail("vehicle.bank_max_deg", f"must be below 89 degrees, got {env['bank_max_deg']}")
    for k in ("accel_max_m_s2", "decel_max_m_s2"):
        if k in env and not lo:  # the along-track direction is the heading, defined only at a speed > 0
            raise ck.fail(f"vehicle.{k}", "an along-track limit needs vehicle.airspeed_min_m_s (> 0)")
    if "sink_rate_at_airspeed_min_m_s" in env:
        low, top = env["sink_rate_at_airspeed_min_m_s"], env.get("sink_rate_max_m_s")
        if lo is None or hi is None or top is None:
            raise ck.fail("vehicle.sink_rate_at_airspeed_min_m_s", "a speed-dependent sink limit needs "
                          "vehicle.airspeed_min_m_s, airspeed_max_m_s and sink_rate_max_m_s")
        if not low <= top:
            raise ck.fail("vehicle.sink_rate_at_airspeed_min_m_s", f"{low:g} m/s must not be above "
                          f"sink_rate_max_m_s {top:g} m/s (the sink limit at airspeed_max_m_s)")
    return Vehicle(ck.number(v["v_max_m_s"], "vehicle.v_max_m_s", positive=True),
                   ck.vec3(v["a_max_m_s2"], "vehicle.a_max_m_s2", positive=True), aircraft=name, **env)


ENVELOPE_TOL = 1e-6
"""Relative tolerance of the envelope checks (the LP's feasibility tolerance)."""


def envelope_problem(vehicle: Vehicle, vel_m_s: Any) -> str | None:
    """Which envelope limit the velocity (3,) breaks, as a phrase, or ``None`` when it is inside."""
    vx, vy, vz = (float(c) for c in vel_m_s)
    h = math.hypot(vx, vy)
    lo, hi = vehicle.airspeed_min_m_s, vehicle.airspeed_max_m_s
    if lo is not None and h < lo * (1 - ENVELOPE_TOL):
        return f"horizontal speed {h:.3f} m/s is below vehicle.airspeed_min_m_s {lo:g}"
    if hi is not None and h > hi * (1 + ENVELOPE_TOL):
        return f"horizontal speed {h:.3f} m/s is above vehicle.airspeed_max_m_s {hi:g}"
    if vehicle.climb_rate_max_m_s is not None and vz > vehicle.climb_rate_max_m_s * (1 + ENVELOPE_TOL):
        return f"climb rate {vz:.3f} m/s is above vehicle.climb_rate_max_m_s {vehicle.climb_rate_max_m_s:g}"
    sink = vehicle.sink_limit_m_s(h)
    if sink is not None and -vz > sink * (1 + ENVELOPE_TOL):
        if vehicle.sink_rate_at_airspeed_min_m_s is None:
            return f"sink rate {-vz:.3f} m/s is above vehicle.sink_rate_max_m_s {sink:g}"
        return (f"sink rate {-vz:.3f} m/s is above {sink:.3f} m/s, the sink limit at {h:.2f} m/s "
                f"(vehicle.sink_rate_at_airspeed_min_m_s … sink_rate_max_m_s)")
    return None


def check_start_envelope(scenario: Scenario) -> None:
    """Raise ``EnvelopeError`` (exit 9) when the start velocity is outside the vehicle's envelope."""
    why = envelope_problem(scenario.vehicle, scenario.start_vel_m_s)
    if why is not None:
        raise EnvelopeError(f"{scenario.source}: start.vel_m_s {list(scenario.start_vel_m_s)}: {why}")
