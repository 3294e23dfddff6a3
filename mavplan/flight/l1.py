"""ArduPlane's lateral guidance: L1 (``libraries/AP_L1_Control/AP_L1_Control.cpp``) and the waypoint geometry.

``L1.update`` is ``AP_L1_Control::update_waypoint`` in the NE frame (x north, y east): the lateral
acceleration demand from the leg prev→next, the position and the ground velocity.  ``past_finish_line`` is
``Location::past_interval_finish_line`` (``libraries/AP_Common/Location.cpp``), which ArduPlane's
``verify_nav_wp`` uses to switch waypoints.
"""

from __future__ import annotations

import math

import numpy as np

from mavplan.flight.params import ArduPlaneParams


def wrap_pi(a: float) -> float:
    """``a`` (rad) wrapped into [-π, π)."""
    return (a + math.pi) % (2 * math.pi) - math.pi


class L1:
    """ArduPlane's AP_L1_Control::update_waypoint (NE frame, x north, y east): lateral acceleration demand."""

    def __init__(self, p: ArduPlaneParams):
        self.p = p
        self.xtrack_i = 0.0
        self.l1_dist = 0.0
        self.last_nu = 0.0

    def update(self, prev_ne: np.ndarray, next_ne: np.ndarray, pos_ne: np.ndarray, gs_ne: np.ndarray,
               yaw_rad: float, dt: float) -> float:
        p = self.p
        k_l1 = 4.0 * p.navl1_damping**2
        gs = max(float(np.hypot(*gs_ne)), 0.1)
        if float(np.hypot(*gs_ne)) < 0.1:
            gs_ne = np.array([math.cos(yaw_rad), math.sin(yaw_rad)]) * 0.1
        self.l1_dist = max(0.3183099 * p.navl1_damping * p.navl1_period_s * gs, 0.0)
        ab = next_ne - prev_ne
        ab_len = float(np.hypot(*ab))
        if ab_len < 1e-6:
            ab = next_ne - pos_ne
            if float(np.hypot(*ab)) < 1e-6:
                ab = np.array([math.cos(yaw_rad), math.sin(yaw_rad)])
        ab = ab / float(np.hypot(*ab))
        a_air = pos_ne - prev_ne
        xtrack = a_air[0] * ab[1] - a_air[1] * ab[0]
        wp_a_dist = float(np.hypot(*a_air))
        along = float(np.dot(a_air, ab))
        cross = lambda u, v: u[0] * v[1] - u[1] * v[0]  # noqa: E731
        if wp_a_dist > self.l1_dist and along / max(wp_a_dist, 1.0) < -0.7071:
            u = -a_air / max(wp_a_dist, 1e-9)
            nu = math.atan2(cross(gs_ne, u), float(np.dot(gs_ne, u)))
        elif along > ab_len + gs * 3.0:
            b_air = pos_ne - next_ne
            u = -b_air / max(float(np.hypot(*b_air)), 1e-9)
            nu = math.atan2(cross(gs_ne, u), float(np.dot(gs_ne, u)))
        else:
            nu2 = math.atan2(cross(gs_ne, ab), float(np.dot(gs_ne, ab)))
            sine_nu1 = min(max(xtrack / max(self.l1_dist, 0.1), -0.7071), 0.7071)
            nu1 = math.asin(sine_nu1)
            if p.navl1_xtrack_i <= 0:
                self.xtrack_i = 0.0
            elif abs(nu1) < math.radians(5):
                self.xtrack_i = min(max(self.xtrack_i + nu1 * p.navl1_xtrack_i * dt, -0.1), 0.1)
            nu = nu1 + self.xtrack_i + nu2
        # prevent_indecision: keep turning the same way when the target is nearly behind
        if abs(nu) > math.radians(170) and abs(self.last_nu) > math.radians(150) and \
                abs(wrap_pi(nu - self.last_nu)) > math.radians(120) and nu * self.last_nu < 0:
            nu = self.last_nu
        self.last_nu = nu
        nu = min(max(nu, -1.5708), 1.5708)
        return k_l1 * gs * gs / max(self.l1_dist, 0.1) * math.sin(nu)

    def turn_distance(self, wp_radius_m: float, turn_angle_deg: float) -> float:
        d90 = min(wp_radius_m, self.l1_dist)
        a = abs(turn_angle_deg)
        return d90 if a >= 90 else d90 * a / 90.0


def past_finish_line(pos: np.ndarray, a: np.ndarray, b: np.ndarray) -> bool:
    """Location::past_interval_finish_line: beyond the line through b perpendicular to a→b (horizontal)."""
    ab = b[:2] - a[:2]
    if float(np.dot(ab, ab)) < 1e-12:
        return True
    return float(np.dot(pos[:2] - b[:2], ab)) >= 0.0


def bearing(a: np.ndarray, b: np.ndarray) -> float:
    """Bearing a→b in degrees from north (ENU input)."""
    return math.degrees(math.atan2(b[0] - a[0], b[1] - a[1]))
