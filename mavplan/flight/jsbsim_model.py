"""The bundled JSBSim aircraft ``mpuav`` (``sim/aircraft/mpuav``): load it, trim it, and its measured envelope.

``load_model`` gives a silent JSBSim instance; ``trim`` a steady straight flight or ``EnvelopeError``.
``measure_envelope()`` measures the flight envelope the planner may assume for ``aircraft = "mpuav"`` (the
table of it is ``mavplan.core.aircraft.AIRCRAFT``, which must not import JSBSim; ``python
bench/aircraft_envelope.py`` prints the measurement, ``tests/flight/test_sim_model.py`` checks the table
against it; the method is in ``docs/validate.md``, *The aircraft's envelope*).
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Iterator

import jsbsim
import numpy as np

from mavplan.core.aircraft import G_M_S2, AircraftEnvelope
from mavplan.errors import EnvelopeError, InputError

FT = 0.3048
"""Metres per foot (JSBSim works in feet)."""
G = G_M_S2
AIRCRAFT = "mpuav"
SIM_HZ = 100
"""JSBSim integration rate and the flight log's rate (the attitude loops run at this rate too)."""
STALL_SPEED_M_S = 9.0
"""The model's 1-g stall speed at sea level (CL_max 1.18): below it no trim exists (``measure_envelope``)."""


def aircraft_root() -> Path:
    """The folder holding ``aircraft/mpuav/``: the repository's ``sim/`` in an editable install, the installed
    ``mavplan/`` in a regular one (``sim/aircraft`` is the package data ``mavplan.aircraft``)."""
    root = Path(str(resources.files("mavplan.aircraft"))).parent
    if not (root / "aircraft" / AIRCRAFT / f"{AIRCRAFT}.xml").is_file():
        raise InputError(f"the aircraft model {AIRCRAFT}.xml is missing from {root / 'aircraft'}; reinstall mavplan")
    return root


