"""Normal-map throughput: heightnorm's kernels against a copy-kernel roofline, numpy, OpenCV and
scikit-image, all measured in the same run.

Rows, for every size, filter and edge mode (float32 height -> 8-bit RGB):

* ``kernel``   heightnorm's kernels alone (OpenCL profiling events, buffers already on the
               device side), the time normal_map() spends computing.
* ``e2e``      heightnorm.normal_map(): numpy array in, new numpy array out.
* ``copy``     a trivial OpenCL kernel that moves the same bytes (reads 4 B and writes 3 B per
               pixel): the memory roofline the kernels are compared with.
* ``numpy``    central differences + normalise + pack in float32 numpy.
* ``opencv``   cv2.Sobel (the same 3x3 or 5x5 Sobel) + cv2 arithmetic + cv2.merge.
* ``skimage``  skimage.filters.sobel_h / sobel_v + numpy normalise + pack (3x3 only).

Then, at sobel3/wrap, float32 heights to 16-bit and packed-float outputs (kernel, e2e and a copy
of their own bytes: 4 B in, 6 or 12 B out), with ``per px vs 8-bit`` their kernel against the
8-bit output's in the same loop (8-bit time / their time).

Then the image paths at sobel3/wrap: grey uint8 and uint16 images (height fused into the normals
kernels) and RGB uint8 and uint16 images (luminance fused through a local-memory tile), as kernel
time, end to end, and a copy of the same bytes (1, 2, 3 or 6 B in, 3 B out per pixel). Their
``per px vs float32`` compares them with a float32 height of the same size timed in the same
interleaved loop (float32 time / image time, kernel with kernel, e2e with e2e; above 1 is
faster), and their speed-ups are over the float32 baselines of the same pixel count.

Times are medians of --repeat runs (at least 7) after a warm-up run; copy, kernel and e2e take
turns, so that changes in the machine's load hit them alike. Ratios compare rows of the same
run: ``frac`` is copy time / time (1.0 = at the roofline), ``x numpy`` etc. are the baseline's
time / heightnorm's time. Baselines that are not installed are skipped.

At 4096^2 (112 MB) a good part of the copy's bytes can come from the CPU's cache, which makes
the roofline higher than DRAM bandwidth; at 8192^2 (470 MB) it is DRAM bandwidth.

    python benchmarks/bench_normals.py                 # 1024, 4096, 8192 (about 3 minutes)
    python benchmarks/bench_normals.py --quick         # 1024 and 4096, sobel3 + wrap only
    python benchmarks/bench_normals.py --sizes 4096 --filters sobel3 --edges wrap --json out.json
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import pyopencl as cl  # noqa: E402

import heightnorm as hn  # noqa: E402
from heightnorm.cl import cpu as hn_cpu  # noqa: E402
from heightnorm.cl.runtime import get_runtime  # noqa: E402
from heightnorm.maps import normals_launch as hn_normals  # noqa: E402
from heightnorm.maps import pipeline as hn_pipeline  # noqa: E402
from heightnorm.maps.height import prepare_image  # noqa: E402
from heightnorm.settings import MapSettings  # noqa: E402

STRENGTH = 8.0

COPY_SOURCE = """
/* The roofline: read the input's bytes and write three values per pixel (3 planes of n), as
 * streams the vectorizer loves. IN(k) is the value stored at dst[k]. */
#define COPY3(NAME, IN_T, OUT_T, IN)                                                         \\
    __kernel void NAME(__global const IN_T *src, __global OUT_T *dst, int n)                \\
    {                                                                                        \\
        int i = get_global_id(0);                                                            \\
        dst[i] = IN(i); dst[n + i] = IN(n + i); dst[2 * n + i] = IN(2 * n + i);              \\
    }
