"""The turn a fixed-wing flies at ArduPlane's bank limit: the mission's ROLL_LIMIT_DEG, and the horizontal
acceleration a plan held to a fixed-wing envelope may ask for (``planned_turn_accel_m_s2``): one rule for the
planner (``mavplan.plan.envelope``, ``verify``) and the mission (``mavplan.mission.turns``, ``params``).

An airframe banked at φ turns at η·g·tan φ, η its turn efficiency (1 for a coordinated level turn).  The plan must
ask no turn that the least efficient airframe it is flown on cannot make at ROLL_LIMIT_DEG, and ROLL_LIMIT_DEG must
be low enough that the most efficient one, banked to it, stays within the verdict's tolerance of a_max.
"""

from __future__ import annotations

import math

from mavplan.core.aircraft import G_M_S2
from mavplan.core.scenario import Scenario

VERDICT_ACC_TOLERANCE = 1.25
"""The verdict's tolerance on a limit (``mavplan.validate.ACC_TOLERANCE``: p99 of |a| per axis <= 1.25 x a_max)."""
TURN_EFFICIENCY = 0.88
"""Turn acceleration flown per g·tan(bank) by the bundled airframe in the flight emulation (mpuav has no rudder:
its sideslip's side force): 2.54 m/s² at a held 16.3° bank, 2.37 at 15.5° (``bench/flyable_flight.py``, calm).
The most efficient airframe measured: what caps ROLL_LIMIT_DEG (``axis_roll_deg``)."""
TURN_EFFICIENCY_MIN = 0.7
"""The least turn efficiency measured: ArduPlane 4.6.2 SITL's ``plane`` model held 1.86-1.97 m/s² at its 15°
ROLL_LIMIT_DEG (0.71-0.76).  A plan turning harder than that at the limit was flown wide in SITL: paper-2-fw with
obstacle-1's margin at 10.5 m, planned with a 2.7 m/s² turn, passed its goal 14 m off (27 m from the plan) where
the emulation flew 0.04 m.  The planner's turn limit and the cruise speed's turn rule use it."""
ROLL_IN_S = 1.0
"""How long the planned turn takes to reach its limit from the start (``planned_turn_steps_m_s2``): the aircraft
reaches the start wings level (the lead-in is straight; the validation flight starts trimmed level) and rolls in
over about this.  A plan turning at its limit from t = 0 was flown behind and caught up at ROLL_LIMIT_DEG: gen-5 of
``bench/flyable_flight.py`` (12/15) banked 15.9° for 2 s from t = 1 s, p99 |a_x| 2.64 m/s² against 2.50, then
flew the plan within 4.5° of bank."""
ROLL_OVERSHOOT_DEG = 0.7
"""How far the flown bank's p99 exceeds ROLL_LIMIT_DEG while a turn is held at the limit (15.3-15.7° at 15°)."""


def a_xy_max_m_s2(scenario: Scenario) -> float:
    """The largest horizontal acceleration the scenario's own limits allow: the per-axis a_max box's |a_xy|,
    within g·tan(bank_max)."""
    ax, ay = scenario.vehicle.a_max_m_s2[0], scenario.vehicle.a_max_m_s2[1]
    a_xy = math.hypot(ax, ay)
    turn = scenario.vehicle.turn_accel_max_m_s2
    return a_xy if turn is None else min(a_xy, turn)


def axis_roll_deg(scenario: Scenario) -> float:
    """The largest bank whose turn, held at the limit with the track along x or y, flies at most the verdict's
    1.25 x a_max on the other axis: atan(1.25 · min(a_max_x, a_max_y) / (TURN_EFFICIENCY · g)) - ROLL_OVERSHOOT_DEG.

    ArduPlane's L1 catches up with a plan it fell behind at ROLL_LIMIT_DEG, and a turn there is the same lateral
    acceleration whatever the heading: along an axis all of it is on the other one (measured: a 16° limit flew
    p99 2.5-2.9 m/s² there against 2.5; 15° flew 2.3-2.5).
    """
    a_axis = min(float(scenario.vehicle.a_max_m_s2[0]), float(scenario.vehicle.a_max_m_s2[1]))
    return math.degrees(math.atan(VERDICT_ACC_TOLERANCE * a_axis / (TURN_EFFICIENCY * G_M_S2))) - ROLL_OVERSHOOT_DEG


def envelope_roll_limit_deg(scenario: Scenario) -> float:
    """ROLL_LIMIT_DEG of a mission held to an envelope: min(bank_max, atan(|a_max_xy| / g), ``axis_roll_deg``),
    whole degrees down, at least 5."""
    roll = min(math.degrees(math.atan(a_xy_max_m_s2(scenario) / G_M_S2)), axis_roll_deg(scenario))
    if scenario.vehicle.bank_max_deg is not None:
        roll = min(roll, scenario.vehicle.bank_max_deg)
    return float(max(math.floor(roll + 1e-9), 5))


def held_turn_m_s2(roll_limit_deg: float) -> float:
    """The turn the least efficient airframe holds at ``roll_limit_deg``: TURN_EFFICIENCY_MIN · g · tan(roll)."""
    return TURN_EFFICIENCY_MIN * G_M_S2 * math.tan(math.radians(roll_limit_deg))


def planned_turn_accel_m_s2(scenario: Scenario) -> float | None:
    """The largest horizontal acceleration |a_xy| (m/s²) a plan held to a fixed-wing envelope may ask for: what the
    least efficient airframe turns at the mission's ROLL_LIMIT_DEG (``held_turn_m_s2``), within g·tan(bank_max);
    ``None`` for the paper's point mass (no envelope: its plan keeps only the per-axis a_max)."""
    if not scenario.vehicle.has_envelope:
        return None
    cap = held_turn_m_s2(envelope_roll_limit_deg(scenario))
    turn = scenario.vehicle.turn_accel_max_m_s2
    return cap if turn is None else min(cap, turn)


def planned_turn_steps_m_s2(scenario: Scenario, cap_m_s2: float, along_m_s2: float) -> list[float]:
    """The |a_xy| limit (m/s²) of each step k < N of a plan held to an envelope: ``cap_m_s2`` reached linearly over
    ``ROLL_IN_S`` from the start (step k: cap · (k + 1)·dt / ROLL_IN_S), never below ``along_m_s2`` (the along-track
    limit: a change of speed needs no bank)."""
    dt = scenario.planner.dt_s
    return [min(cap_m_s2, max(along_m_s2, cap_m_s2 * (k + 1) * dt / ROLL_IN_S))
            for k in range(scenario.planner.n_steps)]
