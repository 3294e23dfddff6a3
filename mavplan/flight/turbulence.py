"""Seeded Dryden turbulence (MIL-F-8785C, low altitude): gust velocities to add to the steady wind.

The forms are MIL-F-8785C's (as in MIL-HDBK-1797 and JSBSim's own ``FGWinds`` Dryden model), discretised
exactly with a zero-order hold.
"""

from __future__ import annotations

import math
from typing import Literal, get_args

import numpy as np

from mavplan.flight.jsbsim_model import FT

Turbulence = Literal["none", "light", "moderate", "severe"]
TURBULENCE_LEVELS: tuple[str, ...] = get_args(Turbulence)
TURBULENCE_W20_M_S: dict[str, float] = {"none": 0.0, "light": 7.7, "moderate": 15.4, "severe": 23.1}
"""MIL-F-8785C wind speed at 20 ft for light / moderate / severe turbulence (15 / 30 / 45 kt)."""


def dryden_gusts(turbulence: Turbulence, seed: int, airspeed_m_s: float, height_m: float, duration_s: float,
                 dt_s: float) -> np.ndarray:
    """Seeded Dryden gusts (K, 3) in the aircraft's (along-track, right, down) axes, MIL-F-8785C low altitude.

    Frozen airspeed and height (the scenario's cruise values); σ_w = 0.1·W20, σ_u = σ_v = σ_w/(0.177 +
    0.000823 h)^0.4, L_w = h, L_u = L_v = h/(0.177 + 0.000823 h)^1.2 (h in feet, at least 10 ft).
    The shaping filters are the Dryden forms, discretised exactly (zero-order hold).
    """
    n = int(math.ceil(duration_s / dt_s)) + 1
    w20 = TURBULENCE_W20_M_S[turbulence]
    if w20 == 0.0:
        return np.zeros((n, 3))
    # scipy.signal deferred on purpose: it takes ~0.6 s to import and calm flights never need it
    from scipy import signal

    rng = np.random.default_rng(seed)
    h_ft = max(height_m / FT, 10.0)
    s = 0.177 + 0.000823 * h_ft
    sig_w = 0.1 * w20
    sig_uv = sig_w / s**0.4
    l_w = h_ft * FT
    l_uv = h_ft / s**1.2 * FT
    v = max(airspeed_m_s, 1.0)
    out = np.zeros((n, 3))
    for axis, (sig, length) in enumerate(((sig_uv, l_uv), (sig_uv, l_uv), (sig_w, l_w))):
        tau = length / v
        if axis == 0:
            num, den = [sig * math.sqrt(2 * tau / math.pi)], [tau, 1.0]
        else:
            k = sig * math.sqrt(tau / math.pi)
            num, den = [k * math.sqrt(3) * tau, k], [tau * tau, 2 * tau, 1.0]
        # The forms above take white noise of unit one-sided PSD over ω (rad/s); sampled at dt it has
        # the bandwidth π/dt, hence the variance π/dt.
        noise = rng.standard_normal(n) * math.sqrt(math.pi / dt_s)
        b, a, _ = signal.cont2discrete((num, den), dt_s, method="zoh")
        out[:, axis] = signal.lfilter(np.ravel(b), np.ravel(a), noise)
    return out
