"""Instructions and llvm-mca cycles per 16 pixels of the CPU kernels, for CPUs this machine is not.

PoCL compiles the kernels for the host CPU only, so a code path for another CPU family (the
AVX-512 one on an AVX2 machine, or the other way round) cannot be timed here. This script
compiles kernels/maps/normals_vec.cl with Debian's clang (the LLVM 14 that PoCL 3.0 uses) for
several ``-march`` targets and code paths, with ``HN_MCA_INTERIOR=1`` (a work-item wholly inside
the image: the straight-line common case, 16 columns x 8 rows), and reports for each:

* ``instr``  instructions of the work-item function (128 pixels),
* ``instr/16px`` the same per 16 pixels,
* ``cycles/16px`` llvm-mca's estimate of the block's throughput for that CPU (``-mcpu``), per 16
  pixels (compute only: memory stalls are not modelled, and the colour kernels' conversion into
  local memory is counted for the work-item's share).

Needs ``clang-14`` (``apt-get install clang-14``) and ``llvm-mca``. Load-independent, so it also
serves as evidence on a busy machine.

    python benchmarks/isa_counts.py                      # sobel3, 8-bit output, all sources
    python benchmarks/isa_counts.py --sources f32 --outputs u8,u16,f32 --json out.json
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from heightnorm.cl.constants import program_defines  # noqa: E402
from heightnorm.cl.runtime import _kernel_source  # noqa: E402

#: (label, -march / -mcpu, code path)
TARGETS = [
    ("Ice Lake server (AVX-512 VBMI)", "icelake-server", "avx512"),
    ("Skylake-X (AVX-512, no VBMI)", "skylake-avx512", "avx512"),
    ("Skylake-X, AVX2 path", "skylake-avx512", "avx2"),
    ("Zen 1 (AVX2)", "znver1", "avx2"),
    ("Zen 1, generic path", "znver1", "generic"),
    ("Zen 2 (AVX2)", "znver2", "avx2"),
    ("Zen 3 (AVX2)", "znver3", "avx2"),
    ("Haswell (AVX2)", "haswell", "avx2"),
    ("x86-64 SSE2, generic path", "x86-64", "generic"),
]
PATH_DEFINES = {"avx512": "HN_PATH_AVX512", "avx2": "HN_PATH_AVX2", "generic": "HN_PATH_GENERIC"}
INSTRUCTION = re.compile(r"^\s+[a-z][a-z0-9.]*(\s|$)")


def _clang() -> str:
    for name in ("clang-14", "clang"):
        if shutil.which(name):
            return name
    raise SystemExit("needs clang-14 (apt-get install clang-14)")


def function_body(asm: str, name: str) -> list[str]:
    """The instruction lines of function ``name`` in clang's assembly output."""
    lines, inside = [], False
    for line in asm.splitlines():
        if line.startswith(f"{name}:"):
            inside = True
            continue
        if inside:
            if line.startswith(".Lfunc_end") or re.match(r"^\s+\.size\s", line):
                break
            if INSTRUCTION.match(line) and not line.strip().startswith("."):
                lines.append(line.split("#")[0].rstrip())
    return lines


def count(source: str, march: str, path: str, filt: str, output: str, src: str,
          folder: Path) -> dict:
    cl = folder / "normals_vec.cl"
    cl.write_text(source, encoding="utf-8")
    defines = [*(f"-D{d}" for d in program_defines("maps/normals_vec")),
               f"-DHN_FILTER={filt}", f"-DHN_OUTPUT={output}", f"-D{PATH_DEFINES[path]}",
               "-DHN_MCA_INTERIOR=1"]
    if src != "f32":
        defines.append(f"-DHN_SOURCE_{src}")
    asm_path = folder / f"{march}-{path}-{src}-{output}.s"
    result = subprocess.run(
        [_clang(), "-x", "cl", "-cl-std=CL1.2", "-Xclang", "-finclude-default-header",
         "-target", "x86_64-pc-linux-gnu", f"-march={march}", "-O3", "-S", "-w",
         "-o", str(asm_path), *defines, str(cl)], capture_output=True, text=True)
    if result.returncode != 0:
        return {"error": result.stderr.strip().splitlines()[-1][:200]}
    body = function_body(asm_path.read_text(), f"normals_{filt}_{output}_{src}_x16")
    mca_in = folder / "block.s"
    mca_in.write_text("\n".join(body) + "\n")
    mca = subprocess.run(["llvm-mca", f"-mcpu={march}", "-iterations=50", str(mca_in)],
                         capture_output=True, text=True)
    cycles = re.search(r"Total Cycles:\s+(\d+)", mca.stdout)
    per_item = int(cycles.group(1)) / 50 if cycles else float("nan")
    return {"instr": len(body), "instr_per_16px": len(body) / 8,
            "cycles_per_16px": per_item / 8,
            "ymm_zmm_spills": sum(1 for b in body if "(%rsp)" in b and "mm" in b)}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--filter", default="sobel3")
    parser.add_argument("--sources", default="f32,u8,u16,u8c3,u8c4,u16c3,u16c4")
    parser.add_argument("--outputs", default="u8")
    parser.add_argument("--json", metavar="FILE")
    args = parser.parse_args(argv)
    source = _kernel_source("maps/normals_vec")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        print(f"{'target':32s} {'path':8s} {'source':6s} {'output':6s} {'instr':>6s} "
              f"{'instr/16px':>10s} {'cycles/16px':>11s} {'stack ops':>9s}")
        for output in args.outputs.split(","):
            for src in args.sources.split(","):
                for label, march, path in TARGETS:
                    row = dict(target=label, march=march, path=path, source=src, output=output,
                               filter=args.filter,
                               **count(source, march, path, args.filter, output, src, folder))
                    rows.append(row)
                    if "error" in row:
                        print(f"{label:32s} {path:8s} {src:6s} {output:6s} {row['error']}")
                        continue
                    print(f"{label:32s} {path:8s} {src:6s} {output:6s} {row['instr']:6d} "
                          f"{row['instr_per_16px']:10.1f} {row['cycles_per_16px']:11.1f} "
                          f"{row['ymm_zmm_spills']:9d}", flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
