"""plan(): the paper's scenarios proven optimal and safe, known optima without obstacles, the search against
HiGHS's MILP of the literal model, and the planning errors (infeasible, no solution in time)."""

from __future__ import annotations

import copy
import time
from pathlib import Path

import numpy as np
import pytest

from mavplan.plan import verify
from mavplan.errors import InfeasibleError, NoSolutionError
from mavplan.core.scenario import load_scenario, scenario_from_dict
from mavplan.plan.solve import plan

pytestmark = pytest.mark.slow

MISSIONS = Path(__file__).resolve().parents[2] / "missions"

# Σ|a| optima at T = 0.15 s (N = 133), proven by the branch and bound and matched by HiGHS on the tightened
# MILP with the arrival fixed at N; every one arrives at the last step.
GOLDEN = {"paper-1": 143.3465, "paper-2": 106.1360, "paper-3": 192.9249}


def base(**planner) -> dict:
    """Paper scenario 1 as a mapping, with no obstacles and the given planner keys replaced."""
    d = load_scenario(MISSIONS / "paper-1.toml").to_dict()
    d["obstacles"] = []
    d["planner"].update(planner)
    return d


def test_paper_plans_are_optimal_and_verified(paper_plan):
    scenario, traj = paper_plan
    assert verify.verify(scenario, traj).ok
    assert traj.status == "optimal"
    assert traj.mip_gap <= 1e-4
    assert traj.n_steps == 133 and traj.dt_s == 0.15
    assert traj.objective == pytest.approx(GOLDEN[scenario.name], rel=2e-4)
    assert traj.objective == pytest.approx(float(np.sum(np.abs(traj.acc_m_s2))), rel=1e-9)
    assert traj.arrival_step == 133
    np.testing.assert_allclose(traj.pos_m[traj.arrival_step], scenario.goal_pos_m, atol=1e-5)
    assert np.all(np.abs(traj.acc_m_s2) <= 2.0 + 1e-9)
    assert np.all(traj.pos_m[:, 2] >= -1e-6)  # the floor


def test_start_velocity_pointing_at_goal_costs_nothing():
    d = base(horizon_s=10.0, dt_s=0.5)
    d["start"] = {"pos_m": [0.0, 0.0, 5.0], "vel_m_s": [10.0, 5.0, 0.0]}
    d["goal"] = {"pos_m": [60.0, 30.0, 5.0]}  # reached after 6 s = step 12 by coasting
    s = scenario_from_dict(d)
    traj = plan(s, time_limit_s=30, quiet=True)
    assert traj.objective == pytest.approx(0.0, abs=1e-7)
    assert traj.arrival_step == 12
    np.testing.assert_allclose(traj.acc_m_s2, 0.0, atol=1e-7)


@pytest.mark.parametrize("dist_m, optimum", [
    (5.0, 5.0 / (0.25 * 19.5)),            # one push of 5/4.875 m/s² at step 0, then coast to step 20
    (15.0, 2.0 + (60.0 - 39.0) / 18.5),    # a_max at step 0 and the rest at step 1 (weights 19.5, 18.5)
])
def test_from_rest_the_l1_optimum_pushes_at_once_and_coasts(dist_m, optimum):
    # p_N = dt² Σ_j (N - j - 1/2) a_j: the earliest steps carry the largest weights, so the least Σ|a|
    # fills them greedily up to a_max, and arrives at the last step N = 20 (dt 0.5 s).
    d = base(horizon_s=10.0, dt_s=0.5)
    d["start"] = {"pos_m": [0.0, 0.0, 5.0], "vel_m_s": [0.0, 0.0, 0.0]}
    d["goal"] = {"pos_m": [dist_m, 0.0, 5.0]}
    traj = plan(scenario_from_dict(d), time_limit_s=30, quiet=True)
    assert traj.objective == pytest.approx(optimum, rel=1e-6)
    assert traj.arrival_step == 20
    assert traj.acc_m_s2[0, 0] == pytest.approx(min(2.0, optimum), rel=1e-6)


