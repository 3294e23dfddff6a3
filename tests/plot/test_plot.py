"""plot_plan: encoded pictures in the format the suffix asks for, without touching pyplot's global state."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from mavplan.errors import InputError
from mavplan.plot.plan_plot import image_format, plot_plan


def test_png_svg_pdf_by_suffix(paper_plan_of):
    scenario, traj = paper_plan_of(3)
    assert plot_plan(scenario, traj, "x.png", dpi=40)[:8] == b"\x89PNG\r\n\x1a\n"
    svg = plot_plan(scenario, traj, "x.SVG").decode("utf-8")
    assert "<svg" in svg and "acceleration" in svg and "velocity" in svg
    assert plot_plan(scenario, traj, "x.pdf")[:5] == b"%PDF-"


def test_plot_does_not_select_a_gui_backend(paper_plan_of):
    scenario, traj = paper_plan_of(3)
    had_pyplot = "matplotlib.pyplot" in sys.modules
    plot_plan(scenario, traj, "x.png", dpi=40)
    assert ("matplotlib.pyplot" in sys.modules) == had_pyplot


@pytest.mark.parametrize("name", ["plan.gif", "plan", "plan.jpeg.txt"])
def test_unsupported_suffix_is_input_error(name):
    with pytest.raises(InputError, match="unsupported picture format"):
        image_format(name)


def test_level_flight_plots_without_warnings():
    # all z equal: matplotlib warned "Attempting to set identical low and high zlims" on stderr
    import warnings

    from synthetic_mission import swerve

    import dataclasses

    scenario, traj = swerve()
    scenario = dataclasses.replace(scenario, obstacles=())  # no box to give the z axis a height
    assert float(np.ptp(traj.pos_m[:, 2])) == 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert plot_plan(scenario, traj, "x.png", dpi=40)[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow
def test_top_and_side_views_legend_names_and_exported_waypoints_are_drawn():
    import dataclasses

    from mavplan.mission.build import MissionOptions, build_mission
    from synthetic_mission import swerve

    scenario, traj = swerve()
    mission = build_mission(scenario, traj, MissionOptions(spacing_s=2.0))
    n_wps = sum(it.command == 16 for it in mission.items[1:])  # NAV_WAYPOINTs after the home row
    svg = plot_plan(scenario, traj, "x.svg", mission=mission).decode("utf-8")  # (SVG keeps each text as a comment)
    for text in ("top view", "side view", "obstacle (real)", "grown by the safety margin (2 m)",
                 f"exported waypoints ({n_wps})", "loiter circle", "±v_max = 36 m/s", "±a_max,z",
                 "floor z = 0 m", *(box.name for box in scenario.obstacles)):
        assert text in svg, text
    from mavplan.core.shapes import cylinder, polygon_prism

    solids = (cylinder((60.0, 60.0), 5.0, 0.0, 30.0, name="tower"),
              polygon_prism([(120.0, 40.0), (140.0, 40.0), (130.0, 60.0)], 0.0, 30.0, name="hall"))
    plain = plot_plan(dataclasses.replace(scenario, solids=solids), traj, "x.svg").decode("utf-8")
    assert "tower" in plain and "hall" in plain  # polygon and cylinder obstacles are drawn and named too
    assert "exported waypoints" not in plain and "top view" in plain  # without a mission: no waypoints


def test_ceiling_is_drawn_and_named_in_the_legend():
    import dataclasses

    from synthetic_mission import swerve

    scenario, traj = swerve()
    capped = dataclasses.replace(scenario, planner=dataclasses.replace(scenario.planner, ceiling_z_m=45.0))
    assert "ceiling z = 45 m" in plot_plan(capped, traj, "x.svg").decode("utf-8")
