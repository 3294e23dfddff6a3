"""Scenario files: the bundled paper missions are the paper's Tables 1 and 2, and the derived quantities."""

from __future__ import annotations

from pathlib import Path

import pytest

from mavplan.errors import InputError
from mavplan.core.scenario import load_scenario, scenario_from_dict

MISSIONS = Path(__file__).resolve().parents[2] / "missions"
VELOCITIES = {1: (17.0, 2.0, 2.0), 2: (6.0, 15.0, 2.0), 3: (6.0, 2.0, 14.0)}
BOXES = [((100.0, 80.0, -10.0), (135.0, 140.0, 20.0)), ((70.0, 20.0, -10.0), (90.0, 50.0, 10.0)),
         ((150.0, 80.0, -10.0), (170.0, 120.0, 35.0))]


@pytest.mark.parametrize("n", [1, 2, 3])
def test_paper_missions_match_tables_1_and_2(n):
    s = load_scenario(MISSIONS / f"paper-{n}.toml")
    assert s.start_pos_m == (0.0, 0.0, 5.0) and s.goal_pos_m == (200.0, 150.0, 20.0)
    assert s.start_vel_m_s == VELOCITIES[n]
    assert s.vehicle.v_max_m_s == 36.0 and s.vehicle.a_max_m_s2 == (2.0, 2.0, 2.0)
    assert s.planner.horizon_s == 20.0 and s.planner.dt_s == 0.15 and s.planner.safety_margin_m == 2.0
    assert [(b.min_m, b.max_m) for b in s.obstacles] == BOXES
    assert (s.origin.lat_deg, s.origin.lon_deg) == (-35.363261, 149.165230)  # SITL's default home
    assert s.planner.n_steps == 133  # round(20 / 0.15); the horizon planned is 133 * 0.15 = 19.95 s
    assert s.planner.floor_z_m == 0.0 and not s.planner.predict_initial_state


def test_round_trip_through_to_dict():
    s = load_scenario(MISSIONS / "paper-2.toml")
    again = scenario_from_dict(s.to_dict(), source=s.source)
    assert again == s


def test_floor_none_disables_the_floor_and_inflation_grows_boxes():
    d = load_scenario(MISSIONS / "paper-1.toml").to_dict()
    d["planner"]["floor_z_m"] = "none"
    s = scenario_from_dict(d)
    assert s.planner.floor_z_m is None
    assert s.inflated_obstacles[0].min_m == (98.0, 78.0, -12.0)
    assert s.inflated_obstacles[0].max_m == (137.0, 142.0, 22.0)


@pytest.mark.parametrize("edit, needle", [
    (lambda d: d["planner"].update(predict_initial_state="yes"), "planner.predict_initial_state"),
    (lambda d: d["planner"].update(ceiling_z_m=-1.0), "ceiling"),
    (lambda d: d["start"].update(vel_m_s=[40.0, 0.0, 0.0]), "exceeds vehicle.v_max_m_s"),
    (lambda d: d["start"].update(pos_m=[0.0, 0.0, -1.0]), "below planner.floor_z_m"),
    (lambda d: d["obstacles"].append({"min_m": [0, 0, 0], "max_m": [1, 1, 1], "colour": "red"}),
     "obstacles[3].colour: unknown key"),
    (lambda d: d["planner"].update(dt_s=30.0), "longer than the horizon"),
    # a ratio that overflows to inf must still be a one-line InputError, not round(inf)'s OverflowError
    (lambda d: d["planner"].update(horizon_s=1e300, dt_s=1e-10), "planner.dt_s: .* too many"),
    # an absurd home altitude once made pymap3d return NaN after the solve ("latitude/longitude nan")
    (lambda d: d["origin"].update(alt_amsl_m=1e300), "origin.alt_amsl_m: home altitude must be within"),
    (lambda d: d["origin"].update(alt_amsl_m=-1e7), "origin.alt_amsl_m"),
])
def test_bad_values_name_the_field(edit, needle):
    d = load_scenario(MISSIONS / "paper-1.toml").to_dict()
    edit(d)
    with pytest.raises(InputError, match=needle.replace("[", r"\[").replace("]", r"\]")):
        scenario_from_dict(d, source="x.toml")


