"""Rays per second from Python on the CPU: bvhforge against what a Python user would pick instead,
trimesh with Embree (embreex) and Open3D's RaycastingScene, on the same rays and meshes: the
standard workload's scenes and cameras (../shared/bench/README.md), their primary rays (closest
hit) and ambient-occlusion-like rays (any hit, 2 per hit pixel, uniform over the hemisphere of the
hit triangle's normal, the same NumPy-drawn rays for every library). Peers that are not installed
are skipped; install them with  pip install trimesh embreex open3d.

    python bench/python_peers.py --shared ../shared [--scenes sponza,bunny] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

import bvhforge


def timed(fn, repeat=3):
    fn()  # warm-up
    best = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best.append(time.perf_counter() - t0)
    return sorted(best)[len(best) // 2], out


def ao_rays(v, f, o, d, hits, per_pixel=2, seed=1):
    """Hemisphere rays from each hit point (offset along the normal facing the camera)."""
    k = np.nonzero(hits.prim >= 0)[0]
    tri = v[f[hits.prim[k]]].astype(np.float64)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True) + 1e-30
    n *= np.where(np.einsum("ij,ij->i", n, d[k]) > 0, -1.0, 1.0)[:, None]
    p = o[k] + hits.t[k][:, None] * d[k]
    edge = np.maximum(1.0, np.linalg.norm(tri[:, 1] - tri[:, 0], axis=1))
    origin = p + n * (1e-3 * edge)[:, None]
    rng = np.random.default_rng(seed)
    origin = np.repeat(origin, per_pixel, axis=0)
    n = np.repeat(n, per_pixel, axis=0)
    w = rng.normal(size=n.shape)
    w /= np.linalg.norm(w, axis=1, keepdims=True)
    w *= np.where(np.einsum("ij,ij->i", w, n) < 0, -1.0, 1.0)[:, None]
    return origin.astype(np.float32), w.astype(np.float32)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--shared", required=True)
    ap.add_argument("--scenes", default="sponza,bunny,sanfrancisco,dragon")
    ap.add_argument("--json")
    args = ap.parse_args()
    results = []
    print(f"{bvhforge.device_description('cpu')}; MRays/s (median of 3 after a warm-up); build s")
    print(f"{'scene':<14} {'library':<22} {'build s':>8} {'primary':>9} {'AO (any)':>9}")
    for name in args.scenes.split(","):
        v, f, camera = bvhforge.load_workload_scene(name, args.shared)
        o, d = bvhforge.primary_rays(camera)
        accel = bvhforge.Accel(v, f)
        hits = accel.closest_hit(o, d)
        ao_o, ao_d = ao_rays(v, f, o, d, hits)
        libs = {}

        def bvhforge_lib():
            t0 = time.perf_counter()
            a = bvhforge.Accel(v, f)
            build = time.perf_counter() - t0
            return build, (lambda: a.closest_hit(o, d).prim), (lambda: a.any_hit(ao_o, ao_d))

        libs[f"bvhforge ({os.cpu_count()} thr)"] = bvhforge_lib
        try:
            import trimesh
            from trimesh.ray.ray_pyembree import RayMeshIntersector

            def embree_lib():
                t0 = time.perf_counter()
                mesh = trimesh.Trimesh(vertices=v, faces=f, process=False)
                rmi = RayMeshIntersector(mesh)
                rmi.intersects_any(o[:1], d[:1])  # builds the scene
                build = time.perf_counter() - t0
                return build, (lambda: rmi.intersects_first(o, d)), (lambda: rmi.intersects_any(ao_o, ao_d))

            libs["trimesh + embreex"] = embree_lib
        except ImportError:
            pass
        try:
            import open3d as o3d

            def open3d_lib():
                t0 = time.perf_counter()
                scene = o3d.t.geometry.RaycastingScene()
                scene.add_triangles(o3d.core.Tensor(v), o3d.core.Tensor(f.astype(np.uint32)))
                rays = o3d.core.Tensor(np.hstack([o, d]))
                ao = o3d.core.Tensor(np.hstack([ao_o, ao_d]))
                scene.cast_rays(o3d.core.Tensor(np.hstack([o[:1], d[:1]])))  # builds
                build = time.perf_counter() - t0
                return build, (lambda: scene.cast_rays(rays)["primitive_ids"].numpy()), (lambda: scene.test_occlusions(ao).numpy())

            libs["Open3D RaycastingScene"] = open3d_lib
        except ImportError:
            pass
        for lib, make in libs.items():
            build, primary, occlusion = make()
            tp, _ = timed(primary)
            ta, _ = timed(occlusion)
            row = dict(scene=name, library=lib, build_s=build, primary_mrays=len(o) / tp / 1e6, ao_mrays=len(ao_o) / ta / 1e6,
                       primary_rays=len(o), ao_rays=len(ao_o))
            results.append(row)
            print(f"{name:<14} {lib:<22} {build:>8.3f} {row['primary_mrays']:>9.2f} {row['ao_mrays']:>9.2f}")
    if args.json:
        json.dump({"hardware": bvhforge.device_description("cpu"), "rows": results}, open(args.json, "w"), indent=1)


if __name__ == "__main__":
    main()
