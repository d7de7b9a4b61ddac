"""Double-ellipsoid hull mesh coloured by the film temperature map (paper §5.1 geometry).

The hull is two half-ellipsoids of revolution sharing the minor semi-axis b:
the nose half has semi-major axis a1, the tail half a2 (paper: b = 3.75 m,
a1 = 8.33 m, a2 = 16.66 m). gcs never imports plant, so the dimensions are
options here. x runs along the axis (nose at +a1, tail at -a2), z is up.

FILM_TEMPERATURE_MAP layout (airship.xml): rows along the axis from nose to
tail (equal axial length), columns around the circumference starting at the
top, clockwise seen from the nose (viewer at +x looking aft: top -> +y -> bottom).
Each map cell is a patch of ``subdiv`` x ``subdiv`` quads with its own vertices,
so a cell is one flat colour and only the vertex colours change over time
(``subdiv`` 2: 864 vertices, 3.4 kB of colour per map for an 8 x 12 grid).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# A few anchors of a perceptual dark-to-bright map (inferno-like), 0..1 -> RGB.
_CMAP = np.array(
    [[0, 0, 4], [40, 11, 84], [101, 21, 110], [159, 42, 99], [212, 72, 66], [245, 125, 21], [250, 193, 39], [252, 255, 164]],
    dtype=float,
)


def colormap(x: np.ndarray) -> np.ndarray:
    """x in [0, 1] -> uint8 RGBA."""
    x = np.clip(np.asarray(x, dtype=float), 0.0, 1.0) * (len(_CMAP) - 1)
    i = np.minimum(x.astype(int), len(_CMAP) - 2)
    f = (x - i)[..., None]
    rgb = _CMAP[i] * (1 - f) + _CMAP[i + 1] * f
    out = np.empty(rgb.shape[:-1] + (4,), dtype=np.uint8)
    out[..., :3] = np.round(rgb).astype(np.uint8)
    out[..., 3] = 255
    return out


@dataclass(frozen=True)
class HullGeometry:
    b_m: float = 3.75
    a1_m: float = 8.33
    a2_m: float = 16.66

    def radius_m(self, x_m: np.ndarray) -> np.ndarray:
        x = np.asarray(x_m, dtype=float)
        a = np.where(x >= 0, self.a1_m, self.a2_m)
        return self.b_m * np.sqrt(np.clip(1 - (x / a) ** 2, 0.0, 1.0))

    @property
    def volume_m3(self) -> float:
        return 2 / 3 * np.pi * self.b_m**2 * (self.a1_m + self.a2_m)


@dataclass(frozen=True)
class HullMesh:
    positions: np.ndarray  # (V, 3) float32
    triangles: np.ndarray  # (F, 3) uint32
    normals: np.ndarray  # (V, 3) float32
    cell_of_vertex: np.ndarray  # (V,) row-major cell index
    rows: int
    cols: int


def build_mesh(geom: HullGeometry, rows: int = 8, cols: int = 12, subdiv: int = 2) -> HullMesh:
    n = subdiv
    length = geom.a1_m + geom.a2_m
    pos, tri, nrm, cell = [], [], [], []
    for r in range(rows):
        x = geom.a1_m - length * (r + np.arange(n + 1) / n) / rows  # nose -> tail
        rad = geom.radius_m(x)
        for c in range(cols):
            phi = 2 * np.pi * (c + np.arange(n + 1) / n) / cols  # from the top, clockwise seen from the nose
            X, P = np.meshgrid(x, phi, indexing="ij")
            R = np.broadcast_to(rad[:, None], X.shape)
            p = np.stack([X, R * np.sin(P), R * np.cos(P)], axis=-1).reshape(-1, 3)
            # Surface normal of the ellipsoid: gradient of x^2/a^2 + (y^2 + z^2)/b^2.
            a = np.where(X >= 0, geom.a1_m, geom.a2_m)
            g = np.stack([X / a**2, R * np.sin(P) / geom.b_m**2, R * np.cos(P) / geom.b_m**2], axis=-1).reshape(-1, 3)
            g /= np.maximum(np.linalg.norm(g, axis=1, keepdims=True), 1e-12)
            base = sum(len(q) for q in pos)
            idx = base + np.arange((n + 1) * (n + 1)).reshape(n + 1, n + 1)
            a0, a1_, b0, b1 = idx[:-1, :-1], idx[:-1, 1:], idx[1:, :-1], idx[1:, 1:]
            # Winding so that faces point outwards.
            tri.append(np.stack([a0, a1_, b1], -1).reshape(-1, 3))
            tri.append(np.stack([a0, b1, b0], -1).reshape(-1, 3))
            pos.append(p)
            nrm.append(g)
            cell.append(np.full(len(p), r * cols + c))
    return HullMesh(
        np.concatenate(pos).astype(np.float32),
        np.concatenate(tri).astype(np.uint32),
        np.concatenate(nrm).astype(np.float32),
        np.concatenate(cell),
        rows,
        cols,
    )


def map_to_kelvin(temperature_ck, rows: int, cols: int) -> np.ndarray:
    """FILM_TEMPERATURE_MAP.temperature_ck (row-major, 96 slots) -> (rows, cols) K."""
    a = np.asarray(temperature_ck[: rows * cols], dtype=float) / 100.0
    return a.reshape(rows, cols)


def vertex_colors(mesh: HullMesh, map_k: np.ndarray, t_lo_k: float, t_hi_k: float) -> np.ndarray:
    flat = np.asarray(map_k, dtype=float).reshape(-1)
    if flat.size != mesh.rows * mesh.cols:
        raise ValueError(f"map has {flat.size} cells, mesh {mesh.rows}x{mesh.cols}")
    return colormap((flat[mesh.cell_of_vertex] - t_lo_k) / max(t_hi_k - t_lo_k, 1e-9))
