"""The speed-dependent sink limit (``vehicle.sink_rate_at_airspeed_min_m_s``): the planner's plans never sink
faster than ``Vehicle.sink_limit_m_s`` at their horizontal speed, in the exact search and in HiGHS's MILP (which
agree on the model's optimum); the key changes a plan only where the line binds; a start beyond the line is
refused with exit 9."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from mavplan.cli import main
from mavplan.core.scenario import Scenario, check_start_envelope, load_scenario, scenario_from_dict
from mavplan.plan import envelope as env
from mavplan.plan import model as milp
from mavplan.plan import search as branch
from mavplan.plan import verify
from mavplan.plan.solve import plan, reachability_check, run_highs

from plan.test_envelope import small  # noqa: E402  (tests/ is on sys.path under pytest)

MISSIONS = Path(__file__).resolve().parents[2] / "missions"
FW = dict(airspeed_min_m_s=12.0, airspeed_max_m_s=18.0, climb_rate_max_m_s=2.0, sink_rate_max_m_s=3.0,
          bank_max_deg=25.0)
LINE = dict(sink_rate_at_airspeed_min_m_s=1.0)  # 1.0 m/s at 12 m/s up to 3.0 at 18 m/s


def descent(seed: int, **vehicle) -> Scenario:
    """``small(seed)`` descending 10 m (z 24 -> 14) past a tall box, with the envelope ``FW`` and ``vehicle``."""
    d = small(seed, **FW, **vehicle)
    d["start"]["pos_m"][2] = 24.0
    d["goal"]["pos_m"][2] = 14.0
    d["obstacles"][0]["max_m"][2] = 60.0
    return scenario_from_dict(d)


def sink_excess(s: Scenario, vel: np.ndarray) -> float:
    """The most any step k ≥ 1 of velocities (N+1, 3) sinks beyond the vehicle's limit at its horizontal speed."""
    h = np.hypot(vel[:, 0], vel[:, 1])
    return max(-vel[k, 2] - s.vehicle.sink_limit_m_s(float(h[k])) for k in range(1, vel.shape[0]))


def test_the_sink_rows_are_inner_and_exact_at_a_sector_centre():
    s = descent(4, **LINE)
    lim = env.limits(s)
    assert lim.sink_coupled and lim.sink_per_speed == pytest.approx(2.0 / 6.0)
    rng = np.random.default_rng(0)
    vel = np.column_stack([rng.uniform(-18, 18, (3000, 2)), rng.uniform(-3.0, 0.0, 3000)])
    vel = vel[np.hypot(vel[:, 0], vel[:, 1]) <= 18.0]
    short = env.sector_shortfall(lim, vel[:, :2], np.zeros((len(vel) - 1, 2)), vel[:, 2])
    ok = short[1:] <= 0
    assert 100 < ok.sum() < len(ok) - 100
    h = np.hypot(vel[1:, 0], vel[1:, 1])[ok]
    limit = np.array([s.vehicle.sink_limit_m_s(float(v)) for v in h])
    assert np.all(-vel[1:, 2][ok] <= limit + 1e-9)  # never beyond the line
    # at a sector centre the row is the line itself: a step just inside it passes, just beyond it does not
    for speed in (12.5, 15.0, 17.5):
        sink = s.vehicle.sink_limit_m_s(speed)
        for dz, passes in ((1e-3, True), (-1e-3, False)):
            v = np.array([[0.0, 12.5, 0.0], [speed, 0.0, -sink + dz]])
            assert bool(env.sector_shortfall(lim, v[:, :2], np.zeros((1, 2)), v[:, 2])[1] <= 0) is passes


def test_search_and_milp_keep_the_line_and_agree():
    s = descent(3, **LINE)
    steps = reachability_check(s)
    ours = branch.search(s, steps, 60.0)
    res = run_highs(milp.build(s, "mavplan", arrival_steps=steps), 60.0)
    assert ours.proven and res.status == "optimal"
    assert ours.objective == pytest.approx(res.objective, rel=2e-4, abs=1e-6)
    for traj in (plan(s, time_limit_s=60, quiet=True), plan(s, time_limit_s=60, formulation="paper", quiet=True)):
        assert verify.verify(s, traj).ok
        assert sink_excess(s, traj.vel_m_s) <= 1e-6
    _, vel, _ = milp.Layout.unpack(milp.build(s, "mavplan", arrival_steps=steps).layout, res.x)
    assert sink_excess(s, vel) <= 1e-6


def test_the_line_changes_the_plan_only_where_it_binds():
    # seed 3 descends fast at a slow speed without the line: with it, it costs more and keeps it
    free, held = (plan(descent(3, **kw), time_limit_s=60, quiet=True) for kw in ({}, LINE))
    assert sink_excess(descent(3, **LINE), free.vel_m_s) > 0.1
    assert held.objective > free.objective + 0.1
    # seed 2's plan keeps the line anyway: the same plan
    free, held = (plan(descent(2, **kw), time_limit_s=60, quiet=True) for kw in ({}, LINE))
    assert sink_excess(descent(2, **LINE), free.vel_m_s) <= 0.0
    assert held.objective == pytest.approx(free.objective, rel=1e-6)
    np.testing.assert_allclose(held.pos_m, free.pos_m, atol=1e-3)


def test_a_start_sinking_faster_than_the_line_is_refused_with_exit_9(tmp_path, capsys):
    # 16.2 m/s: the line allows 0.8 + 0.2 x 4.16 = 1.63 m/s; the start sinks 1.7 (under the top 2.8)
    text = (MISSIONS / "paper-2-fw.toml").read_text().replace("vel_m_s = [6.0, 15.0, 2.0]", "vel_m_s = [6.0, 15.0, -1.7]")
    path = tmp_path / "sinking.toml"
    path.write_text(text)
    assert load_scenario(path).vehicle.sink_limit_m_s(math.hypot(6.0, 15.0)) < 1.7
    assert main(["plan", str(path), "--time-limit", "5", "--quiet"]) == 9
    assert "sink" in capsys.readouterr().err
    path.write_text(text.replace("-1.7]", "-1.5]"))  # inside the line: the start is accepted
    check_start_envelope(load_scenario(path))