/* one input value per pixel, stored three times */
#define F32_BYTE(k) ((uchar)as_uint(src[i]))
#define U8_BYTE(k) (src[i])
#define U16_BYTE(k) ((uchar)src[i])
#define F32_WORD(k) ((ushort)as_uint(src[i]))
#define F32_FLOAT(k) (src[i])
/* three input values per pixel */
#define RGB8_BYTE(k) (src[k])
#define RGB16_BYTE(k) ((uchar)src[k])
COPY3(copy_f32, float, uchar, F32_BYTE)
COPY3(copy_u8, uchar, uchar, U8_BYTE)
COPY3(copy_rgb8, uchar, uchar, RGB8_BYTE)
COPY3(copy_u16, ushort, uchar, U16_BYTE)
COPY3(copy_rgb16, ushort, uchar, RGB16_BYTE)
/* 16-bit and float outputs: read 4 B, write 6 or 12 B per pixel. */
COPY3(copy_f32_u16, float, ushort, F32_WORD)
COPY3(copy_f32_f32, float, float, F32_FLOAT)
"""


# -- environment ------------------------------------------------------------------------------

def _version(module_name: str) -> str | None:
    try:
        module = __import__(module_name)
    except ImportError:
        return None
    return getattr(module, "__version__", "?")


def environment(rt) -> dict:
    cpu = platform.processor() or "?"
    try:
        for line in subprocess.run(["lscpu"], capture_output=True, text=True).stdout.splitlines():
            if line.startswith("Model name:"):
                cpu = line.split(":", 1)[1].strip()
    except OSError:
        pass
    info = hn_cpu.cpu_info()
    if info.model != "?":
        cpu = info.model
    path = rt.cpu_path
    return {
        "device": rt.device.name.strip(),
        "platform": rt.device.platform.version.strip(),
        "cpu": cpu,
        # the vector ISA of the host (avx512-vbmi, avx512, avx2, avx, sse) and the kernels' code
        # path (heightnorm.cl.cpu; HEIGHTNORM_CPU_PATH forces one); the paths this CPU cannot
        # run are judged by instruction counts instead (benchmarks/RESULTS.md, round 8)
        "isa": hn_cpu.device_isa(rt.device) if rt.cpu else "gpu",
        "kernel_path": path or "gpu (per-pixel kernels)",
        "paths_runnable": hn_cpu.supported_paths(rt.device) if rt.cpu else [],
        "other_paths": ("not run here; judged by instruction counts and llvm-mca "
                        "(benchmarks/isa_counts.py, benchmarks/RESULTS.md round 8)"),
        "cores": os.cpu_count(),
        "load_average": [round(x, 2) for x in os.getloadavg()],
        "python": platform.python_version(),
        "heightnorm": hn.__version__,
        "pyopencl": cl.VERSION_TEXT,
        "numpy": np.__version__,
        "opencv": _version("cv2"),
        "scikit-image": _version("skimage"),
    }


# -- timing -------------------------------------------------------------------------------------

def _events_ms(result) -> float:
    """Milliseconds from the first event's start to the last's end; ``result`` is a list of
    events or an enqueue function's ``(buffer, events)``."""
    events = result[1] if isinstance(result, tuple) else result
    cl.wait_for_events(events)
    return (max(e.profile.end for e in events) - min(e.profile.start for e in events)) * 1e-6


def _wall_ms(fn) -> float:
    start = time.perf_counter()
    fn()
    return (time.perf_counter() - start) * 1e3


def median_ms(fn, repeat: int) -> float:
    """Median wall time of fn() in ms after one warm-up call."""
    fn()
    return float(np.median([_wall_ms(fn) for _ in range(repeat)]))


def interleaved_ms(device: dict, wall: dict, repeat: int) -> dict:
    """Medians in ms, the functions taking turns so that changes in load hit all alike.

    ``device``: name -> function enqueuing kernels and returning their events (timed by
    profiling events, first start to last end); ``wall``: name -> function (wall time).
    """
    for fn in device.values():
        _events_ms(fn())
    for fn in wall.values():
        fn()
    times = {name: [] for name in [*device, *wall]}
    for _ in range(repeat):
        for name, fn in device.items():
            times[name].append(_events_ms(fn()))
        for name, fn in wall.items():
            times[name].append(_wall_ms(fn))
    return {name: float(np.median(t)) for name, t in times.items()}


# -- baselines ----------------------------------------------------------------------------------

_PAD = {"wrap": "wrap", "clamp": "edge"}


def _pack8(nx, ny, inv):
    out = np.empty(nx.shape + (3,), np.uint8)
    one, half, bias = np.float32(1), np.float32(127.5), np.float32(0.5)
    out[..., 0] = (nx * inv + one) * half + bias
    out[..., 1] = (ny * inv + one) * half + bias
    out[..., 2] = (inv + one) * half + bias
    return out


