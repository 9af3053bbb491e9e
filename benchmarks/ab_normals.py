"""In-process A/B of normals_vec.cl variants: the same buffers, interleaved rounds, ratios.

Compares the CPU normals kernels of other source trees (their ``kernels/`` folders; the host
code is this checkout's) in one process: each round launches every variant once (the best of
three launches, timed by OpenCL profiling events), and the speed-up of each variant over the
first is the median of the per-round ratios. The output bits of each variant are printed too
(an MD5 of the map), so a variant that changes results shows.

Why in one process: on the shared VMs this project is measured on, the same kernel in two
processes differed by up to 1.5x from run to run (where the buffers' pages land); in one
process, with the same buffers, the spread of the per-round ratios is a few percent
(benchmarks/RESULTS.md, round 11).

    git worktree add /tmp/base HEAD~1
    python benchmarks/ab_normals.py /tmp/base . --rounds 15
    python benchmarks/ab_normals.py /tmp/base . --source u16 --size 2048
    python benchmarks/ab_normals.py . . --vector-group 16 --vector-group 64   # launch shapes
    python benchmarks/ab_normals.py . . --source rgb8 --colour-group 16x2 --colour-group 8x4
"""

from __future__ import annotations

import argparse
import hashlib
import re
import statistics
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import bench_normals as bn  # noqa: E402
import numpy as np  # noqa: E402
import pyopencl as cl  # noqa: E402

from heightnorm.cl import constants, launch, runtime  # noqa: E402
from heightnorm.maps import normals_launch, pipeline  # noqa: E402
from heightnorm.settings import MapSettings, NormalSettings  # noqa: E402

PROGRAM = "maps/normals_vec"
SOURCES = ("f32", "u8", "u16", "rgb8", "rgb16", "rgba8", "rgba16")
OUTPUTS = {"u8": np.uint8, "u16": np.uint16, "f32": np.float32, "normals": np.float32}


def tree_source(tree: Path, name: str) -> str:
    """``kernels/<name>.cl`` of ``tree`` with its headers inlined (as the runtime does)."""
    folder = tree / "kernels"
    text = (folder / f"{name}.cl").read_text(encoding="utf-8")
    return re.sub(r'^\s*#include\s+"([\w.]+)"\s*$',
                  lambda m: (folder / m.group(1)).read_text(encoding="utf-8"), text,
                  flags=re.MULTILINE)


