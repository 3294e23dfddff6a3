"""ENU metres about the scenario origin ↔ WGS84, through ``pymap3d`` (ellipsoidal, not a flat sphere).

Latitude/longitude as MAVLink integers are degrees × 1e7, *rounded* to the nearest integer.
Heights: ``z`` up in ENU is the height above the origin, i.e. MAVLink's relative-to-home altitude.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mavplan.errors import InputError


@dataclass(frozen=True)
class Origin:
    """Geodetic origin of the ENU frame: the mission's home (WGS84, altitude above mean sea level)."""

    lat_deg: float
    lon_deg: float
    alt_amsl_m: float


def enu_to_geodetic(origin: Origin, enu_m: np.ndarray) -> np.ndarray:
    """ENU points (M, 3) → array (M, 3) of (lat_deg, lon_deg, alt_amsl_m)."""
    import pymap3d

    p = np.atleast_2d(np.asarray(enu_m, dtype=float))
    if not np.all(np.isfinite(p)):
        raise InputError("ENU position holds a non-finite value")
    lat, lon, alt = pymap3d.enu2geodetic(p[:, 0], p[:, 1], p[:, 2], origin.lat_deg, origin.lon_deg,
                                         origin.alt_amsl_m)
    return np.column_stack([np.atleast_1d(lat), np.atleast_1d(lon), np.atleast_1d(alt)])


def geodetic_to_enu(origin: Origin, lat_deg: np.ndarray, lon_deg: np.ndarray, alt_amsl_m: np.ndarray) -> np.ndarray:
    """WGS84 (lat, lon, alt AMSL) arrays → ENU points (M, 3) about ``origin``."""
    import pymap3d

    e, n, u = pymap3d.geodetic2enu(np.asarray(lat_deg, float), np.asarray(lon_deg, float),
                                   np.asarray(alt_amsl_m, float), origin.lat_deg, origin.lon_deg,
                                   origin.alt_amsl_m)
    return np.column_stack([np.atleast_1d(e), np.atleast_1d(n), np.atleast_1d(u)])


def deg_to_e7(deg: float) -> int:
    """Degrees → MAVLink degE7 integer, rounded (not truncated); refuses non-finite values."""
    if not math.isfinite(deg):
        raise InputError(f"latitude/longitude {deg} is not finite")
    return int(round(deg * 1e7))
