"""The ArduPlane parameters a mission needs, derived from the plan (the ``.parm`` file's values).

Names are ArduPlane 4.5/4.6's (checked against ArduPilot's parameter sources: Plane ``Parameters.cpp``,
``AP_TECS.cpp``, ``AP_L1_Control.cpp``, ``AC_Fence.cpp``).  ``param_notes`` gives the reason for every value
outside ArduPilot's documented range, for the ``.parm`` comment.
"""

from __future__ import annotations

import math

import numpy as np

from mavplan.core.aircraft import G_M_S2
from mavplan.core.scenario import Scenario
from mavplan.mission.options import EndBehaviour
from mavplan.mission.turns import (ROLL_OVERSHOOT_DEG, TURN_EFFICIENCY, TURN_EFFICIENCY_MIN, VERDICT_ACC_TOLERANCE,
                                   a_xy_max_m_s2, axis_roll_deg, envelope_roll_limit_deg)
from mavplan.mission.waypoints import Selection

L1_DAMPING = 0.75
"""ArduPlane's default NAVL1_DAMPING, which the NAVL1_PERIOD rule assumes (and leaves unchanged)."""
PITCH_HEADROOM_DEG = 7.0
"""TECS_PITCH_MAX above the steepest planned flight-path angle (``ardupilot_params``)."""
HDEM_TCONST_DOC_MIN_S = 1.0
"""The lower end of TECS_HDEM_TCONST's documented range (AP_TECS.cpp: 1.0–5.0 s)."""
HDEM_TCONST_MIN_S = 0.5
"""The smallest TECS_HDEM_TCONST written: below the documented range on purpose (``param_notes``)."""
ENVELOPE_PITCH_HEADROOM_DEG = 5.0
"""PTCH_LIM_MAX_DEG / PTCH_LIM_MIN_DEG beyond the envelope's steepest flight-path angles (the angle of attack,
TECS_PITCH_MAX's own headroom, and room to catch up)."""
TECS_VERT_ACC_RANGE_M_S2 = (1.0, 10.0)
"""TECS_VERT_ACC's documented range (AP_TECS.cpp)."""
ENVELOPE_TECS_TIME_CONST_S = 3.0
"""TECS_TIME_CONST of a mission held to an envelope: the lower end of its documented 3-10 s (AP_TECS.cpp).  A climb
TECS fell behind ends in an overshoot the idle glide (~0.3-0.5 m/s at the slow end) bleeds off slowly: paper-2-fw
reached its goal 2.06 m high at the default 5 s, 1.2-1.6 m at 3-4 s (``bench/flyable_flight.py``)."""


def _round_up(x: float, step: float) -> float:
    return math.ceil(x / step - 1e-9) * step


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

