"""BC5 search settings compared: speed and distance from the exhaustive optimum (BC speed notes).

    PYTHONPATH=. python benchmarks/bench_bc_search.py ['{"name": {"BC_STARTS": 1, ...}, ...}']

Each setting is a dict of the kernel's build-time defines (see heightnorm.texture.bc.BC_QUALITIES
and the header of kernels/texture/bc.cl); without an argument, the three qualities and 0c33fdb's
default search. Encodes a 1024^2 fBm normal map (8-bit packed; N=... in the environment for
another size), interleaved repeats, prints Mpix per CPU-second (all threads) and wall second,
and the RMSE as a ratio to the exhaustive optimum on a 64^2 and a 32^2 crop (cached in
/tmp/bc_search_opt*.npy). CPU: see /proc/cpuinfo; the machine is shared, compare ratios.
"""

from __future__ import annotations

import json
import os
import resource
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))

import heightnorm  # noqa: E402
from heightnorm.texture import bc  # noqa: E402


def cpu_seconds() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def encode(search: dict, packed: np.ndarray) -> bytes:
    array, scale, offset = bc._source(packed, 2, "normals", False, "unit")
    return bc._encode(array, 2, False, scale, offset, None, search=search)[0]


def rmse(data: bytes, packed: np.ndarray) -> float:
    h, w = packed.shape[:2]
    diff = heightnorm.decode_bc5(data, w, h).astype(float) - packed[..., :2]
    return float(np.sqrt((diff ** 2).mean()))


def main() -> None:
    from texture_maps import fbm_normals

    size = int(os.environ.get("N", 1024))
    if len(sys.argv) > 1:
        settings = json.loads(sys.argv[1])
    else:
        settings = {**bc.BC_QUALITIES, "0c33fdb normal": bc._PREVIOUS_NORMAL}
    packed = heightnorm.pack_normals(fbm_normals(size))
    crops = [np.ascontiguousarray(packed[:64, :64]),
             np.ascontiguousarray(packed[size // 2:size // 2 + 32, size // 4:size // 4 + 32])]
    optima = []
    for i, crop in enumerate(crops):
        cache = f"/tmp/bc_search_opt{i}_{size}.npy"
        if not os.path.exists(cache):
            np.save(cache, bc.exhaustive_bc(crop)[1])
        optima.append(np.sqrt(np.load(cache).mean() / 16))
    for search in settings.values():
        encode(search, packed)  # builds
    times = {name: [] for name in settings}
    for _ in range(3):
        for name, search in settings.items():
            c, t = cpu_seconds(), time.perf_counter()
            encode(search, packed)
            times[name].append((cpu_seconds() - c, time.perf_counter() - t))
    mpix = size * size / 1e6
    print(f"# {size}^2 fBm normal map; Mpix/CPU-s, Mpix/s, x optimum (64^2 crop, 32^2 crop)")
    for name, search in settings.items():
        cpu = np.median([c for c, _ in times[name]])
        wall = np.median([w for _, w in times[name]])
        ratios = [rmse(encode(search, crop), crop) / opt
                  for crop, opt in zip(crops, optima, strict=True)]
        print(f"{name:30s} {mpix / cpu:7.1f} {mpix / wall:7.1f}   "
              f"{ratios[0]:.4f} {ratios[1]:.4f}")


if __name__ == "__main__":
    main()
