"""``.waypoints``: the QGC WPL 110 text format (Mission Planner, MAVProxy, QGroundControl, pymavlink).

A header line, then one row per item, 12 TAB-separated fields: seq, current, frame, command, param1–4,
latitude, longitude, altitude, autocontinue.  The first row is always home (MAV_FRAME_GLOBAL, altitude
AMSL): it is ArduPilot's item 0, and for PX4 it is written from the mission's home and dropped on
reading (``mavplan.mission.home``).  Mission Planner writes the home row with current = 1 and command 0
or 16; mavplan writes ``0 1 0 16 …`` like it and reads either (QGroundControl's ``MissionItem::load``
reads the same 12 fields).
"""

from __future__ import annotations

import math
from pathlib import Path

from mavplan.core.files import read_text
from mavplan.errors import InputError
from mavplan.io.item_rules import (check_autopilot, check_mission, file_frame, file_xy, item_from_fields,
                                   parse_number, reseq)
from mavplan.mission import items as mi
from mavplan.mission.home import has_home_row

WPL_HEADER = "QGC WPL 110"
HOME_ROW_CURRENT = 1  # Mission Planner's marker on the home row (`0 1 0 16 ...`)


def fmt_number(v: float) -> str:
    """At least 8 decimals, more if needed to give back exactly the same float."""
    if math.isnan(v):
        return "nan"
    s = f"{v:.8f}"
    return s if float(s) == v else repr(float(v))


def write_waypoints(mission: mi.Mission) -> str:
    """QGC WPL 110 text: header, then one row per item (home row first), 12 TAB-separated fields, LF."""
    check_mission(mission, "mission")
    rows = list(mission.items)
    if not has_home_row(mission.autopilot):
        home = mi.home_item(mission.home_lat_deg, mission.home_lon_deg, mission.home_alt_amsl_m)
        rows = [home] + [reseq(it, it.seq + 1) for it in rows]
    lines = [WPL_HEADER]
    for k, it in enumerate(rows):
        x, y = file_xy(it)
        current = HOME_ROW_CURRENT if k == 0 else it.current
        fields = [str(it.seq), str(current), str(file_frame(it.frame)), str(it.command), fmt_number(it.param1),
                  fmt_number(it.param2), fmt_number(it.param3), fmt_number(it.param4), fmt_number(x),
                  fmt_number(y), fmt_number(it.z_alt_m), str(it.autocontinue)]
        lines.append("\t".join(fields))
    return "\n".join(lines) + "\n"


def read_waypoints(path: str | Path, autopilot: str = "ardupilot") -> mi.Mission:
    """Read a QGC WPL 110 file.  Its first row is home: for ArduPilot it stays item 0, for PX4 it is removed."""
    path = Path(path)
    check_autopilot(autopilot)
    lines = read_text(path, "waypoints").splitlines()
    if not lines or lines[0].strip() != WPL_HEADER:
        first = lines[0].strip()[:40] if lines else ""
        raise InputError(f"{path}: line 1: expected the header {WPL_HEADER!r}, got {first!r}")
    rows: list[mi.MissionItem] = []
    for n, line in enumerate(lines[1:], start=2):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        where = f"{path}: line {n}"
        f = s.split()
        if len(f) != 12:
            raise InputError(f"{where}: expected 12 fields, got {len(f)}")
        seq, current, frame, command = (int(parse_number(v, f"{where}: {name}", integer=True))
                                        for v, name in zip(f[:4], ("seq", "current", "frame", "command")))
        params = [parse_number(v, f"{where}: param{i + 1}", allow_nan=True) for i, v in enumerate(f[4:8])]
        x, y, z = (parse_number(v, f"{where}: {name}")
                   for v, name in zip(f[8:11], ("latitude", "longitude", "altitude")))
        autocontinue = int(parse_number(f[11], f"{where}: autocontinue", integer=True))
        if seq != len(rows):
            raise InputError(f"{where}: seq {seq} out of order (expected {len(rows)})")
        if seq == 0:
            if command == 0:
                command = mi.CMD_NAV_WAYPOINT  # Mission Planner writes its home row with command 0
            if current in (0, HOME_ROW_CURRENT):
                current = 0  # the file's home-row marker, not a "current item" of the mission
            if x == 0.0 and y == 0.0:
                raise InputError(f"{where}: home at lat/lon 0,0 is the autopilots' 'no position'")
        rows.append(item_from_fields(seq, current, frame, command, params, x, y, z, autocontinue, where))
    if not rows:
        raise InputError(f"{path}: no home row")
    home = rows[0]
    if file_frame(home.frame) != mi.FRAME_GLOBAL:
        raise InputError(f"{path}: line 2: the home row must be in MAV_FRAME_GLOBAL (0), altitude AMSL; "
                         f"got frame {home.frame}")
    items = tuple(rows) if has_home_row(autopilot) else tuple(reseq(it, it.seq - 1) for it in rows[1:])
    return mi.Mission(items=items, home_lat_deg=home.lat_deg, home_lon_deg=home.lon_deg,
                      home_alt_amsl_m=home.z_alt_m, autopilot=autopilot)