@contextlib.contextmanager
def _silenced() -> Iterator[None]:
    """Send what JSBSim's C++ prints (banner, trim complaints) on file descriptors 1 and 2 to /dev/null."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, devnull):
            os.close(fd)


def load_model(dt_s: float = 1.0 / SIM_HZ):
    """A fresh JSBSim instance holding the mpuav model, output disabled, its console output silenced."""
    root = aircraft_root()
    with _silenced():
        fdm = jsbsim.FGFDMExec(str(root), None)
        fdm.set_debug_level(0)
        fdm.set_aircraft_path("aircraft")
        fdm.set_engine_path(f"aircraft/{AIRCRAFT}/Engines")
        fdm.set_systems_path(f"aircraft/{AIRCRAFT}")
        ok = fdm.load_model(AIRCRAFT)
    if not ok:
        raise InputError(f"JSBSim could not load the aircraft model {AIRCRAFT}")
    fdm.disable_output()
    fdm.set_dt(dt_s)
    return fdm


@dataclass(frozen=True)
class Trim:
    """A steady straight flight: airspeed, flight-path angle, and what holds it."""

    airspeed_m_s: float
    gamma_deg: float
    alpha_deg: float
    theta_deg: float
    throttle: float
    pitch_trim: float
    rpm: float


def trim(fdm, airspeed_m_s: float, gamma_deg: float, heading_deg: float = 0.0, alt_amsl_m: float = 100.0,
         lat_deg: float = 0.0, lon_deg: float = 0.0, terrain_amsl_m: float = 0.0) -> Trim:
    """Trim ``fdm`` (calm air) in a straight flight; raises ``EnvelopeError`` when no trim exists.

    The propeller is spun up first: throttle into a stopped electric-motor propeller gives NaN.
    """
    if not airspeed_m_s > STALL_SPEED_M_S:
        raise EnvelopeError(f"airspeed {airspeed_m_s:.1f} m/s is below the aircraft's stall speed "
                            f"{STALL_SPEED_M_S:.0f} m/s")
    fdm["ic/lat-geod-deg"] = lat_deg
    fdm["ic/long-gc-deg"] = lon_deg
    fdm["ic/terrain-elevation-ft"] = terrain_amsl_m / FT
    fdm["ic/h-sl-ft"] = alt_amsl_m / FT
    fdm["ic/vt-fps"] = airspeed_m_s / FT
    fdm["ic/gamma-deg"] = gamma_deg
    fdm["ic/psi-true-deg"] = heading_deg
    fdm["ic/phi-deg"] = 0.0
    fdm["ic/beta-deg"] = 0.0
    fdm.run_ic()
    fdm["propulsion/set-running"] = -1
    for i in range(60):  # spin the propeller up (0.6 s) before the trim marches the engine to steady state
        fdm["fcs/throttle-cmd-norm"] = min(0.3, 0.01 * i)
        fdm.run()
    try:
        with _silenced():
            fdm["simulation/do_simple_trim"] = 1
    except jsbsim.TrimFailureError:
        raise EnvelopeError(f"no trim: the aircraft cannot fly straight at {airspeed_m_s:.1f} m/s airspeed "
                            f"on a {gamma_deg:+.0f}° flight path") from None
    rpm = fdm["propulsion/engine/propeller-rpm"]
    thr = fdm["fcs/throttle-cmd-norm"]
    if not (math.isfinite(rpm) and math.isfinite(thr)) or thr >= 0.999:
        raise EnvelopeError(f"no trim: the aircraft cannot fly straight at {airspeed_m_s:.1f} m/s airspeed "
                            f"on a {gamma_deg:+.0f}° flight path (full throttle)")
    return Trim(airspeed_m_s, gamma_deg, fdm["aero/alpha-deg"], fdm["attitude/theta-deg"], thr,
                fdm["fcs/pitch-trim-cmd-norm"], rpm)


def max_climb_angle_deg(airspeed_m_s: float) -> float:
    """The steepest trimmed climb at ``airspeed_m_s`` (bisection on trims, 0.5° resolution)."""
    fdm = load_model()
    lo, hi = -5.0, 80.0
    try:
        trim(fdm, airspeed_m_s, lo)
    except EnvelopeError:
        return math.nan
    while hi - lo > 0.5:
        mid = 0.5 * (lo + hi)
        try:
            trim(load_model(), airspeed_m_s, mid)
            lo = mid
        except EnvelopeError:
            hi = mid
    return lo


# ------------------------------------------------------------------------------------------ envelope

STALL_MARGIN = 1.3
"""airspeed_min = 1.3 × the 1-g stall speed (the usual approach-speed margin, FAR 25.125's 1.23–1.3 V_S)."""
TURN_STALL_MARGIN = 1.2
"""In a level turn at airspeed_min the accelerated stall speed V_S·√n stays 1.2× below it: bank_max."""
THROTTLE_RESERVE = 0.5
"""airspeed_max: level flight takes at most half the throttle (the rest is for climbs and turns) ..."""
AIRSPEED_MAX_CAP_M_S = 22.0
"""... and at most ArduPlane's default AIRSPEED_MAX (22 m/s)."""
CLIMB_RESERVE = 0.5
"""climb_rate_max: half the full-throttle climb rate (TECS needs throttle to correct speed and height)."""
SINK_GRID_M_S = 0.5
"""The sink line is checked against the idle glide at every this many m/s across the band (the glide's sink is
convex in the speed: a line between two measured points lies above it in between)."""


def _trims(airspeed_m_s: float, gamma_deg: float) -> Trim | None:
    try:
        return trim(load_model(), airspeed_m_s, gamma_deg)
    except EnvelopeError:
        return None


def _edge(ok, good: float, bad: float, resolution: float) -> float:
    """The last value from ``good`` towards ``bad`` where ``ok`` holds (bisection; ``ok(good)`` assumed)."""
    while abs(bad - good) > resolution:
        mid = 0.5 * (good + bad)
        good, bad = (mid, bad) if ok(mid) else (good, mid)
    return good


@dataclass(frozen=True)
class EnvelopeMeasurement:
    """What ``measure_envelope`` measured (raw figures) and the envelope derived from them."""

    stall_speed_m_s: float
    level_max_speed_m_s: float
    half_throttle_speed_m_s: float
    full_throttle_climb_m_s: tuple[tuple[float, float], ...]   # (airspeed, climb rate) pairs
    idle_sink_m_s: tuple[tuple[float, float], ...]             # (airspeed, steady glide sink rate) pairs, every
    envelope: AircraftEnvelope                                 # SINK_GRID_M_S from airspeed_min to airspeed_max


def sink_line(idle_sink_m_s: tuple[tuple[float, float], ...]) -> tuple[float, float]:
    """(sink at the first speed, sink at the last) of the steepest line under the idle glide (airspeed, sink)
    pairs, both rounded down to 0.1 m/s: from the glide's sink at the slowest speed, and at the fastest the
    largest value whose line stays at or below every pair."""
    (v_lo, s0), (v_hi, _) = idle_sink_m_s[0], idle_sink_m_s[-1]
    low = math.floor(10.0 * s0 + 1e-9) / 10.0
    top = min(low + (s - low) * (v_hi - v_lo) / (v - v_lo) for v, s in idle_sink_m_s[1:])
    return low, max(low, math.floor(10.0 * top + 1e-9) / 10.0)



def measure_envelope(airspeeds_m_s: tuple[float, ...] = ()) -> EnvelopeMeasurement:
    """Measure the mpuav model's envelope from JSBSim trims (sea level, calm air; ~6 s).

    Stall speed: the lowest level trim.  ``airspeed_min``: ``STALL_MARGIN`` × stall, rounded up to 0.5 m/s.
    ``airspeed_max``: the level airspeed at ``THROTTLE_RESERVE`` throttle, rounded down to 1 m/s, at most
    ``AIRSPEED_MAX_CAP_M_S``.
    ``climb_rate_max``: ``CLIMB_RESERVE`` × the smallest full-throttle climb rate (steepest trim) over the band,
    rounded down to 0.5 m/s.  The sink limit is a line under the steady idle glide (steepest trim with the
    throttle ≥ 0, measured every ``SINK_GRID_M_S`` across the band, ``sink_line``):
    ``sink_rate_at_airspeed_min`` the glide's sink at airspeed_min, ``sink_rate_max`` the largest value at
    airspeed_max whose line stays under every measured glide, both rounded down to 0.1 m/s.  Not ArduPilot's rule
    for TECS_SINK_MAX (the idle sink at AIRSPEED_MAX) alone: the plan descends at whatever speed it
    flies, and ArduPlane's TECS, holding its airspeed demand at idle throttle, stops lowering its height demand
    (``AP_TECS::_update_height_demand``: the sink scaler shrinks while the throttle is at its minimum), so a
    descent steeper than the idle glide at the mission's speed is flown level (paper-2-fw with grown margins:
    planned at 3.5 m/s near 13 m/s, flown 18 m high at the goal; at 1.8 m/s, 9.8 m high).  ``bank_max``: the bank whose load factor keeps the accelerated stall speed
    ``TURN_STALL_MARGIN`` below airspeed_min, rounded down to 5°.
    """
    # the stall: the lowest level trim; the band's top: where level flight takes THROTTLE_RESERVE throttle
    stall = _edge(lambda v: _trims(v, 0.0) is not None, 12.0, 6.0, 0.02)
    level_max = _edge(lambda v: _trims(v, 0.0) is not None, 30.0, 45.0, 0.05)

    def below_half(v: float) -> bool:
        t = _trims(v, 0.0)
        return t is not None and t.throttle <= THROTTLE_RESERVE

    half = _edge(below_half, 20.0, level_max, 0.05)
    v_min = math.ceil(STALL_MARGIN * stall * 2.0) / 2.0
    v_max = min(AIRSPEED_MAX_CAP_M_S, float(math.floor(half)))
    speeds = airspeeds_m_s or tuple(float(v) for v in np.linspace(v_min, v_max, 7))

    def climb_rate(v: float) -> float:
        gamma = _edge(lambda g: _trims(v, g) is not None, 0.0, 80.0, 0.1)
        return v * math.sin(math.radians(gamma))

    def sink_rate(v: float) -> float:
        gamma = _edge(lambda g: _trims(v, g) is not None, 0.0, -45.0, 0.1)
        return -v * math.sin(math.radians(gamma))

    climbs = tuple((v, climb_rate(v)) for v in speeds)
    grid = np.arange(v_min, v_max + 1e-9, SINK_GRID_M_S)
    sinks = tuple((float(v), sink_rate(float(v))) for v in grid)
    sink_low, sink_top = sink_line(sinks)
    n_turn = (v_min / (TURN_STALL_MARGIN * stall)) ** 2
    bank = math.degrees(math.acos(min(1.0, 1.0 / n_turn)))
    env = AircraftEnvelope(
        airspeed_min_m_s=v_min, airspeed_max_m_s=v_max,
        climb_rate_max_m_s=math.floor(2.0 * CLIMB_RESERVE * min(c for _, c in climbs)) / 2.0,
        sink_rate_max_m_s=sink_top, bank_max_deg=5.0 * math.floor(bank / 5.0),
        sink_rate_at_airspeed_min_m_s=sink_low)
    return EnvelopeMeasurement(stall, level_max, half, climbs, sinks, env)
