"""Launchers of the height -> normals kernels (kernels/maps/normals.cl, normals_vec.cl).

Contract: dx, dy estimate dh/dcolumn and dh/drow in height units per pixel (every filter is
normalised so a ramp ``a*column + b*row`` gives exactly ``(a, b)``). OpenGL (Y+):
``n = normalize(-s*dx, +s*dy, 1)``; DirectX (Y-): ``normalize(-s*dx, -s*dy, 1)``; ``invert_x`` and
``invert_y`` then negate x and y. The host folds all of that into two gains ``kx``, ``ky``
(:attr:`heightnorm.settings.NormalSettings.gains`).

Two kernel layouts give identical results: per-pixel kernels (normals.cl, for GPUs) and
16-pixels-per-work-item kernels (normals_vec.cl, several times faster on PoCL's CPU device);
:data:`KERNEL_LAYOUT` chooses.
"""

from __future__ import annotations

import numpy as np
import pyopencl as cl

from ..cl.constants import COLOUR_GROUP, EDGES, FOLDED_NORMS, ITEM_ROWS, VECTOR_GROUP
from ..cl.launch import enqueue, split_rects, typed_kernel
from ..cl.runtime import Runtime
from ..settings import NormalSettings
from .height import ImageData

__all__ = ["KERNEL_LAYOUT", "enqueue_normals"]

#: Which kernels run: "auto" uses the 16-pixels-per-work-item kernels of normals_vec.cl on CPU
#: devices (several times faster on PoCL) and the per-pixel kernels of normals.cl on others;
#: "vector" and "pixel" force one layout (the tests run both). Results are identical.
KERNEL_LAYOUT = "auto"

#: Scalar argument types of the kernels (None: a buffer), declared once for typed_kernel.
#: Both layouts start (src, out, width, height, kx, ky); the vector kernels and the per-pixel
#: border kernels take the edge code next, and the vector kernels then their source's arguments.
_PIXEL_ARGS = (None, None, np.int32, np.int32, np.float32, np.float32)
_BORDER_ARGS = _PIXEL_ARGS + (np.int32,)
_SOURCE_ARGS = {
    "f32": (None,),  # the non-finite flag
    "u8": (np.float32, np.int32),  # scale, invert
    "u16": (np.float32, np.int32),
    "colour": (np.float32,) * 5 + (np.int32,),  # scale, four channel weights, invert
}


def _vector_gains(settings: NormalSettings, output: str) -> tuple[float, float] | None:
    """kx, ky as the vector kernels take them, or None where they cannot give the same bits."""
    kx, ky = (np.float32(g) for g in settings.gains)
    norm = FOLDED_NORMS.get(settings.filter)
    if norm is None or output == "normals":
        return kx, ky
    tiny = np.finfo(np.float32).tiny
    folded = []
    for k in (kx, ky):
        f = k * np.float32(norm)  # exact unless it underflows
        if k != 0 and (abs(f) < tiny or f / np.float32(norm) != k):
            return None
        folded.append(f)
    return tuple(folded)


def _vector_layout(rt: Runtime, settings: NormalSettings, output: str) -> bool:
    if KERNEL_LAYOUT == "pixel" or (KERNEL_LAYOUT == "auto" and not rt.cpu):
        return False
    # Byte packing assumes little-endian words; absurdly small strengths cannot be folded.
    return rt.little_endian and _vector_gains(settings, output) is not None


