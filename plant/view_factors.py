"""Interior view factors and the gray-body radiosity exchange operator (eq 24 interior term).

Method (documented because eq 24's double integral is not evaluated exactly):
1. Centroid approximation  G_ij = A_i A_j cos(a_i) cos(a_j) / (pi l^2), i != j,
   with inward normals; self-view G_ii = A_i Omega_i / (4 pi) from the panel's curvature
   (Omega_i: solid angle swept by its normals).  G is symmetric, so reciprocity
   A_i F_ij = A_j F_ji holds.
   The hull is convex, so every pair of panels sees each other (no occlusion).
2. Closure sum_j F_ij = 1 is enforced by symmetric diagonal scaling G' = D G D
   (symmetric Sinkhorn-Knopp iteration), which keeps reciprocity exact.
3. Net radiation (radiosity) method for a gray diffuse enclosure of emissivity eps:
   J = eps E_b + (1 - eps) F J, net absorbed flux q = (F - I) J, i.e.
   q = eps (F - I)(I - (1 - eps) F)^-1 sigma T^4.  W = diag(A) eps (F - I)(...)^-1
   is symmetric with zero row sums; both are re-imposed to rounding, so the
   interior exchange sums to zero over the closed envelope (docs/model.md#eq-24).
4. The hull and mesh are axisymmetric, so F and W are block-circulant in the
   column index; steps 1-3 are carried out per circumferential Fourier mode
   (M x M solves, ``circulant_exchange``) and W is applied with an FFT, O(M^2 N)
   instead of O((MN)^2).  The dense functions are kept as the reference the
   tests compare against.
"""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from plant.hull import PanelMesh

log = logging.getLogger(__name__)


def centroid_exchange_areas(mesh: PanelMesh) -> np.ndarray:
    """Step 1: symmetric G_ij = A_i F_ij by the centroid approximation (zero diagonal)."""
    c, n, a = mesh.centroid_m, mesh.normal, mesh.area_m2
    d = c[None, :, :] - c[:, None, :]  # d[i, j] = c_j - c_i
    l2 = np.einsum("ijk,ijk->ij", d, d)
    np.fill_diagonal(l2, 1.0)
    # Inward normals are -n: cos a_i = -n_i.d/l, cos a_j = n_j.d/l.
    cos_i = -np.einsum("ik,ijk->ij", n, d)
    cos_j = np.einsum("jk,ijk->ij", n, d)
    g = np.clip(cos_i, 0.0, None) * np.clip(cos_j, 0.0, None) / (math.pi * l2 * l2)
    g *= a[:, None] * a[None, :]
    # A curved (concave from inside) panel sees itself: F_ii ~ Omega_i / (4 pi), Omega_i being
    # the solid angle swept by its normals (exact for a spherical cap).
    np.fill_diagonal(g, a * mesh.gauss_map_sr / (4.0 * math.pi))
    return 0.5 * (g + g.T)


def enforce_closure(g: np.ndarray, area_m2: np.ndarray, tol: float = 1e-14, max_iter: int = 5000) -> np.ndarray:
    """Step 2: symmetric scaling so that rows of G sum to A_i; returns F = G'/A_i."""
    d = np.ones_like(area_m2)
    for it in range(max_iter):
        row = d * (g @ d)
        err = np.max(np.abs(row / area_m2 - 1.0))
        if err < tol:
            break
        d = d * np.sqrt(area_m2 / row)
    else:
        log.warning("view-factor closure reached only %.3g after %d iterations", err, max_iter)
    gs = d[:, None] * g * d[None, :]
    gs = 0.5 * (gs + gs.T)
    return gs / area_m2[:, None]


def view_factors(mesh: PanelMesh) -> np.ndarray:
    """Interior view-factor matrix F (reciprocity and closure to rounding)."""
    return enforce_closure(centroid_exchange_areas(mesh), mesh.area_m2)


def exchange_matrix(f: np.ndarray, area_m2: np.ndarray, emissivity: float) -> np.ndarray:
    """Step 3: W (W per unit sigma T^4) with net absorbed heat Q_i = sum_j W_ij sigma T_j^4."""
    k = f.shape[0]
    eye = np.eye(k)
    x = np.linalg.solve(eye - (1.0 - emissivity) * f, emissivity * eye)
    w = area_m2[:, None] * ((f - eye) @ x)
    w = 0.5 * (w + w.T)
    np.fill_diagonal(w, 0.0)
    np.fill_diagonal(w, -w.sum(axis=1))
    return w


