"""ENU ↔ WGS84 through pymap3d, degE7 rounding, and the mission's positions as the autopilot reads them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mavplan.errors import InputError
from mavplan.core.geodesy import deg_to_e7, enu_to_geodetic, geodetic_to_enu
from mavplan.mission.build import build_mission, mission_enu, positional_items, select_waypoints
from mavplan.core.scenario import Origin

from synthetic_mission import ORIGIN, swerve


@pytest.mark.parametrize("origin", [ORIGIN, Origin(51.4779, -0.0015, 45.0), Origin(69.65, 18.96, 10.0)])
def test_enu_to_geodetic_inverts_with_pymap3d(origin):
    import pymap3d

    rng = np.random.default_rng(3)
    enu = rng.uniform([-3000, -3000, -50], [3000, 3000, 500], size=(200, 3))
    geo = enu_to_geodetic(origin, enu)
    e, n, u = pymap3d.geodetic2enu(geo[:, 0], geo[:, 1], geo[:, 2], origin.lat_deg, origin.lon_deg, origin.alt_amsl_m)
    np.testing.assert_allclose(np.column_stack([e, n, u]), enu, atol=1e-6)
    np.testing.assert_allclose(geodetic_to_enu(origin, geo[:, 0], geo[:, 1], geo[:, 2]), enu, atol=1e-6)


def test_ellipsoid_not_a_sphere():
    # 250 m north of CMAC: a 6371 km sphere puts the waypoint ~0.5 m off (a quarter of the safety margin).
    lat = enu_to_geodetic(ORIGIN, np.array([[0.0, 250.0, 0.0]]))[0, 0]
    sphere_lat = ORIGIN.lat_deg + math.degrees(250.0 / 6_371_000.0)
    off = geodetic_to_enu(ORIGIN, np.array([sphere_lat]), np.array([ORIGIN.lon_deg]), np.array([ORIGIN.alt_amsl_m]))
    assert abs(off[0, 1] - 250.0) > 0.3


@pytest.mark.parametrize("deg, e7", [(1.23456787, 12345679), (-1.23456787, -12345679), (149.16523004, 1491652300),
                                     (-35.36326106, -353632611), (0.00000004, 0), (180.0, 1800000000)])
def test_deg_to_e7_rounds_not_truncates(deg, e7):
    assert deg_to_e7(deg) == e7


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
def test_deg_to_e7_refuses_non_finite(bad):
    with pytest.raises(InputError):
        deg_to_e7(bad)


def test_enu_to_geodetic_refuses_non_finite():
    with pytest.raises(InputError, match="non-finite"):
        enu_to_geodetic(ORIGIN, np.array([[0.0, float("nan"), 0.0]]))


def test_mission_positions_are_the_planned_points_within_degE7_rounding():
    scenario, traj = swerve()
    mission = build_mission(scenario, traj)
    sel = select_waypoints(scenario, traj)
    enu = mission_enu(mission, scenario.origin)[:-1]  # the last positional item is the loiter centre
    err = np.linalg.norm(enu - sel.points_m, axis=1)
    assert float(err.max()) < 0.008  # degE7 is ≤ 5.6 mm in latitude; altitudes are kept to the millimetre
    # relative altitude is the height above home; ENU z differs from it only by the earth's curvature (~mm here)
    rel = np.array([it.z_alt_m for it in positional_items(mission)[:-1]])
    np.testing.assert_allclose(rel, sel.points_m[:, 2], atol=0.01)


def test_items_store_rounded_degE7_of_the_exact_geodetic_position():
    scenario, traj = swerve()
    mission = build_mission(scenario, traj)
    sel = select_waypoints(scenario, traj)
    geo = enu_to_geodetic(scenario.origin, sel.points_m)
    for item, (lat, lon, _) in zip(positional_items(mission), geo):
        assert item.x_lat_e7 == round(lat * 1e7) and item.y_lon_e7 == round(lon * 1e7)
