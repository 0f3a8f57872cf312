"""Shared fixtures of the Python tests: small meshes, rays, and an independent NumPy oracle."""

from __future__ import annotations

import os

# JAX, where it is installed, must not take three quarters of the GPU at its first use.
os.environ.setdefault("XLA_PYTHON_CLIENT_PREALLOCATE", "false")

import numpy as np
import pytest

import bvhforge


def grid_mesh(nx: int = 40, ny: int = 30, phase: float = 0.0):
    """A height field with shared vertices: (vertices (V, 3) float32, faces (T, 3) int32)."""
    x, y = np.meshgrid(np.linspace(0, 1, nx + 1), np.linspace(0, 1, ny + 1))
    z = 0.1 * np.sin(6 * x + phase) * np.cos(5 * y - phase)
    vertices = np.stack([x, y, z], axis=-1).reshape(-1, 3).astype(np.float32)
    i, j = np.meshgrid(np.arange(nx), np.arange(ny))
    a = (j * (nx + 1) + i).ravel()
    b, c, d = a + 1, a + nx + 1, a + nx + 2
    faces = np.concatenate([np.stack([a, b, d], 1), np.stack([a, d, c], 1)]).astype(np.int32)
    return vertices, faces


def random_rays(n: int, seed: int = 0):
    """Rays from above the grid, mostly downward: origins, directions (N, 3) float32."""
    rng = np.random.default_rng(seed)
    origins = np.column_stack([rng.uniform(-0.2, 1.2, n), rng.uniform(-0.2, 1.2, n), rng.uniform(0.3, 1.0, n)])
    directions = np.column_stack([rng.uniform(-0.3, 0.3, n), rng.uniform(-0.3, 0.3, n), -np.ones(n)])
    return origins.astype(np.float32), directions.astype(np.float32)


def numpy_closest_hit(vertices, faces, origins, directions):
    """An independent oracle: Moller-Trumbore in float64 over every triangle (no culling).
    Returns (t, prim) with inf / -1 for misses."""
    v0, v1, v2 = (vertices[faces[:, k]].astype(np.float64) for k in range(3))
    e1, e2 = v1 - v0, v2 - v0
    t_best = np.full(len(origins), np.inf)
    prim = np.full(len(origins), -1, dtype=np.int64)
    for r in range(len(origins)):
        o, d = origins[r].astype(np.float64), directions[r].astype(np.float64)
        p = np.cross(d, e2)
        det = np.einsum("ij,ij->i", e1, p)
        ok = np.abs(det) > 1e-12
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        s = o - v0
        u = np.einsum("ij,ij->i", s, p) * inv
        q = np.cross(s, e1)
        v = (q @ d) * inv
        t = np.einsum("ij,ij->i", e2, q) * inv
        hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t >= 0)
        if hit.any():
            k = np.argmin(np.where(hit, t, np.inf))
            t_best[r], prim[r] = t[k], k
    return t_best, prim


@pytest.fixture(scope="session")
def grid():
    return grid_mesh()


@pytest.fixture(scope="session")
def shared_dir():
    """The shared data folder ($BVHF_SHARED_DIR, else ../shared beside the checkout), or None."""
    d = os.environ.get("BVHF_SHARED_DIR") or os.path.join(os.path.dirname(__file__), "..", "..", "..", "shared")
    return d if os.path.isdir(os.path.join(d, "data")) else None


def devices():
    """The devices present: the CPU always, CUDA device 0 where there is a GPU."""
    return ["cpu"] + (["cuda:0"] if bvhforge.cuda_available() else [])
