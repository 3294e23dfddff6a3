"""The receding-horizon first plan: a verified plan of the whole leg, outside every grown piece, in the envelope."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from mavplan.core.scenario import envelope_problem, scenario_from_dict
from mavplan.plan import horizon, verify
from mavplan.plan.boxes import Progress
from mavplan.plan.prism_lazy import Grown
from mavplan.plan.solve import plan

LEG = {  # a 600 m leg east at 30 m among polygons (an L, a U, a rotated square), a cylinder and a box
    "name": "leg-600",
    "origin": {"lat_deg": 47.397742, "lon_deg": 8.545594, "alt_amsl_m": 488.0},
    "vehicle": {"v_max_m_s": 20.0, "a_max_m_s2": [3.0, 3.0, 1.5]},
    "start": {"pos_m": [-300.0, 0.0, 30.0], "vel_m_s": [15.0, 0.0, 0.0]},
    "goal": {"pos_m": [300.0, 0.0, 30.0]},
    "planner": {"horizon_s": 42.0, "dt_s": 1.0, "safety_margin_m": 5.0, "ceiling_z_m": 120.0},
    "obstacles": [
        {"name": "L", "polygon_m": [[-200, -10], [-170, -10], [-170, 0], [-190, 0], [-190, 25], [-200, 25]],
         "z_min_m": 0.0, "z_max_m": 60.0},
        {"name": "mast", "center_m": [-90.0, 4.0], "radius_m": 10.0, "z_min_m": 0.0, "z_max_m": 80.0},
        {"name": "U", "polygon_m": [[0, -20], [30, -20], [30, 20], [20, 20], [20, -10], [10, -10], [10, 20], [0, 20]],
         "z_min_m": 0.0, "z_max_m": 50.0},
        {"name": "diamond", "polygon_m": [[110, 0], [130, -20], [150, 0], [130, 20]], "z_min_m": 0.0, "z_max_m": 70.0},
        {"name": "block", "min_m": [200.0, -15.0, 0.0], "max_m": [225.0, 8.0, 45.0]},
    ],
}


@pytest.fixture(autouse=True)
def _short_windows(monkeypatch) -> None:  # noqa: ANN001
    """12 s windows (180 m at 15 m/s), so that the 600 m leg takes several of them."""
    monkeypatch.setattr(horizon, "WINDOW_S", 12.0)


def _scenario(aircraft: str | None = None):  # noqa: ANN202 - a Scenario
    data = copy.deepcopy(LEG)
    if aircraft:
        data["vehicle"]["aircraft"] = aircraft
    return scenario_from_dict(data, source="leg-600")


def _check_safe(scn, traj) -> None:  # noqa: ANN001
    rep = verify.verify(scn, traj)
    assert rep.ok, rep.problems
    n = scn.planner.n_steps
    assert traj.pos_m.shape == (n + 1, 3) and traj.acc_m_s2.shape == (n, 3) and traj.dt_s == scn.planner.dt_s
    np.testing.assert_allclose(traj.pos_m[traj.arrival_step], scn.goal_pos_m, atol=1e-4)
    assert Grown.of(scn).entered(traj.pos_m) == set()  # no step inside any grown piece
    assert traj.status == "feasible"
    assert traj.objective == pytest.approx(float(np.sum(np.abs(traj.acc_m_s2))))


def _solve(sub, time_limit_s):  # noqa: ANN001, ANN202 - a window planner: Scenario, s -> Trajectory
    return plan(sub, time_limit_s, quiet=True)


@pytest.mark.parametrize("planner, boxes_first", [(None, True), (_solve, True), (_solve, False)])
def test_the_receding_plan_of_a_600_m_leg_is_verified_and_arrives(planner, boxes_first, capsys) -> None:  # noqa: ANN001
    scn = _scenario()
    assert horizon.route(scn).length_m > 600.0  # the straight line is blocked: the route bends round the shapes
    traj = horizon.receding_plan(scn, 20.0, Progress(False, "t: "), lower_bound=0.5, planner=planner,
                                   boxes_first=boxes_first)
    assert traj is not None
    _check_safe(scn, traj)
    assert np.max(np.abs(traj.pos_m[:, 1])) > 5.0  # it went round (the straight line cuts the mast and the U)
    lines = [ln for ln in capsys.readouterr().err.splitlines() if "horizon" in ln]
    assert len(lines) >= 2 and lines[0].split("t: ")[1].startswith("horizon 1 of ")
    assert "gap " in lines[-1] and lines[-1].endswith("%")  # a gap to the given bound, in per cent
    assert traj.mip_gap == pytest.approx(max(0.0, (traj.objective - 0.5) / traj.objective))


def test_with_the_fixed_wing_envelope_every_velocity_is_inside_it() -> None:
    scn = _scenario("mpuav")
    traj = horizon.receding_plan(scn, 20.0)
    assert traj is not None
    _check_safe(scn, traj)
    assert all(envelope_problem(scn.vehicle, v) is None for v in traj.vel_m_s)
    assert np.isnan(traj.mip_gap)  # no bound given: nothing proved


def test_a_walled_in_goal_gives_none() -> None:
    data = copy.deepcopy(LEG)
    walls = [([280, -25, 0], [320, -20, 200]), ([280, 20, 0], [320, 25, 200]),
             ([280, -25, 0], [285, 25, 200]), ([315, -25, 0], [320, 25, 200])]
    data["obstacles"] = [{"min_m": lo, "max_m": hi} for lo, hi in walls]  # above the 120 m ceiling
    data["planner"]["safety_margin_m"] = 2.0
    scn = scenario_from_dict(data, source="walled")
    assert horizon.receding_plan(scn, 5.0) is None


def test_a_window_keeps_every_obstacle_it_can_reach() -> None:
    scn = _scenario()
    grown = Grown.of(scn)
    p0, v0 = np.array(scn.start_pos_m), np.array(scn.start_vel_m_s)
    short = horizon.window_scenario(scn, grown, p0, v0, np.array([-250.0, 0.0, 30.0]), 4, "w")
    assert [s.name for s in short.solids] == [] and short.obstacles == ()  # 4 s: nothing within reach
    sub = horizon.window_scenario(scn, grown, p0, v0, np.array([-60.0, 0.0, 30.0]), 14, "w")
    assert [s.name for s in sub.solids] == ["L", "mast"]  # 14 s reach x ≤ -300 + 14·20 = -20: not the U
    assert sub.planner.n_steps == 14 and not sub.planner.predict_initial_state


def test_the_route_measures_and_projects_along_its_polyline() -> None:
    r = horizon.Route.through(np.array([[0.0, 0.0, 0.0], [30.0, 40.0, 0.0], [30.0, 40.0, 10.0]]))
    assert r.length_m == pytest.approx(60.0)
    np.testing.assert_allclose(r.at(25.0), [15.0, 20.0, 0.0])
    np.testing.assert_allclose(r.at(99.0), [30.0, 40.0, 10.0])
    assert r.project(np.array([31.0, 41.0, 5.0])) == pytest.approx(55.0)


def test_a_window_without_a_plan_flies_the_last_window_to_its_waypoint_and_goes_on(monkeypatch) -> None:  # noqa: ANN001
    scn = _scenario()
    real = horizon.solve_window
    calls: list[str] = []

    def failing_second(sub, limit, planner=None, boxes_first=True):  # noqa: ANN001, ANN202 - solve_window's
        # signature
        calls.append(sub.name)
        if sub.name.endswith("window 2") and calls.count(sub.name) <= 2:  # both look-aheads of the 2nd window fail
            return None
        return real(sub, limit, planner, boxes_first)

    monkeypatch.setattr(horizon, "solve_window", failing_second)
    traj = horizon.receding_plan(scn, 20.0)
    assert traj is not None and calls.count(f"{scn.name} window 2") == 3  # planned again after the backup
    _check_safe(scn, traj)