def ardupilot_params(scenario: Scenario, sel: Selection, wp_radius_m: int, loiter_radius_m: float | None,
                     end: EndBehaviour) -> tuple[tuple[str, float], ...]:
    """ArduPlane parameters the mission needs, derived from the plan (names of ArduPlane 4.5 and later).

    Fitted to ArduPlane 4.5/4.6 (AIRSPEED_CRUISE and RTL_ALTITUDE are the 4.5 names of TRIM_ARSPD_CM and
    ALT_HOLD_RTL).  In SITL on paper scenario 2 ArduPlane's defaults (AIRSPEED_CRUISE 22, WP_RADIUS 50,
    NAVL1_PERIOD 15, TECS_HDEM_TCONST 3) flew 4.3 m inside a real box; AIRSPEED_CRUISE = the mean planned
    speed, WP_RADIUS 5, NAVL1_PERIOD 6, TECS_HDEM_TCONST 0.5, TECS_SPDWEIGHT 0.5 stayed 2.3 m clear.
    The rules below reproduce those values for 1 s waypoint spacing and scale them with the plan:

    * AIRSPEED_CRUISE: mean planned speed (TECS holds it; the plan has no wind); with an envelope at most the
      speed of the plan's tightest turn at ROLL_LIMIT_DEG (``Selection.cruise_m_s``).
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
    cruise = sel.cruise_m_s
    leg_t = float(np.median(np.diff(t[sel.index])))
    climb = max(float(np.max(vel[:, 2])), 0.0)
    sink = max(float(-np.min(vel[:, 2])), 0.0)
    steep = max(climb, sink, 1e-6)
    margin = scenario.planner.safety_margin_m
    tconst = min(max(0.25 * margin / steep, HDEM_TCONST_MIN_S), 3.0)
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
    if scenario.vehicle.has_envelope:
        params = _held_to_envelope(scenario, params, speed)
    if loiter_radius_m is not None:
        params.append(("WP_LOITER_RAD", float(round(abs(loiter_radius_m)))))
    if end == "rtl":
        params.append(("RTL_ALTITUDE", -1.0))
    return tuple(params)


def _held_to_envelope(scenario: Scenario, params: list[tuple[str, float]], speed_m_s: np.ndarray
                      ) -> list[tuple[str, float]]:
    """The parameters that hold ArduPlane to the envelope the plan assumed (``[vehicle]`` envelope keys, a_max).

    Replaces the plan-scaled AIRSPEED_MAX / TECS_CLMB_MAX / TECS_SINK_MAX and adds AIRSPEED_MIN,
    STALL_PREVENTION, ROLL_LIMIT_DEG, TECS_VERT_ACC, TECS_TIME_CONST and the pitch limits; ``param_notes`` gives each
    rule.  With a speed-dependent sink limit TECS_SINK_MAX is its top (at airspeed_max) and PTCH_LIM_MIN_DEG follows
    its steepest descent angle.  TECS_SINK_MIN (ArduPlane's idle sink at cruise) is left at ArduPlane's 2.0 m/s:
    mpuav's glide at 17 m/s sinks 1.87, and its decel_max_m_s2 is derived from 2.0 (``mavplan.core.aircraft``,
    ``mavplan.mission.flyability``); lower, TECS would brake the airspeed demand below it at 22 m/s.
    """
    v = scenario.vehicle
    p = dict(params)
    roll_deg = envelope_roll_limit_deg(scenario)
    # STALL_PREVENTION caps the bank at acos((AIRSPEED_MIN / V)^2): ROLL_LIMIT_DEG must stay allowed at the
    # slowest planned speed, so AIRSPEED_MIN <= V_lo * sqrt(cos(ROLL_LIMIT_DEG))
    # the slowest planned speed: the envelope's airspeed_min, which the plan keeps to (else the 1st percentile
    # of the pieces' speeds: the piece into the exact goal can be short)
    v_lo = v.airspeed_min_m_s if v.airspeed_min_m_s is not None else float(np.percentile(speed_m_s, 1.0))
    # whole m/s, rounded down: ArduPlane 4.6 stores AIRSPEED_MIN as an AP_Int16 (11.5 reads back 11, seen in SITL)
    as_min = float(max(math.floor(v_lo * math.sqrt(math.cos(math.radians(roll_deg))) + 1e-9), 5))
    p["AIRSPEED_MIN"] = as_min
    p["STALL_PREVENTION"] = 1.0
    if v.airspeed_max_m_s is not None:
        p["AIRSPEED_MAX"] = float(max(math.floor(v.airspeed_max_m_s), math.ceil(p["AIRSPEED_CRUISE"])))
    p["AIRSPEED_CRUISE"] = min(max(p["AIRSPEED_CRUISE"], as_min), p["AIRSPEED_MAX"])
    p["ROLL_LIMIT_DEG"] = roll_deg
    if v.climb_rate_max_m_s is not None:
        p["TECS_CLMB_MAX"] = math.floor(v.climb_rate_max_m_s * 10) / 10
    if v.sink_rate_max_m_s is not None:
        p["TECS_SINK_MAX"] = math.floor(v.sink_rate_max_m_s * 10) / 10
    lo, hi = TECS_VERT_ACC_RANGE_M_S2
    p["TECS_VERT_ACC"] = min(max(math.floor(float(v.a_max_m_s2[2]) * 10) / 10, lo), hi)
    p["TECS_TIME_CONST"] = ENVELOPE_TECS_TIME_CONST_S
    v_slow = v.airspeed_min_m_s if v.airspeed_min_m_s is not None else as_min
    climb_deg = math.degrees(math.atan2(p["TECS_CLMB_MAX"], v_slow))
    sink_deg = math.degrees(math.atan2(p["TECS_SINK_MAX"], v_slow))
    if v.sink_rate_at_airspeed_min_m_s is not None and v.airspeed_max_m_s is not None:
        # a speed-dependent sink limit: its steepest descent s(V)/V is at one end of the band (a line over V)
        sink_deg = math.degrees(max(math.atan2(v.sink_limit_m_s(s), s) for s in (v_slow, v.airspeed_max_m_s)))
    p["PTCH_LIM_MAX_DEG"] = float(max(math.ceil(climb_deg + ENVELOPE_PITCH_HEADROOM_DEG), p["TECS_PITCH_MAX"]))
    p["PTCH_LIM_MIN_DEG"] = -float(math.ceil(sink_deg + ENVELOPE_PITCH_HEADROOM_DEG))
    return list(p.items())


def param_notes(params: tuple[tuple[str, float], ...], scenario: Scenario | None = None) -> tuple[str, ...]:
    """One line per parameter whose value lies outside ArduPilot's documented range, saying why; with
    ``scenario`` (one with an envelope), also one line per limit held to the envelope, saying how it was derived."""
    notes = list(_envelope_notes(dict(params), scenario)) if scenario is not None else []
    value = dict(params).get("TECS_HDEM_TCONST")
    if value is not None and value < HDEM_TCONST_DOC_MIN_S:
        notes.append(f"TECS_HDEM_TCONST {value:g} is below ArduPilot's documented 1.0-5.0 s on purpose: the height "
                     f"demand filter lags a climb by rate x time constant, and with the default 3 s ArduPlane SITL ran "
                     f"~5 m low into a box on paper-2; 0.5 s flew clear (docs/mission.md)")
    return tuple(notes)


def _envelope_notes(p: dict[str, float], scenario: Scenario) -> tuple[str, ...]:
    """How each envelope-held parameter in ``p`` was derived (for the ``.parm``'s comment lines)."""
    v = scenario.vehicle
    if not v.has_envelope or "ROLL_LIMIT_DEG" not in p:
        return ()
    a_xy = a_xy_max_m_s2(scenario)
    ax, ay, az = v.a_max_m_s2
    env = lambda x, unit: "-" if x is None else f"{x:g} {unit}"  # noqa: E731
    rules = {
        "AIRSPEED_MIN": f"the slowest the plan flies (envelope airspeed_min {env(v.airspeed_min_m_s, 'm/s')}) x "
                        "sqrt(cos ROLL_LIMIT_DEG), whole m/s down (an integer parameter): with STALL_PREVENTION ArduPlane caps the bank at "
                        "acos((AIRSPEED_MIN/V)^2) (never below 25 deg), so the limit bank stays allowed",
        "STALL_PREVENTION": "the bank limit of AIRSPEED_MIN above holds, as the flight emulation assumes",
        "AIRSPEED_MAX": f"the envelope's airspeed_max {env(v.airspeed_max_m_s, 'm/s')} (at least AIRSPEED_CRUISE)",
        "AIRSPEED_CRUISE": "the mean planned speed, at most the speed at which the plan's tightest turn is flown "
                           f"at ROLL_LIMIT_DEG by the least efficient airframe measured (sqrt({TURN_EFFICIENCY_MIN:g} g "
                           "tan(ROLL_LIMIT_DEG) / curvature), at least airspeed_min; ArduPlane flies one airspeed), "
                           "within AIRSPEED_MIN..AIRSPEED_MAX",
        "ROLL_LIMIT_DEG": f"min(bank_max {env(v.bank_max_deg, 'deg')}, atan(|a_max_xy| {a_xy:.2f} m/s^2 / g) = "
                          f"{math.degrees(math.atan(a_xy / G_M_S2)):.1f} deg, the bank whose turn along an axis flies "
                          f"at most {VERDICT_ACC_TOLERANCE:g} x min(a_max_x, a_max_y) = "
                          f"{axis_roll_deg(scenario):.1f} deg (atan(1.25 a / ({TURN_EFFICIENCY:g} g)) - "
                          f"{ROLL_OVERSHOOT_DEG:g} deg overshoot, both measured)) from a_max ({ax:g}, {ay:g}), "
                          f"whole degrees down; the plan turns at most {TURN_EFFICIENCY_MIN:g} g tan(ROLL_LIMIT_DEG) "
                          "(what the least efficient airframe measured, ArduPlane SITL's plane, holds there)",
        "TECS_CLMB_MAX": f"the envelope's climb_rate_max {env(v.climb_rate_max_m_s, 'm/s')}",
        "TECS_SINK_MAX": f"the envelope's sink_rate_max {env(v.sink_rate_max_m_s, 'm/s')}" + (
            "" if v.sink_rate_at_airspeed_min_m_s is None else
            f" (the top of its sink line from {v.sink_rate_at_airspeed_min_m_s:g} m/s at airspeed_min: no plan "
            "sinks faster, and slower speeds cannot sink that fast at idle anyway)"),
        "TECS_VERT_ACC": f"a_max_z {az:g} m/s^2, within the documented 1-10 m/s^2 (TECS limits the pitch demand's "
                         "rate to TECS_VERT_ACC / TAS)",
        "TECS_TIME_CONST": "the lower end of the documented 3-10 s (default 5): the height error after a climb "
                           "TECS fell behind is corrected before the goal (paper-2-fw: 2.06 m high at 5 s, "
                           "1.2 m at 3 s)",
        "PTCH_LIM_MAX_DEG": f"atan(TECS_CLMB_MAX / airspeed_min) + {ENVELOPE_PITCH_HEADROOM_DEG:g} deg, at least "
                            "TECS_PITCH_MAX",
        "PTCH_LIM_MIN_DEG": (f"-(atan(TECS_SINK_MAX / airspeed_min) + {ENVELOPE_PITCH_HEADROOM_DEG:g} deg)"
                             if v.sink_rate_at_airspeed_min_m_s is None else
                             f"-(the steepest descent of the sink line, max(atan(s(V) / V)) at airspeed_min and "
                             f"airspeed_max, + {ENVELOPE_PITCH_HEADROOM_DEG:g} deg)"),
    }
    return tuple(f"{name} {p[name]:g}: {rule}" for name, rule in rules.items() if name in p)
