"""``mavplan plan --upload URL``: the link is checked (heartbeat) before the solve, and a failed upload keeps
the plan written with --json."""

from __future__ import annotations

import json
import time
from dataclasses import replace

import pytest

from mavplan.cli import main
from mavplan.link.testing.fake_vehicle import FakeVehicle, FakeVehicleConfig
from mavplan.link.transport import free_port
from mavplan.plan import solve

pytestmark = [pytest.mark.link, pytest.mark.slow]

QUICK = FakeVehicleConfig(request_interval_s=0.05, cancel_after_s=1.0, heartbeat_interval_s=0.2)
FAST = ["--timeout-s", "0.2", "--item-timeout-s", "0.05", "--retries", "3", "--heartbeat-timeout-s", "3"]
PAPER_1 = "missions/paper-1.toml"


def test_no_vehicle_fails_before_the_solve(tmp_path, monkeypatch, capsys):
    solved = []
    monkeypatch.setattr(solve, "plan", lambda *a, **k: solved.append(1))
    out = tmp_path / "p.json"
    t0 = time.monotonic()
    code = main(["plan", PAPER_1, "--json", str(out), "--upload", f"udpout:127.0.0.1:{free_port()}",
                 "--heartbeat-timeout-s", "1", "--quiet"])
    assert code == 6 and solved == [] and not out.exists()
    assert time.monotonic() - t0 < 10
    err = capsys.readouterr().err
    assert err.startswith("mavplan: error:") and "no autopilot heartbeat in 1 s" in err


def test_a_failed_upload_keeps_the_plan(tmp_path, monkeypatch, paper_plan_of, capsys):
    _, traj = paper_plan_of(1)
    monkeypatch.setattr(solve, "plan", lambda *a, **k: traj)
    out = tmp_path / "p.json"
    with FakeVehicle.udp(replace(QUICK, nack_result=5, nack_at_seq=3)) as v:
        code = main(["plan", PAPER_1, "--json", str(out), "--upload", v.url, *FAST, "--quiet"])
    assert code in (6, 7)
    assert json.loads(out.read_text())["arrival_step"] == traj.arrival_step
    assert "MAV_MISSION_INVALID" in capsys.readouterr().err


def test_plan_upload_reads_the_vehicle_parameters_first(tmp_path, monkeypatch, paper_plan_of, capsys):
    _, traj = paper_plan_of(1)
    monkeypatch.setattr(solve, "plan", lambda *a, **k: traj)
    with FakeVehicle.udp(QUICK) as v:
        assert main(["plan", PAPER_1, "--upload", v.url, *FAST]) == 0
    err = capsys.readouterr().err
    (warning,) = [line for line in err.splitlines() if line.startswith("mavplan: warning:")]
    assert "differ from the mission's parameters" in warning and "WP_RADIUS 90 (mission:" in warning
    assert "the mission assumes those settings: set them with --set-params" in warning
