"""Gas model: corrected eq 29-32, ideal-gas consistency."""
import numpy as np
import pytest

from plant.gas import GasProperties, gas_rates, gas_rates_linear_system, internal_pressure_pa

GAS = GasProperties()


def _errata_closed_form(q_air, q_he, mdot, t_air, m_air, m_he, v_air, v_he, v, g=GAS):
    """The eq 32 closed forms of docs/model.md#eq-32, typed in independently."""
    ra, rh, ca, ch = g.r_air_jkgk, g.r_he_jkgk, g.cp_air_jkgk, g.cp_he_jkgk
    d = ch * ra * v_air + ca * rh * v_he - ch * ca * v
    ta = (q_air * rh * v_he - q_he * rh * v_air - ch * q_air * v - ch * ra * t_air * v_air * mdot) / (m_air * d)
    th = (q_he * ra * v_air - q_air * ra * v_he - ca * q_he * v - ca * ra * t_air * v_he * mdot) / (m_he * d)
    p = -(ch * q_air * ra + ca * q_he * rh + ch * ca * ra * t_air * mdot) / d
    return np.array([ta, th, p])


@pytest.mark.parametrize("seed", range(20))
def test_eq32_matches_linear_solve_and_errata(seed):
    """Eq 32 re-derived from eq 29-31 (numeric solve) equals the code and the docs/model.md#eq-32 forms."""
    rng = np.random.default_rng(seed)
    v = 736.0
    v_air = rng.uniform(5.0, 730.0)
    args = (rng.uniform(-2000, 2000), rng.uniform(-2000, 2000), -rng.uniform(0, 0.3), rng.uniform(200, 320),
            rng.uniform(1, 900), rng.uniform(3, 10), v_air, v - v_air, v)
    ref = gas_rates_linear_system(*args, GAS)
    mine = np.array(gas_rates(*args, GAS.r_air_jkgk, GAS.r_he_jkgk, GAS.cp_air_jkgk, GAS.cp_he_jkgk))
    assert np.allclose(mine, ref, rtol=1e-9, atol=1e-12)
    assert np.allclose(_errata_closed_form(*args), ref, rtol=1e-9, atol=1e-12)


def test_exhausting_lowers_pressure():
    """Corrected eq 31 sign (docs/model.md#eq-31): mdot < 0 with no heat lowers P_in and cools both gases."""
    ta, th, p = gas_rates(0.0, 0.0, -0.1, 288.0, 800.0, 9.0, 680.0, 56.0, 736.0, 287.0, 2078.0, 1011.0, 5225.0)
    assert p < 0 and ta < 0 and th < 0


def test_adiabatic_expansion_isentropic():
    """With Q = 0 each gas follows dT/T = (R/cp) dP/P (eq 29 corrected, no enthalpy term)."""
    p_in = internal_pressure_pa(700.0, 280.0, 9.0, 280.0, 736.0, GAS)
    v_air = 700.0 * 287.0 * 280.0 / p_in  # consistent with the ideal-gas law
    ta, th, p = gas_rates(0.0, 0.0, -0.05, 280.0, 700.0, 9.0, v_air, 736.0 - v_air, 736.0,
                          287.0, 2078.0, 1011.0, 5225.0)
    assert ta / 280.0 == pytest.approx(287.0 / 1011.0 * p / p_in, rel=1e-9)
    assert th / 280.0 == pytest.approx(2078.0 / 5225.0 * p / p_in, rel=1e-9)


def test_internal_pressure_ideal_gas():
    """P_in V = m_air R_air T_air + m_He R_He T_He."""
    p = internal_pressure_pa(841.0, 288.15, 9.0, 288.15, 736.0, GAS)
    assert p * 736.0 == pytest.approx(841.0 * 287.0 * 288.15 + 9.0 * 2078.0 * 288.15)
