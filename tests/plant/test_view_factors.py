"""Interior view factors and radiosity exchange."""
import numpy as np
import pytest

from plant.hull import HullGeometry, build_mesh
from plant.sun import SIGMA_WM2K4
from plant.view_factors import (CirculantExchange, circulant_closure, circulant_exchange,
                                circulant_exchange_areas, exchange_matrix, view_factors)

PAPER = HullGeometry(3.75, 8.33, 16.66)


@pytest.fixture(scope="module")
def paper_mesh():
    return build_mesh(PAPER, 12, 24)


def test_reciprocity_and_closure(paper_mesh):
    """A_i F_ij = A_j F_ji and sum_j F_ij = 1 to numerical precision."""
    f = view_factors(paper_mesh)
    a = paper_mesh.area_m2
    g = a[:, None] * f
    assert np.max(np.abs(g - g.T)) < 1e-12 * a.max()
    assert np.max(np.abs(f.sum(axis=1) - 1.0)) < 1e-12
    assert np.all(f >= 0.0)


def test_sphere_view_factors_are_area_fractions():
    """Inside a sphere F_ij = A_j / A exactly; the centroid method is within 1.5 %."""
    m = build_mesh(HullGeometry(3.0, 3.0, 3.0), 12, 24)
    f = view_factors(m)
    exact = m.area_m2[None, :] / m.area_m2.sum()
    assert np.max(np.abs(f / exact - 1.0)) < 0.015


def test_exchange_sums_to_zero_and_vanishes_when_isothermal(paper_mesh):
    """Interior exchange sums to zero; no net flux in an isothermal enclosure."""
    f = view_factors(paper_mesh)
    w = exchange_matrix(f, paper_mesh.area_m2, 0.43)
    assert np.max(np.abs(w - w.T)) < 1e-12 * np.abs(w).max()
    rng = np.random.default_rng(0)
    eb = SIGMA_WM2K4 * rng.uniform(200.0, 320.0, paper_mesh.count) ** 4
    q = w @ eb
    assert abs(q.sum()) < 1e-10 * np.abs(q).sum()
    assert np.max(np.abs(w @ np.full(paper_mesh.count, 400.0))) < 1e-9


def test_circulant_operator_equals_dense(paper_mesh):
    """The FFT block-circulant operator reproduces the dense matrix product."""
    f = view_factors(paper_mesh)
    w = exchange_matrix(f, paper_mesh.area_m2, 0.43)
    op = CirculantExchange.from_dense(w, paper_mesh)
    eb = SIGMA_WM2K4 * np.random.default_rng(1).uniform(200.0, 320.0, paper_mesh.count) ** 4
    y = op.apply(eb)
    assert np.allclose(y, w @ eb, rtol=1e-9, atol=1e-9 * np.abs(y).max())
    assert abs(y.sum()) < 1e-12 * np.abs(y).sum()


def test_heat_flows_from_hot_to_cold(paper_mesh):
    """A hot panel loses heat, all others gain (second law)."""
    w = exchange_matrix(view_factors(paper_mesh), paper_mesh.area_m2, 0.43)
    t = np.full(paper_mesh.count, 250.0)
    t[40] = 300.0
    q = w @ (SIGMA_WM2K4 * t ** 4)
    assert q[40] < 0 and np.all(np.delete(q, 40) >= -1e-12)


def test_two_panel_limit_blackbody():
    """For eps = 1 the exchange reduces to A_i F_ij sigma (T_j^4 - T_i^4)."""
    m = build_mesh(PAPER, 8, 12)
    f = view_factors(m)
    w = exchange_matrix(f, m.area_m2, 1.0)
    expected = m.area_m2[:, None] * f - np.diag(m.area_m2)
    assert np.allclose(w, expected, atol=1e-10 * m.area_m2.max())


@pytest.mark.parametrize("rows,cols", [(12, 24), (7, 9)])
def test_fourier_mode_build_equals_dense_build(rows, cols):
    """The per-mode (circulant) construction reproduces the dense W and closes exactly."""
    m = build_mesh(PAPER, rows, cols)
    w = exchange_matrix(view_factors(m), m.area_m2, 0.43)
    op = circulant_exchange(m, 0.43)
    eb = SIGMA_WM2K4 * np.random.default_rng(4).uniform(200.0, 320.0, m.count) ** 4
    ref = w @ eb
    assert np.max(np.abs(op.apply(eb) - ref)) < 1e-12 * np.abs(ref).max()
    assert np.allclose(op.diagonal_w, np.diag(w), rtol=1e-12)
    f = circulant_closure(circulant_exchange_areas(m), m.area_m2.reshape(rows, cols)[:, 0])
    assert np.max(np.abs(f.sum(axis=(1, 2)) - 1.0)) < 1e-12
