"""AO image quality against a converged reference (issue 17): the course's raw 8-sample AO, the
same frame denoised, 64 samples (eight accumulated frames) raw and denoised, each against a
reference of many samples drawn apart from theirs, as mean squared error, PSNR and SSIM (Wang et
al. 2004: 11-tap Gaussian window, sigma 1.5), over the whole image and over the hit pixels alone,
with the AO unbounded (the course's) and within a radius. Writes a JSON file and, per scene, a PNG
of the images side by side (a crop at full resolution, so the noise shows) with the denoised
frame's error.

    python bench/ao_quality.py --shared ../shared --device cuda --out docs/results/ao-quality

Frame times here are wall clock around render() with the arrays coming back to the host; the
denoiser's cost as a fraction of a frame comes from `bvhforge bench --denoise` (CUDA events).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import struct
import time
import zlib
from typing import Dict, List

import numpy as np

import bvhforge

REFERENCE_FIRST_SAMPLE = 1 << 24  # the reference's samples share none with the images tested


def gaussian_blur(x: np.ndarray, sigma: float = 1.5, taps: int = 11) -> np.ndarray:
    """Separable Gaussian filter with edge replication (the SSIM window)."""
    r = taps // 2
    k = np.exp(-0.5 * (np.arange(-r, r + 1) / sigma) ** 2)
    k /= k.sum()
    for axis in (0, 1):
        pad = [(0, 0), (0, 0)]
        pad[axis] = (r, r)
        p = np.pad(x, pad, mode="edge")
        n = x.shape[axis]
        x = sum(k[i] * np.take(p, np.arange(i, i + n), axis=axis) for i in range(taps))
    return x


def ssim(a: np.ndarray, b: np.ndarray) -> float:
    a = a.astype(np.float64)
    b = b.astype(np.float64)
    c1, c2 = 0.01 ** 2, 0.03 ** 2  # K1, K2 of Wang et al. with the dynamic range L = 1
    ma, mb = gaussian_blur(a), gaussian_blur(b)
    va = gaussian_blur(a * a) - ma * ma
    vb = gaussian_blur(b * b) - mb * mb
    cov = gaussian_blur(a * b) - ma * mb
    s = ((2 * ma * mb + c1) * (2 * cov + c2)) / ((ma * ma + mb * mb + c1) * (va + vb + c2))
    return float(s.mean())


def errors(image: np.ndarray, reference: np.ndarray, hit: np.ndarray) -> Dict[str, float]:
    d = image.astype(np.float64) - reference
    mse = float(np.mean(d * d))
    mse_hit = float(np.mean(d[hit] ** 2)) if hit.any() else 0.0
    psnr = 10 * math.log10(1.0 / mse) if mse > 0 else math.inf
    return {"mse": mse, "psnr_db": psnr, "ssim": ssim(image, reference), "mse_hit_pixels": mse_hit}


def write_png(path: str, grey: np.ndarray) -> None:
    """An 8-bit greyscale PNG of values in [0, 1]."""
    img = np.clip(np.rint(grey * 255), 0, 255).astype(np.uint8)
    h, w = img.shape
    raw = b"".join(b"\x00" + img[y].tobytes() for y in range(h))

    def chunk(tag: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)

    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0))
    png += chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b"")
    tmp = path + ".tmp"
    with open(tmp, "wb") as f:
        f.write(png)
    os.replace(tmp, path)


def timed(fn, repeats: int):
    fn()  # warm-up
    times = []
    out = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append((time.perf_counter() - t0) * 1e3)
    return out, float(np.median(times))


def reference_ao(accel: bvhforge.Accel, cam, spp: int, chunk: int, radius: float) -> np.ndarray:
    total = np.zeros((cam.height, cam.width), np.float64)
    done = 0
    while done < spp:
        n = min(chunk, spp - done)
        f = accel.render(cam, ao_samples=n, ao_first_sample=REFERENCE_FIRST_SAMPLE + done, ao_radius=radius)
        total += np.asarray(f.ao, np.float64) * n
        done += n
    return total / spp


def scaled(cam, scale: int):
    if scale > 1:
        cam.width, cam.height = cam.width // scale, cam.height // scale
        cam.cx, cam.cy, cam.fx, cam.fy = cam.cx / scale, cam.cy / scale, cam.fx / scale, cam.fy / scale
    return cam


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--shared", default=os.environ.get("BVHF_SHARED_DIR", "../shared"))
    ap.add_argument("--device", default="cuda" if bvhforge.cuda_available() else "cpu")
    ap.add_argument("--scenes", default="sponza,sanfrancisco,dragon")
    ap.add_argument("--reference-spp", type=int, default=4096)
    ap.add_argument("--chunk", type=int, default=512, help="samples per render call of the reference")
    ap.add_argument("--radius", type=float, default=0.05,
                    help="the AO radius as a fraction of the scene's bounding-box diagonal")
    ap.add_argument("--scale", type=int, default=1, help="divide the cameras' resolution (CPU runs)")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--crop", default="480x270", help="the PNG's crop of each image, WxH at full resolution")
    ap.add_argument("--out", default="ao-quality")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    crop_w, crop_h = (int(v) for v in args.crop.split("x"))
    report: Dict[str, object] = {
        "tool": "bench/ao_quality.py", "version": bvhforge.__version__, "date": time.strftime("%Y-%m-%d"),
        "device": args.device, "hardware": bvhforge.device_description(args.device),
        "reference_spp": args.reference_spp, "radius_fraction_of_diagonal": args.radius, "scale": args.scale,
        "results": []}
    print(f"bvhforge {bvhforge.__version__}, {report['hardware']}; reference {args.reference_spp} samples per pixel")
    print(f"{'scene':13} {'AO':12} {'image':16} {'MSE':>10} {'PSNR dB':>8} {'SSIM':>7} {'MSE hit':>10} {'ms':>9}")
    for name in args.scenes.split(","):
        v, f, cam = bvhforge.load_workload_scene(name, args.shared)
        cam = scaled(cam, args.scale)
        accel = bvhforge.Accel(v, f, device=args.device)
        diagonal = float(np.linalg.norm(v.max(axis=0) - v.min(axis=0)))
        rows: List[np.ndarray] = []
        for label, radius in (("unbounded", math.inf), (f"radius {args.radius:g}d", args.radius * diagonal)):
            ref = reference_ao(accel, cam, args.reference_spp, args.chunk, radius)
            hit = np.asarray(accel.render(cam, ao_samples=0).face_ids) >= 0
            images = {}
            images["raw 8"], ms8 = timed(lambda: accel.render(cam, ao_samples=8, ao_radius=radius).ao, args.repeats)
            images["denoised 8"], msd8 = timed(lambda: accel.render(cam, ao_samples=8, ao_radius=radius, denoise=True).ao,
                                               args.repeats)
            images["raw 64"], ms64 = timed(lambda: accel.render(cam, ao_samples=64, ao_radius=radius).ao, args.repeats)
            images["denoised 64"], msd64 = timed(
                lambda: accel.render(cam, ao_samples=64, ao_radius=radius, denoise=True).ao, args.repeats)
            times = {"raw 8": ms8, "denoised 8": msd8, "raw 64": ms64, "denoised 64": msd64}
            for image_name, image in images.items():
                e = errors(np.asarray(image), ref, hit)
                report["results"].append({"scene": name, "ao": label, "radius": None if math.isinf(radius) else radius,
                                          "image": image_name, "render_ms": times[image_name], **e,
                                          "width": cam.width, "height": cam.height})
                print(f"{name:13} {label:12} {image_name:16} {e['mse']:10.3e} {e['psnr_db']:8.2f} {e['ssim']:7.4f} "
                      f"{e['mse_hit_pixels']:10.3e} {times[image_name]:9.1f}")
            # The picture: raw 8 | denoised 8 | raw 64 | reference | |denoised 8 - reference| x 4.
            h, w = ref.shape
            cw, ch = min(crop_w // args.scale if args.scale > 1 else crop_w, w), min(crop_h // max(args.scale, 1), h)
            y0, x0 = (h - ch) // 2, (w - cw) // 2
            panels = [np.asarray(images["raw 8"]), np.asarray(images["denoised 8"]), np.asarray(images["raw 64"]), ref,
                      np.abs(np.asarray(images["denoised 8"]) - ref) * 4]
            gap = np.ones((ch, 4))
            row = []
            for p in panels:
                row += [p[y0:y0 + ch, x0:x0 + cw], gap]
            rows.append(np.hstack(row[:-1]))
            rows.append(np.ones((4, rows[-1].shape[1])))
        write_png(os.path.join(args.out, f"ao-{name}.png"), np.vstack(rows[:-1]))
    path = os.path.join(args.out, "ao-quality.json")
    with open(path + ".tmp", "w") as fh:
        json.dump(report, fh, indent=1)
    os.replace(path + ".tmp", path)
    print(f"wrote {path} and ao-<scene>.png: each row raw 8 | denoised 8 | raw 64 | reference | 4 x |denoised 8 - reference|")


if __name__ == "__main__":
    main()
