"""The MILP's layout and rows, and the bounds the fast formulation relies on (they must never cut a plan)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mavplan.plan import model as milp
from mavplan.plan.bounds import forward_bounds, segment_face
from mavplan.plan.layout import FACES
from mavplan.core.scenario import load_scenario

MISSIONS = Path(__file__).resolve().parents[2] / "missions"


def sides_of(model: milp.Model, scenario, pos: np.ndarray) -> dict:
    """Side binaries consistent with positions (N+1, 3): 1 when the step is beyond that face."""
    boxes = scenario.inflated_obstacles
    out = {}
    for k, b, s in model.layout.side_keys:
        i, sg = FACES[s % 6]
        if s < 6:
            face = boxes[b].max_m[i] if sg > 0 else boxes[b].min_m[i]
            beyond = pos[k, i] >= face - 1e-9 if sg > 0 else pos[k, i] <= face + 1e-9
        else:
            face = segment_face(scenario, b, s - 6)
            beyond = all((pos[kk, i] >= face - 1e-9) if sg > 0 else (pos[kk, i] <= face + 1e-9) for kk in (k, k + 1))
        val = 1.0 if beyond else 0.0
        out[(k, b, s)] = 1.0 - val if (model.sense_paper_phi and s < 6) else val
    return out


def assert_feasible(model: milp.Model, x: np.ndarray, tol: float = 1e-6) -> None:
    ax = model.A @ x
    assert np.all(ax >= model.row_lo - tol), np.max(model.row_lo - ax)
    assert np.all(ax <= model.row_hi + tol), np.max(ax - model.row_hi)
    assert np.all(x >= model.col_lo - tol) and np.all(x <= model.col_hi + tol)


@pytest.fixture(scope="module")
def scen3():
    return load_scenario(MISSIONS / "paper-3.toml")


def test_layout_columns_are_distinct_and_dense(scen3):
    m = milp.build(scen3, "paper")
    lay = m.layout
    n = lay.n_steps
    cols = [lay.pos(k, i) for k in range(n + 1) for i in range(3)]
    cols += [lay.vel(k, i) for k in range(n + 1) for i in range(3)]
    cols += [lay.acc_pos(k, i) for k in range(n) for i in range(3)]
    cols += [lay.acc_neg(k, i) for k in range(n) for i in range(3)]
    cols += [lay.beta(k) for k in lay.beta_steps]
    cols += [lay.side(*key) for key in lay.side_keys]
    assert sorted(cols) == list(range(lay.n_cols))


def test_literal_model_has_the_size_the_issue_measured(scen3):
    m = milp.build(scen3, "paper")
    n = 133
    assert m.layout.n_steps == n
    assert m.n_binaries == n + 6 * 3 * (n + 1)          # β per step, six φ per step and box: 2545
    assert m.layout.n_cols == 12 * n + 6 + m.n_binaries  # ~4,100 variables
    assert np.count_nonzero(m.cost) == 6 * n             # Σ (a+ + a−) over the N steps and 3 axes


def test_a_known_plan_satisfies_every_row_of_both_formulations(paper_plan_of):
    scenario, traj = paper_plan_of(3)
    for form in ("paper", "mavplan"):
        m = milp.build(scenario, form)
        x = m.layout.pack(traj.pos_m, traj.vel_m_s, traj.acc_m_s2, traj.arrival_step,
                          sides_of(m, scenario, traj.pos_m))
        assert_feasible(m, x)
        pos, vel, acc = m.layout.unpack(x)
        np.testing.assert_allclose(pos, traj.pos_m)
        np.testing.assert_allclose(acc, traj.acc_m_s2)
        assert m.cost @ x == pytest.approx(traj.objective)


def test_fixed_arrival_needs_no_arrival_binary_and_tight_model_is_smaller(scen3):
    tight = milp.build(scen3, "mavplan", arrival_steps=(133,))
    assert tight.fixed_arrival == 133 and tight.layout.beta_steps == ()
    assert tight.col_lo[tight.layout.pos(133, 0)] == tight.col_hi[tight.layout.pos(133, 0)] == 200.0
    assert tight.n_binaries < milp.build(scen3, "paper").n_binaries / 2


def test_forward_bounds_contain_random_admissible_flights(scen3):
    rng = np.random.default_rng(0)
    sb = forward_bounds(scen3)
    n, dt = scen3.planner.n_steps, scen3.planner.dt_s
    for _ in range(200):
        p = np.array(scen3.start_pos_m, float)
        v = np.array(scen3.start_vel_m_s, float)
        bias = rng.uniform(-2, 2, 3)
        for k in range(n):
            assert np.all(p <= sb.pos_hi_m[k] + 1e-9)
            assert np.all(p[:2] >= sb.pos_lo_m[k, :2] - 1e-9)
            assert p[2] >= sb.pos_lo_m[k, 2] - 1e-9 or p[2] < scen3.planner.floor_z_m  # the floor clips z
            a = np.clip(bias + rng.normal(0, 1, 3), -2, 2)
            a = np.clip(a, (-36 - v) / dt, (36 - v) / dt)
            p = p + dt * v + 0.5 * dt * dt * a
            v = v + dt * a
