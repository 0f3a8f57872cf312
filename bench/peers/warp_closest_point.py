"""NVIDIA Warp beside bvhforge on the same closest-point workload (issue 13's peer comparison):
the points of bench/closest_point_cpu.py, Warp's wp.Mesh (its BVH) and wp.mesh_query_point_no_sign
/ wp.mesh_query_point_sign_normal (the angle-weighted pseudo-normal sign, as bvhforge's
sign="pseudo-normal") against bvhforge.Accel.closest_point on the same device. Checks that both
find the same distances (relative 1e-5) and signs, and prints queries per second.

Warp is not a bvhforge dependency: install it into its own environment (pip install warp-lang
numpy) and give this script bvhforge through PYTHONPATH (the build tree's python/ folder):

    PYTHONPATH=build/python python bench/peers/warp_closest_point.py [--device cpu|cuda]
        [--shared DIR] [--scenes bunny,dragon] [--points 1000000] [--repeat 3] [--json FILE]
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time

import numpy as np
import warp as wp

import bvhforge

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
from closest_point_cpu import query_points  # noqa: E402


@wp.kernel
def unsigned_kernel(mesh: wp.uint64, points: wp.array(dtype=wp.vec3), max_dist: float, dist: wp.array(dtype=float),
                    face: wp.array(dtype=int)):
    i = wp.tid()
    q = wp.mesh_query_point_no_sign(mesh, points[i], max_dist)
    if q.result:
        p = wp.mesh_eval_position(mesh, q.face, q.u, q.v)
        dist[i] = wp.length(points[i] - p)
        face[i] = q.face
    else:
        dist[i] = 1.0e30
        face[i] = -1


@wp.kernel
def signed_kernel(mesh: wp.uint64, points: wp.array(dtype=wp.vec3), max_dist: float, dist: wp.array(dtype=float),
                  face: wp.array(dtype=int)):
    i = wp.tid()
    q = wp.mesh_query_point_sign_normal(mesh, points[i], max_dist)
    if q.result:
        p = wp.mesh_eval_position(mesh, q.face, q.u, q.v)
        dist[i] = q.sign * wp.length(points[i] - p)
        face[i] = q.face
    else:
        dist[i] = 1.0e30
        face[i] = -1


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--shared", default=os.environ.get("BVHF_SHARED_DIR", os.path.join(os.path.dirname(__file__), "../../../shared")))
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--scenes", default="bunny,dragon")
    ap.add_argument("--points", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json")
    args = ap.parse_args()
    wp.init()
    device = args.device
    hardware = bvhforge.device_description(device)
    print(f"warp {wp.__version__} and bvhforge on {hardware} ({os.cpu_count()} hardware threads)")
    print(f"{'scene':8} {'points':>9} {'who':9} {'build ms':>9} {'unsigned s':>11} {'MQ/s':>7} {'signed s':>9} {'MQ/s':>7}"
          f" {'same d':>7} {'same sign':>9}")
    rows = []
    for name in args.scenes.split(","):
        v, f, _ = bvhforge.load_workload_scene(name, args.shared)
        pts = query_points(v, f, args.points, 7)

        def median_s(fn):
            fn()  # warm-up (Warp compiles its kernels on first launch)
            times = []
            for _ in range(args.repeat):
                start = time.perf_counter()
                fn()
                times.append(time.perf_counter() - start)
            return float(np.median(times))

        # Warp.
        start = time.perf_counter()
        mesh = wp.Mesh(points=wp.array(v, dtype=wp.vec3, device=device), indices=wp.array(f.reshape(-1).astype(np.int32),
                       dtype=int, device=device))
        wp.synchronize_device(device)
        warp_build_ms = (time.perf_counter() - start) * 1e3
        wpts = wp.array(pts, dtype=wp.vec3, device=device)
        wd, wf = wp.zeros(len(pts), dtype=float, device=device), wp.zeros(len(pts), dtype=int, device=device)
        big = 1.0e6 * float((v.max(0) - v.min(0)).max())

        def warp_run(kernel):
            def run():
                wp.launch(kernel, dim=len(pts), inputs=[mesh.id, wpts, big, wd, wf], device=device)
                wp.synchronize_device(device)
            return run

        warp_unsigned = median_s(warp_run(unsigned_kernel))
        warp_dist = wd.numpy().copy()
        warp_signed = median_s(warp_run(signed_kernel))
        warp_sdist = wd.numpy().copy()

        # bvhforge.
        start = time.perf_counter()
        accel = bvhforge.Accel(v, f, device=device)
        accel.closest_point(pts[:1], sign="pseudo-normal")  # the pseudo-normals, made once per geometry
        ours_build_ms = (time.perf_counter() - start) * 1e3
        ours_unsigned = median_s(lambda: accel.closest_point(pts))
        ours_dist = np.asarray(accel.closest_point(pts).distance)
        ours_signed = median_s(lambda: accel.closest_point(pts, sign="pseudo-normal"))
        ours_sdist = np.asarray(accel.closest_point(pts, sign="pseudo-normal").distance)

        same_d = float(np.mean(np.abs(warp_dist - ours_dist) <= 1e-5 * (1 + ours_dist)))
        decided = np.abs(ours_sdist) > 1e-4 * float((v.max(0) - v.min(0)).max())
        same_sign = float(np.mean(np.sign(warp_sdist[decided]) == np.sign(ours_sdist[decided])))
        n = len(pts)
        for who, b, u, s in (("warp", warp_build_ms, warp_unsigned, warp_signed), ("bvhforge", ours_build_ms, ours_unsigned, ours_signed)):
            print(f"{name:8} {n:9d} {who:9} {b:9.1f} {u:11.3f} {n / u / 1e6:7.2f} {s:9.3f} {n / s / 1e6:7.2f}"
                  f" {same_d:7.4f} {same_sign:9.4f}")
        rows.append({"scene": name, "points": n, "warp": {"build_ms": warp_build_ms, "unsigned_s": warp_unsigned,
                                                          "signed_s": warp_signed},
                     "bvhforge": {"build_ms": ours_build_ms, "unsigned_s": ours_unsigned, "signed_s": ours_signed},
                     "same_distance_fraction": same_d, "same_sign_fraction": same_sign})
    if args.json:
        with open(args.json, "w") as out:
            json.dump({"hardware": hardware, "warp": wp.__version__, "machine": platform.node(), "threads": os.cpu_count(),
                       "rows": rows}, out, indent=2)
        print("wrote", args.json)


if __name__ == "__main__":
    main()
