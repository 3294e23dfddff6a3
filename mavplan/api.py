"""The public Python API: one call per stage of the flow, keyword-only options, silent unless asked.

    Scenario ─plan_trajectory→ Trajectory ─build_mission→ Mission ─write_mission→ file
                                                            ├─upload(connect(url))→ vehicle
                                                            └─fly→ FlightLog ─validate_flight→ ValidationReport

Every function raises only ``mavplan.MavplanError`` subclasses for bad input, an infeasible or unsafe plan, a link
failure or a failed flight (``exit_code`` says which), never prints unless ``progress=True``, and leaves the user's
files untouched unless ``force=True``.  ``mavplan/__init__.py`` re-exports these names lazily, so ``import mavplan``
stays light (pymavlink, JSBSim and HiGHS are imported when first used).
"""

from __future__ import annotations

from typing import Any, Iterable, Mapping

from mavplan.core.scenario import Scenario
from mavplan.core.trajectory import Trajectory
from mavplan.flight.fly import FlightLog, fly_mission
from mavplan.io.mission_file import read_mission, write_mission
from mavplan.link.connection import VehicleLink
from mavplan.link.mission_protocol import Timeouts
from mavplan.link.upload import UploadReport, download_mission, upload_mission
from mavplan.mission import build as _build
from mavplan.mission.items import Mission
from mavplan.mission.options import MissionOptions
from mavplan.plan.solve import plan as _plan
from mavplan.validate import ValidationReport, fly_and_judge, validate_flight

__all__ = ["plan_trajectory", "build_mission", "write_mission", "read_mission", "upload", "download", "fly",
           "validate_flight", "fly_and_validate"]

ParamPairs = Iterable[tuple[str, float]] | Mapping[str, float]


def plan_trajectory(scenario: Scenario, *, time_limit_s: float = 60.0, formulation: str = "mavplan",
                    progress: bool = False) -> Trajectory:
    """Plan, verify and return the trajectory of ``scenario`` (``mavplan plan``).

    ``formulation``: ``"mavplan"`` (the exact search) or ``"paper"`` (the paper's literal MILP in HiGHS).
    ``progress``: print the solver's progress on stderr.  Raises ``InfeasibleError``, ``NoSolutionError``,
    ``UnsafePlanError`` or ``EnvelopeError``.
    """
    return _plan(scenario, time_limit_s=time_limit_s, formulation=formulation, quiet=not progress)


def build_mission(scenario: Scenario, trajectory: Trajectory, *, options: MissionOptions | None = None,
                  **option_values: Any) -> Mission:
    """The MAVLink mission that flies ``trajectory``: waypoints whose straight legs clear every real box.

    Give a ``MissionOptions`` or its fields by name (``end="land"``, ``spacing_s=2.0``, ``autopilot="px4"``, ...).
    """
    if options is not None and option_values:
        raise TypeError("give options= or option values by name, not both")
    opts = options if options is not None else MissionOptions(**option_values)
    return _build.build_mission(scenario, trajectory, opts)


def upload(link: VehicleLink, mission: Mission, *, set_params: bool = False,
           timeouts: Timeouts = Timeouts()) -> UploadReport:
    """Upload ``mission`` (items, then fence) over an open ``link`` and verify it by reading it back;
    ``set_params`` also sets the mission's ArduPlane parameters.  Raises ``LinkError`` (exit 6) or
    ``MissionMismatchError`` (exit 7: the vehicle holds something else, said in the message)."""
    return upload_mission(link, mission, timeouts, send_params=set_params)


def download(link: VehicleLink, *, fence: bool = True, timeouts: Timeouts = Timeouts()) -> Mission:
    """The mission (and fence) the vehicle holds."""
    return download_mission(link, timeouts, fence=fence)


def fly(scenario: Scenario, mission: Mission, *, params: ParamPairs | None = None, wind_m_s: float = 0.0,
        wind_from_deg: float = 0.0, turbulence: str = "none", seed: int = 0) -> FlightLog:
    """Fly ``mission`` in JSBSim from the scenario's start under the ArduPlane emulation; ``params`` default to
    the mission's own ``.parm`` values (``mission.params``)."""
    return fly_mission(scenario, mission, params, wind_m_s=wind_m_s, wind_from_deg=wind_from_deg,
                       turbulence=turbulence, seed=seed)


def fly_and_validate(scenario: Scenario, mission: Mission, *, params: ParamPairs | None = None,
                     wind_m_s: float = 0.0, wind_from_deg: float = 0.0, turbulence: str = "none",
                     seed: int = 0) -> ValidationReport:
    """Fly once (``fly``) and judge the flown track (``validate_flight``): ``report.passed``, clearances, goal miss."""
    return fly_and_judge(scenario, mission, params, wind_m_s=wind_m_s, wind_from_deg=wind_from_deg,
                         turbulence=turbulence, seed=seed)

