"""What "the vehicle holds the mission" means, item by item, and how a difference is described."""

from __future__ import annotations

from dataclasses import replace

import pytest

from mavplan.errors import InputError
from mavplan.mission.items import MissionItem
from mavplan.link.connection import load_signing_key
from mavplan.link.verify import compare_items, item_differences

WP = MissionItem(3, 16, 6, param2=15.0, x_lat_e7=-353632610, y_lon_e7=1491652300, z_alt_m=100.0)


def test_int_and_non_int_frames_are_the_same_frame():
    assert item_differences(WP, replace(WP, frame=3)) == ()
    assert item_differences(replace(WP, frame=5), replace(WP, frame=0)) == ()
    assert item_differences(WP, replace(WP, frame=10)) != ()       # terrain is another frame


def test_degE7_must_match_exactly_and_altitude_within_a_centimetre():
    assert item_differences(WP, replace(WP, x_lat_e7=WP.x_lat_e7 + 1))
    assert item_differences(WP, replace(WP, y_lon_e7=WP.y_lon_e7 - 1))
    assert item_differences(WP, replace(WP, z_alt_m=100.0099)) == ()
    assert item_differences(WP, replace(WP, z_alt_m=100.02))


def test_params_compare_as_float32_and_nan_equals_nan():
    assert item_differences(replace(WP, param1=0.1), replace(WP, param1=0.10000000149)) == ()
    assert item_differences(replace(WP, param4=float("nan")), replace(WP, param4=float("nan"))) == ()
    assert item_differences(replace(WP, param4=float("nan")), replace(WP, param4=0.0))
    assert item_differences(WP, replace(WP, command=17))


def test_ardupilot_home_row_compares_only_the_command():
    home = MissionItem(0, 16, 0, x_lat_e7=1, y_lon_e7=2, z_alt_m=3.0)
    onboard_home = MissionItem(0, 16, 0, x_lat_e7=-353632610, y_lon_e7=1491652300, z_alt_m=584.0)
    assert compare_items((home,), (onboard_home,), seq0_is_home=True).ok
    assert not compare_items((home,), (onboard_home,), seq0_is_home=False).ok


def _mission(n, alt):
    return tuple([MissionItem(0, 16, 0)] + [replace(WP, seq=i, z_alt_m=alt + i) for i in range(1, n)])


def test_mixed_incomplete_and_different_are_told_apart():
    new, old = _mission(10, 100.0), _mission(12, 300.0)
    mixed = compare_items(new, new[:6] + old[6:10], seq0_is_home=True)
    assert mixed.mixed and "MIXED" in mixed.describe() and "items 1..5 are the new ones" in mixed.describe()
    short = compare_items(new, new[:4], seq0_is_home=True)
    assert not short.mixed and "only the first 4 of the 10" in short.describe()
    other = compare_items(new, old, seq0_is_home=True)
    assert not other.mixed and "none of the 9 items sent are on board" in other.describe()
    empty = compare_items(new, new[:1], seq0_is_home=True)
    assert "no mission items besides its home row" in empty.describe()
    one_off = compare_items(new, new[:7] + (replace(new[7], z_alt_m=1.0),) + new[8:], seq0_is_home=True)
    assert "item 7: altitude 107.00 m sent, 1.00 m on board" in one_off.describe()


def test_signing_key_forms(tmp_path):
    key = bytes(range(32))
    hexfile = tmp_path / "k.hex"
    hexfile.write_text(key.hex().upper() + "\n")
    rawfile = tmp_path / "k.bin"
    rawfile.write_bytes(key)
    assert load_signing_key(key.hex()) == key
    assert load_signing_key(str(hexfile)) == key
    assert load_signing_key(str(rawfile)) == key
    bad = tmp_path / "bad"
    bad.write_text("not a key")
    with pytest.raises(InputError, match="neither 64 hex digits nor 32 raw bytes"):
        load_signing_key(str(bad))
    with pytest.raises(InputError) as info:
        load_signing_key(key.hex()[:-1])
    assert key.hex()[:-1] not in str(info.value)


def test_one_differing_item_is_not_called_a_mixed_mission():
    """Only item 7 differs: the message must not claim items 7..9 are the old mission."""
    new = _mission(10, 100.0)
    one_off = compare_items(new, new[:7] + (replace(new[7], z_alt_m=1.0),) + new[8:], seq0_is_home=True)
    text = one_off.describe()
    assert not one_off.ok
    assert "items 7..9 are not" not in text and "MIXED" not in text
    assert "1 of 10 mission items differ on board (seq 7)" in text


def test_autocontinue_is_compared_only_when_the_vehicle_stores_it():
    """Non-ArduPilot vehicles (PX4, MAVSDK) keep autocontinue; ArduPilot always reads back 1."""
    stop = replace(WP, autocontinue=0)
    assert item_differences(stop, WP) == ()
    assert item_differences(stop, WP, autocontinue=True) == ("autocontinue 0 sent, 1 on board",)


def test_legacy_float_read_back_differs_only_by_float32_rounding_and_is_not_mixed():
    new = _mission(10, 100.0)
    # what a vehicle answering with float MISSION_ITEM gives back: degrees as float32, rounded to degE7
    import numpy as np

    back = tuple(replace(it, x_lat_e7=round(float(np.float32(it.x_lat_e7 / 1e7)) * 1e7) + 3) for it in new)
    assert not compare_items(new, back, seq0_is_home=True).ok
    cmp = compare_items(new, back, seq0_is_home=True, legacy=frozenset(range(10)))
    assert cmp.ok and not cmp.mixed
    far = back[:5] + (replace(back[5], x_lat_e7=back[5].x_lat_e7 + 500),) + back[6:]
    assert compare_items(new, far, seq0_is_home=True, legacy=frozenset(range(10))).diffs[0][0] == 5
