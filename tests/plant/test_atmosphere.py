"""Atmosphere models vs US Standard Atmosphere 1976 (ambiance) and paper eq 11-15."""
import math

import numpy as np
import pytest
from ambiance import Atmosphere

from plant import atmosphere as atm


@pytest.mark.parametrize("h", list(np.linspace(0.0, 32_000.0, 65)) + [40_000.0, 50_000.0, 70_000.0, 80_000.0])
def test_isa1976_matches_ambiance(h):
    """Own US76 implementation within 1e-5 of ambiance up to (and beyond) 32 km."""
    p, t, rho = atm.isa1976(h)
    ref = Atmosphere(h)
    assert p == pytest.approx(ref.pressure[0], rel=1e-5)
    assert t == pytest.approx(ref.temperature[0], rel=1e-9, abs=1e-6)
    assert rho == pytest.approx(ref.density[0], rel=1e-5)


def test_isa1976_hydrostatic():
    """dP/dh = -rho g (g scaled to geometric height) inside a layer."""
    for h in (1000.0, 15_000.0, 25_000.0):
        dh = 0.5
        dp = (atm.isa1976(h + dh)[0] - atm.isa1976(h - dh)[0]) / (2 * dh)
        g = atm.G0_MPS2 * (atm.EARTH_RADIUS_US76_M / (atm.EARTH_RADIUS_US76_M + h)) ** 2
        assert dp == pytest.approx(-atm.isa1976(h)[2] * g, rel=1e-6)


def test_paper_model_eq11_constants():
    """Eq 11 with dT in K/m (docs/model.md#eq-11) reproduces the printed rho(11000) and T."""
    p, t, rho = atm.paper(0.0)
    assert (t, rho) == (288.15, 1.225)
    assert p == pytest.approx(1.225 * 287.0 * 288.15)  # eq 12
    _, t11, rho11 = atm.paper(11_000.0)
    assert t11 == pytest.approx(216.65)
    assert rho11 == pytest.approx(0.3639, rel=2e-4)  # continuity of the two branches
    _, t20, rho20 = atm.paper(20_000.0)
    assert t20 == 216.65 and rho20 == pytest.approx(0.3639 * math.exp(-1.578e-4 * 9000.0))


@pytest.mark.parametrize("h", [500.0, 5000.0, 10_500.0, 12_000.0, 19_000.0])
def test_paper_pressure_rate_uses_corrected_a0(h):
    """Eq 15 with a0(h) = -n1 dT / T(h) (docs/model.md#eq-14) equals the exact dP/dt."""
    v = 1.3
    dh = 0.01
    exact = (atm.paper(h + dh)[0] - atm.paper(h - dh)[0]) / (2 * dh) * v
    assert atm.paper_pressure_rate_pa_s(h, v) == pytest.approx(exact, rel=1e-6)


def test_printed_a0_underestimates_near_tropopause():
    """The printed constant a0 = 0.96e-4 is ~20 % low near 11 km (docs/model.md#eq-14)."""
    assert atm.paper_a0_per_m(10_999.0) / 0.96e-4 > 1.15


def test_model_selection():
    """The atmosphere is chosen per scenario by name."""
    assert atm.model_function("isa1976") is atm.isa1976
    assert atm.model_function("paper") is atm.paper
    with pytest.raises(ValueError):
        atm.model_function("mars")


@pytest.mark.parametrize("h,t_k,p_pa,rho", [
    (0.0, 288.150, 1.01325e5, 1.2250),
    (11_000.0, 216.774, 2.2700e4, 3.6480e-1),
    (20_000.0, 216.650, 5.5293e3, 8.8910e-2),
    (32_000.0, 228.490, 8.8906e2, 1.3555e-2),
])
def test_isa1976_published_table(h, t_k, p_pa, rho):
    """US Standard Atmosphere 1976 published table values (geometric altitude)."""
    p, t, r = atm.isa1976(h)
    assert t == pytest.approx(t_k, abs=0.01)
    assert p == pytest.approx(p_pa, rel=2e-4)
    assert r == pytest.approx(rho, rel=2e-4)