def small_scenario(seed: int) -> dict:
    rng = np.random.default_rng(seed)
    d = load_scenario(MISSIONS / "paper-1.toml").to_dict()
    d["planner"].update(horizon_s=20.0, dt_s=1.0, safety_margin_m=2.0)
    d["start"]["vel_m_s"] = [float(v) for v in rng.uniform([5, 0, 0], [15, 10, 3])]
    return d


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_search_matches_highs_on_the_literal_model(seed):
    # The exact search and HiGHS on the paper's literal MILP solve the same problem (steps outside the
    # inflated boxes, no inter-sample rows): they must agree on the optimum (N = 20, where HiGHS can prove it).
    from mavplan.plan import search as branch
    from mavplan.plan import model as milp
    from mavplan.plan.solve import reachability_check, run_highs

    s = scenario_from_dict(small_scenario(seed))
    ours = branch.search(s, reachability_check(s), 60.0)
    res = run_highs(milp.build(s, "paper"), 60.0)
    assert ours.proven and res.status == "optimal"
    assert ours.objective == pytest.approx(res.objective, rel=2e-4, abs=1e-6)
    tight = run_highs(milp.build(s, "mavplan", arrival_steps=reachability_check(s)), 60.0)
    assert tight.status == "optimal"
    assert tight.objective == pytest.approx(res.objective, rel=2e-4, abs=1e-6)


def test_coarse_steps_get_inter_sample_constraints_and_stay_safe():
    # At dt = 2 s a chord between two steps outside the inflated boxes can cut a real box: the plan must
    # still verify (constraints added where verification found a cut), or planning must refuse.
    d = load_scenario(MISSIONS / "paper-1.toml").to_dict()
    d["planner"].update(horizon_s=20.0, dt_s=2.0, safety_margin_m=0.5)
    s = scenario_from_dict(d)
    traj = plan(s, time_limit_s=60, quiet=True)
    rep = verify.verify(s, traj)
    assert rep.ok, rep.problems


def test_goal_out_of_reach_is_refused_before_solving_naming_the_axis():
    d = base(horizon_s=4.0, dt_s=0.15)
    t = time.monotonic()
    with pytest.raises(InfeasibleError, match=r"goal x = 200.0 m cannot be reached"):
        plan(scenario_from_dict(d), time_limit_s=30, quiet=True)
    assert time.monotonic() - t < 5  # a pre-check, not a solve (generous bound for a loaded machine)


def test_walled_off_goal_is_proved_infeasible():
    # the inflated wall is 44 m thick: no step of at most 36 m/s × 1 s can jump it (a thinner wall could be
    # jumped between two samples, and then the plan is refused as unsafe instead)
    d = base(horizon_s=20.0, dt_s=1.0)
    d["planner"]["ceiling_z_m"] = 100.0
    d["obstacles"] = [{"min_m": [-1000.0, 60.0, -10.0], "max_m": [1000.0, 100.0, 200.0]}]
    with pytest.raises(InfeasibleError, match="infeasible"):
        plan(scenario_from_dict(d), time_limit_s=30, quiet=True)


def test_walled_off_goal_is_infeasible_for_the_literal_model_too():
    d = base(horizon_s=10.0, dt_s=1.0)
    d["planner"]["ceiling_z_m"] = 100.0
    d["goal"]["pos_m"] = [100.0, 110.0, 20.0]
    d["obstacles"] = [{"min_m": [-1000.0, 60.0, -10.0], "max_m": [1000.0, 100.0, 200.0]}]
    with pytest.raises(InfeasibleError):
        plan(scenario_from_dict(d), time_limit_s=30, formulation="paper", quiet=True)


def test_no_plan_within_a_tiny_time_limit_is_no_solution():
    s = load_scenario(MISSIONS / "paper-1.toml")
    with pytest.raises(NoSolutionError, match="time limit"):
        plan(s, time_limit_s=1e-4, quiet=True)


def test_progress_goes_to_stderr_and_quiet_hides_it(capfd):
    s = load_scenario(MISSIONS / "paper-3.toml")
    plan(s, time_limit_s=60, quiet=True)
    out, err = capfd.readouterr()
    assert out == "" and err == ""
    plan(s, time_limit_s=60, quiet=False)
    out, err = capfd.readouterr()
    assert out == ""  # HiGHS's banner and log never reach stdout
    assert "incumbent" in err


