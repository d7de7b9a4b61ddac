"""Hull geometry and panel mesh."""
import math

import numpy as np
import pytest

from plant.hull import HullGeometry, build_mesh

PAPER = HullGeometry(3.75, 8.33, 16.66)


def test_volume_eq2_is_736():
    """Eq 2 V = 2/3 pi (a1 + a2) b^2 = 736 m^3 for the paper hull."""
    assert PAPER.volume_m3 == pytest.approx(736.0, abs=0.05)


@pytest.mark.parametrize("rows,cols", [(8, 12), (12, 24), (24, 48)])
def test_mesh_area_and_volume(rows, cols):
    """Panel areas sum to the analytic area; the faceted volume converges to eq 2."""
    m = build_mesh(PAPER, rows, cols)
    assert m.area_m2.sum() == pytest.approx(PAPER.area_m2, rel=1e-6)
    assert m.volume_m3() == pytest.approx(PAPER.volume_m3, rel=0.03)
    assert np.allclose(np.linalg.norm(m.normal, axis=1), 1.0)
    assert np.all(np.einsum("ij,ij->i", m.normal, m.centroid_m) > 0)  # outward for a convex hull
    assert np.all(m.area_m2 > 0)


def test_mesh_volume_converges():
    """Refining the mesh reduces the faceting error."""
    errs = [abs(build_mesh(PAPER, r, 2 * r).volume_m3() - PAPER.volume_m3) for r in (6, 12, 24)]
    assert errs[0] > errs[1] > errs[2]


def test_sphere_area_and_gauss_map():
    """a1 = a2 = b gives a sphere; normals sweep 4 pi sr."""
    s = HullGeometry(2.0, 2.0, 2.0)
    m = build_mesh(s, 10, 20)
    assert m.area_m2.sum() == pytest.approx(4 * math.pi * 4.0, rel=1e-9)
    assert m.gauss_map_sr.sum() == pytest.approx(4 * math.pi, rel=1e-6)


def test_fill_level_inverts_volume_below():
    """The ballonet interface height encloses the requested air volume."""
    for v in (0.0, 10.0, 368.0, 700.0, PAPER.volume_m3):
        z = PAPER.fill_level_m(v)
        assert PAPER.volume_below_m3(z) == pytest.approx(v, abs=1e-6)
    assert PAPER.section_area_m2(0.0) == pytest.approx(0.5 * math.pi * 24.99 * 3.75)


def test_rows_order_nose_to_tail():
    """Rows run nose (+x) to tail, columns start at the top."""
    m = build_mesh(PAPER, 12, 24)
    x = m.centroid_m[:, 0].reshape(12, 24)[:, 0]
    assert np.all(np.diff(x) < 0)
    z = m.centroid_m[:, 2].reshape(12, 24)[5]
    assert np.argmax(z) in (0, 23)