def test_image(source: str, size: int) -> np.ndarray:
    """bench_normals.py's smooth heights (f32) or its wave-plus-noise image."""
    if source == "f32":
        return bn.smooth_heights(size, seed=size)
    rng = np.random.default_rng(size + 1)
    wave = np.sin(np.arange(size, dtype=np.float32) / 37.0)[None, :] * 0.4 + 0.5
    colour = np.clip(wave[..., None] + rng.random((size, size, 4), dtype=np.float32) * 0.1, 0, 1)
    grey, scale = colour[..., 1], 255 if source in ("u8", "rgb8", "rgba8") else 65535
    dtype = np.uint8 if scale == 255 else np.uint16
    pick = {"u8": grey, "u16": grey, "rgb8": colour[..., :3], "rgb16": colour[..., :3],
            "rgba8": colour, "rgba16": colour}[source]
    return (pick * scale).astype(dtype)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("trees", nargs="+", type=Path,
                        help="source trees whose kernels/ to compare; the first is the baseline")
    parser.add_argument("--size", type=int, default=4096)
    parser.add_argument("--filter", default="sobel3")
    parser.add_argument("--output", default="u8", choices=sorted(OUTPUTS),
                        help="float32 heights only; images give 8-bit maps")
    parser.add_argument("--source", default="f32", choices=SOURCES)
    parser.add_argument("--rounds", type=int, default=15)
    parser.add_argument("--vector-group", type=int, action="append",
                        help="work-group size of the float/grey kernels per variant (repeat, "
                             "one per tree)")
    parser.add_argument("--colour-group", action="append", metavar="CHUNKSxBLOCKS",
                        help="work-group (tile) shape of the fused colour kernels per variant "
                             "(repeat, one per tree), e.g. 16x2")
    args = parser.parse_args(argv)
    trees = [t.resolve() for t in args.trees]
    groups = args.vector_group or [normals_launch.VECTOR_GROUP] * len(trees)
    if len(groups) != len(trees):
        parser.error("give --vector-group once per tree, or not at all")
    try:
        colour_groups = ([tuple(int(n) for n in g.lower().split("x", 1))
                          for g in args.colour_group or []]
                         or [normals_launch.COLOUR_GROUP] * len(trees))
    except ValueError:
        parser.error("--colour-group takes CHUNKSxBLOCKS, e.g. 16x2")
    if len(colour_groups) != len(trees) or any(len(g) != 2 for g in colour_groups):
        parser.error("give --colour-group CHUNKSxBLOCKS once per tree, or not at all")
    variants = list(range(len(trees)))
    current = {"variant": 0}

    plain_source = runtime._kernel_source
    runtime._kernel_source = lambda name: (tree_source(trees[current["variant"]], name)
                                           if name == PROGRAM else plain_source(name))
    plain_kernel = launch.typed_kernel

    def typed_kernel(rt, program, name, scalars, defines=()):
        if program == PROGRAM:  # one program per variant
            defines = tuple(defines) + (f"HN_AB_VARIANT={current['variant']}",)
        return plain_kernel(rt, program, name, scalars, defines)

    launch.typed_kernel = normals_launch.typed_kernel = typed_kernel

    rt = bn.get_runtime(None)
    env = bn.environment(rt)
    print(f"{env['cpu']} ({env['isa']}), kernel path {env['kernel_path']}, {env['platform']}")
    size = args.size
    image = test_image(args.source, size)
    out = np.empty((size, size, 3), OUTPUTS[args.output if args.source == "f32" else "u8"])
    dst = rt.output_buffer(out)
    if args.source == "f32":
        src = rt.input_buffer(image)
        settings = NormalSettings(strength=bn.STRENGTH, filter=args.filter, edge="wrap")
        flag = normals_launch._nonfinite_flag(rt)

        def run():
            return normals_launch.enqueue_normals(rt, src, dst, (size, size), settings,
                                                  args.output, nonfinite=flag)[1]
    else:
        data = bn.prepare_image(image)
        src = rt.input_buffer(data.array)
        settings = MapSettings.from_options(strength=bn.STRENGTH, filter=args.filter)

        def run():
            return pipeline.enqueue_normal_map(rt, data, src, dst, settings)[1]

    def launch_ms(variant: int) -> float:
        current["variant"] = variant
        normals_launch.VECTOR_GROUP = groups[variant]
        normals_launch.COLOUR_GROUP = colour_groups[variant]
        tiles = constants.PROGRAM_CONSTANTS[PROGRAM]
        tiles["TILE_CHUNKS"], tiles["TILE_BLOCKS"] = colour_groups[variant]
        events = run()
        cl.wait_for_events(events)
        return sum(e.profile.end - e.profile.start for e in events) * 1e-6

    digests = {}
    for v in variants:  # build, warm up, and fingerprint each variant's output
        launch_ms(v)
        rt.read_into(out, dst)
        digests[v] = hashlib.md5(out.tobytes()).hexdigest()[:10]
    times = {v: [] for v in variants}
    for _ in range(args.rounds):
        for v in variants:
            times[v].append(min(launch_ms(v) for _ in range(3)))
    print(f"{size}^2 {args.source} -> {args.output}, {args.filter}, {args.rounds} rounds")
    for v in variants:
        ratios = sorted(b / t for b, t in zip(times[0], times[v], strict=True))
        q1, q3 = ratios[len(ratios) // 4], ratios[(3 * len(ratios)) // 4]
        label = f"{trees[v]}" + (f" (group {groups[v]})" if args.vector_group else "") + (
            " (tile {}x{})".format(*colour_groups[v]) if args.colour_group else "")
        print(f"{label:40s} best {min(times[v]):7.2f} ms  median {statistics.median(times[v]):7.2f}"
              f" ms  speed-up {statistics.median(ratios):.3f}x (quartiles {q1:.2f}-{q3:.2f})"
              f"  md5 {digests[v]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
