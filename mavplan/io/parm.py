"""ArduPilot parameter files (``.parm``/``.param``): ``NAME VALUE`` per line, ``#`` comments.

MAVProxy ``param load`` and Mission Planner read them; Mission Planner also writes ``NAME,VALUE``, which
is read too.  A value must fit the float32 PARAM_SET carries.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

from mavplan.core.files import read_text
from mavplan.errors import InputError
from mavplan.io.item_rules import parse_number
from mavplan.mission import items as mi


_PARAM_NAME = re.compile(r"^[A-Z][A-Z0-9_]{0,15}$")


def write_params(mission: mi.Mission, comment: str = "") -> str:
    """ArduPilot parameter file: ``NAME VALUE`` per line, ``#`` comments (MAVProxy ``param load``, Mission Planner)."""
    if not mission.params:
        raise InputError("the mission carries no ArduPilot parameters (PX4 missions have none)")
    lines = ["# ArduPlane 4.5+ parameters for this mission, derived by mavplan (see docs/mission.md)"]
    if comment:
        lines += [f"# {c}" for c in comment.splitlines()]
    seen = set()
    for name, value in mission.params:
        if not _PARAM_NAME.match(name):
            raise InputError(f"parameter name {name!r} is not an ArduPilot name (A-Z, 0-9, _, at most 16)")
        if name in seen:
            raise InputError(f"parameter {name} given twice")
        if not math.isfinite(value) or abs(value) > mi.FLOAT32_MAX:
            raise InputError(f"parameter {name} = {value} is not finite or beyond a float32")
        seen.add(name)
        text = f"{value:.6f}".rstrip("0").rstrip(".")
        if float(text) != value:
            text = repr(float(value))
        lines.append(f"{name} {'0' if text == '-0' else text}")
    return "\n".join(lines) + "\n"


def read_params(path: str | Path) -> tuple[tuple[str, float], ...]:
    """Read an ArduPilot parameter file (``NAME VALUE`` or ``NAME,VALUE`` per line, ``#`` comments)."""
    path = Path(path)
    text = read_text(path, "parameter")
    out: list[tuple[str, float]] = []
    seen: set[str] = set()
    for n, line in enumerate(text.splitlines(), start=1):
        s = line.split("#", 1)[0].strip()
        if not s:
            continue
        f = [v for v in re.split(r"[,\s]+", s) if v]
        where = f"{path}: line {n}"
        if len(f) != 2:
            raise InputError(f"{where}: expected 'NAME VALUE', got {len(f)} fields")
        name = f[0]
        if not _PARAM_NAME.match(name):
            raise InputError(f"{where}: {name!r} is not an ArduPilot parameter name")
        if name in seen:
            raise InputError(f"{where}: {name} given twice")
        seen.add(name)
        value = parse_number(f[1], f"{where}: {name}")
        if abs(value) > mi.FLOAT32_MAX:
            raise InputError(f"{where}: {name}: {value:g} is beyond the float32 PARAM_SET carries")
        out.append((name, value))
    if not out:
        raise InputError(f"{path}: no parameters")
    return tuple(out)
