"""A huge height map converted in bands under a memory budget vs in memory.

Writes a SIZE x SIZE 16-bit TIFF height map (default 16384), then converts it with the CLI twice,
each in its own process: with `--max-memory BUDGET` (banded streaming) and with a budget large
enough to hold it whole. Reports wall time and peak resident memory of each, and checks that the
two outputs are identical.

    python benchmarks/bench_large.py [--size 16384] [--budget 1G] [--format tif]
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

from heightnorm.formats.images import ImageReader, ImageWriter


def run(cmd):
    """Wall time and peak RSS (MiB) of a child process."""
    code = ("import resource, subprocess, sys, time; t = time.perf_counter(); "
            "subprocess.run(sys.argv[1:], check=True); "
            "print(time.perf_counter() - t, "
            "resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024)")
    out = subprocess.run([sys.executable, "-c", code, *cmd], check=True, capture_output=True,
                         text=True).stdout.split()
    return float(out[0]), float(out[1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=16384)
    ap.add_argument("--budget", default="1G")
    ap.add_argument("--format", default="tif", choices=("tif", "png", "exr"))
    ap.add_argument("--keep", action="store_true", help="keep the temporary folder")
    args = ap.parse_args()
    work = tempfile.mkdtemp(prefix="hn-large-", dir=os.environ.get("TMPDIR"))
    try:
        src = os.path.join(work, "height.tif")
        n = args.size
        t = time.perf_counter()
        x = np.linspace(0, 8 * np.pi, n, dtype=np.float32)
        with ImageWriter(src, height=n, width=n, channels=1, dtype=np.uint16) as w:
            for y0 in range(0, n, 1024):
                y = x[y0:y0 + 1024, None]
                band = 0.5 + 0.25 * np.sin(x[None, :]) * np.cos(y) \
                    + 0.05 * np.sin(13 * x[None, :] + 7 * y)
                w.write_rows(y0, (band * 65535).astype(np.uint16)[:, :, None])
        print(f"{n}x{n} 16-bit height map ({os.path.getsize(src) / 2**20:.0f} MiB TIFF) "
              f"written in {time.perf_counter() - t:.1f} s; {os.cpu_count()} cores, "
              f"load {os.getloadavg()[0]:.2f}")
        exe = shutil.which("heightnorm") or os.path.join(os.path.dirname(sys.executable),
                                                         "heightnorm")
        outputs = {}
        for label, budget in (("banded", args.budget), ("in memory", "64G")):
            out = os.path.join(work, f"n_{label.replace(' ', '_')}.{args.format}")
            wall, rss = run([exe, "normal", src, "-o", out, "--max-memory", budget, "-q",
                             "--bits", "16" if args.format != "exr" else "32"])
            outputs[label] = out
            print(f"  {label:9s} (--max-memory {budget:>4s}): {wall:6.1f} s, peak RSS "
                  f"{rss:7.0f} MiB, {n * n / 1e6 / wall:6.1f} Mpix/s")
        with ImageReader(outputs["banded"]) as a, ImageReader(outputs["in memory"]) as b:
            same = all(np.array_equal(a.read_rows(y, min(n, y + 2048)),
                                      b.read_rows(y, min(n, y + 2048)))
                       for y in range(0, n, 2048))
        print(f"  outputs identical: {same}")
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
