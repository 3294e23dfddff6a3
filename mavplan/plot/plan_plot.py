"""Pictures of a plan, like the paper's Figs. 2-10, readable without the docs: the 3D path among the real and
inflated boxes, a top view and a side view beside it, and the velocity and acceleration per axis over time
with their limits.  Boxes carry their names; with a ``mission`` the exported waypoints (and the loiter circle)
are drawn where they are.

``plot_plan(scenario, traj, path, mission=...)`` returns the encoded image (PNG, SVG or PDF, chosen by the
suffix of ``path``); the caller writes it atomically.  matplotlib is imported inside ``plot_plan`` only, on
its Agg canvas (no GUI, no global pyplot state): it is heavy, and only pictures need it.
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from shapely.geometry import Polygon
from shapely.ops import unary_union

from mavplan.core.scenario import Scenario
from mavplan.core.trajectory import Trajectory
from mavplan.errors import InputError
from mavplan.mission.enu import mission_enu, positional_items
from mavplan.mission.items import CMD_NAV_LOITER_UNLIM, Mission

FORMATS = {".png": "png", ".svg": "svg", ".pdf": "pdf"}
_AXES = "xyz"
_AXIS_NAMES = ("x east [m]", "y north [m]", "z up [m]")
_COLOURS = ("tab:blue", "tab:orange", "tab:green")
_REAL = dict(facecolor="tab:red", alpha=0.25, edgecolor="darkred", linewidth=0.6)
_INFLATED = dict(facecolor="none", edgecolor="grey", linewidth=0.6, linestyle="--")
_WAYPOINT = dict(color="black", marker="D", s=14, zorder=5)


def image_format(path: str | Path) -> str:
    """The matplotlib format for ``path``'s suffix; ``InputError`` for an unsupported one."""
    suffix = Path(path).suffix.lower()
    if suffix not in FORMATS:
        raise InputError(f"{path}: unsupported picture format {suffix or '(none)'!r}; use .png, .svg or .pdf")
    return FORMATS[suffix]


@dataclass(frozen=True)
class _Outline:
    """An obstacle as drawn: ``name``; footprints ``real_xy`` / ``grown_xy`` (K, 2) (the grown one by its
    margin), each from ``z_m[0]`` to ``z_m[1]`` (real) and ``grown_z_m`` (grown)."""

    name: str
    real_xy: np.ndarray
    z_m: tuple[float, float]
    grown_xy: np.ndarray
    grown_z_m: tuple[float, float]


def _rect(lo: Any, hi: Any) -> np.ndarray:
    return np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]], float)


def _outlines(scenario: Scenario) -> list[_Outline]:
    """Every obstacle of ``scenario`` as an outline: the boxes, then the polygon prisms and cylinders."""
    out = [_Outline(box.name or scenario.place_of(b), _rect(box.min_m, box.max_m), (box.min_m[2], box.max_m[2]),
                    _rect(grown.min_m, grown.max_m), (grown.min_m[2], grown.max_m[2]))
           for b, (box, grown) in enumerate(zip(scenario.obstacles, scenario.inflated_obstacles))]
    for s, solid in enumerate(scenario.solids):
        m = scenario.solid_margin_of(s)
        foot = unary_union([Polygon(p.xy_m) for p in solid.pieces])
        grown = foot.buffer(m, join_style=2)  # faces moved out by m, corners mitred (as Prism.inflated)
        out.append(_Outline(solid.name or scenario.place_of(len(scenario.obstacles) + s),
                            np.asarray(foot.exterior.coords), (solid.z_min_m, solid.z_max_m),
                            np.asarray(grown.exterior.coords), (solid.z_min_m - m, solid.z_max_m + m)))
    return out


def _prism_faces(xy: np.ndarray, z: tuple[float, float], floor_z_m: float | None) -> list[np.ndarray]:
    """Walls, bottom and top (3D polygons) of the footprint ``xy`` (K, 2) extruded over ``z``."""
    z0, z1 = z
    if floor_z_m is not None:  # the part below the floor is never flown near: draw from the floor up
        z0 = max(z0, floor_z_m)
    ring = xy[:-1] if np.allclose(xy[0], xy[-1]) else xy
    low, high = np.column_stack([ring, np.full(len(ring), z0)]), np.column_stack([ring, np.full(len(ring), z1)])
    walls = [np.array([low[k], low[(k + 1) % len(ring)], high[(k + 1) % len(ring)], high[k]]) for k in range(len(ring))]
    return walls + [low, high]


