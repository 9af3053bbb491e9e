"""Whole-process time of ``heightnorm normal`` against the I/O floor, with stage times.

Measured in the same run, each as a fresh Python process:

* ``cli``    ``heightnorm normal IN.png -o OUT.png`` (the installed entry point's code).
* ``floor``  a process that only reads IN.png and writes the same normal map with
             OpenImageIO (same PNG settings): Python start-up, numpy and OpenImageIO imports,
             reading and writing, then an exit without interpreter teardown as the command's
             (``os._exit``). The CLI cannot be faster than this.
* stages     an instrumented process doing what the command does: import, read, device
             init (platform, context, queue), program build, compute, write.

``warm``: PoCL's kernel cache and heightnorm's program binaries from earlier runs are on disk.
``cold``: both caches are empty (fresh POCL_CACHE_DIR and HEIGHTNORM_CACHE_DIR), as on the
first run after installing or upgrading.

The input is a 2048x2048 8-bit grey PNG tiled from examples/gravel.png (a real texture: PNG
speed depends on content), unless --input names another file.

    python benchmarks/bench_cli.py
    python benchmarks/bench_cli.py --input photo.png --repeat 9 --json cli.json
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent

FLOOR = r"""
import sys, numpy as np, OpenImageIO as oiio
level, png_filter = int(sys.argv[4]), int(sys.argv[5])  # heightnorm.formats.images's settings
inp = oiio.ImageInput.open(sys.argv[1])
pixels = inp.read_image(0, 0, 0, inp.spec().nchannels, "uint8")
inp.close()
normals = np.load(sys.argv[2], mmap_mode="r")
spec = oiio.ImageSpec(normals.shape[1], normals.shape[0], normals.shape[2], "uint8")
spec.attribute("oiio:ColorSpace", "Raw")
spec.attribute("png:compressionLevel", level)
if png_filter:
    spec.attribute("png:filter", png_filter)
out = oiio.ImageOutput.create(sys.argv[3])
out.open(sys.argv[3], spec)
out.write_image(np.ascontiguousarray(normals))
out.close()
import os
os._exit(0)  # as the heightnorm command does (heightnorm.cli.entry_point): no teardown
"""

STAGES = r"""
import json, sys, time
t0 = time.perf_counter()
import numpy as np
import pyopencl as cl
import heightnorm as hn
from heightnorm.cl import runtime
from heightnorm.batch.files import convert_file
t1 = time.perf_counter()
image = hn.read_image(sys.argv[1])
t2 = time.perf_counter()
rt = runtime.get_runtime()
rt.queue
t3 = time.perf_counter()
build = [0.0]
program = runtime.Runtime.program
def timed_program(self, *args, **kwargs):
    start = time.perf_counter()
    try:
        return program(self, *args, **kwargs)
    finally:
        build[0] += time.perf_counter() - start
runtime.Runtime.program = timed_program
packed = hn.normal_map(image)
t4 = time.perf_counter()
hn.write_image(sys.argv[2], packed, overwrite=True)
t5 = time.perf_counter()
print(json.dumps({"import": t1 - t0, "read": t2 - t1, "device init": t3 - t2,
                  "program build": build[0], "compute": t4 - t3 - build[0], "write": t5 - t4}))
