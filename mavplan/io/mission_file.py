"""One call to read or write a mission file, the format chosen from the suffix.

=====================  =================================  ==========================================
suffix                 format                             module
=====================  =================================  ==========================================
``.waypoints``/``.txt``  QGC WPL 110 (Mission Planner)      ``mavplan.io.wpl``
``.plan``              QGroundControl plan                ``mavplan.io.qgc_plan``
``.geojson``           GeoJSON (write only)               ``mavplan.io.geojson``
``.parm``/``.param``   ArduPilot parameters (write only   ``mavplan.io.parm``
                       here; ``read_params`` reads them)
``.json``              ``mavplan plan --json`` (read      ``mavplan.mission.saved``: the mission is
                       only)                              built again with the options it carries
=====================  =================================  ==========================================
"""

from __future__ import annotations

from pathlib import Path

from mavplan.core.files import write_atomic
from mavplan.errors import InputError
from mavplan.io.geojson import write_geojson
from mavplan.io.parm import write_params
from mavplan.io.qgc_plan import read_plan, write_plan
from mavplan.io.wpl import read_waypoints, write_waypoints
from mavplan.mission import items as mi
from mavplan.mission.build import build_mission
from mavplan.mission.options import MissionOptions
from mavplan.mission.saved import load_saved_plan

READ_SUFFIXES = (".waypoints", ".txt", ".plan", ".json")
WRITE_SUFFIXES = (".waypoints", ".txt", ".plan", ".geojson", ".parm", ".param")


def read_mission(path: str | Path, autopilot: str | None = None,
                 options: MissionOptions | None = None) -> mi.Mission:
    """Read a mission file by its suffix (see the module docstring).

    ``autopilot``: for ``.waypoints`` (default ArduPilot); a ``.plan`` says its own (``firmwareType``)
    unless given.  ``options``: for a ``plan.json``, the mission options to build with instead of the
    ones the file carries (a file carrying none is refused without them).
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix in (".waypoints", ".txt"):
        return read_waypoints(path, autopilot or "ardupilot")
    if suffix == ".plan":
        return read_plan(path, autopilot)
    if suffix == ".json":
        saved = load_saved_plan(path)
        return build_mission(saved.scenario, saved.trajectory, saved.options_for(options, autopilot=autopilot))
    raise InputError(f"{path}: unknown mission file type {path.suffix!r} (expected {', '.join(READ_SUFFIXES)})")


def mission_text(mission: mi.Mission, path: str | Path) -> str:
    """The text of ``mission`` in the format ``path``'s suffix names (nothing is written)."""
    suffix = Path(path).suffix.lower()
    if suffix in (".waypoints", ".txt"):
        return write_waypoints(mission)
    if suffix == ".plan":
        return write_plan(mission)
    if suffix == ".geojson":
        return write_geojson(mission)
    if suffix in (".parm", ".param"):
        return write_params(mission)
    raise InputError(f"{path}: unknown mission file type {Path(path).suffix!r} "
                     f"(expected {', '.join(WRITE_SUFFIXES)})")


def write_mission(mission: mi.Mission, path: str | Path, *, force: bool = False) -> Path:
    """Write ``mission`` to ``path`` in the format its suffix names, atomically; an existing file is
    replaced only with ``force``.  Returns the path."""
    text = mission_text(mission, path)
    write_atomic(path, text, force=force)
    return Path(path)
