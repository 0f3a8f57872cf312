"""The course's frame on the CPU, bvhforge against Embree 4 (through embreex from PyPI), on the
standard workload's scenes and cameras (../shared/bench/README.md), with one thread and with every
thread: build ms, primary rays (closest hit, MRays/s) and the frame metric (W * H * 8 / the time of
the primary rays plus the 8 AO rays of every hit pixel, MRays/s).

Both libraries trace the same rays: the camera's primary rays (bvhforge.primary_rays) and the AO
rays of the course's sampling from bvhforge's primary hits (bvhforge.ao_rays). bvhforge times
Accel.render (one call traces both) and Accel.closest_hit; Embree times EmbreeScene.run over the
rays in one chunk per thread (embreex releases the GIL) for INTERSECT and OCCLUDED. The four
traces run in turns, round after round, and the paired columns give the median of bvhforge's
speed over Embree's within a round (fairer than the ratio of medians where the machine's speed
drifts). The thread count of bvhforge is OMP_NUM_THREADS, so each count runs in its own process.

    pip install embreex
    python bench/peers/embree_frame.py --shared ../shared [--scenes sponza,bunny] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

import bvhforge


def median_time(fn, repeat: int) -> float:
    fn()  # warm-up
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return sorted(times)[len(times) // 2]


def embree_trace(scene, origins, directions, query: str, threads: int, pool):
    """EmbreeScene.run over `threads` chunks at once (each a contiguous range of rays)."""
    if threads == 1:
        return scene.run(origins, directions, query=query)
    bounds = np.linspace(0, len(origins), threads + 1).astype(int)
    parts = pool.map(lambda k: scene.run(origins[bounds[k]:bounds[k + 1]], directions[bounds[k]:bounds[k + 1]], query=query),
                     range(threads))
    return np.concatenate(list(parts))


def embree_scene(vertices, faces, origins, directions):
    """Embree 4's scene of the mesh, built: it commits on its first query, so one is made here."""
    from embreex import rtcore_scene
    from embreex.mesh_construction import TriangleMesh

    scene = rtcore_scene.EmbreeScene()
    TriangleMesh(scene, vertices, faces)
    scene.run(origins[:1], directions[:1])
    return scene


def run_scenes(shared: str, scenes: list[str], threads: int, repeat: int) -> list[dict]:
    rows = []
    pool = ThreadPoolExecutor(threads)
    for name in scenes:
        v, f, camera = bvhforge.load_workload_scene(name, shared)
        o, d = bvhforge.primary_rays(camera)
        pixels = camera.width * camera.height
        frame_rays = pixels * 8

        # Builds (median of `repeat`): bvhforge's Accel; Embree's new scene and its first query.
        build = median_time(lambda: bvhforge.Accel(v, f, device="cpu"), repeat)
        build_embree = median_time(lambda: embree_scene(v, f, o, d), repeat)
        accel = bvhforge.Accel(v, f, device="cpu")
        frame = accel.render(camera)
        ao_o, ao_d, _ = bvhforge.ao_rays(camera, frame, v, f, 8)
        scene = embree_scene(v, f, o, d)

        # The traces in turns (bvhforge's frame and primary rays, Embree's primary and AO rays, one
        # warm-up round), so that a machine whose speed drifts slows both alike; each library's
        # figure is its median, and the paired ratios are the medians of the ratios within a round.
        calls = [lambda: accel.render(camera), lambda: accel.closest_hit(o, d, 1e-6),
                 lambda: embree_trace(scene, o, d, "INTERSECT", threads, pool),
                 lambda: embree_trace(scene, ao_o, ao_d, "OCCLUDED", threads, pool)]
        times = [[] for _ in calls]
        for r in range(repeat + 1):
            for k, call in enumerate(calls):
                t0 = time.perf_counter()
                call()
                if r > 0:
                    times[k].append(time.perf_counter() - t0)
        t_frame, t_primary, t_p, t_ao = (float(np.median(t)) for t in times)
        frame_paired = float(np.median([(p + a) / fr for fr, p, a in zip(times[0], times[2], times[3])]))
        primary_paired = float(np.median([p / pr for pr, p in zip(times[1], times[2])]))
        rows.append(dict(scene=name, library="bvhforge " + accel.layout, threads=threads, build_ms=build * 1e3,
                         frame_mrays=frame_rays / t_frame / 1e6, primary_mrays=pixels / t_primary / 1e6,
                         frame_ratio_paired=frame_paired, primary_ratio_paired=primary_paired))
        ids = embree_trace(scene, o, d, "INTERSECT", threads, pool)
        agree = float(np.mean(ids == np.asarray(frame.face_ids).reshape(-1)))
        rows.append(dict(scene=name, library="Embree 4 (embreex)", threads=threads, build_ms=build_embree * 1e3,
                         frame_mrays=frame_rays / (t_p + t_ao) / 1e6, primary_mrays=pixels / t_p / 1e6,
                         face_ids_agreeing=agree))
        print(f"  {name} {threads} thread(s) done", file=sys.stderr)
    return rows


