"""Pictures of a plan, like the paper's Figs. 2-10: the 3D path among real and inflated boxes, and the
velocity and acceleration per axis over time.

``plot_plan(scenario, traj, path)`` returns the encoded image (PNG, SVG or PDF, chosen by the suffix of
``path``); the caller writes it atomically.  matplotlib is imported here only, on its Agg canvas (no GUI, no
global pyplot state).
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from mavplan.errors import InputError
from mavplan.core.scenario import Box, Scenario
from mavplan.core.trajectory import Trajectory

FORMATS = {".png": "png", ".svg": "svg", ".pdf": "pdf"}
_AXES = "xyz"
_COLOURS = ("tab:blue", "tab:orange", "tab:green")


def image_format(path: str | Path) -> str:
    """The matplotlib format for ``path``'s suffix; ``InputError`` for an unsupported one."""
    suffix = Path(path).suffix.lower()
    if suffix not in FORMATS:
        raise InputError(f"{path}: unsupported picture format {suffix or '(none)'!r}; use .png, .svg or .pdf")
    return FORMATS[suffix]


def _box_faces(box: Box, floor_z_m: float | None = None) -> list[np.ndarray]:
    (x0, y0, z0), (x1, y1, z1) = box.min_m, box.max_m
    if floor_z_m is not None:  # the part below the floor is never flown near: draw from the floor up
        z0 = max(z0, floor_z_m)
    c = np.array([[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0],
                  [x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]])
    quads = [(0, 1, 2, 3), (4, 5, 6, 7), (0, 1, 5, 4), (2, 3, 7, 6), (1, 2, 6, 5), (0, 3, 7, 4)]
    return [c[list(q)] for q in quads]


def plot_plan(scenario: Scenario, traj: Trajectory, path: str | Path, dpi: int = 110) -> bytes:
    """The encoded picture of ``traj`` for ``scenario`` in the format of ``path``'s suffix."""
    fmt = image_format(path)
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    fig = Figure(figsize=(13, 7.5), dpi=dpi)
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(2, 2, width_ratios=(1.35, 1), hspace=0.3, wspace=0.28)
    ax3 = fig.add_subplot(grid[:, 0], projection="3d")
    pos, vel, acc, t = traj.pos_m, traj.vel_m_s, traj.acc_m_s2, traj.t_s
    floor = scenario.planner.floor_z_m
    for real, infl in zip(scenario.obstacles, scenario.inflated_obstacles):
        ax3.add_collection3d(Poly3DCollection(_box_faces(real, floor), facecolor="tab:red", alpha=0.25,
                                              edgecolor="darkred", linewidth=0.6))
        ax3.add_collection3d(Poly3DCollection(_box_faces(infl, floor), facecolor=(0, 0, 0, 0), edgecolor="grey",
                                              linewidth=0.5, linestyle="--"))
    a = traj.arrival_step
    ax3.plot(pos[: a + 1, 0], pos[: a + 1, 1], pos[: a + 1, 2], color="tab:blue", lw=1.6, label="plan")
    ax3.scatter(pos[: a + 1, 0], pos[: a + 1, 1], pos[: a + 1, 2], color="tab:blue", s=3)
    if a < traj.n_steps:
        ax3.plot(pos[a:, 0], pos[a:, 1], pos[a:, 2], color="tab:blue", lw=0.8, ls=":", label="after arrival")
    ax3.scatter(*scenario.start_pos_m, color="green", s=40, marker="o", label="start")
    ax3.scatter(*scenario.goal_pos_m, color="black", s=60, marker="*", label="goal")
    pts = [pos]
    for b in scenario.inflated_obstacles:
        pts.append(np.array([b.min_m, b.max_m]))
    allp = np.vstack(pts)
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    if scenario.planner.floor_z_m is not None:
        lo[2] = max(lo[2], scenario.planner.floor_z_m)
    hi = np.maximum(hi, lo + 1.0)  # a level flight (all z equal) would give a singular axis and a warning
    ax3.set_xlim(lo[0], hi[0])
    ax3.set_ylim(lo[1], hi[1])
    ax3.set_zlim(lo[2], hi[2])
    ax3.set_xlabel("x east [m]")
    ax3.set_ylabel("y north [m]")
    ax3.set_zlabel("z up [m]")
    ax3.legend(loc="upper left", fontsize=8)
    ax3.set_title(f"{scenario.name}: {traj.status}, Σ|a| = {traj.objective:.2f}, "
                  f"arrival {traj.t_s[a]:.2f} s (step {a}/{traj.n_steps})", fontsize=10)

    axv = fig.add_subplot(grid[0, 1])
    axa = fig.add_subplot(grid[1, 1], sharex=axv)
    for i in range(3):
        axv.plot(t, vel[:, i], color=_COLOURS[i], label=f"v{_AXES[i]}")
        axa.step(t[:-1], acc[:, i], where="post", color=_COLOURS[i], label=f"a{_AXES[i]}")
    axv.axhline(scenario.vehicle.v_max_m_s, color="grey", lw=0.6, ls="--")
    axv.axhline(-scenario.vehicle.v_max_m_s, color="grey", lw=0.6, ls="--")
    amax = max(scenario.vehicle.a_max_m_s2)
    axa.set_ylim(-1.15 * amax, 1.15 * amax)
    for ax in (axv, axa):
        ax.axvline(traj.t_s[a], color="black", lw=0.6, ls=":")
        ax.grid(True, lw=0.3)
        ax.legend(loc="upper right", fontsize=8, ncol=3)
    axv.set_ylabel("velocity [m/s]")
    axa.set_ylabel("acceleration [m/s²]")
    axa.set_xlabel("time [s]")
    vmax_seen = float(np.max(np.abs(vel))) if vel.size else 0.0
    axv.set_ylim(-1.1 * max(vmax_seen, 1.0), 1.1 * max(vmax_seen, 1.0))
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt)
    return buf.getvalue()
