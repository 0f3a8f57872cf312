"""Closest-point and signed-distance queries per second on the CPU (issue 13's benchmark; the GPU
side is accel_bench --points-only): points half uniform in the scene's box grown by 10%, half near
its surface, as accel_bench makes them. Prints a table and writes JSON.

    python bench/closest_point_cpu.py [--shared DIR] [--scenes bunny,dragon] [--points 1000000]
                                      [--repeat 3] [--json FILE]
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numpy as np

import bvhforge


def query_points(v: np.ndarray, f: np.ndarray, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    lo, hi = v.min(0), v.max(0)
    e = hi - lo
    uniform = lo - 0.05 * e + 1.1 * e * rng.random((n - n // 2, 3))
    tri = f[rng.integers(0, len(f), n // 2)]
    a, b, c = v[tri[:, 0]], v[tri[:, 1]], v[tri[:, 2]]
    u, w = rng.random(n // 2), rng.random(n // 2)
    flip = u + w > 1
    u[flip], w[flip] = 1 - u[flip], 1 - w[flip]
    normal = np.cross(b - a, c - a)
    length = np.linalg.norm(normal, axis=1, keepdims=True)
    normal = np.divide(normal, length, out=np.zeros_like(normal), where=length > 0)
    near = a + u[:, None] * (b - a) + w[:, None] * (c - a) + (rng.random((n // 2, 1)) - 0.5) * 0.02 * e.max() * normal
    return np.vstack([uniform, near]).astype(np.float32)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--shared", default=os.environ.get("BVHF_SHARED_DIR", os.path.join(os.path.dirname(__file__), "../../shared")))
    ap.add_argument("--scenes", default="bunny,dragon")
    ap.add_argument("--points", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json")
    args = ap.parse_args()
    rows = []
    hardware = bvhforge.device_description("cpu")
    print(f"closest_point_cpu on {hardware}, {os.cpu_count()} hardware threads")
    print(f"{'scene':10} {'triangles':>10} {'points':>10} {'build ms':>9} {'closest s':>10} {'MQ/s':>8}"
          f" {'pseudo s':>9} {'MQ/s':>8} {'parity s':>9} {'MQ/s':>8}")
    for name in args.scenes.split(","):
        v, f, _ = bvhforge.load_workload_scene(name, args.shared)
        start = time.perf_counter()
        accel = bvhforge.Accel(v, f, device="cpu")
        build_ms = (time.perf_counter() - start) * 1e3
        pts = query_points(v, f, args.points, 7)
        seconds = {}
        accel.closest_point(pts[:1], sign="pseudo-normal")  # the normals, made once per geometry, outside the timing
        for sign in ("none", "pseudo-normal", "ray-parity"):
            times = []
            for _ in range(args.repeat):
                start = time.perf_counter()
                accel.closest_point(pts, sign=sign)
                times.append(time.perf_counter() - start)
            seconds[sign] = float(np.median(times))
        rate = {k: len(pts) / s / 1e6 for k, s in seconds.items()}
        print(f"{name:10} {len(f):10d} {len(pts):10d} {build_ms:9.1f} {seconds['none']:10.3f} {rate['none']:8.2f}"
              f" {seconds['pseudo-normal']:9.3f} {rate['pseudo-normal']:8.2f} {seconds['ray-parity']:9.3f} {rate['ray-parity']:8.2f}")
        rows.append({"scene": name, "triangles": int(len(f)), "points": int(len(pts)), "build_ms": build_ms,
                     "closest_s": seconds["none"], "pseudo_normal_s": seconds["pseudo-normal"], "ray_parity_s": seconds["ray-parity"]})
    if args.json:
        with open(args.json, "w") as out:
            json.dump({"hardware": hardware, "machine": platform.node(), "threads": os.cpu_count(), "rows": rows}, out, indent=2)
        print("wrote", args.json)


if __name__ == "__main__":
    main()
