"""The bundled aircraft's flight envelopes: one light table, read by the scenario (``aircraft = "NAME"``) and by
the flight and parameter code, so the numbers live in one place and nothing here imports JSBSim.

Each value is measured from the project's JSBSim model ``sim/aircraft/mpuav`` with the trim harness of
``mavplan.flight`` (sea level, 3.0 kg; the trim table is in ``sim/README.md``), then given a margin so that the
autopilot has authority left to hold the plan in wind and turbulence:

- ``airspeed_min_m_s`` 12.0: no trim exists at or below ~9 m/s (stall); 1.3 × stall = 11.7, rounded up.
- ``airspeed_max_m_s`` 22.0: level trim needs 27 % throttle at 25 m/s; 22 m/s leaves that headroom for climbing
  turns (power runs out at ~38 m/s).
- ``climb_rate_max_m_s`` 4.0: full throttle holds a 41° climb at 15.4 m/s (10.1 m/s vertical); 4 m/s is 40 % of
  it, the rest is the reserve TECS needs to hold airspeed in a gust.
- ``sink_rate_at_airspeed_min_m_s`` 0.8 and ``sink_rate_max_m_s`` 2.8: the sink limit is the line from 0.8 m/s at
  12 m/s to 2.8 m/s at 22 m/s, under the steady idle glide at every speed of the band.  The glide, measured every
  0.5 m/s (sink 0.88 at 12, 1.04 at 13, 1.22 at 14, 1.42 at 15, 1.64 at 16, 1.87 at 17, 2.15 at 18, 2.90 at 20,
  3.86 at 22 m/s) is convex: the line starts at its value at 12 m/s rounded down to 0.1 and ends at the largest
  0.1 whose line stays under it (``jsbsim_model.sink_line``): tightest at 13.5-15.5 m/s, 0.01-0.02 m/s below the
  glide, 0.08 below at 12 m/s, 1.06 at 22 m/s.  Why a line:
  ArduPlane's TECS holds the airspeed demand and at idle throttle stops lowering its height demand, so a descent
  steeper than the idle glide at the speed flown is flown nearly level: a plan descending at 3.5 m/s (then the
  idle sink at 22 m/s, ArduPilot's rule for TECS_SINK_MAX) at 13 m/s ended 18 m above the goal, at 1.8 m/s (the
  glide at 17 m/s, for every speed) 9.8 m above it.
  Measured by ``mavplan.flight.jsbsim_model.measure_envelope`` (``python bench/aircraft_envelope.py``).
- ``bank_max_deg`` 30.0: a 30° bank is |a_xy| ≤ g·tan 30° = 5.66 m/s² at 1.15 g load; ArduPlane's default
  ROLL_LIMIT_DEG is 45°.
- ``accel_max_m_s2`` 0.8 and ``decel_max_m_s2`` 0.4 (along the track: the rate of change of the horizontal speed).
  Not the airframe's limit but the autopilot's: ArduPlane's TECS moves its airspeed demand by at most half its
  energy-rate limits (``AP_TECS::_update_speed_demand``), 0.5·g·TECS_CLMB_MAX / V up and 0.5·g·TECS_SINK_MIN / V
  down.  With the .parm's TECS_CLMB_MAX = climb_rate_max 4.0 m/s and ArduPlane's default TECS_SINK_MIN 2.0 m/s,
  at the envelope's fastest 22 m/s that is 0.89 and 0.45 m/s² (more at lower speeds: 1.63 and 0.82 at 12 m/s);
  rounded down to 0.8 and 0.4.  The airframe can do more: at 22 m/s idle decelerates level flight at
  g·3.86/22 = 1.7 m/s² (the idle sink above) and full throttle has ~4.5 m/s² of excess thrust, so TECS binds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

G_M_S2 = 9.80665
"""Standard gravity: the horizontal acceleration of a coordinated turn at bank φ is g·tan φ."""


@dataclass(frozen=True)
class AircraftEnvelope:
    """The measured envelope of a bundled aircraft (still air, sea level)."""

    airspeed_min_m_s: float
    airspeed_max_m_s: float
    climb_rate_max_m_s: float
    sink_rate_max_m_s: float
    bank_max_deg: float
    accel_max_m_s2: float | None = None
    decel_max_m_s2: float | None = None
    sink_rate_at_airspeed_min_m_s: float | None = None

    @property
    def turn_accel_max_m_s2(self) -> float:
        return G_M_S2 * math.tan(math.radians(self.bank_max_deg))


AIRCRAFT: dict[str, AircraftEnvelope] = {
    "mpuav": AircraftEnvelope(airspeed_min_m_s=12.0, airspeed_max_m_s=22.0, climb_rate_max_m_s=4.0,
                              sink_rate_max_m_s=2.8, bank_max_deg=30.0, accel_max_m_s2=0.8,
                              decel_max_m_s2=0.4, sink_rate_at_airspeed_min_m_s=0.8),
}
"""Bundled aircraft by name (``[vehicle] aircraft = "mpuav"``)."""


def aircraft_envelope(name: str) -> AircraftEnvelope:
    """The envelope of bundled aircraft ``name``; ``KeyError`` when there is none of that name."""
    return AIRCRAFT[name]
