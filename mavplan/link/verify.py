"""Compare what the vehicle holds with what was sent, item by item, and say exactly how they differ.

Equal means: same command; same frame, where the INT and non-INT spellings of a frame are the same frame
(``mavplan.mission.items.FRAME_CANONICAL``: ArduPilot reads MAV_FRAME_GLOBAL_RELATIVE_ALT_INT back as
MAV_FRAME_GLOBAL_RELATIVE_ALT); param1..4 equal as the float32 the wire carries (NaN equals NaN); latitude
and longitude equal in degE7, exactly; altitude within 1 cm (ArduPilot stores centimetres).  ``current``
and ``autocontinue`` are not compared: ArduPilot does not store them.  When the vehicle is ArduPilot, seq 0
reads back as its own home (frame GLOBAL, altitude AMSL), so only its command is compared.

A failed upload to ArduPilot leaves a *mixed* mission (it writes items in place as they arrive): the first
items are new, the rest are whatever was there before.  ``Comparison.describe`` says so.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

from mavplan.mission.items import FRAME_CANONICAL, MissionItem

ALT_TOLERANCE_M = 0.01


def _f32(x: float) -> float:
    try:
        return struct.unpack("<f", struct.pack("<f", x))[0]
    except (OverflowError, struct.error):
        return x


def _same_param(a: float, b: float) -> bool:
    fa, fb = _f32(a), _f32(b)
    if math.isnan(fa) or math.isnan(fb):
        return math.isnan(fa) and math.isnan(fb)
    return fa == fb


def item_differences(sent: MissionItem, got: MissionItem, home_row: bool = False) -> tuple[str, ...]:
    """Human-readable differences between a sent item and the one read back ('' tuple when equal)."""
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
    if sent.x_lat_e7 != got.x_lat_e7:
        out.append(f"latitude {sent.x_lat_e7} sent, {got.x_lat_e7} on board (degE7)")
    if sent.y_lon_e7 != got.y_lon_e7:
        out.append(f"longitude {sent.y_lon_e7} sent, {got.y_lon_e7} on board (degE7)")
    za, zb = float(sent.z_alt_m), float(got.z_alt_m)
    if not (abs(za - zb) <= ALT_TOLERANCE_M + 1e-6 or (math.isnan(za) and math.isnan(zb))):
        out.append(f"altitude {za:.2f} m sent, {zb:.2f} m on board")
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
                  what: str = "mission") -> Comparison:
    """Compare item by item (see the module docstring for what equal means)."""
    diffs = []
    for i in range(min(len(sent), len(onboard))):
        d = item_differences(sent[i], onboard[i], home_row=(seq0_is_home and i == 0))
        if d:
            diffs.append((i, d))
    return Comparison(what, len(sent), len(onboard), tuple(diffs), seq0_is_home)
