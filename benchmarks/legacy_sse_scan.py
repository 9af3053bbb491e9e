"""Find legacy (non-VEX) SSE instructions in the kernels PoCL has compiled on this machine.

With AVX enabled LLVM encodes every SSE operation as VEX, except SSE4a's ``insertq``,
``extrq``, ``movntss`` and ``movntsd``, which have no VEX form and which LLVM picks for some byte
and word shuffles on AMD CPUs. Executed while the upper halves of the ymm registers are in use,
each costs ~80 ns on the AMD EPYC (Zen 2) guest where this was found (the 8-bit RGB kernel ran
5x slower than RGBA because of two of them in its conversion loop; benchmarks/RESULTS.md,
round 9). This script disassembles PoCL's kernel cache (``$POCL_CACHE_DIR``, else
``$XDG_CACHE_HOME/pocl/kcache`` or ``~/.cache/pocl/kcache``) with ``objdump`` and lists every
kernel that holds one; run the tests or benchmarks first so that the kernels are in the cache.

    python benchmarks/legacy_sse_scan.py            # exit status 1 when any kernel has one
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

#: SSE4a instructions without a VEX encoding (what LLVM can emit in an AVX build).
LEGACY = re.compile(r"\t(insertq|extrq|movntss|movntsd)\s")
FUNCTION = re.compile(r"^[0-9a-f]+ <(.+)>:$")


def cache_dir() -> Path:
    configured = os.environ.get("POCL_CACHE_DIR")
    if configured:
        return Path(configured)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "pocl" / "kcache"


def scan(path: Path) -> dict[str, int]:
    """Legacy-SSE instruction counts per function of the shared object at ``path``."""
    text = subprocess.run(["objdump", "-d", "--no-show-raw-insn", str(path)],
                          capture_output=True, text=True).stdout
    counts, function = {}, "?"
    for line in text.splitlines():
        found = FUNCTION.match(line)
        if found:
            function = found.group(1)
        elif LEGACY.search(line):
            counts[function] = counts.get(function, 0) + 1
    return counts


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cache", type=Path, default=None, help="PoCL kernel cache folder")
    args = parser.parse_args(argv)
    if not shutil.which("objdump"):
        raise SystemExit("needs objdump (Debian's binutils)")
    folder = args.cache or cache_dir()
    objects = sorted(folder.rglob("*.so"))
    found = {}
    for path in objects:
        for function, n in scan(path).items():
            if function.endswith(("_workgroup", "_workgroup_fast")):
                continue  # the same code again, in PoCL's work-group wrappers
            name = function.removeprefix("_pocl_kernel_")
            found[name] = max(n, found.get(name, 0))
    print(f"{len(objects)} compiled kernels in {folder}")
    for function, n in sorted(found.items()):
        print(f"  {n:3d}  {function}")
    print("no legacy SSE instructions" if not found else
          f"{len(found)} kernels with legacy SSE instructions")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