def numpy_normal_map(h: np.ndarray, edge: str) -> np.ndarray:
    """Central differences + normalise + pack, float32 numpy."""
    p = np.pad(h, 1, mode=_PAD[edge])
    k = np.float32(0.5 * STRENGTH)
    nx = (p[1:-1, :-2] - p[1:-1, 2:]) * k
    ny = (p[2:, 1:-1] - p[:-2, 1:-1]) * k
    inv = np.float32(1) / np.sqrt(nx * nx + ny * ny + np.float32(1))
    return _pack8(nx, ny, inv)


def opencv_normal_map(cv2, h: np.ndarray, edge: str, ksize: int) -> np.ndarray:
    """cv2.Sobel + cv2 arithmetic + cv2.merge (wrap through a wrapped border, as cv2.Sobel
    has no BORDER_WRAP)."""
    scale = STRENGTH / (8.0 if ksize == 3 else 128.0)
    if edge == "wrap":
        r = ksize // 2
        p = cv2.copyMakeBorder(h, r, r, r, r, cv2.BORDER_WRAP)
        dx = cv2.Sobel(p, cv2.CV_32F, 1, 0, ksize=ksize, scale=-scale)[r:-r, r:-r]
        dy = cv2.Sobel(p, cv2.CV_32F, 0, 1, ksize=ksize, scale=scale)[r:-r, r:-r]
    else:
        dx = cv2.Sobel(h, cv2.CV_32F, 1, 0, ksize=ksize, scale=-scale,
                       borderType=cv2.BORDER_REPLICATE)
        dy = cv2.Sobel(h, cv2.CV_32F, 0, 1, ksize=ksize, scale=scale,
                       borderType=cv2.BORDER_REPLICATE)
    length = cv2.sqrt(cv2.add(cv2.add(cv2.multiply(dx, dx), cv2.multiply(dy, dy)), 1.0))
    inv = cv2.divide(1.0, length)
    r = cv2.convertScaleAbs(cv2.multiply(dx, inv), alpha=127.5, beta=127.5)
    g = cv2.convertScaleAbs(cv2.multiply(dy, inv), alpha=127.5, beta=127.5)
    b = cv2.convertScaleAbs(inv, alpha=127.5, beta=127.5)
    return cv2.merge([r, g, b])


def skimage_normal_map(filters, h: np.ndarray) -> np.ndarray:
    """skimage.filters.sobel_h / sobel_v (3x3, reflected borders) + normalise + pack."""
    k = np.float32(STRENGTH)
    nx = filters.sobel_v(h).astype(np.float32, copy=False) * -k
    ny = filters.sobel_h(h).astype(np.float32, copy=False) * k
    inv = np.float32(1) / np.sqrt(nx * nx + ny * ny + np.float32(1))
    return _pack8(nx, ny, inv)


def load_baselines(skip: set[str]) -> dict:
    found = {}
    if "opencv" not in skip:
        try:
            import cv2
            found["opencv"] = cv2
        except ImportError:
            print("(OpenCV not installed: pip install opencv-python-headless; skipped)")
    if "skimage" not in skip:
        try:
            from skimage import filters
            found["skimage"] = filters
        except ImportError:
            print("(scikit-image not installed; skipped)")
    return found


# -- the benchmark --------------------------------------------------------------------------------

def smooth_heights(size: int, seed: int) -> np.ndarray:
    """A smooth random surface plus noise: realistic slopes, every pixel different."""
    rng = np.random.default_rng(seed)
    return (rng.random((size, size), dtype=np.float32) * 0.05
            + np.sin(np.arange(size, dtype=np.float32) / 37.0)[None, :] * 0.5)


def nonfinite_args(rt) -> dict:
    """The NaN/infinity flag argument that normal_map() passes to enqueue_normals(), if any."""
    flag = getattr(hn_normals, "_nonfinite_flag", lambda rt: None)(rt)
    return {} if flag is None else {"nonfinite": flag}


