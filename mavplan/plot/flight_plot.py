"""The flight picture of ``mavplan validate --plot``: planned vs flown track, clearance and acceleration over time.

Four panels: the top view (x east, y north) among the real boxes (filled, named) and their inflated outlines
(dashed), the side view (height over time, with TECS's height demand), the clearance to the nearest real box,
and the path acceleration per axis against 1.25 × a_max.  The title names the verdict, the wind, the
turbulence and the seed; where the flown track enters a box a red cross marks it in the top and side views.
matplotlib is imported inside ``plot_flight`` only (on its Agg canvas: no GUI), so importing this module is light.
"""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np

from mavplan.core.scenario import Scenario
from mavplan.core.trajectory import Trajectory
from mavplan.flight.fly import FlightLog
from mavplan.mission.enu import mission_enu
from mavplan.mission.items import Mission
from mavplan.validate import ValidationReport


def flight_title(scenario: Scenario, log: FlightLog, report: ValidationReport) -> str:
    """``NAME: PASS|FAIL — wind W m/s from D°, turbulence T, seed S``."""
    wx, wy, _ = log.wind_m_s
    speed = math.hypot(wx, wy)
    wind = f"wind {speed:.1f} m/s from {math.degrees(math.atan2(-wx, -wy)) % 360:.0f}°" if speed > 0 else "calm"
    return (f"{scenario.name}: {'PASS' if report.passed else 'FAIL'} — {wind}, turbulence {log.turbulence}, "
            f"seed {log.seed}; min clearance {report.min_clearance_m:+.2f} m, goal miss {report.goal_miss_m:.1f} m")


