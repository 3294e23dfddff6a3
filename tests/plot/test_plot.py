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
