"""Material maps: ambient occlusion and curvature speed, against a numpy ray-marching baseline.

    python benchmarks/bench_maps.py [--size 4096] [--crop 128] [--directions 16] [--radius 64]
        [--repeat 2] [--device SPEC]

Times, interleaved in one run (best of ``--repeat``, wall and process CPU time):

* ``heightnorm.ambient_occlusion`` on a SIZE x SIZE smooth random height field (the whole call,
  host to host), DIRECTIONS directions, RADIUS pixels;
* the previous AO kernel (``heightnorm.maps.ao_hull``: exact block/undo hull sweeps, one scalar
  line per work-item) on the same image, interleaved with it (``--no-hull`` skips it: it takes
  about 30 s of CPU at 4096^2);
* the baseline: the same horizon definition by brute force in numpy (float32, vectorised over
  the pixels): for every direction, every whole-pixel step out to the radius, a bilinear height
  sample and a running maximum of the elevation slope; run on a CROP x CROP tile, since it costs
  O(pixels x directions x radius);
* ``heightnorm.curvature`` on the whole image.

Both AO rates are printed as directions x pixels per second with their ratio, and the largest
difference between the kernel and the baseline on the crop (the same definition up to the
sampling: the kernel's line samples vs the baseline's per-pixel rays).
"""

from __future__ import annotations

import argparse
import math
import os
import time

import numpy as np

import heightnorm as hn
from heightnorm.cl.cpu import cpu_info, device_isa
from heightnorm.cl.runtime import get_runtime
from heightnorm.maps.ao import pairs_opposite_directions, sweep_count, sweep_directions
from heightnorm.maps.ao_hull import ambient_occlusion_hull


def height_field(size: int, seed: int = 0) -> np.ndarray:
    """Smooth random relief: white noise low-passed in the Fourier domain (periodic)."""
    rng = np.random.default_rng(seed)
    noise = np.fft.rfft2(rng.standard_normal((size, size)).astype(np.float32))
    fy = np.fft.fftfreq(size)[:, None]
    fx = np.fft.rfftfreq(size)[None, :]
    noise *= np.exp(-(fx**2 + fy**2) * (size / 16.0) ** 2 / 2 * 16)
    h = np.fft.irfft2(noise, s=(size, size)).astype(np.float32)
    return (h - h.min()) / (h.max() - h.min())


def numpy_ao(height: np.ndarray, *, strength: float, radius: float,
             directions: int) -> np.ndarray:
    """Brute-force horizon AO (wrap), the kernel's definition with per-pixel rays."""
    z = height.astype(np.float32) * np.float32(strength)
    rows, cols = z.shape
    py, px = np.mgrid[:rows, :cols].astype(np.float32)
    gx = (np.roll(z, -1, 1) - np.roll(z, 1, 1)) / 2
    gy = (np.roll(z, -1, 0) - np.roll(z, 1, 0)) / 2
    nz = 1 / np.sqrt(1 + gx * gx + gy * gy)
    occlusion = np.zeros_like(z)

    def sample(x, y):
        x0, y0 = np.floor(x), np.floor(y)
        fx, fy = x - x0, y - y0
        x0 = x0.astype(np.int64) % cols
        y0 = y0.astype(np.int64) % rows
        x1, y1 = (x0 + 1) % cols, (y0 + 1) % rows
        return ((z[y0, x0] * (1 - fx) + z[y0, x1] * fx) * (1 - fy)
                + (z[y1, x0] * (1 - fx) + z[y1, x1] * fx) * fy)

    for ux, uy in sweep_directions(directions):
        dx, dy = -ux, -uy  # toward the horizon, as the sweep looks back
        g = (sample(px + dx, py + dy) - sample(px - dx, py - dy)) / 2
        s = g.copy()
        for d in range(1, int(radius) + 1):
            s = np.maximum(s, (sample(px + d * dx, py + d * dy) - z) / d)
        q = 1 / (1 + s * s)
        occlusion += 0.5 * s * s * q + 0.25 * g * (math.pi - 2 * np.arctan(s) - 2 * s * q)
    return np.clip(nz * (1 - occlusion * (2 / directions)), 0, 1)


