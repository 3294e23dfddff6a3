"""The loosest relaxation of a fixed-wing envelope the planner searches: the envelope without its minimum speed,
its along-track limits and its speed-dependent sink line (the sink limit its top ``sink_rate_max_m_s``).

Without a minimum speed there are no heading sectors to branch on: the search is the point-mass one, LPs over box
faces only, and it has a plan in well under a second where the sector search of the model (N = 165, no obstacle)
found none in 60 s.  That plan starts the corridor scan (``mavplan.plan.corridor._Scan``), which moves it into the
model (heading corridors, u_j·v ≥ r, the along-track homotopy).  Every plan of the model is one of this problem, so
its proofs (infeasible at an arrival step, or no cheaper than a plan in hand) hold for the model too.
"""

from __future__ import annotations

from dataclasses import replace

from mavplan.core.scenario import Scenario


def loose(scenario: Scenario) -> Scenario:
    """``scenario`` without its minimum speed, along-track limits and sink line (a relaxation of the model)."""
    return replace(scenario, vehicle=replace(scenario.vehicle, airspeed_min_m_s=None, accel_max_m_s2=None,
                                             decel_max_m_s2=None, sink_rate_at_airspeed_min_m_s=None))
