"""Normal map -> height: heightnorm.normal_to_height against numpy Frankot-Chellappa and a scipy
DCT Poisson solver, speed and accuracy, in the same run.

Rows, per size (an 8-bit normal map of a smooth surface made by heightnorm.normal_map, sobel3,
strength 8; the baselines get the same map):

* ``hn wrap``      normal_to_height(edge="wrap"): the filter's own transfer function, FFT.
* ``hn mirror``    normal_to_height(edge="mirror"): DCT-I.
* ``hn clamp``     normal_to_height(edge="clamp"): DCT-II.
* ``numpy FC``     Frankot-Chellappa with numpy.fft (float64), the central-difference symbol
                   i sin(w), on the same slopes.
* ``scipy DCT``    the DCT Poisson solver of Queau et al. (Neumann; divergence of the slopes by
                   forward/backward differences, DCT-II, 2 - 2 cos eigenvalues), scipy.fft
                   float32 with all workers.

``error`` is the RMS difference from the true height (mean removed) as a fraction of its range,
for a periodic surface (wrap rows and FC) and a non-periodic one (the others), from the 8-bit
map; ``f32 angle`` is, for heightnorm's rows, the mean angle (degrees, float64) between the
float normals of the true height and those re-derived from normal_to_height of those float
normals (the exact round trip), measured at sizes up to 1024. Times are medians of --repeat
interleaved runs after a warm-up; ``x FC`` is numpy FC's time / the row's time.

    python benchmarks/bench_integrate.py                 # 1024 and 4096
    python benchmarks/bench_integrate.py --sizes 512 --repeat 3
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np
import scipy.fft as sfft

import heightnorm as hn
from heightnorm.maps.integrate import slopes_from_normals


def periodic_height(n: int) -> np.ndarray:
    y, x = np.mgrid[0:n, 0:n] * (2 * np.pi / n)
    return (0.08 * n / 256 * (np.sin(x) * np.cos(2 * y) + 0.5 * np.sin(3 * x + y))) \
        .astype(np.float32)


def open_height(n: int) -> np.ndarray:
    y, x = np.mgrid[0:n, 0:n] / (n / 4.0)
    return (0.08 * n / 256 * (np.sin(1.3 * x + 0.4) * np.cos(0.7 * y - 0.2) + 0.1 * x * y)) \
        .astype(np.float32)


def frankot_chellappa(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    h, w = p.shape
    wy = 2 * np.pi * np.fft.fftfreq(h)[:, None]
    wx = 2 * np.pi * np.fft.fftfreq(w)[None, :]
    sx, sy = np.sin(wx), np.sin(wy)
    den = sx ** 2 + sy ** 2
    den[0, 0] = 1.0
    z = (-1j * sx * np.fft.fft2(p) - 1j * sy * np.fft.fft2(q)) / den
    z[0, 0] = 0
    return np.fft.ifft2(z).real


def dct_poisson(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    workers = os.cpu_count() or 1
    # divergence with backward differences of forward-difference slopes (Neumann)
    div = np.zeros_like(p)
    div[:, 0] = p[:, 0]
    div[:, 1:] = p[:, 1:] - p[:, :-1]
    div[0, :] += q[0, :]
    div[1:, :] += q[1:, :] - q[:-1, :]
    h, w = p.shape
    t = sfft.dctn(div, type=2, workers=workers)
    ky = 2 - 2 * np.cos(np.pi * np.arange(h) / h)
    kx = 2 - 2 * np.cos(np.pi * np.arange(w) / w)
    den = (ky[:, None] + kx[None, :]).astype(np.float32)
    den[0, 0] = 1.0
    t = -t / den
    t[0, 0] = 0
    return sfft.idctn(t, type=2, workers=workers)


def rms_error(got, height):
    want = height - height.mean()
    return float(np.sqrt(np.mean((got - got.mean() - want) ** 2)) / np.ptp(height))


def round_trip_angle(height, edge):
    n = hn.height_to_normal(height, edge=edge)
    back = hn.normal_to_height(n, edge=edge)
    again = hn.height_to_normal(back, edge=edge).astype(np.float64)
    n = n.astype(np.float64)
    return float(np.degrees(np.arctan2(np.linalg.norm(np.cross(again, n), axis=2),
                                       np.sum(again * n, axis=2))).mean())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1024, 4096])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    print(f"cpu: {os.cpu_count()} cores; times are medians of {args.repeat}")
    print(f"{'size':>6} {'row':<12} {'ms':>8} {'x FC':>6} {'error':>9} {'f32 angle':>10}")
    for n in args.sizes:
        run_size(n, args.repeat)


def run_size(n: int, repeat: int) -> None:
    maps = {"periodic": None, "open": None}
    heights = {"periodic": periodic_height(n), "open": open_height(n)}
    for kind, edge in (("periodic", "wrap"), ("open", "clamp")):
        maps[kind] = hn.normal_map(heights[kind], edge=edge)
    maps["open-mirror"] = hn.normal_map(heights["open"], edge="mirror")
    pf, qf = slopes_from_normals(maps["periodic"])
    po, qo = slopes_from_normals(maps["open"])
    rows = {
        "hn wrap": (lambda: hn.normal_to_height(maps["periodic"]), "periodic", "wrap"),
        "hn mirror": (lambda: hn.normal_to_height(maps["open-mirror"], edge="mirror"),
                      "open", "mirror"),
        "hn clamp": (lambda: hn.normal_to_height(maps["open"], edge="clamp"), "open",
                     "clamp"),
        "numpy FC": (lambda: frankot_chellappa(pf.astype(np.float64),
                                               qf.astype(np.float64)), "periodic", "wrap"),
        "scipy DCT": (lambda: dct_poisson(po, qo), "open", "clamp"),
    }
    times = {k: [] for k in rows}
    results = {}
    for k, (fn, _, _) in rows.items():  # warm-up
        results[k] = fn()
    for _ in range(repeat):
        for k, (fn, _, _) in rows.items():
            t = time.perf_counter()
            fn()
            times[k].append(time.perf_counter() - t)
    fc = statistics.median(times["numpy FC"])
    for k, (_, kind, edge) in rows.items():
        t = statistics.median(times[k])
        angle = round_trip_angle(heights[kind], edge) \
            if k.startswith("hn") and n <= 1024 else float("nan")
        print(f"{n:>6} {k:<12} {t * 1e3:>8.0f} {fc / t:>6.2f} "
              f"{rms_error(results[k], heights[kind]):>9.2e} {angle:>10.2e}", flush=True)


if __name__ == "__main__":
    main()
