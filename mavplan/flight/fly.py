"""Fly a ``Mission`` in JSBSim the way ArduPlane flies it, and return the flown track as a ``FlightLog``.

The aircraft is mavplan's own small electric fixed-wing model ``mpuav`` (3 kg, 2 m span; files in
``sim/aircraft/``, described in ``sim/README.md``).  It starts airborne, trimmed at the scenario's start
position and velocity (``EnvelopeError`` when no trim exists there), and flies the mission *items* with
an emulation of the ArduPlane loops that decide the flown path, driven by the mission's parameters:

* mission sequencing — DO_CHANGE_SPEED, NAV_WAYPOINT acceptance (param2, else the L1 turn distance
  ``min(WP_RADIUS, L1 distance) · turn/90°``), the finish line through the waypoint square to the leg;
* the altitude target — the next waypoint's altitude at once, or a glide slope when the step is at least
  GLIDE_SLOPE_MIN and climbing (``Plane::setup_glide_slope``);
* L1 guidance (``AP_L1_Control::update_waypoint``: NAVL1_PERIOD, NAVL1_DAMPING) → bank demand, limited by
  ROLL_LIMIT_DEG;
* TECS (``AP_TECS``, ArduPlane 4.5+): height-demand 2-point average, climb/sink rate limit, first-order
  lag TECS_HDEM_TCONST, energy-balance pitch loop (TECS_SPDWEIGHT, TECS_PTCH_DAMP, TECS_INTEG_GAIN),
  total-energy throttle loop (TECS_THR_DAMP), constant airspeed demand (AIRSPEED_CRUISE or the mission's
  DO_CHANGE_SPEED) within AIRSPEED_MIN/MAX, pitch within TECS_PITCH_MAX / PTCH_LIM_MIN_DEG;
* attitude loops (roll, pitch) of this model's own — tuned to a 0.4–0.5 s response like ArduPlane's
  RLL2SRV_TCONST / PTCH2SRV_TCONST defaults.

Frames: JSBSim works in feet, NED and geodetic coordinates; the log is in the scenario's ENU metres
(positions through ``pymap3d``).  Wind: steady (``wind_m_s`` from ``wind_from_deg``) plus optional seeded
Dryden turbulence (MIL-F-8785C, low altitude).  Nothing is written to disk; each JSBSim instance runs
with its output disabled.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import time
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Iterable, Iterator, Mapping

import numpy as np

from mavplan.mission import items as mi
from mavplan.errors import EnvelopeError, InputError
from mavplan.core.scenario import Scenario

FT = 0.3048
G = 9.80665
AIRCRAFT = "mpuav"
STALL_SPEED_M_S = 9.0
"""The model's 1-g stall speed at sea level (CL_max 1.18): below it no trim exists."""
SIM_HZ = 100
"""JSBSim integration rate and log rate (the attitude loops run at this rate too)."""
TECS_HZ = 50
NAV_HZ = 10
TURBULENCE_W20_M_S = {"none": 0.0, "light": 7.7, "moderate": 15.4, "severe": 23.1}
"""MIL-F-8785C wind speed at 20 ft for light / moderate / severe turbulence (15 / 30 / 45 kt)."""


# --------------------------------------------------------------------------------------- parameters


@dataclass(frozen=True)
class ArduPlaneParams:
    """The ArduPlane parameters that shape the flown path, with ArduPlane's defaults (4.5, SITL).

    Airframe-specific tuning (servo gains, TRIM_THROTTLE) belongs to the model, not to the mission:
    the nominal throttle is the model's trim throttle, as on a tuned aircraft.
    """

    airspeed_cruise_m_s: float = 22.0     # AIRSPEED_CRUISE (TRIM_ARSPD_CM / 100 before 4.5)
    airspeed_min_m_s: float = 9.0         # AIRSPEED_MIN (ARSPD_FBW_MIN)
    airspeed_max_m_s: float = 22.0        # AIRSPEED_MAX (ARSPD_FBW_MAX)
    wp_radius_m: float = 50.0             # WP_RADIUS (ArduPlane SITL's value; 90 in the firmware)
    navl1_period_s: float = 15.0          # NAVL1_PERIOD
    navl1_damping: float = 0.75           # NAVL1_DAMPING
    navl1_xtrack_i: float = 0.02          # NAVL1_XTRACK_I
    roll_limit_deg: float = 45.0          # ROLL_LIMIT_DEG (LIM_ROLL_CD / 100)
    pitch_max_deg: float = 20.0           # PTCH_LIM_MAX_DEG
    pitch_min_deg: float = -25.0          # PTCH_LIM_MIN_DEG
    tecs_pitch_max_deg: float = 15.0      # TECS_PITCH_MAX (0: use PTCH_LIM_MAX_DEG)
    tecs_pitch_min_deg: float = 0.0       # TECS_PITCH_MIN (0: use PTCH_LIM_MIN_DEG)
    tecs_hdem_tconst_s: float = 3.0       # TECS_HDEM_TCONST
    tecs_clmb_max_m_s: float = 5.0        # TECS_CLMB_MAX
    tecs_sink_min_m_s: float = 2.0        # TECS_SINK_MIN
    tecs_sink_max_m_s: float = 5.0        # TECS_SINK_MAX
    tecs_time_const_s: float = 5.0        # TECS_TIME_CONST
    tecs_thr_damp: float = 0.5            # TECS_THR_DAMP
    tecs_integ_gain: float = 0.1          # TECS_INTEG_GAIN
    tecs_ptch_damp: float = 0.3           # TECS_PTCH_DAMP
    tecs_spdweight: float = 1.0           # TECS_SPDWEIGHT
    tecs_rll2thr: float = 10.0            # TECS_RLL2THR
    glide_slope_min_m: float = 15.0       # GLIDE_SLOPE_MIN

    def to_dict(self) -> dict[str, float]:
        """The values under their ArduPlane 4.5 names (the aliases of older firmware left out)."""
        return {name: getattr(self, attr) for name, attr in _PARAM_NAMES.items() if name not in _ALIASES}


