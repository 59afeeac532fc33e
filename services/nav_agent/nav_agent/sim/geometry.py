"""Triangle meshes for the rasterizer and the metric grid frame shared by all scenes.

Vertices carry position, colour and a category id. Faces are shaded by a fixed directional
light so that walls at different angles are told apart in the RGB image.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..grid import disc

LIGHT_DIR = np.array([0.4, 0.8, 0.3]) / np.linalg.norm([0.4, 0.8, 0.3])
AMBIENT = 0.55  # shade = AMBIENT + (1 - AMBIENT) * |n . light|


@dataclass(frozen=True)
class GridFrame:
    """A 2-D grid over the floor: cell (i, j) covers x in [x0 + i*res, ...), z in [z0 + j*res, ...).

    Rows run along world x and columns along world z, as in the SemExp maps.
    """

    x0: float
    z0: float
    res: float
    shape: tuple[int, int]

    def cell_of(self, x: float, z: float) -> tuple[int, int]:
        return math.floor((x - self.x0) / self.res), math.floor((z - self.z0) / self.res)

    def cells_of(self, xz: np.ndarray) -> np.ndarray:
        """(N, 2) world x, z -> (N, 2) int cell indices."""
        xz = np.asarray(xz, dtype=np.float64).reshape(-1, 2)
        return np.floor((xz - [self.x0, self.z0]) / self.res).astype(np.int64)

    def center_of(self, i: int, j: int) -> tuple[float, float]:
        return self.x0 + (i + 0.5) * self.res, self.z0 + (j + 0.5) * self.res

    def inside(self, i: int, j: int) -> bool:
        return 0 <= i < self.shape[0] and 0 <= j < self.shape[1]

    def cell_centers(self) -> tuple[np.ndarray, np.ndarray]:
        xs = self.x0 + (np.arange(self.shape[0]) + 0.5) * self.res
        zs = self.z0 + (np.arange(self.shape[1]) + 0.5) * self.res
        return xs, zs


def _shade(normals: np.ndarray) -> np.ndarray:
    return AMBIENT + (1.0 - AMBIENT) * np.abs(normals @ LIGHT_DIR)


class MeshBuilder:
    """Collects quads as triangles: positions + colours (N, 6) float32 and categories (N,)."""

    def __init__(self) -> None:
        self._verts: list[np.ndarray] = []
        self._cats: list[np.ndarray] = []

    def add_quads(self, quads: np.ndarray, color: np.ndarray | tuple, category: int) -> None:
        """quads: (M, 4, 3) corners in order around the quad."""
        quads = np.asarray(quads, dtype=np.float32).reshape(-1, 4, 3)
        if len(quads) == 0:
            return
        normal = np.cross(quads[:, 1] - quads[:, 0], quads[:, 3] - quads[:, 0])
        norm = np.linalg.norm(normal, axis=1, keepdims=True)
        normal = normal / np.maximum(norm, 1e-9)
        shade = _shade(normal)[:, None]  # (M, 1)
        rgb = np.clip(np.asarray(color, dtype=np.float32)[None, :] * shade, 0.0, 1.0)
        tri = quads[:, [0, 1, 2, 0, 2, 3]]  # (M, 6, 3)
        col = np.repeat(rgb[:, None, :], 6, axis=1)
        self._verts.append(np.concatenate([tri, col], axis=2).reshape(-1, 6))
        self._cats.append(np.full(len(quads) * 6, category, dtype=np.int32))

    def add_box(
        self,
        center: tuple[float, float, float],
        size: tuple[float, float, float],
        yaw_rad: float,
        color: np.ndarray | tuple,
        category: int,
    ) -> None:
        """An oriented box; yaw turns local x/z as x' = x cos + z sin, z' = -x sin + z cos."""
        cx, cy, cz = center
        hx, hy, hz = (s / 2.0 for s in size)
        c, s = math.cos(yaw_rad), math.sin(yaw_rad)
        local = np.array(
            [[sx * hx, sy * hy, sz * hz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
        )
        world = np.empty_like(local)
        world[:, 0] = cx + local[:, 0] * c + local[:, 2] * s
        world[:, 1] = cy + local[:, 1]
        world[:, 2] = cz - local[:, 0] * s + local[:, 2] * c
        # corner index = 4*ix + 2*iy + iz
        faces = [
            (0, 1, 3, 2),  # x-
            (4, 6, 7, 5),  # x+
            (0, 4, 5, 1),  # y-
            (2, 3, 7, 6),  # y+
            (0, 2, 6, 4),  # z-
            (1, 5, 7, 3),  # z+
        ]
        self.add_quads(world[np.array(faces)], color, category)

    def add_grid_walls(
        self, mask: np.ndarray, frame: GridFrame, y0: float, y1: float, color, category: int
    ) -> None:
        """Vertical faces on every boundary between mask and non-mask cells (runs merged)."""
        m = np.pad(mask.astype(bool), 1)
        res = frame.res
        # Faces between rows i and i+1 (constant x), runs along j.
        edges = m[1:, :] != m[:-1, :]  # (nx+1, nz+2); edge k lies at x = x0 + k*res
        quads = []
        for k, j0, j1 in _runs(edges[:, 1:-1]):
            x = frame.x0 + k * res
            za, zb = frame.z0 + j0 * res, frame.z0 + j1 * res
            quads.append([[x, y0, za], [x, y0, zb], [x, y1, zb], [x, y1, za]])
        edges = m[:, 1:] != m[:, :-1]  # (nx+2, nz+1); edge k lies at z = z0 + k*res
        for k, i0, i1 in _runs(edges[1:-1, :].T):
            z = frame.z0 + k * res
            xa, xb = frame.x0 + i0 * res, frame.x0 + i1 * res
            quads.append([[xa, y0, z], [xb, y0, z], [xb, y1, z], [xa, y1, z]])
        if quads:
            self.add_quads(np.array(quads), color, category)

    def add_grid_tops(self, mask: np.ndarray, frame: GridFrame, y: float, color, category: int):
        """Horizontal quads at height y over the mask cells (row runs merged)."""
        res = frame.res
        quads = []
        for i, j0, j1 in _runs(mask.astype(bool)):
            xa, xb = frame.x0 + i * res, frame.x0 + (i + 1) * res
            za, zb = frame.z0 + j0 * res, frame.z0 + j1 * res
            quads.append([[xa, y, za], [xb, y, za], [xb, y, zb], [xa, y, zb]])
        if quads:
            self.add_quads(np.array(quads), color, category)

    def build(self) -> tuple[np.ndarray, np.ndarray]:
        if not self._verts:
            return np.zeros((0, 6), np.float32), np.zeros(0, np.int32)
        return np.concatenate(self._verts).astype(np.float32), np.concatenate(self._cats)


def _runs(rows: np.ndarray) -> list[tuple[int, int, int]]:
    """(row, start, end) of every run of True along axis 1 of a boolean array."""
    padded = np.pad(rows.astype(np.int8), ((0, 0), (1, 1)))
    diff = np.diff(padded, axis=1)
    r_start, c_start = np.nonzero(diff == 1)
    _r_end, c_end = np.nonzero(diff == -1)
    # nonzero returns row-major order, so starts and ends pair up.
    return list(zip(r_start.tolist(), c_start.tolist(), c_end.tolist(), strict=True))


def disk(radius_cells: float) -> np.ndarray:
    """Boolean disk structuring element: cells whose centre lies within radius_cells (the
    package's one disc, `nav_agent.grid.disc`)."""
    return disc(radius_cells)
