"""``mavplan plan SCEN --validate``: fly before writing, grow the margin of the box a flight came too close to."""

from __future__ import annotations

import json

import pytest

from mavplan.cli import main
from mavplan.sweep.until_safe import validation_weathers

from conftest import MISSIONS

pytestmark = [pytest.mark.slow, pytest.mark.sim]
PAPER2 = str(MISSIONS / "paper-2.toml")


def _plan(tmp_path, *extra):
    return main(["plan", PAPER2, "--validate", "--wind", "5", "--turbulence", "none", "--seeds", "4",
                 "--scheduler", "serial", "--waypoints", str(tmp_path / "m.waypoints"), "--params",
                 str(tmp_path / "m.parm"), "--json", str(tmp_path / "plan.json"), *extra])


def test_validate_grows_the_margin_until_every_flight_keeps_the_floor(tmp_path, capsys):
    assert _plan(tmp_path) == 0
    err = capsys.readouterr().err
    rounds = [line for line in err.splitlines() if "validation round" in line]
    # paper-2 with 5 m/s from 248.5° (seed 3) keeps only +0.23 m to obstacle-1 with the 2 m margin: it grows
    assert len(rounds) >= 2 and "obstacle-1 2.00 m" in rounds[0] and "obstacle-1 2.00 m" not in rounds[-1]
    assert "flown-safe after" in err
    saved = json.loads((tmp_path / "plan.json").read_text())
    margins = {b["name"]: b.get("margin_m") for b in saved["scenario"]["obstacles"]}
    assert margins["obstacle-1"] > 2.0 and margins["obstacle-2"] is None
    # an independent check: the written mission, flown again by `mavplan validate` in the worst weather, keeps the floor
    worst = validation_weathers(5.0, "none", 4)[4]
    assert worst.seed == 3
    report = tmp_path / "r.json"
    assert main(["validate", str(tmp_path / "m.waypoints"), "--scenario", PAPER2, "--params", str(tmp_path / "m.parm"),
                 "--wind", "5", "--wind-dir-deg", f"{worst.wind_from_deg:g}", "--seed", "3", "--report", str(report),
                 "--quiet"]) == 0
    assert json.loads(report.read_text())["min_clearance_m"] >= 0.5


def test_no_mission_passes_in_the_rounds_given_exits_8_and_writes_nothing(tmp_path, capsys):
    assert _plan(tmp_path, "--validate-rounds", "1") == 8
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.startswith("mavplan: error: paper-2: no mission passes its validation flights in 1 rounds")
    assert "obstacle-1 2.00 m" in err and "+0.23 m" in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("extra, message", [
    (["--seeds", "-1"], "--seeds"), (["--wind", "40"], "--wind"), (["--validate-rounds", "0"], "--validate-rounds"),
    (["--clearance-floor-m", "-1"], "--clearance-floor-m"),
])
def test_bad_validate_options(tmp_path, capsys, extra, message):
    assert _plan(tmp_path, *extra) == 2
    err = capsys.readouterr().err
    assert message in err.splitlines()[-1]
    assert list(tmp_path.iterdir()) == []