_PARAM_NAMES = {
    "AIRSPEED_CRUISE": "airspeed_cruise_m_s", "TRIM_ARSPD_CM": "airspeed_cruise_m_s",
    "AIRSPEED_MIN": "airspeed_min_m_s", "ARSPD_FBW_MIN": "airspeed_min_m_s",
    "AIRSPEED_MAX": "airspeed_max_m_s", "ARSPD_FBW_MAX": "airspeed_max_m_s",
    "WP_RADIUS": "wp_radius_m", "NAVL1_PERIOD": "navl1_period_s", "NAVL1_DAMPING": "navl1_damping",
    "NAVL1_XTRACK_I": "navl1_xtrack_i", "ROLL_LIMIT_DEG": "roll_limit_deg", "LIM_ROLL_CD": "roll_limit_deg",
    "PTCH_LIM_MAX_DEG": "pitch_max_deg", "PTCH_LIM_MIN_DEG": "pitch_min_deg",
    "TECS_PITCH_MAX": "tecs_pitch_max_deg", "TECS_PITCH_MIN": "tecs_pitch_min_deg",
    "TECS_HDEM_TCONST": "tecs_hdem_tconst_s", "TECS_CLMB_MAX": "tecs_clmb_max_m_s",
    "TECS_SINK_MIN": "tecs_sink_min_m_s", "TECS_SINK_MAX": "tecs_sink_max_m_s",
    "TECS_TIME_CONST": "tecs_time_const_s", "TECS_THR_DAMP": "tecs_thr_damp",
    "TECS_INTEG_GAIN": "tecs_integ_gain", "TECS_PTCH_DAMP": "tecs_ptch_damp",
    "TECS_SPDWEIGHT": "tecs_spdweight", "TECS_RLL2THR": "tecs_rll2thr", "GLIDE_SLOPE_MIN": "glide_slope_min_m",
}
_CENTI = {"TRIM_ARSPD_CM", "LIM_ROLL_CD"}
_ALIASES = {"TRIM_ARSPD_CM", "LIM_ROLL_CD", "ARSPD_FBW_MIN", "ARSPD_FBW_MAX"}


def params_from(pairs: Iterable[tuple[str, float]] | Mapping[str, float] | None,
                base: ArduPlaneParams = ArduPlaneParams()) -> ArduPlaneParams:
    """ArduPlane parameters from ``(NAME, value)`` pairs (a .parm file, ``Mission.params``) over ``base``.

    Names that do not shape the flown path are ignored; a non-finite or non-positive value where a
    positive one is needed raises ``InputError``.
    """
    if pairs is None:
        return base
    items = pairs.items() if isinstance(pairs, Mapping) else pairs
    values = {f: getattr(base, f) for f in base.__dataclass_fields__}
    for name, value in items:
        attr = _PARAM_NAMES.get(str(name).upper())
        if attr is None:
            continue
        v = float(value)
        if not math.isfinite(v):
            raise InputError(f"parameter {name} = {value} is not finite")
        if str(name).upper() in _CENTI:
            v /= 100.0
        values[attr] = v
    p = ArduPlaneParams(**values)
    for attr in ("airspeed_cruise_m_s", "airspeed_max_m_s", "navl1_period_s", "navl1_damping",
                 "roll_limit_deg", "tecs_time_const_s", "tecs_clmb_max_m_s", "tecs_sink_min_m_s",
                 "tecs_sink_max_m_s"):
        if not getattr(p, attr) > 0:
            name = next(n for n, a in _PARAM_NAMES.items() if a == attr)
            raise InputError(f"parameter {name} must be > 0, got {getattr(p, attr)}")
    return p


# ------------------------------------------------------------------------------------------ the log


@dataclass(frozen=True)
class FlightLog:
    """The flown track, sampled at ``SIM_HZ`` (100 Hz), in the scenario's ENU metres about its origin.

    Shapes (M samples): ``t_s`` (M,), ``pos_m`` (M, 3), ``vel_m_s`` (M, 3) ground velocity,
    ``airspeed_m_s`` (M,) true airspeed, ``roll_rad`` / ``pitch_rad`` (M,), ``throttle`` (M,) in [0, 1],
    ``height_demand_m`` (M,) TECS's filtered height demand, ``target_seq`` (M,) the mission item being
    flown to.  ``end_reason``: ``"goal"`` (the goal's waypoint was reached), ``"timeout"`` or ``"diverged"``.
    ``wall_time_s``: wall-clock time of the flight (trim included).  ``wind_m_s``: the steady wind (3,)
    the air moves with (ENU).  ``trim``: the start trim (airspeed, flight-path angle, alpha, throttle).
    """

    t_s: np.ndarray
    pos_m: np.ndarray
    vel_m_s: np.ndarray
    airspeed_m_s: np.ndarray
    roll_rad: np.ndarray
    pitch_rad: np.ndarray
    throttle: np.ndarray
    height_demand_m: np.ndarray
    target_seq: np.ndarray
    end_reason: str
    wall_time_s: float
    params: ArduPlaneParams
    wind_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    turbulence: str = "none"
    seed: int = 0
    trim: dict[str, float] = field(default_factory=dict)

    @property
    def sim_time_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0]) if len(self.t_s) else 0.0

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.sim_time_s / self.wall_time_s if self.wall_time_s > 0 else math.inf


# ------------------------------------------------------------------------------------ mission route


@dataclass(frozen=True)
class _Nav:
    seq: int
    command: int
    pos_m: np.ndarray          # (3,) ENU
    accept_m: float            # param2 as ArduPlane stores it (whole metres, 0: use the turn distance)
    speeds_m_s: tuple[float, ...]  # DO_CHANGE_SPEED airspeeds run when this item becomes active


