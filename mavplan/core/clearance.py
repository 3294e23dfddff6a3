"""Clearance of a sampled track to obstacles: the signed distance of points to a vertical prism or cylinder (boxes
have theirs in ``mavplan.core.geometry``), and the first straight piece between two samples that crosses a shape
thinner than one sample step.  Used by the verdict (``mavplan.validate``) on the flown track.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import shapely


def solid_signed_distance(pos: np.ndarray, solid: Any) -> np.ndarray:
    """Signed distance (M,) of points (M, 3) to a vertical prism or cylinder (negative inside: the depth)."""
    z_in = np.minimum(pos[:, 2] - solid.z_min_m, solid.z_max_m - pos[:, 2])          # > 0 inside the height band
    if hasattr(solid, "radius_m"):
        h_in = solid.radius_m - np.hypot(pos[:, 0] - solid.center_m[0], pos[:, 1] - solid.center_m[1])
    else:
        foot = shapely.Polygon(solid.outline_m, [list(h) for h in solid.holes_m])
        pts = shapely.points(pos[:, 0], pos[:, 1])
        h_in = shapely.distance(pts, foot.boundary) * np.where(shapely.contains_xy(foot, pos[:, 0], pos[:, 1]), 1, -1)
    inside = (z_in > 0) & (h_in > 0)
    outside = np.hypot(np.maximum(-h_in, 0.0), np.maximum(-z_in, 0.0))
    return np.where(inside, -np.minimum(z_in, h_in), outside)


def first_crossing(pos: np.ndarray, sd: np.ndarray, crosses: Any) -> int | None:
    """Index i of the first straight piece pos[i]→pos[i+1] (pos (M, 3)) that passes through a shape although
    neither sample is inside it (a box thinner than the distance flown in one sample step), else None.
    ``sd`` (M,): the samples' signed distances to the box; only pieces longer than their ends' distance
    can reach it, so only those are tested exactly (``crosses(a, b)``: the shape's exact segment test)."""
    if len(pos) < 2:
        return None
    step = np.linalg.norm(np.diff(pos, axis=0), axis=1)
    near = np.flatnonzero((sd[:-1] < step) & (sd[1:] < step))
    for i in near:
        if crosses(pos[i], pos[i + 1]):
            return int(i)
    return None
