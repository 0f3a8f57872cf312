"""bvhforge's CPU traversal against Embree 4 (embreex) on the same rays in one process, for
A/B work on the traversal: the primary rays of a standard camera (closest hit) and the course's
AO rays from bvhforge's primary hits (any hit), interleaved, best of R runs each, and the ratio
of the two libraries' times (Embree's / bvhforge's), which holds steadier on a shared machine
than either number alone. Set OMP_NUM_THREADS=1 for the one-thread figures; bench/peers/
embree_frame.py makes the published table.

    OMP_NUM_THREADS=1 python bench/peers/embree_rays.py --shared ../shared --scenes bunny,sponza [--repeat 7]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import bvhforge
from embree_frame import embree_scene  # the script's own folder is on sys.path


def seconds(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--shared", required=True)
    ap.add_argument("--scenes", default="bunny,sponza")
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    for name in args.scenes.split(","):
        v, f, cam = bvhforge.load_workload_scene(name, args.shared)
        o, d = bvhforge.primary_rays(cam)
        accel = bvhforge.Accel(v, f, device="cpu")
        frame = accel.render(cam)
        ao_o, ao_d, pixel = bvhforge.ao_rays(cam, frame, v, f, 8)
        face = np.asarray(frame.face_ids).reshape(-1)[pixel].astype(np.int32)
        scene = embree_scene(v, f, o, d)
        runs = {
            "ours primary": lambda: accel.closest_hit(o, d, 1e-6),
            "embree primary": lambda: scene.run(o, d),
            "ours ao": lambda: accel.any_hit(ao_o, ao_d, 1e-4, ignore=face),
            "embree ao": lambda: scene.run(ao_o, ao_d, query="OCCLUDED"),
        }
        best = {k: float("inf") for k in runs}
        for _ in range(args.repeat):  # interleaved, so a slow spell of the machine hits both
            for k, fn in runs.items():
                best[k] = min(best[k], seconds(fn))
        n, m = len(o), len(ao_o)
        print(f"{name}: primary ours {n / best['ours primary'] / 1e6:.2f} embree {n / best['embree primary'] / 1e6:.2f} "
              f"ratio {best['embree primary'] / best['ours primary']:.3f} | ao ours {m / best['ours ao'] / 1e6:.2f} "
              f"embree {m / best['embree ao'] / 1e6:.2f} ratio {best['embree ao'] / best['ours ao']:.3f} (MRays/s)")


if __name__ == "__main__":
    main()
