"""Reach: per-step bounds that every plan keeps, and the faces of a box a step can still be beyond.

``forward_bounds`` are the per-axis reachable positions and velocities from the start; ``box_bounds`` only the
fixed limits.  ``force_faces`` turns a box with a single reachable face into a bound (root propagation);
``segment_face`` is the face both ends of a step must be beyond for its arc to miss the real box.  None of them
removes a plan of the model: they are what lets ``mavplan.plan.model`` use the smallest big-M and
``mavplan.plan.search`` drop faces.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mavplan.core.scenario import Box, Scenario
from mavplan.core.trajectory import di_step
from mavplan.plan.envelope import limits
from mavplan.plan.layout import FACES


@dataclass(frozen=True)
class StepBounds:
    """Per-step bounds valid for every solution the model must keep.

    Shapes: ``pos_lo_m``, ``pos_hi_m``, ``vel_lo_m_s``, ``vel_hi_m_s`` are (N+1, 3).
    """

    pos_lo_m: np.ndarray
    pos_hi_m: np.ndarray
    vel_lo_m_s: np.ndarray
    vel_hi_m_s: np.ndarray

    def intersect(self, other: "StepBounds") -> "StepBounds":
        return StepBounds(
            np.maximum(self.pos_lo_m, other.pos_lo_m),
            np.minimum(self.pos_hi_m, other.pos_hi_m),
            np.maximum(self.vel_lo_m_s, other.vel_lo_m_s),
            np.minimum(self.vel_hi_m_s, other.vel_hi_m_s),
        )

    @property
    def empty(self) -> bool:
        return bool(np.any(self.pos_lo_m > self.pos_hi_m + 1e-9) or np.any(self.vel_lo_m_s > self.vel_hi_m_s + 1e-9))


def initial_state(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """State (pos (3,), vel (3,)) at step 0: the start, or with eq. (5) the start moved one step at constant velocity."""
    p0 = np.asarray(scenario.start_pos_m, float)
    v0 = np.asarray(scenario.start_vel_m_s, float)
    if scenario.planner.predict_initial_state:
        p0 = p0 + scenario.planner.dt_s * v0
    return p0, v0


def forward_bounds(scenario: Scenario) -> StepBounds:
    """Per-axis reachable positions and velocities from the start under the per-axis limits of ``limits``.

    The extreme position at step k is reached by accelerating as early as possible (to the largest, resp.
    smallest, velocity) and never braking, which is what the greedy profile below does.  Floor and ceiling clip z.
    """
    pl = scenario.planner
    n, dt = pl.n_steps, pl.dt_s
    lim = limits(scenario)
    amax = lim.acc_max_m_s2
    p0, v0 = initial_state(scenario)
    out = {}
    for target in (lim.vel_hi_m_s, lim.vel_lo_m_s):
        p = np.empty((n + 1, 3))
        v = np.empty((n + 1, 3))
        p[0], v[0] = p0, v0
        for k in range(n):
            a = np.clip((target - v[k]) / dt, -amax, amax)
            p[k + 1], v[k + 1] = di_step(p[k], v[k], a, dt)
            v[k + 1] = np.clip(v[k + 1], lim.vel_lo_m_s, lim.vel_hi_m_s)
        out[target is lim.vel_hi_m_s] = (p, v)
    lo, hi = out[False][0], out[True][0]
    vlo, vhi = out[False][1], out[True][1]
    if pl.floor_z_m is not None:
        lo[:, 2] = np.maximum(lo[:, 2], pl.floor_z_m)
    if pl.ceiling_z_m is not None:
        hi[:, 2] = np.minimum(hi[:, 2], pl.ceiling_z_m)
    return StepBounds(lo, hi, vlo, vhi)


def box_bounds(scenario: Scenario) -> StepBounds:
    """Bounds that only state the fixed limits: per-axis velocity, floor/ceiling, the initial state (no reach)."""
    pl = scenario.planner
    n = pl.n_steps
    lim = limits(scenario)
    big = 1e30
    lo = np.full((n + 1, 3), -big)
    hi = np.full((n + 1, 3), big)
    if pl.floor_z_m is not None:
        lo[:, 2] = pl.floor_z_m
    if pl.ceiling_z_m is not None:
        hi[:, 2] = pl.ceiling_z_m
    vlo = np.tile(lim.vel_lo_m_s, (n + 1, 1))
    vhi = np.tile(lim.vel_hi_m_s, (n + 1, 1))
    p0, v0 = initial_state(scenario)
    lo[0], hi[0], vlo[0], vhi[0] = p0, p0, v0, v0
    return StepBounds(lo, hi, vlo, vhi)


def open_faces(box: Box, lo: np.ndarray, hi: np.ndarray) -> list[int] | None:
    """Faces of ``box`` that a point of the bound box [lo, hi] (3,) can be beyond; None when every point of
    it is beyond one face already (the box needs no constraint there).  An empty list: it cannot avoid the box."""
    faces = []
    for s, (i, sg) in enumerate(FACES):
        face = box.max_m[i] if sg > 0 else box.min_m[i]
        if (sg > 0 and lo[i] >= face) or (sg < 0 and hi[i] <= face):
            return None
        if (sg > 0 and hi[i] >= face) or (sg < 0 and lo[i] <= face):
            faces.append(s)
    return faces


def force_faces(scenario: Scenario, lo: np.ndarray, hi: np.ndarray) -> bool | None:
    """Turn each (step, inflated box) with a single reachable face into a bound, in place on lo, hi (N+1, 3).

    True: some bound changed; False: none did; None: some step cannot avoid some box (or the bounds are empty).
    """
    changed = False
    for box in scenario.inflated_obstacles:  # per box, every step at once (a step's bounds are its own)
        bmin, bmax = np.asarray(box.min_m, float), np.asarray(box.max_m, float)
        beyond = np.any((lo >= bmax) | (hi <= bmin), axis=1)  # (N+1,) every point beyond a face already
        reach = np.concatenate([hi >= bmax, lo <= bmin], axis=1)[:, [0, 3, 1, 4, 2, 5]]  # (N+1, 6) in FACES order
        count = np.sum(reach, axis=1)
        if np.any(~beyond & (count == 0)):
            return None
        for k in np.nonzero(~beyond & (count == 1))[0]:
            i, sg = FACES[int(np.argmax(reach[k]))]
            if sg > 0:
                lo[k, i] = bmax[i]
            else:
                hi[k, i] = bmin[i]
            changed = True
    if np.any(lo > hi + 1e-9):
        return None
    return changed


def segment_face(scenario: Scenario, b: int, s: int) -> float:
    """The face of box b that both ends of a step must be beyond for the step's arc to miss the real box.

    The *real* face moved out by the arc's largest bulge a_max_i·dt²/8 off its chord (issue Flyable §6): the
    chord is then beyond it, the arc within the bulge of the chord, so the arc misses the real box.  Each end
    is outside the inflated box anyway (the step constraints); offsetting from the inflated face, as mavplan
    did before, asked for more than safety needs.
    """
    i, sg = FACES[s]
    real = scenario.obstacles[b]
    off = limits(scenario).acc_max_m_s2[i] * scenario.planner.dt_s ** 2 / 8.0 + 1e-6
    return real.max_m[i] + off if sg > 0 else real.min_m[i] - off
