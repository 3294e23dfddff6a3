"""The post-solve safety verification catches each kind of unsafe or inconsistent plan."""

from __future__ import annotations

import numpy as np
import pytest

from mavplan.plan import verify
from mavplan.errors import UnsafePlanError
from mavplan.core.scenario import scenario_from_dict
from mavplan.core.trajectory import Trajectory


def scenario(start, vel, goal, *, dt=1.0, n=1, margin=0.0, a_max=2.0, floor=0.0):
    return scenario_from_dict({
        "name": "hand-made",
        "origin": {"lat_deg": -35.36, "lon_deg": 149.16, "alt_amsl_m": 584.0},
        "vehicle": {"v_max_m_s": 36.0, "a_max_m_s2": [a_max] * 3},
        "start": {"pos_m": list(start), "vel_m_s": list(vel)},
        "goal": {"pos_m": list(goal)},
        "planner": {"horizon_s": dt * n, "dt_s": dt, "safety_margin_m": margin, "floor_z_m": floor},
        "obstacles": [{"min_m": [10.0, 10.0, 0.0], "max_m": [20.0, 20.0, 10.0]}],
    })


def trajectory(s, acc, arrival=None):
    """Integrate the double integrator from the scenario's start under acc (N, 3)."""
    from mavplan.plan.solve import integrate

    acc = np.asarray(acc, float)
    pos, vel = integrate(s, acc)
    n = acc.shape[0]
    return Trajectory(s.planner.dt_s * np.arange(n + 1), pos, vel, acc, n if arrival is None else arrival,
                      s.planner.dt_s, float(np.abs(acc).sum()), 0.0, 0.0, "optimal")


def test_a_chord_cutting_a_box_corner_between_safe_steps_is_caught():
    # (4, 15) -> (16, 21.5): both ends outside the box [10, 20]², the straight flight between them is not
    s = scenario([4.0, 15.0, 5.0], [12.0, 6.5, 0.0], [16.0, 21.5, 5.0])
    traj = trajectory(s, [[0.0, 0.0, 0.0]])
    rep = verify.verify(s, traj)
    assert rep.cuts == ((0, 0),)
    assert any("segment and arc from step 0 to 1 cuts obstacle 0" in p for p in rep.problems)
    with pytest.raises(UnsafePlanError, match="cuts obstacle 0"):
        verify.check(s, traj)


def test_an_arc_bulging_into_a_box_is_caught_though_its_chord_is_clear():
    # both ends at y = 21 above the box, but v_y = -4 m/s braked by a_y = +4 m/s² dips to y = 19 at t = 1 s
    s = scenario([12.0, 21.0, 5.0], [2.0, -4.0, 0.0], [16.0, 21.0, 5.0], dt=2.0, a_max=5.0)
    traj = trajectory(s, [[0.0, 4.0, 0.0]])
    np.testing.assert_allclose(traj.pos_m[1], [16.0, 21.0, 5.0])
    rep = verify.verify(s, traj)
    assert rep.cuts == ((0, 0),)
    assert any(p.startswith("the arc from step 0 to 1") for p in rep.problems)


def test_a_clear_straight_flight_passes():
    s = scenario([0.0, 25.0, 5.0], [10.0, 0.0, 0.0], [30.0, 25.0, 5.0], n=3)
    rep = verify.verify(s, trajectory(s, np.zeros((3, 3))))
    assert rep.ok, rep.problems


def test_a_step_inside_the_inflated_box_is_caught():
    s = scenario([0.0, 21.0, 5.0], [10.0, 0.0, 0.0], [30.0, 21.0, 5.0], n=3, margin=2.0)
    rep = verify.verify(s, trajectory(s, np.zeros((3, 3))))
    assert any("step 1" in p and "grown by the margin" in p for p in rep.problems)


def test_broken_dynamics_speed_acceleration_floor_and_goal_are_caught():
    s = scenario([0.0, 25.0, 5.0], [10.0, 0.0, -1.0], [30.0, 25.0, 2.0], n=3)
    good = trajectory(s, np.zeros((3, 3)))
    assert verify.verify(s, good).ok
    pos = good.pos_m.copy()
    pos[2, 0] += 0.5
    bad = Trajectory(good.t_s, pos, good.vel_m_s, good.acc_m_s2, 3, 1.0, 0.0, 0.0, 0.0, "optimal")
    assert any("dynamics broken" in p for p in verify.verify(s, bad).problems)
    fast = trajectory(s, [[40.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    probs = " | ".join(verify.verify(s, fast).problems)
    assert "exceeds V_max" in probs and "acceleration 40.0000" in probs and "misses the goal" in probs
    low = trajectory(s, [[0.0, 0.0, -2.0]] * 3)
    assert any("below the floor" in p for p in verify.verify(s, low).problems)
