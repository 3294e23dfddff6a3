"""The .parm of a scenario with an envelope holds ArduPlane to the envelope the plan assumed (issue Flyable §3)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from mavplan.core.aircraft import G_M_S2
from mavplan.flight.params import ArduPlaneParams, params_from
from mavplan.io.parm import read_params, write_params
from mavplan.cli import build_parser
from mavplan.cli.export import options_from_args
from mavplan.mission.build import build_mission, param_notes, plan_mission
from mavplan.mission.manoeuvres import LOITER_SHARE
from mavplan.mission.options import ENVELOPE_SPACING_S, MissionOptions
from mavplan.mission.turns import TURN_EFFICIENCY

from synthetic_mission import integrate, swerve

HELD = ("AIRSPEED_MIN", "AIRSPEED_MAX", "AIRSPEED_CRUISE", "ROLL_LIMIT_DEG", "TECS_CLMB_MAX", "TECS_SINK_MAX",
        "TECS_VERT_ACC", "TECS_TIME_CONST", "PTCH_LIM_MAX_DEG", "PTCH_LIM_MIN_DEG", "STALL_PREVENTION")


def _enveloped(a_max=(2.0, 2.0, 2.0), bank_deg=30.0, climb=4.0, sink=3.5, v_min=12.0, v_max=22.0, speed=15.0):
    """(Scenario, Trajectory): a straight climb at ``speed`` m/s, the vehicle given an envelope."""
    traj = integrate([0.0, 0.0, 10.0], [speed, 0.0, 1.0], np.zeros((100, 3)), 0.15)
    scenario, _ = swerve()
    vehicle = dataclasses.replace(scenario.vehicle, a_max_m_s2=a_max, airspeed_min_m_s=v_min, airspeed_max_m_s=v_max,
                                  climb_rate_max_m_s=climb, sink_rate_max_m_s=sink, bank_max_deg=bank_deg)
    return dataclasses.replace(scenario, vehicle=vehicle, obstacles=(), start_vel_m_s=(speed, 0.0, 1.0),
                               goal_pos_m=tuple(traj.pos_m[-1])), traj


@pytest.mark.parametrize("a_max, bank_deg", [((2.0, 2.0, 2.0), 30.0), ((5.0, 5.0, 3.0), 30.0),
                                             ((1.0, 3.0, 6.0), 45.0), ((8.0, 8.0, 0.5), 20.0)])
def test_each_limit_is_derived_from_the_envelope_and_a_max(a_max, bank_deg):
    scenario, traj = _enveloped(a_max=a_max, bank_deg=bank_deg)
    p = dict(build_mission(scenario, traj).params)
    assert set(HELD) <= set(p)
    v = scenario.vehicle
    # a turn held at the limit along an axis flies TURN_EFFICIENCY x g·tan(bank), all of it on the other axis: the
    # bank stays where that is within the verdict's 1.25 x the smaller horizontal a_max (less the roll's overshoot)
    along_axis = math.degrees(math.atan(1.25 * min(a_max[0], a_max[1]) / (TURN_EFFICIENCY * G_M_S2))) - 0.7
    bank_allowed = min(bank_deg, math.degrees(math.atan(math.hypot(a_max[0], a_max[1]) / G_M_S2)), along_axis)
    assert bank_allowed - 1.0 < p["ROLL_LIMIT_DEG"] <= bank_allowed
    # with STALL_PREVENTION ArduPlane caps the bank at acos((AIRSPEED_MIN / V)^2): the limit stays allowed at the
    # slowest speed the plan may fly
    assert p["STALL_PREVENTION"] == 1.0
    cap = math.degrees(math.acos(min(1.0, (p["AIRSPEED_MIN"] / v.airspeed_min_m_s) ** 2)))
    assert cap >= p["ROLL_LIMIT_DEG"]
    assert 0.9 * v.airspeed_min_m_s * math.sqrt(math.cos(math.radians(p["ROLL_LIMIT_DEG"]))) <= p["AIRSPEED_MIN"]
    assert p["AIRSPEED_MIN"] <= p["AIRSPEED_CRUISE"] <= p["AIRSPEED_MAX"] <= v.airspeed_max_m_s
    assert p["TECS_CLMB_MAX"] <= v.climb_rate_max_m_s and p["TECS_CLMB_MAX"] > v.climb_rate_max_m_s - 0.1
    assert p["TECS_SINK_MAX"] <= v.sink_rate_max_m_s and p["TECS_SINK_MAX"] > v.sink_rate_max_m_s - 0.1
    assert p["TECS_VERT_ACC"] == pytest.approx(min(max(a_max[2], 1.0), 10.0))  # documented 1-10 m/s²
    assert p["PTCH_LIM_MAX_DEG"] >= math.degrees(math.atan2(p["TECS_CLMB_MAX"], v.airspeed_min_m_s))
    assert p["PTCH_LIM_MAX_DEG"] >= p["TECS_PITCH_MAX"]
    assert p["PTCH_LIM_MIN_DEG"] <= -math.degrees(math.atan2(p["TECS_SINK_MAX"], v.airspeed_min_m_s))
    # documented ArduPlane 4.6 ranges
    assert 5 <= p["AIRSPEED_MIN"] <= 100 and 5 <= p["AIRSPEED_MAX"] <= 100 and 0 <= p["ROLL_LIMIT_DEG"] <= 90
    assert 0.1 <= p["TECS_CLMB_MAX"] <= 20 and 0 <= p["TECS_SINK_MAX"] <= 20
    assert 0 <= p["PTCH_LIM_MAX_DEG"] <= 90 and -90 <= p["PTCH_LIM_MIN_DEG"] <= 0


def test_the_emulation_reads_each_held_limit():
    scenario, traj = _enveloped()
    p = dict(build_mission(scenario, traj).params)
    flown = params_from(p)
    assert flown != ArduPlaneParams()
    assert (flown.airspeed_min_m_s, flown.airspeed_max_m_s, flown.roll_limit_deg, flown.tecs_clmb_max_m_s,
            flown.tecs_sink_max_m_s, flown.tecs_vert_acc_m_s2, flown.pitch_max_deg, flown.pitch_min_deg) == \
        (p["AIRSPEED_MIN"], p["AIRSPEED_MAX"], p["ROLL_LIMIT_DEG"], p["TECS_CLMB_MAX"], p["TECS_SINK_MAX"],
         p["TECS_VERT_ACC"], p["PTCH_LIM_MAX_DEG"], p["PTCH_LIM_MIN_DEG"])


def test_the_parm_carries_and_comments_each_limit(tmp_path):
    scenario, traj = _enveloped(bank_deg=12.0)
    mission = build_mission(scenario, traj)
    notes = param_notes(mission.params, scenario)
    path = tmp_path / "e.parm"
    path.write_text(write_params(mission, comment="\n".join(notes)))
    text = path.read_text()
    back = dict(read_params(path))
    for name in HELD:
        assert back[name] == dict(mission.params)[name]
        assert any(line.startswith(f"# {name} ") for line in text.splitlines()), name
    assert "bank_max 12 deg" in text and back["ROLL_LIMIT_DEG"] == 12.0  # the bank limit binds here


def test_a_point_mass_scenario_keeps_the_plan_scaled_rules():
    scenario, traj = _enveloped()
    point = dataclasses.replace(scenario, vehicle=dataclasses.replace(
        scenario.vehicle, airspeed_min_m_s=None, airspeed_max_m_s=None, climb_rate_max_m_s=None,
        sink_rate_max_m_s=None, bank_max_deg=None))
    p = dict(build_mission(point, traj).params)
    assert not {"ROLL_LIMIT_DEG", "AIRSPEED_MIN", "TECS_VERT_ACC", "PTCH_LIM_MIN_DEG"} & set(p)
    assert p["TECS_CLMB_MAX"] >= 5.0
    assert not any(n.startswith(("ROLL_LIMIT_DEG", "AIRSPEED_MIN")) for n in param_notes(tuple(p.items()), point))


def test_envelope_legs_are_half_a_second_unless_the_user_gives_a_spacing():
    """With an envelope the legs default to 0.5 s (``ENVELOPE_SPACING_S``); ``--spacing-s`` is the user's word for
    both (a long mission over the item limit can be given longer legs); 0 is no limit."""
    scenario, traj = _enveloped()
    point_mass = dataclasses.replace(scenario, vehicle=dataclasses.replace(
        scenario.vehicle, airspeed_min_m_s=None, airspeed_max_m_s=None, climb_rate_max_m_s=None,
        sink_rate_max_m_s=None, bank_max_deg=None))

    def longest_leg_s(sc, options):
        sel = plan_mission(sc, traj, options).selection
        return float(np.max(np.diff(sel.t_s[sel.index])))

    assert longest_leg_s(scenario, MissionOptions()) <= ENVELOPE_SPACING_S + 1e-9
    assert longest_leg_s(point_mass, MissionOptions()) > ENVELOPE_SPACING_S + 0.1
    args = build_parser().parse_args(["export", "x.json", "--waypoints", "x.waypoints", "--spacing-s", "2"])
    given = options_from_args(args)
    assert (given.spacing_s, given.envelope_spacing_s) == (2.0, 2.0)
    assert longest_leg_s(scenario, given) > 1.0
    assert MissionOptions(spacing_s=0, envelope_spacing_s=0).leg_spacing_s(True) is None


def test_the_loiter_after_the_goal_stays_inside_the_envelope():
    """With an envelope the default loiter circle asks no more lateral acceleration than min(a_max_x, a_max_y) and
    than ROLL_LIMIT_DEG holds (TURN_EFFICIENCY g tan): ArduPlane flies a tighter circle wider, off the checked ring."""
    scenario, traj = _enveloped(speed=16.0)
    build = plan_mission(scenario, traj)
    p = dict(build.mission.params)
    r = p["WP_LOITER_RAD"]
    v = max(16.0, p["AIRSPEED_CRUISE"])
    held = TURN_EFFICIENCY * G_M_S2 * math.tan(math.radians(p["ROLL_LIMIT_DEG"]))
    assert v**2 / r <= LOITER_SHARE * min(2.0, held) + 1e-9
    assert v**2 / r > 0.9 * LOITER_SHARE * min(2.0, held)     # not needlessly wide either
    point_mass = dataclasses.replace(scenario, vehicle=dataclasses.replace(
        scenario.vehicle, airspeed_min_m_s=None, airspeed_max_m_s=None, climb_rate_max_m_s=None,
        sink_rate_max_m_s=None, bank_max_deg=None))
    assert dict(plan_mission(point_mass, traj).mission.params)["WP_LOITER_RAD"] < r   # the paper's 30° circle
