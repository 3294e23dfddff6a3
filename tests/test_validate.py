"""Pure checks of a flown track: boxes, ground, margin used, path accelerations, goal, report."""

from __future__ import annotations

import json
import math
import pickle

import numpy as np
import pytest

from mavplan.flight.fly import FlightLog
from mavplan.flight.params import ArduPlaneParams
from mavplan.core.scenario import scenario_from_dict
from mavplan.validate import fly_and_judge, path_accelerations, validate_flight

from flight.test_flight import TUNED  # noqa: E402  (tests/ is on sys.path under pytest)
from flight.test_flight import mission as flight_mission
from flight.test_flight import scenario as flight_scenario


def scenario(boxes=(((40.0, -10.0, 0.0), (60.0, 10.0, 30.0)),), goal=(100.0, 0.0, 20.0), margin=2.0):
    return scenario_from_dict({
        "name": "unit", "origin": {"lat_deg": -35.36, "lon_deg": 149.16, "alt_amsl_m": 584.0},
        "vehicle": {"v_max_m_s": 36.0, "a_max_m_s2": [2.0, 2.0, 2.0]},
        "start": {"pos_m": [0.0, 0.0, 20.0], "vel_m_s": [17.0, 0.0, 0.0]}, "goal": {"pos_m": list(goal)},
        "planner": {"horizon_s": 20.0, "dt_s": 0.15, "safety_margin_m": margin},
        "obstacles": [{"name": f"b{i}", "min_m": list(lo), "max_m": list(hi)} for i, (lo, hi) in enumerate(boxes)],
    })


def log_of(pos, t=None, vel=None, airspeed=17.0, end="goal", turbulence="none"):
    pos = np.asarray(pos, float)
    t = np.arange(len(pos)) * 0.01 if t is None else np.asarray(t, float)
    vel = np.gradient(pos, t, axis=0) if vel is None else np.asarray(vel, float)
    m = len(t)
    return FlightLog(t_s=t, pos_m=pos, vel_m_s=vel, airspeed_m_s=np.full(m, airspeed), roll_rad=np.zeros(m),
                     pitch_rad=np.zeros(m), throttle=np.zeros(m), height_demand_m=pos[:, 2],
                     target_seq=np.zeros(m, int), end_reason=end, wall_time_s=0.01, params=ArduPlaneParams(),
                     turbulence=turbulence)


def line(a, b, n=1000):
    return np.linspace(a, b, n)


def test_track_through_a_box_fails_with_its_depth():
    r = validate_flight(scenario(), log_of(line((0, 0, 20), (100, 0, 20))))
    assert not r.passed
    assert r.min_clearance_m == pytest.approx(-10.0, abs=0.1)  # 10 m deep: the half width in y
    assert r.obstacles[0].margin_used > 1.0
    assert any("enters b0" in f for f in r.failures)


def test_track_over_the_box_passes_and_reports_margin_used():
    r = validate_flight(scenario(goal=(100.0, 0.0, 29.5)), log_of(line((0, 0, 31), (100, 0, 31))))  # 1 m above
    assert r.passed, r.failures
    assert r.min_clearance_m == pytest.approx(1.0, abs=1e-6)
    assert r.obstacles[0].margin_used == pytest.approx(0.5)  # 1 m of the 2 m margin eaten
    assert r.goal_miss_m == pytest.approx(1.5, abs=0.01)


def test_missing_the_goal_by_more_than_the_margin_fails():
    track = line((0, 30, 20), (100, 30, 20))                    # ends 30 m beside the goal (100, 0, 20)
    r = validate_flight(scenario(), log_of(track))
    assert not r.passed and any("misses the goal by 30.0 m" in f for f in r.failures), r.failures
    near = validate_flight(scenario(goal=(100.0, 31.9, 20.0)), log_of(track))   # 1.9 m: inside the 2 m margin
    assert near.passed, near.failures


def test_below_ground_fails():
    pts = line((0, 30, 20), (100, 30, -1))
    r = validate_flight(scenario(), log_of(pts))
    assert not r.passed
    assert any("below the ground" in f for f in r.failures)
    assert r.min_height_m == pytest.approx(-1.0)


def test_not_reaching_the_goal_fails():
    r = validate_flight(scenario(), log_of(line((0, 30, 20), (50, 30, 20)), end="timeout"))
    assert not r.passed and any("did not reach" in f for f in r.failures)


def test_stall_fails():
    r = validate_flight(scenario(), log_of(line((0, 30, 20), (100, 30, 20)), airspeed=7.0))
    assert not r.passed and any("stall" in f for f in r.failures)


