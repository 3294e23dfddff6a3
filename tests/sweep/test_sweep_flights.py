"""The engine and ``mavplan sweep`` on a few short flights of paper-2: order, determinism, resume, gate, errors."""

from __future__ import annotations

import json

import pytest

from mavplan.cli import main
from mavplan.mission.build import build_mission
from mavplan.sweep import campaign
from mavplan.sweep import results as res
from mavplan.sweep.draws import Range, Weather, weather_grid
from mavplan.sweep.engine import FlightError, FlightTask, fly_many
from mavplan.validate import ValidationReport

from conftest import MISSIONS

pytestmark = [pytest.mark.slow, pytest.mark.sim]
PAPER2 = str(MISSIONS / "paper-2.toml")


@pytest.fixture(scope="module")
def paper2_tasks():
    from conftest import _paper

    scenario, traj = _paper(2)
    mission = build_mission(scenario, traj)
    weathers = weather_grid(range(3), ("none", "moderate"), Range(0.0, 6.0), Range(0.0, 360.0))
    return [FlightTask("paper-2", scenario, mission, mission.params, w) for w in weathers]


@pytest.mark.link
def test_local_cluster_gives_the_serial_loops_reports_in_task_order(paper2_tasks):
    seen: list[int] = []
    serial = fly_many(paper2_tasks, scheduler="serial", batch_size=2)
    dask = fly_many(paper2_tasks, workers=2, batch_size=2, on_batch=lambda pairs: seen.extend(
        t.weather.seed for t, _ in pairs))
    assert sorted(seen) == sorted(t.weather.seed for t in paper2_tasks)
    assert all(isinstance(r, ValidationReport) for r in dask)
    assert [(r.turbulence, r.seed) for r in dask] == [(t.weather.turbulence, t.weather.seed) for t in paper2_tasks]
    assert [res.row_of("p", t.weather, r) for t, r in zip(paper2_tasks, dask)] == \
           [res.row_of("p", t.weather, r) for t, r in zip(paper2_tasks, serial)]
    # moderate turbulence really moves the flight: not the calm one's clearance
    assert dask[0].min_clearance_m != dask[3].min_clearance_m


def test_a_flight_that_cannot_start_is_a_row_not_a_lost_sweep(paper2_tasks):
    t = paper2_tasks[0]
    # paper-2 starts at 16.3 m/s ground speed heading 21.8°: an 8 m/s tailwind leaves 8.3 m/s of air, below stall
    tail = FlightTask(t.label, t.scenario, t.mission, t.params, Weather(8.0, 201.8, "none", 0))
    out = fly_many([tail, t], scheduler="serial")
    assert isinstance(out[0], FlightError) and out[0].exit_code == 9
    assert isinstance(out[1], ValidationReport)
    row = res.row_of("p", tail.weather, out[0])
    assert row["status"] == "error" and "envelope" in row["failures"]


def _sweep(out, *extra):
    return main(["sweep", PAPER2, "--seeds", "3", "--wind", "0:6", "--turbulence", "none,moderate", "--out",
                 str(out), "--scheduler", "serial", "--batch-size", "2", "--quiet", *extra])