def _route(scenario: Scenario, mission: mi.Mission) -> tuple[list[_Nav], tuple[float, ...]]:
    """The mission's positional nav items in order, and the DO_CHANGE_SPEEDs before the first one."""
    from mavplan.mission.build import mission_enu, positional_items

    pos_items = positional_items(mission)
    if not pos_items:
        raise InputError("the mission has no waypoint to fly")
    enu = mission_enu(mission, scenario.origin)
    by_seq = {it.seq: p for it, p in zip(pos_items, enu)}
    navs: list[_Nav] = []
    leading: list[float] = []
    pending: list[float] = []
    first_home = mission.autopilot == "ardupilot"
    for k, item in enumerate(mission.items):
        if first_home and k == 0:
            continue
        if item.command == mi.CMD_DO_CHANGE_SPEED:
            if item.param2 > 0 and int(round(item.param1)) in (0, 1):  # airspeed (0) or groundspeed (1)
                pending.append(float(item.param2))
            continue
        if item.seq in by_seq:
            if navs:
                prev = navs[-1]
                navs[-1] = _Nav(prev.seq, prev.command, prev.pos_m, prev.accept_m, tuple(pending))
            else:
                leading = list(pending)
            pending = []
            radius = float(min(int(abs(item.param2)), 255)) if item.command == mi.CMD_NAV_WAYPOINT else 0.0
            navs.append(_Nav(item.seq, item.command, np.asarray(by_seq[item.seq], float), radius, ()))
        elif item.command in (mi.CMD_NAV_RETURN_TO_LAUNCH, mi.CMD_NAV_LAND, mi.CMD_NAV_TAKEOFF):
            continue
    if navs and pending:
        prev = navs[-1]
        navs[-1] = _Nav(prev.seq, prev.command, prev.pos_m, prev.accept_m, tuple(pending))
    return navs, tuple(leading)


def _start_and_end(scenario: Scenario, navs: list[_Nav]) -> tuple[int, int]:
    """Index of the first nav item to fly to from the start, and of the goal's item (where flight ends)."""
    start = np.asarray(scenario.start_pos_m, float)
    best, best_d = 0, math.inf
    for k, nav in enumerate(navs):
        a = navs[k - 1].pos_m if k > 0 else nav.pos_m
        ab = nav.pos_m - a
        t = float(np.clip(np.dot(start - a, ab) / max(float(np.dot(ab, ab)), 1e-9), 0.0, 1.0))
        d = float(np.linalg.norm(a + t * ab - start))
        if d < best_d - 1e-6:
            best, best_d = k, d
    if np.linalg.norm(navs[best].pos_m - start) < 1.0 and best + 1 < len(navs):
        best += 1
    goal = np.asarray(scenario.goal_pos_m, float)
    end = None
    for k in range(best, len(navs)):
        if navs[k].command != mi.CMD_NAV_LOITER_UNLIM and np.linalg.norm(navs[k].pos_m - goal) < 1.0:
            end = k
            break
    if end is None:  # a foreign mission: fly to the last waypoint before a loiter, RTL or landing
        end = len(navs) - 1
        while end > best and navs[end].command in (mi.CMD_NAV_LOITER_UNLIM, mi.CMD_NAV_LAND):
            end -= 1
    return best, end


# ---------------------------------------------------------------------------------------- the model


def aircraft_root() -> Path:
    """The folder holding ``aircraft/mpuav/``: the repository's ``sim/`` in an editable install, the installed
    ``mavplan/`` in a regular one (``sim/aircraft`` is the package data ``mavplan.aircraft``)."""
    root = Path(str(resources.files("mavplan.aircraft"))).parent
    if not (root / "aircraft" / AIRCRAFT / f"{AIRCRAFT}.xml").is_file():
        raise InputError(f"the aircraft model {AIRCRAFT}.xml is missing from {root / 'aircraft'}; reinstall mavplan")
    return root


