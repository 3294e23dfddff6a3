"""The planned trajectory: a frozen record of the MILP's answer, and its JSON form (``plan.json``)."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, get_args

import numpy as np

from mavplan.errors import InputError
from mavplan.core.files import read_text
from mavplan.core.scenario import Scenario, scenario_from_dict

FORMAT = "mavplan-plan/1"

Status = Literal["optimal", "feasible"]
"""``optimal``: proved optimal (within 0.01 %) for the problem the planner states; ``feasible``: a verified plan
whose distance to the proved lower bound is ``mip_gap``."""
STATUSES: tuple[str, ...] = get_args(Status)


def di_step(p: np.ndarray, v: np.ndarray, a: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """One step of the double integrator (eq. 14), the acceleration held over the step: (p', v')."""
    return p + dt * v + 0.5 * dt * dt * a, v + dt * a


def integrate(p0: np.ndarray, v0: np.ndarray, acc: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Positions and velocities (N+1, 3) of the double integrator from p0, v0 (3,) under ``acc`` (N, 3)."""
    n = acc.shape[0]
    pos = np.empty((n + 1, 3))
    vel = np.empty((n + 1, 3))
    pos[0], vel[0] = p0, v0
    for k in range(n):
        pos[k + 1], vel[k + 1] = di_step(pos[k], vel[k], acc[k], dt)
    return pos, vel


@dataclass(frozen=True)
class Trajectory:
    """A double-integrator trajectory sampled every ``dt_s``.

    Shapes (N = number of steps): ``t_s`` (N+1,), ``pos_m`` (N+1, 3), ``vel_m_s`` (N+1, 3) and
    ``acc_m_s2`` (N, 3), the acceleration held constant over step k (from ``t_s[k]`` to ``t_s[k+1]``).
    ENU metres about the scenario's origin.  ``arrival_step`` is the step at which ``pos_m`` equals the goal.
    ``objective`` is Σ|a| (m/s², summed over the steps), ``mip_gap`` the relative gap proved to a lower bound.
    The arrays are read-only.
    """

    t_s: np.ndarray
    pos_m: np.ndarray
    vel_m_s: np.ndarray
    acc_m_s2: np.ndarray
    arrival_step: int
    dt_s: float
    objective: float
    mip_gap: float
    solve_time_s: float
    status: Status

    def __post_init__(self) -> None:
        if self.status not in STATUSES:
            raise ValueError(f"status must be one of {', '.join(STATUSES)}, got {self.status!r}")
        for name in ("t_s", "pos_m", "vel_m_s", "acc_m_s2"):  # read-only copies: the record cannot be edited
            arr = np.array(getattr(self, name), dtype=float)
            arr.flags.writeable = False
            object.__setattr__(self, name, arr)

    @property
    def n_steps(self) -> int:
        return int(self.acc_m_s2.shape[0])

    def to_dict(self) -> dict[str, Any]:
        return {
            "status": self.status,
            "objective": self.objective,
            "mip_gap": self.mip_gap if math.isfinite(self.mip_gap) else None,
            "solve_time_s": self.solve_time_s,
            "dt_s": self.dt_s,
            "arrival_step": self.arrival_step,
            "t_s": self.t_s.tolist(),
            "pos_m": self.pos_m.tolist(),
            "vel_m_s": self.vel_m_s.tolist(),
            "acc_m_s2": self.acc_m_s2.tolist(),
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any], source: str = "<plan>") -> "Trajectory":
        try:
            t = np.asarray(d["t_s"], dtype=float)
            pos = np.asarray(d["pos_m"], dtype=float)
            vel = np.asarray(d["vel_m_s"], dtype=float)
            acc = np.asarray(d["acc_m_s2"], dtype=float)
            n = acc.shape[0]
            if t.shape != (n + 1,) or pos.shape != (n + 1, 3) or vel.shape != (n + 1, 3) or acc.shape != (n, 3):
                raise InputError(f"{source}: trajectory arrays have inconsistent shapes")
            for name, arr in (("t_s", t), ("pos_m", pos), ("vel_m_s", vel), ("acc_m_s2", acc)):
                if not np.all(np.isfinite(arr)):
                    raise InputError(f"{source}: {name} holds a non-finite value")
            gap = d.get("mip_gap")
            arrival = d["arrival_step"]
            if isinstance(arrival, bool) or not isinstance(arrival, int):  # int() would make 1.5 into step 1
                raise InputError(f"{source}: arrival_step must be a whole step number, got {arrival!r}")
            return cls(
                t_s=t,
                pos_m=pos,
                vel_m_s=vel,
                acc_m_s2=acc,
                arrival_step=arrival,
                dt_s=float(d["dt_s"]),
                objective=float(d["objective"]),
                mip_gap=float("nan") if gap is None else float(gap),
                solve_time_s=float(d["solve_time_s"]),
                status=str(d["status"]),
            )
        except KeyError as exc:
            raise InputError(f"{source}: missing key {exc.args[0]!r}") from None
        except (TypeError, ValueError) as exc:
            if isinstance(exc, InputError):
                raise
            raise InputError(f"{source}: malformed trajectory: {exc}") from None


def plan_to_json(scenario: Scenario, traj: Trajectory, mission_options: dict[str, Any] | None = None) -> str:
    """The ``plan.json`` text: the trajectory's fields at top level plus the scenario it solves, and the
    mission options it was exported with (``"mission_options"``, ``MissionOptions.to_dict()``) when given."""
    doc = {"format": FORMAT, **traj.to_dict(), "scenario": scenario.to_dict()}
    if mission_options is not None:
        doc["mission_options"] = dict(mission_options)
    return json.dumps(doc, indent=1) + "\n"


def load_plan(path: str | Path) -> tuple[Scenario, Trajectory]:
    """Read a ``plan.json`` written by ``mavplan plan --json``; raises ``InputError``."""
    scenario, traj, _ = load_plan_document(path)
    return scenario, traj


def load_plan_document(path: str | Path) -> tuple[Scenario, Trajectory, Any]:
    """``load_plan`` and the file's ``"mission_options"`` as written (None when absent; checked by
    ``mavplan.mission.options.MissionOptions.from_dict``); raises ``InputError``."""
    path = Path(path)
    text = read_text(path, "plan")
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"{path}: malformed JSON at line {exc.lineno}: {exc.msg}") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise InputError(f"{path}: not a mavplan plan file (format {FORMAT!r} expected)")
    if "scenario" not in doc:
        raise InputError(f"{path}: missing key 'scenario'")
    scenario = scenario_from_dict(doc["scenario"], source=f"{path}: scenario")
    return scenario, Trajectory.from_dict(doc, source=str(path)), doc.get("mission_options")