def test_same_sweep_twice_gives_identical_rows_and_the_gate_exits_8(tmp_path, capsys):
    assert _sweep(tmp_path / "a", "--no-plots") == 0
    assert _sweep(tmp_path / "b") == 0
    a = (tmp_path / "a" / "flights.csv").read_text()
    assert a == (tmp_path / "b" / "flights.csv").read_text()
    assert (tmp_path / "a" / "table.txt").read_text() == (tmp_path / "b" / "table.txt").read_text()
    rows = res.ResultsFile(tmp_path / "a" / "flights.csv").read()
    assert [(r["turbulence"], r["seed"]) for r in rows] == [(lv, str(s)) for lv in ("none", "moderate") for s in range(3)]
    for name in ("clearance.png", "worst-tracks-paper-2.png"):
        assert (tmp_path / "b" / name).read_bytes()[:4] == b"\x89PNG"
    summary = json.loads((tmp_path / "a" / "summary.json").read_text())
    moderate = next(g for g in summary["groups"] if g["turbulence"] == "moderate")
    entered = sum(int(r["entered_box"]) for r in rows if r["turbulence"] == "moderate")
    assert moderate["flights"] == 3 and moderate["entered_box"] == entered
    assert moderate["replay"].startswith(f"mavplan validate {PAPER2} --wind ")
    # the gate: paper-2 enters obstacle-1 in moderate turbulence, never calm on these seeds
    assert entered > 0 and not any(int(r["entered_box"]) for r in rows if r["turbulence"] == "none")
    capsys.readouterr()
    assert _sweep(tmp_path / "a", "--resume", "--no-plots", "--max-p-enter", "0.01", "--gate", "estimate") == 8
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "paper-2 moderate: P(enter)" in err and "none" not in err
    # on the upper bound, 0 of 3 calm flights is not enough to show P(enter) <= 0.5 either (upper bound 0.71)
    assert _sweep(tmp_path / "a", "--resume", "--no-plots", "--max-p-enter", "0.5", "--turbulence", "none") == 8
    assert "paper-2 none: 95% upper bound of P(enter) 0.708" in capsys.readouterr().err
    assert _sweep(tmp_path / "a", "--resume", "--no-plots", "--max-p-enter", "0.75", "--turbulence", "none") == 0
    # without --resume or --force an existing sweep is refused, before anything is flown
    assert _sweep(tmp_path / "a") == 2
    assert "--resume" in capsys.readouterr().err


def test_killed_and_resumed_gives_the_same_table(tmp_path, monkeypatch):
    settings = campaign.SweepSettings(3, Range(0.0, 6.0), Range(0.0, 360.0), ("none", "moderate"))
    inputs = [campaign.load_input(PAPER2)]
    whole = campaign.run_sweep(inputs, settings, tmp_path / "whole", scheduler="serial", batch_size=2, plots=False)

    real_append, calls = res.ResultsFile.append, []

    def append_then_interrupt(self, rows):
        real_append(self, rows)
        calls.append(len(rows))
        if len(calls) == 2:
            with open(self.path, "a") as fh:
                fh.write("paper-2,moderate,1,2.3")   # Ctrl-C in the middle of writing a row
            raise KeyboardInterrupt

    monkeypatch.setattr(res.ResultsFile, "append", append_then_interrupt)
    with pytest.raises(KeyboardInterrupt):
        campaign.run_sweep(inputs, settings, tmp_path / "cut", scheduler="serial", batch_size=2, plots=False)
    kept = res.ResultsFile(tmp_path / "cut" / "flights.csv").read()
    assert len(kept) == 4
    monkeypatch.setattr(res.ResultsFile, "append", real_append)
    resumed = campaign.run_sweep(inputs, settings, tmp_path / "cut", scheduler="serial", batch_size=2, plots=False,
                                 resume=True)
    assert (resumed.flown_now, resumed.resumed) == (2, 4)
    assert resumed.table == whole.table
    assert (tmp_path / "cut" / "flights.csv").read_text() == (tmp_path / "whole" / "flights.csv").read_text()


@pytest.mark.parametrize("extra, message", [
    (["--seeds", "0"], "--seeds"), (["--wind", "9:3"], "--wind"), (["--turbulence", "calm"], "--turbulence"),
    (["--max-p-enter", "1.5"], "--max-p-enter"), (["--scheduler", "localhost"], "--scheduler"),
    (["--resume", "--force"], "--resume"),
])
def test_bad_options_are_refused_before_flying(tmp_path, capsys, extra, message):
    argv = ["sweep", PAPER2, "--out", str(tmp_path / "o"), "--quiet", *extra]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists()
