"""A synthetic ArduPlane mission for tests and benchmarks (``sample_mission``)."""

from __future__ import annotations

import random

from mavplan.mission.items import (CMD_DO_CHANGE_SPEED, CMD_NAV_WAYPOINT, FRAME_GLOBAL, FRAME_MISSION,
                                   MISSION_TYPE_FENCE, Mission, MissionItem)


def sample_mission(n_items: int = 200, *, seed: int = 0, alt_m: float = 100.0,
                   fence_vertices: int = 0) -> Mission:
    """A synthetic ArduPilot mission of ``n_items`` rows near SITL's home: home, takeoff, a DO_CHANGE_SPEED
    in MAV_FRAME_MISSION (as QGC and mavplan send it; ArduPilot reads it back in frame 0), waypoints and a
    final NAV_LOITER_UNLIM, with centimetre-odd altitudes and varied acceptance radii."""
    rng = random.Random(seed)
    lat0, lon0 = -353632610, 1491652300
    items = [MissionItem(0, CMD_NAV_WAYPOINT, FRAME_GLOBAL, x_lat_e7=lat0, y_lon_e7=lon0, z_alt_m=584.0)]
    for i in range(1, n_items):
        if i == 2 and n_items > 3:
            items.append(MissionItem(i, CMD_DO_CHANGE_SPEED, FRAME_MISSION, param1=0.0,
                                     param2=round(rng.choice([18.5, 22.0, 25.3]) + (alt_m - 100.0) / 20.0, 1),
                                     param3=-1.0))
            continue
        cmd = 22 if i == 1 else (17 if i == n_items - 1 else CMD_NAV_WAYPOINT)
        items.append(MissionItem(
            i, cmd, 6, param1=15.0 if cmd == 22 else 0.0,
            param2=float(rng.choice([0, 15, 30])) if cmd == 16 else 0.0,
            param3=80.0 if cmd == 17 else 0.0,
            x_lat_e7=lat0 + i * 137 + rng.randrange(-50, 50), y_lon_e7=lon0 + i * 211 + rng.randrange(-50, 50),
            z_alt_m=round(alt_m + rng.uniform(-20, 20), 2)))
    fence = []
    for k in range(fence_vertices):
        fence.append(MissionItem(k, 5002, 5, param1=float(fence_vertices), x_lat_e7=lat0 + 2000 + (k % 2) * 900,
                                 y_lon_e7=lon0 + 3000 + (k // 2) * 900, mission_type=MISSION_TYPE_FENCE))
    return Mission(tuple(items), lat0 / 1e7, lon0 / 1e7, 584.0, fence=tuple(fence),
                   params=(("WP_RADIUS", 30.0), ("AIRSPEED_CRUISE", 22.5)))
