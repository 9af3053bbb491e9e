"""Which code path the CPU kernels compile for: the vector ISA of a CPU OpenCL device.

The CPU kernels (kernels/maps/normals_vec.cl, and the per-pixel kernels through common.h) have
one code path per CPU family, chosen by one build-time define that :func:`path_defines` gives
every program built for a CPU device:

``HN_PATH_AVX512``
    AVX-512 (F, BW; VBMI where the CPU has it): the inverse length from ``vrsqrt14`` plus one
    Newton step, byte shuffles with ``vpermb``, 16-lane vectors in one register.
``HN_PATH_AVX2``
    AVX2 + FMA (AMD Zen 1-4 desktop, Intel since Haswell without AVX-512): the inverse length
    from ``vrsqrtps`` (8 lanes) plus one Newton step; a square root and a division of 16 lanes
    take ~30 cycles there, most of a kernel's time (benchmarks/RESULTS.md, round 8).
``HN_PATH_GENERIC``
    Anything else (SSE only, other architectures): the correctly rounded square root and a
    division.

GPUs get no define (they run the per-pixel kernels with the generic formulas).

The path is chosen from the ISA the driver compiles for: PoCL compiles for the host CPU, so the
CPU's flags in ``/proc/cpuinfo`` decide; where there are none, PoCL's
``CL_DEVICE_PREFERRED_VECTOR_WIDTH_FLOAT`` (16 with AVX-512, 8 with AVX/AVX2, 4 with SSE).
``HEIGHTNORM_CPU_PATH`` (``auto``, ``avx512``, ``avx2``, ``generic``) forces one; the kernels
refuse to build a path the compiler's target cannot execute (a
:class:`~heightnorm.KernelBuildError` naming it). Every path gives the same bits in both kernel
layouts on one device; paths differ from each other in the last bit of the inverse length now
and then (a packed level only within float32 rounding of a tie).
"""

from __future__ import annotations

import os
import platform
import re
from dataclasses import dataclass
from functools import lru_cache

__all__ = ["CPU_PATHS", "CpuInfo", "cpu_info", "device_isa", "kernel_path", "path_defines",
           "supported_paths"]

#: Code paths, fastest first, and the define that selects each.
CPU_PATHS = {"avx512": "HN_PATH_AVX512", "avx2": "HN_PATH_AVX2", "generic": "HN_PATH_GENERIC"}
#: Environment variable that forces a path ("auto" or empty: the device's best).
PATH_ENV = "HEIGHTNORM_CPU_PATH"


@dataclass(frozen=True)
class CpuInfo:
    """The host CPU as far as the code-path choice cares."""

    model: str  #: "AMD EPYC 7B13", "Intel(R) Xeon(R) ...", or platform.processor()
    flags: frozenset  #: /proc/cpuinfo flags (empty where unknown)

    @property
    def isa(self) -> str:
        """The widest vector ISA: "avx512-vbmi", "avx512", "avx2", "avx", "sse" or "unknown"."""
        f = self.flags
        if {"avx512f", "avx512bw"} <= f:
            return "avx512-vbmi" if "avx512vbmi" in f else "avx512"
        if {"avx2", "fma"} <= f:
            return "avx2"
        if "avx" in f:
            return "avx"
        if "sse2" in f:
            return "sse"
        return "unknown"


@lru_cache(maxsize=1)
def cpu_info() -> CpuInfo:
    """The host CPU's model name and flags (from ``/proc/cpuinfo`` on Linux).

    Examples
    --------
    >>> from heightnorm.cl.cpu import cpu_info
    >>> isinstance(cpu_info().isa, str)
    True
    """
    model, flags = platform.processor() or platform.machine() or "?", frozenset()
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as f:
            text = f.read()
    except OSError:
        return CpuInfo(model, flags)
    found = re.search(r"^model name\s*:\s*(.+)$", text, re.MULTILINE)
    if found:
        model = found.group(1).strip()
    found = re.search(r"^flags\s*:\s*(.+)$", text, re.MULTILINE)
    if found:
        flags = frozenset(found.group(1).split())
    return CpuInfo(model, flags)


def device_isa(device) -> str:
    """The vector ISA the OpenCL CPU ``device`` compiles for (see :attr:`CpuInfo.isa`).

    The host's flags where known (PoCL targets the host CPU); else PoCL's preferred float
    vector width: 16 lanes AVX-512, 8 AVX2 (FMA assumed), 4 SSE.
    """
    isa = cpu_info().isa
    if isa != "unknown":
        return isa
    width = int(getattr(device, "preferred_vector_width_float", 0) or 0)
    return {16: "avx512", 8: "avx2", 4: "sse"}.get(width, "unknown")


def supported_paths(device) -> list[str]:
    """The code paths ``device`` can run, best first (all CPU paths need an x86 CPU but
    ``generic``)."""
    isa = device_isa(device)
    if isa.startswith("avx512"):
        return ["avx512", "avx2", "generic"]
    if isa == "avx2":
        return ["avx2", "generic"]
    return ["generic"]


def kernel_path(device, requested: str | None = None) -> str:
    """The code path for the CPU ``device``: ``requested`` (or ``$HEIGHTNORM_CPU_PATH``) when
    given and not ``"auto"``, else the best of :func:`supported_paths`.

    Raises
    ------
    ValueError
        If the requested path is not one of ``auto``, ``avx512``, ``avx2``, ``generic``.
    """
    wanted = requested if requested is not None else os.environ.get(PATH_ENV, "")
    wanted = wanted.strip().lower() or "auto"
    if wanted == "auto":
        return supported_paths(device)[0]
    if wanted not in CPU_PATHS:
        raise ValueError(f"{PATH_ENV} must be one of auto, {', '.join(CPU_PATHS)}; "
                         f"not {wanted!r}")
    return wanted


def path_defines(device) -> tuple[str, ...]:
    """The build-time define of ``device``'s code path: ``("HN_PATH_AVX2",)`` and so on for CPU
    devices, nothing for others (GPUs)."""
    import pyopencl as cl

    if not device.type & cl.device_type.CPU:
        return ()
    return (CPU_PATHS[kernel_path(device)],)
