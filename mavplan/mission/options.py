"""``MissionOptions``: how a trajectory becomes a mission, checked, and its JSON form (``plan.json``'s
``"mission_options"``), so the mission flown and uploaded from a saved plan is the one that was exported."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Literal, get_args

from mavplan.errors import InputError
from mavplan.mission.home import AUTOPILOTS, Autopilot

EndBehaviour = Literal["loiter", "rtl", "land"]
"""After the goal: loiter there, return to launch, or land at home."""
END_BEHAVIOURS: tuple[str, ...] = get_args(EndBehaviour)


ENVELOPE_SPACING_S = 0.5
"""The longest leg (planned time) of a mission whose scenario has a fixed-wing envelope.  Below 20 m, and for
height changes under GLIDE_SLOPE_MIN, ArduPlane's height target jumps by a leg's climb at each waypoint
(``Plane::setup_glide_slope``), and L1's heading error jumps by the turn there: at 1 s legs TECS pitched by
±1 m/s² at the waypoint rate, the lift's ripple put ±0.4 m/s² on a held turn, and the flown p99 read 2.5-2.9 m/s²
on one axis against 2.5 (``bench/flyable_flight.py``).  Half-second legs halve both steps (p99 2.3-2.5)."""

LOITER_RADIUS_MAX_M = 32767
"""The largest loiter radius: ArduPlane's WP_LOITER_RAD is an int16 (a 1e12 m radius asked 745 GiB of rings)."""


