"""The Python-call overhead of bvhforge on a GPU: closest-hit batches of 1K, 1M and 16M rays from
PyTorch CUDA tensors (the standard dragon camera's primary rays, tiled, as accel_bench uses), GPU
time per call (CUDA events, median) and host time per call back to back, set against the C++
path's figures from accel_bench's JSON of the same run.

    python bench/python_overhead.py --shared ../shared [--cpp accel_bench.json] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np
import torch

import bvhforge


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--shared", required=True)
    ap.add_argument("--cpp", help="accel_bench's JSON (the C++ path, same card and run)")
    ap.add_argument("--json")
    ap.add_argument("--scene", default="dragon")
    args = ap.parse_args()

    v, f, camera = bvhforge.load_workload_scene(args.scene, args.shared)
    accel = bvhforge.Accel(torch.from_numpy(v).cuda(), torch.from_numpy(f).cuda())
    o, d = bvhforge.primary_rays(camera)
    cpp = {}
    if args.cpp:
        for row in json.load(open(args.cpp))["rays"]:
            cpp[row["rays"]] = row
    print(f"bvhforge {bvhforge.__version__} from Python, torch {torch.__version__}, {bvhforge.device_description('cuda:0')}")
    print(f"{'rays':>10} {'GPU ms':>10} {'C++ GPU ms':>11} {'ratio':>7} {'call us':>9} {'out= us':>8} {'C++ call us':>12} "
          f"{'overhead us':>12}")
    rows = []
    for count in (1000, 1_000_000, 16_000_000):
        reps = -(-count // len(o))
        origins = torch.from_numpy(np.tile(o, (reps, 1))[:count]).cuda()
        directions = torch.from_numpy(np.tile(d, (reps, 1))[:count]).cuda()
        accel.closest_hit(origins, directions, 1e-6)  # warm-up
        gpu = []
        for _ in range(10):
            start, end = torch.cuda.Event(enable_timing=True), torch.cuda.Event(enable_timing=True)
            start.record()
            accel.closest_hit(origins, directions, 1e-6)
            end.record()
            end.synchronize()
            gpu.append(start.elapsed_time(end))
        calls = 2000 if count <= 1000 else 20
        torch.cuda.synchronize()
        t0 = time.perf_counter()
        for _ in range(calls):
            accel.closest_hit(origins, directions, 1e-6)
        torch.cuda.synchronize()
        call_us = (time.perf_counter() - t0) / calls * 1e6
        # The same, writing over the previous call's results (no allocation).
        hits = accel.closest_hit(origins, directions, 1e-6)
        torch.cuda.synchronize()
        t0 = time.perf_counter()
        for _ in range(calls):
            accel.closest_hit(origins, directions, 1e-6, out=hits)
        torch.cuda.synchronize()
        out_us = (time.perf_counter() - t0) / calls * 1e6
        g = statistics.median(gpu)
        ref = cpp.get(count, {})
        row = dict(rays=count, gpu_ms=g, call_us=call_us, out_call_us=out_us, cpp_gpu_ms=ref.get("gpu_ms"),
                   cpp_call_us=ref.get("call_us"))
        rows.append(row)
        ratio = f"{g / ref['gpu_ms']:.3f}" if ref else "-"
        over = f"{call_us - ref['call_us']:.2f}" if ref else "-"
        print(f"{count:>10} {g:>10.4f} {ref.get('gpu_ms', float('nan')):>11.4f} {ratio:>7} {call_us:>9.2f} {out_us:>8.2f} "
              f"{ref.get('call_us', float('nan')):>12.2f} {over:>12}")
    if args.json:
        json.dump({"hardware": bvhforge.device_description("cuda:0"), "torch": torch.__version__, "rows": rows},
                  open(args.json, "w"), indent=1)


if __name__ == "__main__":
    main()
