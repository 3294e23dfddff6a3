"""Pictures of a sweep: the clearance histogram per turbulence level, and the worst tracks over the boxes.

Both return PNG bytes (the caller writes them atomically); matplotlib on its Agg canvas, no pyplot state.
"""

from __future__ import annotations

import io

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from mavplan.core.scenario import Scenario


def _png(fig: Figure) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    return buf.getvalue()


def clearance_histograms(rows: list[dict[str, str]], labels: list[str], levels: tuple[str, ...]) -> bytes:
    """One panel per (input, level): histogram of each flight's minimum clearance to a real box (m)."""
    fig = Figure(figsize=(4.2 * len(levels), 3.2 * len(labels)))
    FigureCanvasAgg(fig)
    for i, label in enumerate(labels):
        for j, level in enumerate(levels):
            ax = fig.add_subplot(len(labels), len(levels), i * len(levels) + j + 1)
            c = np.array([float(r["min_clearance_m"]) for r in rows
                          if r["scenario"] == label and r["turbulence"] == level and r["status"] != "error"])
            c = c[np.isfinite(c)]
            if len(c):
                ax.hist(c, bins=min(40, max(5, len(c) // 5)), color="tab:blue", alpha=0.8)
                entered = int(np.sum(c <= 0))
                ax.set_title(f"{label}, {level}: {entered}/{len(c)} entered a box", fontsize=9)
            else:
                ax.set_title(f"{label}, {level}: no flights", fontsize=9)
            ax.axvline(0.0, color="r", lw=1.2)
            ax.set_xlabel("min clearance to a real box (m)")
            ax.set_ylabel("flights")
    fig.tight_layout()
    return _png(fig)


def worst_tracks(scenario: Scenario, tracks: list[tuple[np.ndarray, str]]) -> bytes:
    """Top view and height-vs-distance of ``tracks`` [(pos_m (M, 3) ENU, label)] among the real and inflated boxes."""
    fig = Figure(figsize=(13, 5.5))
    FigureCanvasAgg(fig)
    top = fig.add_subplot(1, 2, 1)
    side = fig.add_subplot(1, 2, 2)
    for i, b in enumerate(scenario.obstacles):
        for grow, style in ((0.0, dict(facecolor="0.6", edgecolor="k", alpha=0.6)),
                            (scenario.margin_of(i), dict(facecolor="none", edgecolor="0.4", linestyle="--"))):
            top.add_patch(Rectangle((b.min_m[0] - grow, b.min_m[1] - grow), b.max_m[0] - b.min_m[0] + 2 * grow,
                                    b.max_m[1] - b.min_m[1] + 2 * grow, **style))
        top.annotate(f"{b.name} (top {b.max_m[2]:g} m)", (b.min_m[0], b.max_m[1]), fontsize=7)
    for k, (pos, label) in enumerate(tracks):
        colour = (0.9 - 0.6 * k / max(1, len(tracks) - 1), 0.1, 0.1 + 0.6 * k / max(1, len(tracks) - 1))
        top.plot(pos[:, 0], pos[:, 1], "-", color=colour, lw=0.9, label=label if k < 10 else None)
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pos[:, :2], axis=0), axis=1))])
        side.plot(s, pos[:, 2], "-", color=colour, lw=0.9)
    top.plot(*scenario.start_pos_m[:2], "ko")
    top.plot(*scenario.goal_pos_m[:2], "k*", ms=10)
    top.set_aspect("equal", adjustable="datalim")
    top.set_xlabel("x east (m)")
    top.set_ylabel("y north (m)")
    top.set_title(f"{scenario.name}: the {len(tracks)} flights closest to a box (10 worst labelled)", fontsize=9)
    if tracks:
        top.legend(fontsize=6, loc="lower right")
    side.set_xlabel("horizontal distance flown (m)")
    side.set_ylabel("z (m)")
    side.set_title("height along the track", fontsize=9)
    fig.tight_layout()
    return _png(fig)