@dataclass(frozen=True)
class MissionOptions:
    """How a trajectory becomes a mission.  ``None`` means "derive it from the plan".

    ``autopilot``: ``"ardupilot"`` (home row at seq 0) or ``"px4"`` (no home row; ``mavplan.mission.home``).
    ``end``: after the goal, ``"loiter"`` (NAV_LOITER_UNLIM on a circle through the goal), ``"rtl"`` or
    ``"land"`` (DO_LAND_START → approach waypoint → NAV_LAND at home).
    ``takeoff``: start with NAV_TAKEOFF and a lead-in of ``lead_in_m`` along the start heading that
    brings the aircraft onto the start point, heading and height (climbing first to ``takeoff_alt_m``,
    default max(start height, 20 m), never above the ceiling).  ``lead_in_m`` None: ``LEAD_IN_M``, with a
    fixed-wing envelope at least ``LEAD_IN_TURN_RADII`` turn radii (``mavplan.mission.manoeuvres.lead_in_length_m``).
    ``tolerance_m``: largest allowed distance between a leg and the planned trajectory (default: the
    scenario's safety margin).  ``spacing_s``: largest planned time between waypoints; ``None`` or 0
    means no limit (fewest waypoints: long chords, which SITL tracked worse).  ``envelope_spacing_s``: the same
    when the scenario has a fixed-wing envelope (default ``ENVELOPE_SPACING_S``, 0.5 s: the shorter legs keep the
    flown accelerations within the limits); the smaller of the two applies, and
    ``--spacing-s`` on the command line sets both.
    ``acceptance_radius_m``: param2 of every plan waypoint (default: a quarter of the shorter adjacent
    leg, 2–50 m, whole metres as ArduPlane stores it).  ``loiter_radius_m``: default v²/(g·tan 30°).
    ``speed_step_m_s``: when set, a DO_CHANGE_SPEED is added wherever a leg's planned speed differs from
    the last commanded one by more than this (default: one DO_CHANGE_SPEED with the mean planned speed).
    ``max_items``: refuse missions longer than the autopilot can hold.  ``fence``: add the obstacles as
    exclusion polygons (boxes the mission flies over are left out, with a note) and the ceiling as an
    altitude fence, with the ArduPlane parameters that enable them (``mavplan.mission.fences``).
    """

    autopilot: Autopilot = "ardupilot"
    end: EndBehaviour = "loiter"
    takeoff: bool = False
    lead_in_m: float | None = None
    takeoff_alt_m: float | None = None
    tolerance_m: float | None = None
    spacing_s: float | None = 1.0
    envelope_spacing_s: float | None = ENVELOPE_SPACING_S
    acceptance_radius_m: float | None = None
    loiter_radius_m: float | None = None
    land_approach_m: float = 300.0
    land_glide_deg: float = 5.0
    speed_step_m_s: float | None = None
    max_items: int = 650
    fence: bool = False

    def check(self) -> None:
        """Raise ``InputError`` naming the first bad option."""
        if self.autopilot not in AUTOPILOTS:
            raise InputError(f"autopilot must be one of {', '.join(AUTOPILOTS)}, got {self.autopilot!r}")
        if self.end not in END_BEHAVIOURS:
            raise InputError(f"end behaviour must be one of {', '.join(END_BEHAVIOURS)}, got {self.end!r}")
        if self.end == "rtl" and self.autopilot == "px4":  # the RTL leg checked is ArduPlane's (RTL_ALTITUDE -1)
            raise InputError("end behaviour rtl needs autopilot ardupilot: PX4 returns home at its own "
                             "RTL_RETURN_ALT (climbing first), a leg mavplan neither sets nor checks; use loiter or land")
        for name in ("takeoff", "fence"):
            if not isinstance(getattr(self, name), bool):
                raise InputError(f"{name} must be true or false, got {getattr(self, name)!r}")
        positive = {"land_approach_m": self.land_approach_m, "land_glide_deg": self.land_glide_deg}
        optional_positive = {"lead_in_m": self.lead_in_m, "takeoff_alt_m": self.takeoff_alt_m, "acceptance_radius_m": self.acceptance_radius_m,
                             "loiter_radius_m": self.loiter_radius_m, "speed_step_m_s": self.speed_step_m_s}
        for name, v in {**positive, **{k: v for k, v in optional_positive.items() if v is not None}}.items():
            if not (_is_number(v) and math.isfinite(v) and v > 0):
                raise InputError(f"{name} must be a finite number > 0, got {v}")
        for name, v in (("tolerance_m", self.tolerance_m), ("spacing_s", self.spacing_s),
                        ("envelope_spacing_s", self.envelope_spacing_s)):
            if v is not None and not (_is_number(v) and math.isfinite(v) and v >= 0):
                raise InputError(f"{name} must be a finite number >= 0, got {v}")
        if not self.land_glide_deg < 45:
            raise InputError(f"land_glide_deg must be below 45°, got {self.land_glide_deg}")
        if self.loiter_radius_m is not None and not 1 <= self.loiter_radius_m <= LOITER_RADIUS_MAX_M:
            raise InputError(f"loiter_radius_m must be within 1–{LOITER_RADIUS_MAX_M} m (ArduPlane's WP_LOITER_RAD is "
                             f"an int16), got {self.loiter_radius_m:g}")
        if self.acceptance_radius_m is not None and not 1 <= self.acceptance_radius_m <= 255:
            raise InputError(f"acceptance_radius_m must be within 1–255 m (ArduPlane stores a byte), "
                             f"got {self.acceptance_radius_m}")
        if isinstance(self.max_items, bool) or not isinstance(self.max_items, int) or self.max_items < 2:
            raise InputError(f"max_items must be an integer >= 2, got {self.max_items}")

    def leg_spacing_s(self, envelope: bool) -> float | None:
        """The largest planned time of a leg (None: no limit) for a scenario with (or without) an envelope."""
        limits = [v for v in (self.spacing_s, self.envelope_spacing_s if envelope else None) if v]
        return min(limits) if limits else None

    def to_dict(self) -> dict[str, Any]:
        """Every option by its field name (JSON-ready: numbers, strings, booleans, null)."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: Any, source: str = "mission_options") -> "MissionOptions":
        """The options of ``d`` (as ``to_dict`` writes them; missing keys take the defaults), checked.

        Raises ``InputError`` naming ``source`` and the key for an unknown key or a bad value.
        """
        if not isinstance(d, dict):
            raise InputError(f"{source}: expected an object of mission options, got {type(d).__name__}")
        fields = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - fields)
        if unknown:
            raise InputError(f"{source}: unknown mission option {unknown[0]!r}")
        options = cls(**d)
        try:
            options.check()
        except InputError as exc:
            raise InputError(f"{source}.{exc}") from None
        return options


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)
