"""The bad-input audit of the whole CLI: each case a finding that once gave a traceback-free but wrong answer (a
twenty-line usage block, exit 0, a replaced device node, a RuntimeWarning).  Every one must now be one line on
stderr naming the problem, the hierarchy's exit code, no traceback and no file written."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from cli.test_cli_obstacles import SCEN as BASE  # noqa: E402  (tests/ is on sys.path under pytest)
from mavplan.cli import main

SCEN = BASE + """[[obstacles]]
name = "b"
min_m = [20.0, 0.0, 0.0]
max_m = [40.0, 30.0, 30.0]
"""


def _scenario(tmp_path: Path, text: str = SCEN) -> str:
    f = tmp_path / "s.toml"
    f.write_text(text, encoding="utf-8")
    return str(f)


def _fails(capsys, argv: list[str], code: int, *words: str) -> str:  # noqa: ANN001
    """Run the CLI (argparse errors end in SystemExit); assert the exit code and one line naming ``words``."""
    try:
        got = main([str(a) for a in argv])
    except SystemExit as exc:
        got = exc.code
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert got == code, err
    assert "Traceback" not in err
    assert len(lines) == 1, err
    for w in words:
        assert w in lines[0], err
    return lines[0]


def _only(tmp_path: Path, *names: str) -> None:
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(names)


# ------------------------------------------------------------------ argparse: one line, not a usage block

@pytest.mark.parametrize("argv, words", [
    (["plan", "{s}", "--time-limit", "abc"], ("--time-limit", "invalid float value", "mavplan plan --help")),
    (["plan", "{s}", "--turbulence", "extreme"], ("--turbulence", "invalid choice")),
    (["plan"], ("required", "scenario")),
    (["fake-vehicle", "--system-id", "x"], ("--system-id", "invalid int")),
    (["sweep", "{s}", "--out", "o", "--seeds", "many"], ("--seeds",)),
    (["upload", "{s}"], ("--to",)),
    ([], ("COMMAND",)),
    (["fly"], ("invalid choice", "fly")),
])
def test_an_option_argparse_refuses_is_one_line(tmp_path, capsys, argv, words) -> None:  # noqa: ANN001
    s = _scenario(tmp_path)
    _fails(capsys, [a.format(s=s) for a in argv], 2, *words)
    _only(tmp_path, "s.toml")


def test_help_still_shows_the_usage(capsys) -> None:  # noqa: ANN001
    with pytest.raises(SystemExit) as exc:
        main(["plan", "--help"])
    assert exc.value.code == 0 and "usage: mavplan plan" in capsys.readouterr().out


# ------------------------------------------------------------------ outputs that are not files

def test_a_device_output_is_refused_even_with_force(tmp_path, capsys) -> None:  # noqa: ANN001
    s = _scenario(tmp_path)
    _fails(capsys, ["plan", s, "--quiet", "--json", os.devnull, "--force"], 2, os.devnull, "not a regular file")
    assert Path(os.devnull).is_char_device()


def test_a_fifo_output_is_refused(tmp_path, capsys) -> None:  # noqa: ANN001
    s, fifo = _scenario(tmp_path), tmp_path / "pipe.json"
    os.mkfifo(fifo)
    _fails(capsys, ["plan", s, "--quiet", "--json", fifo, "--force"], 2, "pipe.json", "not a regular file")
    assert fifo.is_fifo()


@pytest.mark.parametrize("target", ["kept.json", "missing.json"])
def test_a_symlink_output_is_refused_and_kept(tmp_path, capsys, target) -> None:  # noqa: ANN001
    s, link = _scenario(tmp_path), tmp_path / "link.json"
    if target == "kept.json":
        (tmp_path / target).write_text("mine")
    link.symlink_to(tmp_path / target)
    _fails(capsys, ["plan", s, "--quiet", "--json", link, "--force"], 2, "link.json", "symbolic link")
    assert link.is_symlink()
    if target == "kept.json":
        assert (tmp_path / target).read_text() == "mine"


# ------------------------------------------------------------------ names: one line of text

@pytest.mark.parametrize("old, new, where", [
    ('name = "base"', 'name = "a\\nb"', "name"),
    ('name = "b"', 'name = "x\\ty"', "obstacles[0].name"),
    ('name = "b"', 'name = "x\\u2028y"', "obstacles[0].name"),
    ('name = "base"', 'name = "  "', "name"),
])
def test_a_name_with_a_line_break_is_refused(tmp_path, capsys, old, new, where) -> None:  # noqa: ANN001
    s = _scenario(tmp_path, SCEN.replace(old, new))
    _fails(capsys, ["plan", s, "--quiet", "--json", tmp_path / "o.json"], 2, "s.toml", where)
    _only(tmp_path, "s.toml")


def test_a_solid_name_with_a_newline_is_refused(tmp_path, capsys) -> None:  # noqa: ANN001
    s = _scenario(tmp_path, SCEN + '[[obstacles]]\nname = "m\\nast"\ncenter_m = [70.0, -40.0]\nradius_m = 5.0\n'
                  'z_max_m = 30.0\n')
    _fails(capsys, ["plan", s, "--quiet"], 2, "obstacles[1].name", "control character")


def test_a_map_feature_name_with_a_newline_is_refused(tmp_path, capsys) -> None:  # noqa: ANN001
    s, geo = _scenario(tmp_path), tmp_path / "city.geojson"
    ring = [[8.5466, 47.3985], [8.5467, 47.3985], [8.5467, 47.3986], [8.5466, 47.3985]]
    geo.write_text('{"type": "FeatureCollection", "features": [{"type": "Feature", "properties": {"name": "a\\nb", '
                   f'"height_m": 5}}, "geometry": {{"type": "Polygon", "coordinates": [{ring}]}}}}]}}')
    _fails(capsys, ["plan", s, "--quiet", "--obstacles", geo], 2, "city.geojson", "feature 0", "control character")


# ------------------------------------------------------------------ cylinders too small to plan around

@pytest.mark.parametrize("radius", ["1e-300", "0.0001"])
def test_a_vanishing_cylinder_is_refused_without_a_warning(tmp_path, capsys, radius) -> None:  # noqa: ANN001
    s = _scenario(tmp_path, SCEN + f'[[obstacles]]\nname = "mast"\ncenter_m = [70.0, -40.0]\nradius_m = {radius}\n'
                  'z_max_m = 30.0\n')
    _fails(capsys, ["plan", s, "--quiet"], 2, "obstacles[1] 'mast'", "too small")


# ------------------------------------------------------------------ --validate's options without --validate

@pytest.mark.parametrize("option, value", [("--wind", "-1"), ("--seeds", "0"), ("--tail-z", "nan"),
                                           ("--scheduler", "serial"), ("--validate-rounds", "0")])
def test_a_validate_option_without_validate_is_refused(tmp_path, capsys, option, value) -> None:  # noqa: ANN001
    s = _scenario(tmp_path)
    _fails(capsys, ["plan", s, "--quiet", "--json", tmp_path / "o.json", option, value], 2, option, "--validate")
    _only(tmp_path, "s.toml")


# ------------------------------------------------------------------ --obstacles: JSON numbers only

_RING = [[8.5466, 47.3985], [8.5467, 47.3985], [8.5467, 47.3986], [8.5466, 47.3985]]


@pytest.mark.parametrize("doc, extra, words", [
    ({"type": "FeatureCollection", "features": [{"type": "Feature", "properties": {"height_m": 5}, "geometry": {
        "type": "Polygon", "coordinates": [[[True, 47.3985]] + _RING[1:]]}}]}, [], ("feature 0", "not numbers")),
    ({"type": "FeatureCollection", "features": [{"type": "Feature", "properties": {"height_m": 5}, "geometry": {
        "type": "Polygon", "coordinates": [[["8.5466", 47.3985]] + _RING[1:]]}}]}, [], ("feature 0", "not numbers")),
    ({"fileType": "Plan", "geoFence": {"circles": [{"inclusion": False, "circle": {"center": [47.3985, 8.5466],
                                                                                   "radius": True}}]}},
     ["--fence-ceiling-m", "30"], ("geoFence.circles[0]", "numbers")),
    ({"fileType": "Plan", "geoFence": {"circles": [{"inclusion": False, "circle": {"center": [True, 8.5466],
                                                                                   "radius": 3}}]}},
     ["--fence-ceiling-m", "30"], ("geoFence.circles[0]", "numbers")),
    ({"fileType": "Plan", "geoFence": {"polygons": [{"inclusion": False, "polygon": [
        [True, 8.5466], [47.3985, 8.5467], [47.3986, 8.5467]]}]}}, ["--fence-ceiling-m", "30"],
     ("geoFence.polygons[0]", "not numbers")),
])
def test_an_obstacle_file_number_that_is_a_boolean_or_string_is_refused(tmp_path, capsys, doc, extra,
                                                                        words) -> None:  # noqa: ANN001
    s, f = _scenario(tmp_path), tmp_path / "zones.json"
    f.write_text(json.dumps(doc))
    _fails(capsys, ["plan", s, "--quiet", "--json", tmp_path / "o.json", "--obstacles", f, *extra], 2, "zones.json",
           *words)
    _only(tmp_path, "s.toml", "zones.json")


# ------------------------------------------------------------------ option values

def test_validate_refuses_a_negative_seed_before_planning(tmp_path, capsys) -> None:  # noqa: ANN001
    _fails(capsys, ["validate", _scenario(tmp_path), "--seed", "-1", "--quiet"], 2, "--seed", ">= 0")


@pytest.mark.parametrize("option, value", [("--heartbeat-timeout-s", "inf"), ("--heartbeat-timeout-s", "1e300"),
                                           ("--timeout-s", "inf"), ("--item-timeout-s", "nan"),
                                           ("--retries", str(10 ** 30))])
def test_upload_refuses_a_timeout_that_waits_for_ever(tmp_path, capsys, option, value) -> None:  # noqa: ANN001
    wp = tmp_path / "m.waypoints"
    wp.write_text("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47.397742\t8.545594\t488.0\t1\n"
                  "1\t0\t3\t16\t0\t5\t0\t0\t47.3978\t8.5457\t10\t1\n")
    _fails(capsys, ["upload", wp, "--to", "udpout:127.0.0.1:9", option, value], 2, option)


@pytest.mark.parametrize("out", ["/proc/mavplan-audit/sweep", "{d}/s.toml"])
def test_sweep_refuses_an_out_folder_it_cannot_make_before_planning(tmp_path, capsys, out) -> None:  # noqa: ANN001
    s = _scenario(tmp_path)
    _fails(capsys, ["sweep", s, "--out", out.format(d=tmp_path), "--seeds", "1", "--scheduler", "serial", "--quiet"],
           2, "--out")
    _only(tmp_path, "s.toml")


# ------------------------------------------------------------------ round 2: paths, sizes, magnitudes

def test_a_file_name_too_long_for_the_filesystem_is_one_line(tmp_path, capsys) -> None:  # noqa: ANN001
    s = _scenario(tmp_path)
    _fails(capsys, ["plan", s, "--quiet", "--json", tmp_path / ("a" * 300 + ".json")], 2, "File name too long")
    _only(tmp_path, "s.toml")


def test_an_endless_input_is_refused_not_read_for_ever(capsys) -> None:  # noqa: ANN001
    _fails(capsys, ["plan", "/dev/zero", "--quiet"], 2, "/dev/zero", "larger than")


@pytest.mark.parametrize("obstacle, words", [
    ("min_m = [1e300, 1e300, 0]\nmax_m = [1.1e300, 1.1e300, 1]", ("obstacles[1].min_m", "beyond")),
    ("polygon_m = [[60, -60], [70, -60], [70, -50]]\nz_min_m = -1e308\nz_max_m = 1e308", ("obstacles[1]", "beyond")),
    ("polygon_m = [[1e12, 0], [1e12, 1], [0, 1]]\nz_max_m = 5.0", ("obstacles[1]", "beyond")),
    ("center_m = [1e12, 0]\nradius_m = 1.0\nz_max_m = 5.0", ("obstacles[1]", "beyond")),
])
def test_a_coordinate_beyond_the_earth_is_refused(tmp_path, capsys, obstacle, words) -> None:  # noqa: ANN001
    _fails(capsys, ["plan", _scenario(tmp_path, SCEN + "[[obstacles]]\n" + obstacle + "\n"), "--quiet"], 2, *words)


def test_a_start_a_billion_metres_out_is_refused(tmp_path, capsys) -> None:  # noqa: ANN001
    s = _scenario(tmp_path, SCEN.replace("pos_m = [-40.0, 15.0, 10.0]", "pos_m = [1e9, 15.0, 10.0]"))
    _fails(capsys, ["plan", s, "--quiet"], 2, "start.pos_m", "beyond")


def test_a_polygon_with_points_a_hair_apart_is_planned(tmp_path, capsys) -> None:  # noqa: ANN001
    s = _scenario(tmp_path, SCEN + "[[obstacles]]\npolygon_m = [[60, 60], [70, 60], [70, 60.0000000000001], "
                  "[70, 70]]\nz_max_m = 5.0\n")
    assert main(["plan", s, "--quiet", "--time-limit", "20"]) == 0, capsys.readouterr().err  # was a shapely ValueError


def test_fence_ceiling_without_obstacles_is_refused(tmp_path, capsys) -> None:  # noqa: ANN001
    _fails(capsys, ["plan", _scenario(tmp_path), "--quiet", "--fence-ceiling-m", "-5"], 2, "--fence-ceiling-m",
           "--obstacles")


def test_plan_upload_checks_the_set_params_file_before_writing(tmp_path, capsys) -> None:  # noqa: ANN001
    s = _scenario(tmp_path)
    _fails(capsys, ["plan", s, "--quiet", "--json", tmp_path / "o.json", "--upload", "udpout:127.0.0.1:9",
                    "--set-params", tmp_path / "none.parm"], 2, "none.parm", "no such parameter file")
    _only(tmp_path, "s.toml")


@pytest.mark.parametrize("argv, words", [
    (["--scenario", "{s}"], ("is a scenario file already",)),
    (["--seeds", str(10 ** 12)], ("--seeds", "1..")),
])
def test_sweep_refuses_before_planning(tmp_path, capsys, argv, words) -> None:  # noqa: ANN001
    s = _scenario(tmp_path)
    _fails(capsys, ["sweep", s, "--out", tmp_path / "out", "--quiet", *[a.format(s=s) for a in argv]], 2, *words)
    _only(tmp_path, "s.toml")


# ------------------------------------------------------------------ round 3 (in-process fuzzing): values with newlines

def test_a_string_with_a_newline_where_a_number_belongs_is_quoted_on_one_line(tmp_path, capsys) -> None:  # noqa: ANN001
    s = _scenario(tmp_path, SCEN + '[[obstacles]]\ncenter_m = [70.0, -40.0]\nradius_m = "5\\n6"\nz_max_m = 30.0\n')
    line = _fails(capsys, ["plan", s, "--quiet"], 2, "obstacles[1].radius_m", "expected a finite number")
    assert "'5\\n6'" in line


def test_a_geometry_type_with_a_newline_is_quoted_on_one_line(tmp_path, capsys) -> None:  # noqa: ANN001
    geo = tmp_path / "city.geojson"
    geo.write_text(json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"height_m": 5}, "geometry": {"type": "Poly\ngon", "coordinates": []}}]}))
    _fails(capsys, ["plan", _scenario(tmp_path), "--quiet", "--obstacles", geo], 2, "feature 0", "only Polygon")


def test_a_nan_map_coordinate_is_refused_without_a_shapely_warning(tmp_path, capsys) -> None:  # noqa: ANN001
    geo = tmp_path / "city.geojson"
    geo.write_text('{"type": "FeatureCollection", "features": [{"type": "Feature", "properties": {"height_m": 5}, '
                   '"geometry": {"type": "MultiPolygon", "coordinates": [[[[8.5466, 47.3985], [8.5467, 47.3985], '
                   '[8.5467, 47.3986], [8.5466, 47.3985]]], [[[NaN, 47.3985], [8.5471, 47.3985], [8.5471, 47.3986], '
                   '[8.5470, 47.3985]]]]}}]}')
    _fails(capsys, ["plan", _scenario(tmp_path), "--quiet", "--obstacles", geo], 2, "feature 0 part 1", "finite")


def test_a_qgc_item_type_with_a_newline_is_quoted_on_one_line(tmp_path, capsys) -> None:  # noqa: ANN001
    plan = tmp_path / "m.plan"
    plan.write_text(json.dumps({"fileType": "Plan", "version": 1, "groundStation": "QGroundControl", "mission": {
        "version": 2, "firmwareType": 3, "vehicleType": 1, "cruiseSpeed": 15, "hoverSpeed": 5,
        "plannedHomePosition": [47.397742, 8.545594, 488.0],
        "items": [{"type": "Complex\nItem", "complexItemType": "survey"}]},
        "geoFence": {"version": 2, "polygons": [], "circles": []}, "rallyPoints": {"version": 2, "points": []}}))
    _fails(capsys, ["upload", plan, "--to", "udpout:127.0.0.1:9"], 2, "mission.items[0]", "'Complex\\nItem'")


def test_validate_refuses_a_mission_file_made_for_another_place(tmp_path, capsys) -> None:  # noqa: ANN001
    wp = tmp_path / "far.waypoints"  # home at ArduPilot's CMAC, the scenario's origin in Zurich
    wp.write_text("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t-35.363261\t149.165230\t584\t1\n"
                  "1\t0\t3\t16\t0\t5\t0\t0\t-35.3632\t149.1660\t20\t1\n")
    _fails(capsys, ["validate", wp, "--scenario", _scenario(tmp_path), "--quiet", "--report", tmp_path / "r.json"], 2,
           "far.waypoints", "km from the origin", "--scenario")
    _only(tmp_path, "far.waypoints", "s.toml")


@pytest.mark.parametrize("radius", [0.5, 40000.0, 1e12])
def test_a_loiter_radius_outside_what_arduplane_stores_is_refused(radius):
    from mavplan.errors import InputError
    from mavplan.mission.options import MissionOptions
    with pytest.raises(InputError, match="loiter_radius_m must be within 1–32767 m"):
        MissionOptions(loiter_radius_m=radius).check()


@pytest.mark.link
def test_a_sweep_whose_scheduler_does_not_answer_leaves_no_output(tmp_path, capsys):
    from mavplan.cli import main
    out = tmp_path / "sweep-out"
    code = main(["sweep", str(Path(__file__).resolve().parents[2] / "missions" / "paper-1.toml"), "--seeds", "2", "--out", str(out), "--scheduler",
                 "tcp://127.0.0.1:9", "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "no Dask scheduler answers" in err[0]
    assert not out.exists()   # neither a header-only flights.csv nor the folder made for it


@pytest.mark.parametrize("edit, message", [
    (lambda d: d["t_s"].reverse(), "t_s must increase from step to step"),
    (lambda d: d["t_s"].__setitem__(2, d["t_s"][1]), "t_s[2] ="),
    (lambda d: d.__setitem__("mip_gap", -1.0), "mip_gap must be >= 0"),
])
def test_a_plan_json_with_times_out_of_order_or_a_negative_gap_is_refused(tmp_path, capsys, edit, message):
    from mavplan.cli import main
    from mavplan.core.scenario import load_scenario
    from mavplan.core.trajectory import plan_to_json
    from mavplan.plan.solve import plan
    root = Path(__file__).resolve().parents[2]
    scenario = load_scenario(root / "missions" / "paper-3.toml")
    d = json.loads(plan_to_json(scenario, plan(scenario, time_limit_s=20, quiet=True)))
    edit(d)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(d))
    out = tmp_path / "m.waypoints"
    assert main(["export", str(path), "--waypoints", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0] and "bad.json" in err[0] and not out.exists()
