"""The sweep's results file: one CSV row per flight, appended per batch, read back to resume.

Rows carry no timing (wall time, real-time factor), so the same sweep run twice writes the same bytes: while it
runs rows are appended in the order batches finish; when it ends the file is rewritten sorted by (scenario,
turbulence level, seed).  ``--resume`` reads the rows there, skips those flights, and refuses a file whose
rows were drawn with other wind settings.  A last line cut short by an interrupt is dropped on reading.
"""

from __future__ import annotations

import csv
import io
import os
from pathlib import Path
from typing import Any, Iterable

from mavplan.core.files import write_atomic
from mavplan.errors import InputError
from mavplan.sweep.draws import LEVELS, Weather
from mavplan.validate import ValidationReport

COLUMNS = (
    "scenario", "turbulence", "seed", "wind_m_s", "wind_from_deg", "status", "entered_box", "min_clearance_m",
    "closest_obstacle", "goal_miss_m", "min_height_m", "end_reason", "airspeed_min_m_s", "airspeed_max_m_s",
    "p99_abs_acc_x_m_s2", "p99_abs_acc_y_m_s2", "p99_abs_acc_z_m_s2", "sim_time_s", "obstacle_clearance_m",
    "failures",
)
Key = tuple[str, str, int]


def _f(x: float, digits: int = 4) -> str:
    return f"{float(x):.{digits}f}" if x == x and abs(x) != float("inf") else "nan"


def weather_cells(w: Weather) -> tuple[str, str]:
    """Wind speed and direction as the rows hold them (the values flown are already rounded to these)."""
    return f"{w.wind_m_s:.2f}", f"{w.wind_from_deg:.1f}"


def entered_box(report: ValidationReport) -> bool:
    """The flight entered a real box: a sample inside one, or a crossing between samples (reported as 0)."""
    return any(o.min_clearance_m <= 0.0 for o in report.obstacles)


def row_of(label: str, weather: Weather, result: Any) -> dict[str, str]:
    """The CSV row of one flight (``result``: a ``ValidationReport`` or an engine ``FlightError``)."""
    wind, wdir = weather_cells(weather)
    row = {c: "" for c in COLUMNS}
    row.update(scenario=label, turbulence=weather.turbulence, seed=str(weather.seed), wind_m_s=wind,
               wind_from_deg=wdir)
    if not isinstance(result, ValidationReport):
        row.update(status="error", end_reason=result.kind, failures=result.message.replace("\n", " "))
        return row
    r = result
    closest = min(r.obstacles, key=lambda o: o.min_clearance_m, default=None)
    row.update(
        status="pass" if r.passed else "fail", entered_box=str(int(entered_box(r))),
        min_clearance_m=_f(r.min_clearance_m), closest_obstacle=closest.name if closest else "",
        goal_miss_m=_f(r.goal_miss_m), min_height_m=_f(r.min_height_m), end_reason=r.end_reason,
        airspeed_min_m_s=_f(r.airspeed_min_m_s, 2), airspeed_max_m_s=_f(r.airspeed_max_m_s, 2),
        p99_abs_acc_x_m_s2=_f(r.p99_abs_acc_m_s2[0], 3), p99_abs_acc_y_m_s2=_f(r.p99_abs_acc_m_s2[1], 3),
        p99_abs_acc_z_m_s2=_f(r.p99_abs_acc_m_s2[2], 3), sim_time_s=_f(r.sim_time_s, 2),
        obstacle_clearance_m=";".join(f"{o.name}={_f(o.min_clearance_m)}" for o in r.obstacles),
        failures=" | ".join(r.failures).replace("\n", " "),
    )
    return row


def key_of(row: dict[str, str]) -> Key:
    return row["scenario"], row["turbulence"], int(row["seed"])


def _sort_key(row: dict[str, str]) -> tuple[str, int, int]:
    level = LEVELS.index(row["turbulence"]) if row["turbulence"] in LEVELS else len(LEVELS)
    return row["scenario"], level, int(row["seed"])


def _text(rows: Iterable[dict[str, str]], header: bool) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n")
    if header:
        w.writeheader()
    w.writerows(rows)
    return buf.getvalue()


class ResultsFile:
    """``flights.csv`` in the sweep's output folder."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)

    def read(self) -> list[dict[str, str]]:
        """The complete rows there (a last row cut short is dropped); ``InputError`` for a foreign file."""
        if not self.path.exists():
            return []
        try:
            text = self.path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise InputError(f"{self.path}: cannot read the results file to resume ({exc})") from None
        lines = text.splitlines()
        if not lines:
            return []
        if tuple(lines[0].split(",")) != COLUMNS:
            raise InputError(f"{self.path}: not a mavplan sweep results file (its header differs); "
                             "use another --out, or --force to start it again")
        if not text.endswith("\n"):
            lines = lines[:-1]  # the last row was cut short by an interrupt
        rows = []
        for n, rec in enumerate(csv.DictReader(io.StringIO("\n".join(lines) + "\n")), start=2):
            if None in rec or any(v is None for v in rec.values()):
                raise InputError(f"{self.path}: line {n} does not have the {len(COLUMNS)} columns of a results row")
            try:
                key_of(rec)
            except ValueError:
                raise InputError(f"{self.path}: line {n}: seed {rec['seed']!r} is not a whole number") from None
            rows.append(dict(rec))
        return rows

    def start(self) -> None:
        """A new, empty results file (its header only)."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(self.path, _text([], header=True), force=True)

    def append(self, rows: list[dict[str, str]]) -> None:
        """Append rows and flush them to disk (what finished survives an interrupt)."""
        if not self.path.exists():
            self.start()
        raw = self.path.read_bytes()
        if raw and not raw.endswith(b"\n"):  # a row cut short by an interrupt: drop it before appending
            os.truncate(self.path, raw.rfind(b"\n") + 1)
        with open(self.path, "a", encoding="utf-8", newline="") as fh:
            fh.write(_text(rows, header=False))
            fh.flush()

    def finish(self, rows: list[dict[str, str]]) -> None:
        """Rewrite the file with exactly ``rows``, sorted by scenario, level and seed (atomically)."""
        write_atomic(self.path, _text(sorted(rows, key=_sort_key), header=True), force=True)


def check_resumed(rows: list[dict[str, str]], expected: dict[Key, Weather], path: Path) -> dict[Key, dict[str, str]]:
    """The rows kept by ``--resume``, keyed; a row for a flight of this sweep drawn with other wind is refused.

    Rows for flights this sweep does not ask for (another scenario, level or seed range) are kept in the file
    but not in the table.
    """
    kept: dict[Key, dict[str, str]] = {}
    for row in rows:
        key = key_of(row)
        w = expected.get(key)
        if w is not None and (row["wind_m_s"], row["wind_from_deg"]) != weather_cells(w):
            raise InputError(f"{path}: the row for {key[0]} {key[1]} seed {key[2]} was flown with wind "
                             f"{row['wind_m_s']} m/s from {row['wind_from_deg']}°, this sweep draws "
                             f"{w.wind_m_s:.2f} m/s from {w.wind_from_deg:.1f}° (other --wind/--wind-dir-deg); "
                             "use another --out, or drop --resume and give --force")
        kept[key] = row
    return kept
