"""Flying mission items in JSBSim: guidance follows the legs, wind and TECS settings move the track."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mavplan.mission import items as mi
from mavplan.errors import EnvelopeError, InputError
from mavplan.flight.fly import fly_mission
from mavplan.flight.params import ArduPlaneParams, params_from
from mavplan.flight.turbulence import dryden_gusts
from mavplan.mission.items import home_item
from mavplan.core.geodesy import deg_to_e7, enu_to_geodetic
from mavplan.core.scenario import scenario_from_dict

pytestmark = pytest.mark.sim

ORIGIN = {"lat_deg": -35.363261, "lon_deg": 149.165230, "alt_amsl_m": 584.0}


def scenario(start=(0.0, 0.0, 40.0), vel=(0.0, 17.0, 0.0), goal=(0.0, 400.0, 40.0), boxes=()):
    return scenario_from_dict({
        "name": "synthetic", "origin": ORIGIN,
        "vehicle": {"v_max_m_s": 36.0, "a_max_m_s2": [2.0, 2.0, 2.0]},
        "start": {"pos_m": list(start), "vel_m_s": list(vel)}, "goal": {"pos_m": list(goal)},
        "planner": {"horizon_s": 30.0, "dt_s": 0.15, "safety_margin_m": 2.0},
        "obstacles": [{"min_m": list(lo), "max_m": list(hi)} for lo, hi in boxes],
    })


def mission(sc, points, speed_m_s=17.0, accept_m=5.0, params=()):
    """ArduPilot mission: home, DO_CHANGE_SPEED, a NAV_WAYPOINT per ENU point (start point first)."""
    o = sc.origin
    out = [home_item(o.lat_deg, o.lon_deg, o.alt_amsl_m),
           mi.MissionItem(seq=1, command=mi.CMD_DO_CHANGE_SPEED, frame=mi.FRAME_MISSION, param2=speed_m_s)]
    geo = enu_to_geodetic(o, np.asarray(points, float))
    for lat, lon, alt in geo:
        out.append(mi.MissionItem(seq=len(out), command=mi.CMD_NAV_WAYPOINT, param2=accept_m,
                                  x_lat_e7=deg_to_e7(lat), y_lon_e7=deg_to_e7(lon), z_alt_m=alt - o.alt_amsl_m))
    return mi.Mission(items=tuple(out), home_lat_deg=o.lat_deg, home_lon_deg=o.lon_deg,
                      home_alt_amsl_m=o.alt_amsl_m, params=tuple(params))


TUNED = (("NAVL1_PERIOD", 8.0), ("WP_RADIUS", 10.0), ("AIRSPEED_CRUISE", 17.0))


def test_straight_leg_is_tracked():
    sc = scenario()
    log = fly_mission(sc, mission(sc, [(0, 0, 40), (0, 200, 40), (0, 400, 40)], params=TUNED))
    assert log.end_reason == "goal"
    assert np.max(np.abs(log.pos_m[:, 0])) < 0.5          # cross-track (x) stays on the line x = 0
    assert np.max(np.abs(log.pos_m[:, 2] - 40.0)) < 1.0   # height held
    assert np.all(np.abs(log.airspeed_m_s - 17.0) < 1.0)  # cruise airspeed held
    assert np.linalg.norm(log.pos_m[-1] - [0, 400, 40]) < 6.0  # ended at the goal's acceptance radius
    assert np.min(np.diff(log.t_s)) == pytest.approx(0.01)   # 100 Hz samples
    assert log.real_time_factor > 1.0


def test_first_waypoint_at_the_start_is_skipped():
    sc = scenario()
    m = mission(sc, [(0, 0, 40), (0, 200, 40), (0, 400, 40)], params=TUNED)
    log = fly_mission(sc, m)
    assert log.target_seq[0] == 3  # seq 2 is the start point itself


def test_turn_is_flown_inside_the_bank_limit_and_reaches_the_new_leg():
    sc = scenario(goal=(300.0, 200.0, 40.0))
    pts = [(0, 0, 40), (0, 200, 40), (300, 200, 40)]
    log = fly_mission(sc, mission(sc, pts, params=TUNED + (("ROLL_LIMIT_DEG", 30.0),)))
    assert log.end_reason == "goal"
    assert np.degrees(np.max(np.abs(log.roll_rad))) <= 30.0 + 2.5  # the limit is on the demand
    late = log.pos_m[log.pos_m[:, 0] > 220]
    assert np.max(np.abs(late[:, 1] - 200.0)) < 1.0  # back on the second leg


def test_headwind_slows_the_ground_track_and_crosswind_moves_it():
    sc = scenario(goal=(300.0, 200.0, 40.0))
    m = mission(sc, [(0, 0, 40), (0, 200, 40), (300, 200, 40)], params=TUNED)
    calm = fly_mission(sc, m)
    head = fly_mission(sc, m, wind_m_s=5.0, wind_from_deg=0.0)   # from the north: a headwind on leg 1
    assert head.end_reason == calm.end_reason == "goal"
    assert head.sim_time_s > calm.sim_time_s + 2.0
    assert head.vel_m_s[0, 1] == pytest.approx(17.0, abs=0.1)    # it starts at the scenario's ground velocity
    assert head.airspeed_m_s[0] == pytest.approx(22.0, abs=0.2)  # ... which is 22 m/s of airspeed
    # the corner is flown differently: the tracks part by metres near the turn
    def y_at_x(log, x):
        i = int(np.argmin(np.abs(log.pos_m[:, 0] - x) + 1000 * (log.pos_m[:, 1] < 150)))
        return log.pos_m[i, 1]
    side = fly_mission(sc, m, wind_m_s=6.0, wind_from_deg=270.0)  # from the west: pushes the turn east
    assert abs(y_at_x(side, 40.0) - y_at_x(calm, 40.0)) > 1.0


def test_height_demand_filter_makes_the_climb_lag():
    """TECS_HDEM_TCONST 3 s (the default) runs low on a climb; 0.5 s follows it (the SITL finding)."""
    sc = scenario(goal=(0.0, 500.0, 60.0))
    pts = [(0, 0, 40)] + [(0, 17.0 * k, 40 + 1.0 * k) for k in range(1, 21)] + [(0, 500, 60)]
    def deficit(tconst):
        log = fly_mission(sc, mission(sc, pts, params=TUNED + (("TECS_HDEM_TCONST", tconst),)))
        mid = (log.pos_m[:, 1] > 150) & (log.pos_m[:, 1] < 300)
        planned = 40.0 + log.pos_m[mid, 1] / 17.0
        return float(np.mean(planned - log.pos_m[mid, 2]))
    slow, fast = deficit(3.0), deficit(0.5)
    assert slow > fast + 1.0
    assert slow > 1.5


def test_start_outside_the_envelope_is_an_envelope_error():
    sc = scenario(vel=(6.0, 2.0, 14.0))
    with pytest.raises(EnvelopeError, match="outside the flight envelope.*66°"):
        fly_mission(sc, mission(sc, [(0, 0, 40), (0, 200, 40)]))


def test_a_tailwind_start_flies_at_the_airspeed_the_autopilot_holds():
    """13.6 m/s over the ground with a 5 m/s tailwind is 8.6 m/s through the air, below the stall: ArduPlane holds
    AIRSPEED_MIN (12 here), so the flight starts at 12 m/s airspeed, 17 m/s over the ground, instead of failing."""
    sc = scenario(vel=(0.0, 13.6, 0.0))
    m = mission(sc, [(0, 0, 40), (0, 200, 40), (0, 400, 40)], params=TUNED + (("AIRSPEED_MIN", 12.0),))
    log = fly_mission(sc, m, wind_m_s=5.0, wind_from_deg=180.0)   # from the south: blows north, behind it
    assert log.airspeed_m_s[0] == pytest.approx(12.0, abs=0.05)
    assert float(np.min(log.airspeed_m_s)) > 9.5
    assert log.vel_m_s[0][1] == pytest.approx(17.0, abs=0.1)


@pytest.mark.slow
def test_turbulence_is_seeded():
    sc = scenario()
    m = mission(sc, [(0, 0, 40), (0, 200, 40), (0, 400, 40)], params=TUNED)
    a = fly_mission(sc, m, turbulence="moderate", seed=7)
    b = fly_mission(sc, m, turbulence="moderate", seed=7)
    c = fly_mission(sc, m, turbulence="moderate", seed=8)
    calm = fly_mission(sc, m)
    assert np.array_equal(a.pos_m, b.pos_m)
    assert not np.array_equal(a.pos_m, c.pos_m)
    assert np.std(a.airspeed_m_s) > 3 * np.std(calm.airspeed_m_s)


def test_dryden_gust_intensity():
    g = dryden_gusts("moderate", 3, 17.0, 30.0, 600.0, 0.01)
    h_ft = 30.0 / 0.3048
    sig_w = 0.1 * 15.4
    sig_u = sig_w / (0.177 + 0.000823 * h_ft) ** 0.4
    assert np.std(g[:, 2]) == pytest.approx(sig_w, rel=0.25)
    assert np.std(g[:, 0]) == pytest.approx(sig_u, rel=0.25)
    assert np.all(dryden_gusts("none", 3, 17.0, 30.0, 10.0, 0.01) == 0)


def test_params_from_names_and_units():
    p = params_from([("TRIM_ARSPD_CM", 1500), ("NAVL1_PERIOD", 6), ("SOMETHING_ELSE", 1), ("LIM_ROLL_CD", 3000)])
    assert p.airspeed_cruise_m_s == 15.0 and p.navl1_period_s == 6.0 and p.roll_limit_deg == 30.0
    assert params_from(None) == ArduPlaneParams()
    with pytest.raises(InputError, match="NAVL1_PERIOD"):
        params_from([("NAVL1_PERIOD", 0)])
    with pytest.raises(InputError, match="not finite"):
        params_from([("WP_RADIUS", math.nan)])


def test_bad_options_are_input_errors():
    sc = scenario()
    m = mission(sc, [(0, 0, 40), (0, 200, 40)])
    with pytest.raises(InputError, match="turbulence"):
        fly_mission(sc, m, turbulence="hurricane")
    with pytest.raises(InputError, match="wind"):
        fly_mission(sc, m, wind_m_s=-1.0)


def test_ardupilot_4_6_names_and_the_old_aliases_read_the_same():
    new = params_from([("PTCH_LIM_MAX_DEG", 25), ("PTCH_LIM_MIN_DEG", -20), ("ROLL_LIMIT_DEG", 35),
                       ("AIRSPEED_MIN", 12), ("AIRSPEED_MAX", 22), ("TECS_VERT_ACC", 4)])
    old = params_from([("LIM_PITCH_MAX", 2500), ("LIM_PITCH_MIN", -2000), ("LIM_ROLL_CD", 3500),
                       ("ARSPD_FBW_MIN", 12), ("ARSPD_FBW_MAX", 22), ("TECS_VERT_ACC", 4)])
    assert new == old and new.tecs_vert_acc_m_s2 == 4.0 and new.pitch_max_deg == 25.0
    assert {"PTCH_LIM_MAX_DEG", "TECS_VERT_ACC", "STALL_PREVENTION"} <= set(new.to_dict())
    assert "LIM_PITCH_MAX" not in new.to_dict()
    with pytest.raises(InputError, match="AIRSPEED_MAX .* below AIRSPEED_MIN"):
        params_from([("AIRSPEED_MIN", 20), ("AIRSPEED_MAX", 15)])


def test_stall_prevention_caps_the_bank_by_the_airspeed_over_airspeed_min():
    """Plane::update_load_factor: the bank stays within acos((AIRSPEED_MIN / V)²) (at least 25°) although
    ROLL_LIMIT_DEG is 60; TECS raises the speed demand by √load factor, so the aircraft speeds up to turn."""
    sc = scenario(goal=(150.0, 150.0, 40.0))
    pts = [(0, 0, 40), (0, 150, 40), (150, 150, 40)]
    base = TUNED + (("ROLL_LIMIT_DEG", 60.0), ("AIRSPEED_MIN", 16.0), ("AIRSPEED_MAX", 22.0))
    capped = fly_mission(sc, mission(sc, pts, params=base))
    free = fly_mission(sc, mission(sc, pts, params=base + (("STALL_PREVENTION", 0),)))

    def beyond_cap_deg(log):
        cap = np.degrees(np.arccos(np.clip((16.0 / log.airspeed_m_s) ** 2, 0.0, 1.0)))
        return float(np.max(np.degrees(np.abs(log.roll_rad)) - np.maximum(cap, 25.0)))

    assert beyond_cap_deg(capped) < 3.0          # the demand's limit; the roll loop overshoots it a little
    assert beyond_cap_deg(free) > 8.0
    assert np.max(capped.airspeed_m_s) > 18.5    # it sped up for the turn


@pytest.mark.slow
def test_tecs_climb_rate_airspeed_and_pitch_rate_limits_are_honoured():
    sc = scenario(goal=(0.0, 600.0, 80.0))
    pts = [(0, 0, 40), (0, 100, 80), (0, 600, 80)]                  # a 40 m step: TECS climbs at its limit
    slow = fly_mission(sc, mission(sc, pts, params=TUNED + (("TECS_CLMB_MAX", 2.0),)))
    fast = fly_mission(sc, mission(sc, pts, params=TUNED + (("TECS_CLMB_MAX", 5.0),)))
    assert np.max(slow.vel_m_s[:, 2]) < 2.0 * 1.25 < np.max(fast.vel_m_s[:, 2])
    # DO_CHANGE_SPEED 25 m/s, but AIRSPEED_MAX 19: the demand is held to 19
    held = fly_mission(sc, mission(sc, [(0, 0, 40), (0, 300, 40), (0, 600, 40)], speed_m_s=25.0,
                                   params=TUNED + (("AIRSPEED_MAX", 19.0),)))
    assert np.max(held.airspeed_m_s) < 19.5 and np.max(held.airspeed_m_s) > 18.0
    # TECS_VERT_ACC limits the pitch demand's rate (VERT_ACC / TAS): the pitch moves slower
    gentle = fly_mission(sc, mission(sc, pts, params=TUNED + (("TECS_VERT_ACC", 1.0),)))
    rate = lambda log: np.max(np.abs(np.diff(log.pitch_rad))) * 100.0  # noqa: E731
    assert rate(gentle) < 0.7 * rate(fast)


def test_the_flight_log_is_read_only():
    sc = scenario()
    log = fly_mission(sc, mission(sc, [(0, 0, 40), (0, 200, 40)], params=TUNED))
    with pytest.raises(ValueError):
        log.pos_m[0, 0] = 1.0
