"""Measure the flight envelope of the bundled JSBSim UAV (mpuav) from trims, and compare it with the table.

    python bench/aircraft_envelope.py

Prints the raw measurement (stall speed, power-limited top speed, the half-throttle speed, the full-throttle
climb rate across the band, and the idle-glide sink rate every 0.5 m/s against the planner's sink line), the
envelope derived from it by the rules of
``mavplan.flight.jsbsim_model.measure_envelope``, and the table the scenario's ``aircraft = "mpuav"`` uses
(``mavplan.core.aircraft.AIRCRAFT``).  Each trim is a fresh JSBSim instance at sea level in calm air.
"""

from __future__ import annotations

import sys
import time
from dataclasses import asdict, replace

from mavplan.core.aircraft import AIRCRAFT
from mavplan.core.scenario import Vehicle
from mavplan.flight.jsbsim_model import CLIMB_RESERVE, STALL_MARGIN, THROTTLE_RESERVE, TURN_STALL_MARGIN, measure_envelope


def main() -> int:
    t0 = time.perf_counter()
    m = measure_envelope()
    wall = time.perf_counter() - t0
    print(f"mpuav, sea level, calm air ({wall:.1f} s of trims)")
    print(f"  stall speed (lowest level trim)          {m.stall_speed_m_s:6.2f} m/s")
    print(f"  top speed (highest level trim)           {m.level_max_speed_m_s:6.2f} m/s")
    print(f"  level flight at {THROTTLE_RESERVE:.0%} throttle               {m.half_throttle_speed_m_s:6.2f} m/s")
    print("  airspeed   full-throttle climb  (m/s)")
    for v, climb in m.full_throttle_climb_m_s:
        print(f"  {v:8.2f}   {climb:19.2f}")
    e = m.envelope
    line = Vehicle(v_max_m_s=36.0, a_max_m_s2=(2.0, 2.0, 2.0), airspeed_min_m_s=e.airspeed_min_m_s,
                   airspeed_max_m_s=e.airspeed_max_m_s, sink_rate_max_m_s=e.sink_rate_max_m_s,
                   sink_rate_at_airspeed_min_m_s=e.sink_rate_at_airspeed_min_m_s)
    print("  airspeed   idle-glide sink   sink line   below by  (m/s)")
    for v, sink in m.idle_sink_m_s:
        lim = line.sink_limit_m_s(v)
        print(f"  {v:8.2f}   {sink:15.3f}   {lim:9.3f}   {sink - lim:8.3f}")
    print(f"rules: airspeed_min = {STALL_MARGIN} x stall; airspeed_max = {THROTTLE_RESERVE:.0%}-throttle speed "
          f"(at most ArduPlane's AIRSPEED_MAX 22); climb = {CLIMB_RESERVE} x the band's smallest full-throttle "
          f"climb; sink: a line from the idle glide at airspeed_min to the largest sink at airspeed_max whose line "
          f"stays under the glide; bank: stall x {TURN_STALL_MARGIN} in a turn at airspeed_min")
    print("measured envelope:", asdict(e))
    # the along-track limits are the autopilot's (TECS's speed-demand rule, core.aircraft), not measured here
    table = asdict(replace(AIRCRAFT["mpuav"], accel_max_m_s2=None, decel_max_m_s2=None))
    print("table (core.aircraft, without its along-track limits):", table)
    differ = {k: (table[k], v) for k, v in asdict(e).items() if table[k] != v}
    print("table matches the measurement" if not differ else f"table differs (table, measured): {differ}")
    return 0 if not differ else 1


if __name__ == "__main__":
    sys.exit(main())