def test_aircraft_takes_the_bundled_envelope_and_keys_override_it():
    from mavplan.core.aircraft import AIRCRAFT

    s = load_scenario(MISSIONS / "paper-1-fw.toml")
    env = AIRCRAFT["mpuav"]
    assert s.vehicle.aircraft == "mpuav" and s.vehicle.has_envelope
    assert (s.vehicle.airspeed_min_m_s, s.vehicle.airspeed_max_m_s) == (env.airspeed_min_m_s, env.airspeed_max_m_s)
    assert s.vehicle.bank_max_deg == env.bank_max_deg
    d = s.to_dict()
    d["vehicle"]["airspeed_min_m_s"] = 14.0
    again = scenario_from_dict(d)
    assert again.vehicle.airspeed_min_m_s == 14.0 and again.vehicle.climb_rate_max_m_s == env.climb_rate_max_m_s
    assert scenario_from_dict(s.to_dict(), source=s.source) == s
    assert not load_scenario(MISSIONS / "paper-1.toml").vehicle.has_envelope


def test_along_track_limits_come_from_the_aircraft_or_a_key_and_need_a_minimum_speed():
    s = load_scenario(MISSIONS / "paper-1-fw.toml")
    assert (s.vehicle.accel_max_m_s2, s.vehicle.decel_max_m_s2) == (0.8, 0.4)
    # 0.5·g·TECS_SINK_MIN / V at the fastest airspeed (TECS_SINK_MIN 2 m/s): the limit is below the TECS rule
    assert s.vehicle.decel_max_m_s2 <= 0.5 * 9.80665 * 2.0 / s.vehicle.airspeed_max_m_s
    assert s.vehicle.accel_max_m_s2 <= 0.5 * 9.80665 * s.vehicle.climb_rate_max_m_s / s.vehicle.airspeed_max_m_s
    d = s.to_dict()
    d["vehicle"]["decel_max_m_s2"] = 0.3
    assert scenario_from_dict(d).vehicle.decel_max_m_s2 == 0.3
    plain = load_scenario(MISSIONS / "paper-1.toml").to_dict()
    plain["vehicle"]["decel_max_m_s2"] = 0.4
    with pytest.raises(InputError, match="vehicle.decel_max_m_s2.*airspeed_min_m_s"):
        scenario_from_dict(plain)
    plain["vehicle"]["airspeed_min_m_s"] = 12.0
    v = scenario_from_dict(plain).vehicle
    assert v.has_envelope and v.decel_max_m_s2 == 0.4 and v.accel_max_m_s2 is None


@pytest.mark.parametrize("key, value, needle", [
    ("aircraft", "cessna", "vehicle.aircraft"),
    ("accel_max_m_s2", -1.0, "vehicle.accel_max_m_s2"),
    ("airspeed_min_m_s", 30.0, "vehicle.airspeed_min_m_s"),
    ("bank_max_deg", -5.0, "vehicle.bank_max_deg"),
    ("climb_rate_max_m_s", "fast", "vehicle.climb_rate_max_m_s"),
])
def test_bad_envelope_values_name_the_key(key, value, needle):
    d = load_scenario(MISSIONS / "paper-1-fw.toml").to_dict()
    d["vehicle"][key] = value
    with pytest.raises(InputError, match=needle):
        scenario_from_dict(d)


def test_start_outside_the_envelope_is_an_envelope_error():
    from mavplan.errors import EnvelopeError
    from mavplan.core.scenario import check_start_envelope

    check_start_envelope(load_scenario(MISSIONS / "paper-1-fw.toml"))  # 17.1 m/s, climbing 2 m/s: inside
    d = load_scenario(MISSIONS / "paper-3.toml").to_dict()
    d["vehicle"]["aircraft"] = "mpuav"
    with pytest.raises(EnvelopeError, match="airspeed_min_m_s"):  # paper-3: 6.3 m/s horizontal
        check_start_envelope(scenario_from_dict(d))
    d["start"]["vel_m_s"] = [16.0, 2.0, 14.0]
    with pytest.raises(EnvelopeError, match="climb_rate_max_m_s"):
        check_start_envelope(scenario_from_dict(d))


def test_obstacle_margin_overrides_the_planner_margin_and_with_margins_returns_a_new_scenario():
    s = load_scenario(MISSIONS / "paper-1.toml")
    d = s.to_dict()
    d["obstacles"][1]["margin_m"] = 5.0
    t = scenario_from_dict(d)
    assert t.margin_of(0) == 2.0 and t.margin_of(1) == 5.0
    assert t.inflated_obstacles[1].min_m == (65.0, 15.0, -15.0)
    assert scenario_from_dict(t.to_dict()) == t
    u = s.with_margins({2: 3.5})
    assert u.margin_of(2) == 3.5 and s.margin_of(2) == 2.0 and u.obstacles[2].margin_m == 3.5
    with pytest.raises(InputError, match="obstacle 7"):
        s.with_margins({7: 1.0})
    with pytest.raises(InputError, match="margin"):
        s.with_margins({0: -1.0})