def _mission_points(mission: Mission | None, scenario: Scenario) -> tuple[np.ndarray, list[tuple[np.ndarray, float]]]:
    """The exported waypoints (W, 3) in the scenario's ENU metres, and the loiter circles (centre, radius)."""
    if mission is None:
        return np.zeros((0, 3)), []
    items, enu = positional_items(mission), mission_enu(mission, scenario.origin)
    loiters = [(p, abs(it.param3)) for it, p in zip(items, enu) if it.command == CMD_NAV_LOITER_UNLIM]
    keep = [k for k, it in enumerate(items) if it.command != CMD_NAV_LOITER_UNLIM]
    return (enu[keep] if keep else np.zeros((0, 3))), loiters


def _limits(scenario: Scenario, traj: Trajectory, wps: np.ndarray,
            loiters: list[tuple[np.ndarray, float]]) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper corners (3,) of what is drawn: the path, boxes, waypoints, loiter circles; floor-clipped."""
    pts = [traj.pos_m, wps.reshape(-1, 3)]
    pts += [np.column_stack([o.grown_xy, np.full(len(o.grown_xy), z)]) for o in _outlines(scenario) for z in o.grown_z_m]
    pts += [np.array([c - [r, r, 0.0], c + [r, r, 0.0]]) for c, r in loiters]
    allp = np.vstack(pts)
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    if scenario.planner.floor_z_m is not None:
        lo[2] = max(lo[2], scenario.planner.floor_z_m)
    return lo, np.maximum(hi, lo + 1.0)  # a level flight (all z equal) would give a singular axis and a warning


def _side_axis(scenario: Scenario) -> int:
    """The horizontal axis the side view shows: the one along which start and goal lie farther apart."""
    d = np.abs(np.subtract(scenario.goal_pos_m, scenario.start_pos_m))
    return 0 if d[0] >= d[1] else 1


def _draw_3d(ax: Any, scenario: Scenario, traj: Trajectory, wps: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> None:
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # (with matplotlib: see the module docstring)

    floor = scenario.planner.floor_z_m
    for o in _outlines(scenario):
        ax.add_collection3d(Poly3DCollection(_prism_faces(o.real_xy, o.z_m, floor), **_REAL))
        ax.add_collection3d(Poly3DCollection(_prism_faces(o.grown_xy, o.grown_z_m, floor), **_INFLATED))
        c = o.real_xy.mean(axis=0)
        ax.text(c[0], c[1], min(o.z_m[1], hi[2]), o.name, fontsize=7, color="darkred")
    pos, a = traj.pos_m, traj.arrival_step
    ax.plot(pos[: a + 1, 0], pos[: a + 1, 1], pos[: a + 1, 2], color="tab:blue", lw=1.6)
    ax.scatter(pos[: a + 1, 0], pos[: a + 1, 1], pos[: a + 1, 2], color="tab:blue", s=3)
    if a < traj.n_steps:
        ax.plot(pos[a:, 0], pos[a:, 1], pos[a:, 2], color="tab:blue", lw=0.8, ls=":")
    if len(wps):
        ax.scatter(wps[:, 0], wps[:, 1], wps[:, 2], **_WAYPOINT)
    ax.scatter(*scenario.start_pos_m, color="green", s=40, marker="o")
    ax.scatter(*scenario.goal_pos_m, color="black", s=60, marker="*")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    for setter, name in zip((ax.set_xlabel, ax.set_ylabel, ax.set_zlabel), _AXIS_NAMES):
        setter(name)
    ax.set_title(f"{scenario.name}: {traj.status}, Σ|a| = {traj.objective:.2f}, "
                 f"arrival {traj.t_s[a]:.2f} s (step {a}/{traj.n_steps})", fontsize=10)


def _draw_view(ax: Any, scenario: Scenario, traj: Trajectory, wps: np.ndarray, loiters: list[tuple[np.ndarray, float]],
               axes: tuple[int, int], lo: np.ndarray, hi: np.ndarray) -> None:
    """One orthographic view (the two ENU ``axes``) with the boxes, their names, the path and the waypoints."""
    from matplotlib.patches import Circle, Polygon as Patch, Rectangle  # (with matplotlib: see the docstring)

    i, j = axes
    for o in _outlines(scenario):
        for xy, z, style in ((o.real_xy, o.z_m, _REAL), (o.grown_xy, o.grown_z_m, _INFLATED)):
            if j != 2:  # top view: the footprint itself
                ax.add_patch(Patch(xy, closed=True, **style))
            else:  # side view: its extent along axis i, from its bottom (or the floor) to its top
                z0 = max(z[0], lo[2])
                ax.add_patch(Rectangle((xy[:, i].min(), z0), np.ptp(xy[:, i]), z[1] - z0, **style))
        mid = 0.5 * (o.real_xy[:, i].min() + o.real_xy[:, i].max())
        at = min(o.z_m[1], hi[2]) if j == 2 else float(o.real_xy[:, 1].mean())
        ax.text(mid, at, o.name, fontsize=7, color="darkred", ha="center", va="bottom" if j == 2 else "center")
    pos, a = traj.pos_m, traj.arrival_step
    ax.plot(pos[: a + 1, i], pos[: a + 1, j], color="tab:blue", lw=1.4)
    if a < traj.n_steps:
        ax.plot(pos[a:, i], pos[a:, j], color="tab:blue", lw=0.8, ls=":")
    if len(wps):
        ax.scatter(wps[:, i], wps[:, j], **_WAYPOINT)
        ax.plot(wps[:, i], wps[:, j], color="black", lw=0.5, alpha=0.6)
    if j != 2:
        for centre, r in loiters:
            ax.add_patch(Circle((centre[i], centre[j]), r, facecolor="none", edgecolor="purple", lw=0.8, ls="-."))
    else:
        for z, name in ((scenario.planner.floor_z_m, "floor"), (scenario.planner.ceiling_z_m, "ceiling")):
            if z is not None:
                ax.axhline(z, color="saddlebrown" if name == "floor" else "navy", lw=0.9, ls="-.")
    s, g = scenario.start_pos_m, scenario.goal_pos_m
    ax.scatter([s[i]], [s[j]], color="green", s=30, marker="o", zorder=6)
    ax.scatter([g[i]], [g[j]], color="black", s=50, marker="*", zorder=6)
    pad_i, pad_j = 0.03 * (hi[i] - lo[i]), 0.05 * (hi[j] - lo[j])
    ax.set_xlim(lo[i] - pad_i, hi[i] + pad_i)
    ax.set_ylim(lo[j] - (pad_j if j != 2 else 0.0), hi[j] + pad_j)
    ax.set_xlabel(_AXIS_NAMES[i])
    ax.set_ylabel(_AXIS_NAMES[j])
    ax.grid(True, lw=0.3)
    if j != 2:
        ax.set_aspect("equal", adjustable="box")
        ax.set_title("top view", fontsize=9)
    else:
        ax.set_title(f"side view (looking {'north' if i == 0 else 'west'})", fontsize=9)


def _draw_rates(axv: Any, axa: Any, scenario: Scenario, traj: Trajectory) -> None:
    """Velocity and acceleration per axis over time, with ±v_max and ±a_max per axis."""
    t, vel, acc, a = traj.t_s, traj.vel_m_s, traj.acc_m_s2, traj.arrival_step
    vmax, amax = scenario.vehicle.v_max_m_s, scenario.vehicle.a_max_m_s2
    for k in range(3):
        axv.plot(t, vel[:, k], color=_COLOURS[k], label=f"v{_AXES[k]}")
        axa.step(t[:-1], acc[:, k], where="post", color=_COLOURS[k], label=f"a{_AXES[k]}")
        axa.axhline(amax[k], color=_COLOURS[k], lw=0.6, ls="--", label=f"±a_max,{_AXES[k]} = {amax[k]:g} m/s²")
        axa.axhline(-amax[k], color=_COLOURS[k], lw=0.6, ls="--")
    axv.axhline(vmax, color="grey", lw=0.6, ls="--", label=f"±v_max = {vmax:g} m/s")
    axv.axhline(-vmax, color="grey", lw=0.6, ls="--")
    axa.set_ylim(-1.15 * max(amax), 1.15 * max(amax))
    vmax_seen = float(np.max(np.abs(vel))) if vel.size else 0.0
    span = 1.1 * max(vmax_seen, vmax, 1.0)  # the limit lines stay in view
    axv.set_ylim(-span, span)
    for ax in (axv, axa):
        ax.axvline(t[a], color="black", lw=0.6, ls=":", label="arrival")
        ax.grid(True, lw=0.3)
        ax.legend(loc="upper right", fontsize=7, ncol=2)
    axv.set_ylabel("velocity [m/s]")
    axa.set_ylabel("acceleration [m/s²]")
    axa.set_xlabel("time [s]")


def _legend_handles(scenario: Scenario, traj: Trajectory, n_wps: int, n_loiters: int) -> list[Any]:
    from matplotlib.lines import Line2D  # (with matplotlib: see the module docstring)
    from matplotlib.patches import Patch

    handles: list[Any] = []
    margins = sorted({scenario.margin_of(b) for b in range(len(scenario.obstacles) + len(scenario.solids))})
    if margins:
        grown = f"{margins[0]:g} m" if len(margins) == 1 else f"{margins[0]:g}–{margins[-1]:g} m"
        handles += [Patch(label="obstacle (real)", **_REAL),
                    Patch(label=f"grown by the safety margin ({grown})", **_INFLATED)]
    handles.append(Line2D([], [], color="tab:blue", lw=1.6, label="planned path"))
    if traj.arrival_step < traj.n_steps:
        handles.append(Line2D([], [], color="tab:blue", lw=0.8, ls=":", label="after arrival"))
    if n_wps:
        handles.append(Line2D([], [], color="black", marker="D", ms=4, lw=0.5, label=f"exported waypoints ({n_wps})"))
    if n_loiters:
        handles.append(Line2D([], [], color="purple", lw=0.8, ls="-.", label="loiter circle"))
    handles += [Line2D([], [], color="green", marker="o", lw=0, label="start"),
                Line2D([], [], color="black", marker="*", ms=9, lw=0, label="goal")]
    if scenario.planner.floor_z_m is not None:
        handles.append(Line2D([], [], color="saddlebrown", lw=0.9, ls="-.",
                              label=f"floor z = {scenario.planner.floor_z_m:g} m"))
    if scenario.planner.ceiling_z_m is not None:
        handles.append(Line2D([], [], color="navy", lw=0.9, ls="-.",
                              label=f"ceiling z = {scenario.planner.ceiling_z_m:g} m"))
    return handles


def plot_plan(scenario: Scenario, traj: Trajectory, path: str | Path, dpi: int = 110, *,
              mission: Mission | None = None) -> bytes:
    """The encoded picture of ``traj`` for ``scenario`` in the format of ``path``'s suffix; with ``mission``,
    its exported waypoints too."""
    fmt = image_format(path)
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # (see the module docstring)
    from matplotlib.figure import Figure

    wps, loiters = _mission_points(mission, scenario)
    lo, hi = _limits(scenario, traj, wps, loiters)
    fig = Figure(figsize=(18, 8.5), dpi=dpi)
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(2, 3, width_ratios=(1.25, 1, 1), hspace=0.32, wspace=0.28, bottom=0.14,
                            left=0.03, right=0.98, top=0.93)
    _draw_3d(fig.add_subplot(grid[:, 0], projection="3d"), scenario, traj, wps, lo, hi)
    side = _side_axis(scenario)
    _draw_view(fig.add_subplot(grid[0, 1]), scenario, traj, wps, loiters, (0, 1), lo, hi)
    _draw_view(fig.add_subplot(grid[1, 1]), scenario, traj, wps, loiters, (side, 2), lo, hi)
    axv = fig.add_subplot(grid[0, 2])
    _draw_rates(axv, fig.add_subplot(grid[1, 2], sharex=axv), scenario, traj)
    handles = _legend_handles(scenario, traj, len(wps), len(loiters))
    fig.legend(handles=handles, loc="lower center", ncol=min(len(handles), 6), fontsize=8, frameon=False)
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt)
    return buf.getvalue()
