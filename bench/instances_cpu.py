"""Instances on the CPU (issue 13): 1K and 100K instances of the dragon on a square grid with
random turns about y, through bvhforge.Instances: build and set_transforms wall time (the top
level over the instances' world boxes), and primary rays of a view onto the grid (closest hit,
MRays/s). The GPU's figures come from `accel_bench --instances-only` (the same grid and view).

    python bench/instances_cpu.py [--shared DIR] [--counts 1000,100000] [--width 640 --height 360] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import time

import numpy as np

import bvhforge


def grid(count: int, size: float, rng: np.random.Generator, phase: float) -> np.ndarray:
    side = math.ceil(math.sqrt(count))
    a = rng.uniform(0, 2 * math.pi, count) + phase
    c, s = np.cos(a), np.sin(a)
    m = np.zeros((count, 3, 4))
    m[:, 0, 0], m[:, 0, 2], m[:, 2, 0], m[:, 2, 2], m[:, 1, 1] = c, s, -s, c, 1
    i = np.arange(count)
    m[:, 0, 3], m[:, 2, 3] = 1.5 * size * (i % side), 1.5 * size * (i // side)
    return m


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--shared", default=os.environ.get("BVHF_SHARED_DIR", os.path.join(os.path.dirname(__file__), "../../shared")))
    ap.add_argument("--counts", default="1000,100000")
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=360)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json")
    args = ap.parse_args()
    hardware = bvhforge.device_description("cpu")
    v, f, _ = bvhforge.load_workload_scene("dragon", args.shared)
    dragon = bvhforge.Accel(v, f, device="cpu")
    size = float((v.max(0) - v.min(0)).max())
    print(f"instances_cpu on {hardware}, {os.cpu_count()} hardware threads; the dragon ({len(f)} triangles)")
    print(f"{'instances':>10} {'build ms':>9} {'transforms ms':>14} {'rays':>9} {'rays s':>8} {'MRays/s':>8} {'hit':>6}")
    rows = []
    for count in (int(c) for c in args.counts.split(",")):
        rng = np.random.default_rng(count)
        t0, t1 = grid(count, size, rng, 0.0), grid(count, size, rng, 0.5)
        mesh = np.zeros(count, np.int64)

        def wall(fn):
            times = []
            for _ in range(args.repeat):
                start = time.perf_counter()
                fn()
                times.append((time.perf_counter() - start) * 1e3)
            return float(np.median(times))

        scene = bvhforge.Instances([dragon], mesh, t0)
        build_ms = wall(lambda: scene.build([dragon], mesh, t0))
        move_ms = wall(lambda: scene.set_transforms(t1))
        scene.set_transforms(t0)
        extent = 1.5 * size * math.ceil(math.sqrt(count))
        camera = bvhforge.look_at((-0.2 * extent, 0.6 * extent, -0.2 * extent), (0.5 * extent, 0, 0.5 * extent),
                                  up=(0, 1, 0), fov=50, width=args.width, height=args.height)
        o, d = bvhforge.primary_rays(camera)
        rays_s = wall(lambda: scene.closest_hit(o, d)) / 1e3
        hit = float((np.asarray(scene.closest_hit(o, d).prim) >= 0).mean())
        print(f"{count:10d} {build_ms:9.2f} {move_ms:14.2f} {len(o):9d} {rays_s:8.3f} {len(o) / rays_s / 1e6:8.2f} {hit:6.2f}")
        rows.append({"instances": count, "triangles_each": int(len(f)), "build_wall_ms": build_ms, "set_transforms_wall_ms": move_ms,
                     "rays": int(len(o)), "closest_hit_s": rays_s, "hit_fraction": hit})
    if args.json:
        with open(args.json, "w") as out:
            json.dump({"hardware": hardware, "machine": platform.node(), "threads": os.cpu_count(), "rows": rows}, out, indent=2)
        print("wrote", args.json)


if __name__ == "__main__":
    main()
