"""The one small exception hierarchy of mavplan, and the exit codes the CLI maps it to.

::

    MavplanError                      (exit 1: unexpected)
    ├── InputError(ValueError)        (exit 2: bad scenario, mission file, option or existing output)
    ├── InfeasibleError               (exit 3: the planning problem is proved infeasible)
    ├── NoSolutionError               (exit 4: no feasible plan within the time limit)
    ├── UnsafePlanError               (exit 5: a plan exists but fails the safety verification)
    ├── LinkError                     (exit 6: no autopilot, silent link, NACK, protocol failure)
    │   └── MissionMismatchError      (exit 7: the vehicle does not hold what was sent)
    ├── ValidationFailed              (exit 8: the simulated flight broke a safety rule)
    └── EnvelopeError                 (exit 9: the start state is outside the aircraft's flight envelope)

Every message is one line that says what went wrong and where.
"""

from __future__ import annotations


class MavplanError(Exception):
    """Base of every error mavplan raises on purpose."""

    exit_code = 1


class InputError(MavplanError, ValueError):
    """Bad input: a malformed file, a wrong value, or an output that would overwrite a file."""

    exit_code = 2


class InfeasibleError(MavplanError):
    """The planning problem has no solution (proved, or evident before solving)."""

    exit_code = 3


class NoSolutionError(MavplanError):
    """The solver found no feasible plan within the time limit."""

    exit_code = 4


class UnsafePlanError(MavplanError):
    """A plan was found but fails the safety verification; it is never reported as good."""

    exit_code = 5


class LinkError(MavplanError):
    """The autopilot could not be reached, went silent, or refused the mission."""

    exit_code = 6


class MissionMismatchError(LinkError):
    """The mission read back from the vehicle differs from the one sent."""

    exit_code = 7


class ValidationFailed(MavplanError):
    """The simulated flight entered a real box, went below ground, or broke a limit."""

    exit_code = 8


class EnvelopeError(MavplanError):
    """The aircraft cannot fly the scenario's start state (no trim exists there)."""

    exit_code = 9


EXIT_CODES = {
    "ok": 0,
    "internal": MavplanError.exit_code,
    "bad_input": InputError.exit_code,
    "infeasible": InfeasibleError.exit_code,
    "no_solution": NoSolutionError.exit_code,
    "unsafe_plan": UnsafePlanError.exit_code,
    "link": LinkError.exit_code,
    "mismatch": MissionMismatchError.exit_code,
    "validation_failed": ValidationFailed.exit_code,
    "outside_envelope": EnvelopeError.exit_code,
}
