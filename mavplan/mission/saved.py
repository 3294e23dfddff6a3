"""A saved plan (``plan.json``) read back for a mission: verified again, with the mission options it was
exported with, so that what is flown and uploaded is what was exported.

A ``plan.json`` written by ``mavplan plan --json`` (or ``mavplan export --json``) carries a
``"mission_options"`` object (``MissionOptions.to_dict()``).  ``SavedPlan.options_for`` gives those options;
a file without them (written before they were recorded) is refused unless options are given explicitly:
a mission rebuilt with the *default* options would not be the one that was exported.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

from mavplan.core.scenario import Scenario
from mavplan.core.trajectory import Trajectory, load_plan_document
from mavplan.errors import InputError, UnsafePlanError
from mavplan.mission.options import MissionOptions
from mavplan.plan.verify import check


@dataclass(frozen=True)
class SavedPlan:
    """``scenario`` and ``trajectory`` of a verified ``plan.json``; ``options``: the mission options it
    carries (None when it carries none); ``source``: the file."""

    scenario: Scenario
    trajectory: Trajectory
    options: MissionOptions | None
    source: str

    def options_for(self, options: MissionOptions | None = None, *, autopilot: str | None = None) -> MissionOptions:
        """The options to build this plan's mission with: ``options`` when given, else the file's (with
        ``autopilot`` replacing its autopilot when given); ``InputError`` when neither exists."""
        if options is not None:
            return options
        if self.options is None:
            raise InputError(f"{self.source}: carries no mission_options (an older plan file), so the mission "
                             f"exported from it is unknown; save it again with `mavplan export {self.source} "
                             f"--json NEW.json` and the mission options it was exported with")
        if autopilot is not None and autopilot != self.options.autopilot:
            return replace(self.options, autopilot=autopilot)
        return self.options


def load_saved_plan(path: str | Path) -> SavedPlan:
    """Read a ``plan.json``, run the post-solve safety verification on it again, and read its options.

    A saved plan is a file anyone can edit (or that an older mavplan wrote): a moved point, a zeroed
    acceleration or an added box must not become a mission.  Raises ``InputError`` (unreadable, bad
    options) or ``UnsafePlanError`` naming the file and the first problem.
    """
    scenario, traj, raw_options = load_plan_document(path)
    try:
        check(scenario, traj)
    except UnsafePlanError as exc:
        raise UnsafePlanError(f"{path}: {exc}") from None
    options = None if raw_options is None else MissionOptions.from_dict(raw_options, f"{path}: mission_options")
    return SavedPlan(scenario=scenario, trajectory=traj, options=options, source=str(path))


def load_checked_plan(path: str | Path) -> tuple[Scenario, Trajectory]:
    """``load_saved_plan`` without the options: (scenario, trajectory)."""
    saved = load_saved_plan(path)
    return saved.scenario, saved.trajectory
