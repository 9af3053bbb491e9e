"""A short fuzz run of the image-reading path: random and mutated bytes give clean errors only.

Runs in a child process so that a crash of a native decoder would fail this test instead of
killing the test session. `python tests/test_fuzz.py N` runs N cases per seed file by hand.
"""

import os
import subprocess
import sys
import textwrap

import numpy as np

import heightnorm as hn

CHILD = textwrap.dedent("""
    import os, random, sys
    import numpy as np
    import heightnorm as hn
    from heightnorm.cli import main
    folder, count = sys.argv[1], int(sys.argv[2])
    rng = random.Random(1234)
    seeds = sorted(p for p in os.listdir(folder) if p.startswith("seed"))
    outcomes = {"ok": 0, "error": 0}
    for i in range(count):
        base = open(os.path.join(folder, seeds[i % len(seeds)]), "rb").read()
        data = bytearray(base)
        kind = i % 4
        if kind == 0:
            data = bytearray(rng.randbytes(rng.randint(0, 3000)))
        elif kind == 1:
            for _ in range(rng.randint(1, 20)):
                data[rng.randrange(len(data))] = rng.randrange(256)
        elif kind == 2:
            data = data[: rng.randint(0, len(data))]
        else:
            a = rng.randrange(len(data)); data[a:a] = rng.randbytes(rng.randint(1, 64))
        ext = os.path.splitext(seeds[i % len(seeds)])[1]
        path = os.path.join(folder, f"case{ext}")
        open(path, "wb").write(bytes(data))
        try:
            img = hn.read_image(path, max_bytes=64 << 20)
            hn.normal_map(img[..., :4] if img.dtype.kind != "f" else np.nan_to_num(img))
            outcomes["ok"] += 1
        except (OSError, ValueError, TypeError):
            outcomes["error"] += 1
    print(outcomes["ok"], outcomes["error"])
""")


def _seeds(folder):
    rng = np.random.default_rng(0)
    img = rng.integers(0, 256, (24, 20, 3), dtype=np.uint8)
    hn.write_image(os.path.join(folder, "seed.png"), img)
    hn.write_image(os.path.join(folder, "seed16.png"), img.astype(np.uint16) * 257)
    hn.write_image(os.path.join(folder, "seed.tif"), img)
    hn.write_image(os.path.join(folder, "seed.exr"), img.astype(np.float32) / 255, bits=16)
    hn.write_image(os.path.join(folder, "seed.tga"), img)
    hn.write_image(os.path.join(folder, "seed.jpg"), img)


def run_fuzz(folder, count):
    _seeds(folder)
    run = subprocess.run([sys.executable, "-c", CHILD, str(folder), str(count)],
                         capture_output=True, text=True, timeout=600)
    return run


def test_fuzz_read_path(tmp_path):
    run = run_fuzz(tmp_path, 300)
    assert run.returncode == 0, run.stderr[-2000:]
    ok, errors = map(int, run.stdout.split())
    assert ok + errors == 300 and errors > 50


if __name__ == "__main__":
    import tempfile
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 3000
    with tempfile.TemporaryDirectory() as d:
        result = run_fuzz(d, n)
        print(result.stdout, result.stderr[-2000:], "exit", result.returncode)