def checkout_commit() -> str:
    """The commit of the checkout this script runs from (with -dirty for local changes), as the
    C++ benchmarks name theirs; "unknown" outside a git checkout."""
    here = os.path.dirname(os.path.abspath(__file__))
    try:
        return subprocess.run(["git", "-C", here, "describe", "--always", "--dirty", "--abbrev=12"], check=True,
                              capture_output=True, text=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--shared", required=True)
    ap.add_argument("--scenes", default="sponza,bunny,sanfrancisco,dragon")
    ap.add_argument("--repeat", type=int, default=5, help="timed runs per figure (median)")
    ap.add_argument("--threads", default=f"1,{os.cpu_count()}", help="thread counts, each in its own process")
    ap.add_argument("--json")
    ap.add_argument("--worker", type=int, help=argparse.SUPPRESS)
    args = ap.parse_args()
    scenes = args.scenes.split(",")
    if args.worker:
        json.dump(run_scenes(args.shared, scenes, args.worker, args.repeat), sys.stdout)
        return
    rows = []
    for threads in sorted({int(t) for t in args.threads.split(",")}):
        env = dict(os.environ, OMP_NUM_THREADS=str(threads))
        out = subprocess.run([sys.executable, __file__, "--shared", args.shared, "--scenes", args.scenes, "--repeat",
                              str(args.repeat), "--worker", str(threads)], env=env, check=True, capture_output=True, text=True)
        rows += json.loads(out.stdout)
    hardware = bvhforge.device_description("cpu")
    commit = checkout_commit()
    print(f"{hardware}; bvhforge {bvhforge.__version__} ({commit}), simd8 on {bvhforge.simd8_supported()}; "
          f"median of {args.repeat}")
    print(f"{'scene':<14} {'library':<20} {'thr':>3} {'build ms':>9} {'frame MR/s':>11} {'primary MR/s':>13} {'ratio':>6}"
          f" {'paired frame':>13} {'paired primary':>15}")
    for k in range(0, len(rows), 2):
        ours, peer = rows[k], rows[k + 1]
        for r in (ours, peer):
            ratio = r["frame_mrays"] / peer["frame_mrays"]
            paired = (f" {r['frame_ratio_paired']:>13.2f} {r['primary_ratio_paired']:>15.2f}"
                      if "frame_ratio_paired" in r else "")
            print(f"{r['scene']:<14} {r['library']:<20} {r['threads']:>3} {r['build_ms']:>9.1f} {r['frame_mrays']:>11.2f} "
                  f"{r['primary_mrays']:>13.2f} {ratio:>6.2f}{paired}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"hardware": hardware, "bvhforge": bvhforge.__version__, "commit": commit, "rows": rows}, fh,
                      indent=1)


if __name__ == "__main__":
    main()
