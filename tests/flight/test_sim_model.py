"""The mpuav JSBSim model: it trims across its speed range with rates ≈ 0, and not below stall."""

from __future__ import annotations

import math
from dataclasses import asdict, replace

import pytest

from mavplan.core.aircraft import AIRCRAFT, G_M_S2
from mavplan.errors import EnvelopeError
from mavplan.flight.jsbsim_model import FT, STALL_SPEED_M_S, aircraft_root, load_model, measure_envelope, trim

pytestmark = pytest.mark.sim


@pytest.mark.parametrize("airspeed_m_s", [10.0, 12.0, 15.0, 17.0, 22.0, 28.0, 36.0])
def test_trims_level_with_rates_near_zero(airspeed_m_s):
    fdm = load_model()
    tr = trim(fdm, airspeed_m_s, 0.0, heading_deg=40.0, alt_amsl_m=600.0)
    assert 0.0 < tr.throttle < 1.0
    assert tr.rpm > 1000.0
    for prop, tol in (("accelerations/udot-ft_sec2", 0.01), ("accelerations/wdot-ft_sec2", 0.01),
                      ("accelerations/qdot-rad_sec2", 0.01), ("accelerations/pdot-rad_sec2", 0.01)):
        assert abs(fdm[prop]) < tol, prop
    # and it stays there: 2 s later, same airspeed, level, no pitch rate
    for _ in range(200):
        fdm.run()
    assert fdm["velocities/vt-fps"] * FT == pytest.approx(airspeed_m_s, abs=0.3)
    assert abs(fdm["velocities/h-dot-fps"] * FT) < 0.3
    assert abs(fdm["velocities/q-rad_sec"]) < 0.02
    assert abs(math.degrees(fdm["attitude/phi-rad"])) < 2.0


def test_faster_needs_more_throttle_and_less_alpha():
    slow, fast = trim(load_model(), 14.0, 0.0), trim(load_model(), 30.0, 0.0)
    assert fast.throttle > slow.throttle
    assert fast.alpha_deg < slow.alpha_deg


@pytest.mark.parametrize("airspeed_m_s", [6.0, 8.0, STALL_SPEED_M_S])
def test_no_trim_at_or_below_stall(airspeed_m_s):
    with pytest.raises(EnvelopeError, match="stall|no trim"):
        trim(load_model(), airspeed_m_s, 0.0)


def test_trimmed_climb_climbs_at_the_flight_path_angle():
    fdm = load_model()
    trim(fdm, 16.0, 10.0)
    for _ in range(100):
        fdm.run()
    assert fdm["velocities/h-dot-fps"] * FT == pytest.approx(16.0 * math.sin(math.radians(10.0)), abs=0.2)


def test_paper_scenario_3_climb_is_outside_the_envelope():
    # (6, 2, 14) m/s: 15.4 m/s airspeed on a 66° climb
    with pytest.raises(EnvelopeError, match="66°"):
        trim(load_model(), math.sqrt(6**2 + 2**2 + 14**2), 66.0)


def test_full_throttle_from_trim_stays_finite():
    fdm = load_model()
    tr = trim(fdm, 17.0, 0.0)
    for i in range(300):
        fdm["fcs/throttle-cmd-norm"] = min(1.0, tr.throttle + 0.01 * i)
        fdm.run()
    assert math.isfinite(fdm["propulsion/engine/propeller-rpm"])
    assert fdm["propulsion/engine/propeller-rpm"] > tr.rpm
    assert fdm["velocities/h-dot-fps"] > 0  # more power, the nose held by the stability: it climbs


def test_model_files_ship_with_the_package():
    root = aircraft_root()
    for rel in ("aircraft/mpuav/mpuav.xml", "aircraft/mpuav/Engines/mpuav_motor.xml",
                "aircraft/mpuav/Engines/mpuav_prop.xml"):
        assert (root / rel).is_file(), rel


@pytest.mark.slow
def test_the_bundled_envelope_table_is_what_the_model_measures():
    """core.aircraft's table (what `aircraft = "mpuav"` plans with) equals a fresh measurement from trims."""
    m = measure_envelope()
    mpuav = AIRCRAFT["mpuav"]
    # the along-track limits are the autopilot's (TECS's speed-demand rule, core.aircraft), not the airframe's:
    # the model measures the rest, and can brake and speed up at least that much at airspeed_max
    assert asdict(m.envelope) == asdict(replace(mpuav, accel_max_m_s2=None, decel_max_m_s2=None))
    v_top, sink_top = m.idle_sink_m_s[-1]
    assert G_M_S2 * sink_top / v_top >= mpuav.decel_max_m_s2  # an idle glide's energy loss, flown level
    assert G_M_S2 * m.full_throttle_climb_m_s[-1][1] / m.full_throttle_climb_m_s[-1][0] >= mpuav.accel_max_m_s2  # full throttle's excess
    assert STALL_SPEED_M_S <= m.stall_speed_m_s < m.envelope.airspeed_min_m_s / 1.25
    # the derived limits really hold on the model: a trimmed climb at climb_rate_max and a steady idle glide
    # along the sink line both exist (the climb at airspeed_max and airspeed_min, the glide at both ends)
    env = m.envelope
    for v in (env.airspeed_min_m_s, env.airspeed_max_m_s):
        trim(load_model(), v, math.degrees(math.asin(env.climb_rate_max_m_s / v)))
    for v, sink in ((env.airspeed_min_m_s, env.sink_rate_at_airspeed_min_m_s), (env.airspeed_max_m_s,
                                                                                env.sink_rate_max_m_s)):
        assert trim(load_model(), v, -math.degrees(math.asin(sink / v))).throttle > 0.0
