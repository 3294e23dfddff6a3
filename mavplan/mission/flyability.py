"""Will ArduPlane fly the plan's turns at the airspeed its TECS lets it have?  A prediction from the plan and .parm.

The mission commands one airspeed (AIRSPEED_CRUISE, the mean planned speed).  ArduPlane's TECS moves its airspeed
demand towards it no faster than half the energy-rate limits (``AP_TECS::_update_speed_demand``): it slows by at
most 0.5·g·TECS_SINK_MIN / V and speeds up by at most 0.5·g·TECS_CLMB_MAX / V.  A point-mass plan that brakes along
its track to tighten a turn (its per-axis a_max allows it) is then flown faster than planned, and following the
plan's curvature κ at the flown speed V needs V²·κ of lateral acceleration.  Where that exceeds what
ROLL_LIMIT_DEG lets the weakest airframe hold (0.7·g·tan, ``mavplan.core.turning``), the aircraft flies wide of the plan, or banks past the acceleration the plan assumed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mavplan.core.aircraft import G_M_S2
from mavplan.core.trajectory import Trajectory
from mavplan.core.turning import held_turn_m_s2

TECS_SINK_MIN_DEFAULT_M_S = 2.0
"""ArduPlane's default TECS_SINK_MIN (the mission's .parm leaves it: it is the airframe's idle sink)."""


@dataclass(frozen=True)
class TurnDemand:
    """The worst turn of a plan as ArduPlane would fly it (``turn_demand``).

    ``t_s``: when; ``plan_speed_m_s`` / ``flown_speed_m_s``: the planned horizontal speed and the airspeed TECS can
    have reached by then; ``lateral_m_s2``: flown speed² × the plan's curvature there; ``bank_limit_m_s2``:
    what the weakest airframe turns at ROLL_LIMIT_DEG (0.7·g·tan, ``mavplan.core.turning``); ``brake_m_s2``: the plan's largest along-track deceleration; ``tecs_brake_m_s2``: the
    largest TECS demands at the start speed.
    """

    t_s: float
    plan_speed_m_s: float
    flown_speed_m_s: float
    lateral_m_s2: float
    bank_limit_m_s2: float
    brake_m_s2: float
    tecs_brake_m_s2: float

    @property
    def flyable(self) -> bool:
        return self.lateral_m_s2 <= self.bank_limit_m_s2

    def note(self) -> str:
        """One line for the user when the turn is not flyable as planned."""
        return (f"flyability: at t = {self.t_s:.1f} s the plan turns at {self.plan_speed_m_s:.1f} m/s, but TECS can "
                f"only have slowed the aircraft to ~{self.flown_speed_m_s:.1f} m/s (the plan brakes along its track "
                f"at up to {self.brake_m_s2:.1f} m/s², TECS at {self.tecs_brake_m_s2:.2f}): following the plan's "
                f"curvature there needs {self.lateral_m_s2:.1f} m/s² where ROLL_LIMIT_DEG allows "
                f"{self.bank_limit_m_s2:.1f}, so the aircraft flies wide of the plan there; a plan that keeps its "
                f"speed through turns (a smaller a_max, or a limit on along-track acceleration) would be flown "
                f"as planned")


def turn_demand(traj: Trajectory, cruise_m_s: float, roll_limit_deg: float, clmb_max_m_s: float,
                sink_min_m_s: float = TECS_SINK_MIN_DEFAULT_M_S) -> TurnDemand:
    """The plan's worst turn at the airspeed TECS flies from the start speed towards ``cruise_m_s`` (calm air)."""
    n = int(traj.arrival_step)
    v = np.asarray(traj.vel_m_s, float)[: n + 1]
    a = np.asarray(traj.acc_m_s2, float)[:n]
    dt = float(traj.dt_s)
    v_xy = v[:-1, :2]
    speed_xy = np.maximum(np.linalg.norm(v_xy, axis=1), 1e-6)
    lateral_plan = np.abs(v_xy[:, 0] * a[:, 1] - v_xy[:, 1] * a[:, 0]) / speed_xy
    curvature = lateral_plan / speed_xy**2
    along = np.einsum("ij,ij->i", v[:-1], a) / np.maximum(np.linalg.norm(v[:-1], axis=1), 1e-6)
    flown = np.empty(len(a))
    airspeed = float(np.linalg.norm(v[0]))
    for k in range(len(a)):
        flown[k] = airspeed
        down = 0.5 * G_M_S2 * sink_min_m_s / max(airspeed, 1.0) * dt
        up = 0.5 * G_M_S2 * clmb_max_m_s / max(airspeed, 1.0) * dt
        airspeed = min(max(cruise_m_s, airspeed - down), airspeed + up)
    lateral = flown**2 * curvature
    k = int(np.argmax(lateral)) if len(lateral) else 0
    v0 = max(float(np.linalg.norm(v[0])), 1.0)
    return TurnDemand(
        t_s=float(traj.t_s[k]), plan_speed_m_s=float(speed_xy[k]) if len(a) else 0.0,
        flown_speed_m_s=float(flown[k]) if len(a) else 0.0, lateral_m_s2=float(lateral[k]) if len(a) else 0.0,
        bank_limit_m_s2=held_turn_m_s2(roll_limit_deg),
        brake_m_s2=float(max(-float(np.min(along)), 0.0)) if len(a) else 0.0,
        tecs_brake_m_s2=0.5 * G_M_S2 * sink_min_m_s / v0)
