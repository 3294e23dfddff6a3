"""Compare what the vehicle holds with what was sent, item by item, on the vehicle's terms.

The sent items first go through the vehicle's storage rules (``rules``: for ArduPilot
``ardupilot_expected``, built on ``mavplan.link.ardupilot_storage``: frames it does not keep read back as 0,
params it does not keep as 0, integer fields truncated, altitudes in centimetres).  Then equal means: same
command; same frame (the INT and non-INT spellings of a frame are the same frame,
``mavplan.mission.items.FRAME_CANONICAL``); param1..4 equal as float32 (NaN equals NaN); latitude and
longitude equal in degE7, exactly (within the float32 rounding of degrees for an item the vehicle sent as
legacy float MISSION_ITEM, ``legacy``); altitude within 1 cm; ``autocontinue`` equal when asked
(``autocontinue=True``, for vehicles that store it; ArduPilot always reads back 1).  ``current`` is never
compared.  When the vehicle is ArduPilot, seq 0 reads back as its own home (frame GLOBAL, altitude AMSL),
so only its command is compared.

A failed upload to ArduPilot leaves a *mixed* mission (it writes items in place as they arrive): the first
items are new, the rest are whatever was there before.  ``Comparison.describe`` says so.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from typing import Callable

from mavplan.link import ardupilot_storage as aps
from mavplan.mission.items import FRAME_CANONICAL, MissionItem, f32

ALT_TOLERANCE_M = 0.01
Rules = Callable[[MissionItem], MissionItem]


def ardupilot_expected(item: MissionItem) -> MissionItem:
    """``item`` as ArduPlane reads it back (``ardupilot_storage.readback``); an item outside the model, or
    one ArduPlane would refuse, is expected as sent (a refusal then shows as a difference)."""
    try:
        return aps.readback(item)
    except (aps.StorageError, aps.NotModelled):
        return item


def _f32(x: float) -> float:
    try:
        return f32(x)  # the one float32 packing (mavplan.mission.items)
    except (OverflowError, struct.error):
        return x


def _same_param(a: float, b: float) -> bool:
    fa, fb = _f32(a), _f32(b)
    if math.isnan(fa) or math.isnan(fb):
        return math.isnan(fa) and math.isnan(fb)
    return fa == fb


def _degree_slack_e7(e7: int) -> float:
    """How far in degE7 a float32 number of degrees can be from ``e7``: two float32 steps (ArduPilot rounds
    twice: the int to float, then the product with 1e-7f), plus 1."""
    deg = abs(e7) / 1e7
    return 2.0 * math.ulp(_f32(deg)) * 2 ** 29 * 1e7 + 1.0 if deg else 1.0


def item_differences(sent: MissionItem, got: MissionItem, home_row: bool = False, *,
                     autocontinue: bool = False, legacy: bool = False) -> tuple[str, ...]:
    """Human-readable differences between an (expected) sent item and the one read back (() when equal)."""
    out: list[str] = []
    if sent.command != got.command:
        out.append(f"command {sent.command} sent, {got.command} on board")
    if home_row:
        return tuple(out)
    if FRAME_CANONICAL.get(sent.frame, sent.frame) != FRAME_CANONICAL.get(got.frame, got.frame):
        out.append(f"frame {sent.frame} sent, {got.frame} on board")
    for k in (1, 2, 3, 4):
        a, b = getattr(sent, f"param{k}"), getattr(got, f"param{k}")
        if not _same_param(a, b):
            out.append(f"param{k} {a:g} sent, {b:g} on board")
    for name, a, b in (("latitude", sent.x_lat_e7, got.x_lat_e7), ("longitude", sent.y_lon_e7, got.y_lon_e7)):
        if a != b and not (legacy and abs(a - b) <= _degree_slack_e7(a)):
            out.append(f"{name} {a} sent, {b} on board (degE7)")
    za, zb = float(sent.z_alt_m), float(got.z_alt_m)
    if not (abs(za - zb) <= ALT_TOLERANCE_M + 1e-6 or (math.isnan(za) and math.isnan(zb))):
        out.append(f"altitude {za:.2f} m sent, {zb:.2f} m on board")
    if autocontinue and sent.autocontinue != got.autocontinue:
        out.append(f"autocontinue {sent.autocontinue} sent, {got.autocontinue} on board")
    return tuple(out)


@dataclass(frozen=True)
class Comparison:
    """Result of comparing ``n_sent`` sent items with ``n_onboard`` read back.

    ``diffs``: (seq, differences) for every differing seq present on both sides; ``seq0_is_home``: the
    vehicle's seq 0 is its home row (ArduPilot); ``what``: 'mission' or 'fence'.
    """

    what: str
    n_sent: int
    n_onboard: int
    diffs: tuple[tuple[int, tuple[str, ...]], ...]
    seq0_is_home: bool

    @property
    def ok(self) -> bool:
        return not self.diffs and self.n_sent == self.n_onboard

    @property
    def leading_matches(self) -> int:
        """How many items from seq 0 on match before the first difference or missing item."""
        first_bad = min([s for s, _ in self.diffs] + [min(self.n_sent, self.n_onboard)])
        return first_bad

    @property
    def mixed(self) -> bool:
        """A prefix of the new items is on board, followed by items that are not the new ones.

        ``describe`` calls it MIXED (new prefix, then the rest not new) only when every item after the prefix
        differs; isolated differences after a matching prefix are listed by seq instead."""
        first_real = 1 if self.seq0_is_home else 0
        k = self.leading_matches
        return k > first_real and bool(self.diffs) and k < self.n_sent

    def describe(self) -> str:
        n, m = self.n_sent, self.n_onboard
        if self.ok:
            return f"the vehicle holds all {n} {self.what} items as sent"
        first_real = 1 if self.seq0_is_home else 0
        k = self.leading_matches
        detail = "; ".join(f"item {s}: {', '.join(d)}" for s, d in self.diffs[:3])
        more = f" (and {len(self.diffs) - 3} more differing items)" if len(self.diffs) > 3 else ""
        tail_differs = len([s for s, _ in self.diffs if s >= k]) == min(n, m) - k
        if self.mixed and tail_differs:
            head = (f"the vehicle holds a MIXED {self.what}: items {first_real}..{k - 1} are the new ones, items "
                    f"{k}..{m - 1} are not (the previous {self.what}, overwritten in place only as far as the "
                    f"upload got); {m} items on board, {n} sent")
        elif m <= first_real:
            head = (f"the vehicle holds no {self.what} items" + (" besides its home row" if m else "")
                    + f" ({n} sent)")
        elif not self.diffs and m < n:
            head = f"the vehicle holds only the first {m} of the {n} {self.what} items sent"
        elif not self.diffs and m > n:
            head = f"the vehicle holds the {n} items sent followed by {m - n} extra items ({n}..{m - 1})"
        elif k <= first_real and len(self.diffs) >= min(n, m) - first_real:
            head = (f"the vehicle holds a different {self.what}: none of the {n - first_real} items sent are "
                    f"on board ({m} items on board)")
        else:
            seqs = ", ".join(str(s) for s, _ in self.diffs[:10])
            head = f"{len(self.diffs)} of {n} {self.what} items differ on board (seq {seqs}); {m} on board"
        return head + (f" — {detail}{more}" if detail else "")


def compare_items(sent: tuple[MissionItem, ...], onboard: tuple[MissionItem, ...], seq0_is_home: bool,
                  what: str = "mission", *, rules: Rules | None = None, autocontinue: bool = False,
                  legacy: frozenset[int] = frozenset()) -> Comparison:
    """Compare item by item (see the module docstring for what equal means): ``rules`` maps a sent item
    to what the vehicle reads back (None: as sent); ``legacy``: seqs read back as float MISSION_ITEM."""
    diffs = []
    for i in range(min(len(sent), len(onboard))):
        expected = rules(sent[i]) if rules is not None else sent[i]
        d = item_differences(expected, onboard[i], home_row=(seq0_is_home and i == 0),
                             autocontinue=autocontinue, legacy=i in legacy)
        if d:
            diffs.append((i, d))
    return Comparison(what, len(sent), len(onboard), tuple(diffs), seq0_is_home)
