"""plan.json round trip: the trajectory and the scenario it solves come back unchanged."""

import json

import numpy as np
import pytest

from mavplan.errors import InputError
from mavplan.core.scenario import load_scenario
from mavplan.core.trajectory import Trajectory, load_plan, plan_to_json

from conftest import MISSIONS


def _straight(n=10, dt=0.5):
    t = np.arange(n + 1) * dt
    vel = np.tile([10.0, 0.0, 0.0], (n + 1, 1))
    pos = np.column_stack([10.0 * t, np.zeros(n + 1), np.full(n + 1, 5.0)])
    return Trajectory(t, pos, vel, np.zeros((n, 3)), n, dt, 0.0, 0.0, 0.1, "optimal")


def test_plan_json_round_trip(tmp_path):
    scenario = load_scenario(MISSIONS / "paper-2.toml")
    traj = _straight()
    f = tmp_path / "plan.json"
    f.write_text(plan_to_json(scenario, traj))
    s2, t2 = load_plan(f)
    assert s2.to_dict() == scenario.to_dict()
    np.testing.assert_array_equal(t2.pos_m, traj.pos_m)
    assert t2.arrival_step == traj.arrival_step and t2.status == "optimal"


def test_plan_json_errors_name_the_problem(tmp_path):
    f = tmp_path / "plan.json"
    f.write_text("{not json")
    with pytest.raises(InputError, match="malformed JSON"):
        load_plan(f)
    doc = json.loads(plan_to_json(load_scenario(MISSIONS / "paper-1.toml"), _straight()))
    doc["pos_m"][3][1] = None
    f.write_text(json.dumps(doc))
    with pytest.raises(InputError, match="plan.json"):
        load_plan(f)
    with pytest.raises(InputError, match="no such plan file"):
        load_plan(tmp_path / "missing.json")


@pytest.mark.parametrize("value", [1.5, "3", True, None])
def test_arrival_step_must_be_a_whole_step(tmp_path, value):
    # 1.5 used to be read as step 1 by int(), so the error later blamed a goal 'missed' at step 1
    doc = json.loads(plan_to_json(load_scenario(MISSIONS / "paper-1.toml"), _straight()))
    doc["arrival_step"] = value
    f = tmp_path / "plan.json"
    f.write_text(json.dumps(doc))
    with pytest.raises(InputError, match=r"plan.json: arrival_step must be a whole step number"):
        load_plan(f)