def plot_flight(scenario: Scenario, mission: Mission, traj: Trajectory | None, log: FlightLog,
                report: ValidationReport, path: str | Path, dpi: int = 110) -> bytes:
    """The picture as bytes in the format of ``path``'s suffix (.png, .svg, .pdf); the caller writes it."""
    # matplotlib deferred on purpose: heavy, and needed only when a picture is asked for
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle, Polygon, Rectangle

    fig = Figure(figsize=(12, 8.5))
    FigureCanvasAgg(fig)
    ax_top = fig.add_subplot(2, 2, 1)
    ax_side = fig.add_subplot(2, 2, 2)
    ax_clr = fig.add_subplot(2, 2, 3)
    ax_acc = fig.add_subplot(2, 2, 4)
    fig.suptitle(flight_title(scenario, log, report), fontsize=10)
    for i, b in enumerate(scenario.obstacles):
        d = scenario.margin_of(i)
        real = dict(facecolor="0.6", edgecolor="k", alpha=0.6, label="real box" if i == 0 else None)
        grown = dict(facecolor="none", edgecolor="0.4", linestyle="--", label="inflated by the margin" if i == 0 else None)
        for grow, style in ((0.0, real), (d, grown)):
            ax_top.add_patch(Rectangle((b.min_m[0] - grow, b.min_m[1] - grow), b.max_m[0] - b.min_m[0] + 2 * grow,
                                       b.max_m[1] - b.min_m[1] + 2 * grow, **style))
        ax_top.annotate(f"{b.name or scenario.place_of(i)} (top {b.max_m[2]:g} m)", (b.min_m[0], b.max_m[1]), fontsize=7)
    for s in scenario.solids:
        if hasattr(s, "radius_m"):
            patch = Circle(s.center_m, s.radius_m, facecolor="0.6", edgecolor="k", alpha=0.6)
            at = (s.center_m[0], s.center_m[1] + s.radius_m)
        else:
            patch = Polygon(np.asarray(s.outline_m), closed=True, facecolor="0.6", edgecolor="k", alpha=0.6)
            at = tuple(np.asarray(s.outline_m).max(axis=0))
        ax_top.add_patch(patch)
        ax_top.annotate(f"{s.name or 'solid'} (top {s.z_max_m:g} m)", at, fontsize=7)
    wps = mission_enu(mission, scenario.origin)
    if traj is not None:
        ax_top.plot(traj.pos_m[:, 0], traj.pos_m[:, 1], "b-", lw=1, label="planned")
        ax_side.plot(traj.t_s, traj.pos_m[:, 2], "b-", lw=1, label="planned height")
    ax_top.plot(wps[:, 0], wps[:, 1], "g.", ms=4, label="mission waypoints")
    ax_top.plot(log.pos_m[:, 0], log.pos_m[:, 1], "r-", lw=1.2, label="flown")
    ax_top.plot(*scenario.start_pos_m[:2], "ko", label="start")
    ax_top.plot(*scenario.goal_pos_m[:2], "k*", ms=10, label="goal")
    ax_side.plot(log.t_s, log.pos_m[:, 2], "r-", lw=1.2, label="flown height")
    ax_side.plot(log.t_s, log.height_demand_m, "m:", lw=1, label="TECS height demand")
    entered = [o for o in report.obstacles if o.entry_pos_m is not None]
    for n, o in enumerate(entered):
        x, y, z = o.entry_pos_m  # type: ignore[misc]
        label = "enters a real box" if n == 0 else None
        ax_top.plot(x, y, "rX", ms=11, mec="k", label=label)
        ax_top.annotate(f"enters {o.name}", (x, y), xytext=(6, -12), textcoords="offset points", color="r", fontsize=8)
        t_in = o.entry_t_s if o.entry_t_s is not None else o.t_s
        ax_side.plot(t_in, z, "rX", ms=11, mec="k", label=label)
        ax_side.annotate(f"enters {o.name}", (t_in, z), xytext=(6, -12), textcoords="offset points", color="r",
                         fontsize=8)
    ax_top.set_aspect("equal", adjustable="datalim")
    ax_top.set_xlabel("x east (m)")
    ax_top.set_ylabel("y north (m)")
    ax_top.legend(fontsize=7, loc="lower right")
    ax_top.set_title("top view", fontsize=9)
    ax_side.set_xlabel("t (s)")
    ax_side.set_ylabel("z (m)")
    ax_side.set_title("side view: height over time", fontsize=9)
    ax_side.legend(fontsize=7)
    d = min((scenario.margin_of(i) for i in range(len(scenario.obstacles) + len(scenario.solids))),
            default=scenario.planner.safety_margin_m)
    ax_clr.plot(report.t_s, report.clearance_m, "r-", lw=1)
    ax_clr.axhline(d, color="0.4", ls="--", lw=1, label=f"least safety margin {d:g} m")
    ax_clr.axhline(0.0, color="k", lw=1, label="touching a real box")
    finite = report.clearance_m[np.isfinite(report.clearance_m)]
    low = float(np.min(finite)) if len(finite) else 0.0
    ax_clr.set_ylim(min(-1.0, low - 1.0), max(4 * d, 10.0))
    ax_clr.set_xlabel("t (s)")
    ax_clr.set_ylabel("clearance to the nearest real box (m)")
    ax_clr.legend(fontsize=7)
    for axis, color in enumerate("rgb"):
        ax_acc.plot(report.t_s, report.acc_m_s2[:, axis], color=color, lw=0.8, label="a" + "xyz"[axis])
        lim = report.acc_tolerance * report.a_max_m_s2[axis]
        ax_acc.axhline(lim, color=color, ls=":", lw=0.8,
                       label=f"±{report.acc_tolerance:g} × a_max (per axis, in its colour)" if axis == 0 else None)
        ax_acc.axhline(-lim, color=color, ls=":", lw=0.8)
    judged = "" if report.acc_judged else " — not judged under turbulence"
    ax_acc.set_title(f"path acceleration{judged}", fontsize=9)
    ax_acc.set_xlabel("t (s)")
    ax_acc.set_ylabel(f"acceleration over T = {report.acc_window_s:g} s (m/s²)")
    ax_acc.legend(fontsize=7, ncol=4)
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    buf = io.BytesIO()
    fig.savefig(buf, format=Path(path).suffix.lower().lstrip("."), dpi=dpi)
    return buf.getvalue()
