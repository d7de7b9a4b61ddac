"""Membrane energy balance terms and heat-transfer correlations."""
import math

import numpy as np
import pytest

from plant import convection
from plant.hull import HullGeometry
from plant.membrane import (advance_film, build_membrane, direct_cosines, inner_coupling, solar_absorbed_wm2,
                            sun_body_vector)
from plant.sun import SolarFluxes


@pytest.fixture(scope="module")
def sphere():
    return build_membrane(HullGeometry(2.0, 2.0, 2.0), 16, 32, 0.1, 1500.0, 0.13, 0.43, 0.43)


def test_direct_sun_only_on_sun_facing_panels(sphere):
    """Eq 25 direct flux reaches only panels with n.s > 0; total = alpha I_D x shadow area."""
    s = np.array([0.3, -0.2, 0.9])
    s /= np.linalg.norm(s)
    cos = direct_cosines(sphere, s)
    assert np.all(cos[sphere.mesh.normal @ s <= 0] == 0.0)
    q = solar_absorbed_wm2(sphere, cos, SolarFluxes(1000.0, 0.0, 0.0, 1000.0))
    assert float(q @ sphere.mesh.area_m2) == pytest.approx(0.13 * 1000.0 * math.pi * 4.0, rel=0.01)


def test_diffuse_and_reflected_weights(sphere):
    """Eq 26 favours upward panels, eq 27 downward ones; on a sphere each averages 1/2."""
    a = sphere.mesh.area_m2
    nz = sphere.mesh.normal[:, 2]
    assert np.all(sphere.diffuse_weight[nz > 0.5] > 0.7) and np.all(sphere.reflected_weight[nz > 0.5] < 0.3)
    assert float(sphere.diffuse_weight @ a) / a.sum() == pytest.approx(0.5, abs=1e-9)
    assert float(sphere.reflected_weight @ a) / a.sum() == pytest.approx(0.5, abs=1e-9)


def test_sun_body_vector_heading():
    """Body x is the nose (heading), y port, z up."""
    assert np.allclose(sun_body_vector((0.0, 1.0, 0.0), 0.0), [1.0, 0.0, 0.0])
    assert np.allclose(sun_body_vector((1.0, 0.0, 0.0), 90.0), [1.0, 0.0, 0.0], atol=1e-12)
    assert np.allclose(sun_body_vector((-1.0, 0.0, 0.0), 0.0), [0.0, 1.0, 0.0])


def test_correlations_limits_and_monotonicity():
    """Whitaker -> Nu = 2 at rest; coefficients grow with speed and with dT."""
    assert convection.whitaker_nu(0.0, 0.71) == 2.0
    h = [convection.outer_coefficient_wm2k(5.0, 290.0, 288.0, 101325.0, v, 11.2) for v in (0.0, 1.0, 5.0)]
    assert h[0] < h[1] < h[2] and 0.5 < h[1] < 10.0
    hi = [convection.inner_coefficient_wm2k(dt, 290.0, 288.0, 101700.0, 287.0, 1011.0, False) for dt in (1.0, 10.0)]
    assert 0.5 < hi[0] < hi[1] < 10.0
    he = convection.inner_coefficient_wm2k(10.0, 230.0, 220.0, 5800.0, 2078.0, 5225.0, True)
    assert 0.05 < he < 5.0
    assert convection.outer_coefficient_wm2k(5.0, 290.0, 288.0, 101325.0, 1.0, 11.2,
                                             natural="adiabatic", forced="adiabatic") == 0.0
    # Farley: turbulent branch above Ra = 1.5e8, continuous by construction.
    assert convection.farley_nu(1e12) == pytest.approx(0.1 * 1e12 ** 0.34)


def test_inner_coupling_splits_air_and_helium(sphere):
    """Eq 30 conductances: a half-full ballonet wets about half the film area."""
    film = np.full(sphere.mesh.count, 295.0)
    c = inner_coupling(sphere, film, 290.0, 290.0, 101700.0, sphere.geometry.volume_m3 / 2, 287.0, 1011.0,
                       2078.0, 5225.0)
    wet = c.g_air_wm2k > 0
    assert float(sphere.mesh.area_m2[wet].sum()) / sphere.area_total_m2 == pytest.approx(0.5, abs=0.1)
    assert c.uat_air_w == pytest.approx(295.0 * c.ua_air_wk) and c.ua_dia_wk > 0


def test_exponential_euler_relaxes_to_equilibrium():
    """The film step is stable for a stiff outside term and reaches the fixed point."""
    t = np.array([300.0])
    for _ in range(50):
        out = 10.0 * (250.0 - t)
        t = advance_film(t, np.zeros(1), out, np.array([10.0 / 150.0]), 60.0, 150.0)
    assert t[0] == pytest.approx(250.0, abs=1e-6)
