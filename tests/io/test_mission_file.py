"""``read_mission`` / ``write_mission``: the format chosen from the suffix, written atomically, read back."""

from __future__ import annotations

import dataclasses
import json

import pytest

from mavplan.core.trajectory import plan_to_json
from mavplan.errors import InputError
from mavplan.io.mission_file import mission_text, read_mission, write_mission
from mavplan.io.parm import read_params
from mavplan.mission.build import build_mission
from mavplan.mission.options import MissionOptions

from synthetic_mission import swerve


@pytest.fixture(scope="module")
def planned():
    scenario, traj = swerve()
    return scenario, traj, build_mission(scenario, traj, MissionOptions(end="land", takeoff=True))


def test_write_mission_picks_the_format_from_the_suffix(tmp_path, planned):
    _, _, m = planned
    for name in ("m.waypoints", "m.txt", "m.plan", "m.geojson", "m.parm", "m.param"):
        assert write_mission(m, tmp_path / name) == tmp_path / name
    assert (tmp_path / "m.waypoints").read_text().startswith("QGC WPL 110\n")
    assert (tmp_path / "m.txt").read_text() == (tmp_path / "m.waypoints").read_text()
    assert json.loads((tmp_path / "m.plan").read_text())["fileType"] == "Plan"
    assert json.loads((tmp_path / "m.geojson").read_text())["type"] == "FeatureCollection"
    assert read_params(tmp_path / "m.param") == m.params
    assert read_mission(tmp_path / "m.waypoints") == dataclasses.replace(m, fence=(), params=())
    assert [it.command for it in read_mission(tmp_path / "m.plan").items] == [it.command for it in m.items]
    with pytest.raises(InputError, match="already exists; pass --force"):
        write_mission(m, tmp_path / "m.plan")
    write_mission(m, tmp_path / "m.plan", force=True)


def test_unknown_suffixes_are_refused_before_anything_is_written(tmp_path, planned):
    _, _, m = planned
    with pytest.raises(InputError, match="unknown mission file type '.kml'"):
        write_mission(m, tmp_path / "m.kml")
    with pytest.raises(InputError, match="unknown mission file type '.geojson'"):
        read_mission(tmp_path / "m.geojson")  # written for maps, not read back as a mission
    assert list(tmp_path.iterdir()) == []
    assert mission_text(m, "M.WAYPOINTS").startswith("QGC WPL 110")  # the suffix in any case


def test_a_plan_json_is_the_mission_it_was_exported_with(tmp_path, planned):
    scenario, traj, m = planned
    f = tmp_path / "p.json"
    f.write_text(plan_to_json(scenario, traj, MissionOptions(end="land", takeoff=True).to_dict()))
    assert read_mission(f) == m
    px4 = read_mission(f, autopilot="px4")
    assert px4.autopilot == "px4" and len(px4.items) == len(m.items) - 1  # the same mission without a home row
    bare = tmp_path / "old.json"
    bare.write_text(plan_to_json(scenario, traj))
    with pytest.raises(InputError, match="carries no mission_options"):
        read_mission(bare)
    assert read_mission(bare, options=MissionOptions()) == build_mission(scenario, traj)