@dataclass(frozen=True)
class CirculantExchange:
    """Step 4: the interior exchange W as a block-circulant operator applied by FFT."""

    rows: int
    cols: int
    kernel_hat: np.ndarray  # (cols//2+1, rows, rows) complex
    diagonal_w: np.ndarray  # (K,) W_ii, for the film's implicit linearisation
    area_m2: np.ndarray  # (K,)

    @classmethod
    def from_dense(cls, w: np.ndarray, mesh: PanelMesh) -> "CirculantExchange":
        m, n = mesh.rows, mesh.cols
        w4 = w.reshape(m, n, m, n)
        kernel = np.zeros((m, m, n))
        j = np.arange(n)
        for shift in range(n):
            # Averaging over the rotation makes the kernel exactly circulant.
            kernel[:, :, shift] = w4[:, j, :, (j + shift) % n].mean(axis=0)
        hat = np.conj(np.fft.rfft(kernel, axis=2))  # (m, m, n//2+1)
        return cls(m, n, np.ascontiguousarray(hat.transpose(2, 0, 1)), np.diag(w).copy(), mesh.area_m2.copy())

    def apply(self, eb_wm2: np.ndarray) -> np.ndarray:
        """Net absorbed interior radiation per panel (W) for emissive power eb = sigma T^4 (flat)."""
        x_hat = np.fft.rfft(eb_wm2.reshape(self.rows, self.cols), axis=1)  # (m, modes)
        y_hat = np.matmul(self.kernel_hat, x_hat.T[:, :, None])[:, :, 0]  # (modes, m)
        y = np.fft.irfft(y_hat.T, n=self.cols, axis=1).reshape(-1)
        # Remove the rounding residue so the exchange sums to zero over the envelope.
        return y - self.area_m2 * (y.sum() / self.area_m2.sum())


def circulant_exchange_areas(mesh: PanelMesh) -> np.ndarray:
    """Step 1 on the first panel of each row only: kernel g[i, I, m] = G[(i, 0), (I, m)].

    Axisymmetry makes every other row of G a rotation of these, so this is the
    whole matrix at O(M^2 N) cost; the kernel is symmetrised as G is.
    """
    m_rows, n_cols = mesh.rows, mesh.cols
    c = mesh.centroid_m.reshape(m_rows, n_cols, 3)
    n = mesh.normal.reshape(m_rows, n_cols, 3)
    a = mesh.area_m2.reshape(m_rows, n_cols)[:, 0]
    d = c[None, :, :, :] - c[:, None, 0:1, :]  # (i, I, m, 3): from panel (i, 0) to (I, m)
    l2 = np.einsum("iImk,iImk->iIm", d, d)
    idx = np.arange(m_rows)
    l2[idx, idx, 0] = 1.0
    cos_i = np.clip(-np.einsum("ik,iImk->iIm", n[:, 0, :], d), 0.0, None)
    cos_j = np.clip(np.einsum("Imk,iImk->iIm", n, d), 0.0, None)
    g = cos_i * cos_j / (math.pi * l2 * l2) * a[:, None, None] * a[None, :, None]
    g[idx, idx, 0] = a * mesh.gauss_map_sr.reshape(m_rows, n_cols)[:, 0] / (4.0 * math.pi)
    return 0.5 * (g + np.roll(g.transpose(1, 0, 2)[:, :, ::-1], 1, axis=2))


def circulant_closure(g: np.ndarray, area_rows_m2: np.ndarray, tol: float = 1e-14,
                      max_iter: int = 5000) -> np.ndarray:
    """Step 2 on the kernel: the scaling factor depends on the row only (symmetry)."""
    s = g.sum(axis=2)  # row sums of the full matrix: sum_I d_i S[i, I] d_I
    d = np.ones_like(area_rows_m2)
    for _ in range(max_iter):
        row = d * (s @ d)
        if np.max(np.abs(row / area_rows_m2 - 1.0)) < tol:
            break
        d = d * np.sqrt(area_rows_m2 / row)
    else:
        log.warning("circulant view-factor closure did not converge to %.1e", tol)
    gs = d[:, None, None] * g * d[None, :, None]
    return gs / area_rows_m2[:, None, None]


def circulant_exchange(mesh: PanelMesh, emissivity: float) -> CirculantExchange:
    """Steps 1-4 entirely per circumferential Fourier mode: M x M solves instead of an MN x MN one."""
    m_rows, n_cols = mesh.rows, mesh.cols
    a = mesh.area_m2.reshape(m_rows, n_cols)[:, 0]
    f = circulant_closure(circulant_exchange_areas(mesh), a)
    f_hat = np.conj(np.fft.rfft(f, axis=2)).transpose(2, 0, 1)  # (modes, i, I)
    eye = np.eye(m_rows)
    x = np.linalg.solve(eye[None] - (1.0 - emissivity) * f_hat, emissivity * np.broadcast_to(eye, f_hat.shape))
    w_hat = a[None, :, None] * ((f_hat - eye[None]) @ x)
    w = np.fft.irfft(np.conj(w_hat.transpose(1, 2, 0)), n=n_cols, axis=2)  # real kernel (i, I, m)
    # Re-impose symmetry (w[i, I, m] = w[I, i, -m]) and zero row sums, as for the dense W.
    w = 0.5 * (w + np.roll(w.transpose(1, 0, 2)[:, :, ::-1], 1, axis=2))
    idx = np.arange(m_rows)
    w[idx, idx, 0] = 0.0
    w[idx, idx, 0] = -w.sum(axis=(1, 2))
    hat = np.conj(np.fft.rfft(w, axis=2)).transpose(2, 0, 1)
    diag = np.repeat(w[idx, idx, 0], n_cols)
    return CirculantExchange(m_rows, n_cols, np.ascontiguousarray(hat), diag, mesh.area_m2.copy())


def build_exchange(mesh: PanelMesh, emissivity_inner: float) -> CirculantExchange:
    """The interior exchange operator used by the membrane (circulant construction)."""
    return circulant_exchange(mesh, emissivity_inner)
