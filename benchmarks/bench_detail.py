"""Blur kernel time vs scipy.ndimage.gaussian_filter (float32), same run, medians and ratios.

    python benchmarks/bench_detail.py [--size 4096] [--repeat 5] [--sigmas 1,4,16] [--edge wrap]
        [--device SPEC] [--dequantize]

Times the device blur alone (both passes, wall time from enqueue to completion on buffers already
on the device) and scipy's gaussian_filter on the same float32 image with the matching mode and
truncate (single-threaded), and prints medians, scipy / heightnorm ratios and the largest
difference. ``--dequantize`` also times the 32-iteration dequantize stage.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import pyopencl as cl
from scipy import ndimage

from heightnorm.cl.runtime import get_runtime
from heightnorm.maps.detail import DetailSettings, enqueue_blur, enqueue_detail

MODES = {"wrap": "wrap", "clamp": "nearest", "mirror": "mirror"}


def _median_time(fn, repeat: int) -> float:
    fn()  # warm-up (program build, caches)
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=4096)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--sigmas", default="1,4,16")
    parser.add_argument("--edge", choices=tuple(MODES), default="wrap")
    parser.add_argument("--device", default=None)
    parser.add_argument("--dequantize", action="store_true")
    args = parser.parse_args()

    rt = get_runtime(args.device)
    n = args.size
    rng = np.random.default_rng(0)
    image = rng.random((n, n), dtype=np.float32)
    src = rt.scratch_buffer(image.nbytes)
    cl.enqueue_copy(rt.queue, src, image, is_blocking=True)
    dst = rt.scratch_buffer(image.nbytes)
    out = np.empty_like(image)
    print(f"device: {rt.device.name.strip()}; image {n}x{n} float32, edge {args.edge}, "
          f"median of {args.repeat}")
    print(f"{'sigma':>6} {'radius':>6} {'heightnorm s':>13} {'scipy s':>9} {'scipy/hn':>9} "
          f"{'max |diff|':>11}")
    for sigma in (float(s) for s in args.sigmas.split(",")):
        def device_blur():
            _, events = enqueue_blur(rt, src, dst, (n, n), sigma, args.edge)
            cl.wait_for_events(events)

        t_dev = _median_time(device_blur, args.repeat)
        t_sp = _median_time(lambda: ndimage.gaussian_filter(image, sigma, mode=MODES[args.edge]),
                            max(1, min(args.repeat, 3)))
        cl.enqueue_copy(rt.queue, out, dst, is_blocking=True)
        diff = float(np.abs(out - ndimage.gaussian_filter(image, sigma,
                                                          mode=MODES[args.edge])).max())
        radius = int(4 * sigma + 0.5)
        print(f"{sigma:6g} {radius:6d} {t_dev:13.4f} {t_sp:9.4f} {t_sp / t_dev:9.2f} "
              f"{diff:11.2e}", flush=True)
    if args.dequantize:
        settings = DetailSettings(dequantize=True)

        def device_dq():
            result, events = enqueue_detail(rt, src, (n, n), settings, edge=args.edge)
            cl.wait_for_events(events)

        t_dq = _median_time(device_dq, max(1, min(args.repeat, 3)))
        print(f"dequantize (32 iterations): {t_dq:.3f} s ({t_dq / n / n * 1e9:.1f} ns/pixel)")


if __name__ == "__main__":
    main()
