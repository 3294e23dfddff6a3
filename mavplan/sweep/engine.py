"""The many-flights engine: ``fly_many(tasks)`` flies seeded flights on Dask and returns their verdicts.

One ``FlightTask`` is (label, scenario, mission, parameters, weather); flying it is one call of
``mavplan.validate.fly_and_judge`` (``fly_mission`` then ``validate_flight``), so a flight here is judged
exactly as ``mavplan validate`` judges it.  Tasks go to the workers in batches (one Dask
task per batch keeps the scheduler's ~1 ms per task small against flights of ~0.1–1 s); a batch lost with a
killed worker is run again (``retries``).  ``on_batch`` sees each batch as it finishes, so a caller can append
results to a file and keep them when the sweep is interrupted.

Where it runs (``scheduler``): ``None`` a ``LocalCluster`` of ``workers`` processes (default one per core),
one thread each (JSBSim and the controller are single-threaded Python); ``"tcp://HOST:8786"`` an existing
cluster (its workers need mavplan installed, the same version); ``"serial"`` a plain loop in this process, no
Dask at all (the baseline the benchmark compares with).
"""

from __future__ import annotations

import dataclasses
import math
import os
import sys
import time
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from mavplan.core.scenario import Scenario
from mavplan.errors import InputError, MavplanError
from mavplan.flight.fly import fly_mission
from mavplan.mission.items import Mission
from mavplan.sweep.draws import Weather
from mavplan.validate import ValidationReport, fly_and_judge

RETRIES = 3
"""How often a batch is run again when its worker dies (Dask ``retries=``)."""
TRACK_HZ = 10.0
"""Rate of the tracks ``fly_tracks`` returns (the 100 Hz log thinned) — enough to draw them."""


@dataclass(frozen=True)
class FlightTask:
    """One flight: ``label`` names the scenario/mission in the tables; ``params`` the ArduPilot parameters."""

    label: str
    scenario: Scenario
    mission: Mission
    params: tuple[tuple[str, float], ...]
    weather: Weather


@dataclass(frozen=True)
class FlightError:
    """A flight that could not be flown (e.g. ``EnvelopeError``: no trim at the start in this wind).

    ``exit_code`` is the error's (``mavplan.errors``); ``message`` its one line.
    """

    kind: str
    message: str
    exit_code: int


def _light(report: ValidationReport) -> ValidationReport:
    """The report without its time series (~60 kB a flight), which the tables do not need."""
    return dataclasses.replace(report, t_s=np.zeros(0), clearance_m=np.zeros(0), acc_m_s2=np.zeros((0, 3)))


def _fly_one(task: FlightTask, keep_series: bool) -> ValidationReport | FlightError:
    w = task.weather
    try:
        report = fly_and_judge(task.scenario, task.mission, task.params or None, wind_m_s=w.wind_m_s,
                               wind_from_deg=w.wind_from_deg, turbulence=w.turbulence, seed=w.seed)
    except MavplanError as exc:  # this flight cannot be flown: a row saying why, not a lost sweep
        return FlightError(type(exc).__name__, str(exc), exc.exit_code)
    return report if keep_series else _light(report)


def _judge_batch(batch: list[FlightTask], keep_series: bool = False) -> list[ValidationReport | FlightError]:
    """A worker's job: fly a batch of tasks in order (a top-level function, so Dask pickles it by name)."""
    return [_fly_one(t, keep_series) for t in batch]


def _track_batch(batch: list[FlightTask]) -> list[np.ndarray | FlightError]:
    """A worker's job: the flown tracks (M, 3) ENU metres at ``TRACK_HZ`` of a batch of tasks."""
    out: list[np.ndarray | FlightError] = []
    for t in batch:
        w = t.weather
        try:
            log = fly_mission(t.scenario, t.mission, t.params or None, wind_m_s=w.wind_m_s,
                              wind_from_deg=w.wind_from_deg, turbulence=w.turbulence, seed=w.seed)
        except MavplanError as exc:
            out.append(FlightError(type(exc).__name__, str(exc), exc.exit_code))
            continue
        step = max(1, int(round(float(1.0 / np.median(np.diff(log.t_s))) / TRACK_HZ))) if len(log.t_s) > 1 else 1
        out.append(np.asarray(log.pos_m, float)[::step].copy())
    return out