@contextlib.contextmanager
def _silenced() -> Iterator[None]:
    """Send what JSBSim's C++ prints (banner, trim complaints) on file descriptors 1 and 2 to /dev/null."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, devnull):
            os.close(fd)


def load_model(dt_s: float = 1.0 / SIM_HZ):
    """A fresh JSBSim instance holding the mpuav model, output disabled, its console output silenced."""
    import jsbsim

    root = aircraft_root()
    with _silenced():
        fdm = jsbsim.FGFDMExec(str(root), None)
        fdm.set_debug_level(0)
        fdm.set_aircraft_path("aircraft")
        fdm.set_engine_path(f"aircraft/{AIRCRAFT}/Engines")
        fdm.set_systems_path(f"aircraft/{AIRCRAFT}")
        ok = fdm.load_model(AIRCRAFT)
    if not ok:
        raise InputError(f"JSBSim could not load the aircraft model {AIRCRAFT}")
    fdm.disable_output()
    fdm.set_dt(dt_s)
    return fdm


@dataclass(frozen=True)
class Trim:
    """A steady straight flight: airspeed, flight-path angle, and what holds it."""

    airspeed_m_s: float
    gamma_deg: float
    alpha_deg: float
    theta_deg: float
    throttle: float
    pitch_trim: float
    rpm: float


def trim(fdm, airspeed_m_s: float, gamma_deg: float, heading_deg: float = 0.0, alt_amsl_m: float = 100.0,
         lat_deg: float = 0.0, lon_deg: float = 0.0, terrain_amsl_m: float = 0.0) -> Trim:
    """Trim ``fdm`` (calm air) in a straight flight; raises ``EnvelopeError`` when no trim exists.

    The propeller is spun up first: throttle into a stopped electric-motor propeller gives NaN.
    """
    import jsbsim

    if not airspeed_m_s > STALL_SPEED_M_S:
        raise EnvelopeError(f"airspeed {airspeed_m_s:.1f} m/s is below the aircraft's stall speed "
                            f"{STALL_SPEED_M_S:.0f} m/s")
    fdm["ic/lat-geod-deg"] = lat_deg
    fdm["ic/long-gc-deg"] = lon_deg
    fdm["ic/terrain-elevation-ft"] = terrain_amsl_m / FT
    fdm["ic/h-sl-ft"] = alt_amsl_m / FT
    fdm["ic/vt-fps"] = airspeed_m_s / FT
    fdm["ic/gamma-deg"] = gamma_deg
    fdm["ic/psi-true-deg"] = heading_deg
    fdm["ic/phi-deg"] = 0.0
    fdm["ic/beta-deg"] = 0.0
    fdm.run_ic()
    fdm["propulsion/set-running"] = -1
    for i in range(60):  # spin the propeller up (0.6 s) before the trim marches the engine to steady state
        fdm["fcs/throttle-cmd-norm"] = min(0.3, 0.01 * i)
        fdm.run()
    try:
        with _silenced():
            fdm["simulation/do_simple_trim"] = 1
    except jsbsim.TrimFailureError:
        raise EnvelopeError(f"no trim: the aircraft cannot fly straight at {airspeed_m_s:.1f} m/s airspeed "
                            f"on a {gamma_deg:+.0f}° flight path") from None
    rpm = fdm["propulsion/engine/propeller-rpm"]
    thr = fdm["fcs/throttle-cmd-norm"]
    if not (math.isfinite(rpm) and math.isfinite(thr)) or thr >= 0.999:
        raise EnvelopeError(f"no trim: the aircraft cannot fly straight at {airspeed_m_s:.1f} m/s airspeed "
                            f"on a {gamma_deg:+.0f}° flight path (full throttle)")
    return Trim(airspeed_m_s, gamma_deg, fdm["aero/alpha-deg"], fdm["attitude/theta-deg"], thr,
                fdm["fcs/pitch-trim-cmd-norm"], rpm)


def max_climb_angle_deg(airspeed_m_s: float) -> float:
    """The steepest trimmed climb at ``airspeed_m_s`` (bisection on trims, 0.5° resolution)."""
    fdm = load_model()
    lo, hi = -5.0, 80.0
    try:
        trim(fdm, airspeed_m_s, lo)
    except EnvelopeError:
        return math.nan
    while hi - lo > 0.5:
        mid = 0.5 * (lo + hi)
        try:
            trim(load_model(), airspeed_m_s, mid)
            lo = mid
        except EnvelopeError:
            hi = mid
    return lo


# ---------------------------------------------------------------------------------------- turbulence


def dryden_gusts(turbulence: str, seed: int, airspeed_m_s: float, height_m: float, duration_s: float,
                 dt_s: float) -> np.ndarray:
    """Seeded Dryden gusts (K, 3) in the aircraft's (along-track, right, down) axes, MIL-F-8785C low altitude.

    Frozen airspeed and height (the scenario's cruise values); σ_w = 0.1·W20, σ_u = σ_v = σ_w/(0.177 +
    0.000823 h)^0.4, L_w = h, L_u = L_v = h/(0.177 + 0.000823 h)^1.2 (h in feet, at least 10 ft).
    The shaping filters are the Dryden forms, discretised exactly (zero-order hold).
    """
    n = int(math.ceil(duration_s / dt_s)) + 1
    w20 = TURBULENCE_W20_M_S[turbulence]
    if w20 == 0.0:
        return np.zeros((n, 3))
    from scipy import signal

    rng = np.random.default_rng(seed)
    h_ft = max(height_m / FT, 10.0)
    s = 0.177 + 0.000823 * h_ft
    sig_w = 0.1 * w20
    sig_uv = sig_w / s**0.4
    l_w = h_ft * FT
    l_uv = h_ft / s**1.2 * FT
    v = max(airspeed_m_s, 1.0)
    out = np.zeros((n, 3))
    for axis, (sig, length) in enumerate(((sig_uv, l_uv), (sig_uv, l_uv), (sig_w, l_w))):
        tau = length / v
        if axis == 0:
            num, den = [sig * math.sqrt(2 * tau / math.pi)], [tau, 1.0]
        else:
            k = sig * math.sqrt(tau / math.pi)
            num, den = [k * math.sqrt(3) * tau, k], [tau * tau, 2 * tau, 1.0]
        # The forms above take white noise of unit one-sided PSD over ω (rad/s); sampled at dt it has
        # the bandwidth π/dt, hence the variance π/dt.
        noise = rng.standard_normal(n) * math.sqrt(math.pi / dt_s)
        b, a, _ = signal.cont2discrete((num, den), dt_s, method="zoh")
        out[:, axis] = signal.lfilter(np.ravel(b), np.ravel(a), noise)
    return out


# ------------------------------------------------------------------------------------- the autopilot


def _wrap_pi(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


class _Tecs:
    """ArduPlane's AP_TECS (4.5+), airspeed-sensor case, cruise flight stage: pitch and throttle demands."""

    def __init__(self, p: ArduPlaneParams, height_m: float, tas_m_s: float, pitch_rad: float, nominal_thr: float):
        self.p = p
        self.dt = 1.0 / TECS_HZ
        self.nom_thr = nominal_thr
        self.hgt_dem_in_prev = height_m
        self.hgt_dem_rate_ltd = height_m
        self.hgt_dem_lpf = height_m
        self.hgt_dem = height_m
        self.hgt_rate_dem = 0.0
        self.tas_dem_adj = tas_m_s
        self.tas_rate_dem_lpf = 0.0
        self.vel_dot_lpf = 0.0
        self.integ_thr = 0.0
        self.integ_seb = 0.0
        self.integ_ke = 0.0
        self.ste_dot_err_last = 0.0
        self.pitch_dem = pitch_rad
        self.pitch_dem_unc = pitch_rad
        self.thr_clip = 0
        self.throttle = nominal_thr
        self.pitch_max = math.radians(min(p.tecs_pitch_max_deg, p.pitch_max_deg) if p.tecs_pitch_max_deg > 0
                                      else p.pitch_max_deg)
        self.pitch_min = math.radians(max(p.tecs_pitch_min_deg, p.pitch_min_deg) if p.tecs_pitch_min_deg < 0
                                      else p.pitch_min_deg)

    def update(self, hgt_dem_in_raw: float, tas_dem: float, height: float, climb_rate: float, tas: float,
               vel_dot: float, roll_rad: float) -> tuple[float, float]:
        p, dt = self.p, self.dt
        tc = max(p.tecs_time_const_s, 0.1)
        # the height demand is frozen while the aircraft cannot follow it
        if (self.pitch_dem_unc > self.pitch_max or self.thr_clip > 0) and hgt_dem_in_raw > self.hgt_dem_in_prev:
            hgt_in = self.hgt_dem_in_prev
        elif (self.pitch_dem_unc < self.pitch_min or self.thr_clip < 0) and hgt_dem_in_raw < self.hgt_dem_in_prev:
            hgt_in = self.hgt_dem_in_prev
        else:
            hgt_in = hgt_dem_in_raw
        ste_dot_max = p.tecs_clmb_max_m_s * G
        ste_dot_min = -p.tecs_sink_min_m_s * G
        # speed demand, rate limited to half the energy-rate limits
        tas_dem = min(max(tas_dem, p.airspeed_min_m_s), max(p.airspeed_max_m_s, p.airspeed_min_m_s))
        vr_max = 0.5 * ste_dot_max / max(tas, 1.0)
        vr_min = 0.5 * ste_dot_min / max(tas, 1.0)
        step = tas_dem - self.tas_dem_adj
        if step > vr_max * dt:
            self.tas_dem_adj += vr_max * dt
            tas_rate_dem = vr_max
        elif step < vr_min * dt:
            self.tas_dem_adj += vr_min * dt
            tas_rate_dem = vr_min
        else:
            tas_rate_dem = step / dt
            self.tas_dem_adj = tas_dem
        a = dt / (dt + tc)
        self.tas_rate_dem_lpf += a * (tas_rate_dem - self.tas_rate_dem_lpf)
        self.vel_dot_lpf += a * (vel_dot - self.vel_dot_lpf)
        # height demand: 2-point average, rate limit, first-order lag TECS_HDEM_TCONST
        hgt = 0.5 * (hgt_in + self.hgt_dem_in_prev)
        self.hgt_dem_in_prev = hgt_in
        self.hgt_dem_rate_ltd = min(max(hgt, self.hgt_dem_rate_ltd - p.tecs_sink_max_m_s * dt),
                                    self.hgt_dem_rate_ltd + p.tecs_clmb_max_m_s * dt)
        tconst = max(p.tecs_hdem_tconst_s, dt)
        coef = min(dt / (dt + tconst), 1.0)
        self.hgt_rate_dem = (self.hgt_dem_rate_ltd - self.hgt_dem_lpf) / tconst
        self.hgt_dem_lpf = self.hgt_dem_rate_ltd * coef + (1 - coef) * self.hgt_dem_lpf
        self.hgt_dem = self.hgt_dem_lpf
        # energies
        spe_dem, ske_dem = self.hgt_dem * G, 0.5 * self.tas_dem_adj**2
        ske_dot_dem = tas * (tas_rate_dem - self.tas_rate_dem_lpf)
        spe_est, ske_est = height * G, 0.5 * tas * tas
        spe_dot, ske_dot = climb_rate * G, tas * (vel_dot - self.vel_dot_lpf)
        # throttle
        spe_err_max = max(ske_est - 0.5 * p.airspeed_min_m_s**2, 0.0)
        spe_err_min = min(ske_est - 0.5 * p.airspeed_max_m_s**2, 0.0)
        spe_dot_dem = (spe_dem - spe_est) / tc
        ste_err = min(max(spe_dem - spe_est, spe_err_min), spe_err_max) + ske_dem - ske_est
        ste_dot_dem = min(max(spe_dot_dem + ske_dot_dem, ste_dot_min), ste_dot_max)
        ste_dot_err = ste_dot_dem - spe_dot - ske_dot
        fc = 2.0 * dt
        ste_dot_err = fc * ste_dot_err + (1 - fc) * self.ste_dot_err_last
        self.ste_dot_err_last = ste_dot_err
        k_thr2ste = ste_dot_max - ste_dot_min  # THR range 0..1
        k_ste2thr = 1.0 / (tc * k_thr2ste)
        cos_phi = math.cos(roll_rad)
        ste_dot_dem += p.tecs_rll2thr * (1.0 / min(max(cos_phi * cos_phi, 0.1), 1.0) - 1.0)
        ff = self.nom_thr + ste_dot_dem / k_thr2ste
        thr = (ste_err + ste_dot_err * p.tecs_thr_damp) * k_ste2thr + ff
        integ_max = min(max(1.0 - thr + 0.1, -0.5), 0.5)
        integ_min = min(max(0.0 - thr - 0.1, -0.5), 0.5)
        self.integ_thr = min(max(self.integ_thr + ste_err * p.tecs_integ_gain * dt * k_ste2thr, integ_min), integ_max)
        thr += self.integ_thr
        self.thr_clip = 1 if thr > 1.0 else -1 if thr < 0.0 else 0
        self.throttle = min(max(thr, 0.0), 1.0)
        # pitch
        ske_w = min(max(p.tecs_spdweight, 0.0), 2.0)
        spe_w = min(2.0 - ske_w, 1.0)
        ske_w = min(ske_w, 1.0)
        seb_err = (spe_dem * spe_w - ske_dem * ske_w) - (spe_est * spe_w - ske_est * ske_w)
        seb_dot_dem = self.hgt_rate_dem * G * spe_w + seb_err / tc
        seb_dot_dem = min(max(seb_dot_dem, -p.tecs_sink_max_m_s * G), p.tecs_clmb_max_m_s * G)
        seb_dot_err = seb_dot_dem - (spe_dot * spe_w - ske_dot * ske_w)
        total = seb_dot_dem + seb_dot_err * p.tecs_ptch_damp
        gain_inv = max(tas, 1.0) * G
        i_min = gain_inv * (self.pitch_min - math.radians(5)) - total
        i_max = gain_inv * (self.pitch_max + math.radians(5)) - total
        delta = min(max(seb_dot_err * p.tecs_integ_gain * dt, -0.1 * (i_max - i_min)), 0.1 * (i_max - i_min))
        unc = (total + self.integ_seb + delta + self.integ_ke) / gain_inv
        if (unc > self.pitch_max and delta > 0) or (unc < self.pitch_min and delta < 0):
            c = 1.0 - dt / (dt + tc)
            self.integ_seb *= c
            self.integ_ke *= c
        else:
            self.integ_seb += delta
            self.integ_ke += (ske_est - ske_dem) * ske_w * dt / tc
        self.integ_seb = min(max(self.integ_seb, i_min), i_max)
        ke_lim = 0.25 * (self.pitch_max - self.pitch_min) * gain_inv
        self.integ_ke = min(max(self.integ_ke, -ke_lim), ke_lim)
        self.pitch_dem_unc = (total + self.integ_seb + self.integ_ke) / gain_inv
        self.pitch_dem = min(max(self.pitch_dem_unc, self.pitch_min), self.pitch_max)
        return self.pitch_dem, self.throttle


