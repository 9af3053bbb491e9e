"""BC5 encoders compared on the same fBm normal map in the same run, and the exhaustive optimum.

    PYTHONPATH=. python benchmarks/bench_textures.py [--size 1024] [--crop 64] [--repeats 3]

The map: a periodic fBm height (amplitude |k|^-1.3) made into normals with a strength that gives
a median tilt of 9 degrees, packed to 8 bits (what every encoder gets; ours also from float).
Every output is decoded with texture2ddecoder (an independent decoder, which truncates the
interpolated values) and with heightnorm's decoder (which rounds them to nearest, the 8-bit value
closest to what GPUs compute in float) and compared with the 8-bit input: RMSE of R and G in
levels, and the angle between the input normal and the normal with z rebuilt from the decoded
x, y (mean and 99th percentile, texture2ddecoder). Speeds are medians of
interleaved repeats (machine shared: read the ratios), in Mpix/s of the base level; "chain"
rows include every mip level (heightnorm.texture.write.texture_levels, what write_texture
encodes). The exhaustive search (every endpoint pair, both modes) runs on a crop, where each
encoder's RMSE is given as a ratio to the optimum. etcpak, quicktex and bc7enc-py
(pip install etcpak quicktex bc7enc-py) are skipped with a note when missing.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))

import heightnorm  # noqa: E402
from heightnorm.texture.bc import (  # noqa: E402
    _PREVIOUS_NORMAL,
    BC_QUALITIES,
    _encode,
    _source,
    encode_bc5,
    exhaustive_bc,
)
from heightnorm.texture.mips import normal_mips  # noqa: E402
from heightnorm.texture.write import texture_levels  # noqa: E402


def cpu_name() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def fbm_normals(size: int, seed: int = 0, tilt: float = 9.0) -> np.ndarray:
    from texture_maps import fbm_normals as make
    return make(size, seed=seed, tilt=tilt)


def rgba_of(packed: np.ndarray) -> np.ndarray:
    alpha = np.full(packed.shape[:2] + (1,), 255, np.uint8)
    return np.ascontiguousarray(np.concatenate([packed[..., :3], alpha], axis=2))


def previous_kernel(array: np.ndarray, scale: float, offset: float):
    """A BC5 encoder running kernels/texture/bc.cl as of 0c33fdb (its default search), built
    from `git show`, launched as 0c33fdb's heightnorm launched it."""
    import pyopencl as cl

    from heightnorm.cl.runtime import get_runtime

    root = os.path.join(os.path.dirname(__file__), "..")
    source = subprocess.run(["git", "-C", root, "show", "0c33fdb:kernels/texture/bc.cl"],
                            check=True, capture_output=True, text=True).stdout
    rt = get_runtime()
    defines = ["SRC_T=uchar", "NCHAN=2", "VMIN=0", "VMAX=255", "BC_LANES=8", "BC_STARTS=2",
               "BC_REFITS=2", "BC_ROUNDS=2", "BC_MAX_STEP=4"]
    program = cl.Program(rt.context, source).build([f"-D{d}" for d in defines])
    kernel = program.bc_encode
    height, width, channels = array.shape
    blocks_x, blocks_y = -(-width // 4), -(-height // 4)
    items = -(-blocks_x // 8)

    def encode() -> bytes:
        out = np.empty(blocks_x * blocks_y * 2, np.uint64)
        src, dst = rt.input_buffer(array), rt.output_buffer(out)
        kernel.set_args(src, dst, np.int32(width), np.int32(height), np.int32(channels),
                        np.int32(0), np.float32(scale), np.float32(offset), np.int32(blocks_x),
                        np.int32(blocks_y))
        event = cl.enqueue_nd_range_kernel(rt.queue, kernel, (-(-items // 8) * 8, blocks_y),
                                           (8, 1))
        rt.read_into(out, dst, wait_for=[event])
        return out.tobytes()
    return encode


def encoders(packed: np.ndarray, normals: np.ndarray):
    """name -> function returning BC5 bytes of the base level (all take the same map)."""
    h, w = packed.shape[:2]
    rgba = rgba_of(packed)
    found = {}
    for quality in BC_QUALITIES:
        found[f"heightnorm {quality}"] = (lambda q=quality: encode_bc5(packed, quality=q))
    found["heightnorm normal (float in)"] = lambda: encode_bc5(normals)
    # A/B: the default search before the compass search (0c33fdb), in this kernel build, and
    # 0c33fdb's kernel itself (from git)
    array, scale, offset = _source(packed, 2, "normals", False, "unit")
    found["heightnorm previous normal"] = lambda: _encode(array, 2, False, scale, offset, None,
                                                          search=_PREVIOUS_NORMAL)[0]
    notes = []
    try:
        found["heightnorm 0c33fdb kernel normal"] = previous_kernel(array, scale, offset)
    except (OSError, subprocess.CalledProcessError) as exc:
        notes.append(f"0c33fdb kernel skipped ({exc})")
    try:
        import etcpak
        raw = rgba.tobytes()
        found["etcpak compress_bc5"] = lambda: etcpak.compress_bc5(raw, w, h)
    except ImportError as exc:
        notes.append(f"etcpak skipped ({exc})")
    try:
        import quicktex
        from quicktex.s3tc.bc5 import BC5Encoder
        raw_texture = quicktex.RawTexture.frombytes(rgba.tobytes(), w, h)
        encoder = BC5Encoder(0, 1)
        found["quicktex BC5Encoder"] = lambda: encoder.encode(raw_texture).tobytes()
    except ImportError as exc:
        notes.append(f"quicktex skipped ({exc})")
    try:
        import bc7enc
        raw = rgba.tobytes()

        def bc7enc_bc5():
            data = bc7enc.pack_dds(raw, w, h, "BC5")
            return bytes(data)[-(w // 4) * (h // 4) * 16:]
        found["bc7enc-py pack_dds BC5"] = bc7enc_bc5
    except ImportError as exc:
        notes.append(f"bc7enc-py skipped ({exc})")
    return found, notes


def decode(data: bytes, w: int, h: int, *, ours: bool = False) -> np.ndarray:
    try:
        import texture2ddecoder
    except ImportError:
        ours = True
    if ours:
        return heightnorm.decode_bc5(data, w, h)
    bgra = np.frombuffer(texture2ddecoder.decode_bc5(data, w, h), np.uint8).reshape(h, w, 4)
    return np.stack([bgra[..., 2], bgra[..., 1]], axis=-1)


def quality(decoded: np.ndarray, packed: np.ndarray) -> tuple[float, float, float, float]:
    diff = decoded.astype(np.float64) - packed[..., :2]
    rmse_r, rmse_g = np.sqrt(np.mean(diff ** 2, axis=(0, 1)))
    a = heightnorm.unpack_normals(packed).astype(np.float64)
    b = heightnorm.unpack_normals(decoded).astype(np.float64)
    angle = np.degrees(np.arccos(np.clip(np.sum(a * b, axis=-1), -1, 1)))
    return rmse_r, rmse_g, float(angle.mean()), float(np.percentile(angle, 99))


def chain_encode(packed: np.ndarray, quality_name: str) -> list[bytes]:
    """What write_texture does: the base level from the packed bytes, the box chain from the
    packed texels (on the device for power-of-two sizes), the levels below encoded from float."""
    return texture_levels(packed, quality=quality_name)


def previous_chain_encode(packed: np.ndarray, quality_name: str) -> list[bytes]:
    """The chain as texture_levels made it before 3fa51bc: unpack the whole map to unit
    normals, the box chain from those, every level (the base one too) encoded from float."""
    from heightnorm.texture.mips import mips_of_unit, unit_normals_on_device
    from heightnorm.texture.write import _encode_level
    levels = mips_of_unit(unit_normals_on_device(packed), device=None)
    return [_encode_level(level, "bc5", quality_name, None) for level in levels]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--size", type=int, default=1024, help="map size (default 1024)")
    parser.add_argument("--crop", type=int, default=64,
                        help="crop for the exhaustive search (default 64)")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    normals = fbm_normals(args.size)
    packed = heightnorm.pack_normals(normals)
    tilt = np.degrees(np.median(np.arccos(normals[..., 2])))
    print(f"# {args.size}^2 fBm normal map, median tilt {tilt:.1f} deg, 8-bit packed input")
    print(f"# CPU: {cpu_name()}, {os.cpu_count()} cores (shared machine: compare ratios)")
    found, notes = encoders(packed, normals)
    for note in notes:
        print(f"# {note}")
    outputs = {name: fn() for name, fn in found.items()}  # warm-up (kernel builds)
    chains = {f"heightnorm {q} chain": (lambda q=q: chain_encode(packed, q))
              for q in ("fast", "normal")}
    chains["heightnorm normal chain, previous"] = lambda: previous_chain_encode(packed, "normal")
    # what the CLI writes from the normals it computes: float unit normals in
    chains["heightnorm normal chain, float in"] = lambda: texture_levels(normals)
    for fn in chains.values():
        fn()
    times: dict[str, list[float]] = {name: [] for name in [*found, *chains]}
    cpu: dict[str, list[float]] = {name: [] for name in [*found, *chains]}
    for _ in range(args.repeats):
        for name, fn in [*found.items(), *chains.items()]:
            t, c = time.perf_counter(), time.process_time()
            fn()
            times[name].append(time.perf_counter() - t)
            cpu[name].append(time.process_time() - c)
    mpix = args.size * args.size / 1e6
    base = "etcpak compress_bc5"
    base_speed = mpix / np.median(times[base]) if base in times else None
    print("# Mpix/s: wall clock; Mpix/CPU-s: per second of CPU time of all threads (less "
          "sensitive to other jobs)")
    print(f"{'encoder':34s} {'Mpix/s':>8s} {'x etcpak':>9s} {'Mpix/CPU-s':>10s} {'RMSE R':>7s} "
          f"{'RMSE G':>7s} {'mean deg':>9s} {'p99 deg':>8s} {'RMSE R,G (hn decoder)':>22s}")
    for name in [*found, *chains]:
        speed = mpix / np.median(times[name])
        ratio = f"{speed / base_speed:9.2f}" if base_speed else f"{'-':>9s}"
        ratio += f" {mpix / max(np.median(cpu[name]), 1e-9):10.1f}"
        if name in outputs:
            r, g, mean, p99 = quality(decode(outputs[name], args.size, args.size), packed)
            hr, hg, _, _ = quality(decode(outputs[name], args.size, args.size, ours=True), packed)
            print(f"{name:34s} {speed:8.1f} {ratio} {r:7.3f} {g:7.3f} {mean:9.3f} {p99:8.3f} "
                  f"{hr:10.3f} {hg:6.3f}")
        else:
            print(f"{name:34s} {speed:8.1f} {ratio}   (all {len(normal_mips(packed))} levels, "
                  f"per base-level pixel)")
    crop = np.ascontiguousarray(packed[:args.crop, :args.crop])
    t = time.perf_counter()
    best, err = exhaustive_bc(crop)
    seconds = time.perf_counter() - t
    optimum = np.sqrt(err.reshape(-1, 2).mean(axis=0) / 16)
    print(f"\n# exhaustive optimum on a {args.crop}^2 crop ({seconds:.1f} s): RMSE R/G "
          f"{optimum[0]:.3f} / {optimum[1]:.3f} (heightnorm's decoder, which defines it)")
    print(f"{'encoder':34s} {'RMSE R':>7s} {'RMSE G':>7s} {'x optimum':>10s}")
    crop_found, _ = encoders(crop, np.ascontiguousarray(normals[:args.crop, :args.crop]))
    for name, fn in crop_found.items():
        if "float in" in name:
            continue  # measured against a different input
        decoded = decode(fn(), args.crop, args.crop, ours=True).astype(np.float64)
        rmse = np.sqrt(np.mean((decoded - crop[..., :2]) ** 2, axis=(0, 1)))
        ratio = np.sqrt(np.mean(rmse ** 2)) / np.sqrt(np.mean(optimum ** 2))
        print(f"{name:34s} {rmse[0]:7.3f} {rmse[1]:7.3f} {ratio:10.3f}")
    del best


if __name__ == "__main__":
    main()
