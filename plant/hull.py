"""Hull: the double-ellipsoid envelope (paper section 2, Figure 1) and its panel mesh.

Body frame: x along the axis towards the nose, z up, y to port
(right-handed).  The
forward half is a semi-ellipsoid of semi-axes (a1, b, b), the aft half
(a2, b, b); both share the circular section of radius b at x = 0, so the
surface is axisymmetric, convex and C1-smooth.

Mesh: M rows from nose to tail, N columns around the circumference starting at
the top (phi = 0, +z) and turning towards +y.  Rows are spaced uniformly in the
polar angle of each half; the number of forward rows is proportional to a1.
Panel area, centroid and normal are integrated with Gauss-Legendre quadrature
over the exact surface, so the mesh area converges to the analytic area.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

_GAUSS_ORDER = 6


@dataclass(frozen=True)
class HullGeometry:
    b_m: float  # common semi-minor axis (max radius)
    a1_m: float  # forward semi-major axis
    a2_m: float  # aft semi-major axis

    @property
    def length_m(self) -> float:
        return self.a1_m + self.a2_m

    @property
    def volume_m3(self) -> float:
        """Eq 2: V = 2/3 pi (a1 + a2) b^2."""
        return 2.0 / 3.0 * math.pi * (self.a1_m + self.a2_m) * self.b_m ** 2

    @property
    def area_m2(self) -> float:
        """Exact area: half a spheroid surface for each half."""
        return 0.5 * (_spheroid_area(self.a1_m, self.b_m) + _spheroid_area(self.a2_m, self.b_m))

    def section_area_m2(self, z_m: float) -> float:
        """Area of the horizontal section at height z (the diaphragm plane, eq 30)."""
        s = 1.0 - (z_m / self.b_m) ** 2
        return 0.5 * math.pi * (self.a1_m + self.a2_m) * self.b_m * max(0.0, s)

    def volume_below_m3(self, z_m: float) -> float:
        """Volume of the hull below the horizontal plane at height z (integral of section_area)."""
        b = self.b_m
        z = min(b, max(-b, z_m))
        return 0.5 * math.pi * (self.a1_m + self.a2_m) * b * ((z + b) - (z ** 3 + b ** 3) / (3 * b * b))

    def fill_level_m(self, volume_m3: float) -> float:
        """Height of a horizontal interface enclosing ``volume_m3`` below it (Newton on a cubic)."""
        v_total = self.volume_m3
        frac = min(1.0, max(0.0, volume_m3 / v_total))
        # Normalised: f(u) = (3u - u^3 + 2)/4 = frac with u = z/b in [-1, 1].
        u = 2.0 * frac - 1.0
        for _ in range(30):
            f = (3 * u - u ** 3 + 2) / 4 - frac
            df = 3 * (1 - u * u) / 4
            if df < 1e-12:
                break
            step = f / df
            u = min(1.0, max(-1.0, u - step))
            if abs(step) < 1e-13:
                break
        return u * self.b_m


def _spheroid_area(a: float, b: float) -> float:
    if abs(a - b) < 1e-12 * b:
        return 4.0 * math.pi * b * b
    if a > b:
        e = math.sqrt(1 - (b / a) ** 2)
        return 2 * math.pi * b * b * (1 + a / (b * e) * math.asin(e))
    e = math.sqrt(1 - (a / b) ** 2)
    return 2 * math.pi * b * b * (1 + (1 - e * e) / e * math.atanh(e))


@dataclass(frozen=True)
class PanelMesh:
    """Panels indexed [row, col] flattened row-major (k = row * cols + col)."""

    rows: int
    cols: int
    centroid_m: np.ndarray  # (K, 3)
    normal: np.ndarray  # (K, 3) outward unit normals
    area_m2: np.ndarray  # (K,)
    z_min_m: np.ndarray  # (K,) vertical extent, for the air/helium contact split
    z_max_m: np.ndarray  # (K,)
    gauss_map_sr: np.ndarray  # (K,) integral of Gaussian curvature over the panel (solid angle of normals)

    @property
    def count(self) -> int:
        return self.rows * self.cols

    def volume_m3(self) -> float:
        """Divergence theorem on the faceted mesh: V = 1/3 sum(c . n A)."""
        return float(np.sum(np.einsum("ij,ij->i", self.centroid_m, self.normal) * self.area_m2) / 3.0)


def _surface_point(a_m: np.ndarray, sign: np.ndarray, b_m: float, theta: np.ndarray, phi: np.ndarray):
    """Point and outward area-element vector dA/(dtheta dphi) on a semi-ellipsoid half.

    x = s a cos(theta), r = b sin(theta); the cross product of the two tangents
    oriented outward is (s b r cos(theta), a r sin(theta) sin(phi), a r sin(theta) cos(phi)).
    """
    st, ct = np.sin(theta), np.cos(theta)
    sp, cp = np.sin(phi), np.cos(phi)
    r = b_m * st
    pos = np.stack([sign * a_m * ct, r * sp, r * cp], axis=-1)
    nr = a_m * st * r
    n = np.stack([sign * b_m * ct * r, nr * sp, nr * cp], axis=-1)
    return pos, n


def build_mesh(hull: HullGeometry, rows: int, cols: int) -> PanelMesh:
    """Mesh the hull into rows x cols panels (rows nose -> tail, cols from the top)."""
    if rows < 2 or cols < 3:
        raise ValueError("mesh needs at least 2 rows and 3 columns")
    rows_fore = min(rows - 1, max(1, round(rows * hull.a1_m / hull.length_m)))
    rows_aft = rows - rows_fore
    # Row edges in polar angle theta of each half; forward rows run nose (theta=0) -> equator.
    edges = []
    for i in range(rows_fore):
        edges.append((hull.a1_m, 1.0, math.pi / 2 * i / rows_fore, math.pi / 2 * (i + 1) / rows_fore))
    for i in range(rows_aft):
        # Aft half from the equator (theta=pi/2) to the tail pole (theta=0).
        t_hi = math.pi / 2 * (rows_aft - i) / rows_aft
        t_lo = math.pi / 2 * (rows_aft - i - 1) / rows_aft
        edges.append((hull.a2_m, -1.0, t_lo, t_hi))
    g, w = np.polynomial.legendre.leggauss(_GAUSS_ORDER)
    a_arr = np.array([e[0] for e in edges])[:, None, None, None]
    s_arr = np.array([e[1] for e in edges])[:, None, None, None]
    t_lo = np.array([e[2] for e in edges])[:, None, None, None]
    t_hi = np.array([e[3] for e in edges])[:, None, None, None]
    dphi = 2 * math.pi / cols
    p_lo = (np.arange(cols) * dphi)[None, :, None, None]
    theta = t_lo + (t_hi - t_lo) * (g[None, None, :, None] + 1) / 2
    phi = p_lo + dphi * (g[None, None, None, :] + 1) / 2
    theta, phi = np.broadcast_arrays(theta, phi)
    a_b, s_b = np.broadcast_to(a_arr, theta.shape), np.broadcast_to(s_arr, theta.shape)
    pos, n_vec = _surface_point(a_b, s_b, hull.b_m, theta, phi)
    jac = ((t_hi - t_lo) / 2 * dphi / 2) * w[None, None, :, None] * w[None, None, None, :]
    jac = np.broadcast_to(jac, theta.shape)
    dA = np.linalg.norm(n_vec, axis=-1) * jac
    area = dA.sum(axis=(2, 3))
    centroid = (pos * dA[..., None]).sum(axis=(2, 3)) / area[..., None]
    normal = (n_vec * jac[..., None]).sum(axis=(2, 3))
    normal /= np.linalg.norm(normal, axis=-1, keepdims=True)
    # Gaussian curvature of a spheroid half: K = a^2 / (a^2 sin^2 t + b^2 cos^2 t)^2.
    curv = a_b ** 2 / (a_b ** 2 * np.sin(theta) ** 2 + hull.b_m ** 2 * np.cos(theta) ** 2) ** 2
    gauss_map = (curv * dA).sum(axis=(2, 3))
    z_corners = _panel_z_extent(hull, edges, cols)
    k = rows * cols
    return PanelMesh(rows, cols, centroid.reshape(k, 3), normal.reshape(k, 3), area.reshape(k),
                     z_corners[0].reshape(k), z_corners[1].reshape(k), gauss_map.reshape(k))


def _panel_z_extent(hull: HullGeometry, edges, cols: int):
    """Vertical extent of each panel, sampled densely on its boundary and interior."""
    n_s = 9
    u = np.linspace(0.0, 1.0, n_s)
    a = np.array([e[0] for e in edges])[:, None, None, None]
    t = np.array([e[2] for e in edges])[:, None, None, None] + (
        np.array([e[3] - e[2] for e in edges])[:, None, None, None] * u[None, None, :, None])
    dphi = 2 * math.pi / cols
    phi = (np.arange(cols) * dphi)[None, :, None, None] + dphi * u[None, None, None, :]
    z = hull.b_m * np.sin(t) * np.cos(phi) + 0.0 * a
    return z.min(axis=(2, 3)), z.max(axis=(2, 3))