class _L1:
    """ArduPlane's AP_L1_Control::update_waypoint (NE frame, x north, y east): lateral acceleration demand."""

    def __init__(self, p: ArduPlaneParams):
        self.p = p
        self.xtrack_i = 0.0
        self.l1_dist = 0.0
        self.last_nu = 0.0

    def update(self, prev_ne: np.ndarray, next_ne: np.ndarray, pos_ne: np.ndarray, gs_ne: np.ndarray,
               yaw_rad: float, dt: float) -> float:
        p = self.p
        k_l1 = 4.0 * p.navl1_damping**2
        gs = max(float(np.hypot(*gs_ne)), 0.1)
        if float(np.hypot(*gs_ne)) < 0.1:
            gs_ne = np.array([math.cos(yaw_rad), math.sin(yaw_rad)]) * 0.1
        self.l1_dist = max(0.3183099 * p.navl1_damping * p.navl1_period_s * gs, 0.0)
        ab = next_ne - prev_ne
        ab_len = float(np.hypot(*ab))
        if ab_len < 1e-6:
            ab = next_ne - pos_ne
            if float(np.hypot(*ab)) < 1e-6:
                ab = np.array([math.cos(yaw_rad), math.sin(yaw_rad)])
        ab = ab / float(np.hypot(*ab))
        a_air = pos_ne - prev_ne
        xtrack = a_air[0] * ab[1] - a_air[1] * ab[0]
        wp_a_dist = float(np.hypot(*a_air))
        along = float(np.dot(a_air, ab))
        cross = lambda u, v: u[0] * v[1] - u[1] * v[0]  # noqa: E731
        if wp_a_dist > self.l1_dist and along / max(wp_a_dist, 1.0) < -0.7071:
            u = -a_air / max(wp_a_dist, 1e-9)
            nu = math.atan2(cross(gs_ne, u), float(np.dot(gs_ne, u)))
        elif along > ab_len + gs * 3.0:
            b_air = pos_ne - next_ne
            u = -b_air / max(float(np.hypot(*b_air)), 1e-9)
            nu = math.atan2(cross(gs_ne, u), float(np.dot(gs_ne, u)))
        else:
            nu2 = math.atan2(cross(gs_ne, ab), float(np.dot(gs_ne, ab)))
            sine_nu1 = min(max(xtrack / max(self.l1_dist, 0.1), -0.7071), 0.7071)
            nu1 = math.asin(sine_nu1)
            if p.navl1_xtrack_i <= 0:
                self.xtrack_i = 0.0
            elif abs(nu1) < math.radians(5):
                self.xtrack_i = min(max(self.xtrack_i + nu1 * p.navl1_xtrack_i * dt, -0.1), 0.1)
            nu = nu1 + self.xtrack_i + nu2
        # prevent_indecision: keep turning the same way when the target is nearly behind
        if abs(nu) > math.radians(170) and abs(self.last_nu) > math.radians(150) and \
                abs(_wrap_pi(nu - self.last_nu)) > math.radians(120) and nu * self.last_nu < 0:
            nu = self.last_nu
        self.last_nu = nu
        nu = min(max(nu, -1.5708), 1.5708)
        return k_l1 * gs * gs / max(self.l1_dist, 0.1) * math.sin(nu)

    def turn_distance(self, wp_radius_m: float, turn_angle_deg: float) -> float:
        d90 = min(wp_radius_m, self.l1_dist)
        a = abs(turn_angle_deg)
        return d90 if a >= 90 else d90 * a / 90.0