class Bench:
    def __init__(self, args):
        self.args = args
        self.rt = get_runtime(args.device)
        self.copy = cl.Program(self.rt.context, COPY_SOURCE).build()
        self.copy_kernels = {name: cl.Kernel(self.copy, name)
                             for name in ("copy_f32", "copy_u8", "copy_rgb8", "copy_u16",
                                          "copy_rgb16", "copy_f32_u16", "copy_f32_f32")}
        skip = set(args.skip.split(",")) if args.skip else set()
        self.baselines = load_baselines(skip)
        self.run_numpy = "numpy" not in skip
        self.rows: list[dict] = []

    def add(self, **row):
        self.rows.append(row)
        return row

    def copy_enqueue(self, kind: str, src, dst, npix: int):
        kernel = self.copy_kernels[kind]
        kernel.set_args(src, dst, np.int32(npix))
        return lambda: [cl.enqueue_nd_range_kernel(self.rt.queue, kernel, (npix,), None)]

    def height_rows(self, size: int, filt: str, edge: str, baselines: bool):
        rt, repeat = self.rt, self.args.repeat
        h = smooth_heights(size, seed=size)
        npix, nbytes = size * size, 7 * size * size
        settings = hn_normals.NormalSettings(strength=STRENGTH, filter=filt, edge=edge)
        out = np.empty((size, size, 3), np.uint8)
        src, dst = rt.input_buffer(h), rt.output_buffer(out)
        base = dict(size=size, filter=filt, edge=edge, input="float32", bytes=nbytes)
        extra = nonfinite_args(rt)  # as normal_map() launches them
        run_kernel = lambda: hn_normals.enqueue_normals(rt, src, dst, (size, size), settings,  # noqa: E731
                                                        "u8", **extra)
        cl.wait_for_events(run_kernel()[1])
        rt.read_into(out, dst)
        e2e_out = hn.normal_map(h, strength=STRENGTH, filter=filt, edge=edge,
                                device=self.args.device)
        if not np.array_equal(out, e2e_out):
            raise AssertionError("kernel-only and normal_map() outputs differ")
        ms = interleaved_ms(
            {"copy": self.copy_enqueue("copy_f32", src, dst, npix), "kernel": run_kernel},
            {"e2e": lambda: hn.normal_map(h, strength=STRENGTH, filter=filt, edge=edge,
                                          device=self.args.device)}, repeat)
        copy = self.add(**base, impl="copy", ms=ms["copy"])
        kernel = self.add(**base, impl="kernel", ms=ms["kernel"])
        e2e = self.add(**base, impl="e2e", ms=ms["e2e"])
        ours = [kernel, e2e]
        if baselines and self.run_numpy:
            self.add(**base, impl="numpy", note="central differences",
                     ms=median_ms(lambda: numpy_normal_map(h, edge), repeat))
        if baselines and "opencv" in self.baselines and filt in ("sobel3", "sobel5"):
            cv2, ksize = self.baselines["opencv"], 3 if filt == "sobel3" else 5
            self.add(**base, impl="opencv", note=f"cv2.Sobel ksize={ksize}, "
                     f"{cv2.getNumThreads()} threads",
                     ms=median_ms(lambda: opencv_normal_map(cv2, h, edge, ksize), repeat))
        if baselines and "skimage" in self.baselines and filt == "sobel3":
            filters = self.baselines["skimage"]
            self.add(**base, impl="skimage", note="sobel_h/sobel_v, reflect borders",
                     ms=median_ms(lambda: skimage_normal_map(filters, h), repeat))
        self.finish(base, copy, ours)

    def image_rows(self, size: int):
        rt, repeat = self.rt, self.args.repeat
        rng = np.random.default_rng(size + 1)
        npix = size * size
        settings = hn_normals.NormalSettings(strength=STRENGTH)
        # Smooth-ish images (a slow wave plus noise), every pixel different.
        wave = np.sin(np.arange(size, dtype=np.float32) / 37.0)[None, :] * 0.4 + 0.5
        noise = rng.random((size, size, 3), dtype=np.float32) * 0.1
        colour = np.clip(wave[..., None] + noise, 0, 1)
        images = (("uint8 grey", (colour[..., 1] * 255).astype(np.uint8), "copy_u8", 1),
                  ("uint16 grey", (colour[..., 1] * 65535).astype(np.uint16), "copy_u16", 2),
                  ("uint8 RGB", (colour * 255).astype(np.uint8), "copy_rgb8", 3),
                  ("uint16 RGB", (colour * 65535).astype(np.uint16), "copy_rgb16", 6))
        # The float32 path of the same size runs in the same interleaved loop: per-pixel
        # ratios from one loop are steadier than from rows measured at different times.
        height = colour[..., 1].copy()
        fsrc = rt.input_buffer(height)
        fout = np.empty((size, size, 3), np.uint8)
        fdst = rt.output_buffer(fout)
        extra = nonfinite_args(rt)
        float_kernel = lambda: hn_normals.enqueue_normals(rt, fsrc, fdst, (size, size),  # noqa: E731
                                                          settings, "u8", **extra)
        float_e2e = lambda: hn.normal_map(height, strength=STRENGTH,  # noqa: E731
                                          device=self.args.device)
        for name, image, copy_kind, in_bytes in images:
            data = prepare_image(image)
            out = np.empty((size, size, 3), np.uint8)
            src, dst = rt.input_buffer(data.array), rt.output_buffer(out)
            base = dict(size=size, filter="sobel3", edge="wrap", input=name,
                        bytes=(in_bytes + 3) * npix)
            ms = interleaved_ms(
                {"copy": self.copy_enqueue(copy_kind, src, dst, npix),
                 "kernel": lambda: hn_pipeline.enqueue_normal_map(
                     rt, data, src, dst, MapSettings.from_options(strength=STRENGTH)),
                 "float kernel": float_kernel},
                {"e2e": lambda: hn.normal_map(image, strength=STRENGTH,
                                              device=self.args.device),
                 "float e2e": float_e2e}, repeat)
            copy = self.add(**base, impl="copy", ms=ms["copy"])
            kernel = self.add(**base, impl="kernel", ms=ms["kernel"],
                              per_px_vs_float32=ms["float kernel"] / ms["kernel"])
            e2e = self.add(**base, impl="e2e", ms=ms["e2e"],
                           per_px_vs_float32=ms["float e2e"] / ms["e2e"])
            self.compare_with_float(size, [kernel, e2e])
            self.finish(base, copy, [kernel, e2e])

    def output_rows(self, size: int):
        """float32 heights (sobel3, wrap) to 16-bit and packed-float normal maps, each against a
        copy kernel over its own bytes and, per pixel, the 8-bit output in the same loop."""
        rt, repeat = self.rt, self.args.repeat
        h = smooth_heights(size, seed=size + 2)
        npix = size * size
        settings = hn_normals.NormalSettings(strength=STRENGTH)
        extra = nonfinite_args(rt)
        src = rt.input_buffer(h)
        out8 = np.empty((size, size, 3), np.uint8)
        dst8 = rt.output_buffer(out8)
        kernel8 = lambda: hn_normals.enqueue_normals(rt, src, dst8, (size, size),  # noqa: E731
                                                     settings, "u8", **extra)
        outputs = (("16-bit", np.uint16, "u16", "copy_f32_u16", 16),
                   ("float", np.float32, "f32", "copy_f32_f32", 32))
        for name, dtype, kind, copy_kind, bits in outputs:
            out = np.empty((size, size, 3), dtype)
            dst = rt.output_buffer(out)
            run = lambda dst=dst, kind=kind: hn_normals.enqueue_normals(  # noqa: E731
                rt, src, dst, (size, size), settings, kind, **extra)
            e2e = lambda bits=bits: hn.normal_map(h, strength=STRENGTH, bits=bits,  # noqa: E731
                                                  device=self.args.device)
            cl.wait_for_events(run()[1])
            rt.read_into(out, dst)
            if not np.array_equal(out, e2e()):
                raise AssertionError(f"kernel-only and normal_map() {name} outputs differ")
            base = dict(size=size, filter="sobel3", edge="wrap", input="float32", output=name,
                        bytes=(4 + 3 * np.dtype(dtype).itemsize) * npix)
            ms = interleaved_ms({"copy": self.copy_enqueue(copy_kind, src, dst, npix),
                                 "kernel": run, "kernel 8-bit": kernel8}, {"e2e": e2e}, repeat)
            copy = self.add(**base, impl="copy", ms=ms["copy"], note=f"{name} output")
            ours = [self.add(**base, impl="kernel", ms=ms["kernel"],
                             per_px_vs_8bit=ms["kernel 8-bit"] / ms["kernel"]),
                    self.add(**base, impl="e2e", ms=ms["e2e"])]
            for row in ours:
                row["note"] = f"{name} output" + (f", per px vs 8-bit {row['per_px_vs_8bit']:.2f}"
                                                  if "per_px_vs_8bit" in row else "")
            self.finish(base, copy, ours)

    def compare_with_float(self, size: int, ours: list[dict]) -> None:
        """Speed-ups of image rows over the float32 sobel3/wrap baselines of ``size``."""
        floats = {r["impl"]: r for r in self.rows if r["size"] == size and r["input"] == "float32"
                  and r["filter"] == "sobel3" and r["edge"] == "wrap"}
        for row in ours:
            for impl in ("numpy", "opencv", "skimage"):
                if impl in floats:
                    row[f"x_{impl}"] = floats[impl]["ms"] / row["ms"]

    def finish(self, base, copy, ours):
        """Derived columns for the rows of one (size, filter, edge, input) group."""
        group = [r for r in self.rows if all(r.get(k) == v for k, v in base.items())]
        npix = base["size"] ** 2
        for row in group:
            row["mpix_s"] = npix / row["ms"] / 1e3
            row["gb_s"] = base["bytes"] / row["ms"] / 1e6
            row["frac_roofline"] = copy["ms"] / row["ms"]
        for row in ours:
            for other in group:
                if other["impl"] in ("numpy", "opencv", "skimage"):
                    row[f"x_{other['impl']}"] = other["ms"] / row["ms"]
            if "per_px_vs_float32" in row:
                row["note"] = f"per px vs float32 {row['per_px_vs_float32']:.2f}"
        for row in group:
            self.print_row(row)

    def print_row(self, row):
        speedups = "  ".join(f"x{k[2:]} {row[k]:6.1f}" for k in ("x_numpy", "x_opencv", "x_skimage")
                             if k in row)
        print(f"{row['size']:5d} {row['filter']:7s} {row['edge']:5s} {row['input']:10s} "
              f"{row['impl']:7s} {row['ms']:9.2f} ms {row['mpix_s']:8.1f} Mpix/s "
              f"{row['gb_s']:6.2f} GB/s  frac {row['frac_roofline']:5.2f}  {speedups}"
              f"{'  (' + row['note'] + ')' if 'note' in row else ''}", flush=True)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes", default=None,
                        help="comma-separated square sizes (default 1024,4096,8192; "
                             "--quick: 1024,4096)")
    parser.add_argument("--filters", default=None, help="default sobel3,sobel5")
    parser.add_argument("--edges", default=None, help="default wrap,clamp")
    parser.add_argument("--repeat", type=int, default=11,
                        help="timed runs per row (>= 7; default 11)")
    parser.add_argument("--quick", action="store_true",
                        help="1024 and 4096, sobel3 + wrap only (about 30 s)")
    parser.add_argument("--full", action="store_true",
                        help="baselines at every size (default: at 8192 only for the first "
                             "filter and edge mode, which keeps the run near 3 minutes)")
    parser.add_argument("--no-images", action="store_true", help="skip the uint8 image rows")
    parser.add_argument("--skip", default="", help="baselines to skip: numpy,opencv,skimage")
    parser.add_argument("--device", default=None, help="OpenCL device spec (default: as the "
                                                       "library chooses)")
    parser.add_argument("--json", metavar="FILE", help="also write the rows as JSON ('-': "
                                                       "stdout)")
    args = parser.parse_args(argv)
    if args.repeat < 7:
        parser.error("--repeat must be at least 7")
    sizes = [int(s) for s in (args.sizes or ("1024,4096" if args.quick else "1024,4096,8192"))
             .split(",")]
    filters = (args.filters or ("sobel3" if args.quick else "sobel3,sobel5")).split(",")
    edges = (args.edges or ("wrap" if args.quick else "wrap,clamp")).split(",")
    for f in filters:
        if f not in hn.FILTERS:
            parser.error(f"--filters: unknown filter {f!r}")
    for e in edges:
        if e not in ("wrap", "clamp"):
            parser.error(f"--edges: {e!r} (wrap or clamp)")

    bench = Bench(args)
    env = environment(bench.rt)
    for key, value in env.items():
        print(f"{key:13s} {value}")
    print(f"{'size':>5s} {'filter':7s} {'edge':5s} {'input':10s} {'impl':7s} {'time':>12s} "
          f"{'throughput':>15s} {'bytes/s':>11s}  fraction of copy, speed-ups")
    for size in sizes:
        first = True
        for filt in filters:
            for edge in edges:
                baselines = args.full or size < 8192 or first
                bench.height_rows(size, filt, edge, baselines)
                first = False
        bench.output_rows(size)
        if not args.no_images:
            bench.image_rows(size)
    env["load_average_end"] = [round(x, 2) for x in os.getloadavg()]
    print(f"load average at the end: {env['load_average_end']}")
    if args.json:
        text = json.dumps({"environment": env, "rows": bench.rows}, indent=1)
        if args.json == "-":
            print(text)
        else:
            Path(args.json).write_text(text + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
