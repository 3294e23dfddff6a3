"""A sweep campaign: inputs → seeded flight tasks → ``fly_many`` → ``flights.csv``, ``summary.json``, the table,
the pictures.  ``mavplan sweep`` is a thin layer over ``run_sweep``.

Output folder ``out``: ``flights.csv`` (one row per flight, ``mavplan.sweep.results``), ``summary.json``,
``table.txt`` (the printed table), ``clearance.png`` (histogram per level) and ``worst-tracks-<label>.png``
(the 20 worst flights of each input over its boxes).
"""

from __future__ import annotations

import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mavplan.core.files import write_atomic
from mavplan.flight.fly import params_from
from mavplan.io.mission_file import read_mission
from mavplan.io.parm import read_params
from mavplan.mission.build import build_mission, load_saved_plan
from mavplan.plan.solve import plan
from mavplan.plot.sweep_plot import clearance_histograms, worst_tracks
from mavplan.core.scenario import Scenario, load_scenario
from mavplan.errors import InputError, MavplanError
from mavplan.mission.items import Mission
from mavplan.sweep import results as res
from mavplan.sweep.draws import Range, draw_weather
from mavplan.sweep.engine import FlightTask, default_workers, fly_many, fly_tracks
from mavplan.sweep.stats import GroupStats, format_table, gate, group_stats

WORST_TRACKS = 20


@dataclass(frozen=True)
class SweepInput:
    """One scenario/mission to sweep.  ``replay_args``: what ``mavplan validate`` needs to fly it again."""

    label: str
    scenario: Scenario
    mission: Mission
    params: tuple[tuple[str, float], ...]
    replay_args: tuple[str, ...]


@dataclass(frozen=True)
class SweepSettings:
    seeds: int
    wind_m_s: Range
    wind_dir_deg: Range
    levels: tuple[str, ...]


def load_input(path: str | Path, *, scenario_file: str | None = None, params_file: str | None = None,
               time_limit_s: float = 60.0) -> SweepInput:
    """A scenario (.toml: planned, then the default mission), a plan.json, or a mission file with ``scenario_file``."""
    path = Path(path)
    suffix = path.suffix.lower()
    replay = [str(path)]
    params: tuple[tuple[str, float], ...] = ()
    if suffix == ".toml":
        scenario = load_scenario(path)
        mission = build_mission(scenario, plan(scenario, time_limit_s=time_limit_s, quiet=True))
        if time_limit_s != 60.0:
            replay += ["--time-limit", f"{time_limit_s:g}"]
    elif suffix == ".json":
        saved = load_saved_plan(path)  # its mission as exported: built with the options the file carries
        scenario, mission = saved.scenario, build_mission(saved.scenario, saved.trajectory, saved.options_for())
    else:
        if not scenario_file:
            raise InputError(f"{path}: a mission file needs --scenario S.toml (the boxes, start and goal it flies)")
        scenario = load_scenario(scenario_file)
        mission = read_mission(path)
        replay += ["--scenario", str(scenario_file)]
    if params_file:
        params = read_params(params_file)
        try:
            params_from(params)
        except InputError as exc:
            raise InputError(f"{params_file}: {exc}") from None
        replay += ["--params", str(params_file)]
    else:
        params = tuple(mission.params)
    return SweepInput(path.stem, scenario, mission, params, tuple(replay))


def tasks_for(inputs: list[SweepInput], s: SweepSettings) -> list[FlightTask]:
    """Every flight: input × level × seed 0..seeds-1 (the seed fixes the wind and the turbulence)."""
    return [FlightTask(i.label, i.scenario, i.mission, i.params, draw_weather(seed, level, s.wind_m_s, s.wind_dir_deg))
            for i in inputs for level in s.levels for seed in range(s.seeds)]


def _key(t: FlightTask) -> res.Key:
    return t.label, t.weather.turbulence, t.weather.seed


@dataclass(frozen=True)
class SweepOutcome:
    groups: tuple[GroupStats, ...]
    table: str
    gate_failures: tuple[str, ...]
    flown_now: int
    resumed: int


