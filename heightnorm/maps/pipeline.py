"""Image -> packed normal map on the device: height, detail and normals kernels in one queue.

:func:`launch_normal_map` is what :func:`heightnorm.normal_map` and the fused map-and-preview
(:func:`heightnorm.normal_map_with_preview`) share: it enqueues the work and leaves the result
in a device buffer, so a later kernel can read it in place.
"""

from __future__ import annotations

import numpy as np
import pyopencl as cl

from ..cl.runtime import Runtime, get_runtime, host_empty
from ..settings import MapSettings
from .detail import FLOAT_LEVEL, enqueue_detail
from .height import ImageData, enqueue_height, height_weights, prepare_image
from .normals_launch import (
    _check_finite,
    _enqueue_colour,
    _enqueue_vector,
    _nonfinite_flag,
    _vector_layout,
    enqueue_normals,
)

__all__ = ["check_bits", "enqueue_normal_map", "launch_normal_map"]

_BITS = {8: ("u8", np.uint8), 16: ("u16", np.uint16), 32: ("f32", np.float32)}


def check_bits(bits) -> tuple[str, np.dtype]:
    """Kernel output name and dtype for ``bits`` (8, 16 or 32)."""
    if isinstance(bits, bool) or bits not in _BITS:
        raise ValueError(f"bits must be 8, 16 or 32, not {bits!r}")
    return _BITS[bits]


def enqueue_normal_map(rt: Runtime, data: ImageData, src: cl.Buffer, out: cl.Buffer,
                       settings: MapSettings, nonfinite=None) -> tuple[cl.Buffer, list]:
    """Image in ``src`` -> packed normals in ``out`` (``settings.output.bits``): height, detail
    and normals kernels, on the device.

    With the vector kernels and no detail stage, an image without sRGB decoding skips the height
    pass: uint8 and uint16 grey images go through fused kernels that compute each height where
    it is read, RGB(A) ones (weighted-sum sources) through fused kernels that convert a tile of
    heights into local memory first (both the same float operations as kernels/maps/height.cl);
    float32 grey heights are read as they are. ``nonfinite`` as for
    :func:`~heightnorm.maps.normals_launch.enqueue_normals` (it concerns float images only).
    Returns ``(out, events)``.
    """
    output = check_bits(settings.output.bits)[0]
    source, srgb, invert = settings.height.source, settings.height.srgb, settings.height.invert
    normals, detail = settings.normals, settings.detail
    fused = not detail.active and not srgb and _vector_layout(rt, normals, output)
    if fused and data.channels in (3, 4) and data.type_name in ("u8", "u16") \
            and data.shape[1] >= 16:
        weights, mode = height_weights(data.channels, source)
        if mode == 0:
            return _enqueue_colour(rt, data, src, weights, invert, out, normals, output)
    if fused and data.channels == 1:
        if data.type_name in ("u8", "u16"):
            return _enqueue_vector(rt, data.type_name, src,
                                   (np.float32(data.scale), np.int32(invert)), out,
                                   data.shape, normals, output, nonfinite=nonfinite)
        if data.type_name == "f32" and not invert and output != "normals":
            # height.cl would turn -0.0 into +0.0, which changes no packed value.
            return _enqueue_vector(rt, "f32", src, (), out, data.shape, normals, output,
                                   nonfinite=nonfinite)
    wait_for = None
    if nonfinite is not None:  # the height pass does not check: leave it to the host
        wait_for = [cl.enqueue_fill_buffer(rt.queue, nonfinite, np.int32(1), 0, 4)]
    heights = rt.reusable_buffer("heights", data.shape[0] * data.shape[1] * 4)
    heights, waits = enqueue_height(rt, data, src, heights, settings.height, wait_for=wait_for)
    first = waits
    if detail.active:
        level = data.scale if data.type_name in ("u8", "u16") else FLOAT_LEVEL
        heights, waits = enqueue_detail(rt, heights, data.shape, detail, edge=normals.edge,
                                        level=level, srgb=srgb, invert=invert, wait_for=waits)
    out, events = enqueue_normals(rt, heights, out, data.shape, normals, output, wait_for=waits)
    return out, first + events


def launch_normal_map(image, settings: MapSettings, *, device=None, device_reads: bool = False):
    """Validate ``image`` and enqueue :func:`heightnorm.normal_map`'s work without reading the
    result back.

    Returns ``(runtime, out, buffer, events, check)``: ``buffer`` will hold the packed map once
    ``events`` complete (``runtime.read_into(out, buffer, wait_for=events)`` fetches it), so
    later kernels on the same queue can use it in place; ``check()``, called after that, raises
    the ValueError for NaN or infinity in a float image. ``device_reads`` makes the buffer
    readable by kernels.
    """
    dtype = check_bits(settings.output.bits)[1]
    data = prepare_image(image, check_finite=False)  # float images: see _check_finite
    height_weights(data.channels, settings.height.source)  # validate before any OpenCL work
    rt = get_runtime(device)
    out = host_empty(data.shape + (3,), dtype)
    src = rt.input_buffer(data.array)
    dst = rt.output_buffer(out, device_reads=device_reads)
    flag = _nonfinite_flag(rt) if data.array.dtype.kind == "f" else None
    dst, events = enqueue_normal_map(rt, data, src, dst, settings, nonfinite=flag)

    def check() -> None:
        if flag is not None:
            _check_finite(rt, flag, data.array, "image")
    return rt, out, dst, events, check