def _past_finish_line(pos: np.ndarray, a: np.ndarray, b: np.ndarray) -> bool:
    """Location::past_interval_finish_line: beyond the line through b perpendicular to a→b (horizontal)."""
    ab = b[:2] - a[:2]
    if float(np.dot(ab, ab)) < 1e-12:
        return True
    return float(np.dot(pos[:2] - b[:2], ab)) >= 0.0


def _bearing(a: np.ndarray, b: np.ndarray) -> float:
    """Bearing a→b in degrees from north (ENU input)."""
    return math.degrees(math.atan2(b[0] - a[0], b[1] - a[1]))


# ------------------------------------------------------------------------------------------- flight


def fly_mission(scenario: Scenario, mission: mi.Mission,
                params: Iterable[tuple[str, float]] | Mapping[str, float] | None = None, *,
                wind_m_s: float = 0.0, wind_from_deg: float = 0.0, turbulence: str = "none", seed: int = 0,
                max_time_s: float | None = None) -> FlightLog:
    """Fly ``mission`` from the scenario's start state and return the flown track.

    ``params``: ArduPlane parameters (``NAME, value`` pairs); default ``mission.params``; names not given
    keep ArduPlane's defaults (``ArduPlaneParams``).  ``wind_m_s`` blows *from* ``wind_from_deg``
    (degrees clockwise from north); the start velocity is the ground velocity, so the aircraft is trimmed
    at the airspeed ``v_start - wind``.  ``turbulence``: none, light, moderate or severe (seeded Dryden).
    Raises ``EnvelopeError`` when the start state cannot be trimmed, ``InputError`` for a bad mission/option.
    """
    from mavplan.core.geodesy import enu_to_geodetic, geodetic_to_enu

    if turbulence not in TURBULENCE_W20_M_S:
        raise InputError(f"turbulence must be one of {', '.join(TURBULENCE_W20_M_S)}, got {turbulence!r}")
    if not (math.isfinite(wind_m_s) and 0.0 <= wind_m_s <= 30.0):
        raise InputError(f"wind (--wind) must be within 0–30 m/s, got {wind_m_s}")
    if not math.isfinite(wind_from_deg):
        raise InputError(f"wind direction (--wind-dir-deg) must be finite, got {wind_from_deg}")
    if max_time_s is not None and not (math.isfinite(max_time_s) and max_time_s > 0):
        raise InputError(f"max_time_s must be > 0, got {max_time_s}")
    p = params_from(mission.params if params is None else params)
    navs, leading_speeds = _route(scenario, mission)
    k0, k_end = _start_and_end(scenario, navs)

    start = np.asarray(scenario.start_pos_m, float)
    v_start = np.asarray(scenario.start_vel_m_s, float)
    wfrom = math.radians(wind_from_deg)
    wind = np.array([-wind_m_s * math.sin(wfrom), -wind_m_s * math.cos(wfrom), 0.0])  # ENU, where it blows to
    v_air = v_start - wind
    vtas = float(np.linalg.norm(v_air))
    gamma = math.degrees(math.atan2(v_air[2], float(np.hypot(v_air[0], v_air[1]))))
    heading = math.degrees(math.atan2(v_air[0], v_air[1])) % 360.0
    lat0, lon0, alt0 = enu_to_geodetic(scenario.origin, start[None, :])[0]
    dt = 1.0 / SIM_HZ
    if max_time_s is None:
        max_time_s = 3.0 * scenario.planner.horizon_s + 30.0
    gusts = dryden_gusts(turbulence, seed, vtas, max(start[2], scenario.goal_pos_m[2]), max_time_s, dt)
    t_wall0 = time.perf_counter()  # the real-time factor counts the model, the trim and the flight
    fdm = load_model()
    try:
        tr = trim(fdm, vtas, gamma, heading, alt0, lat0, lon0, scenario.origin.alt_amsl_m)
    except EnvelopeError as exc:
        climb = ""
        if gamma > 0 and vtas > STALL_SPEED_M_S:
            limit = max_climb_angle_deg(vtas)
            if math.isfinite(limit):
                climb = f"; its steepest climb at that airspeed is {limit:.0f}°"
        raise EnvelopeError(f"{scenario.source}: start velocity {np.round(v_start, 2).tolist()} m/s is outside the "
                            f"flight envelope: {exc}{climb}") from None
    if wind_m_s > 0:
        # Trim and run_ic reset the wind (and ic/vw-* does not hold): restart at the trimmed attitude with
        # the scenario's *ground* velocity, then put the wind in; the air velocity is then the trimmed one.
        fdm["ic/theta-deg"] = tr.theta_deg
        fdm["ic/psi-true-deg"] = heading
        fdm["ic/phi-deg"] = 0.0
        fdm["ic/vn-fps"] = v_start[1] / FT
        fdm["ic/ve-fps"] = v_start[0] / FT
        fdm["ic/vd-fps"] = -v_start[2] / FT
        fdm.run_ic()
        fdm["atmosphere/wind-north-fps"] = wind[1] / FT
        fdm["atmosphere/wind-east-fps"] = wind[0] / FT
        fdm["atmosphere/wind-down-fps"] = 0.0
        fdm["fcs/throttle-cmd-norm"] = tr.throttle
        fdm["fcs/pitch-trim-cmd-norm"] = tr.pitch_trim

    n_max = int(max_time_s * SIM_HZ) + 1

    # local linearisation of geodetic → NE for the controller (cm-accurate over a few km); the log uses pymap3d
    a_wgs, e2 = 6378137.0, 6.69437999014e-3
    s_lat = math.sin(math.radians(lat0))
    r_n = a_wgs * (1 - e2) / (1 - e2 * s_lat * s_lat) ** 1.5
    r_e = a_wgs / math.sqrt(1 - e2 * s_lat * s_lat) * math.cos(math.radians(lat0))

    def read_pos() -> np.ndarray:
        return np.array([start[0] + math.radians(fdm["position/long-gc-deg"] - lon0) * r_e,
                         start[1] + math.radians(fdm["position/lat-geod-deg"] - lat0) * r_n,
                         start[2] + (fdm["position/h-sl-ft"] * FT - alt0)])

    tecs = _Tecs(p, start[2], vtas, math.radians(tr.theta_deg), tr.throttle)
    l1 = _L1(p)
    speed_dem = p.airspeed_cruise_m_s
    for s in leading_speeds:
        speed_dem = s
    for k in range(k0):
        for s in navs[k].speeds_m_s:
            speed_dem = s
    for s in navs[k0].speeds_m_s:
        speed_dem = s

    k = k0
    prev_wp = start.copy()
    hgt_offset = 0.0

    def setup_leg(pos: np.ndarray) -> tuple[float, float]:
        """set_next_WP + setup_glide_slope: the altitude offset and the next turn angle."""
        nonlocal prev_wp
        nxt = navs[k].pos_m
        if _past_finish_line(pos, prev_wp, nxt) and k != k0:
            prev_wp = pos.copy()
        offset = nxt[2] - prev_wp[2]
        if not (nxt[2] > pos[2] and abs(offset) >= p.glide_slope_min_m > 0):
            offset = 0.0
        if k + 1 < len(navs) and navs[k + 1].command == mi.CMD_NAV_WAYPOINT:
            turn = _wrap_pi(math.radians(_bearing(nxt, navs[k + 1].pos_m) - _bearing(prev_wp, nxt)))
            turn_deg = abs(math.degrees(turn))
        else:
            turn_deg = 90.0
        return offset, turn_deg

    hgt_offset, turn_deg = setup_leg(start)
    # the controller state
    roll_dem = 0.0
    i_pitch = 0.0
    i_roll = 0.0
    pitch_dem = math.radians(tr.theta_deg)
    throttle = tr.throttle
    hgt_target = start[2]
    tas_prev = vtas
    vel_dot = 0.0
    end_reason = "timeout"
    cols = np.zeros((n_max, 13))
    m = 0
    nav_every, tecs_every = SIM_HZ // NAV_HZ, SIM_HZ // TECS_HZ
    for step in range(n_max):
        pos = read_pos()
        vn, ve, vd = fdm["velocities/v-north-fps"] * FT, fdm["velocities/v-east-fps"] * FT, \
            fdm["velocities/v-down-fps"] * FT
        # (right after run_ic JSBSim still reports the airspeed without the wind it was just given)
        tas = fdm["velocities/vt-fps"] * FT if step else vtas
        phi, theta, psi = fdm["attitude/phi-rad"], fdm["attitude/theta-rad"], fdm["attitude/psi-rad"]
        pr, qr = fdm["velocities/p-rad_sec"], fdm["velocities/q-rad_sec"]
        if not all(map(math.isfinite, (pos[0], pos[1], pos[2], tas, phi, theta))) or pos[2] < -50.0:
            end_reason = "diverged" if pos[2] >= -50.0 else "crashed"
            break
        cols[m] = (step * dt, pos[0], pos[1], pos[2], ve, vn, -vd, tas, phi, theta, throttle, tecs.hgt_dem,
                   navs[k].seq)
        m += 1
        if step % nav_every == 0:
            # waypoint switching (Plane::verify_nav_wp)
            nxt = navs[k].pos_m
            dist = float(np.hypot(*(nxt[:2] - pos[:2])))
            accept = navs[k].accept_m if navs[k].accept_m > 0 else l1.turn_distance(p.wp_radius_m, turn_deg)
            if navs[k].command == mi.CMD_NAV_LOITER_UNLIM:
                accept = 0.0
            if dist <= accept or _past_finish_line(pos, prev_wp, nxt):
                if k >= k_end:
                    end_reason = "goal"
                    break
                prev_wp = nxt.copy()
                k += 1
                for s in navs[k].speeds_m_s:
                    speed_dem = s
                hgt_offset, turn_deg = setup_leg(pos)
                nxt = navs[k].pos_m
            # altitude target: set_target_altitude_proportion + constrain_target_altitude_location
            ab = nxt[:2] - prev_wp[:2]
            ab2 = float(np.dot(ab, ab))
            prop = float(np.clip(np.dot(pos[:2] - prev_wp[:2], ab) / ab2, 0.0, 1.0)) if ab2 > 1e-9 else 1.0
            hgt_target = nxt[2] - hgt_offset * (1.0 - prop)
            lo_h, hi_h = min(prev_wp[2], nxt[2]), max(prev_wp[2], nxt[2])
            if hgt_offset != 0.0:
                hgt_target = min(max(hgt_target, lo_h), hi_h)
            # L1 → bank demand
            lat_acc = l1.update(prev_wp[[1, 0]], nxt[[1, 0]], pos[[1, 0]], np.array([vn, ve]), psi, 1.0 / NAV_HZ)
            roll_dem = math.cos(theta) * math.atan(lat_acc / G)
            lim = math.radians(p.roll_limit_deg)
            roll_dem = min(max(roll_dem, -lim), lim)
        if step % tecs_every == 0:
            vel_dot = (tas - tas_prev) * TECS_HZ
            tas_prev = tas
            pitch_dem, throttle = tecs.update(hgt_target, speed_dem, pos[2], -vd, tas, vel_dot, phi)
            pitch_dem = min(max(pitch_dem, math.radians(p.pitch_min_deg)), math.radians(p.pitch_max_deg))
        # attitude loops (this model's own), gains scaled with dynamic pressure
        v_s = max(tas, 8.0)
        scale = (17.0 / v_s) ** 2
        p_dem = min(max((roll_dem - phi) / 0.4, -2.0), 2.0)
        i_roll = min(max(i_roll + 0.05 * (roll_dem - phi) * dt, -0.03), 0.03)
        aileron = (p_dem * (2.0 / (2.0 * v_s)) * 0.26 / 0.08 + scale * 0.08 * (p_dem - pr) + i_roll) / 0.436
        q_turn = G / v_s * math.sin(phi) * math.tan(phi) if abs(phi) < 1.3 else 0.0
        e_th = pitch_dem - theta
        i_pitch = min(max(i_pitch + 0.8 * e_th * dt, -0.3), 0.3)
        elevator = scale * (-1.2 * e_th - i_pitch + 0.12 * (qr - q_turn)) / 0.436
        fdm["fcs/aileron-cmd-norm"] = min(max(aileron, -1.0), 1.0)
        fdm["fcs/elevator-cmd-norm"] = min(max(elevator, -1.0), 1.0)
        fdm["fcs/throttle-cmd-norm"] = throttle
        if turbulence != "none":
            g_u, g_v, g_w = gusts[step]
            ch, sh = math.cos(psi), math.sin(psi)
            fdm["atmosphere/wind-north-fps"] = (wind[1] + g_u * ch - g_v * sh) / FT
            fdm["atmosphere/wind-east-fps"] = (wind[0] + g_u * sh + g_v * ch) / FT
            fdm["atmosphere/wind-down-fps"] = g_w / FT
        fdm.run()
    wall = time.perf_counter() - t_wall0
    c = cols[:m]
    if m < 2:
        raise EnvelopeError(f"{scenario.source}: the flight diverged at once from the trimmed start")
    # exact ENU from JSBSim's geodetic track would need its lat/lon; the linearisation above is within
    # ~1 cm over the paper's 300 m, far below the figures reported.  Re-anchor through pymap3d at the start.
    check = geodetic_to_enu(scenario.origin, np.array([lat0]), np.array([lon0]), np.array([alt0]))[0]
    pos_m = c[:, 1:4] - start + check
    return FlightLog(t_s=c[:, 0].copy(), pos_m=pos_m, vel_m_s=c[:, 4:7].copy(), airspeed_m_s=c[:, 7].copy(),
                     roll_rad=c[:, 8].copy(), pitch_rad=c[:, 9].copy(), throttle=c[:, 10].copy(),
                     height_demand_m=c[:, 11].copy(), target_seq=c[:, 12].astype(int), end_reason=end_reason,
                     wall_time_s=wall, params=p, wind_m_s=(float(wind[0]), float(wind[1]), 0.0),
                     turbulence=turbulence, seed=int(seed),
                     trim={"airspeed_m_s": tr.airspeed_m_s, "gamma_deg": tr.gamma_deg, "alpha_deg": tr.alpha_deg,
                           "throttle": tr.throttle})
