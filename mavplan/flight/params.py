"""The ArduPlane parameters that shape the flown path: their names (4.6 and the older aliases), defaults, parsing.

Names are ArduPlane 4.6's (``libraries/AP_Vehicle/AP_FixedWing.h`` and ``ArduPlane/Parameters.cpp``:
AIRSPEED_CRUISE / AIRSPEED_MIN / AIRSPEED_MAX, ROLL_LIMIT_DEG, PTCH_LIM_MAX_DEG / PTCH_LIM_MIN_DEG; the TECS_*
group of ``libraries/AP_TECS/AP_TECS.cpp``).  The names older firmware used are read too: TRIM_ARSPD_CM,
ARSPD_FBW_MIN / ARSPD_FBW_MAX, LIM_ROLL_CD, LIM_PITCH_MAX / LIM_PITCH_MIN (centi-units where the name says so).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Mapping

from mavplan.errors import InputError

ParamPairs = Iterable[tuple[str, float]] | Mapping[str, float]
"""``(NAME, value)`` pairs as a .parm file or ``Mission.params`` holds them, or a name → value mapping."""


@dataclass(frozen=True)
class ArduPlaneParams:
    """The ArduPlane parameters that shape the flown path, with ArduPlane's defaults (4.6, SITL).

    Airframe-specific tuning (servo gains, TRIM_THROTTLE) belongs to the model, not to the mission:
    the nominal throttle is the model's trim throttle, as on a tuned aircraft.
    """

    airspeed_cruise_m_s: float = 22.0     # AIRSPEED_CRUISE (TRIM_ARSPD_CM / 100 before 4.5)
    airspeed_min_m_s: float = 9.0         # AIRSPEED_MIN (ARSPD_FBW_MIN)
    airspeed_max_m_s: float = 22.0        # AIRSPEED_MAX (ARSPD_FBW_MAX)
    wp_radius_m: float = 50.0             # WP_RADIUS (ArduPlane SITL's value; 90 in the firmware)
    navl1_period_s: float = 15.0          # NAVL1_PERIOD
    navl1_damping: float = 0.75           # NAVL1_DAMPING
    navl1_xtrack_i: float = 0.02          # NAVL1_XTRACK_I
    roll_limit_deg: float = 45.0          # ROLL_LIMIT_DEG (LIM_ROLL_CD / 100)
    pitch_max_deg: float = 20.0           # PTCH_LIM_MAX_DEG (LIM_PITCH_MAX / 100)
    pitch_min_deg: float = -25.0          # PTCH_LIM_MIN_DEG (LIM_PITCH_MIN / 100)
    stall_prevention: float = 1.0         # STALL_PREVENTION (bank limited by airspeed / AIRSPEED_MIN)
    tecs_pitch_max_deg: float = 15.0      # TECS_PITCH_MAX (0: use PTCH_LIM_MAX_DEG)
    tecs_pitch_min_deg: float = 0.0       # TECS_PITCH_MIN (0: use PTCH_LIM_MIN_DEG)
    tecs_hdem_tconst_s: float = 3.0       # TECS_HDEM_TCONST
    tecs_clmb_max_m_s: float = 5.0        # TECS_CLMB_MAX
    tecs_sink_min_m_s: float = 2.0        # TECS_SINK_MIN
    tecs_sink_max_m_s: float = 5.0        # TECS_SINK_MAX
    tecs_vert_acc_m_s2: float = 7.0       # TECS_VERT_ACC (limits the pitch demand's rate: VERT_ACC / TAS)
    tecs_time_const_s: float = 5.0        # TECS_TIME_CONST
    tecs_thr_damp: float = 0.5            # TECS_THR_DAMP
    tecs_integ_gain: float = 0.1          # TECS_INTEG_GAIN
    tecs_ptch_damp: float = 0.3           # TECS_PTCH_DAMP
    tecs_spdweight: float = 1.0           # TECS_SPDWEIGHT
    tecs_rll2thr: float = 10.0            # TECS_RLL2THR
    glide_slope_min_m: float = 15.0       # GLIDE_SLOPE_MIN

    def to_dict(self) -> dict[str, float]:
        """The values under their ArduPlane 4.6 names (the aliases of older firmware left out)."""
        return {name: getattr(self, attr) for name, attr in _PARAM_NAMES.items() if name not in _ALIASES}


_PARAM_NAMES = {
    "AIRSPEED_CRUISE": "airspeed_cruise_m_s", "TRIM_ARSPD_CM": "airspeed_cruise_m_s",
    "AIRSPEED_MIN": "airspeed_min_m_s", "ARSPD_FBW_MIN": "airspeed_min_m_s",
    "AIRSPEED_MAX": "airspeed_max_m_s", "ARSPD_FBW_MAX": "airspeed_max_m_s",
    "WP_RADIUS": "wp_radius_m", "NAVL1_PERIOD": "navl1_period_s", "NAVL1_DAMPING": "navl1_damping",
    "NAVL1_XTRACK_I": "navl1_xtrack_i", "ROLL_LIMIT_DEG": "roll_limit_deg", "LIM_ROLL_CD": "roll_limit_deg",
    "PTCH_LIM_MAX_DEG": "pitch_max_deg", "LIM_PITCH_MAX": "pitch_max_deg",
    "PTCH_LIM_MIN_DEG": "pitch_min_deg", "LIM_PITCH_MIN": "pitch_min_deg",
    "STALL_PREVENTION": "stall_prevention",
    "TECS_PITCH_MAX": "tecs_pitch_max_deg", "TECS_PITCH_MIN": "tecs_pitch_min_deg",
    "TECS_HDEM_TCONST": "tecs_hdem_tconst_s", "TECS_CLMB_MAX": "tecs_clmb_max_m_s",
    "TECS_SINK_MIN": "tecs_sink_min_m_s", "TECS_SINK_MAX": "tecs_sink_max_m_s",
    "TECS_VERT_ACC": "tecs_vert_acc_m_s2",
    "TECS_TIME_CONST": "tecs_time_const_s", "TECS_THR_DAMP": "tecs_thr_damp",
    "TECS_INTEG_GAIN": "tecs_integ_gain", "TECS_PTCH_DAMP": "tecs_ptch_damp",
    "TECS_SPDWEIGHT": "tecs_spdweight", "TECS_RLL2THR": "tecs_rll2thr", "GLIDE_SLOPE_MIN": "glide_slope_min_m",
}
_CENTI = {"TRIM_ARSPD_CM", "LIM_ROLL_CD", "LIM_PITCH_MAX", "LIM_PITCH_MIN"}
_ALIASES = {"TRIM_ARSPD_CM", "LIM_ROLL_CD", "ARSPD_FBW_MIN", "ARSPD_FBW_MAX", "LIM_PITCH_MAX", "LIM_PITCH_MIN"}
_POSITIVE = ("airspeed_cruise_m_s", "airspeed_min_m_s", "airspeed_max_m_s", "navl1_period_s", "navl1_damping",
             "roll_limit_deg", "pitch_max_deg", "tecs_time_const_s", "tecs_clmb_max_m_s", "tecs_sink_min_m_s",
             "tecs_sink_max_m_s", "tecs_vert_acc_m_s2")


def param_name(attr: str) -> str:
    """The ArduPlane 4.6 name of an ``ArduPlaneParams`` field."""
    return next(n for n, a in _PARAM_NAMES.items() if a == attr and n not in _ALIASES)


def params_from(pairs: ParamPairs | None, base: ArduPlaneParams = ArduPlaneParams()) -> ArduPlaneParams:
    """ArduPlane parameters from ``(NAME, value)`` pairs (a .parm file, ``Mission.params``) over ``base``.

    Names that do not shape the flown path are ignored; a non-finite value, or a non-positive one where a
    positive one is needed, raises ``InputError`` naming the parameter.
    """
    if pairs is None:
        return base
    items = pairs.items() if isinstance(pairs, Mapping) else pairs
    values = {f: getattr(base, f) for f in base.__dataclass_fields__}
    for name, value in items:
        key = str(name).upper()
        attr = _PARAM_NAMES.get(key)
        if attr is None:
            continue
        v = float(value)
        if not math.isfinite(v):
            raise InputError(f"parameter {name} = {value} is not finite")
        if key in _CENTI:
            v /= 100.0
        values[attr] = v
    p = ArduPlaneParams(**values)
    for attr in _POSITIVE:
        if not getattr(p, attr) > 0:
            raise InputError(f"parameter {param_name(attr)} must be > 0, got {getattr(p, attr)}")
    if not p.pitch_min_deg < 0:
        raise InputError(f"parameter PTCH_LIM_MIN_DEG must be < 0, got {p.pitch_min_deg}")
    if p.airspeed_max_m_s < p.airspeed_min_m_s:
        raise InputError(f"parameter AIRSPEED_MAX ({p.airspeed_max_m_s:g}) is below AIRSPEED_MIN "
                         f"({p.airspeed_min_m_s:g})")
    return p
