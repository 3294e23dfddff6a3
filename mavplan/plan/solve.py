"""``plan(scenario)``: the one call of the planner, scenario → verified ``Trajectory``.

Box scenarios are planned by ``mavplan.plan.boxes`` (the exact search, or HiGHS's MILP), scenarios with
polygons or cylinders by ``mavplan.plan.prisms``.  The names callers use from the box planner (``Progress``,
``run_highs``, ``reachability_check``, ``integrate``, ``STATUS``, ``MIP_REL_GAP``, …) are importable from here.
"""

from __future__ import annotations

from typing import Callable

from mavplan.core.scenario import Scenario
from mavplan.core.trajectory import Trajectory
from mavplan.plan import boxes
from mavplan.plan.boxes import (FALLBACK_FRACTION, MAX_LAZY_ROUNDS, MIP_REL_GAP, STATUS, THREADS,  # noqa: F401
                                Progress, RunResult, integrate, reachability_check, run_highs, to_trajectory)
from mavplan.plan.prisms import plan_with_solids


def plan(scenario: Scenario, time_limit_s: float = 60.0, formulation: str = "mavplan", quiet: bool = False,
         *, stats: Callable[[dict], None] | None = None) -> Trajectory:
    """Plan, verify and return the trajectory of ``scenario`` (see ``mavplan.plan.boxes.plan`` and
    ``mavplan.plan.prisms.plan_with_solids``).  Raises ``EnvelopeError``, ``InfeasibleError``,
    ``NoSolutionError`` or ``UnsafePlanError``; progress on stderr unless ``quiet``."""
    if scenario.solids:  # polygons and cylinders: HiGHS's MILP over their half-spaces
        if not time_limit_s > 0:
            return boxes.plan(scenario, time_limit_s, formulation, quiet, stats=stats)  # its one-line error
        return plan_with_solids(scenario, time_limit_s, quiet, stats=stats)
    return boxes.plan(scenario, time_limit_s, formulation, quiet, stats=stats)
