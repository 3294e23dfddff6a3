"""The tail allowance of ``plan --validate``: once every flight keeps the floor, an obstacle the flights came close to
must also keep median − Z·σ̂ (σ̂ from the MAD) of the seeded flights' clearances; growing for it never costs the
mission every flight flew clear."""

from __future__ import annotations

import math
import statistics
import tomllib
from types import SimpleNamespace

import pytest

from conftest import tower_leg_toml
from mavplan.core.scenario import scenario_from_dict
from mavplan.errors import NoSolutionError, ValidationFailed
from mavplan.sweep import until_safe
from mavplan.sweep.until_safe import APPROACH_M, _tail, plan_until_safe, tail_clearances

FLOOR = 0.5
# bench/flyable_validate.py, gen-5 at its 2 m margin: the 20 seeded flights' least clearances (m).  All kept the
# floor, yet 8 of 100 unseen seeds entered the box (median 4.65 m, std 3.55 m over those 100).
GEN5 = [1.17, 1.33, 1.52, 1.58, 1.64, 2.45, 2.46, 2.51, 2.91, 3.24,
        4.00, 4.86, 5.68, 5.82, 6.52, 9.51, 9.61, 9.98, 11.54, 14.52]


def flights(*per_obstacle: list[float]) -> list[SimpleNamespace]:
    """Flight reports as the rule reads them: ``per_obstacle[b][i]`` = flight i's least clearance to obstacle b."""
    return [SimpleNamespace(obstacles=tuple(SimpleNamespace(min_clearance_m=v) for v in row))
            for row in zip(*per_obstacle)]


def test_a_broad_spread_grows_the_margin_though_the_least_flown_kept_the_floor():
    t = _tail(flights(GEN5), 0, 2.33)
    assert min(GEN5) > FLOOR and t < -3.0   # the unseen 1-in-100 flight of this sample is about −2 m deep
    median = statistics.median(GEN5)
    assert t == pytest.approx(median - 2.33 * 1.4826 * statistics.median(abs(v - median) for v in GEN5))


def test_one_flight_far_away_does_not_inflate_the_spread():
    tight = [2.5 + 0.3 * math.sin(k) for k in range(19)]
    t_tight = _tail(flights(tight), 0, 2.33)
    t_far = _tail(flights(tight + [40.0]), 0, 2.33)
    assert t_far >= FLOOR and abs(t_far - t_tight) < 0.1
    mean, std = statistics.mean(tight + [40.0]), statistics.stdev(tight + [40.0])
    assert mean - 2.33 * std < FLOOR        # a mean − z·std rule would have grown it by some 15 m


def test_a_cluster_near_the_floor_in_the_lower_half_grows_it():
    near = [0.8, 0.9, 1.0, 1.1, 1.3, 1.5, 1.8, 2.0, 2.3, 2.6] + [3.0 + 0.2 * k for k in range(10)]
    assert min(near) > FLOOR and _tail(flights(near), 0, 2.33) < FLOOR


def test_only_obstacles_a_flight_came_close_to_are_fitted():
    close = GEN5
    far = [17.4 + 3.5 * k for k in range(20)]    # paper-2-fw's obstacle-3: 17-88 m, the plan far from it
    t = tail_clearances(flights(close, far), (min(close), min(far)), FLOOR, 2.33)
    assert t[0] < FLOOR and t[1] == math.inf
    assert _tail(flights(far), 0, 2.33) < FLOOR     # fitted, it would grow without moving the plan
    assert min(far) >= FLOOR + APPROACH_M


def test_z_0_or_too_few_flights_turn_it_off():
    assert _tail(flights(GEN5), 0, 0.0) == math.inf
    assert _tail(flights([1.0, 2.0]), 0, 2.33) == math.inf
    assert tail_clearances(flights(GEN5), (min(GEN5),), FLOOR, 0.0) == (math.inf,)


# The loop, with planning and flying replaced: which mission it returns when growing for the tail fails.
LEG = tower_leg_toml("leg", (3.0, 23.0), horizon_s=24.0, dt_s=0.3)


def _report(clear_m: float) -> SimpleNamespace:
    return SimpleNamespace(obstacles=(SimpleNamespace(min_clearance_m=clear_m),), min_clearance_m=clear_m,
                           failures=(), min_height_m=40.0, end_reason="goal", goal_miss_m=1.0, passed=True)


@pytest.fixture
def faked(monkeypatch):
    """Round k flies the clearances ``rounds[k]`` (calm first); a round listed as None has no plan."""
    state = {"rounds": [], "margins": []}

    def fake_plan(scenario, **_):
        state["margins"].append(scenario.margin_of(0))
        if state["rounds"][len(state["margins"]) - 1] is None:
            raise NoSolutionError("leg: proved infeasible")
        return SimpleNamespace(n=len(state["margins"]))

    def fake_fly(tasks, **_):
        values = state["rounds"][len(state["margins"]) - 1]
        return [_report(v) for v in values]

    monkeypatch.setattr(until_safe, "plan", fake_plan)
    monkeypatch.setattr(until_safe, "fly_many", fake_fly)
    return state


def _run(**kw):
    return plan_until_safe(scenario_from_dict(tomllib.loads(LEG)), lambda s, t: SimpleNamespace(params=(), plan=t),
                           seeds=20, floor_m=FLOOR, quiet=True, **kw)


def test_the_tail_grows_the_margin_and_the_next_round_meets_it(faked):
    faked["rounds"] = [[1.4] + GEN5, [6.0] + [v + 4.6 for v in GEN5]]
    res = _run()
    assert faked["margins"] == [2.0, pytest.approx(6.1)]   # 2 + (0.5 + 3.56), up to 0.1 m and res.tail_met and res.chosen == -1
    assert res.mission.plan.n == 2 and not res.rounds[0].tail_met and res.rounds[0].passed


def test_when_growing_for_the_tail_leaves_no_plan_half_the_growth_is_tried(faked):
    faked["rounds"] = [[1.4] + GEN5, None, [6.0] + [v + 4.6 for v in GEN5]]
    res = _run()
    assert faked["margins"] == [2.0, pytest.approx(6.1), pytest.approx(4.1)]   # 2 + 4.1, then 2 + 2.1
    assert res.tail_met and res.mission.plan.n == 3 and res.margins_m == (pytest.approx(4.1),)


def test_when_no_growth_for_the_tail_gives_a_plan_the_all_clear_mission_is_kept(faked):
    faked["rounds"] = [[1.4] + GEN5] + [None] * 7
    res = _run()
    assert faked["margins"] == [2.0] + [pytest.approx(2.0 + d) for d in (4.1, 2.1, 1.1, 0.6, 0.3, 0.2, 0.1)]
    assert res.mission.plan.n == 1 and res.margins_m == (2.0,) and not res.tail_met and res.chosen == 0
    assert res.scenario.margin_of(0) == 2.0


def test_tail_z_0_returns_the_first_all_clear_round(faked):
    faked["rounds"] = [[1.4] + GEN5]
    res = _run(tail_z=0.0)
    assert faked["margins"] == [2.0] and res.tail_met


def test_a_flight_that_enters_is_still_grown_for_and_never_kept(faked):
    faked["rounds"] = [[1.4] + [-1.0] + GEN5[1:], None]
    with pytest.raises(ValidationFailed, match="no mission can be made"):
        _run()
    assert faked["margins"] == [2.0, pytest.approx(3.5)]    # the least flown excursion, not the tail
