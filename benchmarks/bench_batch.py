"""Batch throughput: N files of SIZE x SIZE converted by the CLI with --jobs 1 vs --jobs K.

Each run is a fresh `heightnorm normal` process over the same inputs (outputs removed between
runs), so the numbers include start-up, reading, computing and writing, as a user sees them.

    python benchmarks/bench_batch.py [--files 32] [--size 1024] [--jobs 2] [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

import heightnorm as hn


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--files", type=int, default=32)
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 2)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    work = tempfile.mkdtemp(prefix="hn-batch-")
    try:
        src = os.path.join(work, "in")
        os.makedirs(src)
        rng = np.random.default_rng(0)
        base = rng.integers(0, 256, (args.size, args.size), dtype=np.uint8)
        for i in range(args.files):
            hn.write_image(os.path.join(src, f"t{i:03d}.png"), np.roll(base, i, axis=1))
        exe = shutil.which("heightnorm") or os.path.join(os.path.dirname(sys.executable),
                                                         "heightnorm")
        print(f"{args.files} files of {args.size}x{args.size} 8-bit grey PNG -> 8-bit PNG, "
              f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}")
        results = {}
        for jobs in (1, args.jobs):
            times = []
            for _ in range(args.repeat):
                out = os.path.join(work, "out")
                shutil.rmtree(out, ignore_errors=True)
                t = time.perf_counter()
                subprocess.run([exe, "normal", src, "--out-dir", out, "--jobs", str(jobs), "-q"],
                               check=True)
                times.append(time.perf_counter() - t)
            results[jobs] = statistics.median(times)
            mpix = args.files * args.size**2 / 1e6 / results[jobs]
            print(f"  --jobs {jobs}: {results[jobs]:6.2f} s  ({args.files / results[jobs]:5.1f} "
                  f"files/s, {mpix:6.1f} Mpix/s)")
        speedup = results[1] / results[args.jobs]
        print(f"  speed-up --jobs {args.jobs} over --jobs 1: {speedup:.2f}x")
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
