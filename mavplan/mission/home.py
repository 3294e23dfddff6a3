"""The ArduPilot home-row rule, in one place: ArduPilot: seq 0 is home; PX4/generic: no home row.

ArduPilot keeps its home position as mission item 0 (AP_Mission stores it there and rewrites it on
arming); PX4 and other MAVLink autopilots keep home apart from the mission, so their item 0 is the first
real item.  Everything that writes, reads, uploads, compares or flies a mission asks this module which
rows are real items, instead of testing the autopilot itself.
"""

from __future__ import annotations

from typing import Literal, Sequence, TypeVar, get_args

Autopilot = Literal["ardupilot", "px4"]
"""Which autopilot a mission is for: ``"ardupilot"`` (home row at seq 0) or ``"px4"`` (no home row)."""
AUTOPILOTS: tuple[str, ...] = get_args(Autopilot)

T = TypeVar("T")


def has_home_row(autopilot: str) -> bool:
    """True when the autopilot's mission holds its home at seq 0 (ArduPilot), False for PX4 and others."""
    return autopilot == "ardupilot"


def first_item_seq(autopilot: str) -> int:
    """The seq of the first real (flown) mission item: 1 on ArduPilot (after home), 0 elsewhere."""
    return 1 if has_home_row(autopilot) else 0


def without_home_row(items: Sequence[T], autopilot: str) -> Sequence[T]:
    """``items`` without the home row (the flown items), for a list laid out for ``autopilot``."""
    return items[first_item_seq(autopilot):]