def test_path_acceleration_of_a_steady_turn_is_v2_over_r():
    """A steady 3.2 m/s² turn: the body axis reads udot = vdot = 0; the path does not."""
    v, r = 16.0, 80.0
    t = np.arange(0, 20, 0.01)
    w = v / r
    pos = np.column_stack([r * np.sin(w * t), r * (1 - np.cos(w * t)), np.full_like(t, 20.0)])
    vel = np.column_stack([v * np.cos(w * t), v * np.sin(w * t), np.zeros_like(t)])
    acc = path_accelerations(t, vel, 0.15)
    mag = np.linalg.norm(acc[20:-20], axis=1)
    assert np.allclose(mag, v * v / r, rtol=1e-3)
    goal = tuple(pos[-1])
    rep = validate_flight(scenario(boxes=(), goal=goal), log_of(pos, t, vel))
    assert max(rep.max_abs_acc_m_s2[:2]) == pytest.approx(v * v / r, rel=0.01)
    assert not rep.acc_within_tolerance and not rep.passed      # calm air: beyond 1.25 x a_max fails ...
    assert any("acceleration" in f for f in rep.failures)
    warn = validate_flight(scenario(boxes=(), goal=goal), log_of(pos, t, vel), acc_warn_only=True)
    assert warn.passed and any("acceleration" in w for w in warn.warnings)   # ... or warns when asked to
    rough = validate_flight(scenario(boxes=(), goal=goal), log_of(pos, t, vel, turbulence="moderate"))
    assert rough.passed and not rough.acc_judged                # under turbulence the air's: not judged
    assert any("not judged under moderate turbulence" in w for w in rough.warnings)


def test_gentle_acceleration_is_within_tolerance():
    t = np.arange(0, 10, 0.01)
    pos = np.column_stack([17 * t + 0.5 * 1.0 * t**2, np.zeros_like(t), np.full_like(t, 20.0)])
    rep = validate_flight(scenario(boxes=(), goal=tuple(pos[-1])), log_of(pos, t))
    assert rep.acc_within_tolerance and rep.passed, rep.failures
    assert rep.p99_abs_acc_m_s2[0] == pytest.approx(1.0, abs=0.02)


def test_report_dict_is_json_with_the_promised_keys():
    r = validate_flight(scenario(goal=(100.0, 0.0, 31.0)), log_of(line((0, 0, 31), (100, 0, 31))))
    d = json.loads(json.dumps(r.to_dict()))
    for key in ("passed", "min_clearance_m", "goal_miss_m", "max_abs_acc_m_s2", "obstacles", "real_time_factor"):
        assert key in d
    assert d["passed"] is True and len(d["max_abs_acc_m_s2"]) == 3
    assert all(math.isfinite(v) for v in d["max_abs_acc_m_s2"])
    assert d["sample_rate_hz"] == pytest.approx(100.0)


def test_track_through_a_box_thinner_than_one_sample_step_fails():
    """A 5 cm wall lies between two 100 Hz samples 0.17 m apart: no sample is inside, yet the track crosses it."""
    wall = ((40.0, -10.0, 0.0), (40.05, 10.0, 30.0))
    pos = np.column_stack([np.arange(0.0, 100.0, 0.17) + 0.03, np.zeros(589), np.full(589, 20.0)])
    assert not np.any((pos[:, 0] >= 40.0) & (pos[:, 0] <= 40.05))   # really no sample in the wall
    r = validate_flight(scenario(boxes=(wall,)), log_of(pos))
    assert not r.passed
    assert any("crosses b0 between the samples" in f for f in r.failures), r.failures
    assert r.min_clearance_m <= 0.0 and r.obstacles[0].margin_used >= 1.0


def test_track_beside_a_thin_box_still_passes():
    wall = ((40.0, 5.0, 0.0), (40.05, 10.0, 30.0))           # 5 m to the side of the track
    pos = np.column_stack([np.arange(0.0, 100.0, 0.17) + 0.03, np.zeros(589), np.full(589, 20.0)])
    r = validate_flight(scenario(boxes=(wall,)), log_of(pos))
    assert r.passed, r.failures
    assert r.min_clearance_m == pytest.approx(5.0, abs=0.01)


def scenario_with(extra_vehicle=None, solids=()):
    d = scenario(boxes=()).to_dict()
    d["vehicle"].update(extra_vehicle or {})
    d["obstacles"] = list(solids)
    return scenario_from_dict(d)