def default_workers() -> int:
    """One worker process per core this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def default_batch_size(n_tasks: int, workers: int) -> int:
    """About 8 batches per worker (load balance, and little lost work on a kill), at most 25 flights each."""
    return max(1, min(25, math.ceil(n_tasks / max(1, 8 * workers))))


class Progress:
    """One line on stderr, redrawn: flights done, failures so far, rate and ETA."""

    def __init__(self, total: int, enabled: bool, label: str = "sweep") -> None:
        self.total, self.enabled, self.label = total, enabled, label
        self.done = self.failed = self.errors = 0
        self.t0 = time.perf_counter()
        self._last = 0.0

    def restart(self) -> None:
        """Count the rate from now (after a cluster has started)."""
        self.t0 = time.perf_counter()

    def update(self, results: list[Any]) -> None:
        self.done += len(results)
        self.failed += sum(1 for r in results if isinstance(r, ValidationReport) and not r.passed)
        self.errors += sum(1 for r in results if isinstance(r, FlightError))
        now = time.perf_counter()
        if self.enabled and (now - self._last > 0.5 or self.done >= self.total):
            self._last = now
            print("\r" + self.line(now), end="", file=sys.stderr, flush=True)

    def line(self, now: float | None = None) -> str:
        el = (time.perf_counter() if now is None else now) - self.t0
        rate = self.done / el if el > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else math.inf
        eta_s = "—" if not math.isfinite(eta) else f"{int(eta // 60)} m {int(eta % 60):02d} s"
        err = f", {self.errors} not flyable" if self.errors else ""
        return (f"{self.label}: {self.done}/{self.total} flights, {self.failed} failed{err}, "
                f"{rate:.1f} flights/s, ETA {eta_s}   ")

    def close(self) -> None:
        if self.enabled:
            print(file=sys.stderr, flush=True)


def _batches(tasks: Sequence[Any], size: int) -> list[list[Any]]:
    return [list(tasks[i:i + size]) for i in range(0, len(tasks), size)]


def _check(workers: int | None, scheduler: str | None, batch_size: int | None) -> None:
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise InputError(f"--workers must be a whole number >= 1, got {workers!r}")
    if batch_size is not None and (not isinstance(batch_size, int) or batch_size < 1):
        raise InputError(f"batch size must be a whole number >= 1, got {batch_size!r}")
    if scheduler is not None and scheduler != "serial" and "://" not in scheduler:
        raise InputError(f"--scheduler takes a Dask address such as tcp://HOST:8786 (or 'serial'), got {scheduler!r}")


def _run(job: Callable[..., list[Any]], tasks: Sequence[Any], *, workers: int | None, scheduler: str | None,
         batch_size: int | None, progress: bool, on_batch: Callable[[list[tuple[Any, Any]]], None] | None,
         label: str, job_kwargs: dict[str, Any] | None = None) -> list[Any]:
    """Run ``job`` on batches of ``tasks`` where ``scheduler`` says; results in the order of ``tasks``."""
    _check(workers, scheduler, batch_size)
    tasks = list(tasks)
    if not tasks:
        return []
    kw = job_kwargs or {}
    n_workers = workers or default_workers()
    batches = _batches(tasks, batch_size or default_batch_size(len(tasks), n_workers))
    results: list[list[Any] | None] = [None] * len(batches)
    bar = Progress(len(tasks), progress, label)

    def finished(i: int, res: list[Any]) -> None:
        results[i] = res
        bar.update(res)
        if on_batch is not None:
            on_batch(list(zip(batches[i], res)))

    try:
        if scheduler == "serial":
            for i, b in enumerate(batches):
                finished(i, job(b, **kw))
        else:
            _on_dask(job, batches, kw, n_workers, scheduler, finished, bar.restart)
    finally:
        bar.close()
    return [r for res in results for r in (res or [])]


def _on_dask(job: Callable[..., list[Any]], batches: list[list[Any]], kw: dict[str, Any], n_workers: int,
             scheduler: str | None, finished: Callable[[int, list[Any]], None], ready: Callable[[], None]) -> None:
    # dask.distributed is imported here, not at the top: `import mavplan` (and every other command) stays light.
    import logging

    from distributed import Client, LocalCluster, as_completed

    cluster = None
    try:
        if scheduler is None:
            cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None, silence_logs=logging.ERROR)
            client = Client(cluster)
        else:
            try:
                client = Client(scheduler, timeout="10s")
            except (OSError, TimeoutError) as exc:
                raise InputError(f"--scheduler {scheduler}: no Dask scheduler answers there ({exc})") from None
        ready()
        try:
            futures = client.map(job, batches, **kw, retries=RETRIES, pure=False)
            index = {f.key: i for i, f in enumerate(futures)}
            try:
                for fut, res in as_completed(futures, with_results=True):
                    finished(index[fut.key], res)
            except BaseException:
                client.cancel(futures)
                raise
        finally:
            client.close()
    finally:
        if cluster is not None:
            cluster.close()


def fly_many(tasks: Sequence[FlightTask], *, workers: int | None = None, scheduler: str | None = None,
             batch_size: int | None = None, progress: bool = False,
             on_batch: Callable[[list[tuple[FlightTask, ValidationReport]]], None] | None = None,
             keep_series: bool = False) -> list[ValidationReport]:
    """Fly every task and return their ``ValidationReport`` in the order of ``tasks``.

    ``workers``: processes of the local cluster (default one per core); ``scheduler``: ``None`` (local
    cluster), a Dask address ``tcp://HOST:8786`` (an existing cluster), or ``"serial"`` (a plain loop here).
    ``batch_size``: flights per Dask task (default ~8 batches per worker, ≤ 25 flights).  ``progress``: a bar
    on stderr.  ``on_batch``: called in this process with ``[(task, report), ...]`` as each batch finishes.
    A flight that cannot be flown (no trim at the start in that wind, …) gives a ``FlightError`` in its place,
    not an exception.  ``keep_series``: keep the reports' time series (``t_s``, ``clearance_m``, ``acc_m_s2``),
    left out by default to keep results small.
    """
    return _run(_judge_batch, tasks, workers=workers, scheduler=scheduler, batch_size=batch_size,
                progress=progress, on_batch=on_batch, label="flights", job_kwargs={"keep_series": keep_series})


def fly_tracks(tasks: Sequence[FlightTask], *, workers: int | None = None,
               scheduler: str | None = None) -> list[np.ndarray | FlightError]:
    """The flown tracks (M, 3) of ``tasks`` (ENU metres, ``TRACK_HZ``), in order: the flights replayed for plots."""
    return _run(_track_batch, tasks, workers=workers, scheduler=scheduler, batch_size=None, progress=False,
                on_batch=None, label="tracks")
