"""Fly a ``Mission`` in JSBSim the way ArduPlane flies it, and return the flown track as a ``FlightLog``.

The aircraft is mavplan's own small electric fixed-wing model ``mpuav`` (``mavplan.flight.jsbsim_model``;
files in ``sim/aircraft/``, described in ``sim/README.md``).  It starts airborne, trimmed at the scenario's
start position and velocity (``EnvelopeError`` when no trim exists there), and flies the mission *items*
(``mavplan.flight.route``) with an emulation of the ArduPlane loops that decide the flown path, driven by
the mission's parameters (``mavplan.flight.params``):

* mission sequencing (ArduPlane ``commands_logic.cpp``: ``verify_nav_wp``, ``set_next_WP``) — DO_CHANGE_SPEED,
  NAV_WAYPOINT acceptance (param2, else the L1 turn distance), the finish line through the waypoint;
* the altitude target (``altitude.cpp``: ``setup_glide_slope``, ``set_target_altitude_proportion``);
* L1 guidance (``mavplan.flight.l1``) → bank demand limited by ROLL_LIMIT_DEG and, with STALL_PREVENTION,
  by the airspeed over AIRSPEED_MIN (ArduPlane ``Attitude.cpp``: ``calc_nav_roll``, ``update_load_factor``);
* TECS (``mavplan.flight.tecs``) → pitch and throttle within TECS_PITCH_MAX/MIN and PTCH_LIM_MAX/MIN_DEG;
* attitude loops (roll, pitch) of this model's own — tuned to a 0.4–0.5 s response like ArduPlane's
  RLL2SRV_TCONST / PTCH2SRV_TCONST defaults.

Frames: JSBSim works in feet, NED and geodetic coordinates; the log is in the scenario's ENU metres
(positions through ``pymap3d``).  Wind: steady (``wind_m_s`` from ``wind_from_deg``) plus optional seeded
Dryden turbulence (``mavplan.flight.turbulence``).  Nothing is written to disk.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from mavplan.core.geodesy import enu_to_geodetic, geodetic_to_enu
from mavplan.core.scenario import Scenario
from mavplan.errors import EnvelopeError, InputError
from mavplan.flight.jsbsim_model import FT, G, SIM_HZ, STALL_SPEED_M_S, load_model, max_climb_angle_deg, trim
from mavplan.flight.l1 import L1, bearing, past_finish_line, wrap_pi
from mavplan.flight.params import ArduPlaneParams, ParamPairs, params_from
from mavplan.flight.route import route, start_and_end
from mavplan.flight.tecs import TECS_HZ, Tecs
from mavplan.flight.turbulence import TURBULENCE_LEVELS, Turbulence, dryden_gusts
from mavplan.mission import items as mi

NAV_HZ = 10
"""ArduPlane's navigation (L1, waypoint switching) rate."""
ROLL_I_MAX = 0.666 * 0.436
"""The roll loop's integrator limit: RLL_RATE_IMAX's default 0.666 of full aileron (0.436 rad) travel."""
SLOPE_MIN_HEIGHT_M = 20.0
"""Below this height above home ArduPlane climbs to the next waypoint at once (``Plane::setup_glide_slope``)."""
EndReason = Literal["goal", "timeout", "diverged", "crashed"]
"""Why a flight ended: the goal's waypoint was reached, the time ran out, the state went non-finite, or the
aircraft fell 50 m below the home's height."""


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class FlightLog:
    """The flown track, sampled at ``SIM_HZ`` (100 Hz), in the scenario's ENU metres about its origin.

    Shapes (M samples): ``t_s`` (M,), ``pos_m`` (M, 3), ``vel_m_s`` (M, 3) ground velocity,
    ``airspeed_m_s`` (M,) true airspeed, ``roll_rad`` / ``pitch_rad`` (M,), ``throttle`` (M,) in [0, 1],
    ``height_demand_m`` (M,) TECS's filtered height demand, ``target_seq`` (M,) the mission item being
    flown to.  ``end_reason``: an ``EndReason``.  The arrays are read-only.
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
    end_reason: EndReason
    wall_time_s: float
    params: ArduPlaneParams
    wind_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    turbulence: Turbulence = "none"
    seed: int = 0
    trim: dict[str, float] = field(default_factory=dict)

    @property
    def sim_time_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0]) if len(self.t_s) else 0.0

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.sim_time_s / self.wall_time_s if self.wall_time_s > 0 else math.inf


def limit_bank(roll_dem_rad: float, airspeed_m_s: float, p: ArduPlaneParams) -> tuple[float, float]:
    """The bank demand within ROLL_LIMIT_DEG and, with STALL_PREVENTION, within what the airspeed allows; and the
    load factor TECS is given (ArduPlane ``Attitude.cpp``: ``calc_nav_roll``, ``update_load_factor``).

    ArduPlane's load factor is 1/√cos(bank); the airspeed allows ``airspeed / AIRSPEED_MIN`` of it (never less
    than 25° of bank, and 25° at most below AIRSPEED_MIN).
    """
    lim = math.radians(p.roll_limit_deg)
    roll = min(max(roll_dem_rad, -lim), lim)
    load = 1.0 / math.sqrt(math.cos(math.radians(min(abs(math.degrees(roll)), 85.0))))
    if p.stall_prevention:
        max_load = airspeed_m_s / max(p.airspeed_min_m_s, 1.0)
        if max_load <= 1.0:
            cap = math.radians(25.0)
        elif max_load < load:
            cap = max(math.acos(min(1.0, (1.0 / max_load) ** 2)), math.radians(25.0))
        else:
            cap = math.inf
        roll = min(max(roll, -cap), cap)
    return roll, load


def fly_mission(scenario: Scenario, mission: mi.Mission,
                params: ParamPairs | None = None, *,
                wind_m_s: float = 0.0, wind_from_deg: float = 0.0, turbulence: Turbulence = "none", seed: int = 0,
                max_time_s: float | None = None) -> FlightLog:
    """Fly ``mission`` from the scenario's start state and return the flown track.

    ``params``: ArduPlane parameters (``NAME, value`` pairs); default ``mission.params``; names not given
    keep ArduPlane's defaults (``ArduPlaneParams``).  ``wind_m_s`` blows *from* ``wind_from_deg``
    (degrees clockwise from north); the start velocity is the ground velocity, so the aircraft is trimmed
    at the airspeed ``v_start - wind``, held within AIRSPEED_MIN..MAX (and the envelope's ``airspeed_min_m_s``)
    as the autopilot holds it: in wind the flight starts in the air-relative direction of ``v_start - wind`` at
    that airspeed, over the ground at that plus the wind.  ``turbulence``: none, light, moderate or severe
    (seeded Dryden).
    Raises ``EnvelopeError`` when the start state cannot be trimmed, ``InputError`` for a bad mission/option.
    """
    if turbulence not in TURBULENCE_LEVELS:
        raise InputError(f"turbulence must be one of {', '.join(TURBULENCE_LEVELS)}, got {turbulence!r}")
    if not (math.isfinite(wind_m_s) and 0.0 <= wind_m_s <= 30.0):
        raise InputError(f"wind (--wind) must be within 0–30 m/s, got {wind_m_s}")
    if not math.isfinite(wind_from_deg):
        raise InputError(f"wind direction (--wind-dir-deg) must be finite, got {wind_from_deg}")
    if max_time_s is not None and not (math.isfinite(max_time_s) and max_time_s > 0):
        raise InputError(f"max_time_s must be > 0, got {max_time_s}")
    p = params_from(mission.params if params is None else params)
    navs, leading_speeds = route(scenario, mission)
    k0, k_end = start_and_end(scenario, navs)

    start = np.asarray(scenario.start_pos_m, float)
    v_start = np.asarray(scenario.start_vel_m_s, float)
    wfrom = math.radians(wind_from_deg)
    wind = np.array([-wind_m_s * math.sin(wfrom), -wind_m_s * math.cos(wfrom), 0.0])  # ENU, where it blows to
    v_air = v_start - wind
    if wind_m_s > 0:
        # The scenario's start velocity is over the ground in still air.  In wind the autopilot holds its airspeed
        # within AIRSPEED_MIN..MAX, not the ground speed: a tailwind would otherwise start a 13.7 m/s start at 8.7
        # m/s airspeed, below the stall.  The aircraft keeps the start's air-relative direction at that speed.
        speed = float(np.linalg.norm(v_air))
        floor = max(p.airspeed_min_m_s, scenario.vehicle.airspeed_min_m_s or 0.0)
        held = min(max(speed, floor), max(p.airspeed_max_m_s, floor))
        if speed > 1e-6 and held != speed:
            v_air = v_air * (held / speed)
        v_start = v_air + wind   # the ground velocity the flight starts with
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
        raise EnvelopeError(f"{scenario.source}: start velocity {np.round(scenario.start_vel_m_s, 2).tolist()} m/s is "
                            f"outside the flight envelope: {exc}{climb}") from None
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
        dlon = (fdm["position/long-gc-deg"] - lon0 + 180.0) % 360.0 - 180.0   # across lon 180 too
        return np.array([start[0] + math.radians(dlon) * r_e,
                         start[1] + math.radians(fdm["position/lat-geod-deg"] - lat0) * r_n,
                         start[2] + (fdm["position/h-sl-ft"] * FT - alt0)])

    tecs = Tecs(p, start[2], vtas, math.radians(tr.theta_deg), tr.throttle)
    l1 = L1(p)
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
        if past_finish_line(pos, prev_wp, nxt) and k != k0:
            prev_wp = pos.copy()
        offset = nxt[2] - prev_wp[2]
        # Plane::setup_glide_slope (AUTO): a slope from prev_WP only above 20 m or when descending (the aircraft
        # above the next waypoint), and set_offset_altitude_location drops one under GLIDE_SLOPE_MIN
        if not ((pos[2] > SLOPE_MIN_HEIGHT_M or pos[2] > nxt[2]) and abs(offset) >= p.glide_slope_min_m > 0):
            offset = 0.0
        if k + 1 < len(navs) and navs[k + 1].command == mi.CMD_NAV_WAYPOINT:
            turn = wrap_pi(math.radians(bearing(nxt, navs[k + 1].pos_m) - bearing(prev_wp, nxt)))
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
    smoothed_tas = vtas
    load_factor = 1.0
    end_reason: EndReason = "timeout"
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
            if dist <= accept or past_finish_line(pos, prev_wp, nxt):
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
            smoothed_tas = 0.8 * smoothed_tas + 0.2 * tas
            roll_dem, load_factor = limit_bank(roll_dem, smoothed_tas, p)
        if step % tecs_every == 0:
            vel_dot = (tas - tas_prev) * TECS_HZ
            tas_prev = tas
            pitch_dem, throttle = tecs.update(hgt_target, speed_dem, pos[2], -vd, tas, vel_dot, phi, load_factor)
            pitch_dem = min(max(pitch_dem, math.radians(p.pitch_min_deg)), math.radians(p.pitch_max_deg))
        # attitude loops (this model's own), gains scaled with dynamic pressure
        v_s = max(tas, 8.0)
        scale = (17.0 / v_s) ** 2
        p_dem = min(max((roll_dem - phi) / 0.4, -2.0), 2.0)
        # the integrator works on the rate error with a large authority, as AP_RollController::_get_rate_out does
        # (RLL_RATE_IMAX 0.666 of full travel); an angle-error integrator held to ±0.03 left climbing left turns
        # 3° past ROLL_LIMIT_DEG (paper-1-fw: -19° at a 16° limit)
        i_roll = min(max(i_roll + 0.3 * (p_dem - pr) * dt, -ROLL_I_MAX), ROLL_I_MAX)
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
    return FlightLog(t_s=_frozen(c[:, 0]), pos_m=_frozen(pos_m), vel_m_s=_frozen(c[:, 4:7]),
                     airspeed_m_s=_frozen(c[:, 7]), roll_rad=_frozen(c[:, 8]), pitch_rad=_frozen(c[:, 9]),
                     throttle=_frozen(c[:, 10]), height_demand_m=_frozen(c[:, 11]),
                     target_seq=_frozen(c[:, 12].astype(int)), end_reason=end_reason,
                     wall_time_s=wall, params=p, wind_m_s=(float(wind[0]), float(wind[1]), 0.0),
                     turbulence=turbulence, seed=int(seed),
                     trim={"airspeed_m_s": tr.airspeed_m_s, "gamma_deg": tr.gamma_deg, "alpha_deg": tr.alpha_deg,
                           "throttle": tr.throttle})