def _enqueue_vector(rt: Runtime, source: str, src: cl.Buffer, source_args: tuple,
                    out: cl.Buffer, shape: tuple[int, int], settings: NormalSettings,
                    output: str, wait_for=None, nonfinite=None) -> tuple[cl.Buffer, list]:
    """Launch normals_vec.cl's kernels for ``source`` ("f32" heights, or a "u8"/"u16" grey
    image with ``source_args`` = (scale, invert)) over ``shape`` (H, W)."""
    if nonfinite is not None:
        wait_for = [cl.enqueue_fill_buffer(rt.queue, nonfinite, np.int32(0), 0, 4,
                                           wait_for=wait_for)]
    if source == "f32":
        source_args = (nonfinite if nonfinite is not None
                       else rt.reusable_buffer("nonfinite-ignored", 4),)
    height, width = shape
    kx, ky = _vector_gains(settings, output)
    defines = (f"HN_FILTER={settings.filter}", f"HN_OUTPUT={output}")
    if source != "f32":
        defines += (f"HN_SOURCE_{source}",)
    base = f"normals_{settings.filter}_{output}_{source}"
    args = (src, out, width, height, kx, ky, EDGES[settings.edge], *source_args)
    scalars = _BORDER_ARGS + _SOURCE_ARGS[source]
    if width < 16:  # narrower than one vector: one pixel per work-item
        kernel = typed_kernel(rt, "maps/normals_vec", base + "_edge", scalars, defines)
        return out, [enqueue(rt, kernel, args, (width, height), wait_for=wait_for)]
    kernel = typed_kernel(rt, "maps/normals_vec", base + "_x16", scalars, defines)
    chunks = -(-width // 16)
    rows = -(-height // ITEM_ROWS)
    return out, [enqueue(rt, kernel, args, (-(-chunks // VECTOR_GROUP) * VECTOR_GROUP, rows),
                         (VECTOR_GROUP, 1), wait_for=wait_for)]


def _enqueue_colour(rt: Runtime, data: ImageData, src: cl.Buffer, weights, invert: bool,
                    out: cl.Buffer, settings: NormalSettings,
                    output: str) -> tuple[cl.Buffer, list]:
    """Launch normals_vec.cl's fused colour kernel: an 8/16-bit RGB(A) image's weighted-sum
    height (height.cl's, without sRGB decoding) and the normals in one pass."""
    height, width = data.shape
    kx, ky = _vector_gains(settings, output)
    source = f"{data.type_name}c{data.channels}"
    kernel = typed_kernel(rt, "maps/normals_vec",
                          f"normals_{settings.filter}_{output}_{source}_x16",
                          _BORDER_ARGS + _SOURCE_ARGS["colour"],
                          (f"HN_FILTER={settings.filter}", f"HN_OUTPUT={output}",
                           f"HN_SOURCE_{source}"))
    args = (src, out, width, height, kx, ky, EDGES[settings.edge], data.scale, *weights,
            int(invert))
    chunks, blocks = -(-width // 16), -(-height // ITEM_ROWS)
    gx, gy = COLOUR_GROUP
    return out, [enqueue(rt, kernel, args, (-(-chunks // gx) * gx, -(-blocks // gy) * gy),
                         (gx, gy))]


def enqueue_normals(rt: Runtime, heights: cl.Buffer, out: cl.Buffer, shape: tuple[int, int],
                    settings: NormalSettings, output: str, wait_for=None,
                    nonfinite=None) -> tuple[cl.Buffer, list]:
    """Launch the normals kernels over ``shape`` (H, W); ``output`` is normals/u8/u16/f32.

    ``nonfinite``, an optional 4-byte buffer, ends up non-zero when the heights may hold NaN or
    infinity; the caller then checks them on the host (see :func:`_check_finite`).

    Returns
    -------
    (buffer, events)
        ``out`` and the events after which it holds the normals.
    """
    if _vector_layout(rt, settings, output):
        return _enqueue_vector(rt, "f32", heights, (), out, shape, settings, output, wait_for,
                               nonfinite)
    if nonfinite is not None:  # the per-pixel kernels do not check: leave it to the host
        wait_for = [cl.enqueue_fill_buffer(rt.queue, nonfinite, np.int32(1), 0, 4,
                                           wait_for=wait_for)]
    height, width = shape
    r = settings.radius
    kx, ky = settings.gains
    base = f"normals_{settings.filter}_{output}"
    args = (heights, out, width, height, kx, ky)
    interior, borders = split_rects(width, height, r, r)
    events = []
    if interior is not None:
        kernel = typed_kernel(rt, "maps/normals", base + "_interior", _PIXEL_ARGS)
        x, y, w, h = interior
        events.append(enqueue(rt, kernel, args, (w, h), offset=(x, y), wait_for=wait_for))
    kernel = typed_kernel(rt, "maps/normals", base + "_border", _BORDER_ARGS)
    for x, y, w, h in borders:
        events.append(enqueue(rt, kernel, (*args, EDGES[settings.edge]), (w, h),
                              offset=(x, y), wait_for=wait_for))
    return out, events


def _nonfinite_flag(rt: Runtime) -> cl.Buffer:
    """This thread's 4-byte buffer for the ``nonfinite`` argument of the enqueue functions."""
    return rt.reusable_buffer("nonfinite", 4)


def _check_finite(rt: Runtime, flag: cl.Buffer, array: np.ndarray, name: str) -> None:
    """After the kernels: raise if ``flag`` is set and ``array`` holds NaN or infinity."""
    value = np.zeros(1, np.int32)
    cl.enqueue_copy(rt.queue, value, flag, is_blocking=True)
    if value[0] and not np.isfinite(array).all():
        raise ValueError(f"{name} contains NaN or infinite values")


