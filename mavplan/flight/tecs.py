"""ArduPlane's TECS (``libraries/AP_TECS/AP_TECS.cpp``, Plane 4.5–4.7): pitch and throttle from height and airspeed.

The airspeed-sensor case in the cruise flight stage, at 50 Hz (``TECS_HZ``).  Ported, not copied: the
height demand (2-point average, climb/sink rate limit scaled down while the aircraft cannot follow,
first-order lag TECS_HDEM_TCONST), the speed demand within AIRSPEED_MIN (raised by √load-factor when
STALL_PREVENTION is on) and AIRSPEED_MAX (wound down while the throttle is at its limit), the
energy-balance pitch loop with its integrators, the pitch demand's rate limit TECS_VERT_ACC / TAS, and the
total-energy throttle loop.  Underspeed and bad-descent protection and the landing stages are not ported.
"""

from __future__ import annotations

import math

from mavplan.core.aircraft import G_M_S2 as G
from mavplan.flight.params import ArduPlaneParams

TECS_HZ = 50
"""ArduPlane runs TECS at 50 Hz."""


class Tecs:
    """ArduPlane's AP_TECS (4.5+), airspeed-sensor case, cruise flight stage: pitch and throttle demands.

    ``update`` is called at ``TECS_HZ`` with the raw height demand (m), the airspeed demand (m/s), the
    measured height, climb rate, true airspeed, its rate and the roll angle; it returns (pitch rad, throttle 0..1).
    """

    def __init__(self, p: ArduPlaneParams, height_m: float, tas_m_s: float, pitch_rad: float, nominal_thr: float):
        self.p = p
        self.dt = 1.0 / TECS_HZ
        self.nom_thr = nominal_thr
        self.hgt_dem_in_prev = height_m
        self.hgt_dem_rate_ltd = height_m
        self.hgt_dem_lpf = height_m
        self.hgt_dem = height_m
        self.hgt_rate_dem = 0.0
        self.tas_dem_adj = tas_m_s
        self.tas_rate_dem_lpf = 0.0
        self.vel_dot_lpf = 0.0
        self.integ_thr = 0.0
        self.integ_seb = 0.0
        self.integ_ke = 0.0
        self.ste_dot_err_last = 0.0
        self.pitch_dem = pitch_rad
        self.pitch_dem_unc = pitch_rad
        self.thr_clip = 0
        self.seb_dot_clip = 0
        self.throttle = nominal_thr
        self.last_pitch_dem = pitch_rad
        self.hgt_dem_prev = height_m
        self.max_climb_scaler = 1.0
        self.max_sink_scaler = 1.0
        self.tas_max = p.airspeed_max_m_s
        self.pitch_max = math.radians(min(p.tecs_pitch_max_deg, p.pitch_max_deg) if p.tecs_pitch_max_deg > 0
                                      else p.pitch_max_deg)
        self.pitch_min = math.radians(max(p.tecs_pitch_min_deg, p.pitch_min_deg) if p.tecs_pitch_min_deg < 0
                                      else p.pitch_min_deg)

    def update(self, hgt_dem_in_raw: float, tas_dem: float, height: float, climb_rate: float, tas: float,
               vel_dot: float, roll_rad: float, load_factor: float = 1.0) -> tuple[float, float]:
        p, dt = self.p, self.dt
        tc = max(p.tecs_time_const_s, 0.1)
        # the height demand is frozen while the aircraft cannot follow it
        if (self.pitch_dem_unc > self.pitch_max or self.thr_clip > 0) and hgt_dem_in_raw > self.hgt_dem_in_prev:
            hgt_in = self.hgt_dem_in_prev
        elif (self.pitch_dem_unc < self.pitch_min or self.thr_clip < 0) and hgt_dem_in_raw < self.hgt_dem_in_prev:
            hgt_in = self.hgt_dem_in_prev
        else:
            hgt_in = hgt_dem_in_raw
        climb_rate_limit = p.tecs_clmb_max_m_s * self.max_climb_scaler
        sink_rate_limit = p.tecs_sink_max_m_s * self.max_sink_scaler
        ste_dot_max = climb_rate_limit * G          # _update_STE_rate_lim
        ste_dot_min = -p.tecs_sink_min_m_s * G
        # _update_speed: the airspeed band; the upper limit winds down while the throttle is at its maximum,
        # the lower one rises with the load factor when STALL_PREVENTION is on
        v_ref = max(tas, p.airspeed_min_m_s)
        if self.thr_clip > 0:
            self.tas_max = max(self.tas_max + dt * 0.5 * ste_dot_min / v_ref, p.airspeed_cruise_m_s)
        else:
            self.tas_max += dt * 0.5 * ste_dot_max / v_ref
        self.tas_max = min(self.tas_max, p.airspeed_max_m_s)
        tas_min = p.airspeed_min_m_s * (math.sqrt(max(load_factor, 1.0)) if p.stall_prevention else 1.0)
        tas_max = max(self.tas_max, tas_min)
        self.tas_min_m_s = tas_min
        # _update_speed_demand: rate limited to half the energy-rate limits
        tas_dem = min(max(tas_dem, tas_min), tas_max)
        vr_max = 0.5 * ste_dot_max / max(tas, 1.0)
        vr_min = 0.5 * ste_dot_min / max(tas, 1.0)
        step = tas_dem - self.tas_dem_adj
        if step > vr_max * dt:
            self.tas_dem_adj += vr_max * dt
            tas_rate_dem = vr_max
        elif step < vr_min * dt:
            self.tas_dem_adj += vr_min * dt
            tas_rate_dem = vr_min
        else:
            tas_rate_dem = step / dt
            self.tas_dem_adj = tas_dem
        a = dt / (dt + tc)
        self.tas_rate_dem_lpf += a * (tas_rate_dem - self.tas_rate_dem_lpf)
        self.vel_dot_lpf += a * (vel_dot - self.vel_dot_lpf)
        # height demand: 2-point average, rate limit, first-order lag TECS_HDEM_TCONST
        hgt = 0.5 * (hgt_in + self.hgt_dem_in_prev)
        self.hgt_dem_in_prev = hgt_in
        self.hgt_dem_rate_ltd = min(max(hgt, self.hgt_dem_rate_ltd - sink_rate_limit * dt),
                                    self.hgt_dem_rate_ltd + climb_rate_limit * dt)
        tconst = max(p.tecs_hdem_tconst_s, dt)
        coef = min(dt / (dt + tconst), 1.0)
        self.hgt_rate_dem = (self.hgt_dem_rate_ltd - self.hgt_dem_lpf) / tconst
        self.hgt_dem_lpf = self.hgt_dem_rate_ltd * coef + (1 - coef) * self.hgt_dem_lpf
        self.hgt_dem = self.hgt_dem_lpf
        # the climb/sink rate limits shrink while the aircraft cannot follow the demand, and recover after
        max_climb = self.pitch_dem_unc > self.pitch_max or self.seb_dot_clip > 0 or self.thr_clip > 0
        max_descent = self.pitch_dem_unc < self.pitch_min or self.seb_dot_clip < 0 or self.thr_clip < 0
        alpha = dt / max(dt + tconst, dt)
        if max_climb and self.hgt_dem > self.hgt_dem_prev:
            self.max_climb_scaler *= 1.0 - alpha
        elif max_descent and self.hgt_dem < self.hgt_dem_prev:
            self.max_sink_scaler *= 1.0 - alpha
        else:
            self.max_climb_scaler = self.max_climb_scaler * (1.0 - alpha) + alpha
            self.max_sink_scaler = self.max_sink_scaler * (1.0 - alpha) + alpha
        self.hgt_dem_prev = self.hgt_dem
        # energies
        spe_dem, ske_dem = self.hgt_dem * G, 0.5 * self.tas_dem_adj**2
        ske_dot_dem = tas * (tas_rate_dem - self.tas_rate_dem_lpf)
        spe_est, ske_est = height * G, 0.5 * tas * tas
        spe_dot, ske_dot = climb_rate * G, tas * (vel_dot - self.vel_dot_lpf)
        # throttle
        spe_err_max = max(ske_est - 0.5 * tas_min**2, 0.0)
        spe_err_min = min(ske_est - 0.5 * tas_max**2, 0.0)
        spe_dot_dem = (spe_dem - spe_est) / tc
        ste_err = min(max(spe_dem - spe_est, spe_err_min), spe_err_max) + ske_dem - ske_est
        ste_dot_dem = min(max(spe_dot_dem + ske_dot_dem, ste_dot_min), ste_dot_max)
        ste_dot_err = ste_dot_dem - spe_dot - ske_dot
        fc = 2.0 * dt
        ste_dot_err = fc * ste_dot_err + (1 - fc) * self.ste_dot_err_last
        self.ste_dot_err_last = ste_dot_err
        k_thr2ste = ste_dot_max - ste_dot_min  # THR range 0..1
        k_ste2thr = 1.0 / (tc * k_thr2ste)
        cos_phi = math.cos(roll_rad)
        ste_dot_dem += p.tecs_rll2thr * (1.0 / min(max(cos_phi * cos_phi, 0.1), 1.0) - 1.0)
        ff = self.nom_thr + ste_dot_dem / k_thr2ste
        thr = (ste_err + ste_dot_err * p.tecs_thr_damp) * k_ste2thr + ff
        integ_max = min(max(1.0 - thr + 0.1, -0.5), 0.5)
        integ_min = min(max(0.0 - thr - 0.1, -0.5), 0.5)
        self.integ_thr = min(max(self.integ_thr + ste_err * p.tecs_integ_gain * dt * k_ste2thr, integ_min), integ_max)
        thr += self.integ_thr
        self.thr_clip = 1 if thr > 1.0 else -1 if thr < 0.0 else 0
        self.throttle = min(max(thr, 0.0), 1.0)
        # pitch
        ske_w = min(max(p.tecs_spdweight, 0.0), 2.0)
        spe_w = min(2.0 - ske_w, 1.0)
        ske_w = min(ske_w, 1.0)
        seb_err = (spe_dem * spe_w - ske_dem * ske_w) - (spe_est * spe_w - ske_est * ske_w)
        seb_dot_dem = self.hgt_rate_dem * G * spe_w + seb_err / tc
        lo_seb, hi_seb = -p.tecs_sink_max_m_s * G, p.tecs_clmb_max_m_s * G
        self.seb_dot_clip = 1 if seb_dot_dem > hi_seb else -1 if seb_dot_dem < lo_seb else 0
        seb_dot_dem = min(max(seb_dot_dem, lo_seb), hi_seb)
        seb_dot_err = seb_dot_dem - (spe_dot * spe_w - ske_dot * ske_w)
        total = seb_dot_dem + seb_dot_err * p.tecs_ptch_damp
        gain_inv = max(tas, 1.0) * G
        i_min = gain_inv * (self.pitch_min - math.radians(5)) - total
        i_max = gain_inv * (self.pitch_max + math.radians(5)) - total
        delta = min(max(seb_dot_err * p.tecs_integ_gain * dt, -0.1 * (i_max - i_min)), 0.1 * (i_max - i_min))
        unc = (total + self.integ_seb + delta + self.integ_ke) / gain_inv
        if (unc > self.pitch_max and delta > 0) or (unc < self.pitch_min and delta < 0):
            c = 1.0 - dt / (dt + tc)
            self.integ_seb *= c
            self.integ_ke *= c
        else:
            self.integ_seb += delta
            self.integ_ke += (ske_est - ske_dem) * ske_w * dt / tc
        self.integ_seb = min(max(self.integ_seb, i_min), i_max)
        ke_lim = 0.25 * (self.pitch_max - self.pitch_min) * gain_inv
        self.integ_ke = min(max(self.integ_ke, -ke_lim), ke_lim)
        self.pitch_dem_unc = (total + self.integ_seb + self.integ_ke) / gain_inv
        pitch_dem = min(max(self.pitch_dem_unc, self.pitch_min), self.pitch_max)
        # the pitch demand's rate is limited so the vertical acceleration stays within TECS_VERT_ACC
        incr = dt * p.tecs_vert_acc_m_s2 / max(tas, 1.0)
        self.pitch_dem = min(max(pitch_dem, self.last_pitch_dem - incr), self.last_pitch_dem + incr)
        self.last_pitch_dem = self.pitch_dem
        return self.pitch_dem, self.throttle
