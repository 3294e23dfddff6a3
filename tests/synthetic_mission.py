"""Synthetic scenarios and exact double-integrator trajectories for the mission tests (no solver needed)."""

from __future__ import annotations

import numpy as np

from mavplan.core.scenario import Box, Origin, Planner, Scenario, Vehicle
from mavplan.core.trajectory import Trajectory

ORIGIN = Origin(-35.363261, 149.165230, 584.0)  # ArduPilot SITL's CMAC home


def integrate(p0, v0, acc, dt: float, status: str = "optimal") -> Trajectory:
    """Trajectory from a start state and per-step accelerations acc (N, 3): exact double integrator."""
    acc = np.asarray(acc, float)
    n = len(acc)
    pos = np.zeros((n + 1, 3))
    vel = np.zeros((n + 1, 3))
    pos[0], vel[0] = p0, v0
    for k in range(n):
        pos[k + 1] = pos[k] + vel[k] * dt + 0.5 * acc[k] * dt * dt
        vel[k + 1] = vel[k] + acc[k] * dt
    return Trajectory(np.arange(n + 1) * dt, pos, vel, acc, n, dt, 0.0, 0.0, 0.01, status)


def swerve(speed_m_s: float = 15.0, dt: float = 0.15, extra_boxes=(), margin_m: float = 2.0):
    """(Scenario, Trajectory): 15 s east at 10 m height, swerving 18 m north around a box at x 80–100.

    The straight line from start to goal crosses the box, so any safe mission must follow the swerve.
    """
    n = round(15.0 / dt)
    t = np.arange(n) * dt
    # a_y: +2 (0–3 s), −2 (3–9 s), +2 (9–12 s), 0 after: out to 18 m north at 6 s and back to 0
    ay = np.where(t < 3, 2.0, np.where(t < 9, -2.0, np.where(t < 12, 2.0, 0.0)))
    acc = np.column_stack([np.zeros(n), ay, np.zeros(n)])
    traj = integrate([0.0, 0.0, 10.0], [speed_m_s, 0.0, 0.0], acc, dt)
    goal = tuple(float(v) for v in traj.pos_m[-1])
    boxes = (Box((6 * speed_m_s - 10, -20.0, -10.0), (6 * speed_m_s + 10, 10.0, 50.0), "block"),) + tuple(extra_boxes)
    scenario = Scenario(
        name="swerve", origin=ORIGIN, vehicle=Vehicle(36.0, (2.0, 2.0, 2.0)),
        start_pos_m=(0.0, 0.0, 10.0), start_vel_m_s=(speed_m_s, 0.0, 0.0), goal_pos_m=goal,
        planner=Planner(horizon_s=15.0, dt_s=dt, safety_margin_m=margin_m), obstacles=boxes,
    )
    return scenario, traj


def dense_trajectory(traj: Trajectory, per_step: int = 20) -> np.ndarray:
    """Points (N·per_step + 1, 3) on the continuous trajectory up to arrival (the constant-acceleration arcs)."""
    out = []
    for k in range(traj.arrival_step):
        s = np.linspace(0.0, traj.dt_s, per_step, endpoint=False)[:, None]
        out.append(traj.pos_m[k] + traj.vel_m_s[k] * s + 0.5 * traj.acc_m_s2[k] * s * s)
    out.append(traj.pos_m[traj.arrival_step][None, :])
    return np.vstack(out)


def distance_to_polyline(points: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """Distance (M,) from each point (M, 3) to the polyline through corners (K, 3)."""
    best = np.full(len(points), np.inf)
    for a, b in zip(corners[:-1], corners[1:]):
        d = b - a
        s = np.clip((points - a) @ d / max(float(d @ d), 1e-18), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(points - (a + s[:, None] * d), axis=1))
    return best
