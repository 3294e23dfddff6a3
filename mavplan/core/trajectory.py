"""The planned trajectory: a frozen record of the MILP's answer, and its JSON form (``plan.json``)."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, get_args

import numpy as np

from mavplan.errors import InputError
from mavplan.core.files import read_json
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
        """The trajectory of a parsed ``plan.json``; every malformed field is an ``InputError`` naming it."""
        if not isinstance(d, dict):
            raise InputError(f"{source}: expected an object")
        t = _array(d, "t_s", 1, source)
        acc = _array(d, "acc_m_s2", 2, source)
        pos, vel = _array(d, "pos_m", 2, source), _array(d, "vel_m_s", 2, source)
        n = acc.shape[0]
        if t.shape != (n + 1,) or pos.shape != (n + 1, 3) or vel.shape != (n + 1, 3) or acc.shape != (n, 3):
            raise InputError(f"{source}: trajectory arrays have inconsistent shapes (t_s {t.shape}, pos_m "
                             f"{pos.shape}, vel_m_s {vel.shape}, acc_m_s2 {acc.shape}; expected N+1, N+1x3, "
                             f"N+1x3, Nx3)")
        if n and not np.all(np.diff(t) > 0):   # reversed or repeated times divided by zero in the mission stage
            k = int(np.argmax(np.diff(t) <= 0))
            raise InputError(f"{source}: t_s must increase from step to step; t_s[{k + 1}] = {t[k + 1]:g} s is not "
                             f"after t_s[{k}] = {t[k]:g} s")
        arrival = _get(d, "arrival_step", source)
        if isinstance(arrival, bool) or not isinstance(arrival, int):  # int() would make 1.5 into step 1
            raise InputError(f"{source}: arrival_step must be a whole step number, got {str(arrival)[:40]}")
        if not 0 <= arrival <= n:
            raise InputError(f"{source}: arrival_step {arrival} is not a step of the plan (0..{n})")
        dt = _scalar(d, "dt_s", source)  # its sign and size are the verification's (plan.verify): exit 5
        gap = d.get("mip_gap")
        status = _get(d, "status", source)
        if status not in STATUSES:
            raise InputError(f"{source}: status must be one of {', '.join(STATUSES)}, got {str(status)[:40]!r}")
        return cls(t_s=t, pos_m=pos, vel_m_s=vel, acc_m_s2=acc, arrival_step=arrival, dt_s=dt,
                   objective=_scalar(d, "objective", source),
                   mip_gap=float("nan") if gap is None else _gap(d, source),
                   solve_time_s=_scalar(d, "solve_time_s", source), status=status)


def _gap(d: dict[str, Any], source: str) -> float:
    """``mip_gap``: a relative gap, ≥ 0 (a negative one claims a plan cheaper than its own lower bound)."""
    gap = _scalar(d, "mip_gap", source)
    if gap < -1e-6:   # (a rounding's -1e-12 is a gap of 0)
        raise InputError(f"{source}: mip_gap must be >= 0 (a relative gap to a lower bound), got {gap:g}")
    return max(gap, 0.0)


def _get(d: dict[str, Any], key: str, source: str) -> Any:
    if key not in d:
        raise InputError(f"{source}: missing key {key!r}")
    return d[key]


def _scalar(d: dict[str, Any], key: str, source: str) -> float:
    v = _get(d, key, source)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise InputError(f"{source}: {key} must be a finite number, got {str(v)[:40]}")
    return float(v)


def _array(d: dict[str, Any], key: str, ndim: int, source: str) -> np.ndarray:
    """A finite float array of ``ndim`` dimensions (a number where an array belongs, a string, a ragged or
    nested list: ``InputError`` naming ``key``)."""
    v = _get(d, key, source)
    if not isinstance(v, list):
        raise InputError(f"{source}: {key} must be an array, got {type(v).__name__}")
    try:
        arr = np.asarray(v, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"{source}: {key} must be {'a list' if ndim == 1 else 'a list of [x, y, z]'} "
                         "of numbers") from None
    if arr.ndim != ndim or any(isinstance(x, (str, bool)) for x in _flat(v)):
        raise InputError(f"{source}: {key} must be {'a list' if ndim == 1 else 'a list of [x, y, z]'} of numbers")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{source}: {key} holds a non-finite value")
    return arr


def _flat(v: list[Any]) -> list[Any]:
    return [y for x in v for y in (x if isinstance(x, list) else [x])]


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
    doc = read_json(path, "plan")  # nesting too deep, integers too long: one InputError naming the file
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise InputError(f"{path}: not a mavplan plan file (format {FORMAT!r} expected)")
    if "scenario" not in doc:
        raise InputError(f"{path}: missing key 'scenario'")
    scenario = scenario_from_dict(doc["scenario"], source=f"{path}: scenario")
    return scenario, Trajectory.from_dict(doc, source=str(path)), doc.get("mission_options")