def run_sweep(inputs: list[SweepInput], settings: SweepSettings, out: str | Path, *, workers: int | None = None,
              scheduler: str | None = None, batch_size: int | None = None, resume: bool = False,
              force: bool = False, max_p_enter: float | None = None, gate_on: str = "upper", plots: bool = True,
              progress: bool = False) -> SweepOutcome:
    """Fly the sweep into ``out`` and return the table; see the module docstring for the files written."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: is a file, not a folder")
    labels = [i.label for i in inputs]
    if len(set(labels)) != len(labels):
        raise InputError("two inputs have the same name (" + ", ".join(labels) + "); rename one file")
    results = res.ResultsFile(out / "flights.csv")
    tasks = tasks_for(inputs, settings)
    expected = {_key(t): t.weather for t in tasks}
    done: dict[res.Key, dict[str, str]] = {}
    if resume:
        done = res.check_resumed(results.read(), expected, results.path)
    elif results.path.exists() and not force:
        raise InputError(f"{results.path}: already exists; --resume to continue that sweep, or --force to start again")
    made = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    fresh = not resume or not results.path.exists()
    if fresh:
        results.start()
    todo = [t for t in tasks if _key(t) not in done]
    if progress and done:
        print(f"sweep: resuming, {len(tasks) - len(todo)} of {len(tasks)} flights already in {results.path}",
              file=sys.stderr)

    def on_batch(pairs: list[tuple[FlightTask, Any]]) -> None:
        rows = [res.row_of(t.label, t.weather, r) for t, r in pairs]
        results.append(rows)
        for row in rows:
            done[res.key_of(row)] = row

    t0 = time.perf_counter()
    try:
        fly_many(todo, workers=workers, scheduler=scheduler, batch_size=batch_size, progress=progress,
                 on_batch=on_batch)
    except KeyboardInterrupt:
        print(f"sweep: interrupted; {len(done)} flights are kept in {results.path} (run again with --resume)",
              file=sys.stderr)
        raise
    except MavplanError:
        if fresh and not done:   # e.g. a scheduler that cannot be reached: no half-made sweep is left behind
            results.path.unlink(missing_ok=True)
            if made and not any(out.iterdir()):
                out.rmdir()
        raise
    wall = time.perf_counter() - t0
    all_rows = results.read()
    results.finish(all_rows)   # sorted: the same sweep gives the same bytes, resumed or not
    rows = [done[_key(t)] for t in tasks]
    by_label = {i.label: i for i in inputs}
    groups = [group_stats(rows, i.label, level, list(i.replay_args)) for i in inputs for level in settings.levels]
    table = format_table(groups)
    failures = gate(groups, max_p_enter, gate_on) if max_p_enter is not None else []
    summary = {
        "inputs": [{"label": i.label, "scenario": i.scenario.name, "replay": list(i.replay_args)} for i in inputs],
        "seeds": settings.seeds,
        "turbulence": list(settings.levels),
        "wind_m_s": {"distribution": "uniform", "lo": settings.wind_m_s.lo, "hi": settings.wind_m_s.hi,
                     "rounded_to": 0.01},
        "wind_from_deg": {"distribution": "uniform", "lo": settings.wind_dir_deg.lo, "hi": settings.wind_dir_deg.hi,
                          "rounded_to": 0.1},
        "confidence": 0.95, "interval": "Clopper-Pearson",
        "groups": [g.to_dict() for g in groups],
        "gate": None if max_p_enter is None else {"max_p_enter": max_p_enter, "on": gate_on,
                                                  "passed": not failures, "failures": failures},
        "run": {"flights": len(tasks), "flown_now": len(todo), "resumed": len(tasks) - len(todo),
                "wall_time_s": round(wall, 3), "scheduler": scheduler or "local",
                "workers": (workers or default_workers()) if scheduler is None else None},
    }
    write_atomic(out / "summary.json", json.dumps(summary, indent=1) + "\n", force=True)
    write_atomic(out / "table.txt", table + "\n", force=True)
    if plots:
        _pictures(out, inputs, tasks, rows, settings, by_label, scheduler)
    return SweepOutcome(tuple(groups), table, tuple(failures), len(todo), len(tasks) - len(todo))


def _pictures(out: Path, inputs: list[SweepInput], tasks: list[FlightTask], rows: list[dict[str, str]],
              settings: SweepSettings, by_label: dict[str, SweepInput], scheduler: str | None) -> None:
    write_atomic(out / "clearance.png", clearance_histograms(rows, [i.label for i in inputs], settings.levels),
                 force=True)
    task_of = {_key(t): t for t in tasks}
    for inp in inputs:
        mine = [r for r in rows if r["scenario"] == inp.label and r["status"] != "error"]
        mine.sort(key=lambda r: (float(r["min_clearance_m"]), r["turbulence"], int(r["seed"])))
        worst = [task_of[res.key_of(r)] for r in mine[:WORST_TRACKS]]
        # re-flown here (deterministic from the seed) rather than carried back from every flight of the sweep
        tracks = fly_tracks(worst, scheduler=scheduler or "serial")
        drawn = [(tr, f"{r['turbulence']} s{r['seed']} {float(r['min_clearance_m']):+.1f} m")
                 for tr, r in zip(tracks, mine) if isinstance(tr, np.ndarray)]
        write_atomic(out / f"worst-tracks-{inp.label}.png", worst_tracks(inp.scenario, drawn), force=True)


def check_threshold(value: float | None) -> None:
    if value is not None and not (math.isfinite(value) and 0.0 <= value <= 1.0):
        raise InputError(f"--max-p-enter must be a probability within 0..1, got {value}")