"""


def make_input(path: Path, size: int) -> None:
    import heightnorm as hn
    tile = hn.read_image(ROOT / "examples" / "gravel.png")
    reps = (-(-size // tile.shape[0]), -(-size // tile.shape[1]), 1)
    hn.write_image(path, np.tile(tile, reps)[:size, :size], overwrite=True)


def run(cmd, env=None) -> float:
    start = time.perf_counter()
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=_WORK_DIR[0])
    elapsed = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"command failed ({done.returncode}): {' '.join(map(str, cmd))}\n"
                         f"{done.stderr}")
    return elapsed


#: Where the measured processes run: ``python -c`` puts its working directory first on sys.path,
#: so started from another checkout they would import (and measure) that checkout's package
#: instead of ROOT's. main() points this at its temporary folder.
_WORK_DIR = [None]


def fresh_caches(env, tmp: Path, tag: str) -> dict:
    env = dict(env)
    for var in ("POCL_CACHE_DIR", "HEIGHTNORM_CACHE_DIR"):
        d = tmp / f"{tag}-{var.lower()}"
        shutil.rmtree(d, ignore_errors=True)
        d.mkdir()
        env[var] = str(d)
    return env


def median(values):
    return float(np.median(values))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--input", help="PNG to convert (default: 2048x2048 tiled gravel)")
    parser.add_argument("--size", type=int, default=2048, help="size of the default input")
    parser.add_argument("--repeat", type=int, default=7, help="warm runs per row (default 7)")
    parser.add_argument("--cold", type=int, default=3, help="cold runs (default 3)")
    parser.add_argument("--json", metavar="FILE", help="also write the results as JSON")
    args = parser.parse_args(argv)

    sys.path.insert(0, str(ROOT))
    tmp = Path(tempfile.mkdtemp(prefix="heightnorm-bench-cli-"))
    _WORK_DIR[0] = tmp
    try:
        src = Path(args.input).resolve() if args.input else tmp / "input.png"
        if not args.input:
            make_input(src, args.size)
        out = tmp / "normal.png"
        env = dict(os.environ)
        env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
        cli = [sys.executable, "-c", "from heightnorm.cli import entry_point; "
               "entry_point()", "normal", str(src), "-o", str(out), "--overwrite", "-q"]
        # The floor writes the very normal map the CLI writes.
        run(cli, env)
        normals = tmp / "normals.npy"
        subprocess.run([sys.executable, "-c", "import sys, numpy, heightnorm as hn; "
                        "numpy.save(sys.argv[2], hn.read_image(sys.argv[1]))",
                        str(out), str(normals)], env=env, check=True, cwd=tmp)
        from heightnorm.formats import images as hn_io  # the PNG settings the CLI writes with
        level = hn_io.PNG_COMPRESSION
        fast = getattr(hn_io, "PNG_FAST_FILTER_MAX_LEVEL", -1)
        png_filter = getattr(hn_io, "_PNG_FILTER_UP", 0) if level <= fast else 0
        floor = [sys.executable, "-c", FLOOR, str(src), str(normals), str(tmp / "floor.png"),
                 str(level), str(png_filter)]
        stages = [sys.executable, "-c", STAGES, str(src), str(tmp / "stages.png")]

        load_start = [round(x, 2) for x in os.getloadavg()]
        results = {"input": str(src), "load_average": load_start}
        run(floor, env)
        cli_warm, floor_warm = [], []
        for _ in range(args.repeat):  # interleaved, so that load changes hit both alike
            cli_warm.append(run(cli, env))
            floor_warm.append(run(floor, env))
        stage_runs = [json.loads(subprocess.run(stages, env=env, capture_output=True, cwd=tmp,
                                                text=True, check=True).stdout)
                      for _ in range(3)]
        cli_cold, cold_stage_runs = [], []
        for i in range(args.cold):
            cli_cold.append(run(cli, fresh_caches(env, tmp, f"cold{i}")))
            cold_stage_runs.append(json.loads(subprocess.run(
                stages, env=fresh_caches(env, tmp, f"coldstages{i}"), capture_output=True,
                text=True, check=True, cwd=tmp).stdout))
        results["load_average_end"] = [round(x, 2) for x in os.getloadavg()]

        results["cli_warm_s"] = median(cli_warm)
        results["floor_s"] = median(floor_warm)
        results["cli_cold_s"] = median(cli_cold)
        results["stages_warm_s"] = {k: median([r[k] for r in stage_runs]) for k in stage_runs[0]}
        results["stages_cold_s"] = {k: median([r[k] for r in cold_stage_runs])
                                    for k in cold_stage_runs[0]}

        import OpenImageIO as oiio
        spec = oiio.ImageInput.open(str(src)).spec()
        print(f"input         {src} ({spec.width}x{spec.height}, {spec.nchannels} channel(s), "
              f"{src.stat().st_size / 1e6:.1f} MB), output {out.stat().st_size / 1e6:.1f} MB")
        print(f"python        {sys.version.split()[0]}, load average {load_start} -> "
              f"{results['load_average_end']}")
        print(f"cli, warm     {results['cli_warm_s']:.3f} s  (median of {args.repeat}; "
              f"min {min(cli_warm):.3f})")
        print(f"I/O floor     {results['floor_s']:.3f} s  (read + write with OpenImageIO in a "
              f"fresh process; min {min(floor_warm):.3f})")
        print(f"cli - floor   {results['cli_warm_s'] - results['floor_s']:.3f} s   "
              f"cli / floor {results['cli_warm_s'] / results['floor_s']:.2f}")
        print(f"cli, cold     {results['cli_cold_s']:.3f} s  (empty PoCL and heightnorm "
              f"caches; median of {args.cold})")
        print(f"{'stage':15s} {'warm':>8s} {'cold':>8s}")
        for key in results["stages_warm_s"]:
            print(f"{key:15s} {results['stages_warm_s'][key] * 1e3:6.0f} ms "
                  f"{results['stages_cold_s'][key] * 1e3:6.0f} ms")
        print(f"{'sum':15s} {sum(results['stages_warm_s'].values()) * 1e3:6.0f} ms "
              f"{sum(results['stages_cold_s'].values()) * 1e3:6.0f} ms  (plus Python start-up)")
        if args.json:
            Path(args.json).write_text(json.dumps(results, indent=1) + "\n", encoding="utf-8")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