def best_time(fn, repeat: int) -> tuple[float, float]:
    wall = cpu = math.inf
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall = min(wall, time.perf_counter() - t0)
        cpu = min(cpu, time.process_time() - c0)
    return wall, cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--size", type=int, default=4096)
    parser.add_argument("--crop", type=int, default=128)
    parser.add_argument("--directions", type=int, default=16)
    parser.add_argument("--radius", type=float, default=64.0)
    parser.add_argument("--strength", type=float, default=8.0)
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--device")
    parser.add_argument("--no-hull", action="store_true",
                        help="skip the previous (hull) kernel in the A/B")
    args = parser.parse_args()
    height = height_field(args.size)
    crop = np.ascontiguousarray(height[:args.crop, :args.crop])
    options = {"strength": args.strength, "radius": args.radius, "directions": args.directions}
    rt = get_runtime(args.device)
    info = cpu_info()
    kind = (f"{info.model}, ISA {device_isa(rt.device)}, code path {rt.cpu_path}" if rt.cpu
            else "GPU")
    print(f"device: {rt.device.name.strip()} ({kind}); {os.cpu_count()} logical cores, load "
          f"average {os.getloadavg()[0]:.2f}")
    paired = pairs_opposite_directions(args.directions, args.radius, args.size, args.size)
    sweeps = sweep_count(args.directions, paired)
    print(f"{args.size}^2, {args.directions} directions, radius {args.radius:g}, strength "
          f"{args.strength:g}; sweeps: {sweeps} "
          f"({'opposite directions share one' if paired else 'one per direction'})")
    hn.ambient_occlusion(crop, device=args.device, **options)  # build the programs
    ambient_occlusion_hull(crop, device=args.device, **options)
    hn.curvature(crop, device=args.device)
    kernel = baseline = hull = None
    for _ in range(args.repeat):  # interleaved A/B/C
        b = best_time(lambda: numpy_ao(crop, **options), 1)
        k = best_time(lambda: hn.ambient_occlusion(height, device=args.device, **options), 1)
        baseline = b if baseline is None else tuple(map(min, baseline, b))
        kernel = k if kernel is None else tuple(map(min, kernel, k))
        if not args.no_hull:
            o = best_time(lambda: ambient_occlusion_hull(height, device=args.device, **options),
                          1)
            hull = o if hull is None else tuple(map(min, hull, o))
    work_k = args.directions * args.size**2
    work_b = args.directions * args.crop**2

    def line(name, times, work):
        return (f"{name}: {times[0]:.3f} s wall, {times[1]:.3f} s CPU, "
                f"{work / times[0] / 1e6:.1f} M direction-pixels/s wall, "
                f"{times[1] / work * 1e9:.1f} ns CPU per direction-pixel")

    print(line(f"ambient_occlusion {args.size}^2", kernel, work_k))
    if hull is not None:
        print(line(f"previous hull kernel {args.size}^2", hull, work_k))
        print(f"speed-up over the previous kernel: {hull[0] / kernel[0]:.1f}x wall, "
              f"{hull[1] / kernel[1]:.1f}x CPU")
    print(line(f"numpy ray march {args.crop}^2", baseline, work_b))
    print(f"ratio to numpy (direction-pixels/s, wall): "
          f"{work_k / kernel[0] / (work_b / baseline[0]):.0f}x")
    diff = np.abs(hn.ambient_occlusion(crop, device=args.device, **options)
                  - numpy_ao(crop, **options))
    print(f"kernel vs numpy on the crop: mean |diff| {diff.mean():.4f}, max {diff.max():.4f}")
    if hull is not None:
        diff = np.abs(hn.ambient_occlusion(height, device=args.device, **options)
                      - ambient_occlusion_hull(height, device=args.device, **options))
        print(f"kernel vs previous kernel, {args.size}^2: max |diff| {diff.max():.2e}")
    curv = best_time(lambda: hn.curvature(height, device=args.device), args.repeat)
    print(f"curvature {args.size}^2: {curv[0]:.3f} s wall, {curv[1]:.3f} s CPU")


if __name__ == "__main__":
    main()