def test_eq5_predicted_initial_state_starts_one_step_ahead():
    d = base(horizon_s=10.0, dt_s=0.5, predict_initial_state=True)
    d["start"] = {"pos_m": [0.0, 0.0, 5.0], "vel_m_s": [10.0, 5.0, 0.0]}
    d["goal"] = {"pos_m": [65.0, 32.5, 5.0]}  # coasting from the predicted state (5, 2.5, 5): step 12
    traj = plan(scenario_from_dict(d), time_limit_s=30, quiet=True)
    np.testing.assert_allclose(traj.pos_m[0], [5.0, 2.5, 5.0])
    assert traj.objective == pytest.approx(0.0, abs=1e-7) and traj.arrival_step == 12


def test_eq5_prediction_into_a_box_is_infeasible_before_solving():
    d = base(horizon_s=10.0, dt_s=1.0, predict_initial_state=True)
    d["obstacles"] = [{"min_m": [12.0, -5.0, 0.0], "max_m": [30.0, 5.0, 20.0]}]  # start is 10 m short of it
    with pytest.raises(InfeasibleError, match=r"predicted initial state \(eq. 5\)"):
        plan(scenario_from_dict(d), time_limit_s=30, quiet=True)


def test_fallback_to_highs_milp_reaches_the_same_optimum(monkeypatch):
    # when the search has no plan by FALLBACK_FRACTION of the time limit, HiGHS's MILP on the tightened model
    # takes over; it solves the same problem
    from mavplan.plan import boxes

    d = small_scenario(4)
    d["planner"]["safety_margin_m"] = 6.0  # wide enough at dt = 1 s that no chord cuts a box
    s = scenario_from_dict(d)
    st: dict = {}
    ours = plan(s, time_limit_s=60, quiet=True, stats=st.update)
    assert st["lazy_rounds"] == 0 and st["method"].startswith("branch-and-bound")
    monkeypatch.setattr(boxes, "FALLBACK_FRACTION", 0.0)
    st = {}
    fb = plan(s, time_limit_s=60, quiet=True, stats=st.update)
    assert st["method"] == "HiGHS MILP (fallback)" and st["lazy_rounds"] == 0
    assert fb.status == "optimal" and verify.verify(s, fb).ok
    assert fb.objective == pytest.approx(ours.objective, rel=2e-4, abs=1e-6)


def test_a_dive_that_cannot_level_off_above_the_floor_is_refused_before_solving():
    d = base(horizon_s=20.0, dt_s=0.15)
    d["start"] = {"pos_m": [0.0, 0.0, 3.0], "vel_m_s": [17.0, 2.0, -6.0]}  # needs 9 m to stop at 2 m/s²
    with pytest.raises(InfeasibleError, match="cannot stay within the floor/ceiling"):
        plan(scenario_from_dict(d), time_limit_s=30, quiet=True)


def test_a_thin_wall_jumped_between_samples_is_refused_as_unsafe():
    # 14 m (inflated) < 36 m/s × 1 s: steps can lie on both sides, but every chord crosses the wall
    from mavplan.errors import UnsafePlanError

    d = base(horizon_s=20.0, dt_s=1.0)
    d["planner"]["ceiling_z_m"] = 100.0
    d["obstacles"] = [{"min_m": [-1000.0, 60.0, -10.0], "max_m": [1000.0, 70.0, 200.0]}]
    with pytest.raises(UnsafePlanError, match="cuts a box between steps"):
        plan(scenario_from_dict(d), time_limit_s=30, quiet=True)


def test_arcs_that_dip_under_the_floor_get_cuts_and_the_plan_is_safe():
    # at dt = 2 s, braking a descent of 2 m/s from z = 1 m keeps the steps above the floor with a_z = 1.5,
    # but that arc dips to -0.33 m; the cut z_k + t v_k + t²/2 a_k ≥ 0 at the dip forces a safe plan
    d = base(horizon_s=20.0, dt_s=2.0)
    d["start"] = {"pos_m": [0.0, 0.0, 1.0], "vel_m_s": [17.0, 2.0, -2.0]}
    st: dict = {}
    traj = plan(scenario_from_dict(d), time_limit_s=30, quiet=True, stats=st.update)
    assert st["lazy_rounds"] >= 1
    assert verify.verify(scenario_from_dict(d), traj).ok
    assert traj.acc_m_s2[0, 2] == pytest.approx(2.0, abs=1e-3)  # the only safe first step: (nearly) full climb