def test_track_into_a_cylinder_or_polygon_fails_and_beside_it_passes():
    tower = {"name": "mast", "center_m": [50.0, 0.0], "radius_m": 5.0, "z_max_m": 30.0}
    hall = {"name": "hall", "polygon_m": [[40.0, -5.0], [60.0, -5.0], [50.0, 5.0]], "z_max_m": 30.0}
    for solid, depth in ((tower, 5.0), (hall, None)):
        sc = scenario_with(solids=[solid])
        r = validate_flight(sc, log_of(line((0, 0, 20), (100, 0, 20))))
        assert not r.passed and any(f"enters {solid['name']}" in f for f in r.failures), r.failures
        o = r.obstacles[0]
        assert o.entry_pos_m is not None and o.entry_t_s is not None and o.entry_pos_m[0] < 50.0
        if depth is not None:
            assert o.min_clearance_m == pytest.approx(-depth, abs=0.06)  # samples 0.1 m apart
        beside = validate_flight(sc, log_of(line((0, 9, 20), (100, 9, 20))), acc_warn_only=True)
        assert not any("enters" in f for f in beside.failures)
        assert beside.obstacles[0].min_clearance_m > 3.0


def test_the_scenario_envelope_is_judged_in_calm_air_only():
    env = {"airspeed_min_m_s": 12.0, "airspeed_max_m_s": 22.0, "climb_rate_max_m_s": 2.0,
           "sink_rate_max_m_s": 2.0, "bank_max_deg": 30.0}
    t = np.arange(0, 10, 0.01)
    climb = np.column_stack([17 * t, np.zeros_like(t), 20 + 3.0 * t])      # 3 m/s up: above 1.25 x 2
    sc = scenario_with(env)
    sc = scenario_from_dict({**sc.to_dict(), "goal": {"pos_m": [170.0, 0.0, 50.0]}})
    r = validate_flight(sc, log_of(climb, t))
    assert not r.passed
    assert any("leaves the envelope: climb_rate_max_m_s p99 3.00" in f for f in r.failures), r.failures
    checks = {c.name: c for c in r.envelope}
    assert checks["airspeed_min_m_s"].passed and checks["airspeed_max_m_s"].passed
    assert checks["airspeed_min_m_s"].measured == pytest.approx(17.0)
    assert not r.to_dict()["envelope"]["climb_rate_max_m_s"]["passed"]
    slow = np.column_stack([8 * t, np.zeros_like(t), np.full_like(t, 20.0)])   # 8 m/s: below 12 / 1.25
    sc2 = scenario_from_dict({**sc.to_dict(), "goal": {"pos_m": [80.0, 0.0, 20.0]}})
    assert any("airspeed_min_m_s p1 8.00" in f for f in validate_flight(sc2, log_of(slow, t)).failures)
    rough = validate_flight(sc, log_of(climb, t, turbulence="light"))
    assert rough.passed and rough.envelope == ()


def test_report_arrays_are_read_only_and_fly_and_judge_pickles():
    r = validate_flight(scenario(goal=(100.0, 0.0, 31.0)), log_of(line((0, 0, 31), (100, 0, 31))))
    for arr in (r.t_s, r.clearance_m, r.acc_m_s2):
        with pytest.raises(ValueError):
            arr[0] = 1.0
    assert pickle.loads(pickle.dumps(fly_and_judge)) is fly_and_judge
    assert pickle.loads(pickle.dumps(r)).min_clearance_m == r.min_clearance_m


def test_goal_miss_coasts_past_the_waypoint_acceptance_but_not_further():
    track = line((0, 0, 20), (97, 0, 20))            # the log ends 3 m short, where ArduPlane accepted the goal
    r = validate_flight(scenario(boxes=()), log_of(track))
    assert r.goal_miss_m == pytest.approx(0.0, abs=0.05) and r.passed, r.failures
    short = validate_flight(scenario(boxes=()), log_of(line((0, 0, 20), (80, 0, 20))))  # 20 m short
    assert short.goal_miss_m == pytest.approx(20.0 - 0.5 * 80.0 / 9.99, abs=0.05)   # 8 m/s for 0.5 s
    assert not short.passed
    timeout = validate_flight(scenario(boxes=()), log_of(track, end="timeout"))
    assert timeout.goal_miss_m == pytest.approx(3.0, abs=0.01)  # no coasting when the goal was not reached


@pytest.mark.sim
def test_fly_and_judge_flies_the_mission_and_judges_it_with_its_own_parameters():
    sc = flight_scenario()
    m = flight_mission(sc, [(0, 0, 40), (0, 200, 40), (0, 400, 40)], accept_m=1.0, params=TUNED)
    calm = fly_and_judge(sc, m, None)
    assert calm.passed and calm.acc_judged and calm.goal_miss_m < 2.0, calm.failures
    rough = fly_and_judge(sc, m, [("WP_RADIUS", 1.0)], wind_m_s=3.0, wind_from_deg=90.0, turbulence="light", seed=4)
    assert rough.turbulence == "light" and rough.seed == 4 and not rough.acc_judged
    assert rough.wind_m_s[0] == pytest.approx(-3.0)          # from the east: blowing west
