"""ArduPilot ``.parm`` files: round trip, Mission Planner's spelling, errors."""

from __future__ import annotations

import pytest

from mavplan.errors import InputError
from mavplan.io.parm import read_params, write_params



# -------------------------------------------------------------------------------------------- .parm


def test_params_round_trip_and_format(tmp_path, missions):
    m = missions["ardupilot"]
    text = write_params(m)
    lines = [line for line in text.splitlines() if not line.startswith("#")]
    assert all(len(line.split(" ")) == 2 for line in lines)
    assert "AIRSPEED_CRUISE " in text and "WP_RADIUS " in text and "ArduPlane 4.5" in text
    f = tmp_path / "m.parm"
    f.write_text(text)
    assert read_params(f) == m.params


def test_params_reader_takes_mission_planner_commas_and_comments(tmp_path):
    f = tmp_path / "mp.param"
    f.write_text("# saved by Mission Planner\nWP_RADIUS,5\r\nNAVL1_PERIOD\t6  # tuned\n\nTECS_SPDWEIGHT 0.5\n")
    assert read_params(f) == (("WP_RADIUS", 5.0), ("NAVL1_PERIOD", 6.0), ("TECS_SPDWEIGHT", 0.5))


@pytest.mark.parametrize("text, match", [
    ("WP_RADIUS 5 6\n", "line 1: expected 'NAME VALUE', got 3 fields"),
    ("wp_radius 5\n", "line 1: 'wp_radius' is not an ArduPilot parameter name"),
    ("WP_RADIUS nan\n", "line 1: WP_RADIUS: 'nan' is not finite"),
    ("WP_RADIUS 5\nWP_RADIUS 6\n", "line 2: WP_RADIUS given twice"),
    ("# only a comment\n", "no parameters"),
    ("A_VERY_LONG_PARAMETER_NAME 1\n", "not an ArduPilot parameter name"),
])
def test_malformed_params_name_file_and_line(tmp_path, text, match):
    f = tmp_path / "bad.parm"
    f.write_text(text)
    with pytest.raises(InputError, match=match):
        read_params(f)


def test_px4_mission_has_no_parameter_file(missions):
    with pytest.raises(InputError, match="no ArduPilot parameters"):
        write_params(missions["px4"])
