"""Seeded weather: one ``Weather`` per (seed, turbulence level), reproducible from the seed alone.

The distributions (stated in docs/sweep.md):

* wind speed ``wind_m_s``: uniform on ``[lo, hi]`` of ``--wind LO:HI`` (a single value: that value), rounded
  to 0.01 m/s;
* wind direction ``wind_from_deg`` (where it blows *from*, clockwise from north): uniform on ``[lo, hi)`` of
  ``--wind-dir-deg LO:HI`` (a single value: that value), rounded to 0.1°, taken modulo 360;
* the Dryden turbulence seed is the seed itself.

Both draws come from ``numpy.random.default_rng(SeedSequence([seed, STREAM]))`` (PCG64, stable across numpy
versions), so seed 17 gets the same wind at every turbulence level (common random numbers: the levels are
compared on the same winds) and in every run, on any machine.  The values flown are the rounded ones, so the
replay command a table prints (``mavplan validate ... --wind 3.42 --wind-dir-deg 127.3 --seed 17``) is exact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mavplan.errors import InputError

LEVELS = ("none", "light", "moderate", "severe")
STREAM = 0x5EED_11  # separates these draws from any other use of the same seed
WIND_MAX_M_S = 30.0  # what the flight model accepts


@dataclass(frozen=True)
class Weather:
    """One draw: steady wind ``wind_m_s`` from ``wind_from_deg`` (clockwise from north), Dryden ``turbulence``
    (none | light | moderate | severe) seeded by ``seed``."""

    wind_m_s: float
    wind_from_deg: float
    turbulence: str
    seed: int


@dataclass(frozen=True)
class Range:
    """A closed range ``lo_..hi_`` of one quantity (``lo == hi``: a fixed value)."""

    lo: float
    hi: float

    def draw(self, u: float) -> float:
        return self.lo + (self.hi - self.lo) * u


def parse_range(text: str, option: str, *, lo_min: float | None = None, hi_max: float | None = None) -> Range:
    """``"5"`` or ``"0:8"`` → ``Range``; a bad value raises ``InputError`` naming ``option``."""
    parts = str(text).split(":")
    if len(parts) not in (1, 2):
        raise InputError(f"{option} takes a value or LO:HI, got {text!r}")
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        raise InputError(f"{option} takes a value or LO:HI (numbers), got {text!r}") from None
    lo, hi = vals[0], vals[-1]
    if not all(math.isfinite(v) for v in vals):
        raise InputError(f"{option} must be finite, got {text!r}")
    if hi < lo:
        raise InputError(f"{option} LO:HI needs LO <= HI, got {text!r}")
    if lo_min is not None and lo < lo_min:
        raise InputError(f"{option} must be >= {lo_min:g}, got {text!r}")
    if hi_max is not None and hi > hi_max:
        raise InputError(f"{option} must be <= {hi_max:g}, got {text!r}")
    return Range(lo, hi)


def parse_levels(text: str, option: str = "--turbulence") -> tuple[str, ...]:
    """``"none,light,moderate"`` → ``("none", "light", "moderate")`` (order kept, duplicates refused)."""
    levels = tuple(s.strip() for s in str(text).split(",") if s.strip())
    bad = [s for s in levels if s not in LEVELS]
    if not levels or bad:
        raise InputError(f"{option} takes a comma-separated list of {', '.join(LEVELS)}, got {text!r}")
    if len(set(levels)) != len(levels):
        raise InputError(f"{option} names a level twice: {text!r}")
    return levels


def draw_weather(seed: int, turbulence: str, wind: Range, wind_dir: Range) -> Weather:
    """The weather of ``seed`` at ``turbulence``: the same wind for a seed at every level."""
    if seed < 0:
        raise InputError(f"seeds must be >= 0, got {seed}")
    if turbulence not in LEVELS:
        raise InputError(f"turbulence must be one of {', '.join(LEVELS)}, got {turbulence!r}")
    u_speed, u_dir = np.random.default_rng(np.random.SeedSequence([int(seed), STREAM])).random(2)
    speed = round(wind.draw(float(u_speed)), 2)
    direction = round(wind_dir.draw(float(u_dir)), 1) % 360.0
    return Weather(wind_m_s=float(speed), wind_from_deg=float(direction), turbulence=turbulence, seed=int(seed))


def weather_grid(seeds: range | list[int], levels: tuple[str, ...], wind: Range, wind_dir: Range) -> list[Weather]:
    """Every (level, seed) draw, level by level."""
    return [draw_weather(s, level, wind, wind_dir) for level in levels for s in seeds]
